"""The game simulator: exact zero-order-hold steps with continuous-time capture detection."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.params import GameParams

EVADER_BODY_MODES = ("fixed", "velocity", "facing")


class ImageSensor(Protocol):
    """Anything that renders the pursuer's camera image of the evader (see pursuit_env.cameras)."""

    def render(
        self,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        rng: np.random.Generator,
    ) -> np.ndarray: ...


@dataclass
class Episode:
    """One game: ``captured``, ``capture_time`` (exact crossing time, NaN if not captured) and per-step
    arrays. Arrays of states have T+1 rows (t_0 ... t_T), arrays of controls T rows."""

    captured: bool
    capture_time: float
    time: np.ndarray
    pursuer_pose: np.ndarray
    evader_position: np.ndarray
    evader_heading: np.ndarray
    reduced_state: np.ndarray
    region: np.ndarray
    wheel_speeds: np.ndarray
    evader_velocity: np.ndarray
    params: GameParams
    dt: float
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.time[-1])

    @property
    def distance(self) -> np.ndarray:
        return np.hypot(self.reduced_state[:, 0], self.reduced_state[:, 1])


def validate_wheel_speeds(u: Any, params: GameParams, who: str = "pursuer") -> np.ndarray:
    """Check shape and finiteness of wheel speeds and clip them to [-Vp, Vp] (Eq. 3's box)."""
    a = np.asarray(u, dtype=float)
    if a.shape != (2,):
        raise ValueError(f"{who}: wheel speeds must have shape (2,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who}: wheel speeds must be finite, got {a.tolist()}")
    return np.clip(a, -params.v_pursuer, params.v_pursuer)


def validate_evader_velocity(v: Any, params: GameParams, who: str = "evader") -> np.ndarray:
    """Check shape and finiteness of an evader velocity and clip it to the disc of radius Ve."""
    a = np.asarray(v, dtype=float)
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


def evader_observation(
    pose: np.ndarray, evader: np.ndarray, t: float, last_u: np.ndarray, dt: float
) -> dict[str, Any]:
    """The dict every evader policy receives (docs/conventions.md)."""
    return {
        "reduced_state": kin.world_to_reduced(pose, evader),
        "pursuer_pose": pose.copy(),
        "evader_position": evader.copy(),
        "time": t,
        "last_wheel_speeds": last_u.copy(),
        "dt": dt,
    }


def next_body_heading(
    mode: str, heading: float, velocity_world: np.ndarray, pose: np.ndarray, evader: np.ndarray
) -> float:
    """Body heading of the evader's marker pattern: fixed, along its velocity, or facing the pursuer."""
    if mode == "velocity":
        if np.hypot(*velocity_world) > 1e-12:
            return float(np.arctan2(velocity_world[1], velocity_world[0]))
        return heading
    if mode == "facing":
        return float(np.arctan2(pose[1] - evader[1], pose[0] - evader[0]))
    return heading


def simulate(
    pursuer: Any,
    evader: Any,
    start: Any,
    *,
    params: GameParams | None = None,
    dt: float = 0.01,
    max_time: float = 20.0,
    seed: int | None = None,
    sensor: ImageSensor | None = None,
    evader_body: str = "velocity",
) -> Episode:
    """Play one game and return its ``Episode``.

    ``start = (x, y)`` is the evader's reduced-space position at t = 0 with the pursuer at the world origin
    facing +y, so world and reduced coordinates agree at t = 0. The evader's body initially faces the
    pursuer. A pursuer whose ``observation_kind`` is ``"image"`` receives only the camera image rendered by
    ``sensor`` (default: the pursuer's own ``sensor`` attribute), never the state.
    """
    params = params or GameParams()
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive and finite, got {dt!r}")
    if not (np.isfinite(max_time) and max_time > 0):
        raise ValueError(f"max_time must be positive and finite, got {max_time!r}")
    if evader_body not in EVADER_BODY_MODES:
        raise ValueError(f"evader_body must be one of {EVADER_BODY_MODES}, got {evader_body!r}")
    q0 = parse_start(start, params)
    rng = np.random.default_rng(seed)
    p_rng, e_rng, s_rng = rng.spawn(3)
    pursuer.reset(params, p_rng, dt)
    evader.reset(params, e_rng, dt)
    kind = getattr(pursuer, "observation_kind", "state")
    if kind == "image":
        sensor = sensor or getattr(pursuer, "sensor", None)
        if sensor is None:
            raise ValueError("an image pursuer needs a sensor (pass sensor= or give the pursuer one)")

    n_max = int(np.ceil(max_time / dt - 1e-9))
    times = np.empty(n_max + 1)
    poses = np.empty((n_max + 1, 3))
    evs = np.empty((n_max + 1, 2))
    heads = np.empty(n_max + 1)
    us = np.empty((n_max, 2))
    vs = np.empty((n_max, 2))
    pose = np.array([0.0, 0.0, np.pi / 2])
    e = q0.copy()
    heading = float(np.arctan2(-e[1], -e[0]))
    last_u = np.zeros(2)
    t = 0.0
    times[0], poses[0], evs[0], heads[0] = t, pose, e, heading
    captured = False
    capture_time = np.nan
    k = 0
    while k < n_max:
        q = kin.world_to_reduced(pose, e)
        if kind == "image":
            obs: Any = sensor.render(pose, e, heading, s_rng)
        else:
            obs = q.copy()
        u = validate_wheel_speeds(pursuer.act(obs), params)
        v_red = validate_evader_velocity(evader.act(evader_observation(pose, e, t, last_u, dt)), params)
        v_world = kin.reduced_vector_to_world(pose[2], v_red)
        nu, omega = kin.wheel_speeds_to_twist(u, params.b)
        step = min(dt, max_time - t)
        tc = float(kin.first_capture_time(pose, nu, omega, e, v_world, step, params.l))
        if np.isfinite(tc):
            step = tc
            captured = True
        pose = kin.ddr_pose_after(pose, nu, omega, step)
        e = e + v_world * step
        heading = next_body_heading(evader_body, heading, v_world, pose, e)
        t = t + step
        k += 1
        times[k], poses[k], evs[k], heads[k] = t, pose, e, heading
        us[k - 1], vs[k - 1] = u, v_world
        last_u = u
        if captured:
            capture_time = t
            break
    reduced = kin.world_to_reduced(poses[: k + 1], evs[: k + 1])
    region = partition.classify(reduced, params)
    extras: dict[str, Any] = {}
    record = getattr(pursuer, "episode_record", None)
    if callable(record):
        extras["pursuer"] = record()
    return Episode(
        captured=captured,
        capture_time=capture_time,
        time=times[: k + 1],
        pursuer_pose=poses[: k + 1],
        evader_position=evs[: k + 1],
        evader_heading=heads[: k + 1],
        reduced_state=reduced,
        region=region,
        wheel_speeds=us[:k],
        evader_velocity=vs[:k],
        params=params,
        dt=dt,
        extras=extras,
    )
