"""The estimator used in the control loop (Algorithm 1): the evader position (Eq. 29) from one frame.

Two estimators of the pose of C3 (and so of the evader in C3's frame, the pursuer's reduced space):

- ``"svd"``: the paper's plain linear estimator (Eq. 24 stacked, SVD, Eqs. 27-29 with the ERRATA
  fixes), Hartley-style point normalization, twin resolved by cheirality.
- ``"constrained"``: the tensor restricted to the structure of Eq. 26 (T221 = T222 = 0, known C1-C2
  geometry, calibrated views: 3 DOF), solved in closed form with sin^2 + cos^2 = 1 imposed, twin
  resolved by cheirality, then a few Gauss-Newton iterations on the bearing reprojection error of all
  three views (pose of C3 plus the marker points, C1 and C2 fixed: the maximum-likelihood estimate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pursuit_env.vision.trifocal.constrained import MIN_POINTS_CONSTRAINED, _check_distance, _Core
from pursuit_env.vision.trifocal.degeneracy import DEFAULT_E_THRESHOLD, _transfer_error
from pursuit_env.vision.trifocal.geometry import _as_points, _wrap, tensor_eq26
from pursuit_env.vision.trifocal.svd import MIN_POINTS_SVD

# --------------------------------------------------------------------------------------------------
# The estimator used in the control loop (Algorithm 1)
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EstimateResult:
    """One frame's estimate (Algorithm 1). ``ok`` False: no usable estimate, drive straight (step 7).

    x, y: evader in C3's frame (the pursuer's reduced space when the camera sits at its origin);
    phi3, tx3, ty3: pose of C3 (Eq. 25); transfer_error: E (rad); degenerate: E > threshold.
    """

    x: float
    y: float
    phi3: float
    tx3: float
    ty3: float
    transfer_error: float
    n_points: int
    ok: bool
    reason: str
    degenerate: bool = False

    @property
    def position(self) -> NDArray[np.float64]:
        """``np.array([x, y])``."""
        return np.array([self.x, self.y])


class TrifocalEstimator:
    """Evader position from the current view's markers, given the two auxiliary views (Algorithm 1).

    ``method="svd"``: the paper's estimator (linear 8-element tensor, n >= 7); ``"constrained"``: the
    Eq. 26 structure with calibrated views (3 DOF, n >= 4). ``refine``: ``iterations`` Gauss-Newton
    steps on the bearing reprojection error after either linear estimate (``joint``: over the points
    too, the ML estimate). With method "svd" a degenerate tensor (E > ``e_threshold``) gives
    ``ok=False``; the constrained estimate stays valid there (the known C1-C2 geometry removes the
    degeneracy) and only reports ``degenerate=True``; ``report_transfer_error=False`` skips computing E for
    it (E is then NaN: a caller that tests the degenerate configuration itself saves ~20 % per frame).
    ``normalize``: the SVD path's Hartley-style normalization of each view's 1D points
    (`estimate_tensor_svd`); the paper prints none, ``False`` is its estimator as printed.
    """

    def __init__(
        self,
        d_e: float,
        d_i: float,
        method: Literal["svd", "constrained"] = "constrained",
        refine: bool = True,
        iterations: int = 3,
        joint: bool = True,
        e_threshold: float = DEFAULT_E_THRESHOLD,
        report_transfer_error: bool = True,
        normalize: bool = True,
    ) -> None:
        _check_distance(d_e, "d_e")
        _check_distance(d_i, "d_i")
        if method not in ("svd", "constrained"):
            raise ValueError(f"method must be 'svd' or 'constrained', got {method!r}")
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
            raise ValueError(f"iterations must be a non-negative int, got {iterations!r}")
        if not (math.isfinite(e_threshold) and e_threshold > 0):
            raise ValueError(f"e_threshold must be positive, got {e_threshold!r}")
        self.d_e, self.d_i = float(d_e), float(d_i)
        self.method, self.refine, self.iterations, self.joint = method, bool(refine), iterations, joint
        self.e_threshold = float(e_threshold)
        self.report_transfer_error = bool(report_transfer_error)
        if not isinstance(normalize, bool):
            raise ValueError(f"normalize must be a bool, got {normalize!r}")
        self.normalize = normalize
        self.min_points = MIN_POINTS_SVD if method == "svd" else MIN_POINTS_CONSTRAINED
        self._n: int | None = None
        # the default per-frame case (Eq. 26 linear estimate, no E): a path with fewer numpy calls
        linear = method == "constrained" and not (self.refine and iterations > 0)
        self._fast = linear and not self.report_transfer_error

    @property
    def initialized(self) -> bool:
        return self._n is not None

    def initialize(self, u1_points: ArrayLike, u2_points: ArrayLike) -> None:
        """Store the auxiliary views C1 (u) and C2 (v) (n, 2); NaN rows mark markers not seen there.

        Pre-computes what does not change: unit rays and weights, the pattern triangulated from
        C1/C2 (for the twin and the refinement's start) and the products u_i v_j of Eq. 24. A failed
        initialization (a ValueError) leaves the estimator uninitialized, whatever it held before.
        """
        self._n = None
        u = _as_points(u1_points, "u1_points", allow_nan=True)
        v = _as_points(u2_points, "u2_points", allow_nan=True)
        if u.shape != v.shape:
            raise ValueError(f"u1_points and u2_points must have the same shape, got {u.shape}, {v.shape}")
        with np.errstate(invalid="ignore"):
            usable = (np.linalg.norm(u, axis=1) > 0) & (np.linalg.norm(v, axis=1) > 0)
        usable &= np.all(np.isfinite(u), axis=1) & np.all(np.isfinite(v), axis=1)
        if usable.sum() < self.min_points:
            raise ValueError(
                f"initialize needs at least {self.min_points} markers seen in both auxiliary views, "
                f"got {int(usable.sum())}"
            )
        self._core = _Core(u[usable], v[usable], self.d_i, self.normalize)
        self._usable = usable
        self._all_usable = bool(usable.all())
        self._n = u.shape[0]

    def _estimate_constrained_linear(self, w: NDArray) -> EstimateResult:
        """``estimate`` for the constrained estimator without refinement or E (the same result)."""
        if not self._all_usable:
            w = w[self._usable]
        with np.errstate(invalid="ignore", over="ignore"):
            g3 = w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1]
            valid = np.isfinite(g3) & (g3 > 0)
        m = int(np.count_nonzero(valid))
        if m < self.min_points:
            return _failed(m, f"{m} markers visible, the {self.method} estimator needs {self.min_points}")
        sel: NDArray | slice = slice(None)
        if m < valid.size:
            sel = valid
            w, g3 = w[valid], g3[valid]
        try:
            with np.errstate(all="ignore"):
                pose = self._core.linear(w / np.sqrt(g3)[:, None], sel, "constrained")[0]
        except (np.linalg.LinAlgError, ValueError) as exc:
            return _failed(m, f"estimation failed: {exc}")
        x, y = pose.evader_position(self.d_e)
        if not all(math.isfinite(a) for a in (x, y, pose.phi3, pose.tx3, pose.ty3)):
            return _failed(m, "non-finite estimate")
        return EstimateResult(x, y, _wrap(pose.phi3), pose.tx3, pose.ty3, math.nan, m, True, "", False)

    def estimate(self, w_points: ArrayLike) -> EstimateResult:
        """Evader position from the current view's 1D points (n, 2), NaN rows for markers not seen.

        Never raises on bad data in the loop: too few points or a failed solve give ``ok=False``.
        """
        if self._n is None:
            raise ValueError("TrifocalEstimator.estimate called before initialize")
        w = np.asarray(w_points, dtype=float)
        if w.shape != (self._n, 2):
            raise ValueError(
                f"w_points must have shape {(self._n, 2)} like the auxiliary views, got {w.shape}"
            )
        if self._fast:
            return self._estimate_constrained_linear(w)
        w = w[self._usable]
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(w[:, 0]) & np.isfinite(w[:, 1]) & (w[:, 0] ** 2 + w[:, 1] ** 2 > 0)
        m = int(np.count_nonzero(valid))
        if m < self.min_points:
            return _failed(m, f"{m} markers visible, the {self.method} estimator needs {self.min_points}")
        sel = slice(None) if m == valid.size else valid
        w = w[sel]
        g3 = np.sum(w * w, axis=1)
        w = w / np.sqrt(g3)[:, None]
        core = self._core
        try:
            with np.errstate(all="ignore"):
                pose, T = core.linear(w, sel, self.method)
                if T is not None:  # Algorithm 1: test the paper's tensor before trusting its pose
                    err = _transfer_error(T, core.dirs12[0, sel], core.dirs12[1, sel], w)
                    if err > self.e_threshold:
                        return _failed(
                            m, f"degenerate tensor: E = {err:.3g} > {self.e_threshold:g}", err, True
                        )
                if self.refine and self.iterations > 0:
                    pose = core.refine(pose, w, g3, sel, self.iterations, self.joint)
                if T is None and self.report_transfer_error:
                    T = tensor_eq26(pose.phi3, pose.tx3, pose.ty3, self.d_i)
                    err = _transfer_error(T, core.dirs12[0, sel], core.dirs12[1, sel], w)
                elif T is None:
                    err = math.nan
        except (np.linalg.LinAlgError, ValueError) as exc:
            return _failed(m, f"estimation failed: {exc}")
        x, y = pose.evader_position(self.d_e)
        if not all(math.isfinite(a) for a in (x, y, pose.phi3, pose.tx3, pose.ty3)):
            return _failed(m, "non-finite estimate", err)
        degenerate = err > self.e_threshold
        reason = (
            f"degenerate tensor (E = {err:.3g}), pose from the known C1-C2 geometry" if degenerate else ""
        )
        return EstimateResult(x, y, _wrap(pose.phi3), pose.tx3, pose.ty3, err, m, True, reason, degenerate)


def _failed(m: int, reason: str, err: float = math.nan, degenerate: bool = False) -> EstimateResult:
    nan = math.nan
    return EstimateResult(nan, nan, nan, nan, nan, err, m, False, reason, degenerate)
