"""The visual pursuer: the Theorem 1 law on the evader state estimated from camera images (Sec. 4, Algorithm 1).

Pipeline per frame (docs/visual.md): detect and identify the coloured markers (``MarkerTracker``), turn
their centroids into 1D projective points (``[u_n, 1]``, Eq. 23, or ``[sin t, cos t]``), estimate the pose
of the current view C3 with the 1D trifocal tensor against the two auxiliary views of the initialization
(Eqs. 24-29), smooth the estimated evader position with a Kalman filter in the pursuer's odometry frame
(its own commanded wheel speeds, Eq. 3: no ground truth), and apply ``feedback_control`` (Theorem 1).

The pursuer sees only the uint8 image it is given; its episode record holds its estimates, and
``join_truth`` adds the true reduced state from the simulator's ``Episode`` for evaluation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from policies.base import PolicyBase
from pursuit_env.cameras import (
    Camera,
    ImageNoise,
    MarkerPattern,
    MarkerSensor,
    OmnidirectionalCamera,
    PinholeCamera,
    make_camera,
)
from pursuit_env.cameras.render import MAX_RADIUS_PX, MIN_RADIUS_PX, FrameBuffer
from pursuit_env.game.kinematics import ddr_pose_after_floats
from pursuit_env.game.law import feedback_control
from pursuit_env.params import GameParams
from pursuit_env.vision.calibration import (
    CalibrationError,
    CalibrationResult,
    RefinedCalibration,
    recommended_third_views,
    refine_calibration,
)
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker, detect_markers
from pursuit_env.vision.trifocal import TrifocalEstimator, points_from_bearings, points_from_pixels

DEFAULT_NOISE = ImageNoise(pixel_std=0.5)
"""The visual pursuer's default image noise: 0.5 px std on every marker centre (the issue's reference)."""
DEFAULT_AUX_FRAMES = 400
"""Frames averaged per auxiliary view at initialization (offline: the robot stands still; noise / 20)."""
OVERLAP_MARGIN_PX = 1.5
"""Two markers closer than the sum of their image radii plus this (px; anti-aliased rims, the detector's
gate) overlap: the nearer disc covers the farther one and biases both centroids, so both are dropped."""
RENDER_FLOOR_PX = 0.05
"""Centroid error (px) of the noise-free renderer + detector (sub-pixel disc drawing), the filter's floor."""
DEFAULT_BOUNDARY_LAYER = 0.3
"""Half-width of the law's boundary layer about the universal surface, in units of ``bearing_std`` (one
marker's bearing noise): ~1 mrad at 0.5 px, what the league's optimal-evader games measured best (docs/visual.md)."""

ESTIMATORS: dict[str, tuple[str, bool]] = {
    "constrained": ("constrained", True),
    "constrained-linear": ("constrained", False),
    "svd": ("svd", False),
    "svd-refined": ("svd", True),
}
"""Estimator names: the Eq. 26-constrained tensor with Gauss-Newton, without it (the default), the paper's plain
SVD tensor (Eqs. 24-28), and the SVD tensor followed by Gauss-Newton."""

# Status codes of one frame (episode record "status"); what the pursuer does in each case.
STATUS_OK = 0  # estimate accepted: Theorem 1 on the filtered state
STATUS_DEGENERATE = 1  # Algorithm 1, step 7: E > threshold or C3 = C1/C2: drive straight (+Vp, +Vp)
STATUS_FEW_MARKERS = 2  # some markers, too few to estimate: Theorem 1 on (predicted range, measured bearing)
STATUS_OUT_OF_VIEW = 3  # no marker: rotate in place towards where the evader was last seen
STATUS_FAILED = 4  # estimator failed / non-finite: Theorem 1 on the filter prediction (else drive straight)
STATUS_REJECTED = 5  # estimate far outside the filter's gate: Theorem 1 on the filter prediction
STATUS_NAMES = {
    STATUS_OK: "ok",
    STATUS_DEGENERATE: "degenerate",
    STATUS_FEW_MARKERS: "few_markers",
    STATUS_OUT_OF_VIEW: "out_of_view",
    STATUS_FAILED: "failed",
    STATUS_REJECTED: "rejected",
}


