"""The visual pursuer's per-frame tracking (Sec. 4, Algorithm 1 steps 4-7 and 9): measurement and status codes.

Each frame: the tracked marker centroids (``MarkerTracker``, step 9) -> 1D points (step 5) -> Algorithm 1's
degenerate case (the current view equal to I1 or I2, step 7) or the 1D trifocal tensor's estimate of the evader in
the reduced frame (Eqs. 24-29, step 6, without the markers whose discs overlap) -> a status code (``STATUS_*``).
An accepted estimate is fused by the ``EvaderFilter`` (``policies.visual.kalman``) in the pursuer's odometry frame,
which dead-reckons the pursuer's own commands (Eq. 3); the status then selects the control, Theorem 1 or a
fallback (``policies.visual.pursuer``).

``TrackingMixin`` holds these methods of ``VisualPursuer``, which sets the attributes they read.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from policies.visual.kalman import EvaderFilter, FilterConfig, line_of_sight_covariance
from pursuit_env.cameras import Camera, MarkerPattern
from pursuit_env.game.kinematics import ddr_pose_after_floats
from pursuit_env.params import GameParams
from pursuit_env.vision.detection import MarkerTracker
from pursuit_env.vision.trifocal import TrifocalEstimator

ESTIMATORS: dict[str, tuple[str, bool]] = {
    "constrained": ("constrained", True),
    "constrained-linear": ("constrained", False),
    "svd": ("svd", False),
    "svd-refined": ("svd", True),
    "pattern": ("pattern", False),
}
"""Estimator names: the Eq. 26-constrained tensor with Gauss-Newton, without it (the default), the paper's plain
SVD tensor (Eqs. 24-28), the SVD tensor followed by Gauss-Newton, and "pattern": the pose fitted to whichever
markers are seen, given the known pattern (`pursuit_env.vision.pattern_pose`; no auxiliary views needed, so it
survives occlusion and several targets)."""

# Status codes of one frame (episode record "status"); what the pursuer does in each case.
STATUS_OK = 0  # estimate accepted: Theorem 1 on the filtered state
STATUS_DEGENERATE = 1  # Algorithm 1, step 7: E > threshold or C3 = C1/C2: drive straight (+Vp, +Vp)
STATUS_FEW_MARKERS = 2  # some markers, too few to estimate: Theorem 1 on (predicted range, measured bearing)
STATUS_OUT_OF_VIEW = 3  # no marker: rotate in place towards where the evader was last seen
STATUS_FAILED = 4  # estimator failed / non-finite: Theorem 1 on the filter prediction (else drive straight)
STATUS_REJECTED = 5  # estimate far outside the filter's gate: Theorem 1 on the filter prediction
STATUS_NO_FRAME = 6  # the frame did not arrive (dropped): Theorem 1 on the filter prediction (else drive straight)
STATUS_NAMES = {
    STATUS_OK: "ok",
    STATUS_DEGENERATE: "degenerate",
    STATUS_FEW_MARKERS: "few_markers",
    STATUS_OUT_OF_VIEW: "out_of_view",
    STATUS_FAILED: "failed",
    STATUS_REJECTED: "rejected",
    STATUS_NO_FRAME: "no_frame",
}


class TrackingMixin:
    """``VisualPursuer``'s per-frame methods: measurement, status, odometry and filter (Algorithm 1, steps 4-7, 9).

    Reads the attributes below (set by ``VisualPursuer.__init__`` and ``reset``; ``_aux_*`` by
    ``SensorMixin.initialize``) and ``SensorMixin``'s ``points_1d``, ``separated`` and ``bearing_std``; updates
    ``pose``, ``_last_seen`` and the filter.
    """

    camera: Camera
    pattern: MarkerPattern
    estimator: TrifocalEstimator
    tracker: MarkerTracker
    filter: EvaderFilter | None
    filter_config: FilterConfig | None
    params: GameParams
    dt: float
    pose: tuple[float, float, float]
    _sigma_b: float
    _last_seen: tuple[float, float] | None
    _aux_seen: np.ndarray
    _aux_filled: np.ndarray
    _aux_counts: np.ndarray

    # --- one frame: markers -> 1D points -> estimate -> status -------------------------------------

    def _measure(
        self, image: np.ndarray, features: np.ndarray | None = None
    ) -> tuple[int, tuple[float, float], float, np.ndarray, np.ndarray, int]:
        """Algorithm 1 steps 4-7 and 9 on one image: ``(status, raw, E, pixels, visible, n_visible)``, with the
        tracked marker centroids ``pixels`` (K, 2), the mask of the ``visible`` ones, the estimator's reduced
        state ``raw`` if it accepted one (NaN otherwise) and its transfer error ``E``. With ``features`` (the
        exact point projections of the "paper" sensing) they stand in for the detected centroids."""
        pixels = self.tracker.update(image) if features is None else np.asarray(features, dtype=float)
        w = self.points_1d(pixels)
        visible = np.isfinite(w[:, 0])
        n_visible = int(np.count_nonzero(visible))
        nan2 = (math.nan, math.nan)
        raw: tuple[float, float] = nan2
        E = math.nan
        min_points = self.estimator.min_points
        if not self.estimator.initialized:  # the auxiliary views showed too few markers: bearings only
            status = STATUS_FEW_MARKERS if n_visible > 0 else STATUS_OUT_OF_VIEW
        elif n_visible >= min_points and self.estimator.method != "pattern" and self.coincides_with_auxiliary_view(w):
            status = STATUS_DEGENERATE
        elif n_visible >= min_points:
            res = self._estimate(pixels, w, visible, n_visible)
            E = res.transfer_error
            if res.ok and res.degenerate:
                status = STATUS_DEGENERATE if self.estimator.method == "svd" else STATUS_OK
            elif res.ok:
                status = STATUS_OK
            elif res.degenerate:
                status = STATUS_DEGENERATE
            else:
                status = STATUS_FAILED
            if res.ok:
                raw = (res.x, res.y + self.camera.mount_offset)
        elif n_visible > 0:
            status = STATUS_FEW_MARKERS
        else:
            status = STATUS_OUT_OF_VIEW
        return status, raw, E, pixels, visible, n_visible

    def coincides_with_auxiliary_view(self, w: np.ndarray) -> bool:
        """Algorithm 1's degenerate case, tested directly: the current 1D points (K, 2) equal those of I1
        or I2 (mean bearing difference below twice the bearing noise). Both estimators' linear steps are
        singular there (for the constrained one, w = v zeroes the cos(phi3) column of Eq. 26's system)."""
        t = np.arctan2(w[:, 0], w[:, 1])
        seen = np.isfinite(t)
        if seen.all():  # the common case: the per-view masks and counts of initialize
            ok, n = self._aux_seen, self._aux_counts
        else:
            ok = self._aux_seen & seen
            n = ok.sum(axis=1)
        mean = np.abs(np.where(ok, t - self._aux_filled, 0.0)).sum(axis=1) / np.maximum(n, 1)
        enough = n >= self.estimator.min_points
        if not enough.any():
            return False
        return bool(mean[enough].min() < 2.0 * self.bearing_std)

    def _estimate(self, pixels: np.ndarray, w: np.ndarray, visible: np.ndarray, n_visible: int) -> Any:
        pred = self._predicted_state()
        hint = None if pred is None else math.hypot(pred[0], pred[1])
        return self.estimate_frame(pixels, hint, w=w, n_visible=n_visible)

    def estimate_frame(
        self, pixels: np.ndarray, range_hint: float | None = None, *, w: np.ndarray | None = None, n_visible: int = -1
    ) -> Any:
        """One frame's trifocal ``EstimateResult`` (camera frame) from marker centroids (K, 2), without the
        markers whose discs overlap if enough remain; the range of the overlap test is ``range_hint``,
        else that of a first estimate with all markers."""
        if w is None:
            w = self.points_1d(pixels)
        if n_visible < 0:
            n_visible = int(np.count_nonzero(np.isfinite(w[:, 0])))
        first = None
        if range_hint is None:
            first = self.estimator.estimate(w)
            if not first.ok:
                return first
            range_hint = math.hypot(first.x, first.y)
        keep = self.separated(pixels, range_hint)
        n_keep = int(np.count_nonzero(keep))
        if n_keep == n_visible:
            return first if first is not None else self.estimator.estimate(w)
        if n_keep >= self.estimator.min_points:
            return self.estimator.estimate(np.where(keep[:, None], w, np.nan))
        return first if first is not None else self.estimator.estimate(w)

    # --- odometry and filter ------------------------------------------------------------------------

    def _to_odometry(self, q: np.ndarray | tuple[float, float]) -> tuple[float, float]:
        xp, yp, th = self.pose
        s, c = math.sin(th), math.cos(th)
        return xp + q[0] * s + q[1] * c, yp - q[0] * c + q[1] * s

    def _to_reduced(self, p: tuple[float, float] | np.ndarray) -> tuple[float, float]:
        xp, yp, th = self.pose
        dx, dy = p[0] - xp, p[1] - yp
        s, c = math.sin(th), math.cos(th)
        return dx * s - dy * c, dx * c + dy * s

    def _measurement_cov(self, q: tuple[float, float]) -> tuple[float, float, float, float]:
        """Row-major 2x2 odometry-frame covariance of the estimate q (reduced frame): along / across the
        line of sight, ``FilterConfig``'s stds."""
        cfg = self.filter_config
        r = max(math.hypot(q[0], q[1]), 1e-6)
        sb = self._sigma_b
        sigma_r = cfg.range_gain * sb * r * r / self.pattern.scale
        sigma_t = cfg.bearing_gain * sb * r
        s, c = math.sin(self.pose[2]), math.cos(self.pose[2])
        return line_of_sight_covariance((q[0] * s + q[1] * c) / r, (q[1] * s - q[0] * c) / r, sigma_r, sigma_t)

    def _predicted_state(self) -> tuple[float, float] | None:
        """Reduced state predicted from the filter (or the last sighting) by odometry; None if never seen."""
        if self.filter is not None and self.filter.initialized:
            return self._to_reduced(self.filter.position)
        if self._last_seen is not None:
            return self._to_reduced(self._last_seen)
        return None

    def _fuse(self, status: int, raw: tuple[float, float]) -> tuple[int, tuple[float, float] | None]:
        """``(status, q)``: for an accepted estimate ``raw`` (STATUS_OK), the state the law uses, the filtered one
        (STATUS_REJECTED if ``raw`` fell outside the filter's gate) or ``raw`` itself without a filter; q None
        for any other status."""
        q: tuple[float, float] | None = None
        if status == STATUS_OK:
            q = raw
            z = self._to_odometry(raw)
            if self.filter is not None:
                R = self._measurement_cov(raw)
                f = self.filter
                if not f.initialized or f.rejections >= self.filter_config.max_rejections:
                    f.start(z, R, self.params.v_evader)
                elif not f.update(z, R):
                    status = STATUS_REJECTED
                q = self._to_reduced(f.position)
            self._last_seen = z
        return status, q

    def _advance(self, u1: float, u2: float) -> None:
        """Odometry and the filter's prediction to the next frame from wheel speeds (Eq. 3): the encoders'
        reading when the world gives one, else the pursuer's own command."""
        nu, omega = 0.5 * (u1 + u2), (u2 - u1) / (2.0 * self.params.b)
        self.pose = ddr_pose_after_floats(*self.pose, nu, omega, self.dt)
        if self.filter is not None:
            self.filter.predict(self.dt)
