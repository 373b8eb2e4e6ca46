"""pursuit-env study robust-guards: the robust pursuer's two guards, each game against the state law."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from pursuit_env.experiments.studies import robust_guards as rg


def test_a_variant_parses_and_bad_ones_are_refused() -> None:
    assert rg.parse_variant("0.02/3") == rg.Variant(0.02, 3.0, math.inf)
    assert rg.parse_variant("0.02/3/0.1") == rg.Variant(0.02, 3.0, 0.1)
    assert "barrier" in rg.parse_variant("0.02/3/0.1").label and "barrier" not in rg.parse_variant("0.02/3").label
    assert rg.parse_variant("0.02/3/inf/0.3") == rg.Variant(0.02, 3.0, math.inf, 0.3)
    assert rg.parse_variant("0.02/3").accel_density is None and "q 0.3" in rg.parse_variant("0/3/inf/0.3").label
    for bad in ("0.02", "a/3", "-1/3", "0/inf", "0.02/3/0", "0.02/3/-1", "0.02/3/1/0", "0.02/3/1/inf", "1/2/3/4/5"):
        with pytest.raises(argparse.ArgumentTypeError):
            rg.parse_variant(bad)


def test_the_preset_is_the_variant_with_its_two_guards() -> None:
    from policies.visual import VisualPursuer
    from policies.visual.pursuer import ROBUST_BEARING_LAYER, ROBUST_HYSTERESIS, ROBUST_HYSTERESIS_REACH

    preset = VisualPursuer("conventional", preset="robust")
    variant = VisualPursuer("conventional", "pattern", **rg._robust_without_guards(),
                            hysteresis=ROBUST_HYSTERESIS, bearing_layer=ROBUST_BEARING_LAYER,
                            hysteresis_reach=ROBUST_HYSTERESIS_REACH)
    for attr in ("estimator_name", "filter_config", "auto_latency", "hysteresis", "bearing_layer", "boundary_layer",
                 "hysteresis_reach"):
        assert getattr(variant, attr) == getattr(preset, attr)


def test_a_variant_builds_its_pursuer() -> None:
    from policies.pursuers import FeedbackPursuer
    from policies.visual.pursuer import ROBUST_PIPELINE

    assert isinstance(rg.pursuer_for("conventional", None), FeedbackPursuer)
    p = rg.pursuer_for("omnidirectional", rg.parse_variant("0.01/2/0.5/0.3"))
    assert (p.hysteresis, p.bearing_layer, p.hysteresis_reach) == (0.01, 2.0, 0.5)
    assert p.filter_config.accel_density == 0.3 and type(p.camera).__name__ == "OmnidirectionalCamera"
    assert p.filter_config == rg.replace(ROBUST_PIPELINE["filter"], accel_density=0.3)  # the rest: the preset's
    assert rg.pursuer_for("conventional", rg.parse_variant("0/3")).filter_config == ROBUST_PIPELINE["filter"]


def test_corner_starts_lie_about_the_barrier_start_and_league_starts_in_view() -> None:
    corner = rg.starts_for("conventional", 8, 5, corner=True)
    assert np.all(np.abs(corner - np.asarray(rg.CORNER)) <= rg.CORNER_HALF_WIDTH)
    league = rg.starts_for("conventional", 6, 0, corner=False)
    assert np.all(np.abs(np.arctan2(league[:, 0], league[:, 1])) < np.radians(65))  # the forward camera's view


def test_the_excess_is_over_the_law_on_the_same_start_in_percent_of_the_value() -> None:
    from pursuit_env.game.value import game_value

    v = rg.Variant(0.02, 3.0)
    start = (0.4, 2.5)
    value = float(game_value(*start))
    law = rg.Game("conventional", None, "optimal", 0, start, 15.0)
    game = rg.Game("conventional", v, "optimal", 0, start, 15.0)
    missed = rg.Game("conventional", v, "optimal", 1, (0.5, 3.0), 15.0)
    law1 = rg.Game("conventional", None, "optimal", 1, (0.5, 3.0), 15.0)
    rows = rg.excess_rows([(law, 2.0), (game, 2.0 + 0.01 * value), (law1, 3.0), (missed, math.nan)])
    assert rows == [("conventional", "optimal", v.label, 2, 1, pytest.approx(1.0), pytest.approx(1.0))]


def test_one_game_against_the_law_plays() -> None:
    game, t = rg.play(rg.Game("omnidirectional", rg.Variant(0.02, 3.0), "optimal", 0, (0.3, 1.6), 4.0))
    law_game, t_law = rg.play(rg.Game("omnidirectional", None, "optimal", 0, (0.3, 1.6), 4.0))
    assert math.isfinite(t) and math.isfinite(t_law) and t >= t_law - 0.05
