"""Self-play (issue 16, part 3): a learned pursuer and a learned evader trained in alternation, a small
fictitious-play league, with each round's exploitability measured against the law and the game value
(`pursuit-env self-play`).

Round 0 trains the pursuer P0 from scratch against `RandomEvader` (no knowledge of the law's policy; the value
shaping is the only game knowledge). Round k = 1..R then trains

1. the evader E_k against the latest pursuer P_{k-1} (warm-started from E_{k-1}): a best response;
2. the pursuer P_k against the uniform mixture of every evader so far, E_1..E_k (warm-started from P_{k-1}):
   fictitious play's response to the evaders' empirical mixture (`policies.batched_learned.BatchLearnedEvader`).

Both train in the native vector env (state observations, value shaping; the pursuers with the mirror fold of
`policies.symmetry` unless ``--symmetry none``). Each round is measured on the same
held-out starts with `simulate`:

* the pursuer's exploitability: P_k against `OptimalEvader`, which guarantees the value V against every
  pursuer, so P_k's mean regret (capture time - V) is how much of the game it gives away (a lower bound on its
  exploitability: a best response to P_k itself could do better still);
* the evader's exploitability: E_k against the Theorem 1 law, which captures every evader within V, so
  V - survival is how much it gives away (again a lower bound);
* what each achieved against its training opponent: E_k against P_{k-1}, P_k against E_k.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pursuit_env.experiments.arguments import add_overwrite, command_parser, positive_int, prepare_output
from pursuit_env.experiments.training.command_line import add_symmetry_argument
from pursuit_env.experiments.training.config import TrainConfig
from pursuit_env.experiments.training.evaluation import evaluate, summarize
from pursuit_env.experiments.training.opponents import build_evader, build_pursuer
from pursuit_env.experiments.training.starts import evaluation_starts
from pursuit_env.experiments.training.trainer import train

SELF_PLAY_OUTPUTS = ["self_play.json", "self_play.md", "round-0", "round-1"]


def _measure(pursuer: str, evader: str, starts: np.ndarray, cfg: TrainConfig) -> dict[str, Any]:
    results = evaluate(
        lambda: (build_pursuer(pursuer), build_evader(evader)),
        starts,
        cfg.params,
        cfg.evaluation_dt,
        cfg.max_time,
        cfg.eval_seed,
    )
    s = summarize(results, cfg.max_time)
    s["mean_survival_minus_value"] = float(np.mean([r["survival"] - r["game_value"] for r in results]))
    return s


def run_self_play(
    rounds: int,
    pursuer_steps: int,
    evader_steps: int,
    out: Path,
    base: TrainConfig,
    log: Any = print,
) -> dict[str, Any]:
    """Run the league (module docstring); returns and writes its record (``out``/self_play.json, .md). The
    pursuers train with ``base``'s options (its ``symmetry`` included), the evaders with the same but no fold."""
    t0 = time.perf_counter()
    starts = evaluation_starts(base)
    pursuer_cfg = replace(base, role="pursuer", total_timesteps=pursuer_steps)
    evader_cfg = replace(base, role="evader", total_timesteps=evader_steps, symmetry="none")
    p_path = out / "round-0" / "pursuer"
    train(replace(pursuer_cfg, opponent="random", eval_opponent="optimal", out=str(p_path)))
    record: dict[str, Any] = {"rounds": [], "config": _config_record(base, rounds, pursuer_steps, evader_steps)}
    p0 = _measure(f"model:{p_path}", "optimal", starts, base)
    record["rounds"].append({"round": 0, "pursuer": str(p_path), "pursuer_vs_optimal": p0})
    log(f"[round 0] P0 vs optimal: {_line(p0)}")
    evaders: list[Path] = []
    for k in range(1, rounds + 1):
        e_path = out / f"round-{k}" / "evader"
        init_e = str(evaders[-1] / "model") if evaders else None
        train(replace(evader_cfg, opponent=f"model:{p_path}", init_model=init_e, out=str(e_path)))
        evaders.append(e_path)
        mixture = "models:" + ",".join(str(e) for e in evaders)
        new_p = out / f"round-{k}" / "pursuer"
        train(
            replace(
                pursuer_cfg,
                opponent=mixture,
                eval_opponent="optimal",
                init_model=str(p_path / "model"),
                out=str(new_p),
            )
        )
        row = {
            "round": k,
            "evader": str(e_path),
            "pursuer": str(new_p),
            "evader_vs_law": _measure("feedback", f"model:{e_path}", starts, base),
            "evader_vs_previous_pursuer": _measure(f"model:{p_path}", f"model:{e_path}", starts, base),
            "pursuer_vs_optimal": _measure(f"model:{new_p}", "optimal", starts, base),
            "pursuer_vs_evader": _measure(f"model:{new_p}", f"model:{e_path}", starts, base),
        }
        record["rounds"].append(row)
        log(
            f"[round {k}] E{k} vs law: {_line(row['evader_vs_law'])}; E{k} vs P{k - 1}: "
            f"{_line(row['evader_vs_previous_pursuer'])}; P{k} vs optimal: {_line(row['pursuer_vs_optimal'])}"
        )
        p_path = new_p
    record["wall_time_s"] = round(time.perf_counter() - t0, 1)
    (out / "self_play.json").write_text(json.dumps(record, indent=2) + "\n")
    (out / "self_play.md").write_text(self_play_table(record))
    return record


