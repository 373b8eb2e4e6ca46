"""SB3 callbacks of training: the periodic evaluation and a plain tqdm progress bar."""

from __future__ import annotations

import importlib.util
import sys
from typing import Any

from pursuit_env.experiments.training.config import TrainConfig
from pursuit_env.experiments.training.evaluation import (
    _signed,
    eval_pair_factory,
    evaluate,
    learned_policy,
    summarize,
)
from pursuit_env.experiments.training.starts import evaluation_starts

# --- callbacks -------------------------------------------------------------------------------------------------


def _callbacks() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class PeriodicEvaluation(BaseCallback):
        """Every ``eval_freq`` steps: play the held-out starts with `simulate`; log regret vs the game value."""

        def __init__(self, cfg: TrainConfig, metadata: dict[str, Any], plan_cache: dict | None) -> None:
            super().__init__(verbose=cfg.verbose)
            self.cfg, self.meta, self.plan_cache = cfg, metadata, plan_cache
            self.starts = evaluation_starts(cfg)
            self.history: list[dict[str, Any]] = []
            self._next = cfg.eval_freq

        def _on_step(self) -> bool:
            if self.cfg.eval_freq and self.num_timesteps >= self._next:
                self._next += self.cfg.eval_freq
                self.run()
            return True

        def run(self) -> dict[str, Any]:
            policy = learned_policy(self.model, self.meta)
            cfg = self.cfg
            results = evaluate(
                eval_pair_factory(cfg, policy, self.plan_cache),
                self.starts,
                cfg.params,
                cfg.evaluation_dt,
                cfg.max_time,
                cfg.eval_seed,
                cfg.sensing,
            )
            summary = summarize(results, cfg.max_time)
            entry = {"timesteps": int(self.num_timesteps), "summary": summary, "per_start": results}
            self.history.append(entry)
            for key in ("mean_regret", "max_regret", "mean_stretch", "captured"):
                self.logger.record(f"eval/{key}", summary[key])
            if cfg.verbose:
                print(
                    f"[eval {self.num_timesteps}] captured {summary['captured']}/{summary['n']}, mean regret "
                    f"{_signed(summary['mean_regret'])}, mean stretch {_signed(summary['mean_stretch'])}",
                    file=sys.stderr,
                )
            return entry

    class TqdmProgress(BaseCallback):
        """A plain tqdm progress bar whose total is the number of steps SB3 will really take.

        SB3 stops at the first whole rollout (on-policy: n_steps x n_envs steps) or whole round of envs
        (off-policy) at or past ``total_timesteps``, so 5,000 steps of PPO with 8 x 64-step rollouts are 5,120.
        """

        def __init__(self, total: int) -> None:
            super().__init__()
            self.total = total
            self.bar: Any = None

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(total=steps_taken(self.model, self.total), unit="step", file=sys.stderr, dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return PeriodicEvaluation, TqdmProgress


def steps_taken(model: Any, total_timesteps: int) -> int:
    """The environment steps ``model.learn(total_timesteps)`` takes: whole rollouts (on-policy: n_steps per env)
    or whole rounds of the envs (off-policy), the first that reaches ``total_timesteps``."""
    chunk = int(getattr(model, "n_steps", 1)) * int(model.n_envs)
    return -(-int(total_timesteps) // chunk) * chunk


def progress_mode(enabled: bool) -> str:
    """ "tqdm" (our progress bar, whose total is the steps SB3 really takes) or "off" (disabled, or no tqdm).

    SB3's own bar (``progress_bar=True``) shows ``total_timesteps`` and overshoots it by up to a rollout.
    """
    if not enabled or importlib.util.find_spec("tqdm") is None:
        return "off"
    return "tqdm"


__all__ = ["progress_mode", "steps_taken"]
