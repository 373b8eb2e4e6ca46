"""pursuit-env study pattern-estimator: the trifocal pursuer refuses several targets, the pattern one plays."""

from __future__ import annotations

from pursuit_env.experiments.studies import pattern_estimator as pe


def test_the_worlds_are_ideal_then_occlusion_then_four_targets() -> None:
    assert [w.occlusion for w in pe.WORLDS] == [False, True, True, False]
    assert [w.targets for w in pe.WORLDS] == [1, 1, 4, 4]
    assert all(w.noise is not None and w.noise.pixel_std == 0.5 for w in pe.WORLDS)


def test_a_game_gives_the_regret_or_the_refusal() -> None:
    start = (0.9, 2.6)
    _, refused = pe.play(pe.Game(2, "conventional", "constrained-linear", start, 0, 0.1))
    assert refused == "refused (one target only)"
    _, cell = pe.play(pe.Game(2, "conventional", "pattern", start, 0, 8.0))
    assert cell != "not captured" and abs(float(cell)) < 0.05
