"""Registries: Gymnasium ids (make, make_vec, check_env on every id) and PettingZoo 1.27's registry."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pettingzoo
import pytest
from gymnasium.utils.env_checker import check_env

import pursuit_env
from pursuit_env.envs import PursuitEvasionEnv
from pursuit_env.envs.vector import EvaderVectorEnv, PursuerVectorEnv
from pursuit_env.registration import GYMNASIUM_IDS, PARALLEL_ID, PARALLEL_V1_ID, register_envs


@pytest.mark.parametrize("env_id", sorted(GYMNASIUM_IDS))
def test_check_env_on_every_registered_id(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "human" mode has no display here
        check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    env.close()


def test_make_after_import() -> None:
    env = gym.make("PursuitEvasion/Evader-v0")
    assert env.unwrapped.pursuer.__class__.__name__ == "FeedbackPursuer"
    assert gym.make("PursuitEvasion/PursuerImage-v0").observation_space.shape == (480, 640, 3)
    assert gym.make("PursuitEvasion/Pursuer-v0").observation_space.shape == (2,)
    assert (
        gym.make("PursuitEvasion/Pursuer-v0", evader="optimal").unwrapped.evader.__class__.__name__ == "OptimalEvader"
    )


def test_make_vec_uses_the_native_vector_env() -> None:
    venv = gym.make_vec("PursuitEvasion/Evader-v0", num_envs=8)
    assert isinstance(venv, EvaderVectorEnv) and venv.num_envs == 8
    assert isinstance(gym.make_vec("PursuitEvasion/Pursuer-v0", num_envs=2), PursuerVectorEnv)
    sync = gym.make_vec("PursuitEvasion/PursuerImage-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = sync.reset(seed=0)
    assert obs.shape == (2, 480, 640, 3)


def test_registration_is_idempotent() -> None:
    n_gym, n_par, n_aec = len(gym.registry), len(pettingzoo.parallel_registry), len(pettingzoo.aec_registry)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # re-registering would warn "Overriding environment"
        register_envs()
        register_envs()
    assert (len(gym.registry), len(pettingzoo.parallel_registry), len(pettingzoo.aec_registry)) == (n_gym, n_par, n_aec)


def test_pettingzoo_registry() -> None:
    par = pettingzoo.make("parallel", PARALLEL_ID, pursuer_obs="state")
    assert isinstance(par, PursuitEvasionEnv)
    obs, _ = par.reset(seed=0)
    assert obs["pursuer_0"].shape == (2,)
    aec = pettingzoo.make("aec", PARALLEL_ID, max_cycles=3)
    aec.reset(seed=0)
    n = 0
    for agent in aec.agent_iter():
        _, _, term, trunc, _ = aec.last()
        aec.step(None if term or trunc else aec.action_space(agent).sample())
        n += 1
    assert n == 2 * 3 + 2  # 3 cycles, then each agent's final dead step


def test_the_v1_ids_are_the_sensing_world_and_v0_is_kept() -> None:
    v1 = gym.make("PursuitEvasion/Evader-v1").unwrapped
    assert v1.action_space.shape == (3,) and v1.observation_space.shape == (11,)
    assert v1.world.sensing.name == "realistic" and v1.pursuer.__class__.__name__ == "VisualPursuer"
    assert v1.pursuer.preset == "robust"  # the realistic world's default pursuer is the one built for it
    v0 = gym.make("PursuitEvasion/Evader-v0").unwrapped
    assert v0.action_space.shape == (2,) and v0.world.sensing.name == "ideal"
    par = pettingzoo.make("parallel", PARALLEL_V1_ID)
    assert par.world.sensing.name == "realistic" and par.action_space("evader_0").shape == (3,)
    assert par.observation_space("pursuer_0").shape == (480, 640, 3)
    assert pettingzoo.make("parallel", PARALLEL_V1_ID, sensing="paper").world.sensing.name == "paper"


def test_evader_v1_resets_and_plays_when_the_initialization_views_show_too_few_markers() -> None:
    """Seed 12: the realistic world's initialization views show 3 markers common to I1 and I2 (occlusion), fewer
    than the trifocal tensor needs. The (trifocal) visual pursuer then plays on bearings; reset and step do not
    raise."""
    env = gym.make("PursuitEvasion/Evader-v1", pursuer="visual-conventional")
    env.reset(seed=12)
    assert "at least 4 markers" in env.unwrapped.pursuer.initialization_failure
    env.action_space.seed(0)
    for _ in range(20):
        env.step(env.action_space.sample())


def test_official_checkers_on_the_v1_pettingzoo_id() -> None:
    from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parallel_api_test(pettingzoo.make("parallel", PARALLEL_V1_ID, max_cycles=40), num_cycles=40)
        api_test(pettingzoo.make("aec", PARALLEL_V1_ID, max_cycles=20), num_cycles=20)
        parallel_seed_test(lambda: pettingzoo.make("parallel", PARALLEL_V1_ID, max_cycles=20), num_cycles=20)


def test_package_exports() -> None:
    assert callable(pursuit_env.parallel_env) and callable(pursuit_env.env) and callable(pursuit_env.raw_env)
    raw = pursuit_env.raw_env(pursuer_obs="state")
    raw.reset(seed=0)
    assert set(raw.possible_agents) == {"pursuer_0", "evader_0"}
    assert np.isfinite(raw.observe("evader_0")).all()


def _doc_examples() -> list[str]:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "envs.md").read_text()
    return [block.split("```", 1)[0] for block in text.split("```python\n")[1:]]


@pytest.mark.parametrize("index", [0, 1, 2, 3, 4, pytest.param(5, marks=pytest.mark.slow), 6])  # 5 trains PPO
def test_docs_examples_run(index: int, tmp_path, monkeypatch) -> None:
    """Every example of docs/envs.md runs as printed (the README copies them); 0 is the TorchRL one."""
    blocks = _doc_examples()
    assert len(blocks) == 7
    if "stable_baselines3" in blocks[index]:
        pytest.importorskip("stable_baselines3")
    if "torchrl" in blocks[index]:
        pytest.importorskip("torchrl")
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(compile(blocks[index], f"docs/envs.md example {index}", "exec"), {})
