"""VisualPursuer(preset="paper"): Algorithm 1 as printed (PAPER_PIPELINE), and the paper's world to play it in."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from policies.evaders import OptimalEvader
from policies.pursuers import FeedbackPursuer
from policies.registry import make_pursuer
from policies.visual import PAPER_PIPELINE, FilterConfig, VisualPursuer
from pursuit_env.cameras import ImageNoise
from pursuit_env.envs.simulate import simulate
from pursuit_env.sensing import PAPER
from pursuit_env.sensing.perception import Perception


def test_the_preset_is_algorithm_1_as_printed() -> None:
    vp = VisualPursuer("conventional", preset="paper")
    assert vp.estimator_name == "svd" and vp.estimator.method == "svd" and not vp.estimator.refine
    assert vp.normalize is False and vp.estimator.normalize is False
    assert vp.aux_frames == 1 and vp.filter is None and vp.boundary_layer == 0.0
    assert repr(vp) == "VisualPursuer(camera='conventional', preset='paper')"
    assert set(PAPER_PIPELINE) == {"estimator", "normalize", "aux_frames", "filter", "boundary_layer"}
    # the registry's spelling
    assert make_pursuer("visual-omni:paper").preset == "paper"


def test_the_preset_refuses_what_it_fixes_and_unknown_presets() -> None:
    with pytest.raises(ValueError, match=r"preset='paper' fixes .*\['aux_frames'\] were given other values"):
        VisualPursuer("conventional", preset="paper", aux_frames=40)
    with pytest.raises(ValueError, match=r"\['filter'\]"):
        VisualPursuer("conventional", preset="paper", filter=FilterConfig(gate=4.0))
    with pytest.raises(ValueError, match=r"preset must be None or one of \['paper', 'robust'\]"):
        VisualPursuer("conventional", preset="thesis")
    with pytest.raises(ValueError, match="normalize must be a bool"):
        VisualPursuer("conventional", normalize=1)
    VisualPursuer("conventional", preset="paper", estimator="svd", aux_frames=1)  # the preset's own values: fine


def test_on_exact_projections_the_papers_pipeline_captures_like_the_law() -> None:
    """Where its assumptions hold (the "paper" sensing: exact point projections), Algorithm 1 as printed plays
    the Sec. 6.2 game within 1 % of the state law; on rendered noise-free images it does not capture."""
    start = (1.07, 1.97)
    law = simulate(FeedbackPursuer(), OptimalEvader(), start, seed=0)
    exact = simulate(VisualPursuer("conventional", preset="paper"), OptimalEvader(), start, seed=0, sensing="paper")
    assert exact.captured and abs(exact.capture_time / law.capture_time - 1.0) < 0.01
    rendered = simulate(
        VisualPursuer("conventional", preset="paper"), OptimalEvader(), start, seed=0, sensing="ideal", max_time=6.0
    )
    assert not rendered.captured


def test_the_paper_sensing_adds_the_image_noise_to_its_point_features() -> None:
    pose, evader = np.array([0.0, 0.0, np.pi / 2]), np.array([0.5, 2.5])
    exact = Perception(VisualPursuer("conventional").camera, VisualPursuer("conventional").pattern, PAPER)
    noisy = Perception(exact.camera, exact.pattern, replace(PAPER, noise=ImageNoise(0.1)))
    f0 = exact.features(pose, evader, 1.0)
    f1 = noisy.features(pose, evader, 1.0, np.random.default_rng(3))
    f2 = noisy.features(pose, evader, 1.0, np.random.default_rng(3))
    assert np.array_equal(f1, f2) and 0.03 < np.std(f1 - f0) < 0.3
    with pytest.raises(ValueError, match="noisy point features need an rng"):
        noisy.features(pose, evader, 1.0)
