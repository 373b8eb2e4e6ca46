"""pursuit_env.rllib, scripts/train_rllib.py and scripts/league_ray.py: the game on Ray (the `distributed` extra)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from ray.rllib.env.multi_agent_env import MultiAgentEnv  # noqa: E402
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner  # noqa: E402

from policies.pursuers import FeedbackPursuer  # noqa: E402
from pursuit_env import cli, parallel_env, rllib  # noqa: E402
from pursuit_env.experiments import league, league_ray  # noqa: E402
from pursuit_env.experiments.training import train_rllib  # noqa: E402
from pursuit_env.game.law import feedback_wheel_speeds  # noqa: E402
from pursuit_env.params import GameParams  # noqa: E402

FAST = {"train_batch_size": 200, "minibatch_size": 100, "num_epochs": 1, "hidden": (16,)}
PARAMS = GameParams(v_pursuer=2.0, v_evader=0.8, b=0.5, l=0.6)  # Vp != 1 so a missing action scaling shows


@pytest.fixture(scope="module")
def ray_runtime():
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()


# --- without a Ray runtime -----------------------------------------------------------------------------------


def test_env_creator_is_the_parallel_env_behind_rllibs_wrapper():
    wrapped = rllib.env_creator({"pursuer_obs": "state", "dt": 0.05, "params": {"v_pursuer": 2.0}})
    raw = parallel_env(pursuer_obs="state", dt=0.05, max_time=20.0, shaping=1.0, params=GameParams(v_pursuer=2.0))
    assert isinstance(wrapped, MultiAgentEnv)
    assert sorted(wrapped.possible_agents) == ["evader_0", "pursuer_0"]
    assert wrapped.action_space["pursuer_0"] == raw.action_space("pursuer_0")
    ow, _ = wrapped.reset(seed=3)
    orw, _ = raw.reset(seed=3)
    actions = {"pursuer_0": np.array([2.0, 1.0], np.float32), "evader_0": np.array([0.3, -1.0], np.float32)}
    for _ in range(5):
        for a in ow:
            np.testing.assert_array_equal(ow[a], orw[a])
        ow, rw, tw, _, _ = wrapped.step(dict(actions))
        orw, rr, _, _, _ = raw.step(dict(actions))
        assert rw == rr and tw["__all__"] is False
    frame = rllib.env_creator({"render_mode": "rgb_array"}).render()
    assert frame.ndim == 3 and frame.shape[2] == 3


def test_env_kwargs_and_mapping():
    kw = rllib.env_kwargs({"params": {"v_evader": 0.3}, "max_time": 7.0})
    assert kw["params"] == GameParams(v_evader=0.3) and kw["max_time"] == 7.0 and kw["pursuer_obs"] == "state"
    with pytest.raises(ValueError, match="params"):
        rllib.env_kwargs({"params": 3})
    assert (
        rllib.policy_mapping_fn("pursuer_0") == rllib.PURSUER_MODULE
        and rllib.policy_mapping_fn("evader_0") == rllib.EVADER_MODULE
    )
    with pytest.raises(ValueError, match="unknown agent"):
        rllib.policy_mapping_fn("pursuer_1")


def test_which_modules_train():
    assert rllib.modules_to_train("feedback", "evader") == [rllib.EVADER_MODULE]
    assert rllib.modules_to_train("learned", "both") == [rllib.PURSUER_MODULE, rllib.EVADER_MODULE]
    assert rllib.modules_to_train("learned", "pursuer") == [rllib.PURSUER_MODULE]
    with pytest.raises(ValueError, match="feedback law is fixed"):
        rllib.modules_to_train("feedback", "both")
    with pytest.raises(ValueError, match="pursuer must be"):
        rllib.modules_to_train("greedy", "evader")
    with pytest.raises(ValueError, match="pursuer_obs='state'"):
        rllib.multi_agent_config(pursuer="feedback", env_config={"pursuer_obs": "bearings"})
    with pytest.raises(ValueError, match="num_env_runners"):
        rllib.multi_agent_config(num_env_runners=-1)


def test_feedback_module_outputs_the_law_scaled_to_the_unit_box():
    env = parallel_env(pursuer_obs="state", params=PARAMS)
    module = rllib.FeedbackPursuerRLModule(
        observation_space=env.observation_space("pursuer_0"),
        action_space=env.action_space("pursuer_0"),
        model_config={"params": PARAMS, "dt": 0.05},
    )
    q = np.random.default_rng(0).uniform(-4, 4, (64, 2)).astype(np.float32)
    q = q[np.hypot(q[:, 0], q[:, 1]) > PARAMS.l]
    out = module.forward_inference({"obs": q})["actions"]
    np.testing.assert_allclose(out * PARAMS.v_pursuer, feedback_wheel_speeds(q, PARAMS, 0.05), rtol=1e-6, atol=1e-6)
    assert np.abs(out).max() <= 1.0 + 1e-7
    with pytest.raises(NotImplementedError, match="cannot be trained"):
        module.forward_train({"obs": q})


def test_env_runner_episode_is_the_feedback_law_against_the_evader_module():
    """Replay an RLlib episode in the raw env: the pursuer's wheel speeds must be FeedbackPursuer's, through
    RLlib's action connectors, including the partial rotations of the sliding surface (|u_i| < Vp)."""
    dt = 0.05
    config = rllib.multi_agent_config(
        env_config={"params": PARAMS, "dt": dt, "max_time": 6.0}, num_envs_per_env_runner=1, **FAST
    )
    runner = MultiAgentEnvRunner(config=config)
    (episode,) = runner.sample(num_episodes=1, explore=True)
    pursuer, evader = episode.agent_episodes["pursuer_0"], episode.agent_episodes["evader_0"]
    obs = pursuer.get_observations()
    v_actions = np.clip(evader.get_actions(), -1.0, 1.0)
    start = pursuer.get_infos()[0]["reduced_state"]
    env = parallel_env(pursuer_obs="state", params=PARAMS, dt=dt, max_time=6.0, shaping=1.0)
    law = FeedbackPursuer()
    law.reset(PARAMS, np.random.default_rng(0), dt)
    o, _ = env.reset(options={"start": start})
    partial = 0
    for k in range(len(v_actions)):
        np.testing.assert_allclose(o["pursuer_0"], obs[k], atol=1e-5)
        u = law.act(obs[k])
        partial += bool(np.abs(u).min() < PARAMS.v_pursuer - 1e-6)
        o, _, term, trunc, _ = env.step({"pursuer_0": u, "evader_0": v_actions[k]})
    np.testing.assert_allclose(o["pursuer_0"], obs[-1], atol=1e-5)
    assert term["pursuer_0"] == episode.is_terminated and trunc["pursuer_0"] == episode.is_truncated
    assert partial > 0, "the episode never used a partial rotation, so the scaling went untested"
    runner.stop()


