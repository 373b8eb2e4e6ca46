"""Tests of pursuit_env.experiments.reproduce.experiments: the files the job writes."""

from __future__ import annotations

from pursuit_env.experiments.reproduce import experiments


def test_expected_files_cover_the_paper_figures_once() -> None:
    names = experiments.expected_files()
    assert len(names) == len(set(names))
    for fig in [2, *range(8, 19)]:
        assert any(n.startswith(f"fig{fig:02d}") for n in names), fig
    assert {"results.md", "results.json", experiments.ANIMATION[0]} <= set(names)
    assert set(experiments.GALLERY) <= set(names)
