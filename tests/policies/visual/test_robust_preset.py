"""VisualPursuer(preset="robust"): the pipeline built for the realistic sensing (issue 15), and its latency read off
the frames' timestamps."""

from __future__ import annotations

import numpy as np
import pytest

from policies.evaders import OptimalEvader
from policies.visual import ROBUST_PIPELINE, FilterConfig, VisualPursuer, realistic_filter_config
from policies.visual.pursuer import (
    ROBUST_ACCEL_DENSITY,
    ROBUST_BEARING_LAYER,
    ROBUST_HYSTERESIS,
    ROBUST_HYSTERESIS_REACH,
)
from pursuit_env.envs.simulate import simulate
from pursuit_env.game.value import game_value
from pursuit_env.sensing import Sensing


def test_the_robust_preset_fixes_its_pipeline_and_refuses_a_clash() -> None:
    p = VisualPursuer("conventional", preset="robust")
    expected_filter = realistic_filter_config(accel_density=ROBUST_ACCEL_DENSITY)
    assert p.estimator_name == "pattern" and p.filter_config == expected_filter and p.auto_latency
    assert ROBUST_PIPELINE["latency_frames"] == "auto"
    with pytest.raises(ValueError, match=r"preset='robust' fixes .*\['estimator'\]"):
        VisualPursuer("conventional", preset="robust", estimator="svd")
    with pytest.raises(ValueError, match=r"\['filter'\]"):
        VisualPursuer("conventional", preset="robust", filter=FilterConfig(gate=4.0))
    with pytest.raises(ValueError, match="latency_frames must be a non-negative int or 'auto'"):
        VisualPursuer("conventional", latency_frames="often")
    VisualPursuer("omnidirectional", preset="robust", aux_frames=30)  # what the preset leaves free stays free


@pytest.mark.parametrize("latency", [0, 2])
def test_auto_latency_reads_the_frames_timestamps(latency: int) -> None:
    """The latency a frame arrives with is measured, not assumed: after the first frames the pursuer counts the
    world's ``latency_frames`` (the stream repeats the first frame for the frames before it)."""
    sensing = Sensing.preset("ideal", latency_frames=latency)
    pursuer = VisualPursuer("conventional", estimator="pattern", latency_frames="auto")
    ep = simulate(pursuer, OptimalEvader(), (1.07, 1.97), sensing=sensing, seed=0, max_time=0.2)
    assert len(ep.time) > 10 and pursuer.latency_frames == latency


def test_auto_latency_plays_the_game_a_known_latency_plays() -> None:
    """With the world's latency of 1 frame, "auto" (read off the timestamps) and the latency given by hand play
    the same game once the stream is full, and capture within 2 % of the game value."""
    sensing = Sensing.preset("ideal", latency_frames=1)
    start = (1.07, 1.97)
    eps = [
        simulate(VisualPursuer("conventional", estimator="pattern", latency_frames=k), OptimalEvader(), start,
                 sensing=sensing, seed=0)
        for k in ("auto", 1)
    ]
    assert all(ep.captured for ep in eps)
    assert abs(eps[0].capture_time - eps[1].capture_time) <= 0.02
    assert eps[0].capture_time <= 1.02 * float(game_value(*start))
    np.testing.assert_allclose(eps[0].pursuer_pose[-1], eps[1].pursuer_pose[-1], atol=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("camera", ["conventional", "omnidirectional"])
def test_the_robust_pursuer_captures_in_the_realistic_world(camera: str) -> None:
    """Scene with distractors, self-occlusion, latency, dropped frames and slipping wheels: the robust pursuer
    captures the optimal evader from the Sec. 6.2 / 6.3 starts within 8 % of the game value (the wheels' slip
    alone costs the state law ~3-4 %)."""
    start = (1.07, 1.97) if camera == "conventional" else (1.5, 0.75)
    ep = simulate(VisualPursuer(camera, preset="robust"), OptimalEvader(), start, sensing="realistic", seed=0,
                  max_time=10.0)
    assert ep.captured and ep.capture_time <= 1.08 * float(game_value(*start))


def test_the_robust_preset_keeps_a_hysteresis_band_about_region_one_edge() -> None:
    from pursuit_env import GameParams
    from pursuit_env.game.law import straight_region_with_margin

    p = VisualPursuer("conventional", preset="robust")
    assert p.hysteresis == ROBUST_HYSTERESIS > 0 and VisualPursuer("conventional").hysteresis == 0.0
    with pytest.raises(ValueError, match="hysteresis must be a finite number >= 0"):
        VisualPursuer("conventional", hysteresis=-0.01)
    with pytest.raises(ValueError, match=r"\['hysteresis'\]"):
        VisualPursuer("conventional", preset="robust", hysteresis=0.5)
    assert p.hysteresis_reach == ROBUST_HYSTERESIS_REACH and VisualPursuer("conventional").hysteresis_reach == np.inf
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match="hysteresis_reach must be a number > 0"):
            VisualPursuer("conventional", hysteresis_reach=bad)
    with pytest.raises(ValueError, match=r"\['hysteresis_reach'\]"):
        VisualPursuer("conventional", preset="robust", hysteresis_reach=0.1)
    assert p.filter_config.accel_density == ROBUST_ACCEL_DENSITY
    params = GameParams()
    p.reset(params, np.random.default_rng(0), 0.01)
    p.initialize_standalone()  # Algorithm 1's initialization with the pursuer's own sensor
    # a state 5 mm outside Region I's edge (R_R for Theorem 1) and one 5 mm inside (R_S)
    out, inside = (0.6832, 0.8344), (0.6707, 0.8272)
    assert not straight_region_with_margin(*out, params, 0.0) and straight_region_with_margin(*inside, params, 0.0)
    p._driving_straight = True
    assert p._law(out) == (1.0, 1.0)  # still driving: R_S is within the band
    assert p._driving_straight
    p._driving_straight = False
    assert p._law(inside) == (1.0, -1.0)  # still rotating: the edge is within the band
    assert p._law((0.55, 0.95)) == (1.0, 1.0)  # deep in Region I it drives, and from then on the band widens R_S
    assert p._driving_straight and p._law(out) == (1.0, 1.0)