def test_chunks_keep_the_order():
    tasks = list(range(10))
    chunks = league_ray.chunked(tasks, 4)
    assert [len(c) for c in chunks] == [4, 4, 2] and sum(chunks, []) == tasks
    assert league_ray.default_chunksize(1000, 2) == 16 and league_ray.default_chunksize(8, 2) == 1
    with pytest.raises(ValueError, match="chunksize"):
        league_ray.chunked(tasks, 0)


# --- on a local Ray runtime (2 CPUs) ---------------------------------------------------------------------


def _state(algo, module_id):
    return {k: np.asarray(v) for k, v in algo.get_module(module_id).get_state().items()}


@pytest.mark.slow
def test_train_evader_against_the_feedback_law_and_restore(ray_runtime, tmp_path):
    rc = train_rllib.main(
        [
            "--iterations",
            "2",
            "--num-env-runners",
            "1",
            "--train-batch-size",
            "200",
            "--minibatch-size",
            "100",
            "--num-epochs",
            "1",
            "--checkpoint-dir",
            str(tmp_path / "run"),
            "--max-time",
            "6",
        ]
    )
    assert rc == 0
    history = json.loads((tmp_path / "run" / "history.json").read_text())["iterations"]
    assert [h["iteration"] for h in history] == [1, 2]
    assert history[1]["env_steps"] >= 400 and history[1]["episodes"] > 0
    assert math.isclose(history[1]["evader_return"], -history[1]["pursuer_return"], abs_tol=1e-9)  # zero-sum
    ckpt = tmp_path / "run" / "checkpoint"
    assert (ckpt / "rllib_checkpoint.json").is_file()

    config = rllib.multi_agent_config(
        num_env_runners=1, env_config={"max_time": 6.0}, train_batch_size=200, minibatch_size=100, num_epochs=1
    )
    fresh = rllib.build_algorithm(config)
    initial = _state(fresh, "evader")
    fresh.stop()
    restored = rllib.build_algorithm(config)
    restored.restore_from_path(str(ckpt))
    trained = _state(restored, "evader")
    assert trained.keys() == initial.keys()
    assert any(not np.array_equal(trained[k], initial[k]) for k in trained), "restore left the initial weights"
    assert restored.iteration == 2
    restored.train()
    assert restored.iteration == 3
    restored.stop()

    # The CLI continues from it; the same checkpoint restores through Algorithm.from_checkpoint too.
    from ray.rllib.algorithms.algorithm import Algorithm

    again = Algorithm.from_checkpoint(str(ckpt))
    same = _state(again, "evader")
    assert all(np.array_equal(same[k], trained[k]) for k in trained)
    again.stop()


