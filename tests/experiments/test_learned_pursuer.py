"""The learned state pursuer's training options: the start curriculum and its validation, --net-arch."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from policies.batched import BatchOptimalEvader  # noqa: E402
from pursuit_env.experiments.training import train_pursuer  # noqa: E402
from pursuit_env.experiments.training.config import TrainConfig  # noqa: E402
from pursuit_env.experiments.training.sb3_vec_env import NativeVecEnv, _PursuerVec  # noqa: E402
from pursuit_env.experiments.training.starts import (  # noqa: E402
    Curriculum,
    StartPool,
    curriculum_of,
    parse_curriculum,
    training_starts,
)
from pursuit_env.experiments.training.training_envs import make_single_env, vec_env_kind  # noqa: E402


def _cfg(**kw) -> TrainConfig:
    return TrainConfig(**{"role": "pursuer", "opponent": "optimal", "progress": False, **kw})


def test_curriculum_radius_grows_linearly_then_holds() -> None:
    c = Curriculum(1.05, 1.5, 5.0, 1000)
    assert c.radius(0) == 1.5 and c.radius(500) == pytest.approx(3.25) and c.radius(1000) == 5.0
    assert c.radius(10**6) == 5.0
    np.testing.assert_allclose(c.radius(np.array([0, 250, 2000])), [1.5, 2.375, 5.0])
    rng = np.random.default_rng(0)
    r_early = np.hypot(*c.sample(2000, rng, 0).T)
    r_late = np.hypot(*c.sample(2000, rng, 1000).T)
    assert r_early.min() >= 1.05 and r_early.max() <= 1.5
    assert r_late.max() <= 5.0 and r_late.max() > 4.5


def test_curriculum_from_the_config_and_the_native_env_follows_it() -> None:
    cfg = _cfg(curriculum=(1.5, 5.0, 4000), n_envs=8)
    c = training_starts(cfg)
    assert isinstance(c, Curriculum) and c == curriculum_of(cfg) and c.n_envs == 8
    assert vec_env_kind(cfg) == "native"
    native = _PursuerVec(8, BatchOptimalEvader, dt=0.05, max_time=20.0)
    native.start_pool = c
    venv = NativeVecEnv(native)
    venv.seed(0)
    obs = venv.reset()
    assert np.hypot(obs[:, 0], obs[:, 1]).max() <= 1.5 + 1e-6
    for _ in range(10):
        venv.step(np.zeros((8, 2)))
    assert native.timesteps == 80
    native.timesteps = 4000
    obs = native.reset_games(np.arange(8))
    assert np.hypot(obs[:, 0], obs[:, 1]).max() > 1.5


def test_curriculum_in_a_single_env_counts_the_run_steps() -> None:
    cfg = _cfg(opponent="random", curriculum=(1.2, 5.0, 100), n_envs=4, vec_env="dummy")
    env = make_single_env(cfg, training_starts(cfg), 0, None)
    assert isinstance(env, StartPool) and env.curriculum is not None
    obs, _ = env.reset(seed=0)
    assert np.hypot(*obs) <= 1.2 + 1e-6
    for _ in range(25):  # 25 steps of this env = 100 steps of the run's 4
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    radii = [np.hypot(*env.reset()[0]) for _ in range(50)]
    assert max(radii) > 1.2


@pytest.mark.parametrize(
    ("curriculum", "match"),
    [
        ((1.0, 5.0, 100), "r0"),
        ((3.0, 2.0, 100), "r0 <= r1"),
        ((1.5, 6.0, 100), "start_radius_max"),
        ((1.5, 5.0, 0), "steps"),
        ((1.5, 5.0), r"\(r0, r1, steps\)"),
    ],
)
def test_curriculum_validation_names_the_culprit(curriculum, match) -> None:
    with pytest.raises(ValueError, match=match):
        _cfg(curriculum=curriculum)


def test_curriculum_excludes_a_start_pool_and_the_open_loop_plans() -> None:
    with pytest.raises(ValueError, match="start_pool"):
        _cfg(curriculum=(1.5, 5.0, 100), start_pool=8)
    with pytest.raises(ValueError, match="open-loop"):
        TrainConfig(role="evader", opponent="open-loop", curriculum=(1.5, 5.0, 100))
    with pytest.raises(ValueError, match="net_arch"):
        _cfg(net_arch=(64, 0))


@pytest.mark.parametrize("text", ["1.5:5", "a:5:100", "1.5:5:1e3", "1:2:3:4"])
def test_parse_curriculum_refuses_malformed_text(text) -> None:
    with pytest.raises(ValueError, match="r0:r1:steps"):
        parse_curriculum(text)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--curriculum", "1.5:5"], "r0:r1:steps"),
        (["--curriculum", "1.5:9:1000"], "start_radius_max"),
        (["--net-arch", "64,x"], "net-arch"),
    ],
)
def test_train_pursuer_cli_refuses_bad_options(tmp_path, capsys, argv, message) -> None:
    with pytest.raises(SystemExit) as err:
        train_pursuer.main(["--evader", "optimal", "--out", str(tmp_path / "run"), *argv])
    assert err.value.code == 2 and message in capsys.readouterr().err


# --- the mirror symmetry (--symmetry) ---------------------------------------------------------------------------

from policies.learned import LearnedPursuer  # noqa: E402
from policies.model_io import load_metadata, save_metadata, validate_metadata  # noqa: E402
from policies.symmetry import SYMMETRIES, fold_state, unfold_wheels  # noqa: E402
from pursuit_env.experiments.training.trainer import base_metadata  # noqa: E402
from pursuit_env.experiments.training.training_envs import MirrorFold  # noqa: E402
from pursuit_env.game.law import feedback_wheel_speeds  # noqa: E402
from pursuit_env.params import GameParams  # noqa: E402


def _random_states(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(1.05**2, 25.0, n))
    phi = rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.sin(phi), r * np.cos(phi)], -1)


@pytest.mark.parametrize("symmetry", SYMMETRIES)
def test_fold_unfold_round_trip(symmetry) -> None:
    q = _random_states(500)
    folded, sx, sy = fold_state(q, symmetry)
    np.testing.assert_array_equal(folded * np.stack([sx, sy], -1), q)
    if symmetry != "none":
        assert (folded[:, 1] >= 0).all()
    if symmetry == "mirror":
        assert (folded[:, 0] >= 0).all()
    u = np.random.default_rng(1).uniform(-1, 1, (500, 2))
    np.testing.assert_array_equal(unfold_wheels(unfold_wheels(u, sx, sy), sx, sy), u)
    q32 = q.astype(np.float32)
    assert fold_state(q32, symmetry)[0].dtype == np.float32 and fold_state(q32[0], symmetry)[0].shape == (2,)
    assert unfold_wheels(u[0], sx[0], sy[0]).shape == (2,)


def test_unfold_negates_for_the_back_and_swaps_for_the_left() -> None:
    _, sx, sy = fold_state(np.array([[1.0, 2.0], [1.0, -2.0], [-1.0, 2.0], [-1.0, -2.0]]), "mirror")
    u = np.tile([0.3, 0.9], (4, 1))
    np.testing.assert_array_equal(unfold_wheels(u, sx, sy), [[0.3, 0.9], [-0.3, -0.9], [0.9, 0.3], [-0.9, -0.3]])
    with pytest.raises(ValueError, match="symmetry must be one of"):
        fold_state(np.zeros(2), "left-right")
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        fold_state(np.zeros(3))


@pytest.mark.parametrize("symmetry", ["front-back", "mirror"])
@pytest.mark.parametrize("dt", [0.05, 0.01])
def test_the_law_is_exactly_symmetric_so_the_fold_loses_nothing(symmetry, dt) -> None:
    p = GameParams()
    q = _random_states(4000, seed=2)
    folded, sx, sy = fold_state(q, symmetry)
    np.testing.assert_allclose(
        unfold_wheels(feedback_wheel_speeds(folded, p, dt), sx, sy), feedback_wheel_speeds(q, p, dt), atol=1e-12
    )


def test_symmetry_option_validation(tmp_path, capsys) -> None:
    assert _cfg().symmetry == "none" and _cfg(symmetry="mirror").symmetry == "mirror"
    with pytest.raises(ValueError, match="symmetry must be one of"):
        _cfg(symmetry="left-right")
    with pytest.raises(ValueError, match="pursuer"):
        TrainConfig(role="evader", opponent="feedback", symmetry="mirror")
    with pytest.raises(SystemExit) as err:
        train_pursuer.main(["--evader", "optimal", "--out", str(tmp_path / "run"), "--symmetry", "flip"])
    assert err.value.code == 2 and "--symmetry" in capsys.readouterr().err


def test_native_env_folds_observations_and_unfolds_actions() -> None:
    def env(symmetry: str) -> NativeVecEnv:
        native = _PursuerVec(8, BatchOptimalEvader, dt=0.05, max_time=20.0)
        venv = NativeVecEnv(native, symmetry)
        venv.seed(3)
        return venv

    folded_env, raw_env = env("mirror"), env("none")
    obs, raw = folded_env.reset(), raw_env.reset()
    rng = np.random.default_rng(4)
    for _ in range(30):
        np.testing.assert_array_equal(obs, fold_state(raw, "mirror")[0])
        assert (obs >= 0).all()
        a = rng.uniform(-1, 1, (8, 2))
        _, sx, sy = fold_state(raw, "mirror")
        obs, r1, d1, i1 = folded_env.step(a)
        raw, r2, d2, i2 = raw_env.step(unfold_wheels(a, sx, sy))
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for info, raw_info in zip(i1, i2, strict=True):
            if "terminal_observation" in info:
                np.testing.assert_array_equal(
                    info["terminal_observation"], fold_state(raw_info["terminal_observation"], "mirror")[0]
                )


def test_single_env_path_folds_too() -> None:
    cfg = _cfg(opponent="random", vec_env="dummy", symmetry="front-back", n_envs=1)
    env = make_single_env(cfg, None, 0, None)
    assert isinstance(env, MirrorFold)
    obs, _ = env.reset(seed=0, options={"start": np.array([1.0, -3.0])})
    np.testing.assert_allclose(obs, [1.0, 3.0], atol=1e-5)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        assert obs[1] >= 0


def _meta(**kw) -> dict:
    return base_metadata(_cfg(**kw))


def test_metadata_records_symmetry_and_curriculum_and_round_trips(tmp_path) -> None:
    meta = _meta(symmetry="mirror", curriculum=(1.5, 5.0, 1000))
    assert meta["symmetry"] == "mirror"
    assert meta["start_distribution"]["kind"] == "curriculum"
    assert meta["start_distribution"]["curriculum"] == {"r0": 1.5, "r1": 5.0, "steps": 1000}
    assert _meta()["symmetry"] == "none" and "curriculum" not in _meta()["start_distribution"]
    save_metadata(tmp_path / "m", meta)
    back = load_metadata(tmp_path / "m")
    assert back["symmetry"] == "mirror" and back["start_distribution"]["curriculum"]["steps"] == 1000
    old = {k: v for k, v in meta.items() if k != "symmetry"}  # a model from before the option
    assert LearnedPursuer(model=object(), metadata=old).symmetry == "none"
    stamped = {**meta, "format": "pursuit-env-learned-policy"}
    with pytest.raises(ValueError, match="'symmetry' must be one of"):
        validate_metadata({**stamped, "symmetry": "flip"})
    with pytest.raises(ValueError, match="role is 'evader'"):
        validate_metadata({**stamped, "role": "evader", "observation": meta["observation"]})


class _FakeModel:
    """predict(obs) = a fixed, non-symmetric function of the observation (any network)."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def predict(self, obs, deterministic=True):
        self.seen.append(np.array(obs))
        x, y = float(obs[0]), float(obs[1])
        return np.array([np.tanh(x - 0.3 * y), np.tanh(0.5 * x * y + 0.2)], dtype=np.float32), None


