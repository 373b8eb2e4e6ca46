"""Options of the realistic renderer (`scene.SceneRenderer`, the sensing preset "realistic", docs/realistic.md).

`SceneConfig` holds and validates the renderer's options, by effect group (`EFFECTS`: background, distractors,
illumination, motion blur); its defaults switch every effect off and `SceneConfig.realistic` gives the preset's
values. `realistic_camera` gives the preset's camera: the conventional camera with the radial distortion
`REALISTIC_DISTORTION` (`PinholeCamera.k1`, `k2`), the omnidirectional camera as it is.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

import numpy as np

from pursuit_env.cameras.models import REALISTIC_DISTORTION, Camera, PinholeCamera, make_camera

EFFECTS = ("background", "distractors", "illumination", "motion_blur")
"""Groups of `SceneConfig` options, each switched on with its realistic values by `SceneConfig.realistic`."""


def _real(owner: str, name: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{owner}.{name} must be a finite real number, got {value!r}")
    return float(value)


def _in_range(name: str, value: object, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> None:
    v = _real("SceneConfig", name, value)
    if (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi):
        lb, hb = "(" if lo_open else "[", ")" if hi_open else "]"
        raise ValueError(f"SceneConfig.{name} must lie in {lb}{lo:g}, {hi:g}{hb}, got {value!r}")


def _pair(name: str, value: object, lo: float, *, lo_open: bool) -> None:
    if not isinstance(value, tuple) or len(value) != 2:
        raise ValueError(f"SceneConfig.{name} must be a (low, high) tuple, got {value!r}")
    a, b = (_real("SceneConfig", name, v) for v in value)
    if (a <= lo if lo_open else a < lo) or a > b:
        bound = f"> {lo:g}" if lo_open else f">= {lo:g}"
        raise ValueError(f"SceneConfig.{name} must satisfy {bound} low <= high, got {value!r}")


def _count(name: str, value: object, lo: int) -> None:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < lo:
        raise ValueError(f"SceneConfig.{name} must be an integer >= {lo}, got {value!r}")


@dataclass(frozen=True)
class SceneConfig:
    """Options of the realistic renderer; the defaults switch every effect off (`render_markers`' image).

    Background (effect "background"):
        floor_brightness, wall_brightness: mean brightness (fraction of 255) of the floor and of the wall.
        texture_contrast: std of the texture's relative brightness variation near the camera; each octave
            fades where its cells shrink to a pixel (no aliasing toward the horizon); the brightness factor
            is clipped to [0, 2].
        texture_scale: cell size (m) of the coarse noise octave (two finer ones are 4x and 16x finer).
        background_saturation: the floor's and the wall's tints have HSV saturation drawn in [0, this];
            at most 0.35, so that no background pixel reaches the detector's min_saturation 128/255.
        wall_distance: radius (m) of the wall around the camera.
    Distractors (effect "distractors"):
        n_distractors: blobs per `distractor_cell` x `distractor_cell` square of floor (the layout repeats:
            each blob is drawn at its copy nearest to the pursuer).
        distractor_cell: side (m) of the square.
        distractor_height: (low, high) height range (m) of the blobs' centres.
        distractor_size: (low, high) range of the blobs' physical radii, in units of the marker radius; their
            image radii are clipped to [MIN_RADIUS_PX, MAX_RADIUS_PX] like the markers'.
    Illumination (effect "illumination"):
        gain_range: (low, high) range of the per-episode gain (uniform).
        exposure_jitter: the per-frame exposure factor is one of `exposure_levels` values evenly spaced in
            [1 - jitter, 1 + jitter], drawn uniformly each frame.
        exposure_levels: number of exposure values (odd numbers include 1.0); >= 2 when jitter > 0.
        vignetting: relative darkening at the image corner (conventional) or the mirror's rim (omni),
            growing with the squared distance from the principal point.
        shading: amplitude of a smooth illumination field over the floor (factor 1 +- shading, wavelengths
            4-10 m): the markers take it at the evader's position, distractors at their places in the
            layout's base cell, the background at the points it shows from the start pose.
    Motion blur (effect "motion_blur"):
        exposure_time: exposure (s) over which the pursuer's rotation at rate omega smears each blob,
            centred on the frame's pose; 0 disables blur.
    """

    floor_brightness: float = 0.0
    wall_brightness: float = 0.0
    texture_contrast: float = 0.0
    texture_scale: float = 0.25
    background_saturation: float = 0.0
    wall_distance: float = 8.0
    n_distractors: int = 0
    distractor_cell: float = 16.0
    distractor_height: tuple[float, float] = (0.0, 1.2)
    distractor_size: tuple[float, float] = (0.5, 2.0)
    gain_range: tuple[float, float] = (1.0, 1.0)
    exposure_jitter: float = 0.0
    exposure_levels: int = 9
    vignetting: float = 0.0
    shading: float = 0.0
    exposure_time: float = 0.0

    def __post_init__(self) -> None:
        _in_range("floor_brightness", self.floor_brightness, 0.0, 1.0)
        _in_range("wall_brightness", self.wall_brightness, 0.0, 1.0)
        _in_range("texture_contrast", self.texture_contrast, 0.0, 1.0)
        _in_range("texture_scale", self.texture_scale, 0.0, math.inf, lo_open=True, hi_open=True)
        _in_range("background_saturation", self.background_saturation, 0.0, 0.35)
        _in_range("wall_distance", self.wall_distance, 0.0, math.inf, lo_open=True, hi_open=True)
        _count("n_distractors", self.n_distractors, 0)
        _in_range("distractor_cell", self.distractor_cell, 0.0, math.inf, lo_open=True, hi_open=True)
        _pair("distractor_height", self.distractor_height, 0.0, lo_open=False)
        _pair("distractor_size", self.distractor_size, 0.0, lo_open=True)
        _pair("gain_range", self.gain_range, 0.0, lo_open=True)
        _in_range("exposure_jitter", self.exposure_jitter, 0.0, 1.0, hi_open=True)
        _count("exposure_levels", self.exposure_levels, 1)
        if self.exposure_jitter > 0 and self.exposure_levels < 2:
            raise ValueError(
                f"SceneConfig.exposure_levels must be >= 2 when exposure_jitter > 0, got {self.exposure_levels!r}"
            )
        _in_range("vignetting", self.vignetting, 0.0, 1.0, hi_open=True)
        _in_range("shading", self.shading, 0.0, 1.0, hi_open=True)
        _in_range("exposure_time", self.exposure_time, 0.0, 1.0)

    @classmethod
    def realistic(cls, effects: tuple[str, ...] | list[str] = EFFECTS, **overrides: object) -> SceneConfig:
        """The "realistic" preset: the named effect groups (`EFFECTS`, all by default) at the values below,
        the others off, then `overrides` (any option by name).

        background: floor 0.35, wall 0.55, texture contrast 0.35 at 0.25 m, saturation <= 0.15, wall 8 m.
        distractors: 16 per 16 m x 16 m, centres 0-1.2 m high, 0.5-2 marker radii.
        illumination: gain 0.6-1.2 per episode, exposure 1 +- 0.15 in 9 levels per frame, vignetting 0.3,
            shading 0.25.
        motion_blur: 20 ms exposure; at the pursuer's top rate Vp/b = 1 rad/s the streaks are 3.0 px long at
            the conventional image's centre, 15.3 px at its edge (with the preset's distortion), 1.1-4.8 px
            in the omnidirectional image (45 deg elevation to the rim).
        """
        if isinstance(effects, str):
            effects = (effects,)
        unknown = [e for e in effects if e not in EFFECTS]
        if unknown:
            raise ValueError(f"SceneConfig.realistic effects must be among {EFFECTS}, got {unknown!r}")
        values: dict[str, object] = {}
        if "background" in effects:
            values.update(
                floor_brightness=0.35,
                wall_brightness=0.55,
                texture_contrast=0.35,
                texture_scale=0.25,
                background_saturation=0.15,
                wall_distance=8.0,
            )
        if "distractors" in effects:
            values.update(
                n_distractors=16, distractor_cell=16.0, distractor_height=(0.0, 1.2), distractor_size=(0.5, 2.0)
            )
        if "illumination" in effects:
            values.update(gain_range=(0.6, 1.2), exposure_jitter=0.15, exposure_levels=9, vignetting=0.3, shading=0.25)
        if "motion_blur" in effects:
            values.update(exposure_time=0.02)
        names = {f.name for f in fields(cls)}
        bad = [k for k in overrides if k not in names]
        if bad:
            raise ValueError(f"SceneConfig has no option {bad[0]!r}")
        values.update(overrides)
        return cls(**values)  # type: ignore[arg-type]

    @property
    def has_background(self) -> bool:
        return self.floor_brightness > 0 or self.wall_brightness > 0

    @property
    def exposure_factors(self) -> np.ndarray:
        """The per-frame exposure values (exposure_levels,), evenly spaced in [1 - jitter, 1 + jitter]."""
        if self.exposure_jitter == 0:
            return np.ones(1)
        return 1.0 + self.exposure_jitter * np.linspace(-1.0, 1.0, self.exposure_levels)


def realistic_camera(camera: str | Camera) -> Camera:
    """The camera of the "realistic" preset: a conventional camera (preset name or `PinholeCamera`) without
    distortion gets `REALISTIC_DISTORTION`; other cameras (the omnidirectional one) are returned as they are."""
    cam = make_camera(camera)
    if isinstance(cam, PinholeCamera) and not cam.is_distorted:
        return replace(cam, k1=REALISTIC_DISTORTION[0], k2=REALISTIC_DISTORTION[1])
    return cam


__all__ = ["EFFECTS", "SceneConfig", "realistic_camera"]
