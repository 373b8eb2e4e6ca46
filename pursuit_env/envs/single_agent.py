"""Gymnasium single-agent views of the game: the learning evader vs a fixed pursuer, and vice versa.

Both run the same `PursuitGame` engine as the parallel env, with the other player a policy of `policies/`
driven exactly as `pursuit_env.game.simulate` drives it, so a fixed start and a seed reproduce
`simulate(pursuer, evader, start, seed=seed)`'s episode.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from pursuit_env.cameras import Camera, ImageNoise, MarkerPattern
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.pursuit_parallel import (
    RENDER_MODES,
    GameRendering,
    HumanWindow,
    PursuitGame,
    check_render_mode,
)
from pursuit_env.game.simulate import validate_evader_velocity, validate_wheel_speeds
from pursuit_env.params import GameParams


def _policy(policy: Any, role: str) -> Any:
    """A policy instance, or one built from a ``policies.registry`` spec such as ``"feedback"``,
    ``"visual-omni"``, ``"straight:1.57"`` or ``"model:PATH"``."""
    if isinstance(policy, str):
        from policies.registry import make_evader, make_pursuer

        return make_pursuer(policy) if role == "pursuer" else make_evader(policy)
    if not (callable(getattr(policy, "reset", None)) and callable(getattr(policy, "act", None))):
        raise ValueError(f"{role} {policy!r} is not a policy: it needs reset(params, rng, dt) and act(observation)")
    return policy


class _SingleAgentEnv(GameRendering, gym.Env):
    """Common parts: the engine, seeding, rendering and the step guard."""

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 100}

    def _setup(self, game: PursuitGame, render_mode: str | None, render_partition: bool) -> None:
        check_render_mode(render_mode)
        self.game = game
        self.game.keep_trails = render_mode is not None
        self.render_mode = render_mode
        self.render_partition = bool(render_partition)
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / game.dt))}
        self._window: HumanWindow | None = None

    @property
    def params(self) -> GameParams:
        return self.game.params

    def _reset_game(self, seed: int | None, options: dict[str, Any] | None) -> None:
        self.game.reset(seed, options)
        self._np_random = self.game.rng  # `env.np_random` is the game's generator
        self._np_random_seed = seed if seed is not None else getattr(self, "_np_random_seed", None)

    def _warn(self, message: str) -> None:
        gym.logger.warn(message)

    def _reward(self, step: float, r_before: float) -> float:
        """Evader's reward: the time survived plus the optional potential-based distance shaping."""
        if self.game.shaping:
            step += self.game.shaping * (self.game.distance() - r_before) / self.game.params.v_pursuer
        return step


class EvaderEnv(_SingleAgentEnv):
    """The learning evader against a fixed pursuer (default: the paper's Theorem 1 feedback law).

    ## Description
    The game of `PursuitEvasionEnv` (Secs. 2-4) from the evader's side: the pursuer is a policy of
    `policies/` (`pursuer="feedback"` (FeedbackPursuer, default), `"pure-pursuit"`, `"open-loop"`, or any
    instance). It receives what its `observation_kind` asks for, as in `simulate`: the float64 reduced state
    for "state", the camera image for "image" (rendered with the policy's own `sensor` if it has one, else
    with this env's camera, pattern and noise), the bearings array for "bearings".

    ## Action Space
    `Box(-1, 1, (2,), float32)`: the evader's velocity / Ve in the pursuer's reduced frame (x right,
    y forward) at the start of the step, clipped to the unit disc, held constant in the world over the step.
    Non-finite or wrongly shaped actions raise ValueError naming `evader_0`.

    ## Observation Space
    `Box((9,), float32)`, fields `spaces.EVADER_OBS_FIELDS`: x, y, r, sin(phi), cos(phi), the pursuer's last
    nu/Vp and omega/(Vp/b), 1.0 in R_R else 0.0, elapsed time / max_time (`evader_observation_vector`).

    ## Rewards
    dt per step survived (on the capturing step the exact time until capture), plus the optional
    potential-based shaping `shaping * (r' - r)/Vp` (off by default). The return is the survival time.

    ## Starting State, Episode End, Info, Determinism
    As `PursuitEvasionEnv`: random start with 1.05 l <= r <= start_radius_max (or `start`, or
    `reset(options={"start": (x, y)})`); terminated at capture, truncated at max_time; info holds
    `reduced_state`, `region`, `time` and at the end `captured`, `capture_time`; same seed, same episode.

    ## Arguments
    `pursuer`, `camera`, `evader_body`, `noise`, `pattern`, `params`, `dt` (0.01), `max_time` (20),
    `start`, `start_radius_max` (5), `shaping` (0), `render_mode`, `render_partition`.

    ## Version History
    * v0: initial version.
    """

    def __init__(
        self,
        pursuer: Any = "feedback",
        *,
        camera: str | Camera = "conventional",
        evader_body: str = "velocity",
        noise: ImageNoise | None = None,
        pattern: MarkerPattern | None = None,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float = 0.0,
        render_mode: str | None = None,
        render_partition: bool = True,
    ) -> None:
        self.pursuer = _policy(pursuer, "pursuer")
        kind = getattr(self.pursuer, "observation_kind", "state")
        if kind not in sp.PURSUER_OBS_KINDS:
            raise ValueError(f"pursuer.observation_kind must be one of {sp.PURSUER_OBS_KINDS}, got {kind!r}")
        sensor = getattr(self.pursuer, "sensor", None) if kind == "image" else None
        game = PursuitGame(
            pursuer_obs=kind,
            camera=getattr(sensor, "camera", camera),
            evader_body=evader_body,
            noise=noise,
            pattern=getattr(sensor, "pattern", pattern),
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            shaping=shaping,
        )
        if sensor is not None:
            game.sensor = sensor
        self._setup(game, render_mode, render_partition)
        self.observation_space = game.evader_observation_space()
        self.action_space = sp.evader_action_space()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        self._reset_game(seed, options)
        self.pursuer.reset(self.game.params, self.game.p_rng, self.game.dt)
        if self.render_mode == "human":
            self.render()
        return self.game.evader_vector(), self.game.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        game = self.game
        game.check_can_step()
        v = sp.evader_action_to_velocity(action, game.params, sp.EVADER)
        if game.pursuer_obs == "state":
            pursuer_obs: Any = np.array(game.q)
        else:
            pursuer_obs = game.pursuer_observation()
        u = validate_wheel_speeds(self.pursuer.act(pursuer_obs), game.params, "pursuer policy")
        r_before = game.distance() if game.shaping else 0.0
        reward = self._reward(game.step(u, v), r_before)
        if self.render_mode == "human":
            self.render()
        return game.evader_vector(), reward, game.captured, game.truncated, game.info()


