"""Observation and action spaces of the envs, and the pure functions that fill them (Sec. 2, Sec. 4).

Everything here is a pure function of the game state, shared by the parallel env, the single-agent envs
and the native vector env, so that all of them (and a scripted policy built from a trained model) see
exactly the same numbers.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces

from pursuit_env.cameras import Camera
from pursuit_env.cameras.strip import StripCamera
from pursuit_env.game import partition
from pursuit_env.game.engine import MAX_BODY_RATE, real_array
from pursuit_env.params import GameParams

PURSUER = "pursuer_0"
EVADER = "evader_0"
AGENTS = (PURSUER, EVADER)


def opponent_role(learner: str) -> str:
    """The fixed opponent's role ("pursuer" or "evader") in an env where ``learner`` (an agent id) learns."""
    return "pursuer" if learner == EVADER else "evader"


PURSUER_OBS_KINDS = ("image", "state", "bearings", "strip")

EVADER_OBS_FIELDS = (
    "x",
    "y",
    "r",
    "sin_phi",
    "cos_phi",
    "nu_over_vp",
    "omega_over_omega_max",
    "in_rotation_region",
    "time_fraction",
)
"""Layout of the evader's observation vector (float32, shape (9,)); see `evader_observation_vector`."""
N_EVADER_OBS = len(EVADER_OBS_FIELDS)

EVADER_BODY_OBS_FIELDS = ("sin_body", "cos_body")
"""With ``evader_body="controlled"`` the evader's observation adds these: the sine and cosine of its body heading
relative to its line of sight to the pursuer (0 when the body's front, the target's apex, faces the pursuer)."""

REGION_NAMES = tuple(partition.REGION_NAMES[code] for code in range(len(partition.REGION_NAMES)))
"""Names of the region codes of `partition` (`info["region"]`): REGION_NAMES[code], i.e. ("captured", "R_S", "R_R")
for REGION_CAPTURED = 0, REGION_STRAIGHT = 1 (drive straight) and REGION_ROTATE = 2 (rotate in place)."""


class InfoField(NamedTuple):
    """One entry of the per-step info dict: its numpy dtype, its shape and what it holds."""

    dtype: np.dtype
    shape: tuple[int, ...]
    description: str


INFO_FIELDS: dict[str, InfoField] = {
    "reduced_state": InfoField(np.dtype(np.float64), (2,), "the true reduced state (x, y) (Eq. 1), m"),
    "region": InfoField(
        np.dtype(np.int8), (), "the Theorem 1 region of the state, a code of `partition` (names: REGION_NAMES)"
    ),
    "time": InfoField(np.dtype(np.float64), (), "the elapsed game time, s"),
    "captured": InfoField(np.dtype(np.bool_), (), "whether the evader has been captured (then terminated)"),
    "capture_time": InfoField(
        np.dtype(np.float64), (), "the exact capture time, s; +inf until capture (and so when truncated)"
    ),
}
"""The info schema of the parallel env and the single-agent envs (`PursuitWorld.info`): every info dict, for
both agents, from reset to the end of the episode, holds exactly these keys with values of these dtypes and
shapes (`np.asarray(info[key])`): Python bool and float, an np.int8 scalar and a fresh float64 array. A fixed
schema of numeric values is what TorchRL's `PettingZooWrapper` (BenchMARL's base) infers its info spec from.
"Not captured" is +inf, not NaN: NaN != NaN would fail the seed checks of Gymnasium and PettingZoo."""

START_RADIUS_FACTOR = 1.05
"""Random starts are at least START_RADIUS_FACTOR * l from the pursuer."""
DEFAULT_START_RADIUS_MAX = 5.0
"""Random starts are at most this far (m) from the pursuer."""


# --- evader observation ----------------------------------------------------------------------------------


def evader_vector_from_values(
    x: float, y: float, u1: float, u2: float, t: float, region: int, params: GameParams, max_time: float
) -> np.ndarray:
    """The evader's observation vector from plain floats (the layout of EVADER_OBS_FIELDS)."""
    r = math.hypot(x, y)
    if r > 0.0:
        sin_phi, cos_phi = x / r, y / r
    else:
        sin_phi, cos_phi = 0.0, 1.0
    vp = params.v_pursuer
    nu = min(max(0.5 * (u1 + u2) / vp, -1.0), 1.0)
    omega = min(max((u2 - u1) * 0.5 / vp, -1.0), 1.0)  # (u2-u1)/(2b) / (Vp/b)
    return np.array(
        [x, y, r, sin_phi, cos_phi, nu, omega, float(region == partition.REGION_ROTATE), min(t / max_time, 1.0)],
        dtype=np.float32,
    )


