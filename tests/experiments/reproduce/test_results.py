"""Tests of pursuit_env.experiments.reproduce.results: the outcomes and the table formatting."""

from __future__ import annotations

import json
import math

import pytest

from pursuit_env.experiments.reproduce import results


def _result_dict(captured: bool, t: float, distance: float = 1.0, duration: float = 3.71) -> dict:
    outcome = results.Outcome(captured, t if captured else math.nan, distance, duration)
    return {
        "section": "6.1 (Fig. 8)",
        "description": "open-loop pursuer vs optimal evader",
        "start": [1.08, 0.0],
        "paper": "3.71 s",
        "pursuer": "open loop",
        "ours": outcome.as_dict(),
        "state_feedback": results.Outcome(True, 3.7061, 1.0, 3.7061).as_dict(),
        "game_value": 3.7149,
    }


# --- table formatting ---


def test_format_seconds_rounds_to_two_decimals() -> None:
    assert results.format_seconds(3.634) == "3.63 s"
    assert results.format_seconds(3.636) == "3.64 s"


def test_format_seconds_rejects_nan() -> None:
    with pytest.raises(ValueError, match="finite"):
        results.format_seconds(math.nan)


def test_format_outcome_captured_and_not() -> None:
    assert results.format_outcome(results.Outcome(True, 3.1149, 1.0, 3.1149)) == "3.11 s"
    cell = results.format_outcome(results.Outcome(False, math.nan, 2.594, 3.71))
    assert cell == "not captured by 3.71 s, distance 2.59 m"


def test_outcome_dict_round_trip_keeps_nan_for_no_capture() -> None:
    o = results.Outcome(False, math.nan, 2.5, 3.71)
    d = json.loads(json.dumps(o.as_dict()))
    assert d["capture_time"] is None
    back = results.Outcome.from_dict(d)
    assert not back.captured and math.isnan(back.capture_time) and back.final_distance == 2.5


def test_results_table_has_one_row_per_experiment_and_parses_back() -> None:
    rows = [_result_dict(True, 3.7149), _result_dict(False, 0.0, distance=2.594)]
    md = "# title\n\n" + results.results_table(rows) + "\n\nafter\n"
    cells = results.parse_table(md)
    assert len(cells) == 2
    assert all(len(c) == results.TABLE_HEADER.count("|") - 1 for c in cells)
    assert cells[0][4] == "3.71 s (open loop)"
    assert cells[1][4] == "not captured by 3.71 s, distance 2.59 m (open loop)"
    assert cells[0][5] == "3.71 s"
    assert cells[0][6] == "3.71 s"
    assert cells[0][2] == "(1.08, 0)"


def test_parse_table_without_table_raises() -> None:
    with pytest.raises(ValueError, match="no results table"):
        results.parse_table("# nothing here\n")
