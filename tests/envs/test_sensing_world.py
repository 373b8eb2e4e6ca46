"""The world owns the sensing: latency, dropped frames, odometry drift, the paper's point features and
initialization views, and the evader's controlled body, through the envs and simulate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from policies import OptimalEvader, StraightLineEvader
from policies.visual import STATUS_NO_FRAME, VisualPursuer
from pursuit_env.cameras import ImageNoise, render_markers
from pursuit_env.envs import parallel_env
from pursuit_env.envs.simulate import simulate
from pursuit_env.game.engine import MAX_BODY_RATE
from pursuit_env.sensing import OdometryNoise, Sensing, VisualObservation

P, E = "pursuer_0", "evader_0"


def _run(env, steps: int, rng: np.random.Generator) -> list[tuple]:
    """(image observation, the world's state when it was rendered) per step."""
    out = []
    obs, _ = env.reset(seed=0)
    out.append((obs[P], (env.world.pose, env.world.evader, env.world.heading)))
    for _ in range(steps):
        state = (env.world.pose, env.world.evader, env.world.heading)
        a = {P: rng.uniform(-1, 1, 2).astype(np.float32), E: rng.uniform(-1, 1, 2).astype(np.float32)}
        obs, *_ = env.step(a)
        out.append((obs[P], state, (env.world.pose, env.world.evader, env.world.heading)))
    return out


def test_latency_hands_the_pursuer_the_frame_of_the_step_before() -> None:
    env = parallel_env(pursuer_obs="image", start=(0.4, 3.0), sensing=Sensing.preset("ideal", latency_frames=1))
    cam, pattern = env.world.camera, env.world.pattern
    frames = _run(env, 6, np.random.default_rng(0))
    for k in range(1, len(frames)):
        image, before, _ = frames[k]  # the frame after step k was captured after step k - 1
        np.testing.assert_array_equal(image, render_markers(cam, pattern, *before))
    assert not np.array_equal(frames[-1][0], render_markers(cam, pattern, *frames[-1][2]))


def test_a_dropped_frame_is_none_for_the_visual_pursuer_and_repeats_for_the_env() -> None:
    sensing = Sensing.preset("ideal", frame_drop_probability=0.3)
    seen: list[VisualObservation] = []
    vp = VisualPursuer("conventional", aux_frames=5)
    act = vp.act

    def spy(obs: VisualObservation) -> np.ndarray:
        seen.append(obs)
        return act(obs)

    vp.act = spy  # type: ignore[method-assign]
    ep = simulate(vp, OptimalEvader(), (1.07, 1.97), seed=2, sensing=sensing, max_time=1.0)
    dropped = [o.image is None for o in seen]
    assert 0.15 < np.mean(dropped) < 0.45
    status = ep.extras["pursuer"]["status"]
    assert np.array_equal(status == STATUS_NO_FRAME, np.array(dropped))
    env = parallel_env(pursuer_obs="image", start=(0.4, 3.0), sensing=sensing)
    frames = _run(env, 40, np.random.default_rng(1))
    repeats = sum(np.array_equal(frames[k][0], frames[k - 1][0]) for k in range(1, len(frames)))
    assert repeats > 5  # a dropped frame repeats the last one that arrived (the Box needs an image)


def test_slip_makes_the_pursuers_dead_reckoning_drift_from_the_truth() -> None:
    def final_pose_error(odometry: OdometryNoise) -> float:
        vp = VisualPursuer("conventional", aux_frames=5)
        sensing = Sensing.preset("ideal", odometry=odometry)
        ep = simulate(vp, StraightLineEvader(1.2), (0.5, 3.0), seed=0, sensing=sensing, max_time=3.0)
        return float(np.hypot(*(np.array(vp.pose[:2]) - ep.pursuer_pose[-1, :2])))

    assert final_pose_error(OdometryNoise()) < 0.02  # a step of dead reckoning behind at most
    assert final_pose_error(OdometryNoise(slip=0.06)) > 0.04  # the wheels turned more than the robot moved


def test_the_paper_preset_hands_exact_point_features_and_one_frame_per_view() -> None:
    seen: list[VisualObservation] = []
    vp = VisualPursuer("conventional", "svd", filter=None)
    act, receive = vp.act, vp.receive_initialization
    views_seen = []

    def spy(obs: VisualObservation) -> np.ndarray:
        seen.append(obs)
        return act(obs)

    def spy_receive(views) -> None:
        views_seen.append(views)
        receive(views)

    vp.act, vp.receive_initialization = spy, spy_receive  # type: ignore[method-assign]
    ep = simulate(vp, OptimalEvader(), (1.07, 1.97), seed=0, sensing="paper", max_time=0.3)
    (views,) = views_seen
    assert views.frames_per_view == 1 and views.features is not None
    pose = np.array([0.0, 2.0, -math.pi / 2])
    views.frame(pose)
    with pytest.raises(ValueError, match="allows 1 frame"):
        views.frame(pose)
    first = seen[0]
    cam = vp.camera
    pts = vp.pattern.world_points(*ep.evader_position[0], ep.evader_heading[0])
    Mc, tc = cam.camera_frame_transform(ep.pursuer_pose[0])
    exact, _ = cam.project(pts @ Mc + tc)
    np.testing.assert_allclose(first.features, exact, atol=1e-9)
    assert ep.extras["pursuer"]["raw"].shape[0] == len(seen)


def test_the_evaders_body_can_be_controlled() -> None:
    env = parallel_env(pursuer_obs="state", start=(0.0, 3.0), evader_body="controlled")
    assert env.action_space(E).shape == (3,) and env.observation_space(E).shape == (11,)
    obs, _ = env.reset(seed=0)
    h0 = env.world.heading
    assert obs[E][9:] == pytest.approx([0.0, 1.0], abs=1e-6)  # the body faces the pursuer at the start
    obs, *_ = env.step({P: np.zeros(2, np.float32), E: np.array([0.0, 0.0, 0.5], np.float32)})
    assert env.world.heading - h0 == pytest.approx(0.5 * MAX_BODY_RATE * 0.01)
    assert obs[E][9] == pytest.approx(math.sin(0.5 * MAX_BODY_RATE * 0.01), abs=1e-6)
    env.step({P: np.zeros(2, np.float32), E: np.array([0.0, 0.0, 7.0], np.float32)})  # clipped to 1
    assert env.world.heading - h0 == pytest.approx(1.5 * MAX_BODY_RATE * 0.01)
    with pytest.raises(ValueError, match="shape"):
        env.step({P: np.zeros(2, np.float32), E: np.zeros(2, np.float32)})
    parallel_api_test(parallel_env(pursuer_obs="state", evader_body="controlled", max_time=0.5), num_cycles=60)


def test_a_scripted_evader_turns_a_controlled_body_with_a_third_component() -> None:
    class Spinner(StraightLineEvader):
        def act(self, observation):
            return np.append(super().act(observation), 100.0)  # rad/s, clipped to MAX_BODY_RATE

    ep = simulate(
        VisualPursuer("omnidirectional", aux_frames=5),
        Spinner(0.3),
        (1.5, 2.0),
        seed=0,
        evader_body="controlled",
        noise=ImageNoise(0.5),
        max_time=0.5,
    )
    turn = np.diff(ep.evader_heading)
    assert np.allclose(turn, MAX_BODY_RATE * np.diff(ep.time))


EVERY_OPTION = Sensing.preset("realistic", latency_frames=2, frame_drop_probability=0.2, aux_frames=3)


def test_same_seed_same_episode_bit_for_bit_with_every_option_on() -> None:
    """The realistic world (scene, occlusion, distortion, blur, noise, latency, drops, slip) replays exactly."""

    def env_run() -> list:
        env = parallel_env(pursuer_obs="image", evader_body="controlled", sensing=EVERY_OPTION, max_time=0.3)
        rng = np.random.default_rng(5)
        obs, info = env.reset(seed=11)
        out = [obs[P], obs[E]]
        while env.agents:
            a = {P: rng.uniform(-1, 1, 2).astype(np.float32), E: rng.uniform(-1, 1, 3).astype(np.float32)}
            obs, rew, term, trunc, info = env.step(a)
            out += [obs[P], obs[E], np.array([rew[P], rew[E]]), np.array(env.world.pose)]
        return out

    first, second = env_run(), env_run()
    assert len(first) == len(second) > 20
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)

    def sim_run():
        return simulate(
            VisualPursuer("conventional", aux_frames=3),
            OptimalEvader(),
            (1.07, 1.97),
            seed=4,
            sensing=EVERY_OPTION,
            evader_body="controlled",
            max_time=0.4,
        )

    e1, e2 = sim_run(), sim_run()
    for name in ("time", "pursuer_pose", "evader_position", "evader_heading", "distance"):
        np.testing.assert_array_equal(getattr(e1, name), getattr(e2, name))
    np.testing.assert_array_equal(e1.extras["pursuer"]["raw"], e2.extras["pursuer"]["raw"])
    other = simulate(
        VisualPursuer("conventional", aux_frames=3),
        OptimalEvader(),
        (1.07, 1.97),
        seed=5,
        sensing=EVERY_OPTION,
        evader_body="controlled",
        max_time=0.4,
    )
    assert not np.array_equal(other.extras["pursuer"]["raw"], e1.extras["pursuer"]["raw"])


def test_reset_gives_an_image_even_when_frames_drop_often() -> None:
    """The first frame of an episode is always delivered: an image (and bearings) observation exists at reset."""
    for obs_kind in ("image", "bearings"):
        env = parallel_env(pursuer_obs=obs_kind, sensing=Sensing.preset("ideal", frame_drop_probability=0.9))
        for seed in range(10):
            obs, _ = env.reset(seed=seed)
            assert env.observation_space("pursuer_0").contains(obs["pursuer_0"])
