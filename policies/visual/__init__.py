"""The visual pursuer: the Theorem 1 law on the evader state estimated from camera images (Sec. 4, Algorithm 1).

Pipeline per frame (docs/visual.md): detect and identify the coloured markers (``MarkerTracker``), turn
their centroids into 1D projective points (``[u_n, 1]``, Eq. 23, or ``[sin t, cos t]``), estimate the pose
of the current view C3 with the 1D trifocal tensor against the two auxiliary views of the initialization
(Eqs. 24-29), smooth the estimated evader position with a Kalman filter in the pursuer's odometry frame
(its own commanded wheel speeds, Eq. 3: no ground truth), and apply ``feedback_control`` (Theorem 1).

The pursuer sees only the uint8 image it is given; its episode record holds its estimates, and
``join_truth`` adds the true reduced state from the simulator's ``Episode`` for evaluation.

Submodules (one job each):

- ``policies.visual.sensor``: constants (``DEFAULT_NOISE``, ``DEFAULT_AUX_FRAMES``, ...), the camera checks,
  ``aux_camera_pose``, 1D points and the overlap test, Algorithm 1's initialization (I1, I2, self-calibration).
- ``policies.visual.kalman``: ``FilterConfig``, ``EvaderFilter`` (Kalman filter in the odometry frame),
  ``line_of_sight_covariance``.
- ``policies.visual.tracking``: ``ESTIMATORS``, the status codes and the per-frame measurement (markers -> 1D
  points -> estimate -> status, filter fusion, odometry).
- ``policies.visual.pursuer``: ``VisualPursuer`` (its arguments, reset and the decision of ``act``, Theorem 1)
  and ``join_truth``.
"""

from policies.visual.kalman import EvaderFilter, FilterConfig, line_of_sight_covariance, realistic_filter_config
from policies.visual.pursuer import (
    DEFAULT_BOUNDARY_LAYER,
    PAPER_PIPELINE,
    PIPELINE_PRESETS,
    ROBUST_PIPELINE,
    VisualPursuer,
    join_truth,
)
from policies.visual.sensor import (
    DEFAULT_AUX_FRAMES,
    DEFAULT_NOISE,
    OVERLAP_MARGIN_PX,
    RENDER_FLOOR_PX,
    aux_camera_pose,
)
from policies.visual.tracking import (
    ESTIMATORS,
    STATUS_DEGENERATE,
    STATUS_FAILED,
    STATUS_FEW_MARKERS,
    STATUS_NAMES,
    STATUS_NO_FRAME,
    STATUS_OK,
    STATUS_OUT_OF_VIEW,
    STATUS_REJECTED,
)

__all__ = [
    "DEFAULT_AUX_FRAMES",
    "DEFAULT_BOUNDARY_LAYER",
    "PAPER_PIPELINE",
    "PIPELINE_PRESETS",
    "ROBUST_PIPELINE",
    "DEFAULT_NOISE",
    "ESTIMATORS",
    "OVERLAP_MARGIN_PX",
    "RENDER_FLOOR_PX",
    "STATUS_DEGENERATE",
    "STATUS_FAILED",
    "STATUS_FEW_MARKERS",
    "STATUS_NO_FRAME",
    "STATUS_NAMES",
    "STATUS_OK",
    "STATUS_OUT_OF_VIEW",
    "STATUS_REJECTED",
    "EvaderFilter",
    "FilterConfig",
    "VisualPursuer",
    "aux_camera_pose",
    "join_truth",
    "line_of_sight_covariance",
    "realistic_filter_config",
]
