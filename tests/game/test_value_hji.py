"""Cross-check of the characteristics value against the grid HJI solution, which knows nothing of the partition.

The monotone upwind scheme converges like sqrt(h) from above (numerical diffusion only adds time), so the
grid value bounds the true one from above, and Richardson extrapolation in sqrt(h) from two grids brackets
it from below.
"""

import numpy as np
import pytest

from pursuit_env import GameParams, game_value
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.hji import solve_hji

P = GameParams()


def sample_states(n, seed, r_max=4.5):
    rng = np.random.default_rng(seed)
    r = rng.uniform(1.1, r_max, 4 * n)
    phi = rng.uniform(-np.pi, np.pi, 4 * n)
    q = kin.from_polar(r, phi)
    # Away from the barrier (the value jumps across it) and from the universal surface (a kink).
    bs = np.vstack([m for m in (partition.barrier_surface(P, 100) * s for s in ([1, 1], [-1, 1], [1, -1], [-1, -1]))])
    far = np.min(np.hypot(*(q[:, None, :] - bs[None]).transpose(2, 0, 1)), axis=1) > 0.15
    far &= np.abs(q[:, 0]) > 0.15
    return q[far][:n]


def test_characteristics_agree_with_the_coarse_grid_solution():
    grid = solve_hji(P, extent=6.0, resolution=0.05)
    q = sample_states(60, 0)
    v = game_value(q[:, 0], q[:, 1])
    h = grid.interpolate(q[:, 0], q[:, 1])
    assert np.all(v <= h + 0.02)  # the grid value is an upper bound (up to interpolation)
    assert np.median((h - v) / v) < 0.06
    assert np.all(h - v < 0.12 * v + 0.15)  # the coarse grid is worst next to the capture circle


@pytest.mark.slow
def test_characteristics_are_bracketed_by_the_fine_grid_and_its_extrapolation():
    coarse = solve_hji(P, extent=6.0, resolution=0.05)
    fine = solve_hji(P, extent=6.0, resolution=0.02)
    named = np.array([[1.08, 0.0], [1.07, 1.97], [1.5, 0.75], [0.0, 3.0], [3.0, 3.0], [2.0, 0.2]])
    q = np.vstack([named, sample_states(40, 1)])
    v = game_value(q[:, 0], q[:, 1])
    hf = fine.interpolate(q[:, 0], q[:, 1])
    hc = coarse.interpolate(q[:, 0], q[:, 1])
    assert np.all(v <= hf + 0.02)
    assert np.median(np.abs(hf - v) / v) < 0.04
    # At the paper's and other named states, the sqrt(h) extrapolation brackets the value from below. (It does
    # not everywhere: the scheme converges non-uniformly near the barrier, where it stays high.)
    k = np.sqrt(0.02 / 0.05)
    extrapolated = (hf - k * hc) / (1 - k)
    assert np.all(v[: len(named)] >= extrapolated[: len(named)] - 0.01 * v[: len(named)])
