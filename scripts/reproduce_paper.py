"""Reproduce the paper's Sec. 6 experiments: capture times next to the paper's and the game value.

Usage: ``pursuit-env reproduce [--out results] [--quick]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from policies import FeedbackPursuer, OpenLoopPursuer, OptimalEvader, StraightLineEvader, UnpredictableEvader
from pursuit_env import GameParams, game_value, simulate


@dataclass(frozen=True)
class Experiment:
    key: str
    section: str
    description: str
    start: tuple[float, float]
    paper_time: str


EXPERIMENTS = (
    Experiment("6.1-optimal", "6.1 (Fig. 8)", "feedback pursuer vs optimal evader", (1.08, 0.0), "3.71"),
    Experiment(
        "6.1-open-loop",
        "6.1 (Fig. 9)",
        "open-loop pursuer vs suboptimal evader",
        (1.08, 0.0),
        "not captured by 3.71, distance grew",
    ),
    Experiment(
        "6.2-optimal", "6.2 (Figs. 10-12)", "conventional camera, optimal evader", (1.07, 1.97), "3.51"
    ),
    Experiment(
        "6.2-unpredictable",
        "6.2 (Figs. 13-15)",
        "conventional camera, unpredictable evader",
        (1.07, 1.97),
        "3.46",
    ),
    Experiment(
        "6.3-unpredictable",
        "6.3 (Figs. 16-18)",
        "omnidirectional camera, unpredictable evader",
        (1.5, 0.75),
        "3.42",
    ),
)


def run_experiment(exp: Experiment, params: GameParams, seed: int) -> dict:
    """Run one experiment with the state-feedback law and return its row."""
    if exp.key == "6.1-open-loop":
        pursuer, evader, max_time = OpenLoopPursuer(), StraightLineEvader(np.pi / 2), 3.71
    elif "optimal" in exp.key:
        pursuer, evader, max_time = FeedbackPursuer(), OptimalEvader(), 20.0
    else:
        pursuer, evader, max_time = FeedbackPursuer(), UnpredictableEvader(), 20.0
    ep = simulate(pursuer, evader, exp.start, params=params, seed=seed, max_time=max_time)
    return {
        "experiment": exp,
        "captured": ep.captured,
        "capture_time": ep.capture_time,
        "final_distance": float(ep.distance[-1]),
        "value": float(game_value(*exp.start, params)),
        "episode": ep,
    }


def results_table(rows: list[dict]) -> str:
    lines = [
        "| experiment | set-up | start | paper | ours | game value |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        exp = row["experiment"]
        ours = (
            f"{row['capture_time']:.2f} s"
            if row["captured"]
            else f"not captured, distance {row['final_distance']:.2f} m"
        )
        lines.append(
            f"| {exp.section} | {exp.description} | {exp.start} | {exp.paper_time} | {ours} | {row['value']:.2f} s |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pursuit-env reproduce", description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    params = GameParams()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.perf_counter()
    for i, exp in enumerate(EXPERIMENTS, 1):
        print(f"[{i}/{len(EXPERIMENTS)}] {exp.section}: {exp.description} ...", flush=True)
        rows.append(run_experiment(exp, params, args.seed))
    table = results_table(rows)
    (args.out / "results.md").write_text("# Paper Sec. 6, reproduced\n\n" + table + "\n")
    print(table)
    print(f"wrote {args.out / 'results.md'} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
