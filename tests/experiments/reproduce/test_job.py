"""Tests of pursuit_env.experiments.reproduce.job: the job, run once with --quick."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from policies import FeedbackPursuer, OpenLoopPursuer, OptimalEvader, StraightLineEvader
from pursuit_env import GameParams, game_value, simulate
from pursuit_env.experiments.reproduce import experiments, games, job, results

PARAMS = GameParams()

# --- the job ---


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduce")
    assert job.main(["--quick", "--out", str(out), "--seed", "0"]) == 0
    return out


@pytest.mark.slow
def test_job_writes_every_file(quick_run: Path) -> None:
    for name in experiments.expected_files():
        path = quick_run / name
        assert path.is_file() and path.stat().st_size > 0, name
        head = path.read_bytes()[:8]
        if name.endswith(".png"):
            assert head == b"\x89PNG\r\n\x1a\n", name
        elif name.endswith(".gif"):
            assert head[:6] in (b"GIF89a", b"GIF87a")
    assert (quick_run / experiments.ANIMATION[0]).stat().st_size < 5e6


@pytest.mark.slow
def test_job_table_holds_the_simulated_numbers(quick_run: Path) -> None:
    data = json.loads((quick_run / "results.json").read_text())
    rows = data["experiments"]
    assert [r["key"] for r in rows] == [e.key for e in experiments.EXPERIMENTS]
    cells = results.parse_table((quick_run / "results.md").read_text())
    assert [" | ".join(c) for c in cells] == [results.table_row(r)[2:-2] for r in rows]
    for row in rows:
        assert row["game_value"] == pytest.approx(float(game_value(*row["start"], PARAMS)), abs=1e-9)
    # replay two games independently: the table's numbers are these games' numbers
    fb = simulate(FeedbackPursuer(), OptimalEvader(), (1.08, 0.0), params=PARAMS, seed=0, max_time=20.0)
    assert rows[0]["state_feedback"]["capture_time"] == pytest.approx(fb.capture_time, abs=1e-12)
    assert cells[0][5] == results.format_seconds(fb.capture_time)
    ol = simulate(OpenLoopPursuer(), StraightLineEvader(np.pi / 2), (1.08, 0.0), params=PARAMS, seed=0, max_time=3.71)
    assert not ol.captured and not rows[1]["ours"]["captured"]
    assert rows[1]["ours"]["final_distance"] == pytest.approx(float(ol.distance[-1]), abs=1e-12)
    assert rows[1]["ours"]["final_distance"] > 1.08  # the paper's point: the distance grew


@pytest.mark.slow
def test_job_visual_games_capture_near_the_feedback_law(quick_run: Path) -> None:
    rows = json.loads((quick_run / "results.json").read_text())["experiments"]
    visual_available = games._visual_pursuer_class()[0] is not None
    for row in rows[2:]:
        assert row["visual"] == visual_available
        assert row["ours"]["captured"] and row["state_feedback"]["captured"]
        assert row["ours"]["capture_time"] == pytest.approx(row["state_feedback"]["capture_time"], rel=0.05)
    optimal = rows[2]
    assert optimal["state_feedback"]["capture_time"] >= optimal["game_value"] - 0.02
