"""The SB3 `VecEnv` adapter of the native numpy vector envs (same-step autoreset, start pools, curricula)."""

from __future__ import annotations

from typing import Any

import numpy as np

from policies.symmetry import check_symmetry, fold_state, unfold_wheels
from pursuit_env.envs.vector import EvaderVectorEnv, PursuerVectorEnv
from pursuit_env.experiments.training.starts import Curriculum

# --- vectorized envs for SB3 ------------------------------------------------------------------------------------


class _SameStepMixin:
    """Adds a start pool or a `Curriculum` (at ``timesteps``, the steps of all games so far, which the adapter
    counts) to the native vector envs (vector.py); their `reset_games` is SB3's same-step reset."""

    start_pool: np.ndarray | Curriculum | None = None
    timesteps: int = 0

    def _starts(self, n: int, override: np.ndarray | None) -> np.ndarray:
        if override is None and self.start is None and self.start_pool is not None:
            if isinstance(self.start_pool, Curriculum):
                return self.start_pool.sample(n, self.rng, self.timesteps)
            return self.start_pool[self.rng.integers(len(self.start_pool), size=n)].copy()
        return super()._starts(n, override)


class _EvaderVec(_SameStepMixin, EvaderVectorEnv):
    pass


class _PursuerVec(_SameStepMixin, PursuerVectorEnv):
    pass


def _sb3_vec_env_base() -> type:
    from stable_baselines3.common.vec_env import VecEnv

    return VecEnv


class NativeVecEnv(_sb3_vec_env_base()):
    """SB3 `VecEnv` over the native numpy vector env, converting Gymnasium's NEXT_STEP autoreset into SB3's
    same-step one (the terminal observation goes to ``infos[i]["terminal_observation"]``).

    ``symmetry`` (a pursuer's, `policies.symmetry`): the agent sees the folded reduced states (also the terminal
    ones) and its wheel speeds are unfolded with the signs of the states it saw, before the env steps."""

    def __init__(self, env: _EvaderVec | _PursuerVec, symmetry: str = "none") -> None:
        check_symmetry(symmetry)
        if symmetry != "none" and not isinstance(env, PursuerVectorEnv):
            raise ValueError(f"symmetry {symmetry!r} folds a pursuer's reduced state; this env is {type(env).__name__}")
        self.env = env
        self.symmetry = symmetry
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None
        self._signs: tuple[np.ndarray, np.ndarray] | None = None

    def _fold(self, obs: np.ndarray) -> np.ndarray:
        """The observations the agent sees (the folded ones), keeping the signs for the actions' unfold."""
        if self.symmetry == "none":
            return obs
        folded, sx, sy = fold_state(obs, self.symmetry)
        self._signs = (sx, sy)
        return folded

    def reset(self) -> np.ndarray:
        seed = self._seeds[0]
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return self._fold(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=float)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        low, high = self.action_space.low, self.action_space.high
        actions = np.clip(self._actions, low, high)
        if self.symmetry != "none":
            if self._signs is None:
                raise RuntimeError("NativeVecEnv: step before reset")
            actions = unfold_wheels(actions, *self._signs)
        obs, reward, term, trunc, info = self.env.step(actions)
        self.env.timesteps += self.num_envs
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if np.any(done):
            idx = np.flatnonzero(done)
            terminal = obs[idx].copy() if self.symmetry == "none" else fold_state(obs[idx], self.symmetry)[0]
            obs = self.env.reset_games(idx)
            for j, i in enumerate(idx):
                infos[i]["terminal_observation"] = terminal[j]
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                infos[i]["captured"] = bool(term[i])
        return self._fold(obs), reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        return [getattr(self.env, method_name)(*args, **kwargs)] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


__all__ = ["NativeVecEnv"]
