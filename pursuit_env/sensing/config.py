"""What the pursuer senses and how well: the sensing presets of the world (Sec. 4-5).

A `Sensing` is a frozen dataclass whose options can also be set one by one (``dataclasses.replace`` or
`Sensing.preset("realistic", latency_frames=2)`). Three presets:

* ``"ideal"``: the world before sensing had options: markers drawn on black, every marker visible, colour
  identification perfect, the auxiliary views I1 and I2 averaged over 400 frames, odometry exact, the evader's
  body turning with its mode; no image noise unless asked for (`noise`).
* ``"paper"``: Algorithm 1 as printed: one frame per auxiliary view, exact identification, no occlusion, and
  the paper's noise model, which is none: the paper mentions no image noise and its simulations match exact
  projections of the points (issue 15's measurements), so the pursuer is handed the exact projections of the
  markers as point features (`exact_features`) next to the rendered image.
* ``"realistic"``: self-occlusion of the markers by the evader's body, a textured floor and background with
  distractor blobs in the marker colours, illumination and exposure changes, the conventional camera's radial
  distortion (its calibration model known to the pursuer), motion blur from the pursuer's rotation, a latency
  of one frame, dropped frames, 0.5 px of centroid noise, and odometry with noise and wheel slip, so that the
  pursuer's dead reckoning drifts from the truth.

Every random draw comes from the env's one Generator (children spawned at each reset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from pursuit_env.cameras import REALISTIC_DISTORTION, ImageNoise
from pursuit_env.params import real_number

SENSING_PRESETS = ("ideal", "paper", "realistic")

REFERENCE_NOISE = ImageNoise(pixel_std=0.5)
"""The project's reference image noise, 0.5 px on every marker centre: what the visual pursuers are benchmarked
under in the ideal world (the league, the reproduction, the studies pass it as ``noise=``)."""


def _check_fraction(value: Any, name: str, upper: float = 1.0) -> float:
    v = real_number(value, name, ValueError)
    if not (math.isfinite(v) and 0.0 <= v <= upper):
        raise ValueError(f"{name} must lie in [0, {upper:g}], got {value!r}")
    return v


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel odometry errors of the pursuer.

    Attributes:
        encoder_std: relative std of each wheel's encoder reading per step (the reading is the commanded wheel
            speed times 1 + N(0, encoder_std)).
        slip: largest relative wheel slip per step: each wheel's true speed is its command times 1 - U(0, slip),
            so the robot moves less than it believes (the encoders count the wheel's turning, not the ground's).
    """

    encoder_std: float = 0.0
    slip: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "encoder_std", _check_fraction(self.encoder_std, "OdometryNoise.encoder_std"))
        object.__setattr__(self, "slip", _check_fraction(self.slip, "OdometryNoise.slip", 0.5))

    @property
    def is_null(self) -> bool:
        return self.encoder_std == 0.0 and self.slip == 0.0


