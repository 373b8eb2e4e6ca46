"""The one game engine: exact zero-order-hold steps with continuous-time capture (Secs. 2-3, Eqs. 1-3).

`Game` is one game's state on plain floats, stepped by `zoh_step`; `simulate`, the PettingZoo parallel env and
the Gymnasium single-agent envs all drive it. `BatchGame` is the same state and step over N games as numpy
arrays (`zoh_step_batch`), the engine of the native vector env; the two are tested equal on the same controls.

One step, the same in both: the DDR moves on its exact arc at constant (nu, omega) (Eq. 3), the evader on a
straight segment at its reduced-frame velocity rotated into the world at the start of the step; if the
distance reaches l during the step, the step stops at the exact crossing (`kinematics.capture_time_floats`);
the evader's body heading then follows its mode; the time limit truncates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.params import GameParams, real_number

EVADER_BODY_MODES = ("fixed", "velocity", "facing", "controlled")
"""How the evader's body (its marker pattern) turns: fixed, along its velocity, facing the pursuer, or
"controlled": turned by the evader's own action at up to `MAX_BODY_RATE` (an attack on the pursuer's camera)."""

MAX_BODY_RATE = math.pi
"""Fastest turn of the evader's body in "controlled" mode (rad/s): half a turn per second, a brisk turn of an
omnidirectional robot's chassis. The evader's third action component in [-1, 1] is its rate over this."""

START_POSE = (0.0, 0.0, math.pi / 2)
"""The pursuer's pose at t = 0: the world origin facing +y, so world and reduced coordinates agree."""

MAX_STEPS = 10**12
"""The most steps a game may last (max_time / dt): beyond it dt is too small to mean anything."""

CAPTURE_MARGIN = 1e-9
"""Relative slack of the triangle-inequality test that decides whether a step can end in capture."""


# --- inputs ---------------------------------------------------------------------------------------------


def real_array(value: Any, who: str, what: str) -> np.ndarray:
    """``value`` as a float array if it holds real numbers (ints or floats; not bools, complex, strings)."""
    a = np.asarray(value)
    if a.dtype.kind not in "iuf":
        raise ValueError(f"{who}: {what} must be real numbers, got dtype {a.dtype.name}: {value!r}")
    return a.astype(float, copy=False)


def check_time_step(dt: Any, max_time: Any) -> tuple[float, float]:
    """dt and max_time as floats: positive, finite, and at most `MAX_STEPS` steps of dt in max_time."""
    dt = real_number(dt, "dt", ValueError)
    max_time = real_number(max_time, "max_time", ValueError)
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive and finite, got {dt!r}")
    if not (math.isfinite(max_time) and max_time > 0):
        raise ValueError(f"max_time must be positive and finite, got {max_time!r}")
    if not max_time / dt <= MAX_STEPS:
        raise ValueError(f"dt = {dt!r} is too small for max_time = {max_time!r}: more than {MAX_STEPS:.0e} steps")
    return dt, max_time


def validate_wheel_speeds(u: Any, params: GameParams, who: str = "pursuer") -> np.ndarray:
    """Check type, shape and finiteness of wheel speeds and clip them to [-Vp, Vp] (Eq. 3's box)."""
    a = real_array(u, who, "wheel speeds")
    if a.shape != (2,):
        raise ValueError(f"{who}: wheel speeds must have shape (2,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who}: wheel speeds must be finite, got {a.tolist()}")
    return np.clip(a, -params.v_pursuer, params.v_pursuer)


def validate_evader_velocity(v: Any, params: GameParams, who: str = "evader") -> np.ndarray:
    """Check type, shape and finiteness of an evader velocity and clip it to the disc of radius Ve."""
    a = real_array(v, who, "velocity")
    if a.shape != (2,):
        raise ValueError(f"{who}: velocity must have shape (2,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who}: velocity must be finite, got {a.tolist()}")
    n = float(np.hypot(a[0], a[1]))
    if n > params.v_evader:
        a = a * (params.v_evader / n)
    return a


