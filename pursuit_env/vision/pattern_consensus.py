"""Markers identified among distractors by geometric consistency: a RANSAC over identities (docs/realistic.md,
"Distractor rejection"; the estimator is `pattern_pose.PatternPoseEstimator.estimate_candidates`).

A pose hypothesis from a minimal set of 3 candidates of 3 different markers (`minimal_poses`, closed form: the
bearing constraints are linear in (x, y, cos psi, sin psi)), scored by how many markers have a candidate within a
gate of the bearing the hypothesis predicts for them (at most one per marker), refitted on its inliers; the
consensus wins. With a prior (the previous pose carried to this frame) the candidates are gated first and a
tracked frame costs one small fit. Deterministic: hypotheses are enumerated, heaviest blobs first, with an adaptive
stopping rule, no random draws.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from pursuit_env.vision.pattern_geometry import (
    MIN_POINTS_PATTERN,
    fit_pose,
)

INLIER_GATE = 5.0
"""Candidate-fit inlier gate: a candidate is taken for its marker when its bearing lies within INLIER_GATE x the
bearing noise of the fitted pattern's prediction (0.5 px noise, blur and the partial cover of a disc by its
neighbours stay inside it)."""
SCORE_GATE = 6.0
"""Hypothesis scoring gate, x the bearing noise: a pose from 3 noisy bearings predicts the other markers'
bearings a few times worse than they are measured, so the hypotheses are scored with a wider gate than the
refitted consensus."""
TRACK_ALLOWANCE = 0.03
"""Motion the prior does not predict between two frames (rad, added to the tracking gate): the evader's own
motion and body turn, odometry errors and the frame's latency; larger changes (a body heading that jumps with
the evader's velocity) fail the tracked fit, and the search over hypotheses takes over."""
ELEVATION_TOLERANCE = 0.15
"""With the candidates' elevations (the image row, for the markers' known heights), a candidate is also taken for its
marker only if its elevation lies within the inlier gate plus this fraction of the predicted elevation: the
bearing-only fit fixes the range to about 15 % at worst (4 collinear markers of one face, far away), and the
elevation of a marker scales as 1 / range. It tells apart poses the bearings alone cannot (the 4 markers of the
back face fit a pose at half the true range as well) and distractors at other heights."""
MIN_INLIERS = 4
"""Markers a consensus needs at (re)acquisition: one more than the minimum 3, so that it is tested at all (any 3
bearings fit a pose exactly). While tracking, 3 suffice if their pose stays near the prior."""
MAX_HYPOTHESES = 3000
"""At most this many minimal sets are scored at (re)acquisition."""
CONFIDENCE = 0.999
"""Adaptive stopping: the hypotheses stop once one of all-inlier triples has been drawn with this probability,
for the inlier ratio of the best consensus so far."""
_CHUNK = 256  # hypotheses scored per vectorized batch
_POOL = 40  # candidates the minimal sets are drawn from at most
_REFINE = 5  # best-scoring hypotheses refitted at acquisition
_GN_TOL = 1e-5  # m, rad: Gauss-Newton converges quadratically, the last step's error is ~1e-9, far below the noise
_MIN_RANGE, _MAX_RANGE = 0.2, 60.0  # m: a hypothesis outside is not a pattern in front of the camera

def _wrap(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _det3(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """Determinants of a stack of 3x3 matrices (..., 3, 3), by cofactors (faster than LU at this size)."""
    return (
        M[..., 0, 0] * (M[..., 1, 1] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 1])
        - M[..., 0, 1] * (M[..., 1, 0] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 0])
        + M[..., 0, 2] * (M[..., 1, 0] * M[..., 2, 1] - M[..., 1, 1] * M[..., 2, 0])
    )


_MINORS = ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2))


