"""VisualPursuer(preset="robust"): the pipeline built for the realistic sensing (issue 15), and its latency read off
the frames' timestamps."""

from __future__ import annotations

import numpy as np
import pytest

from policies.evaders import OptimalEvader
from policies.visual import ROBUST_PIPELINE, FilterConfig, VisualPursuer, realistic_filter_config
from pursuit_env.envs.simulate import simulate
from pursuit_env.game.value import game_value
from pursuit_env.sensing import Sensing


def test_the_robust_preset_fixes_its_pipeline_and_refuses_a_clash() -> None:
    p = VisualPursuer("conventional", preset="robust")
    assert p.estimator_name == "pattern" and p.filter_config == realistic_filter_config() and p.auto_latency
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
