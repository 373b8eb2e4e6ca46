"""Pursuer cameras, the evader's marker pattern and synthetic images of it (Sec. 4, Fig. 3)."""

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import (
    DEFAULT_HALF_FOV,
    NARROW_HALF_FOV,
    Camera,
    CameraObservation,
    OmnidirectionalCamera,
    PinholeCamera,
    observe,
    world_to_heading_frame,
)
from pursuit_env.cameras.render import ImageNoise, render_markers

__all__ = [
    "DEFAULT_HALF_FOV",
    "NARROW_HALF_FOV",
    "Camera",
    "CameraObservation",
    "ImageNoise",
    "MarkerPattern",
    "OmnidirectionalCamera",
    "PinholeCamera",
    "observe",
    "render_markers",
    "world_to_heading_frame",
]
