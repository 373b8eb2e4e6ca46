"""pursuit-env study visual-ablation: from Algorithm 1 as printed to the default pursuer, one addition a step."""

from __future__ import annotations

from policies.visual import VisualPursuer
from pursuit_env.experiments.studies import visual_ablation as va


def _config(vp: VisualPursuer) -> tuple:
    return (vp.estimator_name, vp.normalize, vp.aux_frames, vp.filter_config is not None, vp.boundary_layer)


def test_each_step_adds_one_thing_from_the_paper_to_the_default() -> None:
    configs = [_config(VisualPursuer("conventional", **kw)) for _, kw in va.STEPS]
    assert configs[0] == ("svd", False, 1, False, 0.0)  # Algorithm 1 as printed
    assert configs[-3] == _config(VisualPursuer("conventional"))  # the project's default
    assert configs[-2] == ("pattern", *configs[-3][1:])  # ... with the pattern estimator
    robust = VisualPursuer("conventional", **va.STEPS[-1][1])
    assert robust.preset == "robust" and robust.estimator_name == "pattern"  # ... and the realistic world's care
    for before, after in zip(configs[:-1], configs[1:-1], strict=False):
        changed = [k for k, (a, b) in enumerate(zip(before, after, strict=True)) if a != b]
        # the structured estimator replaces the SVD and its normalization flag stops mattering: one step
        assert len(changed) == 1 or (changed == [0, 1] and after[0] == "constrained-linear")


def test_the_games_cover_every_step_world_camera_and_evader() -> None:
    games = va.games(2, seed=0, max_time=1.0)
    assert len(games) == len(va.CAMERAS) * len(va.STEPS) * len(va.WORLDS) * len(va.EVADERS) * 3
    assert {g.start for g in games if g.camera == "conventional"} >= {va.PAPER_START["conventional"]}
    game, captured, regret = va.play(va.Game(0, "paper", "conventional", "optimal", (1.07, 1.97), 0, 6.0))
    assert captured and abs(regret) < 0.05  # the paper's pipeline where its assumptions hold


def test_a_step_plays_alone_with_the_games_it_plays_in_the_whole() -> None:
    """``--steps``: the games of one step are those of that step in the whole ablation, and its table has that
    row only."""
    whole = va.games(1, seed=0, max_time=1.0)
    last = va.games(1, seed=0, max_time=1.0, steps=[len(va.STEPS) - 1])
    assert last == [g for g in whole if g.step == len(va.STEPS) - 1]
    rows = [(g, True, 0.1) for g in last]
    lines = va.tables(rows)
    assert sum(line.startswith(f"| {va.STEPS[-1][0]} |") for line in lines) == len(va.CAMERAS)
    assert not any(line.startswith(f"| {va.STEPS[0][0]} |") for line in lines)
