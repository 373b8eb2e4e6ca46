"""Transfer error E of a tensor (Eq. 24; Guerrero et al. 2008) and Algorithm 1's degeneracy test (step 7).

The transfer error E (Guerrero et al. 2008) flags the degenerate tensor of Algorithm 1 (C3 at the
centre of C1 or C2). ERRATA: E detects a degenerate tensor, not a wrong pose (an exact 7-point fit has
E = 0 whatever its error). Measured: with pixel noise the fitted tensor is not numerically degenerate
even when C3 coincides with C2, and E stays at its noise level (~0.01 rad), so the test only fires for
(nearly) noise-free coincidence; the constrained estimator has no such degeneracy at all.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pursuit_env.vision.trifocal.geometry import _as_points

DEFAULT_E_THRESHOLD = 0.15
"""Transfer error (rad) above which the tensor is declared degenerate (Algorithm 1, step 7).

Exact coincidence gives E ~ 0.52 (one view's transfer undefined); pixel noise of 1 px (omni, 200 px
radius) gives a median of 0.02 and a maximum of ~0.12 over random poses."""


# --------------------------------------------------------------------------------------------------
# Transfer error (Guerrero et al. 2008) and the degenerate case (Algorithm 1)
# --------------------------------------------------------------------------------------------------


def transfer(T: ArrayLike, a: ArrayLike, b: ArrayLike, target: int) -> NDArray[np.float64]:
    """Points of view ``target`` (0, 1, 2 for C1, C2, C3) transferred from the other two views' a, b.

    Contracting Eq. 24 with the two known points leaves a linear form l on the target view; the
    transferred point is its null vector ``(l2, -l1)`` (a projective point: sign arbitrary). Rows where
    l vanishes (the transfer is undefined: degenerate tensor) are NaN.
    """
    T = np.asarray(T, dtype=float)
    a = _as_points(a, "a")
    b = _as_points(b, "b")
    spec = {0: "ijk,nj,nk->ni", 1: "ijk,ni,nk->nj", 2: "ijk,ni,nj->nk"}
    if target not in spec:
        raise ValueError(f"target must be 0, 1 or 2 (view C1, C2, C3), got {target!r}")
    l = np.einsum(spec[target], T, a, b)
    tiny = 1e-9 * np.linalg.norm(T) * np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    out = np.stack([l[:, 1], -l[:, 0]], axis=-1)
    out[np.linalg.norm(l, axis=1) <= tiny] = np.nan
    return out


def transfer_error(T: ArrayLike, u: ArrayLike, v: ArrayLike, w: ArrayLike) -> float:
    """E: mean angle (rad, modulo pi) between each view's observed points and those transferred from
    the other two views through T (Guerrero et al. 2008). An undefined transfer counts pi/2."""
    u, v, w = (_as_points(p, name) for p, name in ((u, "u"), (v, "v"), (w, "w")))
    T = np.asarray(T, dtype=float)
    if T.shape != (2, 2, 2):
        raise ValueError(f"T must be a (2, 2, 2) tensor, got shape {T.shape}")
    if not (u.shape == v.shape == w.shape):
        raise ValueError(f"u, v, w must have the same shape, got {u.shape}, {v.shape}, {w.shape}")
    return _transfer_error(T, u, v, w)


def _transfer_error(T: NDArray, u: NDArray, v: NDArray, w: NDArray) -> float:
    (t111, t112), (t121, t122) = T[0].tolist()
    (t211, t212), (t221, t222) = T[1].tolist()
    u1, u2, v1, v2, w1, w2 = u[:, 0], u[:, 1], v[:, 0], v[:, 1], w[:, 0], w[:, 1]
    # linear forms l on each target view (sum over the other two indices); transferred point (l2, -l1)
    a1 = (t111 * v1 + t121 * v2) * w1 + (t112 * v1 + t122 * v2) * w2
    a2 = (t211 * v1 + t221 * v2) * w1 + (t212 * v1 + t222 * v2) * w2
    b1 = (t111 * u1 + t211 * u2) * w1 + (t112 * u1 + t212 * u2) * w2
    b2 = (t121 * u1 + t221 * u2) * w1 + (t122 * u1 + t222 * u2) * w2
    c1 = (t111 * u1 + t211 * u2) * v1 + (t121 * u1 + t221 * u2) * v2
    c2 = (t112 * u1 + t212 * u2) * v1 + (t122 * u1 + t222 * u2) * v2
    L1 = np.stack([a1, b1, c1])
    L2 = np.stack([a2, b2, c2])
    O = np.stack([u, v, w])
    # angle between o and the null vector of l, folded to [0, pi/2]: atan(|o . l| / |o x l|)
    ang = np.arctan2(np.abs(O[..., 0] * L1 + O[..., 1] * L2), np.abs(O[..., 0] * L2 - O[..., 1] * L1))
    scale = float(np.linalg.norm(T)) * np.prod(np.hypot(O[..., 0], O[..., 1]), axis=0)
    ang[np.hypot(L1, L2) <= 1e-9 * scale] = math.pi / 2  # undefined transfer
    return float(np.mean(ang))


def is_degenerate(
    T: ArrayLike, u: ArrayLike, v: ArrayLike, w: ArrayLike, threshold: float = DEFAULT_E_THRESHOLD
) -> bool:
    """Algorithm 1's test ``E > threshold``: C3 at the centre of an auxiliary view (drive straight)."""
    return transfer_error(T, u, v, w) > threshold
