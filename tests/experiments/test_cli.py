"""The command line as a new user meets it: help everywhere, clear one-line errors, no silent overwrites."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json

import pytest

from pursuit_env import cli


def _exit(argv: list[str], capsys) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    out = capsys.readouterr()
    return info.value.code, out.out, out.err


def test_top_level_help_lists_every_command_with_its_purpose(capsys) -> None:
    code, out, _ = _exit(["--help"], capsys)
    assert code == 0
    for name in [*cli.COMMANDS, *cli.GROUPS, "play", "value"]:
        assert name in out
    assert "``" not in out and "see `pursuit-env" not in out  # no RST markup, no "see ... --help" stubs
    assert "the paper's Sec. 6 experiments" in out


@pytest.mark.parametrize("group", sorted(cli.GROUPS))
def test_group_help_lists_its_members(group: str, capsys) -> None:
    code, out, _ = _exit([group, "--help"], capsys)
    assert code == 0
    for name, (_, text) in cli.GROUPS[group][1].items():
        assert name in out and text.split()[0] in out
    code, _, err = _exit([group], capsys)
    assert code == 2 and "required" in err


def _parser_of(module: str, monkeypatch) -> argparse.ArgumentParser:
    """The parser a command's main builds (captured at parse_args, before any work)."""
    seen: list[argparse.ArgumentParser] = []

    class CapturedError(Exception):
        pass

    def capture(self, *args, **kwargs):
        seen.append(self)
        raise CapturedError

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    with contextlib.suppress(CapturedError):
        importlib.import_module(module).main([])
    return seen[0]


COMMAND_MODULES = sorted(
    {m for m, _ in cli.COMMANDS.values()}
    | {m for _, members in cli.GROUPS.values() for m, _ in members.values()}
    - {"pursuit_env.experiments.training.train_rllib", "pursuit_env.experiments.league_ray"}  # need Ray
)


@pytest.mark.parametrize("module", COMMAND_MODULES)
def test_every_option_of_every_command_says_what_it_does_and_its_default(module: str, monkeypatch) -> None:
    parser = _parser_of(module, monkeypatch)
    assert isinstance(parser.formatter_class, type) and issubclass(
        parser.formatter_class, argparse.ArgumentDefaultsHelpFormatter
    ), f"{module}: options do not show their defaults"
    bare = [a.option_strings for a in parser._actions if a.option_strings and a.help in (None, "")]
    assert bare == [], f"{module}: options without a description: {bare}"
    assert "``" not in (parser.description or "")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--starts", "0"], "argument --starts: expected a positive integer, got '0'"),
        (["--workers", "-1"], "argument --workers: expected a positive integer, got '-1'"),
        (["--dt", "0"], "argument --dt: expected a positive number, got '0'"),
        (["--max-time", "nan"], "argument --max-time: expected a positive number"),
        (["--evaders", "telepathic"], "unknown evader 'telepathic'"),
        (["--pursuers", "visual-omni:magic"], "visual-omni:ARG takes 'paper', 'robust' or an estimator of"),
        (["--evader-model", "/nonexistent/model"], "no model at /nonexistent/model"),
    ],
)
def test_league_refuses_bad_arguments_in_one_line(argv: list[str], message: str, capsys) -> None:
    code, _, err = _exit(["benchmark", "league", *argv], capsys)
    assert code == 2 and message in err and "Traceback" not in err


def test_league_out_must_be_a_folder_and_is_not_overwritten_silently(tmp_path, capsys) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    code, _, err = _exit(["benchmark", "league", "--out", str(a_file)], capsys)
    assert code == 2 and "is a file, not a folder" in err
    out = tmp_path / "league"
    common = ["benchmark", "league", "--pursuers", "feedback", "open-loop", "--evaders", "straight", "random"]
    common += ["--starts", "2", "--workers", "1", "--no-progress", "--max-time", "2", "--out", str(out)]
    assert cli.main(common) == 0
    first = (out / "league.md").read_text()
    code, _, err = _exit(common, capsys)
    assert code == 2 and "already holds league.csv" in err and "--overwrite" in err
    assert cli.main([*common, "--overwrite"]) == 0 and (out / "league.md").read_text() == first
    # strict JSON: the uncaptured games' regrets are null, not a bare NaN
    text = (out / "league.json").read_text()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert any(g["regret"] is None for g in data["games"]) and "NaN" not in text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["train-evader", "--timesteps", "0"], "argument --timesteps: expected a positive integer"),
        (["train-evader", "--pursuer", "telepathic"], "pursuer must be one of"),
        (["train-pursuer", "--evader", "model:/nonexistent"], "no model at /nonexistent"),
        (["train-pursuer", "--gamma", "0"], "argument --gamma: expected a positive number"),
        (["train-evader", "--n-envs", "-2"], "argument --n-envs: expected a positive integer"),
        # a fast evader is outside the game value's domain: refused before any training, not after it
        (["train-evader", "--ve", "0.85", "--out", "/nonexistent/never-written"], "rho_v^2 (1 + rho_v^2 rho_d^2) < 1"),
    ],
)
def test_training_refuses_bad_arguments_in_one_line(argv: list[str], message: str, capsys) -> None:
    pytest.importorskip("stable_baselines3")
    code, _, err = _exit(argv, capsys)
    assert code == 2 and message in err and "Traceback" not in err


def test_training_does_not_overwrite_an_earlier_run(tmp_path, capsys) -> None:
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    out.mkdir()
    (out / "model.zip").write_bytes(b"an earlier run")
    code, _, err = _exit(["train-evader", "--timesteps", "64", "--out", str(out)], capsys)
    assert code == 2 and "already holds model.zip" in err and (out / "model.zip").read_bytes() == b"an earlier run"
    code, _, err = _exit(["train-evader", "--out", str(out / "model.zip" / "x")], capsys)
    assert code == 2 and "--out" in err


def test_train_rllib_without_ray_says_how_to_install_it_in_its_own_venv(capsys) -> None:
    pytest.importorskip("stable_baselines3")
    try:
        import ray  # noqa: F401

        pytest.skip("Ray is installed here: the hint is for environments without it")
    except ImportError:
        pass
    code, _, err = _exit(["train-rllib"], capsys)
    assert code == 2 and "venv of its own" in err and ".venv-ray" in err and "gymnasium 1.2.2" in err
