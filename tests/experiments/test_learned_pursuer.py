"""The learned state pursuer's training options: the start curriculum and its validation, --net-arch."""

from __future__ import annotations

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
