"""The reduced-space partition into R_S (drive straight) and R_R (rotate in place) (Sec. 3, Table 1).

Quadrant 1 (x >= 0, y >= 0) is the paper's; the other three are its mirror images: x -> -x swaps the
rotation direction, y -> -y means the DDR drives backward (ERRATA, "Quadrants").

Geometry used throughout (derived in docs/errata.md and checked in tests/game/test_partition.py): every
straight optimal path of the first phase in retro-time (Eq. 11 with s for S) leaves the usable-part point
C(s) = l (sin s, cos s) with velocity (-Ve sin s, Vp - Ve cos s) and reaches the *focal point*
F = (0, y_c) at tau = l/Ve, whatever s. So Region I is the union of the segments from C(s) towards F,
|s| <= S, cut at the switching time tau_s(s) = b cos s / (Vp sin s) (Lemma 6) where that comes first.
Inverting that family in closed form gives the transition surface without Eq. 7's extraneous roots.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from pursuit_env.params import GameParams

REGION_CAPTURED = 0
REGION_STRAIGHT = 1  # R_S = US u Region I
REGION_ROTATE = 2  # R_R = Region II u Region III u DS
REGION_NAMES = {REGION_CAPTURED: "captured", REGION_STRAIGHT: "R_S", REGION_ROTATE: "R_R"}


def fold_to_first_quadrant(reduced_state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mirror states into quadrant 1: returns (|x|, |y|) and the signs of x and y (0 maps to +1)."""
    q = np.asarray(reduced_state, dtype=float)
    sx = np.where(q[..., 0] < 0, -1.0, 1.0)
    sy = np.where(q[..., 1] < 0, -1.0, 1.0)
    return np.abs(q), sx, sy


def switching_retro_time(s: np.ndarray, params: GameParams) -> np.ndarray:
    """Lemma 6: the retro-time tau_s = b cos s / (Vp |sin s|) at which u2* switches (inf at s = 0)."""
    s = np.asarray(s, dtype=float)
    with np.errstate(divide="ignore"):
        return params.b * np.cos(s) / (params.v_pursuer * np.abs(np.sin(s)))


def straight_path_point(s: np.ndarray, tau: np.ndarray, params: GameParams) -> np.ndarray:
    """Eq. 11 with the usable-part angle s in place of S (ERRATA): the straight phase in retro-time."""
    s = np.asarray(s, dtype=float)
    tau = np.asarray(tau, dtype=float)
    vp, ve, l = params.v_pursuer, params.v_evader, params.l
    return np.stack([(l - tau * ve) * np.sin(s), l * np.cos(s) + tau * (vp - ve * np.cos(s))], axis=-1)


def straight_characteristic(reduced_state: np.ndarray, params: GameParams) -> tuple[np.ndarray, np.ndarray]:
    """Invert the straight family: the usable-part angle s and retro-time tau of a quadrant-1 state.

    The segment from the focal point F = (0, y_c) through the state meets the capture circle at C(s);
    tau = (l/Ve)(1 - 1/t) where C = F + t (q - F). NaN where the segment from F does not reach the circle
    beyond the state (the state is not on a straight path of the first phase).
    """
    q = np.asarray(reduced_state, dtype=float)
    yc, l = params.y_c, params.l
    dx = q[..., 0]
    dy = q[..., 1] - yc
    dd = dx * dx + dy * dy
    fd = yc * dy
    disc = fd * fd - dd * (yc * yc - l * l)
    # The extreme path (s = S, the barrier) is tangent to the circle at the BUP, so allow rounding there.
    tangent_tol = 1e-12 * (fd * fd + 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-fd - np.sqrt(np.maximum(disc, 0.0))) / dd
        valid = (disc >= -tangent_tol) & (t >= 1.0 - 1e-12) & (dd > 0)
        cx = t * dx
        cy = yc + t * dy
        s = np.where(valid, np.arctan2(cx, cy), np.nan)
        tau = np.where(valid, (l / params.v_evader) * (1.0 - 1.0 / t), np.nan)
    on_focus = dd == 0
    s = np.where(on_focus, 0.0, s)
    tau = np.where(on_focus, l / params.v_evader, tau)
    return s, tau