@pytest.mark.parametrize("symmetry", ["front-back", "mirror"])
def test_learned_pursuer_applies_the_fold(symmetry) -> None:
    p = GameParams()
    model = _FakeModel()
    pol = LearnedPursuer(model=model, metadata=_meta(symmetry=symmetry))
    pol.reset(p, np.random.default_rng(0), 0.05)
    for x, y in _random_states(50, seed=5):
        base = pol.act(np.array([abs(x), abs(y)], dtype=np.float32))
        np.testing.assert_allclose(pol.act(np.array([abs(x), -abs(y)], dtype=np.float32)), -base)
        q_left = np.array([-abs(x), abs(y)], dtype=np.float32)
        left = pol.act(q_left)
        np.testing.assert_allclose(left, base[::-1] if symmetry == "mirror" else model.predict(q_left)[0])
    seen = np.array(model.seen)
    assert (seen[:, 1] >= 0).all()
    plain = LearnedPursuer(model=_FakeModel(), metadata=_meta())
    plain.reset(p, np.random.default_rng(0), 0.05)
    q = np.array([-1.0, -2.0], dtype=np.float32)
    np.testing.assert_allclose(plain.act(q), _FakeModel().predict(q)[0], rtol=1e-6)


# --- the bearings pursuer (--pursuer-obs bearings) --------------------------------------------------------------


