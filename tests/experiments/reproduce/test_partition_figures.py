"""Tests of pursuit_env.experiments.reproduce.partition_figures: the partition geometry Fig. 2 draws."""

from __future__ import annotations

import numpy as np

from pursuit_env import GameParams
from pursuit_env.experiments.reproduce import partition_figures
from pursuit_env.game import partition
from pursuit_env.game.value import rotation_phase_value

PARAMS = GameParams()

# --- the partition geometry the figures draw ---


def _exits_on_universal_surface(points: np.ndarray) -> np.ndarray:
    sol = rotation_phase_value(points, PARAMS)
    ex = sol.exit_state
    return (np.abs(ex[:, 0]) < 1e-6) & (ex[:, 1] >= PARAMS.y_c - 1e-6)


def test_tributary_trajectory_runs_from_yc_to_the_dispersal_surface() -> None:
    trib = partition.tributary_boundary(PARAMS)
    np.testing.assert_allclose(trib[0], [0.0, PARAMS.y_c], atol=1e-12)
    assert abs(trib[-1, 1]) < 1e-9 and trib[-1, 0] > PARAMS.l
    assert np.all(trib[:, 1] >= -1e-9) and np.all(np.hypot(*trib.T) > PARAMS.l)


def test_tributary_trajectory_separates_region_two_from_region_three() -> None:
    """Just outside the curve the optimal rotation ends on the US (Region III), just inside it does not."""
    trib = partition.tributary_boundary(PARAMS)
    picks = trib[[40, 80, 120, 160]]
    normal = picks / np.hypot(*picks.T)[:, None]  # the curve bulges outwards: radial is across it
    outside = picks + 0.06 * normal
    inside = picks - 0.06 * normal
    assert np.all(partition.classify(np.vstack([outside, inside]), PARAMS) == partition.REGION_ROTATE)
    assert np.all(_exits_on_universal_surface(outside))
    assert not np.any(_exits_on_universal_surface(inside))


def test_region_polygons_agree_with_the_classifier() -> None:
    from matplotlib.path import Path as MplPath

    polys = partition_figures.region_polygons(PARAMS)
    rng = np.random.default_rng(1)
    pts = rng.uniform(0.0, 2.5, (1500, 2))
    pts = pts[np.hypot(*pts.T) > PARAMS.l + 1e-3]
    region = partition.classify(pts, PARAMS)
    in_one = MplPath(polys["I"]).contains_points(pts)
    in_two = MplPath(polys["II"]).contains_points(pts)
    assert in_one.sum() > 50 and in_two.sum() > 50
    assert not np.any(in_one & in_two)
    # away from the drawn boundaries (within 0.02 m) the polygons and Theorem 1 agree
    boundary = np.vstack([polys["I"], polys["II"]])
    far = np.min(np.hypot(*(pts[:, None] - boundary[None]).transpose(2, 0, 1)), axis=1) > 0.02
    assert np.all(region[in_one & far] == partition.REGION_STRAIGHT)
    assert np.all(region[~in_one & far] == partition.REGION_ROTATE)