class PursuerEnv(_SingleAgentEnv):
    """The learning pursuer against a fixed evader (default: the unpredictable RandomEvader).

    ## Description
    The game of `PursuitEvasionEnv` (Secs. 2-4) from the pursuer's side, the evader being a policy of
    `policies/` (`evader="random"` (RandomEvader, default), `"optimal"` (Isaacs' optimal evader),
    `"straight"`, or any instance) acting on `simulate`'s evader dict.

    ## Action Space
    `Box([-Vp, -Vp], [Vp, Vp], float32)`: wheel speeds (u1, u2) = (left, right) (Eq. 3), clipped to
    [-Vp, Vp]. Non-finite or wrongly shaped actions raise ValueError naming `pursuer_0`.

    ## Observation Space
    By `pursuer_obs`: `"state"` (default; the reduced state (x, y), `Box((2,), float32)`), `"image"` (the
    camera image, `Box(0, 255, (H, W, 3), uint8)`, BGR), `"bearings"` (`Box(-1, 1, (27,), float32)`:
    sin t, cos t, detected per marker).

    ## Rewards
    -dt per step until capture (on the capturing step minus the exact time until capture), minus the
    optional shaping `shaping * (r' - r)/Vp`. The return is minus the capture time.

    ## Starting State, Episode End, Info, Determinism
    As `EvaderEnv`.

    ## Arguments
    `evader`, `pursuer_obs`, `camera`, `evader_body`, `noise`, `pattern`, `params`, `dt`, `max_time`,
    `start`, `start_radius_max`, `shaping`, `render_mode`, `render_partition`.

    ## Version History
    * v0: initial version.
    """

    def __init__(
        self,
        evader: Any = "random",
        *,
        pursuer_obs: str = "state",
        camera: str | Camera = "conventional",
        evader_body: str = "velocity",
        noise: ImageNoise | None = None,
        pattern: MarkerPattern | None = None,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float = 0.0,
        render_mode: str | None = None,
        render_partition: bool = True,
    ) -> None:
        self.evader = _policy(evader, "evader")
        game = PursuitGame(
            pursuer_obs=pursuer_obs,
            camera=camera,
            evader_body=evader_body,
            noise=noise,
            pattern=pattern,
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            shaping=shaping,
        )
        self._setup(game, render_mode, render_partition)
        self.observation_space = game.pursuer_observation_space()
        self.action_space = sp.pursuer_action_space(game.params)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        self._reset_game(seed, options)
        self.evader.reset(self.game.params, self.game.e_rng, self.game.dt)
        obs = self.game.pursuer_observation()
        if self.render_mode == "human":
            self.render()
        return obs, self.game.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        game = self.game
        game.check_can_step()
        u = validate_wheel_speeds(action, game.params, sp.PURSUER)
        v = validate_evader_velocity(self.evader.act(game.evader_policy_observation()), game.params, "evader policy")
        r_before = game.distance() if game.shaping else 0.0
        reward = -self._reward(game.step(u, v), r_before)
        obs = game.pursuer_observation()
        if self.render_mode == "human":
            self.render()
        return obs, reward, game.captured, game.truncated, game.info()


__all__ = ["EvaderEnv", "PursuerEnv"]
