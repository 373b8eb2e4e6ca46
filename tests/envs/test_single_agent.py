"""The single-agent Gymnasium envs: checkers, equivalence with `simulate`, SB3 vector envs, bad input."""

from __future__ import annotations

import math
import pickle
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from policies import FeedbackPursuer, OptimalEvader, PurePursuitPursuer, RandomEvader, StraightLineEvader
from policies.learned import ModelEvader
from pursuit_env.cameras import ImageNoise
from pursuit_env.envs import EpisodeEndedError
from pursuit_env.envs.simulate import simulate
from pursuit_env.envs.single_agent import EvaderEnv, PursuerEnv
from pursuit_env.params import GameParams
from pursuit_env.registration import make_evader_env, make_pursuer_env
from tests.envs.info_schema import assert_info_schema


def _quiet_check(env) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the "human" render mode warns that there is no display
        check_env(env)


@pytest.mark.parametrize(
    "make",
    [
        lambda: make_evader_env(),
        lambda: make_evader_env(pursuer="pure-pursuit", shaping=1.0),
        lambda: make_pursuer_env(),
        lambda: make_pursuer_env(pursuer_obs="image", noise=ImageNoise(pixel_std=0.5, drop_probability=0.1)),
        lambda: make_pursuer_env(pursuer_obs="bearings", camera="omnidirectional"),
    ],
)
def test_gymnasium_check_env(make) -> None:
    _quiet_check(make())


@pytest.mark.parametrize(
    "make", [lambda: make_evader_env(), lambda: make_pursuer_env(), lambda: make_pursuer_env(pursuer_obs="image")]
)
def test_sb3_check_env(make) -> None:
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3's recommendations must not fire either
        sb3.check_env(make())


def test_pursuer_env_reproduces_simulate() -> None:
    """A fixed start and a seed give simulate's episode: same RNG children, same order, same physics."""
    start, seed = (1.5, 3.0), 7
    ref = simulate(FeedbackPursuer(), RandomEvader(), start, seed=seed)
    env = PursuerEnv(evader=RandomEvader(), start=start)
    _, info = env.reset(seed=seed)
    pursuer = FeedbackPursuer()
    pursuer.reset(env.params, env.world.p_rng, env.world.dt)
    states, total = [info["reduced_state"]], 0.0
    terminated = truncated = False
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(pursuer.act(info["reduced_state"]))
        states.append(info["reduced_state"])
        total += reward
    assert terminated == ref.captured
    assert info["capture_time"] == pytest.approx(ref.capture_time, abs=1e-9)
    assert -total == pytest.approx(ref.capture_time, abs=1e-9)
    np.testing.assert_allclose(np.array(states), ref.reduced_state, atol=1e-9)


def test_evader_env_reproduces_simulate_and_model_evader_round_trip() -> None:
    """EvaderEnv driven by StraightLineEvader's actions equals simulate; a "model" that replays the env's
    observation -> action map plays the same game through simulate via ModelEvader."""
    start, seed = (-2.0, 2.5), 3
    ref = simulate(FeedbackPursuer(), StraightLineEvader(heading=2.0), start, seed=seed)
    env = EvaderEnv(FeedbackPursuer, start=start)
    obs, info = env.reset(seed=seed)
    scripted = StraightLineEvader(heading=2.0)
    scripted.reset(env.params, env.world.e_rng, env.world.dt)
    seen = []
    terminated = truncated = False
    while not (terminated or truncated):
        action = scripted.act(env.world.evader_policy_observation()) / env.params.v_evader
        seen.append((obs, action))
        obs, _, terminated, truncated, info = env.step(action)
    assert terminated == ref.captured
    assert info["capture_time"] == pytest.approx(ref.capture_time, abs=1e-9)
    # ModelEvader feeds evader_observation_vector(simulate's dict) to the model: check it sees the env's obs.
    table = iter(seen)

    def model(vec: np.ndarray) -> np.ndarray:
        expected, action = next(table)
        np.testing.assert_allclose(vec, expected, rtol=1e-6, atol=1e-6)
        return action

    replay = simulate(FeedbackPursuer(), ModelEvader(model, max_time=20.0), start, seed=seed)
    assert replay.capture_time == pytest.approx(ref.capture_time, abs=1e-9)


