"""Rendering shared by the parallel and the single-agent envs: the world view as an rgb_array or a window."""

from __future__ import annotations

import contextlib
import os
import warnings

import numpy as np

from pursuit_env.envs.world import EpisodeEndedError, PursuitWorld

RENDER_MODES = ("human", "rgb_array")


class HumanWindow:
    """cv2.imshow where a display and a GUI-enabled OpenCV exist; otherwise one clear warning, then nothing."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.available: bool | None = None

    def show(self, frame_rgb: np.ndarray) -> None:
        import cv2

        if self.available is None:
            has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or os.name == "nt"
            self.available = has_display
            if has_display:
                try:
                    cv2.namedWindow(self.title, cv2.WINDOW_AUTOSIZE)
                except cv2.error:
                    self.available = False
            if not self.available:
                warnings.warn(
                    "render_mode='human' needs a display and a GUI build of OpenCV (opencv-python, not "
                    "-headless); none found, so frames are not shown. Use render_mode='rgb_array' to get them.",
                    stacklevel=3,
                )
        if self.available:
            cv2.imshow(self.title, frame_rgb[:, :, ::-1])
            cv2.waitKey(1)

    def close(self) -> None:
        if self.available:
            import cv2

            with contextlib.suppress(cv2.error):
                cv2.destroyWindow(self.title)
        self.available = None


def check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be None or one of {RENDER_MODES}, got {render_mode!r}")


class WorldRendering:
    """``render()`` and ``close()`` shared by the parallel and the single-agent envs (they hold ``game``,
    ``render_mode``, ``render_partition`` and ``_window``)."""

    world: PursuitWorld
    render_mode: str | None
    render_partition: bool
    _window: HumanWindow | None

    def _warn(self, message: str) -> None:
        warnings.warn(message, stacklevel=3)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            self._warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if not self.world.started:
            raise EpisodeEndedError("render() called before reset()")
        frame = self.world.render_frame(self.render_partition)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            self._window = HumanWindow("pursuit-env")
        self._window.show(frame)
        return None

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None
