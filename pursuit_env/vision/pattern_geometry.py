"""The pattern's geometry for the pose fit: the bearings of the evader's markers from a pose, their Jacobian, and
the damped Gauss-Newton fit of the pose to bearings (`fit_pose`), shared by `pattern_pose`'s estimator and
`pattern_consensus`'s search over identities (Sec. 4's 1D views: bearings only)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

MIN_POINTS_PATTERN = 3
"""Markers the fit needs: three unknowns (x, y, psi)."""
GATE = 4.0
"""Outlier test: a fit whose rms residual exceeds GATE x the bearing noise drops its worst marker and refits
(keeping one marker more than the minimum); one still above 3 GATE x the noise is refused."""
STEP_TOL = 1e-7
"""The fit stops when a step moves the pose by less than this (m, rad): far below any noise it sees."""
ACQUISITION_HEADINGS = 8
"""Body headings tried when there is no previous pose."""


def _marker_positions(
    state: NDArray[np.float64], mxy: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float]:
    """Camera-frame (X, Y) of the markers of an evader at ``state`` = (x, y, psi), and cos psi, sin psi."""
    x, y, psi = state
    c, s = math.cos(psi), math.sin(psi)
    return x + mxy[:, 0] * s + mxy[:, 1] * c, y - mxy[:, 0] * c + mxy[:, 1] * s, c, s


def marker_bearings(state: NDArray[np.float64], markers_xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bearings (N,) from the camera of markers at body-frame top-view positions (N, 2) of an evader at
    ``state`` = (x, y, psi) in the camera's frame (body x maps to (sin psi, -cos psi), body y to (cos psi, sin psi),
    as `MarkerPattern.world_transform`)."""
    X, Y, _, _ = _marker_positions(state, markers_xy)
    return np.arctan2(X, Y)


def _jacobian_at(
    X: NDArray[np.float64], Y: NDArray[np.float64], c: float, s: float, mxy: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Jacobian (N, 3) of the bearings in (x, y, psi), from `_marker_positions`' (X, Y, cos psi, sin psi)."""
    d2 = X * X + Y * Y
    dX, dY = Y / d2, -X / d2  # d t / d X, d t / d Y
    dpsi = dX * (mxy[:, 0] * c - mxy[:, 1] * s) + dY * (mxy[:, 0] * s + mxy[:, 1] * c)
    return np.column_stack((dX, dY, dpsi))


def bearing_jacobian(state: NDArray[np.float64], mxy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Jacobian (N, 3) in (x, y, psi) of the bearings of markers at body top-view points (N, 2) (`marker_bearings`):
    `_jacobian_at` at `_marker_positions`, marker by marker on Python floats (a pattern has a handful of markers:
    numpy's per-call cost would dominate), the same operations in the same order."""
    x, y, psi = (float(v) for v in state)
    c, s = math.cos(psi), math.sin(psi)
    rows = []
    for a, b in np.asarray(mxy, dtype=float).tolist():
        X, Y = x + a * s + b * c, y - a * c + b * s
        d2 = X * X + Y * Y
        if d2 == 0.0:  # a marker at the camera: the array form's 0/0
            rows.append((math.nan, math.nan, math.nan))
            continue
        dX, dY = Y / d2, -X / d2
        rows.append((dX, dY, dX * (a * c - b * s) + dY * (a * s + b * c)))
    return np.array(rows, dtype=float).reshape(-1, 3)


def _residuals_and_jacobian(
    state: NDArray[np.float64], mxy: NDArray[np.float64], t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    X, Y, c, s = _marker_positions(state, mxy)
    res = np.angle(np.exp(1j * (np.arctan2(X, Y) - t)))  # wrapped to (-pi, pi]
    return res, _jacobian_at(X, Y, c, s, mxy)


def fit_pose(
    bearings: NDArray[np.float64],
    markers_xy: NDArray[np.float64],
    start: NDArray[np.float64],
    iterations: int = 10,
) -> tuple[NDArray[np.float64], float]:
    """Levenberg-Marquardt on the bearing residuals of the markers given (no NaN): (state, rms residual)."""
    state = np.array(start, dtype=float)
    res, J = _residuals_and_jacobian(state, markers_xy, bearings)
    cost = float(res @ res)
    lam = 1e-3
    for _ in range(iterations):
        H = J.T @ J
        g = J.T @ res
        if np.max(np.abs(g)) < 1e-14:  # already at the minimum (an exact fit)
            break
        try:
            step = np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-12), -g)
        except np.linalg.LinAlgError:
            break
        trial = state + step
        if trial[1] <= 0.0 and abs(trial[0]) < 1e-6:
            break
        r2, J2 = _residuals_and_jacobian(trial, markers_xy, bearings)
        c2 = float(r2 @ r2)
        if c2 < cost:
            done = np.max(np.abs(step)) < STEP_TOL or cost - c2 < 1e-9 * cost
            state, res, J, cost = trial, r2, J2, c2
            lam = max(lam * 0.3, 1e-9)
            if done:
                break
        else:
            lam *= 10.0
            if lam > 1e6 or np.max(np.abs(step)) < STEP_TOL:  # at the minimum: a tiny step that does not help
                break
    return state, math.sqrt(cost / max(len(bearings), 1))
