"""Kinematics of the game (paper Sec. 2, Eqs. 1-3): frames, reduced dynamics and exact zero-order-hold steps.

All functions are vectorized over leading axes. Frames follow docs/conventions.md: the pursuer pose is
``(xp, yp, theta)`` with theta CCW from world +x; the reduced frame has +y along the heading, +x to the right.
"""

from __future__ import annotations

import math

import numpy as np

from pursuit_env.params import GameParams

ArrayLike = np.ndarray | tuple | list | float


def world_to_reduced(pursuer_pose: ArrayLike, evader_position: ArrayLike) -> np.ndarray:
    """Eq. 1: the evader's reduced-space state (x, y) from world poses; shapes (..., 3) and (..., 2)."""
    pose = np.asarray(pursuer_pose, dtype=float)
    e = np.asarray(evader_position, dtype=float)
    dx = e[..., 0] - pose[..., 0]
    dy = e[..., 1] - pose[..., 1]
    s, c = np.sin(pose[..., 2]), np.cos(pose[..., 2])
    return np.stack([dx * s - dy * c, dx * c + dy * s], axis=-1)


def reduced_to_world(pursuer_pose: ArrayLike, reduced_state: ArrayLike) -> np.ndarray:
    """Inverse of Eq. 1: the evader's world position from the pursuer pose and the reduced state."""
    pose = np.asarray(pursuer_pose, dtype=float)
    q = np.asarray(reduced_state, dtype=float)
    return pose[..., :2] + reduced_vector_to_world(pose[..., 2], q)


def reduced_vector_to_world(theta: ArrayLike, vector: ArrayLike) -> np.ndarray:
    """Rotate a reduced-frame vector (x right, y forward) into the world frame for heading theta."""
    th = np.asarray(theta, dtype=float)
    v = np.asarray(vector, dtype=float)
    s, c = np.sin(th), np.cos(th)
    return np.stack([v[..., 0] * s + v[..., 1] * c, -v[..., 0] * c + v[..., 1] * s], axis=-1)


def world_vector_to_reduced(theta: ArrayLike, vector: ArrayLike) -> np.ndarray:
    """Rotate a world vector into the reduced frame of a pursuer with heading theta (linear part of Eq. 1)."""
    th = np.asarray(theta, dtype=float)
    v = np.asarray(vector, dtype=float)
    s, c = np.sin(th), np.cos(th)
    return np.stack([v[..., 0] * s - v[..., 1] * c, v[..., 0] * c + v[..., 1] * s], axis=-1)


