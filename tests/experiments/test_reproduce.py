"""Tests of scripts/reproduce_paper.py: the table formatting, the partition geometry it draws, and the job."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from policies import FeedbackPursuer, OpenLoopPursuer, OptimalEvader, StraightLineEvader
from pursuit_env import GameParams, game_value, simulate
from pursuit_env.experiments import reproduce_paper as rp
from pursuit_env.game import partition
from pursuit_env.game.value import rotation_phase_value

PARAMS = GameParams()


def _result_dict(captured: bool, t: float, distance: float = 1.0, duration: float = 3.71) -> dict:
    outcome = rp.Outcome(captured, t if captured else math.nan, distance, duration)
    return {
        "section": "6.1 (Fig. 8)",
        "description": "open-loop pursuer vs optimal evader",
        "start": [1.08, 0.0],
        "paper": "3.71 s",
        "pursuer": "open loop",
        "ours": outcome.as_dict(),
        "state_feedback": rp.Outcome(True, 3.7061, 1.0, 3.7061).as_dict(),
        "game_value": 3.7149,
    }


# --- table formatting ---


def test_format_seconds_rounds_to_two_decimals() -> None:
    assert rp.format_seconds(3.634) == "3.63 s"
    assert rp.format_seconds(3.636) == "3.64 s"


def test_format_seconds_rejects_nan() -> None:
    with pytest.raises(ValueError, match="finite"):
        rp.format_seconds(math.nan)


def test_format_outcome_captured_and_not() -> None:
    assert rp.format_outcome(rp.Outcome(True, 3.1149, 1.0, 3.1149)) == "3.11 s"
    cell = rp.format_outcome(rp.Outcome(False, math.nan, 2.594, 3.71))
    assert cell == "not captured by 3.71 s, distance 2.59 m"


def test_outcome_dict_round_trip_keeps_nan_for_no_capture() -> None:
    o = rp.Outcome(False, math.nan, 2.5, 3.71)
    d = json.loads(json.dumps(o.as_dict()))
    assert d["capture_time"] is None
    back = rp.Outcome.from_dict(d)
    assert not back.captured and math.isnan(back.capture_time) and back.final_distance == 2.5


def test_results_table_has_one_row_per_experiment_and_parses_back() -> None:
    rows = [_result_dict(True, 3.7149), _result_dict(False, 0.0, distance=2.594)]
    md = "# title\n\n" + rp.results_table(rows) + "\n\nafter\n"
    cells = rp.parse_table(md)
    assert len(cells) == 2
    assert all(len(c) == rp.TABLE_HEADER.count("|") - 1 for c in cells)
    assert cells[0][4] == "3.71 s (open loop)"
    assert cells[1][4] == "not captured by 3.71 s, distance 2.59 m (open loop)"
    assert cells[0][5] == "3.71 s"
    assert cells[0][6] == "3.71 s"
    assert cells[0][2] == "(1.08, 0)"


def test_parse_table_without_table_raises() -> None:
    with pytest.raises(ValueError, match="no results table"):
        rp.parse_table("# nothing here\n")


def test_expected_files_cover_the_paper_figures_once() -> None:
    names = rp.expected_files()
    assert len(names) == len(set(names))
    for fig in [2, *range(8, 19)]:
        assert any(n.startswith(f"fig{fig:02d}") for n in names), fig
    assert {"results.md", "results.json", rp.ANIMATION[0]} <= set(names)
    assert set(rp.GALLERY) <= set(names)


def test_unknown_kinds_raise() -> None:
    with pytest.raises(ValueError, match="evader"):
        rp.make_evader("sneaky")
    with pytest.raises(ValueError, match="camera"):
        rp.default_camera("fisheye")


# --- the partition geometry the figures draw ---


def _exits_on_universal_surface(points: np.ndarray) -> np.ndarray:
    sol = rotation_phase_value(points, PARAMS)
    ex = sol.exit_state
    return (np.abs(ex[:, 0]) < 1e-6) & (ex[:, 1] >= PARAMS.y_c - 1e-6)


def test_tributary_trajectory_runs_from_yc_to_the_dispersal_surface() -> None:
    trib = partition.tributary_boundary(PARAMS)
    np.testing.assert_allclose(trib[0], [0.0, PARAMS.y_c], atol=1e-12)
    assert abs(trib[-1, 1]) < 1e-9 and trib[-1, 0] > PARAMS.l
    assert np.all(trib[:, 1] >= -1e-9) and np.all(np.hypot(*trib.T) > PARAMS.l)


def test_tributary_trajectory_separates_region_two_from_region_three() -> None:
    """Just outside the curve the optimal rotation ends on the US (Region III), just inside it does not."""
    trib = partition.tributary_boundary(PARAMS)
    picks = trib[[40, 80, 120, 160]]
    normal = picks / np.hypot(*picks.T)[:, None]  # the curve bulges outwards: radial is across it
    outside = picks + 0.06 * normal
    inside = picks - 0.06 * normal
    assert np.all(partition.classify(np.vstack([outside, inside]), PARAMS) == partition.REGION_ROTATE)
    assert np.all(_exits_on_universal_surface(outside))
    assert not np.any(_exits_on_universal_surface(inside))


def test_region_polygons_agree_with_the_classifier() -> None:
    from matplotlib.path import Path as MplPath

    polys = rp.region_polygons(PARAMS)
    rng = np.random.default_rng(1)
    pts = rng.uniform(0.0, 2.5, (1500, 2))
    pts = pts[np.hypot(*pts.T) > PARAMS.l + 1e-3]
    region = partition.classify(pts, PARAMS)
    in_one = MplPath(polys["I"]).contains_points(pts)
    in_two = MplPath(polys["II"]).contains_points(pts)
    assert in_one.sum() > 50 and in_two.sum() > 50
    assert not np.any(in_one & in_two)
    # away from the drawn boundaries (within 0.02 m) the polygons and Theorem 1 agree
    boundary = np.vstack([polys["I"], polys["II"]])
    far = np.min(np.hypot(*(pts[:, None] - boundary[None]).transpose(2, 0, 1)), axis=1) > 0.02
    assert np.all(region[in_one & far] == partition.REGION_STRAIGHT)
    assert np.all(region[~in_one & far] == partition.REGION_ROTATE)


# --- the job ---


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduce")
    assert rp.main(["--quick", "--out", str(out), "--seed", "0"]) == 0
    return out


@pytest.mark.slow
def test_job_writes_every_file(quick_run: Path) -> None:
    for name in rp.expected_files():
        path = quick_run / name
        assert path.is_file() and path.stat().st_size > 0, name
        head = path.read_bytes()[:8]
        if name.endswith(".png"):
            assert head == b"\x89PNG\r\n\x1a\n", name
        elif name.endswith(".gif"):
            assert head[:6] in (b"GIF89a", b"GIF87a")
    assert (quick_run / rp.ANIMATION[0]).stat().st_size < 5e6


@pytest.mark.slow
def test_job_table_holds_the_simulated_numbers(quick_run: Path) -> None:
    data = json.loads((quick_run / "results.json").read_text())
    rows = data["experiments"]
    assert [r["key"] for r in rows] == [e.key for e in rp.EXPERIMENTS]
    cells = rp.parse_table((quick_run / "results.md").read_text())
    assert [" | ".join(c) for c in cells] == [rp.table_row(r)[2:-2] for r in rows]
    for row in rows:
        assert row["game_value"] == pytest.approx(float(game_value(*row["start"], PARAMS)), abs=1e-9)
    # replay two games independently: the table's numbers are these games' numbers
    fb = simulate(FeedbackPursuer(), OptimalEvader(), (1.08, 0.0), params=PARAMS, seed=0, max_time=20.0)
    assert rows[0]["state_feedback"]["capture_time"] == pytest.approx(fb.capture_time, abs=1e-12)
    assert cells[0][5] == rp.format_seconds(fb.capture_time)
    ol = simulate(OpenLoopPursuer(), StraightLineEvader(np.pi / 2), (1.08, 0.0), params=PARAMS, seed=0, max_time=3.71)
    assert not ol.captured and not rows[1]["ours"]["captured"]
    assert rows[1]["ours"]["final_distance"] == pytest.approx(float(ol.distance[-1]), abs=1e-12)
    assert rows[1]["ours"]["final_distance"] > 1.08  # the paper's point: the distance grew


@pytest.mark.slow
def test_job_visual_games_capture_near_the_feedback_law(quick_run: Path) -> None:
    rows = json.loads((quick_run / "results.json").read_text())["experiments"]
    visual_available = rp._visual_pursuer_class()[0] is not None
    for row in rows[2:]:
        assert row["visual"] == visual_available
        assert row["ours"]["captured"] and row["state_feedback"]["captured"]
        assert row["ours"]["capture_time"] == pytest.approx(row["state_feedback"]["capture_time"], rel=0.05)
    optimal = rows[2]
    assert optimal["state_feedback"]["capture_time"] >= optimal["game_value"] - 0.02
