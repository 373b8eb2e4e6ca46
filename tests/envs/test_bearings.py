"""The exact bearings observation (`envs.bearings`) and the native vector env's bearings pursuer."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from policies import RandomEvader
from policies.batched import BatchOptimalEvader, BatchRandomEvader
from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import make_camera, observe
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.bearings import exact_bearings_observation, marker_pixels
from pursuit_env.envs.single_agent import PursuerEnv
from pursuit_env.envs.vector import PursuerVectorEnv
from pursuit_env.game import kinematics as kin
from pursuit_env.registration import register_envs


@pytest.mark.parametrize("camera", ["conventional", "omnidirectional"])
def test_marker_pixels_are_the_cameras_projection_of_the_world_markers(camera: str) -> None:
    """From random world poses: the reduced-frame projection equals `observe` of the world markers."""
    rng = np.random.default_rng(0)
    cam, pattern, n = make_camera(camera), MarkerPattern(), 40
    pose = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n)])
    evader, psi = rng.uniform(-5, 5, (n, 2)), rng.uniform(-np.pi, np.pi, n)
    pixels, visible = marker_pixels(cam, pattern, kin.world_to_reduced(pose, evader), psi - pose[:, 2])
    assert pixels.shape == (n, pattern.n_markers, 2) and visible.shape == (n, pattern.n_markers)
    for i in range(n):
        ref = observe(cam, pattern.world_points(*evader[i], psi[i]), pose[i])
        np.testing.assert_array_equal(visible[i], ref.visible)
        np.testing.assert_allclose(pixels[i][ref.visible], ref.pixels[ref.visible], rtol=0, atol=1e-9)
    assert 0 < visible.mean() < 1 if camera == "conventional" else visible.all()


@pytest.mark.parametrize("camera", ["conventional", "omnidirectional"])
def test_exact_bearings_match_the_rendered_and_detected_ones(camera: str) -> None:
    """The single env's bearings (rendered, detected, noise-free) agree with the exact ones to < 1 degree, and
    the same markers are found on at least 95 % of the marker-frames (the detector misses overlapping discs)."""
    env = PursuerEnv(RandomEvader(), pursuer_obs="bearings", camera=camera)
    worst, mismatched, total = 0.0, 0, 0
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(25):
            w = env.world
            exact = exact_bearings_observation(w.camera, w.pattern, np.array([w.q]), np.array([w.heading - w.pose[2]]))
            a, b = sp.bearings_from_observation(obs), sp.bearings_from_observation(exact[0])
            both = np.isfinite(a) & np.isfinite(b)
            mismatched += int((np.isfinite(a) != np.isfinite(b)).sum())
            total += len(a)
            if both.any():
                worst = max(worst, float(np.abs(np.angle(np.exp(1j * (a[both] - b[both])))).max()))
            obs, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                break
    assert np.degrees(worst) < 1.0
    assert mismatched <= 0.05 * total


def test_exact_bearings_noise_and_bad_input() -> None:
    cam, pattern = make_camera("omnidirectional"), MarkerPattern()
    q, psi = np.array([[0.5, 2.0], [-1.0, -3.0]]), np.array([0.3, -2.0])
    clean = exact_bearings_observation(cam, pattern, q, psi)
    noisy = exact_bearings_observation(cam, pattern, q, psi, 0.5, np.random.default_rng(0))
    assert clean.shape == (2, 27) and clean.dtype == np.float32
    np.testing.assert_array_equal(clean[:, 2::3], 1.0)
    diff = np.abs(noisy - clean)
    assert 0 < diff.max() < 0.05
    t = sp.bearings_from_observation(clean[0])
    assert np.all(np.abs(t - np.arctan2(0.5, 2.0)) < 0.3)  # the pattern's 0.9 m seen from about 2 m
    with pytest.raises(ValueError, match="rng"):
        exact_bearings_observation(cam, pattern, q, psi, 0.5)
    with pytest.raises(ValueError, match="pixel_noise"):
        exact_bearings_observation(cam, pattern, q, psi, -1.0)
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        marker_pixels(cam, pattern, q[0], psi)
    with pytest.raises(ValueError, match="finite"):
        marker_pixels(cam, pattern, np.array([[np.nan, 1.0], [1.0, 2.0]]), psi)


def test_vector_env_bearings_are_the_exact_projection_of_its_games() -> None:
    venv = PursuerVectorEnv(6, BatchOptimalEvader, pursuer_obs="bearings", camera="omnidirectional", dt=0.05)
    assert venv.single_observation_space == sp.bearings_space(MarkerPattern().n_markers)
    obs, _ = venv.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(40):
        g = venv.games
        want = exact_bearings_observation(venv.camera, venv.pattern, g.q, g.heading - g.pose[:, 2])
        np.testing.assert_array_equal(obs, want)
        assert venv.observation_space.contains(obs)
        obs, *_ = venv.step(rng.uniform(-1, 1, (6, 2)))


def test_vector_env_bearings_are_reproducible_and_noisy_from_the_envs_generator() -> None:
    def rollout(seed: int, noise: float) -> np.ndarray:
        venv = PursuerVectorEnv(4, BatchRandomEvader, pursuer_obs="bearings", camera="conventional", pixel_noise=noise)
        out = [venv.reset(seed=seed)[0]]
        for _ in range(30):
            out.append(venv.step(np.full((4, 2), 0.5))[0])
        return np.array(out)

    np.testing.assert_array_equal(rollout(0, 0.5), rollout(0, 0.5))
    assert not np.array_equal(rollout(0, 0.5), rollout(0, 0.0))
    assert not np.array_equal(rollout(0, 0.5), rollout(1, 0.5))


def test_vector_env_refuses_bad_observation_options() -> None:
    with pytest.raises(ValueError, match="pursuer_obs"):
        PursuerVectorEnv(2, BatchRandomEvader, pursuer_obs="image")
    for bad in (-0.1, float("nan"), True):
        with pytest.raises(ValueError, match="pixel_noise"):
            PursuerVectorEnv(2, BatchRandomEvader, pursuer_obs="bearings", pixel_noise=bad)
    with pytest.raises(ValueError, match="camera"):
        PursuerVectorEnv(2, BatchRandomEvader, pursuer_obs="bearings", camera="fisheye")


def test_pursuer_bearings_id_has_a_native_vector_entry_point() -> None:
    register_envs()
    venv = gym.make_vec(
        "PursuitEvasion/PursuerBearings-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        camera="omnidirectional",
    )
    assert isinstance(venv, PursuerVectorEnv) and venv.pursuer_obs == "bearings"
    single = gym.make("PursuitEvasion/PursuerBearings-v0")
    assert venv.single_observation_space == single.observation_space
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 27) and venv.observation_space.contains(obs)