# --------------------------------------------------------------------------------------------------
# Filter: constant-velocity Kalman filter of the evader in the pursuer's odometry frame
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FilterConfig:
    """Kalman filter of the evader's position in the odometry frame (docs/visual.md, "Filter").

    Attributes:
        accel_density: white-acceleration spectral density q (m^2/s^3) of the evader's constant-velocity
            model (a heading change of the unpredictable evader, ~0.25 m/s every ~0.5 s, is q ~ 0.1).
        range_gain: radial measurement std = range_gain * sigma_b * r^2 / pattern width (depth from the
            pattern's angular size).
        bearing_gain: lateral measurement std = bearing_gain * sigma_b * r.

    The defaults were tuned on the Sec. 6.2/6.3 games at 0.5 px (docs/visual.md): a small q and generous
    measurement stds smooth the bearing over ~0.3 s, which is what the sampled-data law needs (each step it
    rotates by the estimated angle to the axis, so bearing jitter of d rad costs b d / dt of forward speed).
        gate: Mahalanobis distance (chi, 2 DOF) beyond which a measurement is rejected.
        max_rejections: consecutive rejections after which the filter restarts from the measurement.
    """

    accel_density: float = 0.03
    range_gain: float = 2.0
    bearing_gain: float = 2.0
    gate: float = 8.0
    max_rejections: int = 5

    def __post_init__(self) -> None:
        for name in ("accel_density", "range_gain", "bearing_gain", "gate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"FilterConfig.{name} must be a positive finite number, got {value!r}")
        if isinstance(self.max_rejections, bool) or not isinstance(self.max_rejections, int) or self.max_rejections < 1:
            raise ValueError(f"FilterConfig.max_rejections must be a positive int, got {self.max_rejections!r}")


class EvaderFilter:
    """Constant-velocity Kalman filter of the evader's odometry-frame position p and velocity v.

    The measurement is the trifocal estimate (x, y) in the reduced frame mapped to the odometry frame
    through the pursuer's dead-reckoned pose, with a covariance that is diagonal along / across the line
    of sight (std ``sigma_r``, ``sigma_t``). Plain floats, in 2x2 blocks (P = [[A, B], [B^T, C]] for
    position/velocity): for a 4-state filter that is several times cheaper than numpy calls.
    """

    def __init__(self, config: FilterConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self.initialized = False
        self._x = [0.0, 0.0, 0.0, 0.0]
        self._A = (1.0, 0.0, 0.0, 1.0)  # position block, row-major (a11, a12, a21, a22)
        self._B = (0.0, 0.0, 0.0, 0.0)  # position-velocity block
        self._C = (1.0, 0.0, 0.0, 1.0)  # velocity block
        self.rejections = 0

    def start(self, p: tuple[float, float], pos_cov: tuple[float, float, float, float], v_std: float) -> None:
        """Start at position ``p`` with covariance ``pos_cov`` (row-major 2x2), velocity 0 +- ``v_std``."""
        self._x = [float(p[0]), float(p[1]), 0.0, 0.0]
        self._A = tuple(float(c) for c in pos_cov)
        self._B = (0.0, 0.0, 0.0, 0.0)
        self._C = (v_std * v_std, 0.0, 0.0, v_std * v_std)
        self.initialized = True
        self.rejections = 0

    def predict(self, dt: float) -> None:
        """x <- F x, P <- F P F^T + Q for F = [[I, dt I], [0, I]] and white acceleration q."""
        if not self.initialized:
            return
        q = self.config.accel_density
        q11, q12, q22 = q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt
        x = self._x
        x[0] += dt * x[2]
        x[1] += dt * x[3]
        a11, a12, a21, a22 = self._A
        b11, b12, b21, b22 = self._B
        c11, c12, c21, c22 = self._C
        dt2 = dt * dt
        self._A = (
            a11 + dt * (b11 + b11) + dt2 * c11 + q11,
            a12 + dt * (b12 + b21) + dt2 * c12,
            a21 + dt * (b21 + b12) + dt2 * c21,
            a22 + dt * (b22 + b22) + dt2 * c22 + q11,
        )
        self._B = (b11 + dt * c11 + q12, b12 + dt * c12, b21 + dt * c21, b22 + dt * c22 + q12)
        self._C = (c11 + q22, c12, c21, c22 + q22)

    def update(self, z: tuple[float, float], R: tuple[float, float, float, float]) -> bool:
        """Fuse a position measurement z with covariance R (row-major 2x2); False if it fell outside the gate."""
        x = self._x
        i0, i1 = z[0] - x[0], z[1] - x[1]
        a11, a12, a21, a22 = self._A
        s11, s12, s21, s22 = a11 + R[0], a12 + R[1], a21 + R[2], a22 + R[3]
        det = s11 * s22 - s12 * s21
        if not det > 0.0:
            self.rejections += 1
            return False
        n11, n12, n21, n22 = s22 / det, -s12 / det, -s21 / det, s11 / det  # S^-1
        d2 = i0 * (n11 * i0 + n12 * i1) + i1 * (n21 * i0 + n22 * i1)
        if d2 > self.config.gate**2:
            self.rejections += 1
            return False
        b11, b12, b21, b22 = self._B
        c11, c12, c21, c22 = self._C
        # K = P[:, :2] S^-1: position rows A S^-1, velocity rows B^T S^-1
        k11, k12 = a11 * n11 + a12 * n21, a11 * n12 + a12 * n22
        k21, k22 = a21 * n11 + a22 * n21, a21 * n12 + a22 * n22
        k31, k32 = b11 * n11 + b21 * n21, b11 * n12 + b21 * n22
        k41, k42 = b12 * n11 + b22 * n21, b12 * n12 + b22 * n22
        x[0] += k11 * i0 + k12 * i1
        x[1] += k21 * i0 + k22 * i1
        x[2] += k31 * i0 + k32 * i1
        x[3] += k41 * i0 + k42 * i1
        # P <- P - K P[:2, :], symmetrized
        A11, A12 = a11 - (k11 * a11 + k12 * a21), a12 - (k11 * a12 + k12 * a22)
        A21, A22 = a21 - (k21 * a11 + k22 * a21), a22 - (k21 * a12 + k22 * a22)
        B11, B12 = b11 - (k11 * b11 + k12 * b21), b12 - (k11 * b12 + k12 * b22)
        B21, B22 = b21 - (k21 * b11 + k22 * b21), b22 - (k21 * b12 + k22 * b22)
        T11, T12 = b11 - (k31 * a11 + k32 * a21), b21 - (k31 * a12 + k32 * a22)  # (B^T - K_v A) rows
        T21, T22 = b12 - (k41 * a11 + k42 * a21), b22 - (k41 * a12 + k42 * a22)
        C11, C12 = c11 - (k31 * b11 + k32 * b21), c12 - (k31 * b12 + k32 * b22)
        C21, C22 = c21 - (k41 * b11 + k42 * b21), c22 - (k41 * b12 + k42 * b22)
        h = 0.5
        self._A = (A11, h * (A12 + A21), h * (A12 + A21), A22)
        self._B = (h * (B11 + T11), h * (B12 + T21), h * (B21 + T12), h * (B22 + T22))
        self._C = (C11, h * (C12 + C21), h * (C12 + C21), C22)
        self.rejections = 0
        return True

    @property
    def position(self) -> tuple[float, float]:
        return self._x[0], self._x[1]

    @property
    def x(self) -> np.ndarray:
        """State (p_x, p_y, v_x, v_y)."""
        return np.array(self._x)

    @property
    def P(self) -> np.ndarray:
        """Covariance (4, 4) of the state."""
        a, b, c = (np.array(m).reshape(2, 2) for m in (self._A, self._B, self._C))
        return np.block([[a, b], [b.T, c]])


def line_of_sight_covariance(c: float, s: float, sigma_r: float, sigma_t: float) -> tuple[float, float, float, float]:
    """Row-major 2x2 covariance with std sigma_r along the unit vector (c, s) and sigma_t across it."""
    a, b = sigma_r * sigma_r, sigma_t * sigma_t
    off = (a - b) * c * s
    return a * c * c + b * s * s, off, off, a * s * s + b * c * c


# --------------------------------------------------------------------------------------------------
# The pursuer
# --------------------------------------------------------------------------------------------------


def _make_camera(camera: str | Camera) -> Camera:
    camera = make_camera("omnidirectional" if camera == "omni" else camera)
    if not isinstance(camera, (PinholeCamera, OmnidirectionalCamera)):
        raise ValueError(f"camera must be a PinholeCamera or OmnidirectionalCamera, got {type(camera).__name__}")
    return camera


def _check_distance(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"VisualPursuer: {name} must be a positive finite distance (m), got {value!r}")
    return float(value)


def aux_camera_pose(d: float, mount_offset: float) -> np.ndarray:
    """Pursuer pose whose camera is ``d`` straight in front of an evader at the origin with body heading
    pi/2 (facing +y), looking at it (Algorithm 1's C1 / C2, relative to the evader's body)."""
    return np.array([0.0, d + mount_offset, -math.pi / 2])


class VisualPursuer(PolicyBase):
    """Theorem 1 on the evader state estimated from images with the 1D trifocal tensor (Algorithm 1).

    Args:
        camera: "conventional" (pinhole, half-FOV 65 deg > S), "conventional-narrow" (40 deg),
            "omnidirectional", or a camera model.
        estimator: a name of ``ESTIMATORS``: "constrained-linear" (default: the Eq. 26-structured estimate,
            as accurate in play as with Gauss-Newton and 3x faster), "constrained" (+ Gauss-Newton), "svd"
            (the paper's), "svd-refined".
        pattern: the evader's marker pattern (default: ``MarkerPattern()``, 0.9 m, 9 markers).
        noise: image noise of the sensor (default 0.5 px; ``None`` for noise-free images).
        d_e, d_i: Algorithm 1's distances: I2 at d_e, I1 at d_e + d_i in front of the evader (1 m, 1 m).
        aux_frames: images averaged per auxiliary view at initialization.
        filter: a ``FilterConfig`` for the Kalman filter, or ``None`` for the paper's memoryless estimate.
        intrinsics: ``None`` (the conventional camera's true (fx, u0)), ``(fx, u0)``, or ``"self-calibrate"``:
            Algorithm 1 step 3 at every reset, from the auxiliary views plus the recipe's six in-place turns
            (``recommended_third_views``) and a bundle adjustment (``refine_calibration``); a calibration that
            fails raises ``CalibrationError``. Conventional cameras only.
        e_threshold: the transfer-error threshold of Algorithm 1 (rad).
        boundary_layer: half-width of the law's boundary layer about the universal surface in units of
            ``bearing_std`` (``feedback_control``; 0 for Theorem 1 exactly on the estimate).
    """

    observation_kind = "image"

    def __init__(
        self,
        camera: str | Camera = "conventional",
        estimator: str = "constrained-linear",
        *,
        pattern: MarkerPattern | None = None,
        noise: ImageNoise | None = DEFAULT_NOISE,
        d_e: float = 1.0,
        d_i: float = 1.0,
        aux_frames: int = DEFAULT_AUX_FRAMES,
        filter: FilterConfig | None = FilterConfig(),  # noqa: A002 - the paper's word
        intrinsics: tuple[float, float] | str | None = None,
        e_threshold: float | None = None,
        boundary_layer: float = DEFAULT_BOUNDARY_LAYER,
    ) -> None:
        self.camera = _make_camera(camera)
        if isinstance(boundary_layer, bool) or not isinstance(boundary_layer, (int, float)) or not (
            math.isfinite(boundary_layer) and boundary_layer >= 0
        ):
            raise ValueError(f"VisualPursuer: boundary_layer must be a finite number >= 0, got {boundary_layer!r}")
        self.boundary_layer = float(boundary_layer)
        if estimator not in ESTIMATORS:
            raise ValueError(f"VisualPursuer: estimator must be one of {sorted(ESTIMATORS)}, got {estimator!r}")
        self.estimator_name = estimator
        self.pattern = pattern if pattern is not None else MarkerPattern()
        if not isinstance(self.pattern, MarkerPattern):
            raise ValueError(f"VisualPursuer: pattern must be a MarkerPattern, got {type(pattern).__name__}")
        if noise is not None and not isinstance(noise, ImageNoise):
            raise ValueError(f"VisualPursuer: noise must be an ImageNoise or None, got {type(noise).__name__}")
        self.sensor = MarkerSensor(self.camera, self.pattern, noise)
        self.d_e = _check_distance(d_e, "d_e")
        self.d_i = _check_distance(d_i, "d_i")
        if isinstance(aux_frames, bool) or not isinstance(aux_frames, int) or aux_frames < 1:
            raise ValueError(f"VisualPursuer: aux_frames must be a positive int, got {aux_frames!r}")
        self.aux_frames = aux_frames
        if filter is not None and not isinstance(filter, FilterConfig):
            raise ValueError(f"VisualPursuer: filter must be a FilterConfig or None, got {filter!r}")
        self.filter_config = filter
        self.conventional = isinstance(self.camera, PinholeCamera)
        self.self_calibrate = isinstance(intrinsics, str)
        self.calibration: RefinedCalibration | None = None
        if self.self_calibrate:
            if intrinsics != "self-calibrate":
                raise ValueError(
                    f"VisualPursuer: intrinsics must be None, (fx, u0) or 'self-calibrate', got {intrinsics!r}"
                )
            if not self.conventional:
                raise ValueError("VisualPursuer: self-calibration applies to the conventional camera only")
            if self.camera.mount_offset != 0.0:
                raise ValueError("VisualPursuer: self-calibration turns the camera in place: it needs mount_offset 0")
            self.intrinsics = None  # set at reset, from the calibration views
        elif intrinsics is None:
            self.intrinsics = (float(self.camera.fx), float(self.camera.u0)) if self.conventional else None
        else:
            if not self.conventional:
                raise ValueError("VisualPursuer: intrinsics (fx, u0) apply to the conventional camera only")
            fx, u0 = (float(v) for v in intrinsics)
            if not (math.isfinite(fx) and fx > 0 and math.isfinite(u0)):
                raise ValueError(f"VisualPursuer: intrinsics must be (fx > 0, u0) finite, got {intrinsics!r}")
            self.intrinsics = (fx, u0)
        method, refine = ESTIMATORS[estimator]
        kwargs: dict[str, Any] = {} if e_threshold is None else {"e_threshold": float(e_threshold)}
        # The structured estimator's degenerate case is tested directly (coincides_with_auxiliary_view), so
        # Algorithm 1's transfer error is computed only for the paper's SVD tensor, which needs it.
        self.estimator = TrifocalEstimator(
            self.d_e, self.d_i, method=method, refine=refine, report_transfer_error=method == "svd", **kwargs
        )
        self.detector = MarkerDetector.from_pattern(self.pattern)
        self.tracker = MarkerTracker(self.detector)
        self.filter = EvaderFilter(filter) if filter is not None else None
        self._aux_key: tuple | None = None

    def __repr__(self) -> str:
        kind = "conventional" if self.conventional else "omnidirectional"
        return f"VisualPursuer(camera={kind!r}, estimator={self.estimator_name!r})"

    # --- 1D points -------------------------------------------------------------------------------

    def points_1d(self, pixels: np.ndarray) -> np.ndarray:
        """1D projective points (K, 2) of marker centroids (K, 2): ``[u_n, 1]`` (Eq. 23) or ``[sin t, cos t]``."""
        if self.conventional:
            fx, u0 = self.intrinsics
            return points_from_pixels(pixels[:, 0], fx, u0)
        return points_from_bearings(self.camera.pixel_to_bearing(pixels))

    @property
    def bearing_std(self) -> float:
        """Bearing noise (rad) of one marker at the image centre: pixel std over the focal length."""
        px = max(self.sensor.noise.pixel_std if self.sensor.noise is not None else 0.0, RENDER_FLOOR_PX)
        if self.conventional:
            return px / self.intrinsics[0]
        cam = self.camera
        return px / (cam.gamma * float(cam.radius_at_elevation(0.0)))

    # --- Algorithm 1, initialization ---------------------------------------------------------------

    def auxiliary_pixels(self, distance: float, rng: np.random.Generator | None) -> np.ndarray:
        """Marker centroids (K, 2) of the view ``distance`` in front of the evader, averaged over
        ``aux_frames`` images (NaN for markers seen in fewer than half of them)."""
        out = self.averaged_pixels(aux_camera_pose(distance, self.camera.mount_offset), rng)
        keep = self.separated(out, distance)
        if np.count_nonzero(keep) < self.estimator.min_points:  # too crowded to be choosy
            return out
        return np.where(keep[:, None], out, np.nan)

    def averaged_pixels(self, pose: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """Marker centroids (K, 2) seen from the pursuer ``pose`` of an evader at the origin facing +y, averaged
        over ``aux_frames`` images (one if noise-free), NaN for markers seen in fewer than half of them."""
        noisy = self.sensor.noise is not None and not self.sensor.noise.is_null
        frames = self.aux_frames if noisy else 1
        acc = np.zeros((self.detector.n_markers, 2))
        seen = np.zeros(self.detector.n_markers)
        buffer = FrameBuffer(self.camera)  # the same images as sensor.render, drawn into one frame
        sensor = self.sensor
        for _ in range(frames):
            image = buffer.render(sensor.pattern, pose, np.zeros(2), math.pi / 2, noise=sensor.noise, rng=rng)
            px = detect_markers(image, self.detector)
            ok = np.isfinite(px[:, 0])
            acc[ok] += px[ok]
            seen += ok
        with np.errstate(invalid="ignore", divide="ignore"):
            out = acc / seen[:, None]
        out[seen < 0.5 * frames] = np.nan
        return out

    def view_pixels(self, c2_pose: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """``averaged_pixels`` from a camera pose ``(x, y, phi)`` in the C2 frame (C2 at the origin facing +y,
        the evader at (0, d_e), phi CCW from +y); the C2 frame is the world turned by pi about (0, d_e)."""
        x, y, phi = (float(a) for a in c2_pose)
        return self.averaged_pixels(np.array([-x, self.d_e - y, phi - math.pi / 2]), rng)

    def calibrate(self, pixels_c1: np.ndarray, pixels_c2: np.ndarray, rng: np.random.Generator | None) -> None:
        """Algorithm 1 step 3 (Faugeras et al. 2000, in the measured recipe of docs/calibration.md): turn the
        camera in place at C2 and C1 (``recommended_third_views``), start from the in-place homography and
        bundle-adjust all eight views with C1, C2 known. Sets ``intrinsics``; raises ``CalibrationError``."""
        extra = recommended_third_views(
            self.d_e,
            self.d_i,
            pattern_radius=self.pattern.scale / math.sqrt(3.0),
            half_fov=self.camera.half_fov - math.radians(1.0),
        )
        views = [pixels_c1, pixels_c2] + [self.view_pixels(pose, rng) for pose in extra]
        columns = np.array([v[:, 0] for v in views])
        seen = np.all(np.isfinite(columns), axis=0)
        if np.count_nonzero(seen) < 7:
            reason = f"needs 7 markers seen in all {len(views)} views, got {int(seen.sum())}"
            raise CalibrationError(CalibrationResult(math.nan, math.nan, math.nan, False, reason))
        known = {0: np.array([0.0, -self.d_i, 0.0]), 1: np.zeros(3)}
        poses = np.vstack([known[0], known[1], extra])
        noise = self.sensor.noise.pixel_std if self.sensor.noise is not None else 0.0
        result = refine_calibration(
            columns[:, seen],
            known_poses=known,
            initial_poses=poses,
            shared_centres=[[1, 2, 3, 4, 5], [0, 6, 7]],
            pixel_sigma=max(noise, RENDER_FLOOR_PX) / math.sqrt(self.aux_frames),
        )
        self.calibration = result
        if not result.ok:
            raise CalibrationError(result)
        self.intrinsics = (float(result.fx), float(result.u0))

    def marker_radius_px(self, distance: float) -> float:
        """Image radius (px) of a marker ``distance`` metres away, as the renderer clips it."""
        d = max(distance, 1e-3)
        cam = self.camera
        scale = cam.fx / d if self.conventional else cam.gamma / (cam.xi * d)
        return min(max(self.pattern.marker_radius * scale, MIN_RADIUS_PX), MAX_RADIUS_PX)

    def separated(self, pixels: np.ndarray, distance: float) -> np.ndarray:
        """Mask (K,) of detected markers whose disc overlaps no other's, for a pattern ``distance`` away
        (its nearest markers at distance minus the pattern's circumradius)."""
        near = distance - self.pattern.scale / math.sqrt(3.0)
        limit = 2.0 * self.marker_radius_px(near) + OVERLAP_MARGIN_PX
        ok = np.isfinite(pixels[:, 0])
        p = pixels if ok.all() else np.where(ok[:, None], pixels, 1e9 * np.arange(1, len(pixels) + 1)[:, None])
        d = p[:, None, :] - p[None, :, :]
        d2 = np.einsum("ijk,ijk->ij", d, d)
        d2.flat[:: len(p) + 1] = np.inf
        return ok & (d2.min(axis=1) >= limit * limit)

    def initialize(self, rng: np.random.Generator | None) -> None:
        """Algorithm 1, steps 1-5: the auxiliary images I1 (C1, d_e + d_i) and I2 (C2, d_e); with
        ``intrinsics="self-calibrate"`` also step 3, the conventional camera's (fx, u0) from extra views."""
        pixels_c1 = self.auxiliary_pixels(self.d_e + self.d_i, rng)
        pixels_c2 = self.auxiliary_pixels(self.d_e, rng)
        if self.self_calibrate:
            self.calibrate(pixels_c1, pixels_c2, rng)
        u = self.points_1d(pixels_c1)
        v = self.points_1d(pixels_c2)
        self.aux_points = (u, v)
        self.aux_bearings = np.arctan2(np.stack([u[:, 0], v[:, 0]]), np.stack([u[:, 1], v[:, 1]]))
        self._aux_seen = np.isfinite(self.aux_bearings)
        self._aux_filled = np.where(self._aux_seen, self.aux_bearings, 0.0)
        self._aux_counts = self._aux_seen.sum(axis=1)
        self.estimator.initialize(u, v)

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

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        init_rng, self._law_rng = rng.spawn(2)
        self.initialize(init_rng)
        self._sigma_b = self.bearing_std
        self._boundary_layer_rad = self.boundary_layer * self._sigma_b
        self.tracker.reset()
        if self.filter is not None:
            self.filter.reset()
        self.pose = (0.0, 0.0, math.pi / 2)  # odometry: the pursuer's own frame
        self._last_seen: tuple[float, float] | None = None  # odometry-frame position of the last estimate
        self._log: dict[str, list] = {k: [] for k in ("raw", "state", "status", "n_visible", "E", "u")}

    # --- the control loop (Algorithm 1, steps 6-9) ---------------------------------------------------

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

    def _law(self, q: tuple[float, float]) -> tuple[float, float]:
        x, y = float(q[0]), float(q[1])
        sign = 1.0
        if y == 0.0:
            sign = 1.0 if self._law_rng.random() < 0.5 else -1.0
        return feedback_control(x, y, self.params, self.dt, sign, self._boundary_layer_rad)

    def _rotate_towards(self, q: tuple[float, float] | None) -> tuple[float, float]:
        """Rotate in place at Vp/b towards the side where the evader was last seen (left if never)."""
        side = -1.0 if q is None or q[0] < 0 else 1.0  # x > 0: evader on the right, turn clockwise
        w = self.params.b * self.params.omega_max  # wheel speed of a full-rate turn (= Vp)
        return side * w, -side * w

    def act(self, observation: np.ndarray) -> np.ndarray:
        image = observation
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(
                f"VisualPursuer.act needs a uint8 (H, W, 3) image, got {getattr(image, 'dtype', type(image))} "
                f"{getattr(image, 'shape', '')}"
            )
        if image.shape[:2] != (self.camera.height, self.camera.width):
            raise ValueError(
                f"VisualPursuer.act: image is {image.shape[1]}x{image.shape[0]}, "
                f"the camera is {self.camera.width}x{self.camera.height}"
            )
        pixels = self.tracker.update(image)
        w = self.points_1d(pixels)
        visible = np.isfinite(w[:, 0])
        n_visible = int(np.count_nonzero(visible))
        nan2 = (math.nan, math.nan)
        raw: tuple[float, float] = nan2
        E = math.nan
        min_points = self.estimator.min_points
        if n_visible >= min_points and self.coincides_with_auxiliary_view(w):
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

        vp = self.params.v_pursuer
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

        if status in (STATUS_OK, STATUS_REJECTED):
            u = self._law(q)
        elif status == STATUS_DEGENERATE:
            u = (vp, vp)  # Algorithm 1, step 7
            q = nan2
        elif status == STATUS_FEW_MARKERS:
            t = float(np.mean(self._bearings(pixels[visible])))
            pred = self._predicted_state()
            r = math.hypot(*pred) if pred is not None else 2.0 * self.params.l
            q = (r * math.sin(t), r * math.cos(t) + self.camera.mount_offset)
            u = self._law(q)
        elif status == STATUS_FAILED:
            q = self._predicted_state()
            u = self._law(q) if q is not None else (vp, vp)
            q = q if q is not None else nan2
        else:  # out of view
            q = self._predicted_state()
            u = self._rotate_towards(q)
            q = q if q is not None else nan2
        u1, u2 = min(max(float(u[0]), -vp), vp), min(max(float(u[1]), -vp), vp)

        log = self._log
        log["raw"].append(raw)
        log["state"].append(q)
        log["status"].append(status)
        log["n_visible"].append(n_visible)
        log["E"].append(E)
        log["u"].append((u1, u2))
        # odometry and the filter's prediction to the next frame, from the pursuer's own command
        nu, omega = 0.5 * (u1 + u2), (u2 - u1) / (2.0 * self.params.b)
        self.pose = ddr_pose_after_floats(*self.pose, nu, omega, self.dt)
        if self.filter is not None:
            self.filter.predict(self.dt)
        return np.array((u1, u2))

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

    def _bearings(self, pixels: np.ndarray) -> np.ndarray:
        if self.conventional:
            fx, u0 = self.intrinsics
            return np.arctan((pixels[:, 0] - u0) / fx)
        return self.camera.pixel_to_bearing(pixels)

    def episode_record(self) -> dict[str, np.ndarray]:
        """Per step (one row per act call): ``raw`` (the estimator's reduced state, NaN if none),
        ``state`` (what the law used), ``status`` (STATUS_*), ``n_visible``, ``E`` (transfer error) and
        ``u`` (wheel speeds). The true state is not here: the pursuer never sees it (see join_truth)."""
        log = self._log
        n = len(log["status"])
        return {
            "raw": np.array(log["raw"]).reshape(n, 2),
            "state": np.array(log["state"]).reshape(n, 2),
            "status": np.array(log["status"], dtype=np.int8),
            "n_visible": np.array(log["n_visible"], dtype=np.int16),
            "E": np.array(log["E"], dtype=float),
            "u": np.array(log["u"]).reshape(n, 2),
        }


def join_truth(episode: Any) -> dict[str, np.ndarray]:
    """The visual pursuer's record of ``episode`` joined with the simulator's true reduced state (evaluation
    only): adds ``true`` (T, 2), ``error_raw``, ``error`` (m) and ``range`` (m) per step."""
    rec = dict(episode.extras["pursuer"])
    n = len(rec["status"])
    true = np.asarray(episode.reduced_state[:n], dtype=float)
    rec["true"] = true
    rec["range"] = np.hypot(true[:, 0], true[:, 1])
    rec["error_raw"] = np.hypot(*(rec["raw"] - true).T)
    rec["error"] = np.hypot(*(rec["state"] - true).T)
    return rec
