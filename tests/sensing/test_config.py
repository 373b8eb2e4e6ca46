"""The sensing presets and their options (pursuit_env.sensing.config)."""

from __future__ import annotations

import dataclasses

import pytest

from pursuit_env.cameras import ImageNoise
from pursuit_env.sensing import IDEAL, PAPER, REALISTIC, REFERENCE_NOISE, OdometryNoise, Sensing


def test_presets_are_what_their_docs_say() -> None:
    assert Sensing.of("ideal") == IDEAL == Sensing()
    assert IDEAL.noise is None and IDEAL.aux_frames == 400 and not IDEAL.occlusion and IDEAL.odometry.is_null
    assert PAPER.aux_frames == 1 and PAPER.exact_features and not PAPER.occlusion and PAPER.noise is None
    assert REALISTIC.occlusion and REALISTIC.scene and REALISTIC.motion_blur and REALISTIC.latency_frames >= 1
    assert REALISTIC.noise == REFERENCE_NOISE and REALISTIC.distortion[0] != 0 and not REALISTIC.odometry.is_null
    assert 0 < REALISTIC.frame_drop_probability < 0.1


def test_options_can_be_set_one_by_one() -> None:
    s = Sensing.preset("realistic", latency_frames=2, noise=None)
    assert s.latency_frames == 2 and s.noise is None and s.occlusion
    assert dataclasses.replace(IDEAL, aux_frames=1).aux_frames == 1
    with pytest.raises(ValueError, match=r"unknown Sensing options \['latency'\]"):
        Sensing.preset("ideal", latency=1)


@pytest.mark.parametrize(
    "options, culprit",
    [
        ({"aux_frames": 0}, "aux_frames"),
        ({"targets": 1.5}, "targets"),
        ({"latency_frames": -1}, "latency_frames"),
        ({"frame_drop_probability": 1.0}, "frame_drop_probability"),
        ({"frame_drop_probability": -0.1}, "frame_drop_probability"),
        ({"distortion": (2.0, 0.0)}, "distortion"),
        ({"distortion": (float("nan"), 0.0)}, "distortion"),
        ({"distortion": "barrel"}, "distortion"),
        ({"occlusion": "yes"}, "occlusion"),
        ({"noise": 0.5}, "noise"),
        ({"odometry": 0.1}, "odometry"),
    ],
)
def test_bad_options_name_the_culprit(options: dict, culprit: str) -> None:
    with pytest.raises(ValueError, match=culprit):
        dataclasses.replace(IDEAL, **options)


def test_bad_presets_and_odometry() -> None:
    with pytest.raises(ValueError, match="one of"):
        Sensing.of("foggy")
    with pytest.raises(ValueError, match="one of"):
        Sensing.of(3)
    with pytest.raises(ValueError, match="encoder_std"):
        OdometryNoise(encoder_std=-0.1)
    with pytest.raises(ValueError, match="slip"):
        OdometryNoise(slip=0.9)
    assert Sensing.preset("paper", noise=ImageNoise(0.1)).noise == ImageNoise(0.1)
