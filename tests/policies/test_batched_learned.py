"""The batched learned opponents of the native vector env: the same actions as the scalar learned policies."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from policies.batched_learned import BatchLearnedEvader, BatchLearnedPursuer  # noqa: E402
from policies.learned import LearnedEvader, LearnedPursuer, export_policy  # noqa: E402
from pursuit_env.game.engine import BatchGame, evader_observation  # noqa: E402
from pursuit_env.params import GameParams  # noqa: E402
from tests.policies.test_learned import MAX_TIME, model_metadata, sb3_model  # noqa: E402


def _games(n: int, seed: int) -> BatchGame:
    rng = np.random.default_rng(seed)
    games = BatchGame(n, GameParams(), 0.05, MAX_TIME)
    r, a = rng.uniform(1.2, 4.0, n), rng.uniform(-np.pi, np.pi, n)
    games.reset_games(np.arange(n), np.column_stack([r * np.sin(a), r * np.cos(a)]))
    for _ in range(5):
        games.advance(rng.uniform(-1, 1, (n, 2)), rng.uniform(-0.3, 0.3, (n, 2)))
    return games


def _evader(seed: int) -> LearnedEvader:
    return LearnedEvader(model=sb3_model("ppo", "evader", seed=seed), metadata=model_metadata("evader", "ppo"))


def test_the_batched_evader_acts_as_the_learned_evader_game_by_game() -> None:
    params, games = GameParams(), _games(12, 0)
    scalar = _evader(1)
    scalar.reset(params, np.random.default_rng(0), 0.05)
    batch = BatchLearnedEvader(scalar)
    batch.reset(params, np.random.default_rng(0), 0.05, 12)
    batch.reset_games(np.arange(12))
    v = batch.act(games)
    for i in range(12):
        obs = evader_observation(games.pose[i], games.evader[i], float(games.t[i]), games.last_u[i], 0.05)
        np.testing.assert_allclose(v[i], scalar.act(obs), rtol=1e-5, atol=1e-6)
    assert np.all(np.hypot(v[:, 0], v[:, 1]) <= params.v_evader * (1 + 1e-12))


def test_a_mixture_draws_one_member_per_game_from_the_generator() -> None:
    params, games = GameParams(), _games(40, 1)
    members = [_evader(1), _evader(2)]
    batch = BatchLearnedEvader(members)
    batch.reset(params, np.random.default_rng(3), 0.05, 40)
    batch.reset_games(np.arange(40))
    assert set(batch.member.tolist()) == {0, 1}
    v = batch.act(games)
    for k, member in enumerate(members):
        alone = BatchLearnedEvader(member)
        alone.reset(params, np.random.default_rng(0), 0.05, 40)
        rows = batch.member == k
        np.testing.assert_allclose(v[rows], alone.act(games)[rows], rtol=1e-6)
    again = BatchLearnedEvader(members)
    again.reset(params, np.random.default_rng(3), 0.05, 40)
    again.reset_games(np.arange(40))
    np.testing.assert_array_equal(again.member, batch.member)


@pytest.mark.parametrize("symmetry", ["none", "mirror"])
def test_the_batched_pursuer_acts_as_the_learned_pursuer(symmetry: str) -> None:
    params, games = GameParams(), _games(10, 2)
    meta = {**model_metadata("pursuer", "ppo"), "symmetry": symmetry}
    scalar = LearnedPursuer(model=sb3_model("ppo", "pursuer", seed=4), metadata=meta)
    scalar.reset(params, np.random.default_rng(0), 0.05)
    batch = BatchLearnedPursuer(scalar)
    batch.reset(params, np.random.default_rng(0), 0.05, 10)
    u = batch.act(games)
    for i in range(10):
        np.testing.assert_allclose(u[i], scalar.act(games.q[i]), rtol=1e-5, atol=1e-6)


def test_model_specs_resolve_to_batched_opponents_and_the_native_env(tmp_path) -> None:
    from policies.registry import make_batch_evader, make_batch_pursuer
    from pursuit_env.experiments.training.config import TrainConfig
    from pursuit_env.experiments.training.training_envs import vec_env_kind

    evader_path, pursuer_path = tmp_path / "e", tmp_path / "p"
    export_policy(sb3_model("ppo", "evader", seed=1), evader_path, model_metadata("evader", "ppo"))
    export_policy(sb3_model("ppo", "pursuer", seed=2), pursuer_path, model_metadata("pursuer", "ppo"))
    assert isinstance(make_batch_evader(f"model:{evader_path}"), BatchLearnedEvader)
    assert isinstance(make_batch_pursuer(f"model:{pursuer_path}"), BatchLearnedPursuer)
    pursuer_run = TrainConfig(role="pursuer", opponent=f"model:{evader_path}", progress=False)
    evader_run = TrainConfig(role="evader", opponent=f"model:{pursuer_path}", progress=False)
    assert vec_env_kind(pursuer_run) == vec_env_kind(evader_run) == "native"
    wrong = TrainConfig(role="pursuer", opponent=f"model:{pursuer_path}", progress=False, n_envs=1)
    assert vec_env_kind(wrong) == "dummy"  # a pursuer model is no evader: the single env's loader says so
    with pytest.raises(ValueError, match="LearnedEvader"):
        BatchLearnedEvader([])
    with pytest.raises(ValueError, match="state LearnedPursuer"):
        BatchLearnedPursuer(object())  # type: ignore[arg-type]
