"""The configuration of one SB3 training run (`TrainConfig`), shared by train-evader and train-pursuer."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from policies.model_io.metadata import PURSUER_OBS
from policies.symmetry import SYMMETRIES, check_symmetry
from pursuit_env.cameras.models import CAMERA_PRESETS
from pursuit_env.cameras.strip import StripCamera
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.shaping import Shaping
from pursuit_env.game.engine import check_evader_body
from pursuit_env.game.value import check_domain
from pursuit_env.params import GameParams
from pursuit_env.sensing import SENSING_PRESETS

ALGOS = ("ppo", "sac", "td3", "a2c")
FEATURES = ("mlp", "cnn")
VEC_ENV_KINDS = ("auto", "native", "subproc", "dummy")


# --- configuration ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrainConfig:
    """One training run. ``opponent`` is the fixed pursuer (evader training) or evader (pursuer training).

    ``start_pool`` = 0 draws every start from the env's annulus 1.05 l <= r <= start_radius_max (uniform in
    area); K > 0 draws K starts from that annulus once (from ``seed``) and samples episodes among them.
    ``curriculum`` = (r0, r1, steps) instead grows the annulus's outer radius linearly from r0 to r1 over the
    first ``steps`` training steps (`starts.Curriculum`); r1 <= start_radius_max.
    ``symmetry`` ("none", "front-back", "mirror"; `policies.symmetry`, pursuers only) folds the observation the
    network sees to y >= 0 (and x >= 0) and unfolds its wheel speeds, the mirror symmetries of the optimal law.
    ``pursuer_obs`` = "bearings" trains a pursuer on its markers' bearings through ``camera`` (no state
    estimate): in the native vector env from exact projections with ``pixel_noise`` px of noise
    (`envs.bearings`), in the single envs from rendered and detected frames. ``pursuer_obs`` = "strip" trains
    it on the one-row image of ``strip`` (`cameras.strip`: the paper's 1D projection in pixels, its own noise).
    Evaluation plays ``n_eval_starts`` held-out starts (drawn from ``eval_seed``) at ``eval_dt`` against
    ``eval_opponent`` (default the training opponent). ``init_model`` (a safe export's path) warm-starts the
    network from that model's weights: same role, algorithm, network and observation (self-play's rounds).
    """

    role: str
    opponent: str
    algo: str = "ppo"
    total_timesteps: int = 100_000
    n_envs: int = 8
    seed: int = 0
    params: GameParams = field(default_factory=GameParams)
    dt: float = 0.05
    max_time: float = 20.0
    start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX
    start_pool: int = 0
    shaping: float | str = 1.0  # a distance-shaping weight, or "value" (envs.shaping)
    gamma: float = 0.99
    learning_rate: float = 3e-4
    net_arch: tuple[int, ...] = (64, 64)
    vec_env: str = "auto"
    eval_freq: int = 0
    n_eval_starts: int = 12
    eval_seed: int = 12345
    eval_dt: float | None = None
    checkpoint_freq: int = 0
    out: str = "runs/evader"
    tensorboard: bool = True
    progress: bool = True
    torch_threads: int = 1
    verbose: int = 0
    trust_model: bool = False  # a model:PATH opponent may load from SB3's zip (runs code from it)
    sensing: str = "ideal"  # the world's sensing preset (pursuit_env.sensing); "ideal" adds the 0.5 px reference noise
    evader_body: str = "velocity"  # "controlled": the evader turns its own body (a third action, Evader-v1)
    curriculum: tuple[float, float, int] | None = None  # (r0, r1, steps): the start radii's schedule (starts.py)
    symmetry: str = "none"  # the pursuer's mirror fold of (x, y) and unfold of (u1, u2) (policies.symmetry)
    pursuer_obs: str = "state"  # a learning pursuer's observation: "state" or "bearings" (its markers' bearings)
    camera: str = "conventional"  # the camera preset a bearings pursuer sees through (pursuit_env.cameras)
    pixel_noise: float = 0.0  # px of Gaussian noise on each marker of the native env's exact bearings
    strip: StripCamera = field(default_factory=StripCamera)  # the one-row camera of a "strip" pursuer
    init_model: str | None = None  # start from this safe export's weights (same algorithm and network)
    ent_coef: float | str | None = None  # the entropy coefficient (PPO / A2C: a number; SAC: a number, "auto",
    # "auto_X"); None keeps SB3's default
    normalize_reward: bool = False  # train on rewards scaled by a running std of the discounted return
    target_kl: float | None = None  # PPO: stop an update's epochs once the approximate KL exceeds 1.5 x this
    features: str = "mlp"  # "cnn": the strip pursuer's circular 1D CNN (policies.strip_cnn) before the MLP
    eval_opponent: str | None = None  # the evaluation's opponent (default: the training opponent)

    def __post_init__(self) -> None:
        if self.role not in ("evader", "pursuer"):
            raise ValueError(f"role must be 'evader' or 'pursuer', got {self.role!r}")
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {ALGOS}, got {self.algo!r}")
        if self.vec_env not in VEC_ENV_KINDS:
            raise ValueError(f"vec_env must be one of {VEC_ENV_KINDS}, got {self.vec_env!r}")
        for name in ("total_timesteps", "n_envs", "n_eval_starts"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)!r}")
        for name in ("start_pool", "eval_freq", "checkpoint_freq"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be non-negative, got {getattr(self, name)!r}")
        for name in ("dt", "max_time", "learning_rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if self.eval_dt is not None and not (math.isfinite(self.eval_dt) and self.eval_dt > 0):
            raise ValueError(f"eval_dt must be positive and finite, got {self.eval_dt!r}")
        if not (0 < self.gamma <= 1):
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        if self.sensing not in SENSING_PRESETS:
            raise ValueError(f"sensing must be one of {SENSING_PRESETS}, got {self.sensing!r}")
        check_evader_body(self.evader_body)
        if self.evader_body != "velocity" and self.role != "evader":
            raise ValueError(
                f"evader_body {self.evader_body!r} is for evader training; an opponent evader's body mode is its own"
            )
        Shaping.of(self.shaping, self.params)  # a non-negative weight or "value" (raises otherwise)
        # the evaluation's regrets and the start pool need the game value: refuse before any training
        check_domain(self.params, "training (its regrets are against the game value)")
        if not self.start_radius_max > sp.START_RADIUS_FACTOR * self.params.l:
            raise ValueError(f"start_radius_max must exceed 1.05 l, got {self.start_radius_max!r}")
        if not self.net_arch or any(isinstance(w, bool) or int(w) != w or w < 1 for w in self.net_arch):
            raise ValueError(f"net_arch must be one or more positive layer widths, got {self.net_arch!r}")
        self._check_curriculum()
        check_symmetry(self.symmetry)
        self._check_observation()
        self._check_ent_coef()
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {FEATURES}, got {self.features!r}")
        if self.features == "cnn" and (self.pursuer_obs != "strip" or self.algo not in ("ppo", "a2c")):
            raise ValueError(
                "features 'cnn' is the strip pursuer's (pursuer_obs='strip') with PPO or A2C, "
                f"not pursuer_obs={self.pursuer_obs!r} with {self.algo}"
            )
        if self.target_kl is not None:
            if self.algo != "ppo":
                raise ValueError(f"target_kl is PPO's, not {self.algo}'s")
            if isinstance(self.target_kl, bool) or not (math.isfinite(self.target_kl) and self.target_kl > 0):
                raise ValueError(f"target_kl must be a positive number, got {self.target_kl!r}")
        if self.symmetry != "none" and self.role != "pursuer":
            raise ValueError(
                f"symmetry {self.symmetry!r} is the pursuer's (the law's mirror images); an evader trains with 'none'"
            )

    def _check_ent_coef(self) -> None:
        c = self.ent_coef
        if c is None:
            return
        if isinstance(c, str):
            if self.algo != "sac" or not (c == "auto" or c.startswith("auto_")):
                raise ValueError(f"ent_coef {c!r}: 'auto' / 'auto_X' is SAC's; give a number for {self.algo}")
            if c.startswith("auto_"):
                try:
                    ok = float(c[5:]) > 0
                except ValueError:
                    ok = False
                if not ok:
                    raise ValueError(f"ent_coef {c!r}: auto_X needs a positive initial value X")
            return
        if isinstance(c, bool) or not (math.isfinite(c) and c >= 0):
            raise ValueError(f"ent_coef must be a non-negative number, got {c!r}")
        if self.algo == "td3":
            raise ValueError("ent_coef: TD3 has no entropy term")

    def _check_observation(self) -> None:
        if self.pursuer_obs not in PURSUER_OBS:
            raise ValueError(f"pursuer_obs must be one of {PURSUER_OBS}, got {self.pursuer_obs!r}")
        if self.camera not in CAMERA_PRESETS:
            raise ValueError(f"camera must be one of {CAMERA_PRESETS}, got {self.camera!r}")
        if not isinstance(self.strip, StripCamera):
            raise ValueError(f"strip must be a StripCamera, got {self.strip!r}")
        if not (math.isfinite(self.pixel_noise) and self.pixel_noise >= 0):
            raise ValueError(f"pixel_noise must be a non-negative number of pixels, got {self.pixel_noise!r}")
        if self.pursuer_obs == "state":
            return
        if self.role != "pursuer":
            raise ValueError(f"pursuer_obs {self.pursuer_obs!r} is a learning pursuer's observation, not an evader's")
        if self.symmetry != "none":
            raise ValueError(
                f"symmetry {self.symmetry!r} folds the reduced state; a {self.pursuer_obs} pursuer trains with 'none'"
            )

    def _check_curriculum(self) -> None:
        if self.curriculum is None:
            return
        try:
            r0, r1, steps = self.curriculum
        except (TypeError, ValueError) as err:
            raise ValueError(f"curriculum must be (r0, r1, steps), got {self.curriculum!r}") from err
        r_min = sp.START_RADIUS_FACTOR * self.params.l
        if not (math.isfinite(r0) and math.isfinite(r1) and r_min < r0 <= r1 <= self.start_radius_max):
            raise ValueError(
                f"curriculum: need 1.05 l = {r_min:g} < r0 <= r1 <= start_radius_max = {self.start_radius_max:g}, "
                f"got r0 = {r0!r}, r1 = {r1!r}"
            )
        if isinstance(steps, bool) or int(steps) != steps or steps < 1:
            raise ValueError(f"curriculum: steps must be a positive integer, got {steps!r}")
        if self.start_pool:
            raise ValueError(f"curriculum and start_pool = {self.start_pool} exclude each other: choose one")
        if self.role == "evader" and self.opponent == "open-loop":
            raise ValueError("curriculum: the open-loop pursuer plans a fixed start pool; use start_pool instead")

    @property
    def evaluation_dt(self) -> float:
        return self.dt if self.eval_dt is None else float(self.eval_dt)

    @property
    def model_path(self) -> Path:
        return Path(self.out) / "model"


__all__ = ["ALGOS", "FEATURES", "SYMMETRIES", "VEC_ENV_KINDS", "TrainConfig"]
