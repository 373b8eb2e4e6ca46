"""Learning curves of learned pursuers (issue 16): held-out capture rate and mean regret against training steps,
read from each run's metadata (``model.json``: its periodic evaluations and the final one), as one PNG and a
Markdown table (`pursuit-env study learning-curves`).

The regret is the trainer's: capture time - game value on the run's held-out starts against its evaluation
opponent, as a percentage of their mean value; the captured fraction is over the same starts. A run without
periodic evaluations gives one point (its final evaluation).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from policies.model_io import load_metadata
from pursuit_env.experiments.arguments import command_parser


def run_curve(path: str | Path) -> dict[str, Any]:
    """One run's curve: label, observation, opponent and the points (steps, captured fraction, regret %)."""
    meta = load_metadata(path)
    final = meta.get("final_evaluation")
    if not isinstance(final, dict) or "summary" not in final:
        raise ValueError(f"{path}: the metadata has no final evaluation (a run of pursuit-env train-*?)")
    last = {"timesteps": meta.get("num_timesteps", final.get("timesteps")), **final["summary"]}
    rows = [*meta.get("evaluations", []), last]
    points = []
    for r in rows:
        regret = float(r["mean_regret"])
        points.append(
            {
                "timesteps": int(r["timesteps"]),
                "captured": float(r["captured"]) / float(r["n"]),
                "regret_pct": 100.0 * regret / float(r["mean_value"]) if math.isfinite(regret) else math.nan,
            }
        )
    return {
        "run": str(path),
        "observation": meta.get("pursuer_obs", "state") if meta["role"] == "pursuer" else "evader",
        "opponent": meta.get("eval_opponent") or meta.get("evader") or meta.get("pursuer"),
        "points": points,
    }


def curves_table(curves: Sequence[dict[str, Any]]) -> str:
    lines = ["| run | observation | steps | captured | mean regret (% of value) |", "|---|---|---:|---:|---:|"]
    for c in curves:
        for p in c["points"]:
            regret = "-" if math.isnan(p["regret_pct"]) else f"{p['regret_pct']:+.2f} %"
            lines.append(
                f"| {c['run']} | {c['observation']} | {p['timesteps']} | {100 * p['captured']:.0f} % | {regret} |"
            )
    return "\n".join(lines) + "\n"


def plot_curves(curves: Sequence[dict[str, Any]], out: Path, bars: Sequence[float] = ()) -> None:
    """Two panels: regret % (log scale) and the captured fraction against training steps; ``bars`` are
    horizontal lines of the regret targets."""
    from pursuit_env.experiments.reproduce.plotting import _pyplot

    plt = _pyplot()
    fig, (ax_r, ax_c) = plt.subplots(1, 2, figsize=(11, 4))
    for c in curves:
        steps = [p["timesteps"] for p in c["points"]]
        label = f"{Path(c['run']).name} ({c['observation']})"
        ax_r.plot(steps, [p["regret_pct"] for p in c["points"]], "o-", label=label)
        ax_c.plot(steps, [100 * p["captured"] for p in c["points"]], "o-", label=label)
    for b in bars:
        ax_r.axhline(b, color="grey", linestyle="--", linewidth=0.8)
    ax_r.set_yscale("log")
    ax_r.set_xlabel("training steps")
    ax_r.set_ylabel("mean regret, % of the game value")
    ax_c.set_xlabel("training steps")
    ax_c.set_ylabel("captured, % of held-out starts")
    ax_c.set_ylim(0, 105)
    ax_r.legend(fontsize=7)
    ax_r.grid(True, which="both", alpha=0.3)
    ax_c.grid(True, alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env study learning-curves", __doc__)
    parser.add_argument("runs", nargs="+", help="training output folders (or model paths)")
    parser.add_argument("--out", default="docs/img/learned_curves.png", help="the PNG to write")
    parser.add_argument(
        "--bars", type=float, nargs="*", default=[3.0, 10.0, 20.0], help="regret targets (%%) drawn as lines"
    )
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        curves = [run_curve(r) for r in args.runs]
    except (OSError, ValueError) as err:
        parser.exit(2, f"pursuit-env study learning-curves: error: {err}\n")
    plot_curves(curves, Path(args.out), args.bars)
    print(curves_table(curves), end="")
    print(f"wrote {args.out}")
    return 0


__all__ = ["curves_table", "main", "plot_curves", "run_curve"]

if __name__ == "__main__":
    raise SystemExit(main())