@dataclass(frozen=True)
class Sensing:
    """The world's sensing options (see the module docstring for the presets).

    Attributes:
        name: the preset it came from ("custom" once options are changed by hand is not tracked: the name is
            informative only).
        noise: image imperfections of every frame (`ImageNoise`: centroid noise, blur, dropped markers).
        aux_frames: frames the pursuer may take per auxiliary view (Algorithm 1's I1, I2 and the calibration
            views); it averages what it takes.
        exact_features: hand the pursuer the pixel projections of the visible markers as well (the paper's
            point features), next to the image: exact, or with ``noise``'s ``pixel_std`` added (a noise sweep
            of the paper's pipeline on its own terms).
        occlusion: markers hidden by the evader's own body are not drawn (`pursuit_env.cameras.body`).
        targets: copies of the marker target placed symmetrically around the body (Sec. 5's remedy), within
            the paper's target's width (`MarkerPattern.ring`); 1 = the paper's single target. The number of
            copies measured best is 4 (`MarkerPattern.recommended_ring`, docs/occlusion.md: the most views with >= 7
            markers of one target among the layouts that always show >= 4); the realistic preset keeps the
            paper's single target, occluded by its own body, since today's visual pursuer estimates from one
            target (a pursuer that uses several is the next issue's).
        scene: draw a textured floor and background with distractors, under changing illumination
            (`pursuit_env.cameras.scene`), instead of markers on black.
        distortion: the conventional camera's radial distortion (k1, k2); its model is known to the pursuer.
        motion_blur: markers smeared along the image motion of the pursuer's rotation during the exposure.
        latency_frames: the pursuer acts on the frame captured this many steps ago.
        frame_drop_probability: probability that a frame does not arrive (the pursuer gets none that step).
        odometry: the pursuer's wheel-odometry errors.
    """

    name: str = "ideal"
    noise: ImageNoise | None = None
    aux_frames: int = 400
    exact_features: bool = False
    occlusion: bool = False
    targets: int = 1
    scene: bool = False
    distortion: tuple[float, float] = (0.0, 0.0)
    motion_blur: bool = False
    latency_frames: int = 0
    frame_drop_probability: float = 0.0
    odometry: OdometryNoise = field(default_factory=OdometryNoise)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ValueError(f"Sensing.name must be a string, got {self.name!r}")
        if self.noise is not None and not isinstance(self.noise, ImageNoise):
            raise ValueError(f"Sensing.noise must be an ImageNoise or None, got {self.noise!r}")
        for name in ("aux_frames", "targets"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"Sensing.{name} must be a positive integer, got {v!r}")
        if isinstance(self.latency_frames, bool) or not isinstance(self.latency_frames, int) or self.latency_frames < 0:
            raise ValueError(f"Sensing.latency_frames must be a non-negative integer, got {self.latency_frames!r}")
        for name in ("exact_features", "occlusion", "scene", "motion_blur"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"Sensing.{name} must be True or False, got {getattr(self, name)!r}")
        p = _check_fraction(self.frame_drop_probability, "Sensing.frame_drop_probability")
        if p >= 1.0:
            raise ValueError(f"Sensing.frame_drop_probability must be below 1, got {p!r}")
        object.__setattr__(self, "frame_drop_probability", p)
        try:
            k1, k2 = (real_number(k, "Sensing.distortion", ValueError) for k in self.distortion)
        except TypeError as err:
            raise ValueError(f"Sensing.distortion must be a pair (k1, k2), got {self.distortion!r}") from err
        if not (math.isfinite(k1) and math.isfinite(k2) and abs(k1) < 1 and abs(k2) < 1):
            raise ValueError(f"Sensing.distortion must be finite with |k1|, |k2| < 1, got {self.distortion!r}")
        object.__setattr__(self, "distortion", (k1, k2))
        if not isinstance(self.odometry, OdometryNoise):
            raise ValueError(f"Sensing.odometry must be an OdometryNoise, got {self.odometry!r}")

    @classmethod
    def preset(cls, name: str, **options: Any) -> Sensing:
        """A preset by name, with any option changed (``Sensing.preset("realistic", latency_frames=2)``)."""
        if name not in _PRESETS:
            raise ValueError(f"sensing must be one of {SENSING_PRESETS} or a Sensing, got {name!r}")
        unknown = set(options) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(
                f"unknown Sensing options {sorted(unknown)}; the options are {[f.name for f in fields(cls)]}"
            )
        return replace(_PRESETS[name], **options)

    @classmethod
    def of(cls, sensing: Any) -> Sensing:
        """The envs' ``sensing`` argument: a preset name or a `Sensing`."""
        if isinstance(sensing, Sensing):
            return sensing
        if isinstance(sensing, str):
            return cls.preset(sensing)
        raise ValueError(f"sensing must be one of {SENSING_PRESETS} or a Sensing, got {sensing!r}")


IDEAL = Sensing("ideal")
PAPER = Sensing("paper", aux_frames=1, exact_features=True)
REALISTIC = Sensing(
    "realistic",
    noise=REFERENCE_NOISE,
    aux_frames=30,
    occlusion=True,
    targets=1,
    scene=True,
    distortion=REALISTIC_DISTORTION,
    motion_blur=True,
    latency_frames=1,
    frame_drop_probability=0.03,
    odometry=OdometryNoise(encoder_std=0.01, slip=0.03),
)
_PRESETS = {"ideal": IDEAL, "paper": PAPER, "realistic": REALISTIC}

__all__ = ["IDEAL", "PAPER", "REALISTIC", "REFERENCE_NOISE", "SENSING_PRESETS", "OdometryNoise", "Sensing"]
