"""The visual pursuer's decision (Sec. 4, Algorithm 1 steps 7-8, Theorem 1): ``VisualPursuer`` and ``join_truth``.

``VisualPursuer.act`` checks the image, takes the frame's status and estimate from the tracking
(``policies.visual.tracking``) and chooses the control from the status: Theorem 1
(``pursuit_env.game.law.feedback_control``) on the filtered state; drive straight (+Vp, +Vp) when the view is
degenerate (step 7); Theorem 1 on the predicted range and the measured bearing when too few markers are seen, on the
filter's prediction when the estimate failed or was rejected; rotate in place towards the last sighting when no
marker is seen. The constructor's checks, ``reset`` (which runs Algorithm 1's initialization,
``policies.visual.sensor``) and the episode record are here too; the sensor and tracking methods come from
``SensorMixin`` and ``TrackingMixin``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from policies.base import PolicyBase
from policies.visual.kalman import EvaderFilter, FilterConfig, realistic_filter_config
from policies.visual.sensor import DEFAULT_AUX_FRAMES, DEFAULT_NOISE, SensorMixin, _check_distance, _make_camera
from policies.visual.tracking import (
    ESTIMATORS,
    MAX_LATENCY_FRAMES,
    STATUS_DEGENERATE,
    STATUS_FAILED,
    STATUS_FEW_MARKERS,
    STATUS_NO_FRAME,
    STATUS_OK,
    STATUS_REJECTED,
    TrackingMixin,
)
from pursuit_env.cameras import Camera, ImageNoise, MarkerPattern, MarkerSensor, PinholeCamera
from pursuit_env.game.law import feedback_control
from pursuit_env.params import GameParams
from pursuit_env.sensing import InitializationViews, VisualObservation
from pursuit_env.vision.calibration import RefinedCalibration
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker
from pursuit_env.vision.pattern_pose import PatternPoseEstimator
from pursuit_env.vision.trifocal import TrifocalEstimator

DEFAULT_BOUNDARY_LAYER = 0.3
"""Half-width of the law's boundary layer about the universal surface, in units of ``bearing_std`` (one
marker's bearing noise): ~1 mrad at 0.5 px, what the league's optimal-evader games measured best (docs/visual.md)."""

ROBUST_HYSTERESIS = 0.02
"""The robust preset's hysteresis band about R_S's edges off the universal surface, in units of l: R_S counts
as widened by it while the pursuer drives straight and narrowed by it while it rotates (`feedback_control`'s
``straight_margin``; docs/sensing_adversaries.md, "Theorem 1 fed estimates"); the preset tapers it to Region I's
barrier (``ROBUST_HYSTERESIS_REACH``)."""

ROBUST_HYSTERESIS_REACH = 0.6
"""The robust preset's taper of the hysteresis band, in units of l: the band's full width on Region I's barrier
(the edge s = S, where V jumps), none from this distance of it on (`feedback_control`'s ``margin_reach``): about
the transition surface far from the barrier, where V is continuous, the band only delays the switches an
unpredictable evader forces (docs/sensing_adversaries.md, "Theorem 1 fed estimates")."""

ROBUST_ACCEL_DENSITY = 0.1
"""The robust preset's filter process noise q (m^2/s^3, `FilterConfig.accel_density`): the unpredictable evader's
heading changes (~0.25 m/s every ~0.5 s are q ~ 0.1), which the default 0.03 follows ~0.3 s late; the bearing
layer, in stds of the same filter, widens with it (docs/sensing_adversaries.md, "Theorem 1 fed estimates")."""

ROBUST_BEARING_LAYER = 3.0
"""The robust preset's boundary layer about the universal surface, in standard deviations of the filter's bearing of
the evader (``bearing_layer``): where the estimate is uncertain (long range, one face of markers) the law stops
steering on its noise (docs/sensing_adversaries.md, "Theorem 1 fed estimates")."""

PAPER_PIPELINE: dict[str, Any] = {
    "estimator": "svd",
    "normalize": False,
    "aux_frames": 1,
    "filter": None,
    "boundary_layer": 0.0,
}
"""``VisualPursuer(preset="paper")``: Algorithm 1 as printed, with only the errata's corrections: the linear SVD
tensor of Eq. 24 on the raw 1D points (no normalization), one image per auxiliary view, no filter (the estimate
of each frame drives Theorem 1 directly) and no boundary layer about the universal surface."""

ROBUST_PIPELINE: dict[str, Any] = {
    "estimator": "pattern",
    "filter": realistic_filter_config(accel_density=ROBUST_ACCEL_DENSITY),
    "latency_frames": "auto",
    "hysteresis": ROBUST_HYSTERESIS,
    "hysteresis_reach": ROBUST_HYSTERESIS_REACH,
    "bearing_layer": ROBUST_BEARING_LAYER,
}
"""``VisualPursuer(preset="robust")``, the pursuer built for the realistic sensing (issue 15): the pattern pose fit
from whichever markers are seen, with candidates per colour and a consensus over identities that rejects
distractors (`pursuit_env.vision.pattern_pose.robust_pattern_fit`); the Kalman filter with the odometry's drift
and slip bias, the fit's own covariance (`realistic_filter_config`) and the process noise of an unpredictable
evader (``ROBUST_ACCEL_DENSITY``); each frame fused at its capture time, the latency read off the frame's timestamp
(docs/filter.md, docs/realistic.md); a hysteresis band about Region I's barrier (``ROBUST_HYSTERESIS``, tapered to
none at ``ROBUST_HYSTERESIS_REACH``) and a boundary layer about the universal surface as wide as the filter's
bearing uncertainty (``ROBUST_BEARING_LAYER``)."""

PIPELINE_PRESETS: dict[str, dict[str, Any]] = {"paper": PAPER_PIPELINE, "robust": ROBUST_PIPELINE}

# --------------------------------------------------------------------------------------------------
# The pursuer
# --------------------------------------------------------------------------------------------------


class VisualPursuer(SensorMixin, TrackingMixin, PolicyBase):
    """Theorem 1 on the evader state estimated from images with the 1D trifocal tensor (Algorithm 1).

    Args:
        camera: "conventional" (pinhole, half-FOV 65 deg > S), "conventional-narrow" (40 deg),
            "omnidirectional", or a camera model.
        estimator: a name of ``ESTIMATORS``: "constrained-linear" (default: the Eq. 26-structured estimate,
            as accurate in play as with Gauss-Newton and 3x faster), "constrained" (+ Gauss-Newton), "svd"
            (the paper's), "svd-refined", "pattern" (the pose fitted to the markers seen, given the pattern:
            survives occlusion and several targets).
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
        normalize: the SVD estimators' Hartley-style normalization of the 1D points (the paper prints none).
        preset: ``None`` (the project's pipeline, as set by the arguments), ``"paper"``: Algorithm 1 as printed
            (``PAPER_PIPELINE``: the raw SVD tensor, one frame per auxiliary view, no filter, no boundary layer),
            or ``"robust"`` (``ROBUST_PIPELINE``: the pattern fit with distractor rejection, the drift-aware
            filter, latency from the frames' timestamps); a preset fixes the arguments it names.
        latency_frames: the world's frame latency as the pursuer knows it: each frame is taken as captured this
            many steps ago and fused as a measurement of the evader then, through the odometry pose of that
            time; the law acts on the filter's prediction to now (docs/filter.md; 1 for the realistic sensing).
            ``"auto"``: read off each frame's capture time (`VisualObservation.frame_time`, the camera's
            timestamp), up to ``MAX_LATENCY_FRAMES``.
        hysteresis: half-width of a hysteresis band about R_S's edges off the universal surface, in units of
            l (0: off): R_S counts as widened by it while the law's last command drove straight and narrowed by
            it while it rotated, so that an estimate a few millimetres across Region I's edge does not flip the
            law (`feedback_control`'s ``straight_margin``).
        hysteresis_reach: taper the band to Region I's barrier, the edge s = S where the value jumps: its full
            width there, none from this distance (units of l) on (`feedback_control`'s ``margin_reach``); inf
            (the default): the whole band about all of R_S's edges.
        bearing_layer: the boundary layer about the universal surface widened to this many standard deviations
            of the filter's bearing of the evader (its position std across the line of sight over the range)
            where that is wider than ``boundary_layer``'s (0: off).
    """

    observation_kind = "visual"
    """It receives `pursuit_env.sensing.VisualObservation`s (the frame, the wheel encoders' reading, the paper's
    point features); a bare image is accepted too (odometry then dead-reckons its own commands)."""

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
        filter: FilterConfig | None = FilterConfig(),  # noqa: A002, B008 - the paper's word; a frozen dataclass
        intrinsics: tuple[float, float] | str | None = None,
        e_threshold: float | None = None,
        boundary_layer: float = DEFAULT_BOUNDARY_LAYER,
        normalize: bool = True,
        preset: str | None = None,
        latency_frames: int | str = 0,
        hysteresis: float = 0.0,
        bearing_layer: float = 0.0,
        hysteresis_reach: float = math.inf,
    ) -> None:
        if preset is not None:
            if preset not in PIPELINE_PRESETS:
                raise ValueError(
                    f"VisualPursuer: preset must be None or one of {sorted(PIPELINE_PRESETS)}, got {preset!r}"
                )
            fixed = PIPELINE_PRESETS[preset]
            given = {
                "estimator": estimator,
                "normalize": normalize,
                "aux_frames": aux_frames,
                "filter": filter,
                "boundary_layer": boundary_layer,
                "latency_frames": latency_frames,
                "hysteresis": hysteresis,
                "bearing_layer": bearing_layer,
                "hysteresis_reach": hysteresis_reach,
            }
            defaults = {
                "estimator": "constrained-linear",
                "normalize": True,
                "aux_frames": DEFAULT_AUX_FRAMES,
                "filter": FilterConfig(),
                "boundary_layer": DEFAULT_BOUNDARY_LAYER,
                "latency_frames": 0,
                "hysteresis": 0.0,
                "bearing_layer": 0.0,
                "hysteresis_reach": math.inf,
            }
            clash = sorted(k for k in fixed if given[k] != defaults[k] and given[k] != fixed[k])
            if clash:
                raise ValueError(
                    f"VisualPursuer: preset={preset!r} fixes {sorted(fixed)}, and {clash} were given other "
                    "values: leave the preset out to set them one by one"
                )
            chosen = {**given, **fixed}
            estimator, normalize, aux_frames = chosen["estimator"], chosen["normalize"], chosen["aux_frames"]
            filter, boundary_layer = chosen["filter"], chosen["boundary_layer"]  # noqa: A001
            latency_frames, hysteresis = chosen["latency_frames"], chosen["hysteresis"]
            bearing_layer, hysteresis_reach = chosen["bearing_layer"], chosen["hysteresis_reach"]
        self.preset = preset
        self.auto_latency = latency_frames == "auto"
        if self.auto_latency:
            latency_frames = 0  # until the first frame's timestamp says otherwise
        if isinstance(latency_frames, bool) or not isinstance(latency_frames, int) or latency_frames < 0:
            raise ValueError(
                f"VisualPursuer: latency_frames must be a non-negative int or 'auto', got {latency_frames!r}"
            )
        self.latency_frames = latency_frames
        if not isinstance(normalize, bool):
            raise ValueError(f"VisualPursuer: normalize must be a bool, got {normalize!r}")
        self.normalize = normalize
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
        if isinstance(hysteresis, bool) or not isinstance(hysteresis, (int, float)) or not (
            math.isfinite(hysteresis) and hysteresis >= 0
        ):
            raise ValueError(f"VisualPursuer: hysteresis must be a finite number >= 0, got {hysteresis!r}")
        self.hysteresis = float(hysteresis)
        if isinstance(hysteresis_reach, bool) or not isinstance(hysteresis_reach, (int, float)) or not (
            hysteresis_reach > 0
        ):
            raise ValueError(
                f"VisualPursuer: hysteresis_reach must be a number > 0 (inf: everywhere), got {hysteresis_reach!r}"
            )
        self.hysteresis_reach = float(hysteresis_reach)
        if isinstance(bearing_layer, bool) or not isinstance(bearing_layer, (int, float)) or not (
            math.isfinite(bearing_layer) and bearing_layer >= 0
        ):
            raise ValueError(f"VisualPursuer: bearing_layer must be a finite number >= 0, got {bearing_layer!r}")
        self.bearing_layer = float(bearing_layer)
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
        if method == "pattern":
            self.estimator = self._pattern_estimator()
        else:
            self.estimator = TrifocalEstimator(
                self.d_e,
                self.d_i,
                method=method,
                refine=refine,
                report_transfer_error=method == "svd",
                normalize=normalize,
                **kwargs,
            )
        self.detector = MarkerDetector.from_pattern(self.pattern)
        self.tracker = MarkerTracker(self.detector)
        self.filter = EvaderFilter(filter) if filter is not None else None
        self._aux_key: tuple | None = None
        self.views: InitializationViews | None = None
        self._initialized = False

    def _pattern_estimator(self) -> PatternPoseEstimator:
        """The pattern fit for the pursuer's pattern (the markers' top-view positions in the body frame)."""
        return PatternPoseEstimator(self.pattern.body_points[:, :2])

    def __repr__(self) -> str:
        kind = "conventional" if self.conventional else "omnidirectional"
        if self.preset is not None:
            return f"VisualPursuer(camera={kind!r}, preset={self.preset!r})"
        return f"VisualPursuer(camera={kind!r}, estimator={self.estimator_name!r})"

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        """Start an episode. Algorithm 1's initialization runs when the world hands its views
        (`receive_initialization`, right after this), or at the first frame with the pursuer's own sensor."""
        if self.auto_latency:
            self.latency_frames = 0
        super().reset(params, rng, dt)
        self._steps = 0  # act calls this episode: the pursuer's clock, steps * dt
        self._init_rng, self._law_rng = rng.spawn(2)
        self.views = None
        self._initialized = False
        self.tracker.reset()
        if self.filter is not None:
            self.filter.reset()
        self.pose = (0.0, 0.0, math.pi / 2)  # odometry: the pursuer's own frame
        self._last_seen: tuple[float, float] | None = None  # odometry-frame position of the last estimate
        self._driving_straight = False  # the law's last command: the hysteresis band's side
        self._log: dict[str, list] = {k: [] for k in ("raw", "state", "status", "n_visible", "E", "u")}

    def receive_initialization(self, views: InitializationViews) -> None:
        """Algorithm 1, steps 1-5, with the world's camera: the auxiliary views I1, I2 (and the calibration views
        when self-calibrating) taken from ``views``; unless self-calibrating, the pursuer is given its camera's
        model (``views.camera``: the intrinsics of a calibrated robot, its radial distortion included)."""
        if views.pattern != self.pattern:
            if views.pattern.targets != 1 and self.estimator.method != "pattern":
                raise ValueError(
                    f"VisualPursuer estimates from one target; the world's evader carries {views.pattern.targets} "
                    "copies (MarkerPattern.ring): use estimator='pattern', which reads them all, or a single-target "
                    "sensing (Sensing.preset(..., targets=1))"
                )
            self.pattern = views.pattern  # the evader's markers as the world has them
            self.detector = MarkerDetector.from_pattern(self.pattern)
            self.tracker = MarkerTracker(self.detector)
            if self.estimator.method == "pattern":
                self.estimator = self._pattern_estimator()
        if self.self_calibrate and isinstance(views.camera, PinholeCamera) and views.camera.is_distorted:
            raise ValueError(
                "VisualPursuer: self-calibration (Faugeras et al. 2000) models a distortion-free camera, and the "
                f"world's lens has radial distortion k1={views.camera.k1}, k2={views.camera.k2}: give the pursuer "
                "its calibrated model (intrinsics=None) or use a sensing without distortion "
                "(Sensing.preset('realistic', distortion=(0.0, 0.0)))"
            )
        if not self.self_calibrate:
            if isinstance(views.camera, PinholeCamera) != self.conventional:
                raise ValueError(
                    f"VisualPursuer: its camera is {'conventional' if self.conventional else 'omnidirectional'}, "
                    f"the world's is a {type(views.camera).__name__}"
                )
            self.camera = views.camera
            if self.conventional:
                self.intrinsics = (float(self.camera.fx), float(self.camera.u0))
        self.views = views
        self._initialize()

    def initialize_standalone(self) -> None:
        """Algorithm 1's initialization with the pursuer's own ``sensor`` (its camera, pattern and noise), for a
        pursuer used without a world (a benchmark, a test); ``act`` does it itself when no views came."""
        self.views = None
        self._initialize()

    def _initialize(self) -> None:
        self.initialize(self._init_rng)
        self._sigma_b = self.bearing_std
        if self.estimator.method == "pattern":
            self.estimator.bearing_std = self._sigma_b
        self._boundary_layer_rad = self.boundary_layer * self._sigma_b
        self._initialized = True

    # --- the control loop (Algorithm 1, steps 6-9) ---------------------------------------------------

    def _law(self, q: tuple[float, float]) -> tuple[float, float]:
        x, y = float(q[0]), float(q[1])
        sign = 1.0
        if y == 0.0:
            sign = 1.0 if self._law_rng.random() < 0.5 else -1.0
        band = self.hysteresis * self.params.l
        margin = band if self._driving_straight else -band
        reach = self.hysteresis_reach * self.params.l
        u = feedback_control(x, y, self.params, self.dt, sign, self._layer(x, y), margin, reach)
        self._driving_straight = u[0] == u[1]
        return u

    def _layer(self, x: float, y: float) -> float:
        """The boundary layer about the universal surface (rad): ``boundary_layer`` marker bearing stds, or
        ``bearing_layer`` stds of the filter's bearing of the evader (its position std across the line of
        sight over the range) where that is wider."""
        layer = self._boundary_layer_rad
        f = self.filter
        if self.bearing_layer == 0.0 or f is None or not f.initialized:
            return layer
        r = math.hypot(x, y)
        if r == 0.0:
            return layer
        # the unit vector across the line of sight, turned from the reduced frame into the odometry frame
        ox, oy = self._to_odometry((y / r, -x / r), (0.0, 0.0, self.pose[2]))
        a11, a12, a21, a22 = f.position_covariance
        var = ox * (a11 * ox + a12 * oy) + oy * (a21 * ox + a22 * oy)
        return max(layer, self.bearing_layer * math.sqrt(max(var, 0.0)) / r)

    def _rotate_towards(self, q: tuple[float, float] | None) -> tuple[float, float]:
        """Rotate in place at Vp/b towards the side where the evader was last seen (left if never)."""
        side = -1.0 if q is None or q[0] < 0 else 1.0  # x > 0: evader on the right, turn clockwise
        w = self.params.b * self.params.omega_max  # wheel speed of a full-rate turn (= Vp)
        return side * w, -side * w

    def act(self, observation: Any) -> np.ndarray:
        if not self._initialized:
            self._initialize()  # no views from a world: Algorithm 1 with the pursuer's own sensor
        features = None
        steps, self._steps = self._steps, self._steps + 1
        if isinstance(observation, VisualObservation):
            image, features = observation.image, observation.features
            if self.auto_latency and image is not None:
                lag = round(steps - observation.frame_time / self.dt)
                self.latency_frames = min(max(int(lag), 0), MAX_LATENCY_FRAMES)
            if observation.odometry is not None:
                self._advance(*observation.odometry)  # the last step's motion, as the encoders read it
            measured_odometry = True
        else:
            image, measured_odometry = observation, False
        if image is None:
            return self._act_without_frame(measured_odometry)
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
        status, raw, E, pixels, visible, n_visible = self._measure(image, features)
        nan2 = (math.nan, math.nan)

        vp = self.params.v_pursuer
        status, q = self._fuse(status, raw)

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
        if not measured_odometry:  # odometry and the filter's prediction to the next frame, from the command
            self._advance(u1, u2)
        return np.array((u1, u2))

    def _act_without_frame(self, measured_odometry: bool) -> np.ndarray:
        """A dropped frame: Theorem 1 on the filter's prediction (drive straight if it has none)."""
        vp = self.params.v_pursuer
        q = self._predicted_state()
        u1, u2 = self._law(q) if q is not None else (vp, vp)
        u1, u2 = min(max(float(u1), -vp), vp), min(max(float(u2), -vp), vp)
        nan2 = (math.nan, math.nan)
        log = self._log
        log["raw"].append(nan2)
        log["state"].append(q if q is not None else nan2)
        log["status"].append(STATUS_NO_FRAME)
        log["n_visible"].append(0)
        log["E"].append(math.nan)
        log["u"].append((u1, u2))
        if not measured_odometry:
            self._advance(u1, u2)
        return np.array((u1, u2))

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
