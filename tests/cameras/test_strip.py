"""The one-row panoramic strip camera (`cameras.strip`): the paper's 1D projection rendered into pixels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies import RandomEvader
from policies.batched import BatchOptimalEvader
from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.strip import StripCamera, reduced_frame_markers, render_strip
from pursuit_env.envs.single_agent import PursuerEnv
from pursuit_env.envs.vector import PursuerVectorEnv

PATTERN = MarkerPattern()


def _one_marker(k: int, n: int = 1) -> np.ndarray:
    mask = np.zeros((n, PATTERN.n_markers), dtype=bool)
    mask[:, k] = True
    return mask


def test_reduced_frame_markers_are_the_world_markers_seen_from_the_start_pose() -> None:
    """With the pursuer at the origin facing +y the reduced frame is the world frame (Eq. 1)."""
    rng = np.random.default_rng(0)
    q, psi = rng.uniform(-4, 4, (20, 2)), rng.uniform(-np.pi, np.pi, 20)
    xy = reduced_frame_markers(PATTERN, q, psi)
    for i in range(20):
        world = PATTERN.world_points(q[i, 0], q[i, 1], psi[i] + math.pi / 2)
        np.testing.assert_allclose(xy[i], world[:, :2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("k", [0, 4, 8])
def test_a_lone_marker_is_a_disc_of_its_angular_size_at_its_bearing(k: int) -> None:
    """Its pixels sum to 2 r (r = marker radius / range in pixels) in its colour, centred on its bearing."""
    strip = StripCamera(width=512)
    q, psi = np.array([[0.7, 1.6]]), np.array([0.4])
    image = render_strip(strip, PATTERN, q, psi, visible=_one_marker(k)).reshape(strip.width, 3)
    x, y = reduced_frame_markers(PATTERN, q, psi)[0, k]
    r_px = max(PATTERN.marker_radius / math.hypot(x, y) / strip.pixel_angle, strip.min_radius)
    colour = PATTERN.colors[k] / 255.0
    channel = int(np.argmax(colour))
    mass = image[:, channel] / colour[channel]
    assert mass.sum() == pytest.approx(2 * r_px, rel=1e-5)
    np.testing.assert_allclose(image, mass[:, None] * colour[None, :], atol=1e-6)
    centroid = float(np.sum((np.arange(strip.width) + 0.5) * mass) / mass.sum())
    assert centroid == pytest.approx(float(strip.bearing_to_pixel(math.atan2(x, y))), abs=0.25)


def test_far_markers_keep_the_minimum_radius_and_markers_behind_wrap_around() -> None:
    strip = StripCamera(width=64, min_radius=0.5)
    far = render_strip(strip, PATTERN, np.array([[0.0, 40.0]]), np.zeros(1), visible=_one_marker(3)).reshape(64, 3)
    assert far.sum() / (PATTERN.colors[3] / 255.0).sum() == pytest.approx(1.0, rel=1e-5)  # 2 x 0.5 px
    behind = render_strip(strip, PATTERN, np.array([[1e-9, -3.0]]), np.zeros(1)).reshape(64, 3)
    lit = np.flatnonzero(behind.max(axis=1) > 0)
    assert 0 in lit and 63 in lit and not np.any((lit > 8) & (lit < 55))


def test_nearer_markers_cover_farther_ones() -> None:
    """Two markers on one line of sight: the nearer one's colour wins the pixels they share."""
    xy = reduced_frame_markers(PATTERN, np.array([[0.0, 2.0]]), np.array([0.0]))[0]
    t = np.arctan2(xy[:, 0], xy[:, 1])
    i, j = np.unravel_index(np.argmin(np.abs(t[:, None] - t[None, :]) + 9 * np.eye(len(t))), (len(t), len(t)))
    near, far = (i, j) if np.hypot(*xy[i]) < np.hypot(*xy[j]) else (j, i)
    strip = StripCamera(width=128)
    mask = np.zeros((1, PATTERN.n_markers), dtype=bool)
    mask[0, [near, far]] = True
    image = render_strip(strip, PATTERN, np.array([[0.0, 2.0]]), np.array([0.0]), visible=mask).reshape(128, 3)
    only_near = render_strip(
        strip, PATTERN, np.array([[0.0, 2.0]]), np.array([0.0]), visible=_one_marker(near)
    ).reshape(128, 3)
    full = np.flatnonzero(only_near.max(axis=1) > 0.999 * (PATTERN.colors[near] / 255.0).max())
    np.testing.assert_allclose(image[full], only_near[full], atol=1e-6)


