"""Pursuer cameras, the evader's marker pattern and synthetic images of it (Sec. 4, Fig. 3)."""

from pursuit_env.cameras.body import (
    BodySurface,
    ConvexPrism,
    camera_center_world,
    visibility_statistics,
    visible_points,
)
from pursuit_env.cameras.markers import MAX_TARGETS, RECOMMENDED_TARGETS, MarkerPattern
from pursuit_env.cameras.models import (
    CAMERA_PRESETS,
    DEFAULT_HALF_FOV,
    NARROW_HALF_FOV,
    REALISTIC_DISTORTION,
    Camera,
    CameraObservation,
    OmnidirectionalCamera,
    PinholeCamera,
    make_camera,
    observe,
    world_to_heading_frame,
)
from pursuit_env.cameras.render import ImageNoise, MarkerSensor, render_markers
from pursuit_env.cameras.scene import SceneConfig, SceneRenderer, realistic_camera

__all__ = [
    "CAMERA_PRESETS",
    "MAX_TARGETS",
    "BodySurface",
    "ConvexPrism",
    "DEFAULT_HALF_FOV",
    "NARROW_HALF_FOV",
    "REALISTIC_DISTORTION",
    "Camera",
    "CameraObservation",
    "ImageNoise",
    "MarkerPattern",
    "MarkerSensor",
    "OmnidirectionalCamera",
    "RECOMMENDED_TARGETS",
    "PinholeCamera",
    "SceneConfig",
    "SceneRenderer",
    "camera_center_world",
    "make_camera",
    "observe",
    "realistic_camera",
    "render_markers",
    "visibility_statistics",
    "visible_points",
    "world_to_heading_frame",
]
