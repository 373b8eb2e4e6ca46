"""Results and error of the 1D camera self-calibration (Algorithm 1, step 3; Faugeras, Quan & Sturm 2000).

Shared by :mod:`.circular_points` (the linear three-view calibration) and :mod:`.bundle` (its refinement).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "CalibrationError",
    "CalibrationResult",
    "RefinedCalibration",
]


class CalibrationError(RuntimeError):
    """Raised by :func:`calibrate_or_raise` when self-calibration fails; ``result`` holds the details."""

    def __init__(self, result: CalibrationResult) -> None:
        super().__init__(f"self-calibration failed: {result.reason}")
        self.result = result


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`self_calibrate`.

    Attributes:
        fx: focal length in pixels (Eq. 23), |Im| of the cubic's complex root pair (nan if none).
        u0: principal point column in pixels (Eq. 23), Re of that pair (nan if none).
        residual: RMS Sampson distance of the pixel data to the tensor (px; nan without data).
            It measures how well the data fit *a* trifocal tensor (outliers, mismatches), not the
            calibration's accuracy: with 7 points it is 0 whatever the noise.
        ok: True only if the calibration passed every check.
        reason: "" when ok, otherwise why it failed.
        fx_std: first-order standard deviation of fx predicted from the pixel noise (px; nan when
            it cannot be computed).
        u0_std: the same for u0 (px).
        degeneracy: norm of the cubic's coefficients relative to the tensor's, in normalised pixel
            coordinates; about 0 when the three views share one orientation.
    """

    fx: float
    u0: float
    residual: float
    ok: bool
    reason: str
    fx_std: float = float("nan")
    u0_std: float = float("nan")
    degeneracy: float = float("nan")


@dataclass(frozen=True)
class RefinedCalibration:
    """Outcome of :func:`refine_calibration` (bundle adjustment over all views).

    Attributes:
        fx, u0: refined intrinsics (px).
        poses: (m, 3) camera poses ``(x, y, phi)`` in the frame of ``known_poses`` if given, else in
            the frame of view 0 (view 0 at the origin, |centre of view 1| = 1).
        points: (n, 2) reconstructed plane points in the same frame.
        rms_px: RMS reprojection error after refinement (px).
        initial: the linear self-calibration the refinement started from.
        ok: False when the refinement did not reach a consistent fit (RMS above max_rms_px) or
            is ill-conditioned (predicted fx std above max_rel_std * fx).
        reason: "" when ok, otherwise why not.
        fx_std, u0_std: first-order std of fx and u0 (px) from the bundle's Jacobian.
    """

    fx: float
    u0: float
    poses: np.ndarray = field(repr=False)
    points: np.ndarray = field(repr=False)
    rms_px: float
    initial: CalibrationResult
    ok: bool = True
    reason: str = ""
    fx_std: float = float("nan")
    u0_std: float = float("nan")
