"""Native vectorized envs: N games stepped at once as numpy arrays (Secs. 2-3), observing the state (or, for a
learning pursuer, its markers' exact bearings, `envs.bearings`, or the one-row strip image, `cameras.strip`).

The engine is `pursuit_env.game.engine.BatchGame`, `Game`'s step batched over N games. The fixed opponent is
a *batched policy* handed in by the caller (`BatchPolicy`: it acts on all N games at once), e.g.
`policies.batched.BatchFeedbackPursuer` (the Theorem 1 law) or `BatchRandomEvader`; the Gymnasium
`vector_entry_point`s of `PursuitEvasion/Evader-v0` and `Pursuer-v0` (`pursuit_env.registration`) resolve
the opponent's name.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import Camera, make_camera
from pursuit_env.cameras.strip import StripCamera, render_strip
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.bearings import exact_bearings_observation
from pursuit_env.envs.shaping import Shaping
from pursuit_env.game import partition
from pursuit_env.game.engine import BatchGame, parse_start, real_array
from pursuit_env.params import GameParams


@runtime_checkable
class BatchPolicy(Protocol):
    """A fixed opponent of N games at once: wheel speeds (pursuer) or reduced-frame velocities (evader), (N, 2).

    ``reset`` gets the env's one Generator at every env reset (draw from it, in order, for the stream to be
    reproducible), ``reset_games`` is called for the games that start anew, and ``act`` reads the games'
    arrays (`BatchGame`: ``q``, ``region``, ``pose``, ``t``, ``last_u``) without modifying them.
    """

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float, num_games: int) -> None: ...

    def reset_games(self, idx: np.ndarray) -> None: ...

    def act(self, games: BatchGame) -> np.ndarray: ...


def batch_opponent(opponent: Any, role: str) -> BatchPolicy:
    """The batched opponent: an instance, or one made by calling a factory (a class or a function)."""
    if isinstance(opponent, str):
        raise TypeError(
            f"{role} {opponent!r} is a name: the vector env takes a batched policy or a factory. Resolve names "
            f"with policies.registry.make_batch_{role}({opponent!r}), or use gymnasium.make_vec("
            f"'PursuitEvasion/...', {role}={opponent!r})"
        )
    made = opponent if isinstance(opponent, BatchPolicy) and not isinstance(opponent, type) else None
    if made is None and callable(opponent):
        made = opponent()
    if not isinstance(made, BatchPolicy) or isinstance(made, type):
        raise ValueError(
            f"{role} {opponent!r} is not a batched policy: it needs reset(params, rng, dt, num_games), "
            "reset_games(idx) and act(games)"
        )
    return made


def evader_vectors(
    q: np.ndarray,
    last_u: np.ndarray,
    t: np.ndarray,
    region: np.ndarray,
    params: GameParams,
    max_time: float,
    r: np.ndarray | None = None,
) -> np.ndarray:
    """`spaces.evader_vector_from_values` on arrays: (N, 9) float32 (fields `spaces.EVADER_OBS_FIELDS`);
    ``r`` is hypot(x, y) if the caller has it."""
    x, y = q[:, 0], q[:, 1]
    if r is None:
        r = np.hypot(x, y)
    safe = np.where(r > 0.0, r, 1.0)
    out = np.empty((len(q), sp.N_EVADER_OBS), dtype=np.float32)
    out[:, 0] = x
    out[:, 1] = y
    out[:, 2] = r
    out[:, 3] = np.where(r > 0.0, x / safe, 0.0)
    out[:, 4] = np.where(r > 0.0, y / safe, 1.0)
    vp = params.v_pursuer
    out[:, 5] = np.clip(0.5 * (last_u[:, 0] + last_u[:, 1]) / vp, -1.0, 1.0)
    out[:, 6] = np.clip((last_u[:, 1] - last_u[:, 0]) * 0.5 / vp, -1.0, 1.0)
    out[:, 7] = region == partition.REGION_ROTATE
    out[:, 8] = np.minimum(t / max_time, 1.0)
    return out


class _GameVectorEnv(VectorEnv):
    """N games as arrays, with NEXT_STEP autoreset (Gymnasium's default, documented in docs/envs.md)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    learner: str

    def __init__(
        self,
        num_envs: int,
        opponent: Any,
        *,
        params: GameParams | None,
        dt: float,
        max_time: float,
        start: Any,
        start_radius_max: float,
        shaping: float | str,
        render_mode: str | None,
    ) -> None:
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"the native vector env does not render (render_mode must be None), got {render_mode!r}")
        params = params if params is not None else GameParams()
        if not isinstance(params, GameParams):
            raise ValueError(f"params must be a GameParams, got {params!r}")
        self.opponent = batch_opponent(opponent, sp.opponent_role(self.learner))
        self.num_envs = int(num_envs)
        self.games = BatchGame(self.num_envs, params, dt, max_time)
        self.params = params
        self.dt = self.games.dt
        self.max_time = self.games.max_time
        self.shaping = Shaping.of(shaping, params)
        self.render_mode = None
        self.start = None if start is None else parse_start(start, self.params)
        self.start_radius_min = sp.START_RADIUS_FACTOR * self.params.l
        if not (math.isfinite(start_radius_max) and start_radius_max > self.start_radius_min):
            raise ValueError(f"start_radius_max must exceed 1.05 l = {self.start_radius_min}, got {start_radius_max!r}")
        self.start_radius_max = float(start_radius_max)
        if self.start is not None:
            self.start_radius_max = max(self.start_radius_max, float(np.hypot(*self.start)))
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self.rng: np.random.Generator | None = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    # The games' arrays, read-only views for callers (tests, adapters).
    @property
    def q(self) -> np.ndarray:
        return self.games.q

    @property
    def last_u(self) -> np.ndarray:
        return self.games.last_u

    @property
    def np_random(self) -> np.random.Generator:
        if self.rng is None:
            self.rng = np.random.default_rng()
        return self.rng

    def _starts(self, n: int, override: np.ndarray | None) -> np.ndarray:
        if override is not None:
            return np.broadcast_to(override, (n, 2)).copy()
        if self.start is not None:
            return np.broadcast_to(self.start, (n, 2)).copy()
        r0, r1 = self.start_radius_min, self.start_radius_max
        r = np.sqrt(self.rng.uniform(r0 * r0, r1 * r1, n))
        phi = self.rng.uniform(-np.pi, np.pi, n)
        return np.stack([r * np.sin(phi), r * np.cos(phi)], axis=-1)

    def _reset_games(self, idx: np.ndarray, override: np.ndarray | None = None) -> None:
        self.games.reset_games(idx, self._starts(len(idx), override))
        self.opponent.reset_games(idx)

    def reset_games(self, idx: np.ndarray) -> np.ndarray:
        """Reset the games `idx` (indices, or a boolean mask of shape (N,)) now, for a same-step autoreset
        adapter such as SB3's VecEnv, and return every game's observation; their pending NEXT_STEP autoreset
        is cancelled."""
        if not self._started:
            raise RuntimeError("reset_games() called before reset(): call reset() first")
        idx = np.asarray(idx)
        if idx.dtype == bool:
            if idx.shape != (self.num_envs,):
                raise ValueError(f"a boolean mask of games must have shape ({self.num_envs},), got {idx.shape}")
            idx = np.flatnonzero(idx)
        elif idx.size and idx.dtype.kind not in "iu":
            raise ValueError(f"reset_games takes game indices or a boolean mask, got dtype {idx.dtype.name}")
        idx = idx.astype(np.intp).reshape(-1)
        if idx.size and (idx.min() < -self.num_envs or idx.max() >= self.num_envs):
            raise ValueError(f"game indices must lie in [0, {self.num_envs}), got {idx.tolist()[:10]}")
        self._reset_games(idx)
        self._autoreset[idx] = False
        return self._observations()

    def _parse_override(self, options: dict[str, Any] | None) -> np.ndarray | None:
        if not options or options.get("start") is None:
            return None
        s = np.asarray(options["start"], dtype=float)
        rows = s.reshape(-1, 2) if s.ndim == 2 else s[None]
        if rows.shape not in ((1, 2), (self.num_envs, 2)):
            raise ValueError(f"options['start'] must have shape (2,) or ({self.num_envs}, 2), got {s.shape}")
        for row in rows:
            parse_start(row, self.params)
        if np.any(np.hypot(rows[:, 0], rows[:, 1]) > self.start_radius_max):
            raise ValueError(f"options['start'] lies beyond start_radius_max = {self.start_radius_max} m")
        return rows

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all N games; `seed` (re)seeds the one Generator, options may hold "start" (2,) or (N, 2)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        elif self.rng is None:
            self.rng = np.random.default_rng()
        override = self._parse_override(options)
        self.opponent.reset(self.params, self.rng, self.dt, self.num_envs)
        self._reset_games(np.arange(self.num_envs), override)
        self._autoreset[:] = False
        self._started = True
        return self._observations(), self._infos(np.zeros(self.num_envs, dtype=bool), np.full(self.num_envs, np.inf))

    def _set_spaces(self, observation: Any, action: Any) -> None:
        """The single-game spaces and their batched (N-game) versions."""
        self.single_observation_space = observation
        self.single_action_space = action
        self.observation_space = batch_space(observation, self.num_envs)
        self.action_space = batch_space(action, self.num_envs)

    def _actions(self, actions: Any) -> np.ndarray:
        a = real_array(actions, self.learner, "actions")
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"{self.learner}: actions must have shape ({self.num_envs}, 2), got {a.shape}")
        if not np.isfinite(a).all():
            bad = ~np.all(np.isfinite(a), axis=1)
            raise ValueError(
                f"{self.learner}: actions must be finite; sub-envs {np.flatnonzero(bad)[:10].tolist()} are not"
            )
        return a

    def _controls(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Wheel speeds (N, 2) and the evader's reduced-frame velocities (N, 2) for this step."""
        raise NotImplementedError

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("step() called before reset(): call reset() first")
        a = self._actions(actions)
        games = self.games
        resetting = self._autoreset
        u, v_red = self._controls(a)
        before = self.shaping.state_terms(games.q, self.params) if self.shaping.active else None
        reward, captured, truncated = games.advance(u, v_red, ~resetting)
        if self.shaping.active:
            reward = reward + self.shaping.bonus(before, self.shaping.state_terms(games.q, self.params), self.params)
        capture_time = np.where(captured, games.t, np.inf)
        if np.any(resetting):
            idx = np.flatnonzero(resetting)
            self._reset_games(idx)
            reward[idx] = 0.0
            captured[idx] = False
            truncated[idx] = False
        self._autoreset = captured | truncated
        sign = 1.0 if self.learner == sp.EVADER else -1.0
        return self._observations(), sign * reward, captured, truncated, self._infos(captured | truncated, capture_time)

    def _observations(self) -> np.ndarray:
        raise NotImplementedError

    def _infos(self, ended: np.ndarray, capture_time: np.ndarray) -> dict[str, Any]:
        every = np.ones(self.num_envs, dtype=bool)
        games = self.games
        return {
            "reduced_state": games.q.copy(),
            "_reduced_state": every,
            "region": games.region.copy(),
            "_region": every.copy(),
            "time": games.t.copy(),
            "_time": every.copy(),
            "capture_time": np.where(ended, capture_time, np.inf),
            "_capture_time": ended.copy(),
        }

    def close_extras(self, **kwargs: Any) -> None:
        pass


class EvaderVectorEnv(_GameVectorEnv):
    """N learning evaders against a fixed batched pursuer, as arrays (vector `PursuitEvasion/Evader-v0`).

    ## Spaces
    `single_observation_space` and `single_action_space` are `EvaderEnv`'s: the (9,) float32 vector of
    `spaces.EVADER_OBS_FIELDS`, and Box(-1, 1, (2,)) (velocity / Ve in the reduced frame, clipped to the
    unit disc). Observations (N, 9), actions (N, 2), rewards (N,) = the time survived in the step.

    ## Opponent
    `pursuer`: a `BatchPolicy` (or a factory) returning wheel speeds (N, 2), clipped to [-Vp, Vp]; the
    registered id plays `policies.batched.BatchFeedbackPursuer` (Theorem 1; its dispersal-surface coin flips
    come from the env's one Generator), so episodes follow the same distribution as EvaderEnv's but not the
    same random stream.

    ## Autoreset
    `AutoresetMode.NEXT_STEP`: when game i terminates (capture) or truncates (max_time) at step t, the
    step t + 1 ignores its action, resets it (new random start) and returns its first observation with
    reward 0 and terminated = truncated = False.

    ## Info
    Arrays over the N games: `reduced_state` (N, 2) float64, `region` (N,) int8 codes
    (`partition.REGION_NAMES`), `time`, and `capture_time` (+inf unless captured, as the single envs') masked by
    `_capture_time` (True where the game ended at this step), Gymnasium's vector info convention.

    ## Differences from EvaderEnv
    There is no camera, so no evader body heading and no rendering.
    """

    learner = sp.EVADER

    def __init__(
        self,
        num_envs: int,
        pursuer: Any,
        *,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float | str = 0.0,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(
            num_envs,
            pursuer,
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            shaping=shaping,
            render_mode=render_mode,
        )
        self._set_spaces(
            sp.evader_observation_space(self.params, self.max_time, self.start_radius_max), sp.evader_action_space()
        )

    def _controls(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vp, ve = self.params.v_pursuer, self.params.v_evader
        u = np.clip(self.opponent.act(self.games), -vp, vp)
        v = a * ve
        n = np.hypot(v[:, 0], v[:, 1])
        over = np.flatnonzero(n > ve)
        v[over] *= (ve / n[over])[:, None]  # spaces.evader_action_to_velocity: onto the disc of radius Ve
        return u, v

    def _observations(self) -> np.ndarray:
        g = self.games
        return evader_vectors(g.q, g.last_u, g.t, g.region, self.params, self.max_time, g.r)


class PursuerVectorEnv(_GameVectorEnv):
    """N learning pursuers against a fixed batched evader (vector `Pursuer-v0`, `PursuerBearings-v0`).

    ## Spaces
    Observations of `pursuer_obs`:
      - `"state"` (default): `PursuerEnv(pursuer_obs="state")`'s, (N, 2) float32 reduced states;
      - `"bearings"`: `PursuerEnv(pursuer_obs="bearings")`'s layout, (N, 3M) float32 (per marker: sin t, cos t,
        detected), from the exact projections of the M markers of the default `MarkerPattern` through
        ``camera`` (`envs.bearings`: the "paper" preset's point features, no render and no detector), with
        ``pixel_noise`` px of Gaussian noise per marker drawn from the env's one Generator. The evader's body
        follows its velocity (`BatchGame.heading`); no self-occlusion (as the "ideal" world);
      - `"strip"`: the one-row panoramic image of ``strip`` (`cameras.strip.render_strip`, the same renderer
        as `PursuerEnv(pursuer_obs="strip")`'s), (N, 3 W) float32.
    Actions (N, 2) wheel speeds in [-Vp, Vp] (clipped), rewards (N,) = minus the time elapsed in the step.

    ## Opponent
    `evader`: a `BatchPolicy` (or a factory) returning reduced-frame velocities (N, 2), clipped to the disc
    of radius Ve; the registered id plays `policies.batched.BatchRandomEvader` (`RandomEvader`'s law on
    arrays, drawn from the env's one Generator).

    ## Autoreset and Info
    As `EvaderVectorEnv` (NEXT_STEP).
    """

    learner = sp.PURSUER

    def __init__(
        self,
        num_envs: int,
        evader: Any,
        *,
        pursuer_obs: str = "state",
        camera: str | Camera = "conventional",
        pixel_noise: float = 0.0,
        strip: StripCamera | None = None,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float | str = 0.0,
        render_mode: str | None = None,
    ) -> None:
        if pursuer_obs not in ("state", "bearings", "strip"):
            raise ValueError(
                "the native vector env observes the state, the markers' bearings or the one-row strip image, "
                f"got pursuer_obs={pursuer_obs!r}"
            )
        if strip is not None and not isinstance(strip, StripCamera):
            raise ValueError(f"strip must be a StripCamera or None, got {strip!r}")
        if isinstance(pixel_noise, bool) or not (
            isinstance(pixel_noise, (int, float)) and math.isfinite(pixel_noise) and pixel_noise >= 0.0
        ):
            raise ValueError(f"pixel_noise must be a non-negative number of pixels, got {pixel_noise!r}")
        super().__init__(
            num_envs,
            evader,
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            shaping=shaping,
            render_mode=render_mode,
        )
        self.pursuer_obs = pursuer_obs
        self.camera = make_camera(camera)
        self.pattern = MarkerPattern()
        self.pixel_noise = float(pixel_noise)
        self.strip = strip if strip is not None else StripCamera()
        if pursuer_obs == "bearings":
            observation = sp.bearings_space(self.pattern.n_markers)
        elif pursuer_obs == "strip":
            observation = sp.strip_space(self.strip)
        else:
            observation = sp.pursuer_state_space(self.params, self.max_time, self.start_radius_max)
        self._set_spaces(observation, sp.pursuer_action_space(self.params))

    def _controls(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vp, ve = self.params.v_pursuer, self.params.v_evader
        u = np.clip(a, -vp, vp)
        v = self.opponent.act(self.games)
        n = np.hypot(v[:, 0], v[:, 1])
        over = n > ve * (1.0 + 1e-12)
        if np.any(over):
            v = np.where(over[:, None], v * (ve / np.where(over, n, 1.0))[:, None], v)
        return u, v

    def _observations(self) -> np.ndarray:
        games = self.games
        if self.pursuer_obs == "state":
            return games.q.astype(np.float32)
        body = games.heading - games.pose[:, 2]  # the evader's body heading relative to the pursuer's
        if self.pursuer_obs == "strip":
            return render_strip(self.strip, self.pattern, games.q, body, self.rng)
        return exact_bearings_observation(self.camera, self.pattern, games.q, body, self.pixel_noise, self.rng)
