"""The tracked fit's per-candidate arithmetic (`pattern_consensus._associate`, `_gauss_newton`, `_refine`) and
`pattern_geometry.bearing_jacobian` run on Python floats for speed: they must give the array form's results bit
for bit. The array form is written out here as the reference (the code these replaced), and both are run on
random poses, noisy bearings, distractors, elevations, occlusion and biased candidates."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.vision import pattern_consensus as pc
from pursuit_env.vision.pattern_geometry import (
    MIN_POINTS_PATTERN,
    _jacobian_at,
    _marker_positions,
    bearing_jacobian,
    fit_pose,
    marker_bearings,
)

PATTERN = MarkerPattern()
MARKERS = PATTERN.body_points[:, :2]
HEIGHTS = PATTERN.body_points[:, 2] - 0.3
SIGMA = 3.4e-3


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _reference_gauss_newton(t: np.ndarray, mxy: np.ndarray, start: np.ndarray, iterations: int = 8) -> np.ndarray:
    x, y, psi = (float(v) for v in start)
    prev, last = np.array([x, y, psi]), math.inf
    for _ in range(iterations):
        c, s = math.cos(psi), math.sin(psi)
        XY = mxy @ np.array([[s, -c], [c, s]])
        X, Y = XY[:, 0] + x, XY[:, 1] + y
        d2 = X * X + Y * Y
        r = _wrap(np.arctan2(X, Y) - t)
        cost = float(r @ r)
        if cost > last:
            return fit_pose(t, mxy, prev)[0]
        J = np.stack((Y, -X, -Y * XY[:, 1] - X * XY[:, 0])) / d2
        (h00, h01, h02), (_, h11, h12), (_, _, h22) = (J @ J.T).tolist()
        g0, g1, g2 = (J @ r).tolist()
        m00, m01, m02 = h11 * h22 - h12 * h12, h02 * h12 - h01 * h22, h01 * h12 - h02 * h11
        det = h00 * m00 + h01 * m01 + h02 * m02
        if not det > 1e-300:
            return fit_pose(t, mxy, np.array([x, y, psi]))[0]
        m11, m12, m22 = h00 * h22 - h02 * h02, h01 * h02 - h00 * h12, h00 * h11 - h01 * h01
        dx = -(m00 * g0 + m01 * g1 + m02 * g2) / det
        dy = -(m01 * g0 + m11 * g1 + m12 * g2) / det
        dp = -(m02 * g0 + m12 * g1 + m22 * g2) / det
        prev, last = np.array([x, y, psi]), cost
        x, y, psi = x + dx, y + dy, psi + dp
        if max(abs(dx), abs(dy), abs(dp)) < 1e-5:
            break
    return np.array([x, y, psi])


def _reference_associate(state: np.ndarray, c: Any, gate: float, n_markers: int) -> tuple[np.ndarray, np.ndarray]:
    X, Y, _, _ = _marker_positions(state, c.mxy)
    r = _wrap(np.arctan2(X, Y) - c.t)
    a = np.abs(r)
    inside = a < gate
    if c.elev is not None:
        e = np.arctan2(c.mz, np.hypot(X, Y))
        inside &= np.abs(e - c.elev) < gate + pc.ELEVATION_TOLERANCE * np.abs(e)
    inside = np.flatnonzero(inside)
    out = np.full(n_markers, -1, dtype=np.intp)
    if inside.size:
        mk = c.mk[inside]
        if np.bincount(mk).max() > 1:
            order = inside[np.lexsort((a[inside], mk))]
            first = np.ones(order.size, dtype=bool)
            first[1:] = c.mk[order[1:]] != c.mk[order[:-1]]
            inside, mk = order[first], c.mk[order[first]]
        out[mk] = inside
    return out, r


def _reference_refine(
    state: np.ndarray, c: Any, first_gate: float, gate: float, n_markers: int, visible: Any, biased: Any,
    min_unbiased: int,
) -> tuple[np.ndarray, float, np.ndarray]:
    sel, r = _reference_associate(state, c, first_gate, n_markers)
    for _ in range(4):
        idx = sel[sel >= 0]
        if idx.size < MIN_POINTS_PATTERN:
            return state, math.inf, sel
        if biased is not None:
            clean = idx[~biased[idx]]
            if clean.size >= min_unbiased:
                idx = clean
        state = _reference_gauss_newton(c.t[idx], c.mxy[idx], state)
        new, r = _reference_associate(state, c, gate, n_markers)
        if visible is not None:
            new[~visible(state)] = -1
        if np.array_equal(new, sel):
            break
        sel = new
    if np.count_nonzero(sel >= 0) < MIN_POINTS_PATTERN:
        return state, math.inf, sel
    ri = r[idx]
    return state, float(math.sqrt(float(ri @ ri) / idx.size)), sel


def _visibility(state: np.ndarray) -> np.ndarray:
    x, y, psi = state
    s, c = math.sin(psi), math.cos(psi)
    return PATTERN.surface.visible_from(np.array([-x * s + y * c, -x * c - y * s, 0.5]))


def _scene(rng: np.random.Generator) -> tuple[np.ndarray, Any, np.ndarray, np.ndarray]:
    """A true pose, the candidates (the visible markers' noisy bearings and elevations, distractors, sometimes a
    duplicate; sorted by marker or shuffled), a prior near the truth (sometimes far) and the biased mask."""
    state = np.array([rng.uniform(-1.5, 1.5), rng.uniform(0.8, 6.0), rng.uniform(-math.pi, math.pi)])
    seen = np.flatnonzero(_visibility(state) & (rng.random(9) > 0.2))
    n_d = int(rng.integers(0, 6))
    mk = np.r_[seen, rng.integers(0, 9, n_d)].astype(np.intp)
    t = np.r_[marker_bearings(state, MARKERS)[seen] + rng.normal(0, SIGMA, seen.size), rng.uniform(-1, 1, n_d)]
    X, Y, _, _ = _marker_positions(state, MARKERS)
    e_true = np.arctan2(HEIGHTS, np.hypot(X, Y))
    elev = np.r_[e_true[seen] + rng.normal(0, SIGMA, seen.size), rng.uniform(-0.3, 0.3, n_d)]
    if seen.size and rng.random() < 0.3:  # a duplicate of a marker's candidate: a tie in the association
        k = int(rng.integers(0, seen.size))
        mk, t, elev = np.r_[mk, mk[k]], np.r_[t, t[k]], np.r_[elev, elev[k]]
    # sorted by marker (as the search over hypotheses has them) or in any order (as a tracker may give them)
    order = np.argsort(mk, kind="stable") if rng.random() < 0.5 else rng.permutation(mk.size)
    mk, t, elev = mk[order], t[order], elev[order]
    with_elev = rng.random() < 0.7
    c = pc._Candidates(mk, t, MARKERS[mk], HEIGHTS[mk] if with_elev else None, elev if with_elev else None)
    spread = 0.3 if rng.random() < 0.2 else 0.02
    prior = state + rng.normal(0, spread, 3)
    biased = rng.random(mk.size) < 0.2
    return state, c, prior, biased


def test_the_tracked_fit_is_the_array_forms_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(400):
        _, c, prior, biased = _scene(rng)
        if c.mk.size < MIN_POINTS_PATTERN:
            continue
        gate = pc.INLIER_GATE * SIGMA
        for visible, bias in ((None, None), (_visibility, biased)):
            ref = _reference_refine(prior, c, gate + 0.03, gate, 9, visible, bias, 4)
            got = pc._refine(prior, c, gate + 0.03, gate, 9, visible, bias, 4)
            assert np.array_equal(got[0], ref[0]) and np.array_equal(got[2], ref[2])
            assert got[1] == ref[1] or (math.isinf(got[1]) and math.isinf(ref[1]))
            compared += 1
    assert compared > 500


def test_association_and_gauss_newton_are_the_array_forms_bit_for_bit() -> None:
    rng = np.random.default_rng(12)
    for _ in range(300):
        _, c, prior, _ = _scene(rng)
        gate = rng.choice([pc.INLIER_GATE * SIGMA, 0.05, 0.5])
        ref_sel, ref_r = _reference_associate(prior, c, gate, 9)
        sel, r = pc._associate(tuple(prior.tolist()), c, gate)
        assert np.array_equal(pc._assignment(sel, 9), ref_sel) and np.array_equal(np.array(r), ref_r)
        if c.mk.size >= MIN_POINTS_PATTERN:
            ref = _reference_gauss_newton(c.t, c.mxy, prior)
            assert np.array_equal(pc._gauss_newton(c.t.tolist(), c.mxy, prior), ref)


def test_the_fit_without_checks_is_the_checked_fit() -> None:
    rng = np.random.default_rng(13)
    for k in range(60):
        _, c, prior, biased = _scene(rng)
        kwargs = dict(weight=rng.random(c.mk.size), biased=biased, visible=_visibility)
        if c.elev is not None:
            kwargs.update(elevations=c.elev, markers_z=HEIGHTS)
        p = prior if k % 3 else None
        a = pc.robust_pattern_fit(c.mk, c.t, MARKERS, SIGMA, p, **kwargs)
        b = pc.robust_pattern_fit(c.mk, c.t, MARKERS, SIGMA, p, check=False, **kwargs)
        assert a.ok == b.ok and a.reason == b.reason and np.array_equal(a.assignment, b.assignment)
        assert np.array_equal(a.state, b.state, equal_nan=True)
    with pytest.raises(ValueError, match="prior"):
        pc.robust_pattern_fit(c.mk, c.t, MARKERS, SIGMA, np.array([0.0, math.nan, 0.0]))


def test_the_bearing_jacobian_is_the_array_forms_bit_for_bit() -> None:
    rng = np.random.default_rng(14)
    for _ in range(2000):
        state = rng.normal(size=3) * (2.0, 3.0, 3.0)
        mxy = rng.normal(size=(int(rng.integers(1, 10)), 2)) * 0.3
        X, Y, c, s = _marker_positions(state, mxy)
        assert np.array_equal(bearing_jacobian(state, mxy), _jacobian_at(X, Y, c, s, mxy))
    with np.errstate(invalid="ignore"):  # a marker at the camera: 0/0 in both
        origin, at_camera = np.zeros(3), np.zeros((1, 2))
        X, Y, c, s = _marker_positions(origin, at_camera)
        ref = _jacobian_at(X, Y, c, s, at_camera)
        assert np.array_equal(bearing_jacobian(origin, at_camera), ref, equal_nan=True)
    assert bearing_jacobian(np.zeros(3), np.zeros((0, 2))).shape == (0, 3)
