import json
import math

import numpy as np
import pytest

from pursuit_env import GameParams, cli
from pursuit_env.experiments import league


def small_tasks(pursuers=("feedback", "pure-pursuit"), evaders=("random", "straight"), n=3):
    starts = league.league_starts(n, seed=4)
    return league.league_tasks(pursuers, evaders, starts, seed=4, dt=0.01, max_time=20.0, params=GameParams())


def test_starts_are_seeded_and_in_the_annulus():
    a, b = league.league_starts(50, 1), league.league_starts(50, 1)
    assert np.array_equal(a, b)
    r = np.hypot(a[:, 0], a[:, 1])
    assert r.min() >= 1.05 and r.max() <= 5.0
    with pytest.raises(ValueError, match="at least one"):
        league.league_starts(0, 1)


def test_local_backend_is_deterministic_across_worker_counts():
    tasks = small_tasks()
    one = league.run_local(tasks, workers=1, progress=False)
    two = league.run_local(tasks, workers=2, progress=False)
    assert json.dumps(one) == json.dumps(two)


def test_summary_and_outputs(tmp_path):
    tasks = small_tasks(pursuers=("feedback",), evaders=("random",), n=4)
    rows = league.run_local(tasks, workers=1, progress=False)
    summary = league.summarize(rows, ["feedback"], ["random"])
    (s,) = summary
    t = np.array([r["capture_time"] for r in rows])
    assert s.games == 4 and s.capture_rate == 1.0
    assert s.mean_time == pytest.approx(t.mean()) and s.max_time == pytest.approx(t.max())
    assert s.max_regret <= 2 * 0.01  # the feedback law never takes longer than the value
    meta = {"starts": 4, "seed": 4, "r_min": 1.05, "r_max": 5.0, "dt": 0.01, "max_time": 20.0, "params": {}}
    paths = league.write_outputs(tmp_path, rows, summary, meta)
    assert "| feedback | random | 4 | 100 %" in paths["markdown"].read_text()
    data = json.loads(paths["json"].read_text())
    assert len(data["games"]) == 4 and data["summary"][0]["games"] == 4
    assert paths["csv"].read_text().startswith("pursuer,evader,games")


def test_an_escape_counts_in_the_capture_rate():
    rows = [
        {"pursuer": "p", "evader": "e", "captured": True, "capture_time": 2.0, "regret": 0.1},
        {"pursuer": "p", "evader": "e", "captured": False, "capture_time": math.nan, "regret": math.nan},
    ]
    (s,) = league.summarize(rows, ["p"], ["e"])
    assert s.capture_rate == 0.5 and s.mean_time == 2.0 and s.max_regret == pytest.approx(0.1)
    (none,) = league.summarize(rows[1:], ["p"], ["e"])
    row = league.markdown_table([none]).splitlines()[-1]
    assert row == "| p | e | 1 | 0 % | - | - | - | - | - |"  # no capture: no time, no regret (not "+nan")


def test_cli_league(tmp_path, capsys):
    rc = cli.main(
        ["benchmark"]
        + [
            "league",
            "--pursuers",
            "feedback",
            "--evaders",
            "straight",
            "--starts",
            "2",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    assert (tmp_path / "league.md").exists() and "feedback" in capsys.readouterr().out


def test_camera_pursuers_start_with_the_evader_in_view():
    cone = league.start_cone("visual-conventional")
    assert 0 < cone < np.deg2rad(65)
    assert league.start_cone("feedback") == pytest.approx(np.pi)
    starts = league.league_starts(100, 3, half_angle=cone)
    assert np.all(np.abs(np.arctan2(starts[:, 0], starts[:, 1])) <= cone)


def test_boundary_layer_sweep_prints_one_row_per_camera_seed_and_width(capsys) -> None:
    from pursuit_env.experiments.studies.boundary_layer import main

    assert main(["--values", "0.3", "--starts", "1", "--cameras", "conventional", "--workers", "1"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| conventional")]
    assert len(rows) == 1
    mean, worst = (float(c) for c in rows[0].strip("|").split("|")[-2:])
    assert mean == worst and 0.0 <= worst < 0.02  # one start, captured within 2 dt


def test_the_league_has_a_sensing_axis(tmp_path, capsys):
    starts = league.league_starts(1, seed=4, half_angle=0.5)
    kwargs = dict(seed=4, dt=0.01, max_time=2.0, params=GameParams())
    with pytest.raises(ValueError, match="sensing must be one of"):
        league.league_tasks(["visual-omni"], ["straight"], starts, sensing="foggy", **kwargs)
    rows = {
        s: league.run_local(
            league.league_tasks(["visual-omni"], ["straight"], starts, sensing=s, **kwargs), workers=1, progress=False
        )[0]
        for s in ("ideal", "realistic")
    }
    assert rows["ideal"]["final_distance"] != rows["realistic"]["final_distance"]  # another world, another game
    rc = cli.main(
        ["benchmark", "league", "--pursuers", "feedback", "--evaders", "straight", "--starts", "1", "--workers", "1"]
        + ["--sensing", "paper", "--no-progress", "--out", str(tmp_path)]
    )
    assert rc == 0 and "Sensing: the paper world" in (tmp_path / "league.md").read_text()
    assert json.loads((tmp_path / "league.json").read_text())["meta"]["sensing"] == "paper"
    with pytest.raises(SystemExit):
        cli.main(["benchmark", "league", "--sensing", "foggy"])
    assert "invalid choice" in capsys.readouterr().err


def test_several_presets_make_one_block_each_and_a_sensing_column(tmp_path):
    starts = league.league_starts(1, seed=4, half_angle=0.5)
    kwargs = dict(seed=4, dt=0.01, max_time=2.0, params=GameParams())
    tasks = league.league_tasks(["feedback"], ["straight", "random"], starts, sensing=("paper", "ideal"), **kwargs)
    assert [t.sensing for t in tasks] == ["paper", "paper", "ideal", "ideal"]
    with pytest.raises(ValueError, match="at least one sensing"):
        league.league_tasks(["feedback"], ["random"], starts, sensing=(), **kwargs)
    rows = league.run_local(tasks, workers=1, progress=False)
    summary = league.summarize(rows, ["feedback"], ["straight", "random"])
    assert [(s.sensing, s.evader) for s in summary] == [
        ("paper", "straight"),
        ("paper", "random"),
        ("ideal", "straight"),
        ("ideal", "random"),
    ]
    table = league.markdown_table(summary).splitlines()
    assert table[0].startswith("| sensing | pursuer |") and table[2].startswith("| paper | feedback | straight |")
    one = league.markdown_table([s for s in summary if s.sensing == "ideal"]).splitlines()
    assert one[0].startswith("| pursuer |")  # one preset: the table of before, no sensing column
    rc = cli.main(
        ["benchmark", "league", "--pursuers", "feedback", "--evaders", "random", "--starts", "1", "--workers", "1"]
        + ["--sensing", "paper", "realistic", "--no-progress", "--out", str(tmp_path)]
    )
    assert rc == 0
    md = (tmp_path / "league.md").read_text()
    assert "the paper world; the realistic world" in md and "| realistic | feedback | random |" in md
    assert json.loads((tmp_path / "league.json").read_text())["meta"]["sensing"] == ["paper", "realistic"]
