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
        """A plain tqdm progress bar (SB3's own needs rich as well)."""

        def __init__(self, total: int) -> None:
            super().__init__()
            self.total = total
            self.bar: Any = None

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit="step", file=sys.stderr, dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return PeriodicEvaluation, TqdmProgress


def progress_mode(enabled: bool) -> str:
    """ "sb3" (tqdm + rich), "tqdm" (plain tqdm callback), or "off"."""
    if not enabled or importlib.util.find_spec("tqdm") is None:
        return "off"
    return "sb3" if importlib.util.find_spec("rich") is not None else "tqdm"


__all__ = ["progress_mode"]
