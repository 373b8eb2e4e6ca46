"""Native vectorized envs: N state-observation games stepped at once as numpy arrays (Secs. 2-3).

`EvaderVectorEnv` is the `vector_entry_point` of `PursuitEvasion/Evader-v0`: N learning evaders against
the Theorem 1 feedback pursuer, vectorized through `policies.pursuers.feedback_wheel_speeds`.
`PursuerVectorEnv` (for `PursuitEvasion/Pursuer-v0`) is N learning pursuers against a vectorized copy of
`RandomEvader`. The physics is `simulate`'s (exact zero-order-hold arcs, capture at its exact time via
`kinematics.first_capture_time`), on arrays.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pursuit_env.envs import spaces as sp
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.law import feedback_wheel_speeds
from pursuit_env.game.simulate import parse_start
from pursuit_env.params import GameParams


def evader_vectors(
    q: np.ndarray, last_u: np.ndarray, t: np.ndarray, region: np.ndarray, params: GameParams, max_time: float
) -> np.ndarray:
    """`spaces.evader_vector_from_values` on arrays: (N, 9) float32 (fields `spaces.EVADER_OBS_FIELDS`)."""
    x, y = q[:, 0], q[:, 1]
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
        *,
        params: GameParams | None,
        dt: float,
        max_time: float,
        start: Any,
        start_radius_max: float,
        shaping: float,
        render_mode: str | None,
    ) -> None:
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"the native vector env does not render (render_mode must be None), got {render_mode!r}")
        self.params = params if params is not None else GameParams()
        if not isinstance(self.params, GameParams):
            raise ValueError(f"params must be a GameParams, got {params!r}")
        if isinstance(dt, bool) or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
        if isinstance(max_time, bool) or not (math.isfinite(max_time) and max_time > 0):
            raise ValueError(f"max_time must be positive and finite, got {max_time!r}")
        if not (math.isfinite(shaping) and shaping >= 0):
            raise ValueError(f"shaping must be a non-negative finite weight, got {shaping!r}")
        self.num_envs = int(num_envs)
        self.dt = float(dt)
        self.max_time = float(max_time)
        self.shaping = float(shaping)
        self.render_mode = None
        self.start = None if start is None else parse_start(start, self.params)
        self.start_radius_min = sp.START_RADIUS_FACTOR * self.params.l
        if not (math.isfinite(start_radius_max) and start_radius_max > self.start_radius_min):
            raise ValueError(f"start_radius_max must exceed 1.05 l = {self.start_radius_min}, got {start_radius_max!r}")
        self.start_radius_max = float(start_radius_max)
        if self.start is not None:
            self.start_radius_max = max(self.start_radius_max, float(np.hypot(*self.start)))
        self.n_max = int(np.ceil(self.max_time / self.dt - 1e-9))
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self.rng: np.random.Generator | None = None
        N = self.num_envs
        self.pose = np.zeros((N, 3))
        self.evader = np.zeros((N, 2))
        self.q = np.zeros((N, 2))
        self.t = np.zeros(N)
        self.k = np.zeros(N, dtype=np.int64)
        self.last_u = np.zeros((N, 2))
        self.region = np.zeros(N, dtype=np.int8)
        self._autoreset = np.zeros(N, dtype=bool)
        self._started = False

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
        n = len(idx)
        q0 = self._starts(n, override)
        self.pose[idx] = (0.0, 0.0, np.pi / 2)
        self.evader[idx] = q0
        self.q[idx] = kin.world_to_reduced(self.pose[idx], q0)
        self.region[idx] = partition.classify(self.q[idx], self.params)
        self.t[idx] = 0.0
        self.k[idx] = 0
        self.last_u[idx] = 0.0
        self._reset_opponent(idx)

    def _reset_opponent(self, idx: np.ndarray) -> None:
        pass

    def reset_games(self, idx: np.ndarray) -> np.ndarray:
        """Reset the games `idx` now (for a same-step autoreset adapter, e.g. SB3's VecEnv) and return
        every game's observation; their pending NEXT_STEP autoreset is cancelled."""
        if not self._started:
            raise RuntimeError("reset_games() called before reset(): call reset() first")
        idx = np.asarray(idx, dtype=np.intp).reshape(-1)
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
        self._reset_games(np.arange(self.num_envs), override)
        self._autoreset[:] = False
        self._started = True
        return self._observations(), self._infos(np.zeros(self.num_envs, dtype=bool), np.full(self.num_envs, np.nan))

    def _set_spaces(self, observation: Any, action: Any) -> None:
        """The single-game spaces and their batched (N-game) versions."""
        self.single_observation_space = observation
        self.single_action_space = action
        self.observation_space = batch_space(observation, self.num_envs)
        self.action_space = batch_space(action, self.num_envs)

    def _actions(self, actions: Any) -> np.ndarray:
        a = np.asarray(actions, dtype=float)
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"{self.learner}: actions must have shape ({self.num_envs}, 2), got {a.shape}")
        bad = ~np.all(np.isfinite(a), axis=1)
        if np.any(bad):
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
        params = self.params
        resetting = self._autoreset
        u, v_red = self._controls(a)
        v_world = kin.reduced_vector_to_world(self.pose[:, 2], v_red)
        nu, omega = kin.wheel_speeds_to_twist(u, params.b)
        duration = np.minimum(self.dt, self.max_time - self.t)
        d0 = np.hypot(self.evader[:, 0] - self.pose[:, 0], self.evader[:, 1] - self.pose[:, 1])
        speed = np.abs(nu) + np.hypot(v_world[:, 0], v_world[:, 1])
        step = duration.copy()
        captured = np.zeros(self.num_envs, dtype=bool)
        near = np.flatnonzero(~resetting & (d0 - speed * duration <= params.l * (1.0 + 1e-9)))
        if near.size:
            # first_capture_time takes one step length: group the near games by theirs (dt, or the remainder).
            for d in np.unique(duration[near]):
                g = near[duration[near] == d]
                tc = kin.first_capture_time(
                    self.pose[g], nu[g], omega[g], self.evader[g], v_world[g], float(d), params.l
                )
                hit = np.isfinite(tc)
                step[g[hit]] = tc[hit]
                captured[g[hit]] = True
        r_before = d0
        self.pose = kin.ddr_pose_after(self.pose, nu, omega, step)
        self.evader = self.evader + v_world * step[:, None]
        self.t = self.t + step
        self.k += 1
        self.last_u = u
        self.q = kin.world_to_reduced(self.pose, self.evader)
        self.region = partition.classify(self.q, params)
        self.region[captured] = partition.REGION_CAPTURED  # r may round a hair above l at the crossing
        truncated = ~captured & (self.k >= self.n_max)
        reward = step
        if self.shaping:
            reward = reward + self.shaping * (np.hypot(self.q[:, 0], self.q[:, 1]) - r_before) / params.v_pursuer
        capture_time = np.where(captured, self.t, np.nan)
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
        return {
            "reduced_state": self.q.copy(),
            "_reduced_state": every,
            "region": self.region.copy(),
            "_region": every.copy(),
            "time": self.t.copy(),
            "_time": every.copy(),
            "capture_time": np.where(ended, capture_time, np.nan),
            "_capture_time": ended.copy(),
        }

    def close_extras(self, **kwargs: Any) -> None:
        pass


