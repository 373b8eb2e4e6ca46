"""Tests of the numerical HJI value (pursuit_env.game.hji), independent of the paper's partition."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.game.hji import (
    HJIGrid,
    cache_dir,
    evader_controls,
    pursuer_vertices_and_edges,
    solve_hji,
)
from pursuit_env.params import GameParams

PARAMS = GameParams(v_pursuer=1.0, v_evader=0.5, b=1.0, l=1.0)
COARSE = 0.1


@pytest.fixture(scope="module")
def coarse() -> HJIGrid:
    return solve_hji(PARAMS, resolution=COARSE)


@pytest.fixture(scope="module")
def full_domain() -> HJIGrid:
    return solve_hji(PARAMS, extent=3.0, resolution=0.2, domain="full")


def test_value_is_zero_in_the_target(coarse: HJIGrid) -> None:
    X, Y = np.meshgrid(coarse.xs, coarse.ys, indexing="ij")
    inside = np.hypot(X, Y) <= PARAMS.l
    assert np.all(coarse.values[inside] == 0.0)
    assert np.all(coarse.values[~inside] > 0.0)
    assert coarse.interpolate(0.3, -0.4) == pytest.approx(0.0)


def test_converged(coarse: HJIGrid) -> None:
    assert coarse.residual < 1e-4
    assert coarse.iterations >= 1


def test_axis_below_yc_is_drive_straight_vs_run_away(coarse: HJIGrid) -> None:
    # Evader on the +y axis between l and ~l/rho_v: the pursuer drives straight, the evader runs
    # straight away, V = (y - l)/(Vp - Ve). The first-order scheme is accurate there up to y ~ 1.4;
    # nearer y_c = 2 the curvature of V across the axis grows and so does the grid error.
    y = np.linspace(1.0, 1.4, 9)
    exact = (y - PARAMS.l) / (PARAMS.v_pursuer - PARAMS.v_evader)
    assert np.allclose(coarse.interpolate(0.0, y), exact, atol=0.03)
    # Behind the robot (drive backward) the same by the y -> -y symmetry.
    assert np.allclose(coarse.interpolate(0.0, -y), exact, atol=0.03)


def test_value_grows_along_the_axes(coarse: HJIGrid) -> None:
    r = np.linspace(1.05, 5.0, 40)
    assert np.all(np.diff(coarse.interpolate(0.0, r)) > 0)
    assert np.all(np.diff(coarse.interpolate(r, 0.0)) > 0)


def test_never_below_pure_pursuit_bound(coarse: HJIGrid) -> None:
    # Whatever the pursuer does, the evader running radially away forces at least (r - l)/(Vp - Ve).
    X, Y = np.meshgrid(coarse.xs, coarse.ys, indexing="ij")
    bound = np.maximum(np.hypot(X, Y) - PARAMS.l, 0.0) / (PARAMS.v_pursuer - PARAMS.v_evader)
    assert np.all(coarse.values >= bound - 1e-4)


def test_symmetries_on_the_full_domain(full_domain: HJIGrid) -> None:
    v = full_domain.values
    assert np.allclose(v, v[::-1, :], atol=1e-3)  # x -> -x
    assert np.allclose(v, v[:, ::-1], atol=1e-3)  # y -> -y


def test_full_domain_agrees_with_quadrant(full_domain: HJIGrid) -> None:
    quad = solve_hji(PARAMS, extent=3.0, resolution=0.2, domain="quadrant")
    X, Y = np.meshgrid(quad.xs[:-3], quad.ys[:-3], indexing="ij")
    assert np.allclose(full_domain.interpolate(X, Y), quad.interpolate(X, Y), atol=1e-3)


def test_interpolation_is_bilinear_and_checks_bounds(coarse: HJIGrid) -> None:
    i, j = 25, 31
    x0, y0, h = coarse.xs[i], coarse.ys[j], coarse.xs[1] - coarse.xs[0]
    assert coarse.interpolate(x0, y0) == pytest.approx(coarse.values[i, j])
    mid = coarse.interpolate(x0 + h / 2, y0 + h / 2)
    assert mid == pytest.approx(coarse.values[i : i + 2, j : j + 2].mean())
    out = coarse.interpolate(np.array([x0, -x0]), np.array([y0, -y0]))
    assert out.shape == (2,) and out[0] == pytest.approx(out[1])
    with pytest.raises(ValueError, match="x outside"):
        coarse.interpolate(7.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        coarse.interpolate(np.nan, 0.0)


def test_control_sets() -> None:
    nu, omega = pursuer_vertices_and_edges(PARAMS, n_edge=3)
    assert len(nu) == 4 + 4 * 3
    assert np.allclose(np.abs(nu) + PARAMS.b * np.abs(omega), PARAMS.v_pursuer)  # on the diamond (Eq. 3)
    vx, vy = evader_controls(PARAMS, 16)
    assert np.allclose(np.hypot(vx, vy), PARAMS.v_evader)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"domain": "half"}, "domain"),
        ({"resolution": 0.07}, "integer"),
        ({"resolution": -0.1}, "resolution"),
        ({"extent": 0.5}, "extent"),
        ({"n_evader": 2}, "n_evader"),
        ({"n_edge": -1}, "n_edge"),
        ({"tol": 0.0}, "tol"),
    ],
)
def test_bad_input_raises(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        solve_hji(PARAMS, **{"resolution": COARSE, "use_cache": False, **kwargs})


def test_cache_roundtrip(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("PURSUIT_ENV_CACHE", str(tmp_path))
    assert cache_dir() == tmp_path
    first = solve_hji(PARAMS, extent=2.0, resolution=0.2)
    files = list(tmp_path.glob("hji_*.npz"))
    assert len(files) == 1
    second = solve_hji(PARAMS, extent=2.0, resolution=0.2)
    assert np.array_equal(first.values, second.values)
    assert second.solve_time_s == first.solve_time_s  # loaded, not re-solved
    other = solve_hji(GameParams(v_evader=0.4), extent=2.0, resolution=0.2)
    assert len(list(tmp_path.glob("hji_*.npz"))) == 2
    assert not np.array_equal(other.values, first.values)


@pytest.mark.slow
def test_error_shrinks_with_refinement(coarse: HJIGrid) -> None:
    # Known values: V(0, 2) = 2 (end of the drive-straight stretch of the axis), V(0, 1.7) = 1.4.
    finer = solve_hji(PARAMS, resolution=COARSE / 2)
    for x, y, exact in ((0.0, 2.0, 2.0), (0.0, 1.7, 1.4)):
        e_coarse = abs(float(coarse.interpolate(x, y)) - exact)
        e_fine = abs(float(finer.interpolate(x, y)) - exact)
        assert e_fine < 0.8 * e_coarse


@pytest.mark.slow
def test_fine_grid_reference_values() -> None:
    fine = solve_hji(PARAMS)  # h = 0.02
    assert float(fine.interpolate(0.0, 2.0)) == pytest.approx(2.0, abs=0.1)
    # Sec. 6.1: capture in 3.71 s from (1.08, 0) under optimal play; O(sqrt(h)) grid error.
    assert float(fine.interpolate(1.08, 0.0)) == pytest.approx(3.71, abs=0.2)


# --- the solution cache is untrusted input (pursuit_env.game.cache) ---------------------------------------------


def _rewrite(path, change, recompute_checksum):
    from pursuit_env.game import cache

    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    change(data)
    if recompute_checksum:
        data["__sha256__"] = np.array(cache.array_digest({k: v for k, v in data.items() if not k.startswith("__")}))
    with open(path, "wb") as f:
        np.savez(f, **data)


@pytest.mark.parametrize(
    ("corrupt", "recompute"),
    [
        (lambda p: _rewrite(p, lambda d: d.__setitem__("values", d["values"] * 0.9), False), False),
        (lambda p: _rewrite(p, lambda d: d.__setitem__("values", -d["values"]), True), True),
        (lambda p: p.write_bytes(p.read_bytes()[:1000]), False),
    ],
    ids=["edited", "negative-values-rechecksummed", "truncated"],
)
def test_a_bad_cache_file_is_rebuilt_never_used(tmp_path, monkeypatch, corrupt, recompute) -> None:
    from pursuit_env.game.cache import CacheWarning

    monkeypatch.setenv("PURSUIT_ENV_CACHE", str(tmp_path))
    first = solve_hji(PARAMS, extent=2.0, resolution=0.2)
    (path,) = tmp_path.glob("hji_*.npz")
    corrupt(path)
    with pytest.warns(CacheWarning):
        again = solve_hji(PARAMS, extent=2.0, resolution=0.2)
    assert np.array_equal(again.values, first.values)
    assert again.solve_time_s != first.solve_time_s  # solved again, not loaded
    third = solve_hji(PARAMS, extent=2.0, resolution=0.2)  # the rewritten file is valid
    assert third.solve_time_s == again.solve_time_s


def test_a_cache_file_of_another_scheme_version_is_ignored(tmp_path, monkeypatch) -> None:
    import warnings

    from pursuit_env.game import hji

    monkeypatch.setenv("PURSUIT_ENV_CACHE", str(tmp_path))
    first = solve_hji(PARAMS, extent=2.0, resolution=0.2)
    monkeypatch.setattr(hji, "_SCHEME_VERSION", hji._SCHEME_VERSION + 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        other = solve_hji(PARAMS, extent=2.0, resolution=0.2)
    assert other.solve_time_s != first.solve_time_s
    assert len(list(tmp_path.glob("hji_*.npz"))) == 2
