"""The world's sensing: presets, the camera pipeline, the frame stream and odometry (Secs. 4-5).

`config` (the `Sensing` presets "ideal", "paper", "realistic"), `perception` (the world's camera: frames,
occlusion, point features, Algorithm 1's initialization views), `stream` (latency and dropped frames), `odometry`
(wheel slip and encoder noise), `observation` (what a visual pursuer receives).
"""

from pursuit_env.sensing.config import (
    IDEAL,
    PAPER,
    REALISTIC,
    REFERENCE_NOISE,
    SENSING_PRESETS,
    OdometryNoise,
    Sensing,
)
from pursuit_env.sensing.observation import InitializationViews, VisualObservation
from pursuit_env.sensing.odometry import Odometry
from pursuit_env.sensing.perception import Perception, world_camera
from pursuit_env.sensing.stream import FrameStream

__all__ = [
    "IDEAL",
    "PAPER",
    "REALISTIC",
    "REFERENCE_NOISE",
    "SENSING_PRESETS",
    "FrameStream",
    "InitializationViews",
    "Odometry",
    "OdometryNoise",
    "Perception",
    "Sensing",
    "VisualObservation",
    "world_camera",
]