@pytest.mark.parametrize("learner", ["evader", "pursuer"])
def test_infos_have_the_parallel_envs_schema_to_capture_and_to_truncation(learner: str) -> None:
    """EvaderEnv and PursuerEnv share PursuitWorld.info: one schema (INFO_FIELDS) from reset on, both ends."""
    if learner == "evader":
        env: EvaderEnv | PursuerEnv = EvaderEnv(FeedbackPursuer, max_time=0.1)
        closing, still = np.array([0.0, -1.0]), np.zeros(2)  # run into the pursuer / stand still
    else:
        env = PursuerEnv(RandomEvader, max_time=0.1)
        closing, still = np.ones(2), np.zeros(2)  # drive straight at it / stand still (the evader can't reach)
    outcomes = []
    for start, action in (((0.0, 1.035), closing), ((0.0, 4.5), still)):
        _, info = env.reset(seed=0, options={"start": start})
        assert_info_schema(info)
        terminated = truncated = False
        while not (terminated or truncated):
            assert not info["captured"]
            _, _, terminated, truncated, info = env.step(action)
            assert_info_schema(info)
            assert info["captured"] == terminated and info["time"] == env.world.t
        outcomes.append((terminated, info, env.world.capture_time))
    (captured, info, capture_time), (captured2, info2, _) = outcomes
    assert captured and info["region"] == 0 and 0 < info["capture_time"] == capture_time < 0.1
    assert not captured2 and info2["capture_time"] == math.inf and info2["time"] == pytest.approx(0.1, abs=1e-12)


class _ImagePursuer:
    """A stand-in visual pursuer: records what it is given, drives straight."""

    observation_kind = "image"

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        self.seen: list[np.ndarray] = []

    def act(self, observation: np.ndarray) -> np.ndarray:
        self.seen.append(observation)
        return np.array([0.5, 0.5])


def test_image_pursuers_get_camera_images() -> None:
    pursuer = _ImagePursuer()
    env = EvaderEnv(pursuer=pursuer, camera="omnidirectional", start=(1.0, 3.0))
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(2))
    assert len(pursuer.seen) == 5
    assert all(im.shape == (480, 640, 3) and im.dtype == np.uint8 and im.any() for im in pursuer.seen)


def test_optimal_evader_preset_runs() -> None:
    env = make_pursuer_env(evader="optimal", start=(2.0, 2.0), max_time=0.1)
    env.reset(seed=0)
    assert isinstance(env.evader, OptimalEvader)
    env.step(np.array([1.0, -1.0]))


@pytest.mark.parametrize("make, who", [(make_evader_env, "evader_0"), (make_pursuer_env, "pursuer_0")])
@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, -np.inf], [1.0], np.zeros((2, 2))])
def test_bad_actions(make, who: str, bad) -> None:
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=who):
        env.step(np.asarray(bad))


