"""scripts/train_evader.py and train_pursuer.py: seconds-long training runs, save / reload, metadata, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from policies.batched import BatchFeedbackPursuer  # noqa: E402
from policies.learned import (  # noqa: E402
    LearnedEvader,
    LearnedPursuer,
    UntrustedModelError,
    load_metadata,
    load_sb3_model,
    model_files,
)
from policies.pursuers import FeedbackPursuer, OpenLoopPursuer  # noqa: E402
from policies.registry import make_evader, make_pursuer  # noqa: E402
from pursuit_env import cli  # noqa: E402
from pursuit_env.envs.single_agent import EvaderEnv  # noqa: E402
from pursuit_env.experiments.training.config import TrainConfig  # noqa: E402
from pursuit_env.experiments.training.evaluation import evaluate, summarize  # noqa: E402
from pursuit_env.experiments.training.opponents import CachedOpenLoopPursuer, build_pursuer  # noqa: E402
from pursuit_env.experiments.training.sb3_vec_env import _EvaderVec  # noqa: E402
from pursuit_env.experiments.training.starts import StartPool  # noqa: E402
from pursuit_env.experiments.training.trainer import train  # noqa: E402
from pursuit_env.experiments.training.training_envs import make_vec_env  # noqa: E402
from pursuit_env.game.value import game_value  # noqa: E402
from pursuit_env.params import GameParams  # noqa: E402


def _cfg(tmp_path, **kw) -> TrainConfig:
    base = dict(
        role="evader",
        opponent="feedback",
        total_timesteps=256,
        n_envs=4,
        n_eval_starts=2,
        max_time=3.0,
        progress=False,
        out=str(tmp_path / "run") if tmp_path is not None else "unused",
    )
    return TrainConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    return train(_cfg(tmp_path_factory.mktemp("evader"), eval_freq=128, checkpoint_freq=128))


def test_training_saves_a_model_that_reloads_and_predicts_identically(trained):
    files = model_files(trained.model_path)
    assert files.zip.is_file() and files.metadata.is_file() and files.weights.is_file()
    assert list((files.zip.parent / "checkpoints").glob("model_*_steps.zip"))
    reloaded = LearnedEvader(trained.model_path)  # the safe export: SB3's policy class rebuilt, weights copied in
    assert type(reloaded.model) is type(trained.model.policy) and reloaded.model is not trained.model.policy
    obs = np.random.default_rng(0).uniform(-1, 1, (20, 9)).astype(np.float32)
    a_mem = trained.model.predict(obs, deterministic=True)[0]
    a_disk = reloaded.model.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(a_mem, a_disk)
    a_zip = load_sb3_model(files.zip, "ppo").predict(obs, deterministic=True)[0]  # SB3's own (trusted) zip
    np.testing.assert_array_equal(a_zip, a_disk)
    # the policy plays the same game from the folder spec of the registry as from memory
    start, params = (2.0, 1.0), GameParams()
    mem = evaluate(
        lambda: (make_pursuer("feedback"), LearnedEvader(model=trained.model, metadata=trained.metadata)),
        np.array([start]),
        params,
        0.05,
        3.0,
    )
    disk = evaluate(
        lambda: (make_pursuer("feedback"), make_evader(f"model:{files.zip.parent}")),
        np.array([start]),
        params,
        0.05,
        3.0,
    )
    assert mem == disk


def test_metadata_round_trips(trained):
    meta = load_metadata(trained.model_path)
    assert json.dumps(meta, sort_keys=True) == json.dumps(
        {"format": meta["format"], "format_version": meta["format_version"], **trained.metadata}, sort_keys=True
    )
    assert meta["role"] == "evader" and meta["pursuer"] == "feedback" and meta["vec_env"] == "native"
    assert meta["num_timesteps"] >= 256 and meta["seed"] == 0
    assert meta["observation"]["fields"][0] == "x" and meta["params"]["v_evader"] == 0.5
    assert meta["format_version"] == 2 and meta["policy"]["class"] == "ActorCriticPolicy"
    assert meta["policy"]["kwargs"]["net_arch"] == meta["net_arch"] == [64, 64]
    assert len(meta["evaluations"]) >= 1  # the periodic evaluation at 128 steps
    per_start = meta["final_evaluation"]["per_start"]
    assert len(per_start) == 2
    for r in per_start:
        assert r["game_value"] == pytest.approx(float(game_value(*r["start"])))


def test_loading_for_other_params_fails_clearly(trained):
    with pytest.raises(ValueError, match=r"trained for GameParams\(v_pursuer=1.0, v_evader=0.5"):
        LearnedEvader(trained.model_path, params=GameParams(v_evader=0.4))
    ev = LearnedEvader(trained.model_path)
    with pytest.raises(ValueError, match="retrain"):
        ev.reset(GameParams(b=0.5), np.random.default_rng(0), 0.05)
    with pytest.raises(ValueError, match="trained as the 'evader'"):
        LearnedPursuer(trained.model_path)


def test_native_vector_env_resets_ended_games_in_the_same_step():
    venv = make_vec_env(_cfg(None, out="unused", max_time=0.2, dt=0.05), None, None)
    venv.seed(1)
    venv.reset()
    dones = []
    for _ in range(4):
        obs, reward, done, infos = venv.step(np.zeros((4, 2)))
        dones.append(done)
    assert np.all(dones[-1]) and not np.any(np.array(dones[:-1]))  # truncated at 0.2 s = 4 steps
    assert np.all(obs[:, 8] == 0.0)  # the returned observations are fresh starts (time fraction 0)
    for info in infos:
        assert info["terminal_observation"][8] == pytest.approx(1.0) and info["TimeLimit.truncated"]
        assert info["episode"]["l"] == 4


def test_start_pools_are_sampled_in_both_env_kinds():
    pool = np.array([[2.0, 1.0], [-3.0, 0.5]])
    env = StartPool(EvaderEnv(FeedbackPursuer), pool, seed=0)
    seen = {tuple(np.round(env.reset(seed=s)[1]["reduced_state"], 9)) for s in range(20)}
    assert seen == {tuple(p) for p in pool}
    native = _EvaderVec(8, BatchFeedbackPursuer)
    native.start_pool = pool
    obs, _ = native.reset(seed=0)
    assert {tuple(np.round(o[:2].astype(float), 5)) for o in obs} <= {tuple(p) for p in pool}


def test_cached_open_loop_replays_the_same_plan():
    params, rng = GameParams(), np.random.default_rng(0)
    start = np.array([1.5, 2.0])
    plain, cached = OpenLoopPursuer(), CachedOpenLoopPursuer()
    plain.reset(params, rng, 0.05)
    cached.reset(params, rng, 0.05)
    np.testing.assert_array_equal(plain.act(start), cached.act(start))
    again = CachedOpenLoopPursuer(cached.cache)
    again.reset(params, rng, 0.05)
    np.testing.assert_array_equal(again.act(start + 1e-12), plain._plan[0])
    assert len(again.cache) == 1 and again._plan is cached.cache[next(iter(cached.cache))]


def test_evaluate_and_summarize_measure_regret_against_the_value():
    starts = np.array([[0.0, 3.0], [2.0, -2.0]])
    res = evaluate(lambda: (make_pursuer("feedback"), make_evader("optimal")), starts, GameParams(), 0.05, 20.0)
    s = summarize(res, 20.0)
    assert s["captured"] == 2 and s["escaped"] == 0
    for r in res:
        assert abs(r["regret"]) <= 2 * 0.05 and r["regret"] == pytest.approx(r["capture_time"] - r["game_value"])
    assert s["max_regret"] == max(r["regret"] for r in res)


def test_unavailable_or_unknown_pursuers_fail_clearly():
    with pytest.raises(ValueError, match="must be one of"):
        build_pursuer("teleporter")
    try:
        import policies.visual  # noqa: F401
    except ImportError:
        with pytest.raises(ValueError, match="VisualPursuer, which is not importable"):
            build_pursuer("visual-omni")


def test_cli_trains_and_the_model_plays(tmp_path, capsys):
    out = tmp_path / "cli-run"
    argv = ["train-evader", "--pursuer", "pure-pursuit", "--algo", "a2c", "--timesteps", "64", "--n-envs", "2"]
    argv += ["--vec-env", "dummy", "--max-time", "2", "--eval-starts", "1", "--no-progress", "--out", str(out)]
    assert cli.main(argv) == 0
    assert "vs pure-pursuit" in capsys.readouterr().out
    assert load_metadata(out)["algo"] == "a2c"
    files = model_files(out)
    assert files.weights.is_file() and files.zip.is_file()
    play = ["play", "--evader", f"model:{out}", "--pursuer", "feedback", "--start", "2,1", "--json"]
    assert cli.main(play) == 0  # by default: from the safe export
    played = json.loads(capsys.readouterr().out)
    assert played["captured"] and played["regret"] <= 0.02
    # the league plays it by default too
    league_argv = ["benchmark", "league", "--pursuers", "feedback", "--evaders", "random", "--evader-model", str(out)]
    league_argv += ["--starts", "1", "--workers", "1", "--no-progress", "--out", str(tmp_path / "league")]
    assert cli.main(league_argv) == 0
    assert f"model:{out}" in capsys.readouterr().out
    # without the safe export, SB3's zip is refused unless trusted; trusted, it plays the same game
    weights = files.weights.read_bytes()
    files.weights.unlink()
    with pytest.raises(SystemExit) as err:
        cli.main(play)
    assert err.value.code == 2 and "--trust-model" in capsys.readouterr().err
    with pytest.raises(UntrustedModelError):
        make_evader(f"model:{out}")
    assert cli.main([*play, "--trust-model"]) == 0
    assert json.loads(capsys.readouterr().out) == played
    # training against the zip-only evader: refused by default, opted in with --trust-model
    train_vs = ["train-pursuer", "--evader", f"model:{out}", "--algo", "a2c", "--timesteps", "32", "--n-envs", "1"]
    train_vs += ["--vec-env", "dummy", "--max-time", "1", "--eval-starts", "1", "--no-progress"]
    with pytest.raises(SystemExit) as err:
        cli.main([*train_vs, "--out", str(tmp_path / "vs-untrusted")])
    assert err.value.code == 2 and "--trust-model" in capsys.readouterr().err
    assert not (tmp_path / "vs-untrusted").exists()
    assert cli.main([*train_vs, "--trust-model", "--out", str(tmp_path / "vs-trusted")]) == 0
    assert f"vs model:{out}" in capsys.readouterr().out
    # and the safe export alone is enough: no zip needed
    files.weights.write_bytes(weights)
    files.zip.unlink()
    assert cli.main(play) == 0
    assert json.loads(capsys.readouterr().out) == played
    with pytest.raises(SystemExit) as err:
        cli.main(["train-evader", "--pursuer", "teleporter", "--out", str(tmp_path / "x")])
    assert err.value.code == 2 and "must be one of" in capsys.readouterr().err


def test_cli_trains_a_pursuer_with_sac(tmp_path, capsys):
    out = tmp_path / "pursuer"
    argv = ["train-pursuer", "--evader", "straight:1.0", "--algo", "sac", "--timesteps", "64", "--n-envs", "1"]
    argv += ["--max-time", "2", "--eval-starts", "1", "--no-progress", "--out", str(out)]
    assert cli.main(argv) == 0
    meta = load_metadata(out)
    assert meta["role"] == "pursuer" and meta["evader"] == "straight:1.0" and meta["vec_env"] == "dummy"
    assert meta["policy"]["class"] == "SACPolicy" and model_files(out).weights.is_file()
    pursuer = make_pursuer(f"model:{out}")
    pursuer.reset(GameParams(), np.random.default_rng(0), 0.05)
    u = pursuer.act(np.array([1.0, 2.0]))
    assert u.shape == (2,) and np.all(np.abs(u) <= 1.0)
    obs = np.random.default_rng(1).uniform(-5, 5, (32, 2)).astype(np.float32)
    sac = load_sb3_model(out, "sac")  # SB3's own zip (trusted: written by this test)
    want = sac.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(pursuer.model.predict(obs, deterministic=True)[0], want)


@pytest.mark.parametrize(
    "algo, kwargs, total", [("PPO", {"n_steps": 16, "batch_size": 16}, 100), ("SAC", {"learning_starts": 10}, 101)]
)
def test_progress_bar_total_is_the_steps_sb3_really_takes(algo: str, kwargs: dict, total: int) -> None:
    """SB3 runs whole rollouts (on-policy) or whole rounds of the envs: the bar's total says so (100 -> 128)."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.vec_env import DummyVecEnv

    from pursuit_env.experiments.training.callbacks import steps_taken

    venv = DummyVecEnv([lambda: EvaderEnv(FeedbackPursuer, max_time=0.5)] * 2)
    model = getattr(sb3, algo)("MlpPolicy", venv, seed=0, **kwargs)
    expected = steps_taken(model, total)
    model.learn(total)
    assert model.num_timesteps == expected
    assert expected == (128 if algo == "PPO" else 102)


