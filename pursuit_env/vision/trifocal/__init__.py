"""The 1D trifocal tensor estimator of the evader's position (paper Sec. 4, Eqs. 23-29, Algorithm 1).

Submodules (each imports only numpy and the ones above it):

- ``geometry``: 1D points (Eq. 23), 1D cameras, the tensor from cameras and Eqs. 25-26, ``Pose`` (Eq. 29).
- ``pose_recovery``: the pose of C3 and its twin from a tensor (Eqs. 27-28), triangulation, cheirality.
- ``svd``: the paper's linear estimator of the tensor (Eq. 24, SVD, Hartley-style normalization).
- ``degeneracy``: the transfer error E and Algorithm 1's degeneracy test.
- ``constrained``: the Eq. 26-structured estimator with Gauss-Newton refinement (the ML estimate).
- ``crb``: the Cramer-Rao bound of the evader position.
- ``estimator``: ``TrifocalEstimator`` and ``EstimateResult``, the per-frame estimator of Algorithm 1.

Conventions: docs/conventions.md and the ``geometry`` docstring.
"""

from pursuit_env.vision.trifocal.constrained import MIN_POINTS_CONSTRAINED, estimate_pose_constrained
from pursuit_env.vision.trifocal.crb import position_crb
from pursuit_env.vision.trifocal.degeneracy import DEFAULT_E_THRESHOLD, is_degenerate, transfer, transfer_error
from pursuit_env.vision.trifocal.estimator import EstimateResult, TrifocalEstimator
from pursuit_env.vision.trifocal.geometry import (
    Pose,
    bearings_from_points,
    camera_matrix,
    points_from_bearings,
    points_from_pixels,
    pose_from_center,
    project,
    rotation,
    tensor_eq25,
    tensor_eq26,
    tensor_from_cameras,
)
from pursuit_env.vision.trifocal.pose_recovery import cheirality, poses_from_tensor, resolve_twin, triangulate
from pursuit_env.vision.trifocal.svd import (
    MIN_POINTS_SVD,
    design_matrix,
    design_singular_values,
    estimate_tensor_svd,
    normalizing_transform,
)

__all__ = [
    "DEFAULT_E_THRESHOLD",
    "MIN_POINTS_CONSTRAINED",
    "MIN_POINTS_SVD",
    "EstimateResult",
    "Pose",
    "TrifocalEstimator",
    "bearings_from_points",
    "camera_matrix",
    "cheirality",
    "design_matrix",
    "design_singular_values",
    "estimate_pose_constrained",
    "estimate_tensor_svd",
    "is_degenerate",
    "normalizing_transform",
    "points_from_bearings",
    "points_from_pixels",
    "pose_from_center",
    "poses_from_tensor",
    "position_crb",
    "project",
    "resolve_twin",
    "rotation",
    "tensor_eq25",
    "tensor_eq26",
    "tensor_from_cameras",
    "transfer",
    "transfer_error",
    "triangulate",
]
