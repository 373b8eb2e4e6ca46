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

Distractors (blobs of the markers' own colours, docs/realistic.md) break identification by colour: several
blobs can carry a marker's hue, and the brightest is often not the marker. `PatternPoseEstimator.estimate_candidates`
takes every candidate blob of every colour (`candidates.detect_candidates`) and identifies the markers by
geometric consistency, a RANSAC over identities: a pose hypothesis from a minimal set of 3 candidates of 3
different markers (`minimal_poses`, closed form: the bearing constraints are linear in (x, y, cos psi, sin psi)),
scored by how many markers have a candidate within a gate of the bearing the hypothesis predicts for them (at
most one per marker), refitted on its inliers; the consensus wins. While tracking, the previous pose carried to
the current frame (the prior) predicts every marker's bearing and gates the candidates first, so a tracked frame
costs one small fit; the search over hypotheses runs only at (re)acquisition. Deterministic: the hypotheses are
enumerated, heaviest blobs first, with an adaptive stopping rule, no random draws.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from pursuit_env.vision.pattern_consensus import (
    INLIER_GATE,
    TRACK_ALLOWANCE,
    CandidateFit,
    Visibility,
    minimal_poses,
    robust_pattern_fit,
)
from pursuit_env.vision.pattern_geometry import (
    ACQUISITION_HEADINGS,
    GATE,
    MIN_POINTS_PATTERN,
    _residuals_and_jacobian,
    fit_pose,
    marker_bearings,
)
from pursuit_env.vision.trifocal.estimator import EstimateResult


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
        self.last_fit: CandidateFit | None = None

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


    def estimate_candidates(
        self,
        marker: NDArray[np.intp],
        bearings: NDArray[np.float64],
        prior: NDArray[np.float64] | None = None,
        *,
        weight: NDArray[np.float64] | None = None,
        elevations: NDArray[np.float64] | None = None,
        markers_z: NDArray[np.float64] | None = None,
        visible: Visibility | None = None,
        biased: NDArray[np.bool_] | None = None,
        track: bool = True,
        check: bool = True,
    ) -> EstimateResult:
        """Evader position (camera frame) from candidate blobs with distractors among them (`robust_pattern_fit`):
        ``marker`` (M,) the colour class of each candidate, ``bearings`` (M,) its bearing, and as in
        `robust_pattern_fit` the blob ``weight``, the ``elevations`` with the markers' heights ``markers_z``, the
        body's self-occlusion ``visible`` and the ``biased`` candidates. Tracks from ``prior`` (the pose predicted
        for this frame) or, without one and with ``track``, from the last accepted pose; acquires otherwise or
        when tracking fails. The accepted fit's choice of candidate per marker is ``last_fit.assignment``. ``check``:
        as in `robust_pattern_fit` (False skips the validation of the inputs)."""
        if prior is None and track:
            prior = self._last
        fit = robust_pattern_fit(
            marker, bearings, self.markers_xy, self.bearing_std, prior, weight=weight, elevations=elevations,
            markers_z=markers_z, visible=visible, biased=biased, check=check,
        )
        self.last_fit = fit
        if not fit.ok:
            self._last = None
            return _failed(fit.n_inliers, fit.reason)
        x, y, psi = (float(v) for v in fit.state)
        self._last = fit.state
        psi = math.atan2(math.sin(psi), math.cos(psi))
        return EstimateResult(x, y, psi, math.nan, math.nan, fit.rms, fit.n_inliers, True, "", False)


def _failed(m: int, reason: str, err: float = math.nan) -> EstimateResult:
    return EstimateResult(math.nan, math.nan, math.nan, math.nan, math.nan, err, m, False, reason, False)


__all__ = [
    "INLIER_GATE",
    "MIN_POINTS_PATTERN",
    "TRACK_ALLOWANCE",
    "CandidateFit",
    "PatternPoseEstimator",
    "_residuals_and_jacobian",
    "fit_pose",
    "marker_bearings",
    "minimal_poses",
    "robust_pattern_fit",
]