@pytest.mark.slow
def test_train_both_sides_updates_both_modules(ray_runtime, tmp_path):
    config = rllib.multi_agent_config(
        pursuer="learned", train="both", num_env_runners=1, env_config={"max_time": 6.0}, **FAST
    )
    algo = rllib.build_algorithm(config)
    before = {m: _state(algo, m) for m in (rllib.PURSUER_MODULE, rllib.EVADER_MODULE)}
    algo.stop()
    history, ckpt = train_rllib.train(config, 1, tmp_path)
    assert len(history) == 1 and ckpt is not None
    algo = rllib.build_algorithm(config)
    algo.restore_from_path(str(ckpt))
    for m in (rllib.PURSUER_MODULE, rllib.EVADER_MODULE):
        after = _state(algo, m)
        assert any(not np.array_equal(after[k], before[m][k]) for k in after), f"{m} was not trained"
    algo.stop()


@pytest.mark.slow
def test_ray_and_local_league_backends_give_identical_tables(ray_runtime, tmp_path):
    common = [
        "--pursuers",
        "feedback",
        "pure-pursuit",
        "--evaders",
        "random",
        "straight",
        "--starts",
        "3",
        "--dt",
        "0.02",
        "--max-time",
        "10",
        "--no-progress",
    ]
    assert cli.main(["benchmark"] + ["league", *common, "--workers", "1", "--out", str(tmp_path / "local")]) == 0
    assert cli.main(["benchmark"] + ["league", *common, "--backend", "ray", "--out", str(tmp_path / "ray")]) == 0
    for name in ("league.md", "league.csv", "league_games.csv"):
        assert (tmp_path / "ray" / name).read_text() == (tmp_path / "local" / name).read_text(), name
    # run_ray directly, with chunks of one game and of many: the order and the numbers do not change.
    starts = league.league_starts(3, 0)
    tasks = league.league_tasks(
        ["feedback"], ["random", "optimal"], starts, seed=0, dt=0.02, max_time=10.0, params=GameParams()
    )
    local = league.run_local(tasks, workers=1, progress=False)
    for chunksize in (1, 4):
        rows = league_ray.run_ray(tasks, progress=False, chunksize=chunksize)
        assert json.dumps(rows) == json.dumps(local)