def in_region_one(reduced_state: np.ndarray, params: GameParams) -> np.ndarray:
    """Region I of quadrant 1 (and its mirror for x < 0): straight paths that reach the usable part."""
    q = np.asarray(reduced_state, dtype=float)
    s, tau = straight_characteristic(np.stack([np.abs(q[..., 0]), q[..., 1]], axis=-1), params)
    with np.errstate(invalid="ignore"):
        return (np.abs(s) <= params.S + 1e-12) & (tau <= switching_retro_time(s, params) + 1e-12)


def region_one_box(params: GameParams) -> tuple[float, float, float]:
    """(x_max, y_min, y_max) of a box around quadrant 1's Region I, with room for the classifier's tolerances.

    Region I is made of the segments from the usable part C(s) = l (sin s, cos s), |s| <= S, towards the focal
    point F = (0, y_c) (Lemma 8), so it lies in their convex hull: x <= l sin S, l cos S <= y <= y_c.
    """
    pad = 1e-6 * params.l
    return params.l * math.sin(params.S) + pad, params.l * math.cos(params.S) - pad, params.y_c + pad


def classify(reduced_state: np.ndarray, params: GameParams, r: np.ndarray | None = None) -> np.ndarray:
    """Theorem 1 as a vectorized classifier: REGION_CAPTURED (r < l), REGION_STRAIGHT or REGION_ROTATE.

    All four quadrants are handled by folding (the DDR drives backward towards an evader behind it).
    The universal surface (x = 0) and Region I are R_S; everything else outside the capture circle is R_R,
    including the dispersal surface y = 0 (merged into R_R, Sec. 3). Region I's test runs only inside
    `region_one_box`. ``r``, if given, is the states' distance hypot(x, y), already computed by the caller.
    """
    q = np.asarray(reduced_state, dtype=float)
    shape = q.shape[:-1]
    q = q.reshape(-1, 2)
    ax, ay = np.abs(q[:, 0]), np.abs(q[:, 1])
    r = np.hypot(ax, ay) if r is None else np.reshape(r, -1)
    x_max, y_min, y_max = region_one_box(params)
    straight = ax == 0
    box = (ax <= x_max) & (ay >= y_min) & (ay <= y_max)
    if np.any(box):
        straight[box] |= in_region_one(np.stack([ax[box], ay[box]], axis=-1), params)
    region = np.where(straight, REGION_STRAIGHT, REGION_ROTATE)
    return np.where(r < params.l, REGION_CAPTURED, region).astype(np.int8).reshape(shape)


@functools.lru_cache(maxsize=64)
def _scalar_constants(params: GameParams) -> tuple[float, float, float, float, float, float]:
    return (params.l, params.y_c, params.S, params.l / params.v_evader, params.b / params.v_pursuer,
            params.l * params.l)


def classify_state(x: float, y: float, params: GameParams) -> int:
    """``classify`` for one state on plain floats (the same arithmetic and tolerances), ~30x faster per call.

    For the per-step paths (env step, feedback law); tests check it against ``classify``.
    """
    l, yc, S, tau_focus, b_over_vp, l_sq = _scalar_constants(params)
    ax, ay = abs(x), abs(y)
    if math.hypot(ax, ay) < l:
        return REGION_CAPTURED
    if ax == 0.0:
        return REGION_STRAIGHT
    dy = ay - yc
    dd = ax * ax + dy * dy
    if dd == 0.0:  # the focal point (0, y_c): s = 0
        return REGION_STRAIGHT
    fd = yc * dy
    disc = fd * fd - dd * (yc * yc - l_sq)
    if disc < -1e-12 * (fd * fd + 1.0):
        return REGION_ROTATE
    t = (-fd - math.sqrt(max(disc, 0.0))) / dd
    if not t >= 1.0 - 1e-12:
        return REGION_ROTATE
    s = math.atan2(t * ax, yc + t * dy)
    if abs(s) > S + 1e-12:
        return REGION_ROTATE
    tau = tau_focus * (1.0 - 1.0 / t)
    sin_s = abs(math.sin(s))
    tau_s = math.inf if sin_s == 0.0 else b_over_vp * math.cos(s) / sin_s
    return REGION_STRAIGHT if tau <= tau_s + 1e-12 else REGION_ROTATE


