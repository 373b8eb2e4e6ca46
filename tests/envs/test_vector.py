"""The native vector envs: spaces, NEXT_STEP autoreset, agreement with the single env, determinism."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from policies import RandomEvader
from policies.batched import BatchFeedbackPursuer, BatchRandomEvader
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.vector import EvaderVectorEnv, PursuerVectorEnv
from pursuit_env.game import partition
from pursuit_env.registration import make_evader_env, make_pursuer_env


def test_spaces_and_metadata() -> None:
    venv = EvaderVectorEnv(5, BatchFeedbackPursuer)
    single = make_evader_env()
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space.shape == (5, 9) and venv.action_space.shape == (5, 2)
    obs, info = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    assert info["reduced_state"].shape == (5, 2) and info["_capture_time"].dtype == bool
    pvenv = PursuerVectorEnv(3, BatchRandomEvader)
    assert pvenv.single_observation_space == make_pursuer_env().observation_space
    assert pvenv.observation_space.contains(pvenv.reset(seed=0)[0])


def test_matches_the_single_env_step_for_step() -> None:
    """Same start, same evader actions: the vectorized feedback pursuer plays exactly as EvaderEnv's."""
    start = (1.2, 3.1)
    venv = EvaderVectorEnv(3, BatchFeedbackPursuer, start=start)
    single = make_evader_env(start=start)
    vobs, _ = venv.reset(seed=0)
    sobs, _ = single.reset(seed=0)
    action = np.array([0.7, 0.5])
    for _ in range(2000):
        np.testing.assert_allclose(vobs[0], sobs, rtol=1e-5, atol=1e-6)
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(np.tile(action, (3, 1)))
        sobs, srew, sterm, strunc, sinfo = single.step(action)
        np.testing.assert_allclose(vinfo["reduced_state"][0], sinfo["reduced_state"], atol=1e-9)
        assert vrew[0] == pytest.approx(srew, abs=1e-9)
        assert (vterm[0], vtrunc[0]) == (sterm, strunc)
        if sterm or strunc:
            break
    assert sterm
    assert vinfo["_capture_time"][0] and vinfo["capture_time"][0] == pytest.approx(sinfo["capture_time"], abs=1e-9)
    assert vinfo["region"][0] == partition.REGION_CAPTURED


def test_infos_use_the_single_envs_names_codes_and_dtypes() -> None:
    """The native vector env's info arrays are the single env's INFO_FIELDS (less `captured`, which is
    `terminations`) stacked over the games: the same names, region codes and dtypes as Gymnasium's SyncVectorEnv
    of the single env gives."""
    native = EvaderVectorEnv(3, BatchFeedbackPursuer, start=(0.0, 1.035))
    sync = gym.make_vec("PursuitEvasion/Evader-v0", num_envs=3, vectorization_mode="sync", start=(0.0, 1.035))
    run_in = np.tile([0.0, -1.0], (3, 1))  # capture within the third step (0.035 m closed at 1.5 m/s)
    _, infos = native.reset(seed=0)
    for _ in range(4):
        names = {k for k in infos if not k.startswith("_")}
        assert names == set(sp.INFO_FIELDS) - {"captured"}
        for key in names:
            field = sp.INFO_FIELDS[key]
            assert infos[key].dtype == field.dtype and infos[key].shape == (3, *field.shape), key
        if np.all(infos["_capture_time"]):
            break
        *_, infos = native.step(run_in)
    assert np.all(infos["region"] == partition.REGION_CAPTURED) and np.all(infos["time"] < 0.03)
    sync.reset(seed=0)
    for _ in range(3):
        *_, sinfos = sync.step(run_in)
    assert set(sp.INFO_FIELDS) <= set(sinfos)
    for key in names:
        assert sinfos[key].dtype == infos[key].dtype and sinfos[key].shape == infos[key].shape, key
    np.testing.assert_array_equal(sinfos["region"], infos["region"])
    np.testing.assert_allclose(sinfos["capture_time"], infos["capture_time"], atol=1e-12)
    sync.close()


def test_next_step_autoreset() -> None:
    venv = EvaderVectorEnv(4, BatchFeedbackPursuer, max_time=0.05, dt=0.01)
    obs, _ = venv.reset(seed=1)
    a = np.zeros((4, 2))
    for _ in range(5):
        obs, rew, term, trunc, info = venv.step(a)
    assert np.all(trunc) and not np.any(term)
    assert np.all(info["_capture_time"]) and np.all(np.isposinf(info["capture_time"]))
    ended_obs = obs.copy()
    obs, rew, term, trunc, info = venv.step(np.full((4, 2), np.float32(0.9)))  # ignored: the games reset
    assert np.all(rew == 0) and not np.any(term | trunc)
    assert np.all(info["time"] == 0) and np.all(obs[:, 8] == 0)
    assert not np.allclose(obs[:, :2], ended_obs[:, :2])
    r = np.hypot(info["reduced_state"][:, 0], info["reduced_state"][:, 1])
    assert np.all((r >= 1.05) & (r <= 5.0))
    obs, rew, *_ = venv.step(a)
    np.testing.assert_allclose(rew, 0.01)


