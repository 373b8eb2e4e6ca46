"""The mirror symmetries of the pursuer's law, as a fold of the reduced state and an unfold of the wheel speeds.

The optimal law (Theorem 1, `pursuit_env.game.law.feedback_wheel_speeds`) is odd under the front/back mirror,
u(x, -y) = -u(x, y), and swaps the wheels under the left/right mirror, u(-x, y) = (u2, u1) of u(x, y). A policy
with ``symmetry``:

* ``"none"``: sees (x, y) and acts as it says;
* ``"front-back"``: sees (x, |y|); its wheel speeds are negated where y < 0;
* ``"mirror"``: sees (|x|, |y|); its wheel speeds are negated where y < 0 and swapped where x < 0.

On the mirror lines (x = 0 or y = 0) the state counts as on the positive side. The trainer
(`pursuit_env.experiments.training`) and `policies.learned.LearnedPursuer` use these same functions, so a model
plays exactly as it was trained.
"""

from __future__ import annotations

import numpy as np

SYMMETRIES = ("none", "front-back", "mirror")
"""The symmetry options of a learned pursuer (TrainConfig.symmetry, the model metadata's ``"symmetry"``)."""


def check_symmetry(symmetry: object, where: str = "symmetry") -> str:
    """Return ``symmetry`` if it is one of `SYMMETRIES`; raise ValueError otherwise."""
    if not isinstance(symmetry, str) or symmetry not in SYMMETRIES:
        raise ValueError(f"{where} must be one of {SYMMETRIES}, got {symmetry!r}")
    return symmetry


def fold_state(q: np.ndarray, symmetry: str = "mirror") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fold reduced states (..., 2) under ``symmetry``: (folded states, sx, sy), the signs (+1 / -1) of the
    mirrors applied (sx = -1 where x < 0 was mirrored, sy = -1 where y < 0 was). The dtype is kept."""
    check_symmetry(symmetry)
    q = np.asarray(q)
    if q.shape[-1:] != (2,):
        raise ValueError(f"fold_state: reduced states must have shape (..., 2), got {q.shape}")
    ones = np.ones(q.shape[:-1])
    if symmetry == "none":
        return q.copy(), ones, ones.copy()
    sy = np.where(q[..., 1] < 0, -1.0, 1.0)
    sx = np.where(q[..., 0] < 0, -1.0, 1.0) if symmetry == "mirror" else ones
    folded = q.copy()
    folded[..., 1] = np.abs(q[..., 1])
    if symmetry == "mirror":
        folded[..., 0] = np.abs(q[..., 0])
    return folded, sx, sy


def unfold_wheels(u: np.ndarray, sx: np.ndarray, sy: np.ndarray) -> np.ndarray:
    """The wheel speeds (..., 2) for the unfolded states, from those ``u`` for the folded ones and the signs of
    `fold_state`: negated where sy < 0, swapped where sx < 0 (the two commute)."""
    u = np.asarray(u, dtype=float)
    sx, sy = np.asarray(sx), np.asarray(sy)
    out = u * sy[..., None]
    return np.where((sx < 0)[..., None], out[..., ::-1], out)


__all__ = ["SYMMETRIES", "check_symmetry", "fold_state", "unfold_wheels"]
