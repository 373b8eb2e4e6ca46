"""What a visual pursuer receives each step from the world, and at reset for Algorithm 1's initialization."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from pursuit_env.cameras import Camera, MarkerPattern


class VisualObservation(NamedTuple):
    """One step's sensing of an image pursuer (``observation_kind == "image"``).

    Attributes:
        image: the camera frame (uint8 (H, W, 3) BGR), captured ``latency`` steps ago; None when the frame was
            dropped.
        odometry: the wheel encoders' reading (u1, u2) over the last step (m/s), None at the first step. With
            exact odometry it equals the command the pursuer gave.
        features: with the "paper" sensing, the exact pixel projections (N, 2) of the markers in the delivered
            frame (NaN for markers out of view), the paper's point features; None otherwise.
        frame_time: the game time at which ``image`` was captured (s).
    """

    image: np.ndarray | None
    odometry: tuple[float, float] | None
    features: np.ndarray | None
    frame_time: float


@dataclass
class InitializationViews:
    """Algorithm 1's initialization views, taken with the world's camera before the game.

    The evader stands at the world origin with its body heading pi/2 (facing +y); the pursuer chooses where to
    stand (``pose``, e.g. `policies.visual.aux_camera_pose`) and takes up to ``frames_per_view`` frames there,
    each rendered with the world's sensing (noise, occlusion, scene, distortion). ``camera`` is the camera's
    model as its calibration gives it (the intrinsics a real robot is given); a pursuer may ignore it and
    self-calibrate from the views instead.
    """

    camera: Camera
    pattern: MarkerPattern
    frames_per_view: int
    render: Callable[[np.ndarray], np.ndarray]
    features: Callable[[np.ndarray], np.ndarray] | None = None
    _taken: dict[tuple[float, float, float], int] = field(default_factory=dict, repr=False)

    def frame(self, pose: np.ndarray) -> np.ndarray:
        """One frame from the pursuer pose ``pose`` (x, y, theta); at most ``frames_per_view`` per pose."""
        key = tuple(round(float(v), 12) for v in pose)
        if len(key) != 3 or not all(math.isfinite(v) for v in key):
            raise ValueError(f"an initialization view's pose must be a finite (x, y, theta), got {pose!r}")
        n = self._taken.get(key, 0)
        if n >= self.frames_per_view:
            raise ValueError(
                f"this world's sensing allows {self.frames_per_view} frame(s) per initialization view; "
                f"the view at {key} has had them"
            )
        self._taken[key] = n + 1
        return self.render(np.asarray(pose, dtype=float))


__all__ = ["InitializationViews", "VisualObservation"]