def test_the_boundary_layer_widens_to_the_filters_bearing_uncertainty() -> None:
    import math

    from pursuit_env import GameParams

    p = VisualPursuer("omnidirectional", preset="robust")
    assert p.bearing_layer == ROBUST_BEARING_LAYER > 0 and VisualPursuer("omnidirectional").bearing_layer == 0.0
    with pytest.raises(ValueError, match="bearing_layer must be a finite number >= 0"):
        VisualPursuer("omnidirectional", bearing_layer=math.inf)
    p.reset(GameParams(), np.random.default_rng(0), 0.01)
    p.initialize_standalone()
    base = p._boundary_layer_rad
    assert p._layer(0.01, 4.0) == base  # no filter yet: the marker-noise layer
    p.pose = (0.3, -0.2, 1.1)  # any odometry pose: the covariance is turned into the line of sight's frame
    q = (0.6, 4.0)
    r = math.hypot(*q)
    sigma_along, sigma_across = 0.3, 0.04
    # the filter's covariance, diagonal along / across the line of sight, in the odometry frame
    los = p._to_odometry((q[0] / r, q[1] / r), (0.0, 0.0, p.pose[2]))
    across = p._to_odometry((q[1] / r, -q[0] / r), (0.0, 0.0, p.pose[2]))
    cov = sigma_along**2 * np.outer(los, los) + sigma_across**2 * np.outer(across, across)
    p.filter.start(p._to_odometry(q), tuple(cov.ravel()), 0.5)
    assert p._layer(*q) == pytest.approx(ROBUST_BEARING_LAYER * sigma_across / r, rel=1e-9)
    p.filter.start(p._to_odometry(q), (1e-12, 0.0, 0.0, 1e-12), 0.5)
    assert p._layer(*q) == base  # a sharp estimate: the marker-noise layer again


@pytest.mark.slow
@pytest.mark.parametrize("evader", ["optimal", "body-turner"])
def test_the_robust_pursuer_no_longer_circles_on_region_one_barrier(evader: str) -> None:
    """The 4-start realistic league's start (0.553, 1.092): the optimal path runs down Region I's barrier, where
    the certainty-equivalent law flipped on mm of error and circled for 4.4 s against body-turner (the law:
    1.04 s). With the hysteresis band the robust pursuer is within 5 % of the value of the law's time."""
    from policies.pursuers import FeedbackPursuer
    from policies.registry import make_evader
    from pursuit_env.experiments.league import league_starts, start_cone

    start = tuple(float(v) for v in league_starts(4, 0, half_angle=start_cone("visual-conventional:robust"))[3])
    assert np.allclose(start, (0.553, 1.092), atol=5e-4)
    times = []
    for pursuer in (FeedbackPursuer(), VisualPursuer("conventional", preset="robust")):
        ep = simulate(pursuer, make_evader(evader), start, sensing="realistic", seed=3000, max_time=15.0)
        assert ep.captured
        times.append(ep.capture_time)
    assert times[1] <= times[0] + 0.05 * float(game_value(*start))