def parse_start(start: Any, params: GameParams) -> np.ndarray:
    """The evader's reduced-space start (x, y): finite, shape (2,), outside the capture circle."""
    s = np.asarray(start, dtype=float)
    if s.shape != (2,) or not np.all(np.isfinite(s)):
        raise ValueError(f"start must be a finite (x, y) pair, got {start!r}")
    if np.hypot(*s) < params.l:
        raise ValueError(f"start {tuple(s)} is already inside the capture circle (r < l = {params.l})")
    return s


def evader_observation(pose: np.ndarray, evader: np.ndarray, t: float, last_u: np.ndarray, dt: float) -> dict[str, Any]:
    """The dict every evader policy receives (docs/conventions.md)."""
    return {
        "reduced_state": kin.world_to_reduced(pose, evader),
        "pursuer_pose": pose.copy(),
        "evader_position": evader.copy(),
        "time": t,
        "last_wheel_speeds": last_u.copy(),
        "dt": dt,
    }


def check_evader_body(mode: str) -> str:
    if mode not in EVADER_BODY_MODES:
        raise ValueError(f"evader_body must be one of {EVADER_BODY_MODES}, got {mode!r}")
    return mode


def step_count(max_time: float, dt: float) -> int:
    """Number of steps of a game that lasts max_time: the last one is shortened to end at max_time."""
    return int(np.ceil(max_time / dt - 1e-9))


# --- the step on plain floats ---------------------------------------------------------------------------


def world_to_reduced_floats(pose: tuple[float, float, float], evader: tuple[float, float]) -> tuple[float, float]:
    """Eq. 1 on plain floats (see `kinematics.world_to_reduced`)."""
    dx, dy = evader[0] - pose[0], evader[1] - pose[1]
    s, c = math.sin(pose[2]), math.cos(pose[2])
    return dx * s - dy * c, dx * c + dy * s


def zoh_step(
    pose: tuple[float, float, float],
    evader: tuple[float, float],
    wheel_speeds: tuple[float, float],
    velocity_reduced: tuple[float, float],
    duration: float,
    params: GameParams,
) -> tuple[tuple[float, float, float], tuple[float, float], tuple[float, float], float, bool]:
    """One zero-order-hold step on plain floats: (pose', evader', v_world, time taken, captured).

    `kinematics.capture_time_floats` runs only when the triangle inequality d(t) >= d0 - (|nu| + |v|) t allows
    a capture. Inputs must be validated (|u_i| <= Vp, |v| <= Ve).
    """
    xp, yp, th = pose
    xe, ye = evader
    u1, u2 = wheel_speeds
    s, c = math.sin(th), math.cos(th)
    vx = velocity_reduced[0] * s + velocity_reduced[1] * c  # reduced_vector_to_world
    vy = -velocity_reduced[0] * c + velocity_reduced[1] * s
    nu = 0.5 * (u1 + u2)
    omega = (u2 - u1) / (2.0 * params.b)
    step = duration
    captured = False
    d0 = math.hypot(xe - xp, ye - yp)
    if d0 - (abs(nu) + math.hypot(vx, vy)) * step <= params.l * (1.0 + CAPTURE_MARGIN):
        tc = kin.capture_time_floats(xp, yp, th, nu, omega, xe, ye, vx, vy, step, params.l)
        if math.isfinite(tc):
            step = tc
            captured = True
    new_pose = kin.ddr_pose_after_floats(xp, yp, th, nu, omega, step)
    return new_pose, (xe + vx * step, ye + vy * step), (vx, vy), step, captured


