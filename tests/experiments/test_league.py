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


def test_the_excess_over_the_state_law_compares_the_same_start_and_world():
    def row(p, e, i, t, value=4.0, sensing="realistic"):
        captured = not math.isnan(t)
        return {"sensing": sensing, "pursuer": p, "evader": e, "start_index": i, "x0": 1.0 + i, "y0": 2.0,
                "captured": captured, "capture_time": t, "value": value}

    rows = [
        row("feedback", "optimal", 0, 4.2),
        row("feedback", "optimal", 1, 4.4),
        row("visual", "optimal", 0, 4.3),  # +0.1 s over the law: 2.5 % of the value
        row("visual", "optimal", 1, math.nan),  # the law captured, the camera did not
        row("visual", "optimal", 0, 9.0, sensing="ideal"),  # no law in that world: not compared
        {**row("visual", "optimal", 2, 9.0), "start_index": 0, "x0": 7.0},  # the same index, another start
    ]
    (x,) = league.excess_over_reference(rows, ["feedback", "visual"], ["optimal"])
    assert (x["sensing"], x["games"], x["both_captured"], x["missed"]) == ("realistic", 2, 1, 1)  # by coordinates
    assert x["mean_excess"] == pytest.approx(0.025) and x["max_excess"] == pytest.approx(0.025)
    assert "| realistic | visual | optimal | 2 | 1 | 1 | +2.50 | +2.50 |" in league.excess_table([x])


def test_start_cone_of_gives_every_pursuer_the_same_starts(tmp_path):
    rc = cli.main(
        ["benchmark", "league", "--pursuers", "feedback", "pure-pursuit", "--evaders", "straight", "--starts", "2"]
        + ["--start-cone-of", "visual-conventional", "--workers", "1", "--no-progress", "--out", str(tmp_path)]
    )
    assert rc == 0
    games = json.loads((tmp_path / "league.json").read_text())["games"]
    starts = {p: [(g["x0"], g["y0"]) for g in games if g["pursuer"] == p] for p in ("feedback", "pure-pursuit")}
    assert starts["feedback"] == starts["pure-pursuit"]
    assert all(abs(math.atan2(x, y)) <= 0.9 * math.radians(65) + 1e-9 for x, y in starts["feedback"])
    md = (tmp_path / "league.md").read_text()
    assert "every pursuer starts where visual-conventional does" in md
    assert "| ideal | pure-pursuit | straight | 2 | 2 | 0 |" in md  # the table against the state law