@functools.lru_cache(maxsize=64)
def _barrier_segment(params: GameParams) -> tuple[float, float, float, float]:
    """The barrier's endpoints in quadrant 1: the BUP C(S) and the Lemma 1 point (ax, ay, bx, by)."""
    a, b = straight_path_point(np.array([params.S, params.S]), np.array([0.0, params.barrier_end_retro_time]), params)
    return float(a[0]), float(a[1]), float(b[0]), float(b[1])


def barrier_distance(x: float, y: float, params: GameParams) -> float:
    """Distance from the state (x, y), folded into quadrant 1, to the barrier: Region I's edge s = S from the BUP
    C(S) to the Lemma 1 point (Lemma 5, `barrier_surface`), across which the value jumps (docs/value.md). Plain
    floats, for the per-step law."""
    ax, ay, bx, by = _barrier_segment(params)
    px, py = abs(x) - ax, abs(y) - ay
    dx, dy = bx - ax, by - ay
    t = min(max((px * dx + py * dy) / (dx * dx + dy * dy), 0.0), 1.0)
    return math.hypot(px - t * dx, py - t * dy)


# --- the paper's own radial form of Theorem 1 (Lemmas 1-3), kept to cross-check and to show Eq. 7's roots ---


def lemma2_polynomial(r: np.ndarray, phi: np.ndarray, params: GameParams) -> np.ndarray:
    """Left side of Eq. 7 (= Eq. 14) as printed. Eq. 13 squared: it has extraneous roots (ERRATA)."""
    r = np.asarray(r, dtype=float)
    phi = np.asarray(phi, dtype=float)
    b, l, rv = params.b, params.l, params.rho_v
    s, c = np.sin(phi), np.cos(phi)
    return (
        r**4 * s**2 * c**2
        + r**4 * s**4
        + 2 * b * r**3 * s**3
        + b**2 * r**2 * s**2
        - rv**2 * b**2 * r**2 * c**2
        + 2 * rv * b * l * r**2 * s * c
        + 2 * rv * b**2 * l * r * c
        - l**2 * r**2 * s**2
        - 2 * b * l**2 * r * s
        - l**2 * b**2
    )


def transition_surface_function(reduced_state: np.ndarray, params: GameParams) -> np.ndarray:
    """Eq. 13 unsquared: h = x*D + b*rho_v*y - l*(x + b) with D = hypot(x + b, y); h > 0 above the TS.

    From Eq. 10 (tan s = (x+b)/y) in Eq. 12 (x = -b rho_v cos s + l sin s), multiplied by D > 0; no
    squaring, so no extraneous roots. Valid in quadrant 1 for y > 0.
    """
    q = np.asarray(reduced_state, dtype=float)
    x, y = q[..., 0], q[..., 1]
    b, l = params.b, params.l
    return x * np.hypot(x + params.b, y) + b * params.rho_v * y - l * (x + b)


def barrier_radius(phi: np.ndarray, params: GameParams) -> np.ndarray:
    """Lemma 3, Eq. 15: distance r_B from the origin to the barrier along bearing phi."""
    phi = np.asarray(phi, dtype=float)
    vp, ve, l, S = params.v_pursuer, params.v_evader, params.l, params.S
    return vp * l * np.sin(S) / (vp * np.sin(phi) - ve * np.sin(phi - S))