def test_bearings_config_validation_names_the_culprit() -> None:
    with pytest.raises(ValueError, match="pursuer_obs must be one of"):
        _cfg(pursuer_obs="pixels")
    with pytest.raises(ValueError, match="camera must be one of"):
        _cfg(pursuer_obs="bearings", camera="fisheye")
    with pytest.raises(ValueError, match="pixel_noise"):
        _cfg(pursuer_obs="bearings", pixel_noise=-1.0)
    with pytest.raises(ValueError, match="bearings pursuer trains with 'none'"):
        _cfg(pursuer_obs="bearings", symmetry="mirror")
    with pytest.raises(ValueError, match="not an evader's"):
        TrainConfig(role="evader", opponent="feedback", pursuer_obs="bearings", progress=False)


def test_the_native_env_and_the_single_env_give_the_bearings_layout() -> None:
    from pursuit_env.envs import spaces as sp
    from pursuit_env.experiments.training.training_envs import make_vec_env

    cfg = _cfg(pursuer_obs="bearings", camera="omnidirectional", pixel_noise=0.5, n_envs=2)
    assert vec_env_kind(cfg) == "native"
    venv = make_vec_env(cfg, None, None)
    assert venv.observation_space == sp.bearings_space(9) and venv.reset().shape == (2, 27)
    single = make_single_env(cfg, None, 0, None)
    assert single.observation_space == sp.bearings_space(9)
    assert single.unwrapped.world.camera.__class__.__name__ == "OmnidirectionalCamera"
    meta = base_metadata(cfg)
    assert (meta["pursuer_obs"], meta["camera"], meta["pixel_noise"]) == ("bearings", "omnidirectional", 0.5)
    assert meta["observation"]["kind"] == "pursuer-bearings" and "pursuer_obs" not in base_metadata(_cfg())