def next_body_heading(
    mode: str,
    heading: float,
    velocity_world: tuple[float, float],
    pose: tuple[float, float, float],
    evader: tuple[float, float],
    turn: float = 0.0,
) -> float:
    """Body heading of the evader's marker pattern after a step: fixed, along its velocity, facing the pursuer,
    or ("controlled") turned by ``turn`` (rad: the body rate times the step's duration)."""
    # numpy's arctan2 rather than math.atan2: they can differ in the last bit, and the episodes of record were
    # made with numpy's.
    if mode == "velocity":
        if np.hypot(velocity_world[0], velocity_world[1]) > 1e-12:
            return float(np.arctan2(velocity_world[1], velocity_world[0]))
        return heading
    if mode == "facing":
        return float(np.arctan2(pose[1] - evader[1], pose[0] - evader[0]))
    if mode == "controlled":
        return heading + turn
    return heading


class Game:
    """One game's state on plain floats and its step: the engine of `simulate` and of every scalar env.

    State: the pursuer's `pose` (x, y, theta), the evader's world `evader` position and body `heading`, the
    time `t`, the step count `k`, the last controls `last_u` (wheel speeds) and `last_v` (the evader's
    reduced-frame velocity; `last_v_world` in the world frame), the reduced state `q` (Eq. 1) and its
    Theorem 1 `region`; the outcome `captured` / `capture_time` / `truncated`. The game truncates at
    `max_time` (the last step shortened to end there) or after `max_steps` steps.
    """

    def __init__(
        self,
        params: GameParams,
        dt: float,
        max_time: float,
        evader_body: str = "velocity",
        max_steps: int | None = None,
    ) -> None:
        self.params = params
        self.dt, self.max_time = check_time_step(dt, max_time)
        self.evader_body = check_evader_body(evader_body)
        self.n_max = step_count(self.max_time, self.dt)
        self.max_steps = max_steps
        self.started = False
        self.done = True

    def reset_state(self, start: tuple[float, float]) -> None:
        """Start a game from the evader's reduced-space start; the evader's body faces the pursuer."""
        self.pose = START_POSE
        self.evader = (float(start[0]), float(start[1]))
        self.heading = float(np.arctan2(-self.evader[1], -self.evader[0]))
        self.q = world_to_reduced_floats(self.pose, self.evader)
        self.region = partition.classify_state(self.q[0], self.q[1], self.params)
        self.t = 0.0
        self.k = 0
        self.last_u = (0.0, 0.0)
        self.last_v = (0.0, 0.0)
        self.last_v_world = (0.0, 0.0)
        self.captured = False
        self.capture_time = math.nan
        self.truncated = False
        self.started = True
        self.done = False

    def advance(self, wheel_speeds: list[float], velocity_reduced: list[float], body_rate: float = 0.0) -> float:
        """One step with validated controls; returns the time taken (dt, less at capture or the time limit).

        ``body_rate`` (rad/s, |rate| <= MAX_BODY_RATE) turns the evader's body in "controlled" mode."""
        u = (wheel_speeds[0], wheel_speeds[1])
        v = (velocity_reduced[0], velocity_reduced[1])
        duration = min(self.dt, self.max_time - self.t)
        pose, evader, v_world, step, captured = zoh_step(self.pose, self.evader, u, v, duration, self.params)
        self.heading = next_body_heading(self.evader_body, self.heading, v_world, pose, evader, body_rate * step)
        self.pose, self.evader = pose, evader
        self.t += step
        self.k += 1
        self.last_u = u
        self.last_v = v
        self.last_v_world = v_world
        self.q = world_to_reduced_floats(pose, evader)
        if captured:
            # The step stopped at the crossing d = l; round-off may leave r a hair above l.
            self.region = partition.REGION_CAPTURED
            self.captured = True
            self.capture_time = self.t
        else:
            self.region = partition.classify_state(self.q[0], self.q[1], self.params)
            if self.k >= self.n_max or (self.max_steps is not None and self.k >= self.max_steps):
                self.truncated = True
        self.done = self.captured or self.truncated
        return step

    def distance(self) -> float:
        return math.hypot(self.q[0], self.q[1])


# --- the step over N games --------------------------------------------------------------------------------