def test_a_missing_tensorboard_is_said_not_silently_skipped(tmp_path, monkeypatch):
    import importlib.util

    from pursuit_env.experiments.training import trainer

    real_find_spec = importlib.util.find_spec
    def find_spec(name: str, *args: object) -> object:
        return None if name == "tensorboard" else real_find_spec(name, *args)

    monkeypatch.setattr(trainer.importlib.util, "find_spec", find_spec)
    cfg = _cfg(tmp_path, algo="a2c", total_timesteps=16, n_envs=1, n_eval_starts=1, max_time=1.0, tensorboard=True)
    with pytest.warns(UserWarning, match="tensorboard is not installed"):
        result = train(cfg)
    assert result.metadata["tensorboard_log"] is None and not (tmp_path / "run" / "tb").exists()


def test_a_sensing_adversary_trains_with_its_body_and_plays_as_trained(tmp_path, capsys):
    """train-evader --evader-body controlled --sensing paper: the model turns its body (3 actions, the body
    fields in its observation), its metadata says so, and it plays in that mode from the safe export."""
    out = tmp_path / "body"
    argv = ["train-evader", "--pursuer", "visual-conventional:paper", "--sensing", "paper"]
    argv += ["--evader-body", "controlled", "--algo", "a2c", "--timesteps", "32", "--n-envs", "1"]
    argv += ["--vec-env", "dummy", "--max-time", "1", "--eval-starts", "1", "--no-progress", "--out", str(out)]
    assert cli.main(argv) == 0
    assert "vs visual-conventional:paper" in capsys.readouterr().out
    meta = load_metadata(out)
    assert meta["evader_body"] == "controlled" and meta["sensing"] == "paper"
    assert meta["observation"]["fields"][-2:] == ["sin_body", "cos_body"]
    assert meta["policy"]["action_space"]["shape"] == [3]
    evader = make_evader(f"model:{out}")
    assert evader.evader_body == "controlled"
    from pursuit_env.envs.simulate import simulate

    ep = simulate(make_pursuer("feedback"), evader, (1.0, 2.0), max_time=1.0, seed=3)
    assert ep.evader_heading.std() > 0  # the body turned: it follows the model's rate, not a fixed mode


def test_training_refuses_a_body_mode_or_a_sensing_it_cannot_play(tmp_path):
    with pytest.raises(ValueError, match="sensing must be one of"):
        _cfg(tmp_path, sensing="foggy")
    with pytest.raises(ValueError, match="evader_body"):
        _cfg(tmp_path, evader_body="sideways")
    with pytest.raises(ValueError, match="evader training"):
        _cfg(tmp_path, role="pursuer", opponent="random", evader_body="controlled")
    with pytest.raises(ValueError, match="no evader body"):
        make_vec_env(_cfg(tmp_path, evader_body="controlled", vec_env="native"), None, None)
