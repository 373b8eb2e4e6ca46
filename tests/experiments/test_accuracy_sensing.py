"""pursuit-env study accuracy-sensing: the worlds, the range-error computation, the table, bad input refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies.visual import join_truth
from policies.visual.tracking import STATUS_DEGENERATE, STATUS_FAILED, STATUS_NO_FRAME, STATUS_OK, STATUS_REJECTED
from pursuit_env import cli
from pursuit_env.experiments.studies import accuracy_sensing as acc
from pursuit_env.sensing import SENSING_PRESETS


def test_every_preset_is_studied_with_occlusion_on_and_the_ideal_one_with_the_reference_noise() -> None:
    assert sorted(acc.PRESETS) == sorted(SENSING_PRESETS)
    for preset in acc.PRESETS:
        assert acc.world(preset).occlusion is True
    assert acc.world("ideal").noise is not None and acc.world("ideal").noise.pixel_std == 0.5
    assert acc.world("paper").noise is None and acc.world("paper").exact_features
    assert acc.world("realistic").latency_frames == 1
    assert [acc.pursuer_spec("omnidirectional", k) for k in range(3)] == [
        "visual-omni:paper",
        "visual-omni",
        "visual-omni:pattern",
    ]


def test_relative_range_error_counts_estimates_only_and_compares_with_the_truth_at_capture() -> None:
    nan = math.nan
    raw = np.array([[0.0, 2.2], [3.0, 4.0], [nan, nan], [0.0, 1.0], [0.0, 3.0], [0.0, 9.0]])
    status = np.array([STATUS_OK, STATUS_REJECTED, STATUS_FAILED, STATUS_DEGENERATE, STATUS_OK, STATUS_NO_FRAME])
    true = np.array([[0.0, 2.0], [0.0, 4.0], [0.0, 3.0], [0.0, 3.0], [0.0, 2.0], [0.0, 2.0], [0.0, 2.0]])
    rel = acc.relative_range_errors(raw, true, status)
    np.testing.assert_allclose(rel, [0.1, 0.25, 0.5])  # OK, REJECTED (an estimate, gated later), OK
    # a latency of one step: frame k was captured at step k - 1 (the first stands in for the one before it)
    np.testing.assert_allclose(acc.relative_range_errors(raw, true, status, latency=1), [0.1, 1.5, 0.0])
    with pytest.raises(ValueError, match="latency must be a non-negative integer"):
        acc.relative_range_errors(raw, true, status, latency=-1)
    with pytest.raises(ValueError, match=r"need raw \(T, 2\)"):
        acc.relative_range_errors(raw[:, :1], true, status)


def test_a_short_game_is_measured_from_its_record() -> None:
    """One tiny game (ideal world, default pursuer): the study's numbers are those of join_truth's record."""
    from policies.evaders import OptimalEvader
    from policies.registry import make_pursuer
    from pursuit_env.envs.simulate import simulate

    game = acc.Game("ideal", "conventional", 1, "optimal", 0, (0.9, 2.6), 3, 0.15)
    frames = acc.play(game)
    ep = simulate(make_pursuer("visual-conventional"), OptimalEvader(), game.start, seed=3,
                  sensing=acc.world("ideal"), max_time=0.15)
    rec = join_truth(ep)
    use = (rec["status"] == STATUS_OK) | (rec["status"] == STATUS_REJECTED)
    expected = np.abs(np.hypot(*rec["raw"][use].T) - rec["range"][use]) / rec["range"][use]
    assert frames.steps == len(rec["status"]) == 15 and frames.ok == int(np.sum(rec["status"] == STATUS_OK))
    np.testing.assert_allclose(frames.rel, expected)
    assert frames.rel.size > 0 and np.all(frames.rel < 0.2)


def _frames(preset: str, camera: str, pipeline: int, rel: list[float], steps: int, ok: int) -> acc.Frames:
    game = acc.Game(preset, camera, pipeline, "optimal", 0, (0.0, 2.0), 0, 1.0)
    return acc.Frames(game, steps, ok, np.array(rel), False)


def test_the_table_has_a_row_per_camera_and_pipeline_and_three_columns_per_preset() -> None:
    results = [
        _frames("realistic", "conventional", 0, [0.1, 0.3], 10, 2),
        _frames("paper", "conventional", 0, [0.0, 0.2, 0.4], 10, 3),
        _frames("paper", "conventional", 0, [0.6], 5, 1),
        _frames("paper", "omnidirectional", 2, [], 8, 0),
    ]
    rows = acc.summarize(results)
    assert [(r.preset, r.camera, r.pipeline) for r in rows] == [
        ("paper", "conventional", 0),
        ("paper", "omnidirectional", 2),
        ("realistic", "conventional", 0),
    ]
    paper = rows[0]
    assert (paper.games, paper.steps, paper.ok, paper.estimates) == (2, 15, 4, 4)
    assert paper.median == pytest.approx(0.3) and paper.p95 == pytest.approx(np.percentile([0, 0.2, 0.4, 0.6], 95))
    assert math.isnan(rows[1].median) and rows[1].ok_fraction == 0.0
    lines = acc.tables(rows)
    head = lines[0]
    assert head.count("median %") == 2 and head.count("p95 %") == 2 and "ideal" not in head  # presets present only
    assert head.index("paper") < head.index("realistic")
    summary = lines[2 : lines.index("")]
    assert summary[0].startswith("| conventional | Algorithm 1 as printed | 30 |")
    assert summary[1].startswith("| omnidirectional | ours: pattern pose fit | - | - | 0 |")
    detail = lines[lines.index("") + 3 :]
    assert len(detail) == len(rows) and "(`visual-omni:pattern`)" in detail[1]
    text = acc.document(rows, "pursuit-env study accuracy-sensing --starts 1", 12.3, 2, 4)
    assert "`pursuit-env study accuracy-sensing --starts 1`" in text and "12 s wall time" in text
    assert "Algorithm 1 as printed" in text and "ours: structured trifocal" in text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--presets", "noisy"], "sensing must be one of ('ideal', 'paper', 'realistic')"),
        (["--cameras", "fisheye"], "camera must be one of ('conventional', 'omnidirectional')"),
        (["--evaders", "telepathic"], "unknown evader 'telepathic'"),
        (["--starts", "0"], "argument --starts: expected a positive integer, got '0'"),
        (["--max-time", "-1"], "argument --max-time: expected a positive number"),
    ],
)
def test_bad_arguments_are_refused_in_one_line(argv: list[str], message: str, capsys) -> None:
    with pytest.raises(SystemExit) as info:
        cli.main(["study", "accuracy-sensing", *argv])
    err = capsys.readouterr().err
    assert info.value.code == 2 and message in err and "Traceback" not in err


def test_the_command_writes_its_page(tmp_path) -> None:
    out = tmp_path / "table.md"
    argv = ["study", "accuracy-sensing", "--presets", "paper", "--cameras", "omnidirectional", "--starts", "1"]
    assert cli.main([*argv, "--max-time", "0.05", "--workers", "1", "--out", str(out)]) == 0
    text = out.read_text()
    assert "--presets paper --cameras omnidirectional --evaders optimal --starts 1" in text
    assert "| omnidirectional | ours: pattern pose fit |" in text and "realistic" not in text.split("**Worlds")[0]
    assert "wall time with 1 worker process on " in text and " CPU cores" in text


@pytest.mark.slow
def test_the_whole_grid_runs_on_the_pool(tmp_path) -> None:
    out = tmp_path / "table.md"
    assert cli.main(["study", "accuracy-sensing", "--starts", "1", "--max-time", "0.1", "--out", str(out)]) == 0
    assert out.read_text().count("| paper | ") == 2 * len(acc.PIPELINES)  # one detail row per camera and pipeline
