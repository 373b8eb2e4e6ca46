"""The world's camera pipeline: which scene effects each option switches on, motion blur without a scene,
occlusion in the frames and in the point features, the lens distortion of the world's camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.cameras import MarkerPattern, make_camera, render_markers
from pursuit_env.sensing import IDEAL, REALISTIC, Sensing
from pursuit_env.sensing.perception import Perception, scene_effects, world_camera

POSE = np.array([0.0, 0.0, math.pi / 2])
EVADER = np.array([0.4, 2.5])


def test_options_map_to_the_scene_renderers_effects() -> None:
    assert scene_effects(IDEAL) == ()
    assert scene_effects(Sensing.preset("ideal", motion_blur=True)) == ("motion_blur",)
    assert scene_effects(REALISTIC) == ("background", "distractors", "illumination", "motion_blur")


def test_motion_blur_alone_smears_markers_on_black_only_while_turning() -> None:
    cam, pattern = make_camera("conventional"), MarkerPattern()
    perception = Perception(cam, pattern, Sensing.preset("ideal", motion_blur=True), np.random.default_rng(0))
    still = perception.render(POSE, EVADER, -1.0, None, omega=0.0)
    np.testing.assert_array_equal(still, render_markers(cam, pattern, POSE, EVADER, -1.0))
    turning = perception.render(POSE, EVADER, -1.0, None, omega=1.0)
    assert not np.array_equal(turning, still)
    lit = lambda img: np.count_nonzero(img.max(axis=2) > 20)  # noqa: E731
    assert lit(turning) > 1.2 * lit(still)  # the discs became streaks
    rows = lambda img: np.flatnonzero(img.max(axis=(1, 2)) > 20)  # noqa: E731
    assert abs(rows(turning).mean() - rows(still).mean()) < 1.0  # a turn smears along the image's rows


def test_occlusion_hides_markers_in_the_frame_and_the_features_alike() -> None:
    cam, pattern = make_camera("conventional"), MarkerPattern()
    sensing = Sensing.preset("ideal", occlusion=True)
    perception = Perception(cam, pattern, sensing)
    heading = math.pi / 2  # the body's front faces away from the pursuer at the origin: some faces turn away
    visible = perception.visible(POSE, EVADER, heading)
    assert visible is not None and 0 < visible.sum() < pattern.n_markers
    features = perception.features(POSE, EVADER, heading)
    assert np.array_equal(np.isfinite(features[:, 0]), visible)
    np.testing.assert_array_equal(
        perception.render(POSE, EVADER, heading, None),
        render_markers(cam, pattern, POSE, EVADER, heading, visible=visible),
    )


def test_the_world_camera_carries_the_lens_distortion_of_the_conventional_camera_only() -> None:
    assert world_camera(make_camera("conventional"), REALISTIC).k1 == REALISTIC.distortion[0]
    omni = make_camera("omnidirectional")
    assert world_camera(omni, REALISTIC) is omni
    with pytest.raises(ValueError, match="k1"):
        world_camera(make_camera("conventional"), Sensing.preset("realistic", distortion=(-0.05, 0.0)))


def test_a_scene_needs_an_rng_and_is_reused_across_episodes() -> None:
    cam, pattern = make_camera("conventional"), MarkerPattern()
    with pytest.raises(ValueError, match="rng"):
        Perception(cam, pattern, REALISTIC)
    first = Perception(cam, pattern, REALISTIC, np.random.default_rng(1))
    again = Perception(cam, pattern, REALISTIC, np.random.default_rng(2), reuse=first)
    fresh = Perception(cam, pattern, REALISTIC, np.random.default_rng(2))
    assert again.scene is first.scene
    a = again.render(POSE, EVADER, -1.0, np.random.default_rng(3), omega=0.5)
    b = fresh.render(POSE, EVADER, -1.0, np.random.default_rng(3), omega=0.5)
    np.testing.assert_array_equal(a, b)  # a reset renderer draws as a new one
