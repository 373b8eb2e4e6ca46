"""Evaluation on held-out starts with `simulate`: capture time and regret against the game value."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from policies.learned import LearnedEvader, LearnedPursuer
from pursuit_env.envs.simulate import simulate
from pursuit_env.experiments.training.config import TrainConfig
from pursuit_env.experiments.training.opponents import build_evader, build_pursuer
from pursuit_env.game.value import game_value
from pursuit_env.params import GameParams
from pursuit_env.sensing import REFERENCE_NOISE

# --- evaluation -------------------------------------------------------------------------------------------------


def evaluate(
    make_pair: Callable[[], tuple[Any, Any]],
    starts: np.ndarray,
    params: GameParams,
    dt: float,
    max_time: float,
    seed: int = 0,
    sensing: str = "ideal",
) -> list[dict[str, Any]]:
    """Play ``make_pair() -> (pursuer, evader)`` from every start with `simulate` under ``sensing`` (the ideal
    world with the reference 0.5 px noise, or a preset with its own); per start: the game value, whether it was
    captured, the capture time and the regret (capture time - value; NaN if not captured). The evader's body
    mode is its own (`simulate` reads its ``evader_body``)."""
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    values = np.asarray(game_value(starts[:, 0], starts[:, 1], params), dtype=float)
    out = []
    for i, (start, value) in enumerate(zip(starts, values, strict=True)):
        pursuer, evader = make_pair()
        ep = simulate(
            pursuer,
            evader,
            start,
            params=params,
            dt=dt,
            max_time=max_time,
            seed=seed + i,
            sensing=sensing,
            noise=REFERENCE_NOISE if sensing == "ideal" else None,
        )
        tc = float(ep.capture_time) if ep.captured else math.nan
        out.append(
            {
                "start": [float(start[0]), float(start[1])],
                "game_value": float(value),
                "captured": bool(ep.captured),
                "capture_time": tc,
                "regret": tc - float(value),
                "survival": float(ep.duration),
            }
        )
    return out


def summarize(results: Sequence[dict[str, Any]], max_time: float) -> dict[str, Any]:
    """Aggregate per-start results: captures, escapes (not captured within max_time), mean / max regret over the
    captured starts, and the mean stretch = survival - value over all starts (a lower bound where escaped)."""
    regrets = np.array([r["regret"] for r in results if r["captured"]], dtype=float)
    stretch = np.array([r["survival"] - r["game_value"] for r in results], dtype=float)
    captured = int(sum(r["captured"] for r in results))
    return {
        "n": len(results),
        "captured": captured,
        "escaped": len(results) - captured,
        "mean_regret": float(regrets.mean()) if regrets.size else math.nan,
        "max_regret": float(regrets.max()) if regrets.size else math.nan,
        "min_regret": float(regrets.min()) if regrets.size else math.nan,
        "mean_stretch": float(stretch.mean()),
        "mean_value": float(np.mean([r["game_value"] for r in results])),
        "max_time": float(max_time),
    }


def learned_policy(model: Any, metadata: dict[str, Any]) -> LearnedEvader | LearnedPursuer:
    """The in-memory model as the policy its role plays in `simulate`."""
    cls = LearnedEvader if metadata["role"] == "evader" else LearnedPursuer
    return cls(model=model, metadata=metadata)


def eval_pair_factory(cfg: TrainConfig, policy: Any, plan_cache: dict | None) -> Callable[[], tuple[Any, Any]]:
    """(pursuer, evader) factory for evaluating ``policy`` against ``cfg``'s evaluation opponent."""
    opponent = cfg.eval_opponent or cfg.opponent
    if cfg.role == "evader":
        return lambda: (build_pursuer(opponent, plan_cache, cfg.trust_model), policy)
    return lambda: (policy, build_evader(opponent, cfg.trust_model))


def _signed(v: float) -> str:
    return "-" if math.isnan(v) else f"{v:+.3f} s"


__all__ = ["eval_pair_factory", "evaluate", "learned_policy", "summarize"]