def evader_observation_vector(obs: dict[str, Any], params: GameParams, max_time: float) -> np.ndarray:
    """The evader's float32 observation (9,) from the simulator's evader dict (docs/conventions.md).

    Layout (EVADER_OBS_FIELDS): reduced state x, y (m; Eq. 1); r = hypot(x, y); sin(phi), cos(phi) with
    phi = atan2(x, y) (Eq. 4); the pursuer's last nu/Vp and omega/(Vp/b) (Eq. 3; zero before its first
    move); 1.0 if the state is in R_R (Theorem 1) else 0.0; elapsed time / max_time. The envs build their
    evader observations with this same arithmetic, so a model trained on them plays as a scripted evader
    through `simulate` (see `ModelEvader`).
    """
    if not (math.isfinite(max_time) and max_time > 0):
        raise ValueError(f"max_time must be positive and finite, got {max_time!r}")
    q = np.asarray(obs["reduced_state"], dtype=float)
    u = np.asarray(obs["last_wheel_speeds"], dtype=float)
    if q.shape != (2,) or u.shape != (2,):
        raise ValueError(f"reduced_state and last_wheel_speeds must have shape (2,), got {q.shape}, {u.shape}")
    x, y = float(q[0]), float(q[1])
    region = partition.classify_state(x, y, params)
    return evader_vector_from_values(x, y, float(u[0]), float(u[1]), float(obs["time"]), region, params, max_time)


def observation_radius(params: GameParams, max_time: float, start_radius_max: float) -> float:
    """Largest distance reachable within max_time from a start at most start_radius_max away (m).

    The distance grows at most at Vp + Ve (triangle inequality), so observations never leave the Box.
    """
    return start_radius_max + (params.v_pursuer + params.v_evader) * max_time


def evader_observation_space(
    params: GameParams, max_time: float, start_radius_max: float, controlled: bool = False
) -> spaces.Box:
    """Box of the evader's observation vector (EVADER_OBS_FIELDS, and EVADER_BODY_OBS_FIELDS if ``controlled``)."""
    R = observation_radius(params, max_time, start_radius_max)
    low = [-R, -R, 0.0, -1.0, -1.0, -1.0, -1.0, 0.0, 0.0] + ([-1.0, -1.0] if controlled else [])
    high = [R, R, R, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0] + ([1.0, 1.0] if controlled else [])
    return spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)


def body_relative_heading(
    pose: tuple[float, float, float], evader: tuple[float, float], heading: float
) -> tuple[float, float]:
    """(sin, cos) of the evader's body heading relative to its line of sight to the pursuer."""
    a = heading - math.atan2(pose[1] - evader[1], pose[0] - evader[0])
    return math.sin(a), math.cos(a)


def pursuer_state_space(params: GameParams, max_time: float, start_radius_max: float) -> spaces.Box:
    """Box of the pursuer's "state" observation: the reduced state (x, y) (Eq. 1), float32."""
    R = np.float32(observation_radius(params, max_time, start_radius_max))
    return spaces.Box(-R, R, (2,), dtype=np.float32)


def pursuer_action_space(params: GameParams) -> spaces.Box:
    """Box([-Vp, -Vp], [Vp, Vp]) of wheel speeds (u1, u2) = (left, right) (Eq. 3)."""
    vp = np.float32(params.v_pursuer)
    return spaces.Box(-vp, vp, (2,), dtype=np.float32)


def evader_action_space(controlled: bool = False) -> spaces.Box:
    """Box(-1, 1, (2,)): the evader's velocity / Ve in the pursuer's reduced frame, clipped to the unit disc; with
    ``controlled`` a third component, the body's turn rate / `engine.MAX_BODY_RATE` (positive: CCW)."""
    return spaces.Box(-1.0, 1.0, (3 if controlled else 2,), dtype=np.float32)


