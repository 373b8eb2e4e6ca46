"""Self-calibration of a conventional (1D projective) camera from three views (Algorithm 1, step 3).

The intrinsics ``(fx, u0)`` of Eq. 23 by the method of Faugeras, Quan & Sturm (2000), in submodules:

* :mod:`.tensor`: camera matrices, projection to pixels and the uncalibrated 1D trifocal tensor (Eq. 24):
  from cameras, estimated from pixel columns, transfer and Sampson errors.
* :mod:`.circular_points`: ``(fx, u0)`` from the images of the circular points (the tensor's cubic,
  :func:`self_calibrate`) and from an in-place rotation homography.
* :mod:`.decomposition`: Euclidean decomposition of the calibrated tensor, triangulation, resection.
* :mod:`.bundle`: bundle adjustment over all views (:func:`refine_calibration`).
* :mod:`.recipe`: the measured extra views (:func:`recommended_third_views`).
* :mod:`.results`: the result dataclasses and :class:`CalibrationError`.
"""

from pursuit_env.vision.calibration.bundle import refine_calibration
from pursuit_env.vision.calibration.circular_points import (
    calibrate_from_rotation,
    calibrate_or_raise,
    circular_point_cubic,
    estimate_rotation_homography,
    self_calibrate,
)
from pursuit_env.vision.calibration.decomposition import decompose_calibrated_tensor
from pursuit_env.vision.calibration.recipe import recommended_third_views
from pursuit_env.vision.calibration.results import CalibrationError, CalibrationResult, RefinedCalibration
from pursuit_env.vision.calibration.tensor import (
    MIN_CORRESPONDENCES,
    calibrated_tensor,
    camera_matrix,
    estimate_uncalibrated_tensor,
    project_pixels,
    rotation,
    sampson_error,
    transfer_error,
    trifocal_tensor_from_cameras,
)

__all__ = [
    "MIN_CORRESPONDENCES",
    "CalibrationError",
    "CalibrationResult",
    "RefinedCalibration",
    "calibrate_from_rotation",
    "calibrate_or_raise",
    "calibrated_tensor",
    "camera_matrix",
    "circular_point_cubic",
    "decompose_calibrated_tensor",
    "estimate_rotation_homography",
    "estimate_uncalibrated_tensor",
    "project_pixels",
    "recommended_third_views",
    "refine_calibration",
    "rotation",
    "sampson_error",
    "self_calibrate",
    "transfer_error",
    "trifocal_tensor_from_cameras",
]
