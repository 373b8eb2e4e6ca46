"""pursuit-env study paper-pipeline: the paper's SVD amplifies pixel noise; the structured estimator is efficient."""

from __future__ import annotations

import math

import numpy as np

from pursuit_env.experiments.studies import paper_pipeline as pp

PAPER_SVD = pp.PIPELINES["paper's SVD (raw points)"]
STRUCTURED = pp.PIPELINES["structured (Eq. 26)"]


def test_exact_projections_give_exact_estimates_for_every_pipeline() -> None:
    states = pp.random_states("conventional", 0.9, 15, seed=1)
    for pipeline in pp.PIPELINES.values():
        err = pp.frame_errors("conventional", 0.9, pipeline, states, 0.0, seed=2)
        assert np.all(err < 1e-6)


def test_the_papers_svd_amplifies_noise_that_the_structured_estimator_does_not() -> None:
    """At 0.1 px on the current view, the paper's SVD's median range error is many times the structured
    estimator's, and the structured one sits at the Cramer-Rao bound (an efficient estimator's median |error|)."""
    for camera in pp.CAMERAS:
        states = pp.random_states(camera, 0.9, 40, seed=3)
        _, perception = pp._pursuer(camera, 0.9, STRUCTURED)
        r = np.array([math.hypot(s[0], s[1]) for s in states])
        svd = pp.frame_errors(camera, 0.9, PAPER_SVD, states, 0.1, seed=4)
        structured = pp.frame_errors(camera, 0.9, STRUCTURED, states, 0.1, seed=4)
        crb = pp.MEDIAN_ABS * np.array([pp.range_crb(camera, perception, s, 0.1) for s in states]) / r
        assert np.nanmedian(svd) > 5.0 * np.nanmedian(structured)
        assert 0.5 < np.nanmedian(structured) / np.median(crb) < 1.5


def test_the_bound_grows_with_the_noise_and_the_range_and_shrinks_with_the_pattern() -> None:
    _, small = pp._pursuer("conventional", 0.45, STRUCTURED)
    _, large = pp._pursuer("conventional", 1.8, STRUCTURED)
    near, far = (0.3, 2.0, 0.4), (0.6, 4.0, 0.4)
    def crb(perception, state, sigma):  # noqa: ANN001, ANN202
        return pp.range_crb("conventional", perception, state, sigma)

    assert math.isclose(crb(small, near, 0.2), 2 * crb(small, near, 0.1))
    assert crb(small, far, 0.1) > 2.5 * crb(small, near, 0.1)  # about r^2: 4x at twice the range
    assert crb(large, near, 0.1) < crb(small, near, 0.1)


def test_normalization_conditions_eq_24_better() -> None:
    states = pp.random_states("conventional", 0.9, 10, seed=5)
    raw = pp.singular_values("conventional", 0.9, states, normalize=False)
    norm = pp.singular_values("conventional", 0.9, states, normalize=True)
    assert np.all(raw[:, -1] < 1e-8) and np.all(norm[:, -1] < 1e-8)  # exact data: the tensor is a null vector
    assert np.median(norm[:, 6]) > 5 * np.median(raw[:, 6])
