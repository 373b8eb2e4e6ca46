"""The visual pursuer's sensor and initialization (Sec. 4, Algorithm 1 steps 1-5).

The camera and its checks; the image side of every frame: marker centroids to 1D projective points (``[u_n, 1]``,
Eq. 23, or ``[sin t, cos t]``), the bearing noise of one marker, the overlap test of the markers' discs; and
Algorithm 1's initialization at reset: the auxiliary images I1 (C1, d_e + d_i in front of the evader) and I2
(C2, d_e; ``aux_camera_pose``), each averaged over ``aux_frames`` images, and with ``intrinsics="self-calibrate"``
step 3, the conventional camera's (fx, u0) from extra views (Faugeras et al. 2000, docs/calibration.md).

``SensorMixin`` holds these methods of ``VisualPursuer`` (``policies.visual.pursuer``), whose constructor sets the
attributes they read.
"""

from __future__ import annotations

import math

import numpy as np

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
from pursuit_env.sensing import InitializationViews
from pursuit_env.vision.calibration import (
    CalibrationError,
    CalibrationResult,
    RefinedCalibration,
    recommended_third_views,
    refine_calibration,
)
from pursuit_env.vision.detection import MarkerDetector, detect_markers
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


class SensorMixin:
    """``VisualPursuer``'s camera-side methods: 1D points, bearing noise, marker overlap, Algorithm 1 steps 1-5.

    Reads the attributes below (set by ``VisualPursuer.__init__``); ``calibrate`` sets ``intrinsics`` and
    ``calibration``, ``initialize`` the auxiliary views' 1D points and bearings (``aux_points``, ``aux_bearings``)
    and the masks the degenerate test of ``policies.visual.tracking`` uses.
    """

    camera: Camera
    conventional: bool
    intrinsics: tuple[float, float] | None
    pattern: MarkerPattern
    sensor: MarkerSensor
    detector: MarkerDetector
    estimator: TrifocalEstimator
    d_e: float
    d_i: float
    aux_frames: int
    self_calibrate: bool
    calibration: RefinedCalibration | None
    views: InitializationViews | None

    # --- 1D points -------------------------------------------------------------------------------

    def undistorted(self, pixels: np.ndarray) -> np.ndarray:
        """Centroids (K, 2) as the distortion-free camera would see them: the lens's radial model (k1, k2) of a
        calibrated conventional camera undone (`PinholeCamera.undistort_pixels`), so that Eq. 23 holds."""
        cam = self.camera
        if self.conventional and isinstance(cam, PinholeCamera) and cam.is_distorted:
            return cam.undistort_pixels(pixels)
        return pixels

    def points_1d(self, pixels: np.ndarray) -> np.ndarray:
        """1D projective points (K, 2) of marker centroids (K, 2): ``[u_n, 1]`` (Eq. 23) or ``[sin t, cos t]``."""
        if self.conventional:
            fx, u0 = self.intrinsics
            return points_from_pixels(self.undistorted(pixels)[:, 0], fx, u0)
        return points_from_bearings(self.camera.pixel_to_bearing(pixels))

    @property
    def bearing_std(self) -> float:
        """Bearing noise (rad) of one marker at the image centre: pixel std over the focal length."""
        px = max(self.sensor.noise.pixel_std if self.sensor.noise is not None else 0.0, RENDER_FLOOR_PX)
        if self.conventional:
            return px / self.intrinsics[0]
        cam = self.camera
        return px / (cam.gamma * float(cam.radius_at_elevation(0.0)))

    def _bearings(self, pixels: np.ndarray) -> np.ndarray:
        if self.conventional:
            fx, u0 = self.intrinsics
            return np.arctan((self.undistorted(pixels)[:, 0] - u0) / fx)
        return self.camera.pixel_to_bearing(pixels)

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
        over ``aux_frames`` images (one if noise-free), NaN for markers seen in fewer than half of them.

        With the world's initialization views (``views``, given at reset) the frames are the world's camera's:
        at most its ``frames_per_view``, or its exact point features when it hands them (the "paper" sensing).
        Without, the pursuer renders them with its own ``sensor`` (a stand-alone pursuer, e.g. a benchmark)."""
        views = self.views
        if views is not None and views.features is not None:
            return views.features(np.asarray(pose, dtype=float))
        if views is not None:
            frames = min(self.aux_frames, views.frames_per_view)

            def frame() -> np.ndarray:
                return views.frame(pose)
        else:
            noisy = self.sensor.noise is not None and not self.sensor.noise.is_null
            frames = self.aux_frames if noisy else 1
            buffer = FrameBuffer(self.camera)  # the same images as sensor.render, drawn into one frame
            sensor = self.sensor

            def frame() -> np.ndarray:
                return buffer.render(sensor.pattern, pose, np.zeros(2), math.pi / 2, noise=sensor.noise, rng=rng)

        acc = np.zeros((self.detector.n_markers, 2))
        seen = np.zeros(self.detector.n_markers)
        for _ in range(frames):
            image = frame()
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
        try:
            self.estimator.initialize(u, v)
            self.initialization_failure = ""
        except ValueError as err:  # too few markers in the views: the episode runs on bearings only
            self.initialization_failure = str(err)
