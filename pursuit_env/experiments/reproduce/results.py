"""The results table: each game's outcome, the Markdown table and its notes, results.md and results.json."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pursuit_env.envs.simulate import Episode
from pursuit_env.experiments.reproduce.experiments import ANIMATION, EXPERIMENTS, PARTITION_FIGURES


@dataclass(frozen=True)
class Outcome:
    """What one game gave: capture (and when) or the distance at the horizon."""

    captured: bool
    capture_time: float
    final_distance: float
    duration: float

    @classmethod
    def of(cls, ep: Episode) -> Outcome:
        return cls(bool(ep.captured), float(ep.capture_time), float(ep.distance[-1]), ep.duration)

    def as_dict(self) -> dict[str, Any]:
        return {
            "captured": self.captured,
            "capture_time": self.capture_time if self.captured else None,
            "final_distance": self.final_distance,
            "duration": self.duration,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Outcome:
        t = d["capture_time"]
        return cls(bool(d["captured"]), math.nan if t is None else float(t), d["final_distance"], d["duration"])


def format_seconds(t: float) -> str:
    """A time to the paper's precision (two decimals)."""
    if not math.isfinite(t):
        raise ValueError(f"format_seconds: time must be finite, got {t!r}")
    return f"{t:.2f} s"


def format_outcome(outcome: Outcome) -> str:
    """Table cell of a game: its capture time, or the distance at the horizon when it ended uncaptured."""
    if outcome.captured:
        return format_seconds(outcome.capture_time)
    return f"not captured by {format_seconds(outcome.duration)}, distance {outcome.final_distance:.2f} m"


def format_start(start: Sequence[float]) -> str:
    return f"({start[0]:g}, {start[1]:g})"


TABLE_HEADER = (
    "| experiment | set-up | start (x, y) | paper | ours, our pipeline for the set-up's pursuer | ours, state feedback "
    "| game value |"
)
"""The visual rows' pursuer is the project's pipeline (the structured estimator, the filter, averaged auxiliary
views, the boundary layer), not Algorithm 1 as printed (``VisualPursuer(preset="paper")``, docs/paper_pipeline.md)."""


def table_row(d: dict[str, Any]) -> str:
    """One Markdown table row from a result dict (``ExperimentResult.as_dict``)."""
    main = format_outcome(Outcome.from_dict(d["ours"]))
    fb = format_outcome(Outcome.from_dict(d["state_feedback"]))
    return (
        f"| {d['section']} | {d['description']} | {format_start(d['start'])} | {d['paper']} | "
        f"{main} ({d['pursuer']}) | {fb} | {format_seconds(d['game_value'])} |"
    )


def results_table(rows: Sequence[dict[str, Any]]) -> str:
    """The Markdown results table: per experiment the paper's capture time, ours and the game value."""
    lines = [TABLE_HEADER, "|" + "---|" * TABLE_HEADER.count(" | ") + "---|"]
    lines += [table_row(d) for d in rows]
    return "\n".join(lines)


def parse_table(markdown: str) -> list[list[str]]:
    """Cells of every body row of the results table in a Markdown text (for checks and tests)."""
    lines = markdown.splitlines()
    try:
        start = lines.index(TABLE_HEADER)
    except ValueError as err:
        raise ValueError("parse_table: no results table in the text") from err
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def _cell(d: dict[str, Any], which: str) -> str:
    return format_outcome(Outcome.from_dict(d[which]))


def results_notes(rows: Sequence[dict[str, Any]]) -> str:
    """The paragraph under the table explaining the differences, with this run's numbers."""
    by_key = {d["key"]: d for d in rows}
    lines = ["Notes on the differences:", ""]
    d = by_key.get("6.1-optimal")
    if d:
        lines.append(
            f"- **6.1 (Fig. 8).** Against the optimal evader the open-loop plan is as good as feedback: "
            f"{_cell(d, 'ours')} open loop, {_cell(d, 'state_feedback')} feedback, value "
            f"{format_seconds(d['game_value'])}; the paper's 3.71 s."
        )
    d = by_key.get("6.1-open-loop")
    if d:
        grew = d["ours"]["final_distance"] > d["start"][0]
        lines.append(
            f"- **6.1 (Fig. 9).** The suboptimal evader runs straight ahead of the pursuer's initial heading "
            f"instead of playing the dispersal surface; the open-loop pursuer replays the plan made for the "
            f"optimal evader and is {_cell(d, 'ours')}: the distance "
            f"{'grew' if grew else 'changed'} from {d['start'][0]:g} m, as in the paper. The feedback law "
            f"catches the same evader in {_cell(d, 'state_feedback')}."
        )
    d = by_key.get("6.2-optimal")
    if d:
        lines.append(
            f"- **6.2, optimal evader.** The paper's 3.51 s is *below* the game value of (1.07, 1.97), "
            f"{format_seconds(d['game_value'])}: against an optimal evader no pursuer beats the value, so the "
            f"paper's evader was not optimal. Our state-feedback game takes {_cell(d, 'state_feedback')}; the "
            f"visual pursuer {_cell(d, 'ours')}, the excess coming from its image-based estimate (0.5 px "
            "image noise; the law acts on the estimate, not the state)."
        )
    unpredictable = [d for d in rows if d["key"].endswith("unpredictable")]
    if unpredictable:
        ours = ", ".join(f"{_cell(d, 'ours')} (value {format_seconds(d['game_value'])})" for d in unpredictable)
        lines.append(
            "- **6.2 and 6.3, unpredictable evader.** An evader that does not play optimally is caught faster "
            f"than the value: ours {ours}, the paper's 3.46 s and 3.42 s. The exact times depend on the random "
            "evader, i.e. on the seed."
        )
    return "\n".join(lines) + "\n"


def results_markdown(rows: Sequence[dict[str, Any]], seed: int, wall: float, fallback: bool) -> str:
    """results.md: the table, the notes, the figure list."""
    parts = [
        "# Paper Sec. 6, reproduced",
        "",
        f"Produced by `pursuit-env reproduce` (seed {seed}, {wall:.0f} s). Parameters as in the paper: "
        "Vp = 1 m/s, Ve = 0.5 m/s, b = l = 1 m; time step 10 ms; capture times are the exact crossing times "
        "of r = l. The game value is the optimal capture time of the start state (`pursuit_env.game_value`).",
        "",
    ]
    if fallback:
        parts += [
            "> **WARNING: `policies.visual.VisualPursuer` was not importable. The visual experiments (6.2, 6.3) "
            "were played with the state-feedback law on the true state; their images are rendered from the "
            "played game.**",
            "",
        ]
    parts += [results_table(rows), "", results_notes(rows), "## Figures", ""]
    captions = list(PARTITION_FIGURES)
    for exp in EXPERIMENTS:
        captions += list(exp.figures)
    captions.append(ANIMATION)
    parts += [f"- [`{name}`]({name}): {caption}" for name, caption in captions]
    return "\n".join(parts) + "\n"


def write_results(
    out: Path, rows: Sequence[dict[str, Any]], seed: int, quick: bool, wall: float, fallback: bool
) -> None:
    """Write results.md (``results_markdown``) and results.json (the run's meta data and the rows) into ``out``."""
    (out / "results.md").write_text(results_markdown(rows, seed, wall, fallback))
    meta = {"seed": seed, "quick": quick, "wall_time_s": wall, "fallback": fallback}
    (out / "results.json").write_text(json.dumps({"meta": meta, "experiments": rows}, indent=2) + "\n")