def test_noise_is_drawn_from_the_generator_and_bad_cameras_are_refused() -> None:
    noisy = StripCamera(position_noise=0.3, intensity_noise=0.05)
    q, psi = np.array([[1.0, 2.0], [-2.0, 3.0]]), np.array([0.1, 2.0])
    a = render_strip(noisy, PATTERN, q, psi, np.random.default_rng(4))
    np.testing.assert_array_equal(a, render_strip(noisy, PATTERN, q, psi, np.random.default_rng(4)))
    clean = render_strip(StripCamera(), PATTERN, q, psi)
    assert a.shape == clean.shape == (2, 768) and a.dtype == np.float32
    assert 0.0 <= a.min() and a.max() <= 1.0 and not np.array_equal(a, clean)
    with pytest.raises(ValueError, match="rng"):
        render_strip(noisy, PATTERN, q, psi)
    for bad in (dict(width=4), dict(width=2.5), dict(min_radius=0.0), dict(position_noise=-1.0)):
        with pytest.raises(ValueError, match="StripCamera"):
            StripCamera(**bad)
    with pytest.raises(ValueError, match="visible"):
        render_strip(StripCamera(), PATTERN, q, psi, visible=np.ones((2, 3), dtype=bool))


def test_the_single_env_and_the_native_env_render_the_same_strip() -> None:
    """Same start, noise-free strip: PursuerEnv's observation is render_strip of its state, as the vector env's."""
    start = (0.8, 2.5)
    env = PursuerEnv(RandomEvader(), pursuer_obs="strip", start=start)
    obs, _ = env.reset(seed=0)
    venv = PursuerVectorEnv(2, BatchOptimalEvader, pursuer_obs="strip", start=start)
    vobs, _ = venv.reset(seed=0)
    np.testing.assert_allclose(obs, vobs[0], atol=1e-6)
    for _ in range(10):
        obs, *_ = env.step(np.array([0.3, 0.6], dtype=np.float32))
        w = env.world
        want = render_strip(w.strip, w.pattern, np.array([w.q]), np.array([w.heading - w.pose[2]]))[0]
        np.testing.assert_allclose(obs, want, atol=1e-6)
    assert env.observation_space.contains(obs)


def test_the_realistic_world_hides_occluded_markers_and_delays_the_strip() -> None:
    """Under "realistic" sensing the strip shows only the markers the body leaves visible, and each frame
    reaches the pursuer ``latency_frames`` steps after it was taken (dropped frames repeat the last one)."""
    env = PursuerEnv(RandomEvader(), pursuer_obs="strip", sensing="realistic", start=(0.5, 2.0))
    obs, _ = env.reset(seed=1)
    w = env.world

    def frame_now(mask: bool = True) -> np.ndarray:
        visible = w.perception.visible(np.array(w.pose), np.array(w.evader), w.heading)
        assert visible is not None
        args = (w.strip, w.pattern, np.array([w.q]), np.array([w.heading - w.pose[2]]))
        return render_strip(*args, visible=visible[None] if mask else None)[0], visible

    first, visible = frame_now()
    assert not visible.all()  # the body hides some markers
    np.testing.assert_array_equal(obs, first)
    assert not np.array_equal(obs, frame_now(mask=False)[0])
    latency = w.sensing.latency_frames
    assert latency > 0
    frames = [first]
    for _ in range(12):
        obs, *_ = env.step(np.array([0.2, 0.5], dtype=np.float32))
        frames.append(frame_now()[0])
        # the frame taken latency steps ago, or (after a dropped frame) an earlier one; never a newer one
        delivered = frames[: max(1, len(frames) - latency)]
        assert any(np.array_equal(obs, f) for f in delivered)
        newer = frames[max(1, len(frames) - latency) :]
        assert not any(np.array_equal(obs, f) for f in newer if not any(np.array_equal(f, d) for d in delivered))
