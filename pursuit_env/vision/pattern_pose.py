"""The evader's pose from the bearings of whichever of its markers are seen, given the marker pattern.

The 1D trifocal tensor (Sec. 4) needs the markers seen in both auxiliary views *and* in the current one; when the
evader's body hides some of them (Sec. 5) too few may be left. A robot that knows its target's geometry (the
world hands the pursuer the `MarkerPattern`) can instead fit the evader's position (x, y) and body heading psi,
in the camera's frame (x right, y forward), to the bearings t_i = atan2(X_i, Y_i) of the markers it sees:
three unknowns, so any 3 markers fix them and more give redundancy. The fit is Gauss-Newton with
Levenberg-Marquardt damping on the bearing residuals, started from the previous frame's pose (tracking) or, at
(re)acquisition, from several body headings at the range the markers' angular spread implies. While the fit's
residual is inconsistent with the bearing noise, its worst marker is dropped as an outlier (a distractor taken
for a marker) and the fit is repeated; a fit whose residual stays far above the noise is refused.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from pursuit_env.vision.trifocal.estimator import EstimateResult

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


def _residuals_and_jacobian(
    state: NDArray[np.float64], mxy: NDArray[np.float64], t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    X, Y, c, s = _marker_positions(state, mxy)
    d2 = X * X + Y * Y
    res = np.angle(np.exp(1j * (np.arctan2(X, Y) - t)))  # wrapped to (-pi, pi]
    dX, dY = Y / d2, -X / d2  # d t / d X, d t / d Y
    dpsi = dX * (mxy[:, 0] * c - mxy[:, 1] * s) + dY * (mxy[:, 0] * s + mxy[:, 1] * c)
    return res, np.column_stack((dX, dY, dpsi))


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


class PatternPoseEstimator:
    """Evader position from the current view's markers and the known pattern (same interface as
    `TrifocalEstimator`: ``initialize``, ``estimate``, ``min_points``, ``method``).

    ``markers_xy``: the markers' top-view positions in the body frame (N, 2); ``bearing_std``: one marker's
    bearing noise (rad), the floor of the outlier gate's scale. ``estimate`` takes 1D points (N, 2) as the
    trifocal estimator does (NaN rows for unseen markers) and tracks: each fit starts from the previous frame's
    pose, and `reset` (or a failed fit) goes back to acquisition from several headings.
    """

    method = "pattern"

    def __init__(self, markers_xy: NDArray[np.float64], bearing_std: float = 1e-3) -> None:
        mxy = np.asarray(markers_xy, dtype=float)
        if mxy.ndim != 2 or mxy.shape[1] != 2 or not np.all(np.isfinite(mxy)):
            raise ValueError(f"markers_xy must be finite (N, 2), got shape {mxy.shape}")
        if not (math.isfinite(bearing_std) and bearing_std > 0):
            raise ValueError(f"bearing_std must be positive, got {bearing_std!r}")
        self.markers_xy = mxy
        self.bearing_std = float(bearing_std)
        self.min_points = MIN_POINTS_PATTERN
        self._extent = 2.0 * float(np.max(np.linalg.norm(mxy, axis=1)))
        self._last: NDArray[np.float64] | None = None
        self._n = mxy.shape[0]

    @property
    def initialized(self) -> bool:
        return True

    def initialize(self, u1_points: NDArray | None = None, u2_points: NDArray | None = None) -> None:
        """Nothing to precompute from the auxiliary views (the pattern is known); starts a new track."""
        self.reset()

    def reset(self) -> None:
        self._last = None

    def _starts(self, t: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        if self._last is not None:
            return [self._last]
        mean = math.atan2(float(np.mean(np.sin(t))), float(np.mean(np.cos(t))))
        spread = float(np.ptp(np.angle(np.exp(1j * (t - mean)))))
        r = max(self._extent / max(spread, 1e-3), 0.3)
        x, y = r * math.sin(mean), r * math.cos(mean)
        return [np.array([x, y, 2.0 * math.pi * k / ACQUISITION_HEADINGS]) for k in range(ACQUISITION_HEADINGS)]

    def estimate(self, w_points: NDArray[np.float64]) -> EstimateResult:
        """Evader position (camera frame) from the current view's 1D points (N, 2), NaN rows for unseen markers."""
        w = np.asarray(w_points, dtype=float)
        if w.shape != (self._n, 2):
            raise ValueError(f"w_points must have shape {(self._n, 2)}, got {w.shape}")
        seen = np.all(np.isfinite(w), axis=1)
        m = int(np.count_nonzero(seen))
        if m < self.min_points:
            self._last = None
            return _failed(m, f"{m} markers visible, the pattern fit needs {self.min_points}")
        t = np.arctan2(w[seen, 0], w[seen, 1])
        mxy = self.markers_xy[seen]
        best: tuple[NDArray[np.float64], float] | None = None
        for start in self._starts(t):
            state, rms = fit_pose(t, mxy, start)
            if best is None or rms < best[1]:
                best = (state, rms)
        state, rms = best
        keep = np.ones(m, dtype=bool)
        for _ in range(m - self.min_points - 1):  # inconsistent with the noise: drop the worst, refit
            if rms <= GATE * self.bearing_std:
                break
            res = np.abs(np.angle(np.exp(1j * (marker_bearings(state, mxy[keep]) - t[keep]))))
            keep[np.flatnonzero(keep)[int(np.argmax(res))]] = False
            state, rms = fit_pose(t[keep], mxy[keep], state)
        x, y, psi = (float(v) for v in state)
        if not (math.isfinite(x) and math.isfinite(y)) or y <= 0.0 and abs(x) < 1e-9:
            self._last = None
            return _failed(m, "the pattern fit did not converge")
        if rms > GATE * max(self.bearing_std, 1e-4) * 3.0:
            self._last = None
            return _failed(m, f"the pattern fit leaves {rms:.3g} rad of residual", rms)
        self._last = state
        psi = math.atan2(math.sin(psi), math.cos(psi))
        return EstimateResult(x, y, psi, math.nan, math.nan, rms, int(np.count_nonzero(keep)), True, "", False)


def _failed(m: int, reason: str, err: float = math.nan) -> EstimateResult:
    return EstimateResult(math.nan, math.nan, math.nan, math.nan, math.nan, err, m, False, reason, False)


__all__ = ["MIN_POINTS_PATTERN", "PatternPoseEstimator", "fit_pose", "marker_bearings"]