def test_a_bearings_pursuer_trains_and_plays_from_disk_as_trained(tmp_path) -> None:
    """A short run of the recipe's command: the saved model observes the bearings through its camera, and
    `model:PATH` replays the trainer's final evaluation to the digit (rendered frames, detected markers)."""
    import json

    from policies import OptimalEvader
    from policies.registry import make_pursuer
    from pursuit_env.experiments.training.evaluation import evaluate, summarize

    out = tmp_path / "run"
    argv = ["--evader", "optimal", "--shaping", "value", "--pursuer-obs", "bearings", "--camera", "omnidirectional"]
    argv += ["--pixel-noise", "0.5", "--timesteps", "512", "--n-envs", "2", "--eval-starts", "2", "--max-time", "2"]
    assert train_pursuer.main([*argv, "--out", str(out), "--no-progress", "--no-tensorboard", "--verbose", "0"]) == 0
    meta = load_metadata(out / "model")
    assert meta["pursuer_obs"] == "bearings" and meta["camera"] == "omnidirectional" and meta["vec_env"] == "native"
    pursuer = make_pursuer(f"model:{out}")
    assert pursuer.observation_kind == "bearings" and pursuer.camera == "omnidirectional"
    final = meta["final_evaluation"]
    replay = evaluate(
        lambda: (make_pursuer(f"model:{out}"), OptimalEvader()),
        np.array([r["start"] for r in final["per_start"]]),
        GameParams(),
        final["dt"],
        meta["max_time"],
        final["eval_seed"],
    )
    # NaN regrets (nothing captured by a model this young) compare equal as JSON
    replayed = json.dumps(summarize(replay, meta["max_time"]), sort_keys=True)
    assert replayed == json.dumps(final["summary"], sort_keys=True)


