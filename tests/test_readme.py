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
