"""The camera's frame stream to the pursuer: a latency of k frames and dropped frames."""

from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

import numpy as np

Frame = TypeVar("Frame")


class FrameStream(Generic[Frame]):
    """Delivers, each step, the frame captured ``latency`` steps earlier, or nothing when it is dropped.

    At the start of an episode the first frame stands in for the ``latency`` frames before it, and it is always
    delivered (the observation at reset is an image). A dropped frame is decided when it is delivered, one
    uniform draw per step (only when ``drop_probability`` > 0; drawn at the first step too, which it cannot drop).
    """

    def __init__(self, latency: int, drop_probability: float, rng: np.random.Generator | None) -> None:
        if drop_probability > 0 and rng is None:
            raise ValueError("FrameStream needs an rng to drop frames")
        self.latency = int(latency)
        self.drop_probability = float(drop_probability)
        self.rng = rng
        self._frames: deque[Frame] = deque(maxlen=self.latency + 1)

    def push(self, frame: Frame) -> Frame | None:
        """Capture ``frame`` and return the one the pursuer receives now (None if dropped)."""
        first = not self._frames
        if first:
            self._frames.extend([frame] * (self.latency + 1))
        else:
            self._frames.append(frame)
        delivered = self._frames[0]
        if self.drop_probability > 0 and self.rng.random() < self.drop_probability and not first:
            return None
        return delivered


__all__ = ["FrameStream"]