# --- self-play, warm starts, the evaluation opponent ------------------------------------------------------------


def test_self_play_trains_in_alternation_and_measures_each_round(tmp_path) -> None:
    """One round at a tiny budget: P0 (vs random), E1 (vs P0, native env with the batched P0), P1 (vs the
    mixture {E1}, warm-started from P0); the record holds every measurement and the table every round."""
    import json

    from pursuit_env.experiments.training import self_play

    out = tmp_path / "sp"
    argv = ["--rounds", "1", "--pursuer-steps", "256", "--evader-steps", "256", "--n-envs", "2"]
    assert self_play.main([*argv, "--eval-starts", "2", "--out", str(out)]) == 0
    record = json.loads((out / "self_play.json").read_text())
    assert [r["round"] for r in record["rounds"]] == [0, 1]
    r1 = record["rounds"][1]
    for key in ("evader_vs_law", "evader_vs_previous_pursuer", "pursuer_vs_optimal", "pursuer_vs_evader"):
        assert r1[key]["n"] == 2
    # the law catches every evader within the value (up to the time step): V - survival >= 0
    assert r1["evader_vs_law"]["captured"] == 2 and r1["evader_vs_law"]["mean_survival_minus_value"] < 0.06
    p1, e1 = load_metadata(out / "round-1" / "pursuer"), load_metadata(out / "round-1" / "evader")
    assert p1["vec_env"] == e1["vec_env"] == "native"
    assert p1["evader"] == f"models:{out / 'round-1' / 'evader'}" and p1["eval_opponent"] == "optimal"
    assert p1["init_model"] == str(out / "round-0" / "pursuer" / "model")
    assert e1["pursuer"] == f"model:{out / 'round-0' / 'pursuer'}"
    table = (out / "self_play.md").read_text()
    assert table.count("\n") == 4 and "| 1 |" in table


def test_a_warm_start_copies_the_weights_and_refuses_another_network(tmp_path) -> None:
    from policies.model_io import load_policy
    from pursuit_env.experiments.training.trainer import train

    first = train(_cfg(total_timesteps=256, n_envs=2, n_eval_starts=1, max_time=2.0, out=str(tmp_path / "a")))
    cfg = _cfg(total_timesteps=64, n_envs=2, n_eval_starts=1, max_time=2.0, learning_rate=1e-12)
    again = train(replace(cfg, init_model=str(first.model_path), out=str(tmp_path / "b")))
    a, b = load_policy(first.model_path).state_dict(), load_policy(again.model_path).state_dict()
    assert all(np.allclose(a[k].numpy(), b[k].numpy(), atol=1e-5) for k in a)
    with pytest.raises(ValueError, match="net_arch"):
        train(replace(cfg, net_arch=(32,), init_model=str(first.model_path), out=str(tmp_path / "c")))