def classify_theorem1(
    r: np.ndarray, phi: np.ndarray, params: GameParams, *, ts_test: str = "unsquared"
) -> np.ndarray:
    """Theorem 1 (Eq. 22) in the paper's radial form for quadrant 1: True where the state is in R_R.

    ``ts_test="eq7"`` uses the printed Eq. 7 > 0 (wrong: extraneous roots); ``"unsquared"`` uses the
    unsquared Eq. 13 (correct). phi_B = S (Lemma 5). Points with r < l are not in R_R.
    """
    r = np.asarray(r, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if ts_test == "eq7":
        above_ts = lemma2_polynomial(r, phi, params) > 0
    elif ts_test == "unsquared":
        above_ts = transition_surface_function(np.stack([r * np.sin(phi), r * np.cos(phi)], -1), params) > 0
    else:
        raise ValueError(f"ts_test must be 'eq7' or 'unsquared', got {ts_test!r}")
    phi_ts, S = params.phi_ts, params.S
    with np.errstate(divide="ignore", invalid="ignore"):
        rb = barrier_radius(phi, params)
    rotate = np.where(
        (phi > 0) & (phi < phi_ts),
        above_ts,
        np.where((phi >= phi_ts) & (phi <= S), r > rb, (phi > S) & (phi <= np.pi / 2)),
    )
    return rotate & (r >= params.l)


# --- the singular surfaces, as curves the plots can draw (quadrant 1) ---


def usable_part(params: GameParams, n: int = 100) -> np.ndarray:
    """The usable part: the arc of the capture circle with |s| <= S, shape (n, 2), quadrant 1 half."""
    s = np.linspace(0.0, params.S, n)
    return params.l * np.stack([np.sin(s), np.cos(s)], axis=-1)


def transition_surface(params: GameParams, n: int = 200) -> np.ndarray:
    """The TS: switching points of the straight paths, s from atan(rho_v rho_d) to S (Lemma 8, Eq. 12)."""
    s = np.linspace(params.tributary_angle, params.S, n)
    return straight_path_point(s, switching_retro_time(s, params), params)


def barrier_surface(params: GameParams, n: int = 50) -> np.ndarray:
    """The BS: the straight path from the BUP (s = S) up to the Lemma 1 point (Eq. 5)."""
    tau = np.linspace(0.0, params.barrier_end_retro_time, n)
    return straight_path_point(np.full(n, params.S), tau, params)


def universal_surface(params: GameParams, r_max: float = 6.0) -> np.ndarray:
    """The US: the positive y-axis from y_c = l/rho_v outwards."""
    return np.array([[0.0, params.y_c], [0.0, max(r_max, params.y_c)]])


def dispersal_surface(params: GameParams, r_max: float = 6.0) -> np.ndarray:
    """The DS: the positive x-axis outside the capture circle (evader abeam; turn either way)."""
    return np.array([[params.l, 0.0], [r_max, 0.0]])


def tributary_boundary(params: GameParams, n: int = 200) -> np.ndarray:
    """The Region II / Region III frontier (the tributary of Fig. 2a), from (0, y_c) to the DS.

    It is the rotation-phase path that ends at F = (0, y_c), where the evader leaves at the US's escape angle
    atan(b/y_c) = atan(rho_v rho_d) off the axis: sigma seconds earlier (DDR rotating at Vp/b, evader on a
    fixed world line) the state is R(-omega sigma)(F - sigma Ve e*), R the CCW rotation, e* = (sin s*, cos s*).
    Region III (rotate until the evader is on the US) lies above it, Region II (reach the TS) below.
    """
    s = params.tributary_angle
    e = np.array([np.sin(s), np.cos(s)])
    focal = np.array([0.0, params.y_c])

    def point(sig: np.ndarray) -> np.ndarray:
        a = -params.omega_max * sig
        v = focal - sig[..., None] * params.v_evader * e
        c, sn = np.cos(a), np.sin(a)
        return np.stack([c * v[..., 0] - sn * v[..., 1], sn * v[..., 0] + c * v[..., 1]], axis=-1)

    grid = np.linspace(0.0, 2.0 * np.pi / params.omega_max, 4000)
    k = int(np.argmax(point(grid)[:, 1] <= 0.0))
    lo, hi = grid[k - 1], grid[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if point(np.array(mid))[1] > 0 else (lo, mid)
    return point(np.linspace(0.0, hi, n))