# --- images and bearings ------------------------------------------------------------------------


def image_space(camera: Camera) -> spaces.Box:
    """Box(0, 255, (H, W, 3), uint8) of the camera image (BGR channel order, as OpenCV draws it)."""
    return spaces.Box(0, 255, (camera.height, camera.width, 3), dtype=np.uint8)


def strip_space(strip: StripCamera) -> spaces.Box:
    """Box(0, 1, (3 W,), float32): the one-row panoramic image of `cameras.strip`, BGR pixel by pixel."""
    return spaces.Box(0.0, 1.0, (3 * strip.width,), dtype=np.float32)


def bearings_space(n_markers: int) -> spaces.Box:
    """Box(-1, 1, (3N,), float32): per marker i, entries 3i..3i+2 = (sin t_i, cos t_i, detected); zeros if missing."""
    return spaces.Box(-1.0, 1.0, (3 * n_markers,), dtype=np.float32)


def bearings_observation(camera: Camera, pixels: np.ndarray) -> np.ndarray:
    """Bearings observation (3N,) from detected marker centroids (N, 2), NaN rows for missing markers; on a
    batch (..., N, 2) of frames, (..., 3N).

    t is the camera bearing (positive to the right, Eq. 23 / Fig. 3) read from the centroid's pixel;
    a missing marker gives (0, 0, 0).
    """
    t = camera.pixel_to_bearing(pixels)
    found = np.isfinite(t)
    t = np.where(found, t, 0.0)
    out = np.empty((*t.shape, 3), dtype=np.float32)
    out[..., 0] = np.where(found, np.sin(t), 0.0)
    out[..., 1] = np.where(found, np.cos(t), 0.0)
    out[..., 2] = found
    return out.reshape(*t.shape[:-1], -1)


def bearings_from_observation(obs: np.ndarray) -> np.ndarray:
    """Invert `bearings_observation`: bearings t (N,) in rad, NaN for markers that were not detected."""
    a = np.asarray(obs, dtype=float)
    if a.ndim != 1 or a.size % 3:
        raise ValueError(f"a bearings observation has shape (3N,), got {a.shape}")
    a = a.reshape(-1, 3)
    return np.where(a[:, 2] > 0.5, np.arctan2(a[:, 0], a[:, 1]), np.nan)


# --- evader actions ----------------------------------------------------------------------------------------


def evader_action_to_velocity(action: Any, params: GameParams, who: str = EVADER) -> np.ndarray:
    """Scale an evader action in Box(-1, 1, (2,)) by Ve and clip it to the disc of radius Ve (reduced frame).

    Raises ValueError (naming `who`) for a wrong shape or a non-finite entry.
    """
    return evader_action(action, params, who, controlled=False)[0]


def evader_action(
    action: Any, params: GameParams, who: str = EVADER, controlled: bool = False
) -> tuple[np.ndarray, float]:
    """(reduced-frame velocity (2,), body turn rate in rad/s) of an evader action: (2,), or (3,) if ``controlled``
    (the third component clipped to [-1, 1] and scaled by `engine.MAX_BODY_RATE`)."""
    a = real_array(action, who, "action")
    n_action = 3 if controlled else 2
    if a.shape != (n_action,):
        raise ValueError(f"{who}: action must have shape ({n_action},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who}: action must be finite, got {a.tolist()}")
    rate = min(max(float(a[2]), -1.0), 1.0) * MAX_BODY_RATE if controlled else 0.0
    ve = params.v_evader
    vx, vy = float(a[0]) * ve, float(a[1]) * ve
    n = math.hypot(vx, vy)
    if n > ve:
        vx, vy = vx * (ve / n), vy * (ve / n)
    return np.array([vx, vy]), rate


__all__ = [
    "AGENTS",
    "EVADER",
    "EVADER_BODY_OBS_FIELDS",
    "EVADER_OBS_FIELDS",
    "INFO_FIELDS",
    "PURSUER",
    "PURSUER_OBS_KINDS",
    "strip_space",
    "REGION_NAMES",
    "InfoField",
    "bearings_from_observation",
    "bearings_observation",
    "evader_action_space",
    "evader_action_to_velocity",
    "evader_observation_space",
    "evader_observation_vector",
    "pursuer_action_space",
    "pursuer_state_space",
]