def test_learning_curves_read_the_runs_evaluations_and_plot_them(tmp_path, capsys) -> None:
    from pursuit_env.experiments.studies import learning_curves

    run = tmp_path / "run"
    argv = ["--evader", "optimal", "--timesteps", "512", "--n-envs", "2", "--eval-freq", "256", "--eval-starts", "2"]
    assert train_pursuer.main([*argv, "--max-time", "2", "--out", str(run), "--no-progress", "--verbose", "0"]) == 0
    curve = learning_curves.run_curve(run)
    meta = load_metadata(run / "model")
    steps = [p["timesteps"] for p in curve["points"]]
    assert len(steps) >= 2 and steps == sorted(steps) and steps[-1] == meta["num_timesteps"]
    assert steps[:-1] == [e["timesteps"] for e in meta["evaluations"]]
    final = meta["final_evaluation"]["summary"]
    assert curve["points"][-1]["captured"] == final["captured"] / final["n"]
    out = tmp_path / "curves.png"
    assert learning_curves.main([str(run), "--out", str(out)]) == 0
    assert out.stat().st_size > 1000 and f"| state | {steps[-1]} |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        learning_curves.main([str(tmp_path / "missing")])


def test_entropy_coefficient_and_reward_normalization_options(tmp_path) -> None:
    for bad, match in [("auto", "SAC's"), ("auto_x", "auto_X"), (-1.0, "non-negative"), (float("nan"), "non-negative")]:
        with pytest.raises(ValueError, match=match):
            _cfg(ent_coef=bad, algo="sac" if bad == "auto_x" else "ppo")
    with pytest.raises(ValueError, match="TD3"):
        _cfg(algo="td3", ent_coef=0.1)
    from pursuit_env.experiments.training.trainer import make_model
    from pursuit_env.experiments.training.training_envs import make_vec_env

    cfg = _cfg(algo="sac", ent_coef="auto_0.01", normalize_reward=True, n_envs=2, tensorboard=False)
    venv = make_vec_env(cfg, None, None)
    assert type(venv).__name__ == "VecNormalize" and venv.norm_reward and not venv.norm_obs
    model = make_model(cfg, venv, None)
    assert float(model.log_ent_coef.exp().item()) == pytest.approx(0.01)
    ppo = make_model(_cfg(ent_coef=0.003, target_kl=0.05, n_envs=2), make_vec_env(_cfg(n_envs=2), None, None), None)
    assert ppo.ent_coef == 0.003 and ppo.target_kl == 0.05
    with pytest.raises(ValueError, match="features 'cnn' is the strip pursuer's"):
        _cfg(features="cnn")
    with pytest.raises(ValueError, match="features 'cnn'"):
        _cfg(features="cnn", pursuer_obs="strip", algo="sac")
    with pytest.raises(ValueError, match="features must be one of"):
        _cfg(features="resnet")
    cnn_cfg = _cfg(features="cnn", pursuer_obs="strip", n_envs=2)
    cnn = make_model(cnn_cfg, make_vec_env(cnn_cfg, None, None), None)
    assert type(cnn.policy.features_extractor).__name__ == "StripCNN"
    with pytest.raises(ValueError, match="target_kl is PPO's"):
        _cfg(algo="sac", target_kl=0.05)
    with pytest.raises(ValueError, match="positive"):
        _cfg(target_kl=0.0)
    meta = base_metadata(cfg)
    assert meta["ent_coef"] == "auto_0.01" and meta["normalize_reward"] is True