class EvaderVectorEnv(_GameVectorEnv):
    """N learning evaders against the Theorem 1 feedback pursuer, as arrays (vector `PursuitEvasion/Evader-v0`).

    ## Spaces
    `single_observation_space` and `single_action_space` are `EvaderEnv`'s: the (9,) float32 vector of
    `spaces.EVADER_OBS_FIELDS`, and Box(-1, 1, (2,)) (velocity / Ve in the reduced frame, clipped to the
    unit disc). Observations (N, 9), actions (N, 2), rewards (N,) = the time survived in the step.

    ## Autoreset
    `AutoresetMode.NEXT_STEP`: when game i terminates (capture) or truncates (max_time) at step t, the
    step t + 1 ignores its action, resets it (new random start) and returns its first observation with
    reward 0 and terminated = truncated = False.

    ## Info
    Arrays over the N games: `reduced_state` (N, 2) float64, `region` (N,) int8 codes
    (`partition.REGION_NAMES`), `time`, and `capture_time` (NaN unless captured) masked by
    `_capture_time` (True where the game ended at this step), Gymnasium's vector info convention.

    ## Differences from EvaderEnv
    The pursuer is the vectorized feedback law (its dispersal-surface coin flips come from the env's one
    Generator), so episodes follow the same distribution as EvaderEnv's but not the same random stream.
    There is no camera, so no evader body heading and no rendering.
    """

    learner = sp.EVADER

    def __init__(
        self,
        num_envs: int = 1,
        *,
        pursuer: str = "feedback",
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float = 0.0,
        render_mode: str | None = None,
    ) -> None:
        if pursuer != "feedback":
            raise ValueError(f"the native vector env plays only the 'feedback' pursuer, got {pursuer!r}")
        super().__init__(
            num_envs,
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
        q = self.q
        sign: np.ndarray | float = 1.0
        on_ds = q[:, 1] == 0.0
        if np.any(on_ds):  # FeedbackPursuer's coin flip on the dispersal surface
            sign = np.ones(self.num_envs)
            sign[on_ds] = np.where(self.rng.random(int(on_ds.sum())) < 0.5, 1.0, -1.0)
        u = feedback_wheel_speeds(q, self.params, self.dt, sign)
        ve = self.params.v_evader
        v = a * ve
        n = np.hypot(v[:, 0], v[:, 1])
        v = np.where((n > ve)[:, None], v * (ve / np.where(n > 0, n, 1.0))[:, None], v)
        return u, v

    def _observations(self) -> np.ndarray:
        return evader_vectors(self.q, self.last_u, self.t, self.region, self.params, self.max_time)


class PursuerVectorEnv(_GameVectorEnv):
    """N learning pursuers (state observations) against a vectorized RandomEvader (vector `Pursuer-v0`).

    ## Spaces
    `PursuerEnv(pursuer_obs="state")`'s: observations (N, 2) float32 reduced states, actions (N, 2) wheel
    speeds in [-Vp, Vp] (clipped), rewards (N,) = minus the time elapsed in the step.

    ## Opponent
    `RandomEvader`'s law on arrays: piecewise-constant world velocities, each segment U(0.3, 1.5) s long
    with a uniform heading and speed U(0.3, 1) Ve, drawn from the env's one Generator.

    ## Autoreset and Info
    As `EvaderVectorEnv` (NEXT_STEP).
    """

    learner = sp.PURSUER

    def __init__(
        self,
        num_envs: int = 1,
        *,
        evader: str = "random",
        pursuer_obs: str = "state",
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float = 0.0,
        render_mode: str | None = None,
    ) -> None:
        if evader != "random":
            raise ValueError(f"the native vector env plays only the 'random' evader, got {evader!r}")
        if pursuer_obs != "state":
            raise ValueError(f"the native vector env has state observations only, got pursuer_obs={pursuer_obs!r}")
        super().__init__(
            num_envs,
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            shaping=shaping,
            render_mode=render_mode,
        )
        self._set_spaces(
            sp.pursuer_state_space(self.params, self.max_time, self.start_radius_max),
            sp.pursuer_action_space(self.params),
        )
        self._until = np.full(self.num_envs, -1.0)
        self._velocity = np.zeros((self.num_envs, 2))

    def _reset_opponent(self, idx: np.ndarray) -> None:
        self._until[idx] = -1.0
        self._velocity[idx] = 0.0

    def _controls(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vp = self.params.v_pursuer
        u = np.clip(a, -vp, vp)
        renew = np.flatnonzero(self.t >= self._until)
        if renew.size:
            n = renew.size
            self._until[renew] = self.t[renew] + self.rng.uniform(0.3, 1.5, n)
            heading = self.rng.uniform(-np.pi, np.pi, n)
            speed = self.params.v_evader * self.rng.uniform(0.3, 1.0, n)
            self._velocity[renew] = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        return u, kin.world_vector_to_reduced(self.pose[:, 2], self._velocity)

    def _observations(self) -> np.ndarray:
        return self.q.astype(np.float32)


def make_evader_vector_env(num_envs: int = 1, **kwargs: Any) -> EvaderVectorEnv:
    """`vector_entry_point` of PursuitEvasion/Evader-v0."""
    return EvaderVectorEnv(num_envs, **kwargs)


def make_pursuer_vector_env(num_envs: int = 1, **kwargs: Any) -> PursuerVectorEnv:
    """`vector_entry_point` of PursuitEvasion/Pursuer-v0."""
    return PursuerVectorEnv(num_envs, **kwargs)