def to_polar(reduced_state: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4: (r, phi) with phi = atan2(x, y) measured from the heading, positive to the right."""
    q = np.asarray(reduced_state, dtype=float)
    return np.hypot(q[..., 0], q[..., 1]), np.arctan2(q[..., 0], q[..., 1])


def from_polar(r: ArrayLike, phi: ArrayLike) -> np.ndarray:
    """Inverse of Eq. 4: x = r sin(phi), y = r cos(phi)."""
    r = np.asarray(r, dtype=float)
    phi = np.asarray(phi, dtype=float)
    return np.stack([r * np.sin(phi), r * np.cos(phi)], axis=-1)


def wheel_speeds_to_twist(wheel_speeds: ArrayLike, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3: translational speed nu = (u1+u2)/2 and angular speed omega = (u2-u1)/(2b)."""
    u = np.asarray(wheel_speeds, dtype=float)
    return 0.5 * (u[..., 0] + u[..., 1]), (u[..., 1] - u[..., 0]) / (2.0 * b)


def twist_to_wheel_speeds(nu: ArrayLike, omega: ArrayLike, b: float) -> np.ndarray:
    """Inverse of Eq. 3: u1 = nu - b*omega (left), u2 = nu + b*omega (right)."""
    nu = np.asarray(nu, dtype=float)
    omega = np.asarray(omega, dtype=float)
    return np.stack([nu - b * omega, nu + b * omega], axis=-1)


def control_is_feasible(wheel_speeds: ArrayLike, params: GameParams, tol: float = 1e-12) -> np.ndarray:
    """The DDR control constraint: |u1|, |u2| <= Vp, equivalently |omega| <= (Vp - |nu|)/b (Eq. 3)."""
    u = np.asarray(wheel_speeds, dtype=float)
    return np.all(np.abs(u) <= params.v_pursuer * (1.0 + tol), axis=-1)


def reduced_dynamics(
    reduced_state: ArrayLike, wheel_speeds: ArrayLike, evader_velocity: ArrayLike, params: GameParams
) -> np.ndarray:
    """Eq. 2: d/dt (x, y) for wheel speeds (u1, u2) and the evader's velocity in the reduced frame.

    The evader's velocity (v1 sin v2, v1 cos v2) is passed as a reduced-frame vector.
    """
    q = np.asarray(reduced_state, dtype=float)
    v = np.asarray(evader_velocity, dtype=float)
    nu, omega = wheel_speeds_to_twist(wheel_speeds, params.b)
    return np.stack([omega * q[..., 1] + v[..., 0], -omega * q[..., 0] - nu + v[..., 1]], axis=-1)


def ddr_pose_after(pursuer_pose: ArrayLike, nu: ArrayLike, omega: ArrayLike, t: ArrayLike) -> np.ndarray:
    """Exact pose of a DDR after time t at constant (nu, omega): an arc, a segment or a rotation in place.

    The chord is nu*t*sinc(omega*t/2) along theta + omega*t/2, which is exact and stable as omega -> 0.
    """
    pose = np.asarray(pursuer_pose, dtype=float)
    nu = np.asarray(nu, dtype=float)
    omega = np.asarray(omega, dtype=float)
    t = np.asarray(t, dtype=float)
    half = 0.5 * omega * t
    chord = nu * t * np.sinc(half / np.pi)
    mid = pose[..., 2] + half
    return np.stack(
        [pose[..., 0] + chord * np.cos(mid), pose[..., 1] + chord * np.sin(mid), pose[..., 2] + 2.0 * half],
        axis=-1,
    )


def ddr_pose_after_floats(
    xp: float, yp: float, theta: float, nu: float, omega: float, t: float
) -> tuple[float, float, float]:
    """``ddr_pose_after`` for one pose on plain floats (the per-step paths), the same arithmetic."""
    half = 0.5 * omega * t
    y = math.pi * (half / math.pi)  # np.sinc's argument, for the same rounding
    chord = nu * t * (math.sin(y) / y if y != 0.0 else 1.0)
    mid = theta + half
    return xp + chord * math.cos(mid), yp + chord * math.sin(mid), theta + 2.0 * half


def capture_time_floats(
    xp: float,
    yp: float,
    theta: float,
    nu: float,
    omega: float,
    xe: float,
    ye: float,
    vx: float,
    vy: float,
    dt: float,
    l: float,
    samples: int = 16,
    iterations: int = 40,
) -> float:
    """`first_capture_time` for one game on plain floats (the engines' per-step path); NaN if no capture.

    The same method: the first of ``samples`` grid intervals where f(t) = |e(t) - p(t)|^2 - l^2 changes sign,
    then a safeguarded Newton iteration in it. Two shortcuts that change no result: the grid is scanned from
    the start and stops at the first sample inside; and when the step ends outside, it is not scanned at all
    unless the distance comes within ``dip`` of l at either end, ``dip`` bounding how far below its chord the
    distance can sag within one step (|d''| <= |v_rel|^2 / d + |nu omega|, so sag <= |d''|max dt^2 / 8).
    """
    ex, ey = xe - xp, ye - yp  # the evader relative to the pursuer's start (round-off ~ ulp(l))
    l2 = l * l

    def residual(t: float) -> tuple[float, float, float]:
        half = 0.5 * omega * t
        y = math.pi * (half / math.pi)  # np.sinc's rounding
        chord = nu * t * (math.sin(y) / y if y != 0.0 else 1.0)
        mid = theta + half
        return ex + vx * t - chord * math.cos(mid), ey + vy * t - chord * math.sin(mid), half

    if ex * ex + ey * ey - l2 < 0.0:
        return 0.0  # already inside
    rx, ry, _ = residual(dt)
    f_end = rx * rx + ry * ry - l2
    if f_end >= 0.0:
        speed = math.hypot(vx, vy) + abs(nu)
        sag = (2.0 * speed * speed / l + abs(nu * omega)) * dt * dt / 8.0
        if min(math.hypot(ex, ey), math.sqrt(f_end + l2)) - l > sag:
            return math.nan
    step = dt / samples
    f_lo, t_lo = ex * ex + ey * ey - l2, 0.0
    for k in range(1, samples + 1):
        t_hi = k * step if k < samples else dt  # np.linspace(0, dt, samples + 1)
        if k == samples:
            f_hi = f_end
        else:
            rx, ry, _ = residual(t_hi)
            f_hi = rx * rx + ry * ry - l2
        if f_hi < 0.0:
            break
        f_lo, t_lo = f_hi, t_hi
    else:
        return math.nan
    lo, hi = t_lo, t_hi
    t = lo + f_lo / (f_lo - f_hi) * (hi - lo)  # the secant in the bracket
    tol = 1e-12 * dt  # quadratic convergence: one step below this is at the round-off
    for _ in range(iterations):
        rx, ry, half = residual(t)
        f = rx * rx + ry * ry - l2
        if f < 0.0:
            hi = t
        else:
            lo = t
        heading = theta + 2.0 * half
        slope = 2.0 * (rx * (vx - nu * math.cos(heading)) + ry * (vy - nu * math.sin(heading)))
        t_new = t - f / slope if slope != 0.0 else math.nan
        if not lo <= t_new <= hi:  # outside the bracket (or no slope): a bisection step
            t_new = 0.5 * (lo + hi)
        done = abs(t_new - t) <= tol
        t = t_new
        if done:
            break
    return t


def evader_position_after(evader_position: ArrayLike, velocity_world: ArrayLike, t: ArrayLike) -> np.ndarray:
    """Exact evader position after time t at a constant world velocity (a straight segment)."""
    e = np.asarray(evader_position, dtype=float)
    v = np.asarray(velocity_world, dtype=float)
    return e + v * np.asarray(t, dtype=float)[..., None]


def first_capture_time(
    pursuer_pose: ArrayLike,
    nu: ArrayLike,
    omega: ArrayLike,
    evader_position: ArrayLike,
    velocity_world: ArrayLike,
    dt: ArrayLike,
    l: float,
    *,
    samples: int = 16,
    iterations: int = 40,
) -> np.ndarray:
    """First time in (0, dt] at which the distance drops to l during a zero-order-hold step, else NaN.

    The squared distance f(t) + l^2 = |e(t) - p(t)|^2 along the exact arc/segment motion is sampled at
    ``samples`` points; in the first interval that brackets the crossing, a safeguarded Newton iteration on f
    (f' from the exact velocities: ve and nu (cos, sin)(theta + omega t); a bisection step wherever Newton
    leaves the bracket) converges to the crossing within the round-off of the distance (~1e-15 s) in 2-4
    steps: the capture time is the continuous-time crossing, not a multiple of dt. (A dip below l and back
    between two samples, 1/16 of a step apart, is missed; at the game's speeds it would be shallower than
    1e-6 m.) Already inside (d(0) < l) gives 0. Vectorized over leading axes; ``dt`` may be one per game.
    """
    pose = np.asarray(pursuer_pose, dtype=float)
    lead = pose.shape[:-1]
    pose = pose.reshape(-1, 3)
    e0 = np.broadcast_to(np.asarray(evader_position, dtype=float), lead + (2,)).reshape(-1, 2)
    ve = np.broadcast_to(np.asarray(velocity_world, dtype=float), lead + (2,)).reshape(-1, 2)
    n = np.broadcast_to(np.asarray(nu, dtype=float), lead).reshape(-1)
    w = np.broadcast_to(np.asarray(omega, dtype=float), lead).reshape(-1)
    dt = np.broadcast_to(np.asarray(dt, dtype=float), lead).reshape(-1)
    th = pose[:, 2]
    # the evader relative to the pursuer's start: about l, so the residual's round-off is about ulp(l)
    ex, ey = e0[:, 0] - pose[:, 0], e0[:, 1] - pose[:, 1]
    vx, vy = ve[:, 0], ve[:, 1]
    l2 = l * l

    def residual(t: np.ndarray, i: np.ndarray | tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(e - p)(t) of the games ``i`` (an index; t broadcast against them) and half the turn by t."""
        half = 0.5 * w[i] * t
        chord = n[i] * t * np.sinc(half / np.pi)
        mid = th[i] + half
        return ex[i] + vx[i] * t - chord * np.cos(mid), ey[i] + vy[i] * t - chord * np.sin(mid), half

    ts = np.arange(samples + 1) * (dt / samples)[:, None]  # np.linspace(0, dt, samples + 1) per game
    ts[:, -1] = dt
    rx, ry, _ = residual(ts, (slice(None), None))
    f_grid = rx * rx + ry * ry - l2
    below = f_grid < 0.0
    already = below[:, 0].copy()  # (below[:, 0] is cleared next)
    below[:, 0] = False
    hit = below.any(axis=1) & ~already
    out = np.where(already, 0.0, np.nan)
    if np.any(hit):
        rows = np.flatnonzero(hit)
        k = np.argmax(below[rows], axis=1)
        lo, hi = ts[rows, k - 1], ts[rows, k]
        f_lo, f_hi = f_grid[rows, k - 1], f_grid[rows, k]
        t = lo + f_lo / (f_lo - f_hi) * (hi - lo)  # the secant of f in the bracket
        tol = 1e-12 * dt[rows]  # quadratic convergence: one step below this is at the round-off
        for _ in range(iterations):
            rx, ry, half = residual(t, rows)
            f = rx * rx + ry * ry - l2
            inside = f < 0.0
            hi = np.where(inside, t, hi)
            lo = np.where(inside, lo, t)
            heading = th[rows] + 2.0 * half
            slope = 2.0 * (rx * (vx[rows] - n[rows] * np.cos(heading)) + ry * (vy[rows] - n[rows] * np.sin(heading)))
            with np.errstate(divide="ignore", invalid="ignore"):
                t_new = t - f / slope
            # Outside the bracket (or no slope): a bisection step instead.
            t_new = np.where((t_new >= lo) & (t_new <= hi), t_new, 0.5 * (lo + hi))
            done = np.abs(t_new - t) <= tol
            t = t_new
            if np.all(done):
                break
        out[rows] = t
    return out.reshape(lead)