def _capture_times(
    pose: np.ndarray,
    evader: np.ndarray,
    nu: np.ndarray,
    omega: np.ndarray,
    v_world: np.ndarray,
    duration: np.ndarray,
    near: np.ndarray,
    l: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The step lengths (duration, or the exact crossing time) and the captured mask of the ``near`` games."""
    step = duration.copy()
    captured = np.zeros(len(pose), dtype=bool)
    g = np.flatnonzero(near)
    if g.size:
        # A few games a step: the float solver of `zoh_step`, game by game (cheaper than numpy's calls).
        rows = zip(
            g.tolist(),
            pose[g].tolist(),
            nu[g].tolist(),
            omega[g].tolist(),
            evader[g].tolist(),
            v_world[g].tolist(),
            duration[g].tolist(),
            strict=True,
        )
        for i, (xp, yp, th), n, w, (xe, ye), (vx, vy), d in rows:
            tc = kin.capture_time_floats(xp, yp, th, n, w, xe, ye, vx, vy, d, l)
            if tc == tc:  # not NaN
                step[i] = tc
                captured[i] = True
    return step, captured


def zoh_step_batch(
    pose: np.ndarray,
    evader: np.ndarray,
    wheel_speeds: np.ndarray,
    velocity_reduced: np.ndarray,
    duration: np.ndarray,
    params: GameParams,
    check: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`zoh_step` over N games: arrays (pose', evader', v_world, time taken, captured).

    Shapes: pose (N, 3), evader, wheel speeds and velocities (N, 2), duration (N,). ``check`` (N,) bool limits
    the capture test to those games (the others step their full duration).
    """
    v_world = kin.reduced_vector_to_world(pose[:, 2], velocity_reduced)
    nu, omega = kin.wheel_speeds_to_twist(wheel_speeds, params.b)
    d0 = np.hypot(evader[:, 0] - pose[:, 0], evader[:, 1] - pose[:, 1])
    speed = np.abs(nu) + np.hypot(v_world[:, 0], v_world[:, 1])
    near = d0 - speed * duration <= params.l * (1.0 + CAPTURE_MARGIN)
    if check is not None:
        near &= check
    step, captured = _capture_times(pose, evader, nu, omega, v_world, duration, near, params.l)
    new_pose = kin.ddr_pose_after(pose, nu, omega, step)
    new_evader = evader + v_world * step[:, None]
    return new_pose, new_evader, v_world, step, captured


class BatchGame:
    """N games' states as arrays and their step: `Game` batched, the engine of the native vector env.

    Arrays: `pose` (N, 3), `evader` (N, 2), `t`, `k`, `last_u` (N, 2), the reduced states `q` (N, 2), their
    distances `r` and Theorem 1 `region` (N,) int8. The step is `zoh_step_batch`'s arithmetic, written out so
    that what one step computes (the heading's sine and cosine, the distance) serves the next. The evader's
    body `heading` (N,) is `Game`'s "velocity" mode: it faces the pursuer at the start and then follows the
    evader's velocity (the exact bearings observation of the vector env reads it).
    """

    def __init__(self, num_games: int, params: GameParams, dt: float, max_time: float) -> None:
        self.num_games = int(num_games)
        self.params = params
        self.dt, self.max_time = check_time_step(dt, max_time)
        self.n_max = step_count(self.max_time, self.dt)
        N = self.num_games
        self.pose = np.zeros((N, 3))
        self.evader = np.zeros((N, 2))
        self.q = np.zeros((N, 2))
        self.r = np.zeros(N)
        self.t = np.zeros(N)
        self.k = np.zeros(N, dtype=np.int64)
        self.last_u = np.zeros((N, 2))
        self.heading = np.zeros(N)
        self.region = np.zeros(N, dtype=np.int8)
        self._sin = np.ones(N)
        self._cos = np.zeros(N)

    def reset_games(self, idx: np.ndarray, starts: np.ndarray) -> None:
        """Start the games ``idx`` from the reduced-space ``starts`` (len(idx), 2), as `Game.reset_state` does."""
        self.pose[idx] = START_POSE
        self.evader[idx] = starts
        # Game.reset_state: the body faces the pursuer at the origin (numpy's arctan2, as there)
        self.heading[idx] = np.arctan2(-np.asarray(starts)[:, 1], -np.asarray(starts)[:, 0])
        self._sin[idx] = math.sin(START_POSE[2])
        self._cos[idx] = math.cos(START_POSE[2])
        if len(idx) <= 16:  # the usual autoreset of a few games: the float path is cheaper than numpy's calls
            for i, start in zip(np.asarray(idx).reshape(-1).tolist(), np.asarray(starts).tolist(), strict=True):
                x, y = world_to_reduced_floats(START_POSE, start)
                self.q[i] = x, y
                self.r[i] = math.hypot(x, y)
                self.region[i] = partition.classify_state(x, y, self.params)
        else:
            q = kin.world_to_reduced(self.pose[idx], starts)
            self.q[idx] = q
            self.r[idx] = np.hypot(q[:, 0], q[:, 1])
            self.region[idx] = partition.classify(q, self.params, r=self.r[idx])
        self.t[idx] = 0.0
        self.k[idx] = 0
        self.last_u[idx] = 0.0

    def advance(
        self, wheel_speeds: np.ndarray, velocity_reduced: np.ndarray, check: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step of every game with validated controls: (time taken, captured, truncated) per game.

        ``check`` limits the capture test to those games (the vector env skips the games it resets).
        """
        params = self.params
        duration = np.minimum(self.dt, self.max_time - self.t)
        s, c = self._sin, self._cos
        v0, v1 = velocity_reduced[:, 0], velocity_reduced[:, 1]
        v_world = np.empty_like(velocity_reduced)
        v_world[:, 0] = v0 * s + v1 * c  # kin.reduced_vector_to_world
        v_world[:, 1] = -v0 * c + v1 * s
        u0, u1 = wheel_speeds[:, 0], wheel_speeds[:, 1]
        nu = 0.5 * (u0 + u1)  # kin.wheel_speeds_to_twist
        omega = (u1 - u0) / (2.0 * params.b)
        speed = np.abs(nu) + np.hypot(v0, v1)
        near = self.r - speed * duration <= params.l * (1.0 + CAPTURE_MARGIN)
        if check is not None:
            near &= check
        step, captured = _capture_times(self.pose, self.evader, nu, omega, v_world, duration, near, params.l)
        # kin.ddr_pose_after and the evader's segment, in place
        pose, evader = self.pose.copy(), self.evader.copy()
        half = 0.5 * omega * step
        chord = nu * step * np.sinc(half / np.pi)
        mid = pose[:, 2] + half
        pose[:, 0] += chord * np.cos(mid)
        pose[:, 1] += chord * np.sin(mid)
        pose[:, 2] += 2.0 * half
        evader += v_world * step[:, None]
        self.pose, self.evader = pose, evader
        moving = np.hypot(v_world[:, 0], v_world[:, 1]) > 1e-12  # next_body_heading's "velocity" mode
        self.heading = np.where(moving, np.arctan2(v_world[:, 1], v_world[:, 0]), self.heading)
        self._sin, self._cos = s, c = np.sin(pose[:, 2]), np.cos(pose[:, 2])
        dx, dy = evader[:, 0] - pose[:, 0], evader[:, 1] - pose[:, 1]
        q = np.empty_like(self.q)
        q[:, 0] = dx * s - dy * c  # kin.world_to_reduced
        q[:, 1] = dx * c + dy * s
        self.q = q
        self.r = np.hypot(q[:, 0], q[:, 1])
        self.t = self.t + step
        self.k += 1
        self.last_u = wheel_speeds
        self.region = partition.classify(q, params, r=self.r)
        self.region[captured] = partition.REGION_CAPTURED  # r may round a hair above l at the crossing
        truncated = ~captured & (self.k >= self.n_max)
        return step, captured, truncated