def minimal_poses(
    bearings: NDArray[np.float64], markers_xy: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Poses (H, 3) = (x, y, psi) in the camera's frame from the bearings (H, 3) of 3 markers each, at body-frame
    top-view positions (H, 3, 2), in closed form; and a mask (H,) of the valid ones.

    A marker at body (a, b) seen at bearing t lies on its ray: X cos t - Y sin t = 0 with (X, Y) as in
    `marker_bearings`, i.e. x cos t - y sin t + c (b cos t + a sin t) + s (a cos t - b sin t) = 0, linear in
    v = (x, y, c, s) = (x, y, cos psi, sin psi). Three markers give a 3x4 system whose null vector (its signed 3x3
    minors) is v up to scale: scaled to c^2 + s^2 = 1 and signed so that the markers lie ahead along their rays.
    Invalid: no rotation part (degenerate triple), markers on both sides of the camera, range outside 0.2-60 m.
    """
    t = np.asarray(bearings, dtype=float)
    m = np.asarray(markers_xy, dtype=float)
    if t.ndim != 2 or t.shape[1] != 3 or m.shape != (*t.shape, 2):
        raise ValueError(f"bearings must be (H, 3) and markers_xy (H, 3, 2), got {t.shape} and {m.shape}")
    ct, st = np.cos(t), np.sin(t)
    a, b = m[..., 0], m[..., 1]
    A = np.stack((ct, -st, b * ct + a * st, a * ct - b * st), axis=-1)
    v = np.empty((len(t), 4))
    for k, cols in enumerate(_MINORS):
        v[:, k] = _det3(A[:, :, cols]) if k % 2 == 0 else -_det3(A[:, :, cols])
    n = np.hypot(v[:, 2], v[:, 3])
    ok = n > 1e-9 * np.prod(np.sqrt(np.einsum("hij,hij->hi", A, A)), axis=1)  # vs the rows' scale: rank < 3
    v /= np.where(ok, n, 1.0)[:, None]
    X = v[:, :1] + a * v[:, 3:] + b * v[:, 2:3]
    Y = v[:, 1:2] - a * v[:, 2:3] + b * v[:, 3:]
    ahead = X * st + Y * ct
    flip = ahead.sum(axis=1) < 0.0
    v[flip] *= -1.0
    ahead[flip] *= -1.0
    r = np.hypot(v[:, 0], v[:, 1])
    ok &= np.all(ahead > 0.0, axis=1) & (r > _MIN_RANGE) & (r < _MAX_RANGE)
    return np.column_stack((v[:, 0], v[:, 1], np.arctan2(v[:, 3], v[:, 2]))), ok


@lru_cache(maxsize=64)
def _triples(m: int) -> NDArray[np.intp]:
    """Index triples i < j < k of range(m) (T, 3), read-only (cached)."""
    i, j, k = np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")
    keep = (i < j) & (j < k)
    out = np.column_stack((i[keep], j[keep], k[keep])).astype(np.intp)
    out.flags.writeable = False
    return out


def _gauss_newton(
    t: list[float], mxy: NDArray[np.float64], start: NDArray[np.float64], iterations: int = 8
) -> NDArray[np.float64]:
    """`fit_pose`'s least squares on bearings ``t`` (K,) of markers at body points ``mxy`` (K, 2) from a nearby start
    (a tracked prior, a minimal-set pose): undamped Gauss-Newton steps with the 3x3 normal equations solved in
    closed form, a few times cheaper per frame than the damped fit; it hands over to `fit_pose` if a step does not
    lower the cost. The per-marker arithmetic is on Python floats (a handful of markers: numpy's per-call cost
    would dominate), the same operations in the same order as the array form; the products of the normal
    equations stay numpy's."""
    x, y, psi = (float(v) for v in start)
    prev, last = (x, y, psi), math.inf
    pi, two_pi = math.pi, 2.0 * math.pi
    for _ in range(iterations):
        c, s = math.cos(psi), math.sin(psi)
        XY = (mxy @ np.array([[s, -c], [c, s]])).tolist()  # marker offsets in the camera frame (as _marker_positions)
        res, j0, j1, j2 = [], [], [], []
        singular = False
        for (ox, oy), ti in zip(XY, t, strict=True):
            X, Y = ox + x, oy + y
            d2 = X * X + Y * Y
            res.append((math.atan2(X, Y) - ti + pi) % two_pi - pi)
            if d2 == 0.0:  # a marker at the camera: no bearing gradient
                singular = True
                continue
            # d t / d (x, y, psi) = (Y, -X, (Y dX/dpsi - X dY/dpsi)) / d2, (dX, dY)/dpsi = (-oy, ox)
            j0.append(Y / d2)
            j1.append(-X / d2)
            j2.append((-Y * oy - X * ox) / d2)
        r = np.array(res)
        cost = float(r @ r)
        if cost > last:
            return fit_pose(np.array(t), mxy, np.array(prev))[0]
        if singular:
            return fit_pose(np.array(t), mxy, np.array([x, y, psi]))[0]
        J = np.array((j0, j1, j2))
        (h00, h01, h02), (_, h11, h12), (_, _, h22) = (J @ J.T).tolist()
        g0, g1, g2 = (J @ r).tolist()
        m00, m01, m02 = h11 * h22 - h12 * h12, h02 * h12 - h01 * h22, h01 * h12 - h02 * h11
        det = h00 * m00 + h01 * m01 + h02 * m02
        if not det > 1e-300:  # singular (fewer than 3 independent bearings): the damped fit copes
            return fit_pose(np.array(t), mxy, np.array([x, y, psi]))[0]
        m11, m12, m22 = h00 * h22 - h02 * h02, h01 * h02 - h00 * h12, h00 * h11 - h01 * h01
        dx = -(m00 * g0 + m01 * g1 + m02 * g2) / det
        dy = -(m01 * g0 + m11 * g1 + m12 * g2) / det
        dp = -(m02 * g0 + m12 * g1 + m22 * g2) / det
        prev, last = (x, y, psi), cost
        x, y, psi = x + dx, y + dy, psi + dp
        if max(abs(dx), abs(dy), abs(dp)) < _GN_TOL:
            break
    return np.array([x, y, psi])


class CandidateFit(NamedTuple):
    """The consensus of `robust_pattern_fit`.

    state: pose (x, y, psi) in the camera's frame (NaN if none); rms: bearing residual of its inliers (rad);
    assignment: for each marker the index of the candidate taken for it, -1 for none; n_inliers: markers
    taken; ok: a consensus was accepted; reason: why not; acquired: it came from the search over hypotheses
    (False: from the tracked prior); n_hypotheses: minimal sets scored.
    """

    state: NDArray[np.float64]
    rms: float
    assignment: NDArray[np.intp]
    n_inliers: int
    ok: bool
    reason: str
    acquired: bool
    n_hypotheses: int


class _Candidates:
    """The candidates as the fit sees them: marker (M,), bearing (M,), the marker's body top-view point (M, 2),
    and optionally its height over the camera (M,) and the candidate's elevation (M,); as arrays (the search over
    hypotheses) and as Python lists (the per-candidate arithmetic of the tracked fit)."""

    __slots__ = ("mk", "t", "mxy", "mz", "elev", "mk_list", "t_list", "xy_list", "mz_list", "elev_list")

    def __init__(
        self,
        mk: NDArray[np.intp],
        t: NDArray[np.float64],
        mxy: NDArray[np.float64],
        mz: NDArray[np.float64] | None,
        elev: NDArray[np.float64] | None,
    ) -> None:
        self.mk, self.t, self.mxy, self.mz, self.elev = mk, t, mxy, mz, elev
        self.mk_list: list[int] = mk.tolist()
        self.t_list: list[float] = t.tolist()
        self.xy_list: list[list[float]] = mxy.tolist()
        self.mz_list: list[float] | None = None if mz is None else mz.tolist()
        self.elev_list: list[float] | None = None if elev is None else elev.tolist()

    def take(self, idx: NDArray[np.intp]) -> _Candidates:
        return _Candidates(
            self.mk[idx], self.t[idx], self.mxy[idx],
            None if self.mz is None else self.mz[idx], None if self.elev is None else self.elev[idx],
        )


def _elevation_ok(
    X: NDArray[np.float64], Y: NDArray[np.float64], c: _Candidates, gate: float
) -> NDArray[np.bool_] | None:
    """Whether each candidate's elevation agrees with its marker's at the predicted positions (X, Y) (None:
    elevations not given)."""
    if c.elev is None:
        return None
    e = np.arctan2(c.mz, np.hypot(X, Y))
    return np.abs(e - c.elev) < gate + ELEVATION_TOLERANCE * np.abs(e)


def _associate(state: tuple[float, float, float], c: _Candidates, gate: float) -> tuple[dict[int, int], list[float]]:
    """For each marker, the candidate nearest in bearing to the pose's prediction within ``gate`` (and agreeing
    in elevation, when known), as {marker: candidate} (ties: the first candidate); and every candidate's bearing
    residual (M,). Per candidate on Python floats, the arithmetic of `_marker_positions` and `_elevation_ok`."""
    x, y, psi = state
    co, si = math.cos(psi), math.sin(psi)
    pi, two_pi = math.pi, 2.0 * math.pi
    X = [x + a * si + b * co for a, b in c.xy_list]
    Y = [y - a * co + b * si for a, b in c.xy_list]
    r = [(math.atan2(u, v) - ti + pi) % two_pi - pi for u, v, ti in zip(X, Y, c.t_list, strict=True)]
    inside = [k for k, rk in enumerate(r) if abs(rk) < gate]
    if inside and c.elev_list is not None:
        h = np.hypot(np.array([X[k] for k in inside]), np.array([Y[k] for k in inside])).tolist()
        mz, elev, tol = c.mz_list, c.elev_list, ELEVATION_TOLERANCE
        kept = []
        for k, hk in zip(inside, h, strict=True):
            e = math.atan2(mz[k], hk)
            if abs(e - elev[k]) < gate + tol * abs(e):
                kept.append(k)
        inside = kept
    best: dict[int, int] = {}
    mk = c.mk_list
    for k in inside:
        j = best.get(mk[k])
        if j is None or abs(r[k]) < abs(r[j]):
            best[mk[k]] = k
    return best, r


Visibility = Callable[[NDArray[np.float64]], NDArray[np.bool_]]
"""Markers (N,) bool the evader's body leaves in view for a pose (x, y, psi) in the camera's frame."""


def _refine(
    state: NDArray[np.float64], c: _Candidates, first_gate: float, gate: float, n_markers: int,
    visible: Visibility | None = None, biased: NDArray[np.bool_] | None = None, min_unbiased: int = MIN_INLIERS,
) -> tuple[NDArray[np.float64], float, NDArray[np.intp]]:
    """Associate within ``first_gate``, fit, re-associate within ``gate`` (only the markers ``visible`` leaves in
    view) and refit until the inliers settle: (state, rms of the fitted inliers' bearings, assignment). The
    ``biased`` inliers are left out of the fit while ``min_unbiased`` others remain."""
    pose = (float(state[0]), float(state[1]), float(state[2]))
    sel, r = _associate(pose, c, first_gate)
    biased_list = None if biased is None else biased.tolist()
    idx: list[int] = []
    for _ in range(4):
        idx = [sel[m] for m in sorted(sel)]  # the inliers in marker order
        if len(idx) < MIN_POINTS_PATTERN:
            return state, math.inf, _assignment(sel, n_markers)
        if biased_list is not None:
            clean = [k for k in idx if not biased_list[k]]
            if len(clean) >= min_unbiased:
                idx = clean
        state = _gauss_newton([c.t_list[k] for k in idx], c.mxy[idx], state)
        pose = (float(state[0]), float(state[1]), float(state[2]))
        new, r = _associate(pose, c, gate)
        if visible is not None:  # a candidate where the body hides its marker is a distractor
            shown = visible(state).tolist()
            new = {m: k for m, k in new.items() if shown[m]}
        if new == sel:
            break
        sel = new
    if len(sel) < MIN_POINTS_PATTERN:
        return state, math.inf, _assignment(sel, n_markers)
    ri = np.array([r[k] for k in idx])  # the fitted inliers' residuals at the last state
    return state, float(math.sqrt(float(ri @ ri) / len(idx))), _assignment(sel, n_markers)


def _assignment(sel: dict[int, int], n_markers: int) -> NDArray[np.intp]:
    """The assignment array (N,): each marker's candidate, -1 for none."""
    out = [-1] * n_markers
    for m, k in sel.items():
        out[m] = k
    return np.array(out, dtype=np.intp)


def robust_pattern_fit(
    marker: NDArray[np.intp],
    bearings: NDArray[np.float64],
    markers_xy: NDArray[np.float64],
    bearing_std: float,
    prior: NDArray[np.float64] | None = None,
    *,
    weight: NDArray[np.float64] | None = None,
    elevations: NDArray[np.float64] | None = None,
    markers_z: NDArray[np.float64] | None = None,
    visible: Visibility | None = None,
    biased: NDArray[np.bool_] | None = None,
    track_allowance: float = TRACK_ALLOWANCE,
    min_inliers: int = MIN_INLIERS,
    max_hypotheses: int = MAX_HYPOTHESES,
    check: bool = True,
) -> CandidateFit:
    """The evader's pose from candidate blobs of the markers' colours, with distractors among them (module
    docstring): a RANSAC over identities.

    ``marker`` (M,): the marker each candidate could be (its colour); ``bearings`` (M,): its bearing (rad);
    ``markers_xy`` (N, 2): the pattern's top-view body points; ``bearing_std``: one marker's bearing noise (rad),
    which sets the gates; ``prior``: the pose predicted for this frame (tracking), or None (acquisition);
    ``weight`` (M,): blob weights, heavier candidates are tried first in the hypotheses (default: in the given
    order); ``elevations`` (M,) and ``markers_z`` (N,): the candidates' elevations above the camera's horizontal
    plane (rad) and the markers' heights over the camera (m), given together: a candidate must then agree in
    elevation too (``ELEVATION_TOLERANCE``); ``visible``: which markers the body leaves in view for a pose (Sec. 5's
    self-occlusion), when the world hides them: a candidate for a hidden marker is then not taken; ``biased``
    (M,): candidates whose centroid another blob's overlap biases, which identify their marker but are left out
    of the final fit while ``min_inliers`` others remain. The pose is fitted to the bearings only (Sec. 4's 1D
    views).

    With a prior, the candidates within ``INLIER_GATE`` x noise + ``track_allowance`` of the predicted bearings
    are fitted from the prior; if that leaves no consensus (``min_inliers`` markers, or 3 that keep the pose near
    the prior) the search over minimal sets runs, up to ``max_hypotheses`` of them.

    ``check=False`` skips the validation of the inputs (a caller whose candidates come from its own detector,
    once per frame); bad input then gives undefined results instead of a ValueError.
    """
    mk = np.asarray(marker)
    t = np.asarray(bearings, dtype=float)
    mxy_all = np.asarray(markers_xy, dtype=float)
    n_markers = len(mxy_all)
    if biased is not None:
        biased = np.asarray(biased, dtype=bool)
    if check:
        _check_fit_inputs(mk, t, mxy_all, bearing_std, prior, weight, elevations, markers_z, biased,
                          track_allowance, min_inliers, max_hypotheses)
    mk = mk.astype(np.intp)
    if elevations is not None:
        z = np.asarray(markers_z, dtype=float)
        cands = _Candidates(mk, t, mxy_all[mk], z[mk], np.asarray(elevations, dtype=float))
    else:
        cands = _Candidates(mk, t, mxy_all[mk], None, None)
    gate = INLIER_GATE * bearing_std
    none = np.full(n_markers, -1, dtype=np.intp)
    n_colours = int(np.count_nonzero(np.bincount(mk, minlength=n_markers))) if mk.size else 0
    if n_colours < MIN_POINTS_PATTERN:
        reason = f"{n_colours} marker colours seen, the fit needs {MIN_POINTS_PATTERN}"
        return CandidateFit(np.full(3, np.nan), math.nan, none, 0, False, reason, False, 0)
    if prior is not None:
        p = np.asarray(prior, dtype=float)
        state, rms, sel = _refine(p, cands, gate + track_allowance, gate, n_markers, visible, biased, min_inliers)
        n_in = int(np.count_nonzero(sel >= 0))
        near = math.hypot(state[0] - p[0], state[1] - p[1]) <= track_allowance * max(math.hypot(p[0], p[1]), 1.0)
        if math.isfinite(rms) and (n_in >= min_inliers or n_in == MIN_POINTS_PATTERN and near):
            return CandidateFit(state, rms, sel, n_in, True, "", False, 0)
    return _acquire(cands, n_markers, bearing_std, weight, min_inliers, max_hypotheses, prior, visible, biased)


def _check_fit_inputs(
    mk: NDArray[np.intp], t: NDArray[np.float64], mxy_all: NDArray[np.float64], bearing_std: float,
    prior: NDArray[np.float64] | None, weight: NDArray[np.float64] | None, elevations: NDArray[np.float64] | None,
    markers_z: NDArray[np.float64] | None, biased: NDArray[np.bool_] | None, track_allowance: float,
    min_inliers: int, max_hypotheses: int,
) -> None:
    """`robust_pattern_fit`'s validation: a ValueError naming the culprit."""
    n_markers = len(mxy_all)
    if mk.ndim != 1 or t.shape != mk.shape or not (mk.size == 0 or np.issubdtype(mk.dtype, np.integer)):
        raise ValueError(f"marker must be integer (M,) and bearings (M,), got {mk.shape} and {t.shape}")
    if mxy_all.ndim != 2 or mxy_all.shape[1] != 2:
        raise ValueError(f"markers_xy must be (N, 2), got {mxy_all.shape}")
    if mk.size and (mk.min() < 0 or mk.max() >= n_markers):
        raise ValueError(f"marker indices must lie in [0, {n_markers}), got {mk.min()}..{mk.max()}")
    if not np.all(np.isfinite(t)):
        raise ValueError("bearings must be finite (pass only the candidates found)")
    if not (math.isfinite(bearing_std) and bearing_std > 0):
        raise ValueError(f"bearing_std must be positive, got {bearing_std!r}")
    if isinstance(min_inliers, bool) or int(min_inliers) != min_inliers or min_inliers < MIN_POINTS_PATTERN:
        raise ValueError(f"min_inliers must be an integer >= {MIN_POINTS_PATTERN}, got {min_inliers!r}")
    if isinstance(max_hypotheses, bool) or int(max_hypotheses) != max_hypotheses or max_hypotheses < 1:
        raise ValueError(f"max_hypotheses must be a positive integer, got {max_hypotheses!r}")
    if not (math.isfinite(track_allowance) and track_allowance >= 0):
        raise ValueError(f"track_allowance must be a non-negative number, got {track_allowance!r}")
    if weight is not None and np.shape(weight) != mk.shape:
        raise ValueError(f"weight must have shape {mk.shape}, got {np.shape(weight)}")
    if biased is not None and biased.shape != mk.shape:
        raise ValueError(f"biased must have shape {mk.shape}, got {biased.shape}")
    if (elevations is None) != (markers_z is None):
        raise ValueError("elevations and markers_z go together: give both or neither")
    if elevations is not None:
        elev = np.asarray(elevations, dtype=float)
        z = np.asarray(markers_z, dtype=float)
        if elev.shape != mk.shape or z.shape != (n_markers,) or not np.all(np.isfinite(elev)):
            raise ValueError(f"elevations must be finite {mk.shape} and markers_z ({n_markers},), "
                             f"got {elev.shape} and {z.shape}")
    if prior is not None:
        p = np.asarray(prior, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"prior must be a finite (x, y, psi), got {prior!r}")


def _acquire(
    cands: _Candidates, n_markers: int, bearing_std: float, weight: NDArray[np.float64] | None, min_inliers: int,
    max_hypotheses: int, prior: NDArray[np.float64] | None, visible: Visibility | None,
    biased: NDArray[np.bool_] | None,
) -> CandidateFit:
    """The search over minimal sets of `robust_pattern_fit`."""
    M = len(cands.mk)
    order = np.lexsort((-np.asarray(weight, dtype=float) if weight is not None else np.arange(M), cands.mk))
    c = cands.take(order)
    mk, t = c.mk, c.t
    rank = np.arange(M) - np.searchsorted(mk, mk, side="left")  # 0: the heaviest blob of its colour
    # hypotheses from the heaviest blobs of each colour, at most _POOL of them (several targets x distractors)
    depth = max(1, int(np.searchsorted(np.cumsum(np.bincount(rank)), _POOL, side="right")))
    pool = np.flatnonzero(rank < depth)
    tri = pool[_triples(len(pool))]
    tri = tri[(mk[tri[:, 0]] != mk[tri[:, 1]]) & (mk[tri[:, 1]] != mk[tri[:, 2]])]
    tri = tri[np.argsort(rank[tri].sum(axis=1), kind="stable")[:max_hypotheses]]
    starts = np.flatnonzero(np.r_[True, mk[1:] != mk[:-1]])
    score_gate = SCORE_GATE * bearing_std
    g2 = score_gate**2
    a, b = c.mxy[:, 0], c.mxy[:, 1]
    scored_states: list[NDArray[np.float64]] = []
    scored_costs: list[NDArray[np.float64]] = []
    extra = None if prior is None else np.asarray(prior, dtype=float)[None]  # the lost track competes too
    n_best, n_scored = 0, 0
    for i in range(0, len(tri), _CHUNK):
        chunk = tri[i : i + _CHUNK]
        states, valid = minimal_poses(t[chunk], c.mxy[chunk])
        states = states[valid]
        n_scored += len(chunk)
        if extra is not None:
            states, extra = np.vstack((extra, states)), None
        if len(states):
            cs, sn = np.cos(states[:, 2:]), np.sin(states[:, 2:])
            X, Y = states[:, :1] + a * sn + b * cs, states[:, 1:2] - a * cs + b * sn
            r2 = np.minimum(_wrap(np.arctan2(X, Y) - t) ** 2, g2)
            elev_ok = _elevation_ok(X, Y, c, score_gate)
            if elev_ok is not None:
                r2 = np.where(elev_ok, r2, g2)
            e2 = np.minimum.reduceat(r2, starts, axis=1)  # the best candidate of each colour
            scored_states.append(states)
            scored_costs.append(e2.sum(axis=1))
            n_best = max(n_best, int(np.max(np.count_nonzero(e2 < g2, axis=1))))
        p_good = (n_best / len(pool)) ** 3  # chance that a triple is all inliers, for the best consensus so far
        if p_good >= 1.0 or n_scored * math.log1p(-p_good) <= math.log1p(-CONFIDENCE):
            break
    none = np.full(n_markers, -1, dtype=np.intp)
    if not scored_costs:
        return CandidateFit(np.full(3, np.nan), math.nan, none, 0, False, "no valid pose hypothesis", True, n_scored)
    states = np.vstack(scored_states)
    top = np.argsort(np.concatenate(scored_costs), kind="stable")[:_REFINE]
    best: tuple[int, float, NDArray[np.float64], NDArray[np.intp]] | None = None
    for h in top:
        state, rms, sel = _refine(states[h], c, score_gate, INLIER_GATE * bearing_std, n_markers, visible,
                                  None if biased is None else biased[order], min_inliers)
        n_in = int(np.count_nonzero(sel >= 0))
        if math.isfinite(rms) and (best is None or n_in > best[0] or n_in == best[0] and rms < best[1]):
            best = (n_in, rms, state, sel)
    if best is None or best[0] < min_inliers:
        n = 0 if best is None else best[0]
        return CandidateFit(np.full(3, np.nan), math.nan, none, n, False,
                            f"no consensus of {min_inliers} markers (best {n})", True, n_scored)
    n_in, rms, state, sel = best
    sel = np.where(sel >= 0, order[np.maximum(sel, 0)], -1)  # back to the caller's candidate indices
    return CandidateFit(state, rms, sel, n_in, True, "", True, n_scored)
