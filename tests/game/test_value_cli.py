"""`pursuit-env value` through pursuit_env.cli.main: values, the refusal for fast evaders, negative points."""

import json

import pytest

from pursuit_env import GameParams, game_value
from pursuit_env.cli import join_point_options, main


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_value_prints_the_exact_value(capsys):
    out = run_json(capsys, ["value", "--start", "1.08,0", "--json"])
    assert out["game_value"] == float(game_value(1.08, 0.0, method="exact"))
    assert out["game_value"] == pytest.approx(3.71, abs=0.005) and out["region"] == "R_R"


def test_fast_evader_is_refused_with_the_condition(capsys):
    # The issue: `value --ve 0.85 --start 0,1.5` printed -5.12 s.
    with pytest.raises(SystemExit) as err:
        main(["value", "--ve", "0.85", "--start", "0,1.5"])
    assert err.value.code == 2
    message = capsys.readouterr().err
    assert "rho_v^2 (1 + rho_v^2 rho_d^2) < 1" in message and "closed_form_value" in message
    assert "-5.12" not in message


def test_negative_first_coordinate(capsys):
    # argparse reads "-3,0" as an option; the point is joined to its option first.
    out = run_json(capsys, ["value", "--start", "-3,0", "--json"])
    assert out["start"] == [-3.0, 0.0]
    assert out["game_value"] == float(game_value(-3.0, 0.0, method="exact")) == float(game_value(3.0, 0.0))
    assert run_json(capsys, ["value", "--json", "--start", "-1.5,-0.75"])["game_value"] == pytest.approx(
        float(game_value(1.5, 0.75)), rel=1e-12)
    text_argv = ["value", "--start", "-3,0", "--ve", "0.4"]
    assert main(text_argv) == 0
    assert f"{float(game_value(-3.0, 0.0, GameParams(v_evader=0.4))):.6f}" in capsys.readouterr().out


def test_join_point_options():
    assert join_point_options(["value", "--start", "-3,0", "--json"]) == ["value", "--start=-3,0", "--json"]
    assert join_point_options(["value", "--start", "--json"]) == ["value", "--start", "--json"]  # not a point
    assert join_point_options(["value", "--start", "-3,x"]) == ["value", "--start", "-3,x"]
    assert join_point_options(["value", "--start"]) == ["value", "--start"]
    assert join_point_options(["value", "--ve", "-3,0"]) == ["value", "--ve", "-3,0"]  # only point options


def test_play_takes_a_negative_first_coordinate_too(capsys) -> None:
    assert main(["play", "--start", "-3,0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["start"] == [-3.0, 0.0] and out["captured"]
