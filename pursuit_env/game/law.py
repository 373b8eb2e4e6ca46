"""The Theorem 1 feedback law (Table 1) as pure functions of the reduced state: the core's pursuer law.

`feedback_wheel_speeds` is vectorized over states; `feedback_control` is the same law for one state on plain
floats (the per-step paths). The policy objects that wrap it (`policies.FeedbackPursuer`, the visual pursuer)
live above the core; the envs and the batched engine call these functions directly.
"""

from __future__ import annotations

import math

import numpy as np

from pursuit_env.game import partition
from pursuit_env.game.kinematics import twist_to_wheel_speeds
from pursuit_env.params import GameParams


def feedback_wheel_speeds(
    reduced_state: np.ndarray,
    params: GameParams,
    dt: float,
    dispersal_sign: np.ndarray | float = 1.0,
    region: np.ndarray | None = None,
) -> np.ndarray:
    """Theorem 1 / Table 1 as a sampled-data law, vectorized over states (..., 2) -> wheel speeds (..., 2).

    R_S: drive straight at Vp (backward for an evader behind, y < 0). R_R: rotate in place at Vp/b towards
    the evader (front or back, whichever Table 1's mirror image says); where the angle still needed to put
    the evader on the axis is less than one step of full rotation, rotate by exactly that angle and drive
    with what Eq. 3 leaves (|nu| = Vp - b|omega|): the universal surface is a sliding surface and a plain
    bang-bang law chatters around it (ERRATA). ``dispersal_sign`` (+1 front, -1 back) chooses the side for
    states on the dispersal surface y = 0, where the caller randomizes. ``region``, if given, is
    `partition.classify` of the states, already computed by the caller (the batched engine keeps it).
    """
    q = np.asarray(reduced_state, dtype=float)
    folded, sx, sy = partition.fold_to_first_quadrant(q)
    sy = np.where(q[..., 1] == 0, np.asarray(dispersal_sign, dtype=float), sy)
    if region is None:
        region = partition.classify(q, params)
    needed = np.arctan2(folded[..., 0], folded[..., 1])
    full = params.omega_max
    turn = np.where(needed < full * dt, needed / dt, full)
    drive = params.v_pursuer - params.b * turn
    rotate = region == partition.REGION_ROTATE
    omega = np.where(rotate, -sx * sy * turn, 0.0)
    nu = np.where(rotate, sy * drive, sy * params.v_pursuer)
    return twist_to_wheel_speeds(nu, omega, params.b)


_PROBE_DIRECTIONS = tuple((math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8))


def _probe_is_straight(x: float, y: float, params: GameParams) -> bool:
    """A probe of the hysteresis band counts as R_S if it is in R_S or captured (inside the circle the law's
    command no longer matters); a probe across the dispersal surface y = 0 never does (the law drives the
    other way there)."""
    return y > 0.0 and partition.classify_state(x, y, params) != partition.REGION_ROTATE


def straight_region_with_margin(x: float, y: float, params: GameParams, margin: float) -> bool:
    """Whether the state (x, y) is in R_S widened (``margin`` > 0) or narrowed (``margin`` < 0) by |margin|:
    R_S within |margin| of the state (dilation), or all of the disc of radius |margin| in R_S (erosion), on the
    state's side of y = 0; eight probes on the circle of radius |margin| (a boundary closer than
    |margin| cos(pi/8) is always seen). ``margin`` 0 is `partition.classify_state`'s R_S (capture included)."""
    ax, ay = abs(x), abs(y)
    inside = partition.classify_state(ax, ay, params) != partition.REGION_ROTATE
    if margin == 0.0 or inside == (margin > 0.0):
        return inside  # dilation keeps R_S, erosion keeps R_R
    m = abs(margin)
    probes = (_probe_is_straight(abs(ax + m * cx), ay + m * cy, params) for cx, cy in _PROBE_DIRECTIONS)
    return any(probes) if margin > 0.0 else all(probes)


def _tapered_margin(x: float, y: float, params: GameParams, margin: float, reach: float) -> float:
    """``margin`` scaled by 1 - d / ``reach`` (0 beyond), d the state's distance to the barrier."""
    if margin == 0.0 or reach == math.inf:
        return margin
    return margin * max(0.0, 1.0 - partition.barrier_distance(x, y, params) / reach)


def feedback_control(
    x: float,
    y: float,
    params: GameParams,
    dt: float,
    dispersal_sign: float = 1.0,
    boundary_layer: float = 0.0,
    straight_margin: float = 0.0,
    margin_reach: float = math.inf,
) -> tuple[float, float]:
    """``feedback_wheel_speeds`` for one state on plain floats (the per-step path of the pursuers).

    ``boundary_layer`` (rad, default 0: Theorem 1 exactly) is the half-width of a band of bearings about the
    universal surface (x = 0, |y| >= y_c) that counts as on it, for a law fed *estimated* states: inside it
    the pursuer drives straight, outside it every rotation stops short of the axis by the band's width.
    Sliding-mode control's boundary layer (docs/visual.md, "Boundary layer"): without it, an estimate that
    centres the evader to within its error e puts the true state on either side of the US at random, the
    optimal evader runs to whichever side that is, and each change of side costs the pursuer a rotation of
    about 2e; with it the evader stays on one side for a one-off cost of about (dV/dphi) * boundary_layer.

    ``straight_margin`` (m, default 0: Theorem 1's R_S) widens (> 0) or narrows (< 0) R_S off the universal
    surface by that distance (``straight_region_with_margin``): a hysteresis band for a law fed estimates, which
    passes +band while it drives straight and -band while it rotates. Region I's edge from C(S) to the focal
    point is a barrier where V jumps (docs/value.md) and along which optimal play can run; a certainty-
    equivalent law flips between rotation and driving on every few millimetres of error there: a step of
    rotation just inside lets the evader cross (the jump), a step of driving just outside costs ~0.04 s
    (tests/game/test_law.py; docs/sensing_adversaries.md, "Theorem 1 fed estimates"). ``margin_reach`` (m,
    default inf: the whole band everywhere) tapers the band to the barrier: its full width on the barrier, none
    at ``margin_reach`` from it and beyond (`partition.barrier_distance`), linearly between, so that the taper
    adds no switching surface of its own. Away from the barrier R_S's edge is the transition surface, where V is
    continuous and a late switch only costs.
    """
    sx = -1.0 if x < 0 else 1.0
    sy = dispersal_sign if y == 0 else (-1.0 if y < 0 else 1.0)
    vp, b = params.v_pursuer, params.b
    needed = math.atan2(abs(x), abs(y))
    if boundary_layer > 0.0 and abs(y) >= params.y_c:  # beyond y_c every off-axis state is in R_R
        if needed <= boundary_layer:
            return sy * vp, sy * vp
        needed -= boundary_layer
    elif (
        straight_region_with_margin(x, y, params, margin)
        if (margin := _tapered_margin(x, y, params, straight_margin, margin_reach))
        else partition.classify_state(x, y, params) != partition.REGION_ROTATE
    ):
        return sy * vp, sy * vp
    turn = needed / dt if needed < params.omega_max * dt else params.omega_max
    nu = sy * (vp - b * turn)
    omega = -sx * sy * turn
    return nu - b * omega, nu + b * omega
