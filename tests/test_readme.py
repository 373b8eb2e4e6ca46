"""Every Python example of the README runs as printed (from an empty working directory)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_examples() -> list[str]:
    return [block.split("```", 1)[0] for block in README.read_text().split("```python\n")[1:]]


@pytest.mark.parametrize("index", range(len(readme_examples())))
def test_readme_examples_run(index: int, tmp_path, monkeypatch) -> None:
    block = readme_examples()[index]
    if "stable_baselines3" in block:
        pytest.importorskip("stable_baselines3")
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(compile(block, f"README.md example {index}", "exec"), {})


def test_the_readme_has_examples() -> None:
    assert len(readme_examples()) >= 5


def test_the_pettingzoo_example_prints_what_its_comment_says(tmp_path, monkeypatch, capsys) -> None:
    """The README's PettingZoo loop prints `False inf 20.0` (truncated, never captured), as its comment says."""
    (block,) = [b for b in readme_examples() if "# False inf 20.0" in b]
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(compile(block, "README.md PettingZoo example", "exec"), {})
    assert capsys.readouterr().out.split() == ["False", "inf", "20.0"]