def test_capture_terminates_and_only_that_game_resets() -> None:
    starts = np.array([[0.0, 1.01], [0.0, 4.0]])
    venv = EvaderVectorEnv(2, BatchFeedbackPursuer)
    venv.reset(seed=0, options={"start": starts})
    _, rew, term, trunc, info = venv.step(np.array([[0.0, -1.0], [0.0, 1.0]]))
    assert term.tolist() == [True, False] and not trunc.any()
    assert rew[0] == pytest.approx(0.01 / 1.5, abs=1e-9) and rew[1] == pytest.approx(0.01)
    assert info["capture_time"][0] == pytest.approx(0.01 / 1.5, abs=1e-9) and np.isposinf(info["capture_time"][1])
    _, rew, term, _, info = venv.step(np.zeros((2, 2)))
    assert rew[0] == 0.0 and info["time"][0] == 0.0 and info["time"][1] == pytest.approx(0.02)


def test_same_seed_same_rollout() -> None:
    def rollout(seed: int) -> np.ndarray:
        venv = PursuerVectorEnv(50, BatchRandomEvader, max_time=0.5)
        obs, _ = venv.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(80):
            out.append(venv.step(rng.uniform(-1, 1, (50, 2)))[0])
        return np.array(out)

    a, b = rollout(3), rollout(3)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != rollout(4).tobytes()


def test_pursuer_vector_rewards_and_random_evader_speeds() -> None:
    venv = PursuerVectorEnv(200, BatchRandomEvader)
    venv.reset(seed=0)
    _, rew, *_ = venv.step(np.zeros((200, 2)))
    np.testing.assert_allclose(rew, -0.01)
    speed = np.hypot(venv.opponent.velocity[:, 0], venv.opponent.velocity[:, 1])
    assert np.all((speed >= 0.3 * 0.5 - 1e-12) & (speed <= 0.5 + 1e-12))


def test_observations_follow_evader_observation_vector() -> None:
    venv = EvaderVectorEnv(64, BatchFeedbackPursuer)
    obs, _ = venv.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(30):
        obs, _, _, _, info = venv.step(rng.uniform(-1, 1, (64, 2)))
    for i in range(64):
        d = {"reduced_state": info["reduced_state"][i], "last_wheel_speeds": venv.last_u[i], "time": info["time"][i]}
        np.testing.assert_allclose(obs[i], sp.evader_observation_vector(d, venv.params, venv.max_time), atol=1e-6)


@pytest.mark.parametrize(
    "bad, match",
    [(np.zeros((3, 2)), "shape"), (np.array([[np.nan, 0.0]] * 4), "finite"), (np.zeros(8), "shape")],
)
def test_bad_actions(bad: np.ndarray, match: str) -> None:
    venv = EvaderVectorEnv(4, BatchFeedbackPursuer)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        venv.step(bad)


def test_bad_construction() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        EvaderVectorEnv(0, BatchFeedbackPursuer)
    with pytest.raises(TypeError, match="make_batch_pursuer"):
        EvaderVectorEnv(2, "feedback")
    with pytest.raises(ValueError, match="no batched pursuer 'pure-pursuit'"):
        gym.make_vec("PursuitEvasion/Evader-v0", num_envs=2, pursuer="pure-pursuit")
    with pytest.raises(ValueError, match="not a batched policy"):
        PursuerVectorEnv(2, RandomEvader())
    with pytest.raises(ValueError, match="state"):
        PursuerVectorEnv(2, BatchRandomEvader, pursuer_obs="image")
    with pytest.raises(RuntimeError, match="reset"):
        EvaderVectorEnv(2, BatchFeedbackPursuer).step(np.zeros((2, 2)))


@pytest.mark.slow
def test_hundred_thousand_games() -> None:
    venv = EvaderVectorEnv(100_000, BatchFeedbackPursuer)
    obs, _ = venv.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        obs, rew, term, trunc, _ = venv.step(rng.uniform(-1, 1, (100_000, 2)))
    assert obs.shape == (100_000, 9) and np.all(np.isfinite(obs))


def test_reset_games_is_a_same_step_reset() -> None:
    venv = EvaderVectorEnv(3, BatchFeedbackPursuer, max_time=0.01)
    venv.reset(seed=0)
    _, _, _, trunc, _ = venv.step(np.zeros((3, 2)))
    assert trunc.all()
    obs = venv.reset_games(np.array([1]))
    assert obs[1, 8] == 0.0 and obs[0, 8] == 1.0
    _, rew, _, trunc, info = venv.step(np.zeros((3, 2)))
    assert rew[1] == pytest.approx(0.01) and trunc[1]  # game 1 was stepped, not reset again
    assert rew[0] == 0.0 and info["time"][0] == 0.0  # game 0 took its NEXT_STEP autoreset


def test_reset_games_takes_a_boolean_mask_or_indices() -> None:
    venv = EvaderVectorEnv(4, BatchFeedbackPursuer, max_time=0.01)
    venv.reset(seed=0)
    venv.step(np.zeros((4, 2)))
    mask = np.array([False, True, False, True])
    obs = venv.reset_games(mask)
    assert obs[:, 8].tolist() == [1.0, 0.0, 1.0, 0.0]  # games 1 and 3 restarted, not games 0 and 1
    with pytest.raises(ValueError, match="shape"):
        venv.reset_games(np.array([True, False]))
    with pytest.raises(ValueError, match=r"in \[0, 4\)"):
        venv.reset_games([7])
    with pytest.raises(ValueError, match="indices or a boolean mask"):
        venv.reset_games(np.array([0.5]))
    with pytest.raises(ValueError, match="real numbers"):
        venv.step(np.full((4, 2), 1 + 1j))