def test_step_after_end_and_before_reset() -> None:
    env = EvaderEnv(FeedbackPursuer(), max_time=0.01)
    with pytest.raises(EpisodeEndedError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    _, _, terminated, truncated, _ = env.step(np.zeros(2))
    assert truncated and not terminated
    with pytest.raises(EpisodeEndedError, match="ended"):
        env.step(np.zeros(2))


def test_bad_policies_are_rejected() -> None:
    with pytest.raises(ValueError, match="unknown pursuer 'telepathic'"):
        make_evader_env(pursuer="telepathic")
    with pytest.raises(ValueError, match="evader"):
        PursuerEnv(evader=object())
    with pytest.raises(ValueError, match="returned 3, which is not a policy"):
        PursuerEnv(evader=lambda: 3)


def test_the_core_envs_take_policies_or_factories_never_names() -> None:
    """Names belong to policies.registry (the layer above): the core env refuses them and says where to go."""
    with pytest.raises(TypeError, match=r"make_pursuer\('feedback'\)"):
        EvaderEnv("feedback")
    with pytest.raises(TypeError, match="gymnasium.make"):
        PursuerEnv(evader="random")
    instance, from_class = EvaderEnv(PurePursuitPursuer()), EvaderEnv(PurePursuitPursuer)
    assert isinstance(instance.pursuer, PurePursuitPursuer) and isinstance(from_class.pursuer, PurePursuitPursuer)
    a, b = EvaderEnv(PurePursuitPursuer, start=(1.5, 2.0)), make_evader_env(pursuer="pure-pursuit", start=(1.5, 2.0))
    a.reset(seed=4)
    b.reset(seed=4)
    for _ in range(50):
        assert a.step(np.array([0.3, 0.4]))[0].tobytes() == b.step(np.array([0.3, 0.4]))[0].tobytes()


def test_evader_actions_are_clipped_to_the_unit_disc() -> None:
    a, b = EvaderEnv(FeedbackPursuer, start=(0.0, 4.0)), EvaderEnv(FeedbackPursuer, start=(0.0, 4.0))
    a.reset(seed=0)
    b.reset(seed=0)
    oa = a.step(np.array([3.0, 4.0], dtype=np.float32))[0]
    ob = b.step(np.array([0.6, 0.8]))[0]
    np.testing.assert_array_equal(oa, ob)


@pytest.mark.parametrize("make", [lambda: make_evader_env(), lambda: make_pursuer_env(pursuer_obs="image")])
def test_pickle_round_trip(make) -> None:
    env = make()
    env.reset(seed=1)
    env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    action = np.array([0.3, -0.2], dtype=np.float32)
    oa, ob = env.step(action)[0], clone.step(action)[0]
    assert oa.tobytes() == ob.tobytes()


def _run_sb3_vec_env(cls, **kwargs) -> None:
    venv = cls([lambda: make_evader_env(max_time=0.3)] * 2, **kwargs)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (2, 9)
    dones = 0
    for _ in range(40):  # the episodes end at 0.3 s: SB3 auto-resets them
        obs, rew, done, infos = venv.step(np.tile([0.2, 0.9], (2, 1)).astype(np.float32))
        dones += int(done.sum())
        assert np.all(np.isfinite(obs)) and np.all(rew >= 0)
        for i in np.flatnonzero(done):
            assert infos[i]["terminal_observation"].shape == (9,)
    assert dones >= 2
    venv.close()


def test_sb3_dummy_and_subproc_vec_envs() -> None:
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    _run_sb3_vec_env(vec_env.DummyVecEnv)
    _run_sb3_vec_env(vec_env.SubprocVecEnv, start_method="fork")


@pytest.mark.slow
def test_sb3_subproc_vec_env_spawn() -> None:
    """Spawned workers unpickle the env factory (the SubprocVecEnv default on macOS and Windows)."""
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    _run_sb3_vec_env(vec_env.SubprocVecEnv, start_method="spawn")


def test_fixed_opponents_by_registry_spec():
    import gymnasium as gym

    env = gym.make("PursuitEvasion/Evader-v0", pursuer="visual-conventional", start=(0.5, 2.5))
    env.reset(seed=0)
    _, reward, *_ = env.step(env.action_space.sample())
    assert reward > 0
    env = gym.make("PursuitEvasion/Pursuer-v0", evader="straight:1.0")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2,)
    with pytest.raises(ValueError, match="unknown pursuer"):
        gym.make("PursuitEvasion/Evader-v0", pursuer="telepathic")


def test_the_world_renders_what_the_visual_pursuer_sees_with_the_envs_noise() -> None:
    """The world owns the sensing: the env's noise= (and camera=, sensing=) is what the visual pursuer's frames
    get; it used to be silently ignored when the pursuer brought its own sensor."""
    from policies.visual import VisualPursuer
    from pursuit_env.sensing import VisualObservation

    seen = []
    pursuer = VisualPursuer("conventional", aux_frames=5)
    act = pursuer.act
    pursuer.act = lambda obs: (seen.append(obs), act(obs))[1]  # type: ignore[method-assign]
    frames = {}
    for noise in (None, ImageNoise(pixel_std=2.0)):
        env = EvaderEnv(pursuer, noise=noise, start=(0.5, 2.5))
        assert env.world.noise == noise and env.world.camera == pursuer.camera
        env.reset(seed=0)
        env.step(np.zeros(2))
        frames[noise] = seen[-1]
    assert all(isinstance(o, VisualObservation) for o in frames.values())
    a, b = (np.argwhere(o.image.any(axis=2)).mean(axis=0) for o in frames.values())
    assert 0.0 < np.abs(a - b).max() < 5.0  # the same scene, noisy centres: noise= reached the frames


def test_a_body_turning_evader_sets_the_pursuer_envs_body_mode() -> None:
    from policies.registry import make_evader

    env = PursuerEnv(make_evader("body-turner"), max_time=1.0)
    assert env.world.controlled_body
    env.reset(seed=0)
    heading = env.world.heading
    for _ in range(20):
        env.step(np.zeros(2, dtype=np.float32))
    assert env.world.heading != heading  # the evader turned its own body
    with pytest.raises(ValueError, match="needs evader_body='controlled'"):
        PursuerEnv(make_evader("body-turner"), evader_body="velocity")
