"""The rgb_array world view, the human mode without a display, and the video paths."""

from __future__ import annotations

import os
import warnings

import cv2
import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.test import render_test

from policies import FeedbackPursuer
from pursuit_env.cameras import MarkerPattern, PinholeCamera
from pursuit_env.envs import env, parallel_env
from pursuit_env.envs.single_agent import EvaderEnv
from pursuit_env.envs.world_view import FRAME_SIZE, MIN_HALF_EXTENT, render_world
from pursuit_env.params import GameParams


def _frame(**kw) -> np.ndarray:
    args = dict(
        params=GameParams(),
        pursuer_pose=(0.0, 0.0, np.pi / 2),
        evader_position=(2.0, 3.0),
        evader_heading=0.0,
        pattern=MarkerPattern(),
        camera=PinholeCamera.default(),
        render_partition=False,
    )
    args.update(kw)
    return render_world(**args)


def _pixel(world: tuple[float, float], centre: np.ndarray, half: float) -> tuple[int, int]:
    s = 0.5 * FRAME_SIZE / half
    return int(round(FRAME_SIZE / 2 + (world[0] - centre[0]) * s)), int(
        round(FRAME_SIZE / 2 - (world[1] - centre[1]) * s)
    )


def test_world_view_places_the_players() -> None:
    img = _frame()
    assert img.shape == (FRAME_SIZE, FRAME_SIZE, 3) and img.dtype == np.uint8
    centre = np.array([1.0, 1.5])  # the midpoint of the players; the view is MIN_HALF_EXTENT wide
    u, v = _pixel((0.0, -0.5), centre, MIN_HALF_EXTENT)
    assert img[v, u].tolist() == [210, 225, 250]  # the pursuer's body fill
    # The capture circle (red) passes l = 1 m behind the pursuer (the FOV wedge is in front).
    u, v = _pixel((0.0, -1.0), centre, MIN_HALF_EXTENT)
    patch = img[v - 2 : v + 3, u - 2 : u + 3].reshape(-1, 3).astype(int)
    assert np.any((patch[:, 0] > 180) & (patch[:, 1] < 150) & (patch[:, 2] < 150))
    # The evader's body disc is drawn at its position.
    u, v = _pixel((2.0, 3.0), centre, MIN_HALF_EXTENT)
    patch = img[v - 6 : v + 7, u - 6 : u + 7].reshape(-1, 3).astype(int)
    assert np.any(np.all(np.abs(patch - [250, 220, 210]) < 3, axis=1))


def test_world_view_shows_the_camera_inset_and_partition() -> None:
    cam_img = np.zeros((480, 640, 3), np.uint8)
    cam_img[100:140, 100:140] = (0, 0, 255)  # BGR red
    img = _frame(camera_image=cam_img)
    inset = img[8 : 8 + 160, FRAME_SIZE - 213 - 8 : FRAME_SIZE - 8]
    assert np.any(np.all(inset == [255, 0, 0], axis=-1))  # shown in RGB
    assert not np.array_equal(_frame(render_partition=True), _frame())


def test_rgb_array_frames_follow_the_game() -> None:
    penv = parallel_env(pursuer_obs="state", render_mode="rgb_array", start=(1.0, 3.0))
    penv.reset(seed=0)
    first = penv.render()
    for _ in range(30):
        penv.step({"pursuer_0": np.array([1.0, 0.6]), "evader_0": np.array([0.8, 0.0])})
    later = penv.render()
    assert first.shape == later.shape == (FRAME_SIZE, FRAME_SIZE, 3)
    assert not np.array_equal(first, later)


def test_rendering_does_not_touch_the_rng() -> None:
    """State-mode frames render the inset without noise, so render_mode cannot change an episode."""
    kw = dict(pursuer_obs="state", start=(0.5, 3.0))
    a, b = parallel_env(render_mode="rgb_array", **kw), parallel_env(**kw)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    a.render()
    oa, _ = a.reset()
    ob, _ = b.reset()
    assert oa["evader_0"].tobytes() == ob["evader_0"].tobytes()


def test_pettingzoo_render_test() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        render_test(lambda render_mode=None: env(pursuer_obs="state", render_mode=render_mode))
        render_test(
            lambda render_mode=None: env(pursuer_obs="image", camera="omnidirectional", render_mode=render_mode)
        )


@pytest.mark.skipif(bool(os.environ.get("DISPLAY")), reason="checks the no-display fallback")
def test_human_mode_without_display_warns_once_and_returns_none() -> None:
    e = EvaderEnv(FeedbackPursuer, render_mode="human")
    with pytest.warns(UserWarning, match="display"):
        e.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert e.render() is None
        e.step(np.zeros(2))
    e.close()


def test_render_collection_frames_write_a_video(tmp_path) -> None:
    """The frames path of a video recorder: RenderCollection, then OpenCV's VideoWriter."""
    e = gym.wrappers.RenderCollection(gym.make("PursuitEvasion/Evader-v0", render_mode="rgb_array", max_time=0.2))
    e.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = e.step(e.action_space.sample())
        done = term or trunc
    frames = e.render()
    assert len(frames) == 21 and frames[0].shape == (FRAME_SIZE, FRAME_SIZE, 3)
    path = str(tmp_path / "episode.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 20, (FRAME_SIZE, FRAME_SIZE))
    assert writer.isOpened()
    for f in frames:
        writer.write(np.ascontiguousarray(f[:, :, ::-1]))
    writer.release()
    cap = cv2.VideoCapture(path)
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(frames)
    cap.release()


def test_record_video(tmp_path) -> None:
    pytest.importorskip("moviepy", reason="gymnasium's RecordVideo needs the moviepy package")
    e = gym.wrappers.RecordVideo(
        gym.make("PursuitEvasion/Evader-v0", render_mode="rgb_array", max_time=0.2), str(tmp_path), disable_logger=True
    )
    e.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = e.step(e.action_space.sample())
        done = term or trunc
    e.close()
    assert any(p.suffix == ".mp4" for p in tmp_path.iterdir())


def test_render_without_a_render_mode_warns_and_returns_none():
    import warnings

    import gymnasium as gym

    import pursuit_env

    env = pursuit_env.parallel_env(pursuer_obs="state")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    single = gym.make("PursuitEvasion/Evader-v0").unwrapped
    single.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert single.render() is None
    assert any("render_mode" in str(w.message) for w in caught)