def _config_record(base: TrainConfig, rounds: int, pursuer_steps: int, evader_steps: int) -> dict[str, Any]:
    return {
        "rounds": rounds,
        "pursuer_steps": pursuer_steps,
        "evader_steps": evader_steps,
        "algo": base.algo,
        "n_envs": base.n_envs,
        "dt": base.dt,
        "max_time": base.max_time,
        "shaping": base.shaping,
        "seed": base.seed,
        "symmetry": base.symmetry,
        "eval_starts": base.n_eval_starts,
        "eval_seed": base.eval_seed,
    }


def _line(s: dict[str, Any]) -> str:
    regret = "-" if math.isnan(s["mean_regret"]) else f"{s['mean_regret']:+.3f} s"
    stretch = s["mean_survival_minus_value"]
    return f"captured {s['captured']}/{s['n']}, mean regret {regret}, survival - V {stretch:+.3f} s"


def _pct(x: float, value: float) -> str:
    return "-" if math.isnan(x) else f"{x:+.3f} s ({100 * x / value:+.1f} %)"


def self_play_table(record: dict[str, Any]) -> str:
    """The rounds as Markdown: each pursuer's regret against the optimal evader, each evader's shortfall
    against the law, and what each achieved against its training opponent (% of the mean value)."""
    lines = [
        "| round | P_k vs optimal: captured | P_k vs optimal: mean regret | E_k vs law: V - survival "
        "| E_k vs P_{k-1}: survival - V | P_k vs E_k: captured | P_k vs E_k: mean regret |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in record["rounds"]:
        p = row["pursuer_vs_optimal"]
        value = p["mean_value"]
        cells = [str(row["round"]), f"{p['captured']}/{p['n']}", _pct(p["mean_regret"], value)]
        if row["round"] == 0:
            cells += ["-", "-", "-", "-"]
        else:
            e_law, e_prev, pe = row["evader_vs_law"], row["evader_vs_previous_pursuer"], row["pursuer_vs_evader"]
            cells += [
                _pct(-e_law["mean_survival_minus_value"], value),
                _pct(e_prev["mean_survival_minus_value"], value),
                f"{pe['captured']}/{pe['n']}",
                _pct(pe["mean_regret"], value),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env self-play", __doc__)
    parser.add_argument("--rounds", type=positive_int, default=3, help="rounds after P0 (an evader and a pursuer each)")
    parser.add_argument("--pursuer-steps", type=positive_int, default=100_000, help="training steps per pursuer")
    parser.add_argument("--evader-steps", type=positive_int, default=100_000, help="training steps per evader")
    parser.add_argument("--n-envs", type=positive_int, default=8, help="games of the native vector env")
    parser.add_argument("--eval-starts", type=positive_int, default=20, help="held-out starts of every measurement")
    parser.add_argument("--seed", type=int, default=0, help="seed of every run")
    add_symmetry_argument(parser, default="mirror")  # the pursuers' fold: the recipe of docs/learned.md
    parser.add_argument("--out", default="runs/self-play", help="output folder: round-k/{evader,pursuer}, self_play.*")
    add_overwrite(parser)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    prepare_output(parser, args.out, args.overwrite, SELF_PLAY_OUTPUTS)
    base = TrainConfig(
        role="pursuer",
        opponent="random",
        n_envs=args.n_envs,
        seed=args.seed,
        symmetry=args.symmetry,
        shaping="value",
        vec_env="native",
        n_eval_starts=args.eval_starts,
        progress=False,
        verbose=0,
        tensorboard=True,
    )
    try:
        record = run_self_play(args.rounds, args.pursuer_steps, args.evader_steps, Path(args.out), base)
    except ValueError as err:
        parser.exit(2, f"pursuit-env self-play: error: {err}\n")
    print(self_play_table(record), end="")
    print(f"wrote {args.out}/self_play.json and self_play.md ({record['wall_time_s']:.0f} s)")
    return 0


__all__ = ["main", "run_self_play", "self_play_table"]

if __name__ == "__main__":
    raise SystemExit(main())
