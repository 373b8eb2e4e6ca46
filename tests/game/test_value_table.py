"""The fast path of game_value: the boundary-fitted R_R table, its error against the exact path, its cache."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from pursuit_env import GameParams
from pursuit_env.game import cache, partition
from pursuit_env.game import value as V  # noqa: N812
from pursuit_env.game import value_table as vt

P = GameParams()
OTHERS = [GameParams(1.0, 0.3, 0.5, 1.0), GameParams(1.0, 0.78, 1.0, 1.0), GameParams(2.0, 0.9, 0.3, 1.5)]
SMALL = {"n_u": 12, "n_phi": 12}
TINY = {"n_u": 4, "n_phi": 4}  # for the cache's mechanics
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("PURSUIT_ENV_CACHE", str(tmp_path))
    monkeypatch.setattr(V, "_VALUE_TABLES", {})
    monkeypatch.setattr(V, "_TABLES", {})
    return tmp_path


@pytest.fixture(scope="module")
def small_table(tmp_path_factory) -> vt.ValueTable:
    old = os.environ.get("PURSUIT_ENV_CACHE")
    os.environ["PURSUIT_ENV_CACHE"] = str(tmp_path_factory.mktemp("small_table"))
    try:
        return V.value_table(P, **SMALL)
    finally:
        if old is None:
            del os.environ["PURSUIT_ENV_CACHE"]
        else:
            os.environ["PURSUIT_ENV_CACHE"] = old


def rr_states(params: GameParams, n: int, seed: int, r_max: float = 6.0) -> np.ndarray:
    """Quadrant-1 states of R_R: uniform in a quarter annulus, a band next to the R_S boundary (u < 0.05),
    a disc of 0.1 l round the Lemma 1 point (where the TS meets the barrier) and a strip along the US."""
    rng = np.random.default_rng(seed)
    r = params.l * rng.uniform(1.0, r_max * max(1.0, params.y_c / params.l), n)
    phi = rng.uniform(0, np.pi / 2, n)
    bulk = np.stack([r * np.sin(phi), r * np.cos(phi)], -1)
    phi = rng.uniform(0, np.pi / 2, n)
    rb = vt.boundary_radius(phi, params) / (1 - rng.uniform(0, 0.05, n) ** 2) * (1 + 1e-12)
    band = np.stack([rb * np.sin(phi), rb * np.cos(phi)], -1)
    a, d = rng.uniform(0, 2 * np.pi, n), 0.1 * params.l * np.sqrt(rng.uniform(0, 1, n))
    corner = np.abs(np.array(params.lemma1_point) + np.stack([d * np.cos(a), d * np.sin(a)], -1))
    y = rng.uniform(params.y_c, r_max * params.y_c, n)
    strip = np.stack([rng.uniform(0, 0.02, n) * y, y], -1)
    q = np.vstack([bulk, band, corner, strip])
    return q[partition.classify(q, params) == partition.REGION_ROTATE]


# --- geometry of the table ------------------------------------------------------------------------------------


@pytest.mark.parametrize("params", [P, *OTHERS])
def test_rr_is_exactly_the_states_beyond_the_boundary_radius(params):
    # Theorem 1's partition, by the classifier: along every ray of quadrant 1, R_R starts at r_b(phi).
    rng = np.random.default_rng(1)
    phi = rng.uniform(0, np.pi / 2, 20000)
    r = params.l * rng.uniform(1.0, 1.5 * params.y_c / params.l, 20000)
    q = np.stack([r * np.sin(phi), r * np.cos(phi)], -1)
    rb = vt.boundary_radius(phi, params)
    clear = np.abs(r - rb) > 1e-9 * rb
    rotate = partition.classify(q, params) == partition.REGION_ROTATE
    assert clear.sum() > 19000
    assert np.array_equal(rotate[clear], (r > rb)[clear])


@pytest.mark.parametrize("params", [P, *OTHERS])
def test_boundary_radius_is_the_ts_then_the_barrier_then_the_circle(params):
    phi_ts, S = params.phi_ts, params.S
    ts = np.linspace(1e-6, phi_ts - 1e-9, 50)
    rb = vt.boundary_radius(ts, params)
    on_ts = partition.transition_surface_function(np.stack([rb * np.sin(ts), rb * np.cos(ts)], -1), params)
    assert np.max(np.abs(on_ts)) < 1e-9 * params.l**2  # Eq. 13 unsquared vanishes on the TS
    bar = np.linspace(phi_ts, S - 1e-9, 50)
    assert np.allclose(vt.boundary_radius(bar, params), partition.barrier_radius(bar, params), rtol=1e-12)
    assert np.all(vt.boundary_radius(np.linspace(S, np.pi / 2, 20), params) == params.l)
    assert vt.boundary_radius(np.array([0.0]), params)[0] == pytest.approx(params.y_c, rel=1e-9)  # the focal point
    # Continuous at the Lemma 1 point (Eq. 6), where the TS meets the barrier.
    lemma1 = np.hypot(*params.lemma1_point)
    near = vt.boundary_radius(np.array([phi_ts - 1e-9, phi_ts]), params)
    assert near == pytest.approx([lemma1, lemma1], rel=1e-6)


def test_nodes_hold_the_kinks_and_are_graded():
    phi = vt.phi_nodes(P, 128)
    assert phi[0] == 0 and phi[-1] == np.pi / 2 and np.all(np.diff(phi) > 0)
    assert P.phi_ts in phi and P.S in phi
    k = int(np.flatnonzero(phi == P.phi_ts)[0])
    assert phi[k + 1] - phi[k] < 1e-3 and phi[k] - phi[k - 1] < 1e-3  # graded towards the Lemma 1 point
    assert np.max(np.diff(phi)) <= np.pi / 2 / 128 * 1.3
    u = vt.u_nodes(128)
    assert u[0] == 0 and u[-1] == 1 and np.all(np.diff(u) > 0)
    assert u[1] < 1e-3 and np.max(np.diff(u)) <= 1 / 128 * 1.01
    fine = vt.fine_phi(P, 64)
    assert len(fine) == 3 * 65 and P.phi_ts in fine and P.S in fine


@pytest.mark.parametrize("max_bins", [1 << 20, 16])  # one node per bin at most, or many (tiny cells capped)
def test_locator_agrees_with_a_binary_search(monkeypatch, max_bins):
    monkeypatch.setattr(vt._Locator, "MAX_BINS", max_bins)
    nodes = np.concatenate([[0.0], np.cumsum(np.random.default_rng(2).uniform(1e-4, 0.05, 300))])
    loc = vt._Locator.build(nodes)
    assert len(loc.first) <= max_bins
    x = np.concatenate([np.random.default_rng(3).uniform(0, nodes[-1], 5000), nodes])
    j, f = loc.locate(x)
    expected = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
    assert np.array_equal(j, expected)
    assert np.all((f >= 0) & (f <= 1))
    assert np.allclose(nodes[j] + f * (nodes[j + 1] - nodes[j]), x)


def test_table_interpolates_its_own_nodes_exactly(small_table):
    q = small_table.states().reshape(-1, 2)
    w = small_table.w[:-1].reshape(-1)
    r = np.hypot(q[:, 0], q[:, 1])
    expected = w + r / (P.v_pursuer - P.v_evader)
    error = np.abs(small_table.lookup(q) - expected)
    # Exact but for r_b, which lookup interpolates (~2e-8 relative near the Lemma 1 point): next to the boundary
    # u = sqrt(1 - r_b/r) turns that into an offset of ~1e-4 in u, i.e. up to ~1e-5 s in the first cells.
    assert np.max(error) < 2e-5
    assert np.median(error) < 1e-6


# --- the fast path against the exact one -----------------------------------------------------------------------


def test_fast_and_exact_are_identical_outside_rr(small_table, monkeypatch):
    monkeypatch.setattr(V, "value_table", lambda params: small_table)
    rng = np.random.default_rng(4)
    q = rng.uniform(-3, 3, (4000, 2))
    q = q[partition.classify(q, P) != partition.REGION_ROTATE]
    axis = np.stack([np.zeros(50), np.linspace(-8, 8, 50)], -1)
    q = np.vstack([q, axis, [[0.0, 0.0], [0.3, -0.2]]])
    assert len(q) > 500
    fast = V.game_value(q[:, 0], q[:, 1], P, method="fast")
    exact = V.game_value(q[:, 0], q[:, 1], P, method="exact")
    assert np.array_equal(fast, exact)  # the same closed forms, bit for bit


def test_small_table_is_close_to_exact(small_table, monkeypatch):
    monkeypatch.setattr(V, "value_table", lambda params: small_table)
    q = rr_states(P, 60, seed=5)
    signs = np.random.default_rng(5).choice([-1.0, 1.0], size=q.shape)
    fast = V.game_value(*(signs * q).T, P, method="fast")  # all four quadrants fold onto the table
    exact = V.rotation_phase_value(q, P).value
    assert np.max(np.abs(fast - exact)) < 0.02  # a 12 x 12 table; the default one is tested below (slow)


def test_auto_is_exact_for_small_calls_and_fast_for_large_ones(small_table, monkeypatch):
    monkeypatch.setattr(V, "value_table", lambda params: small_table)
    monkeypatch.setattr(V, "AUTO_FAST_MIN_STATES", 40)
    q = rr_states(P, 20, seed=6)[:60]
    few = q[:39]
    assert np.array_equal(V.game_value(*few.T, P), V.game_value(*few.T, P, method="exact"))
    assert np.array_equal(V.game_value(*q.T, P), V.game_value(*q.T, P, method="fast"))
    assert not np.array_equal(V.game_value(*q.T, P), V.game_value(*q.T, P, method="exact"))


def test_fast_path_far_away(small_table, monkeypatch):
    monkeypatch.setattr(V, "value_table", lambda params: small_table)
    r = np.geomspace(1e3, 1e12, 10)
    for phi in (0.2, 0.9, np.pi / 2):
        fast = V.game_value(r * np.sin(phi), r * np.cos(phi), P, method="fast")
        exact = V.game_value(r * np.sin(phi), r * np.cos(phi), P, method="exact")
        assert np.allclose(fast, exact, rtol=1e-6, atol=0)


def test_bad_table_sizes():
    with pytest.raises(ValueError, match="n_u"):
        V.value_table(P, n_u=2)
    with pytest.raises(ValueError, match="n_phi"):
        V.value_table(P, n_phi=True)
    with pytest.raises(V.ValueDomainError, match="closed_form_value"):
        V.value_table(GameParams(v_evader=0.9))


@pytest.mark.slow
def test_default_table_error_bound():
    # The tested bound of the fast path, default parameters and table: bulk, next to the TS/barrier, round the
    # Lemma 1 point and along the US, every quadrant, and far away.
    q = rr_states(P, 400, seed=7)
    signs = np.random.default_rng(7).choice([-1.0, 1.0], size=q.shape)
    fast = V.game_value(*(signs * q).T, P, method="fast")
    exact = V.rotation_phase_value(q, P).value
    error = np.abs(fast - exact)
    assert np.max(error) < V.FAST_ERROR_BOUND
    assert np.median(error) < 5e-5
    phi = np.linspace(0, 1.5, 40)
    far = np.geomspace(10, 1e9, 40)[:, None] * np.stack([np.sin(phi), np.cos(phi)], -1)
    far_error = np.abs(V.game_value(*far.T, P, method="fast") - V.game_value(*far.T, P, method="exact"))
    assert np.all(far_error < V.FAST_ERROR_BOUND)


@pytest.mark.slow
def test_speed_benchmark_rows():
    from pursuit_env.experiments import speed

    fast, exact, error = speed.game_value_figures(0.2, n=20_000, n_exact=32)
    assert fast > 10 * exact > 0
    assert 0 <= error < V.FAST_ERROR_BOUND


# --- the caches of the tables ----------------------------------------------------------------------------------


def only_file(directory: Path, kind: str) -> Path:
    files = sorted(directory.glob(f"{kind}_*.npz"))
    assert len(files) == 1, files
    return files[0]


def rewrite(path: Path, change, recompute_checksum: bool) -> None:
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    change(data)
    if recompute_checksum:
        arrays = {k: v for k, v in data.items() if not k.startswith("__")}
        data["__sha256__"] = np.array(cache.array_digest(arrays))
    with open(path, "wb") as f:
        np.savez(f, **data)


def fresh(kind: str, **kwargs):
    """Build the table again, from nothing (the memory caches emptied)."""
    V._VALUE_TABLES.clear()
    V._TABLES.clear()
    return V.value_table(P, **kwargs) if kind == "value_table" else V.rotation_phase_table(P, **kwargs)


ROTATION_SMALL = {"nr": 10, "nphi": 9}


@pytest.mark.parametrize("kind", ["value_table", "rotation_phase"])
@pytest.mark.parametrize(
    ("how", "recompute"),
    [("edit", False), ("edit", True), ("truncate", False), ("other-version", True)],
    ids=["edited", "edited-and-rechecksummed", "truncated", "other-version"],
)
def test_a_bad_table_file_is_rebuilt_never_used(tmp_cache, kind, how, recompute):
    kwargs = TINY if kind == "value_table" else ROTATION_SMALL
    first = fresh(kind, **kwargs)
    path = only_file(tmp_cache, kind)
    name = "w" if kind == "value_table" else "value"
    if how == "edit":
        # Shift every finite entry: the rechecksummed variant passes the checksum, not the spot check.
        rewrite(path, lambda d: d.__setitem__(name, d[name] + 0.44), recompute)
    elif how == "truncate":
        path.write_bytes(path.read_bytes()[:200])
    else:
        def other_version(d: dict) -> None:
            d["__key__"] = np.array(str(d["__key__"]).replace('"version":', '"version":9'))

        rewrite(path, other_version, recompute)
    V._VALUE_TABLES.clear()
    V._TABLES.clear()
    with pytest.warns(cache.CacheWarning):
        again = V.value_table(P, **kwargs) if kind == "value_table" else V.rotation_phase_table(P, **kwargs)
    values = (again.w, first.w) if kind == "value_table" else (again.value, first.value)
    assert np.array_equal(*values, equal_nan=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rebuilt file is valid
        fresh(kind, **kwargs)


def test_a_file_of_another_code_version_is_not_even_read(tmp_cache, monkeypatch):
    fresh("value_table", **TINY)
    old = only_file(tmp_cache, "value_table")
    monkeypatch.setattr(V, "VALUE_TABLE_VERSION", V.VALUE_TABLE_VERSION + 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fresh("value_table", **TINY)
    assert len(list(tmp_cache.glob("value_table_*.npz"))) == 2 and old.exists()


BUILDER = textwrap.dedent(
    """
    import numpy as np, warnings
    warnings.simplefilter("error")
    from pursuit_env import GameParams
    from pursuit_env.game import value
    t = value.value_table(GameParams(), n_u=4, n_phi=4)
    print(float(np.nansum(t.w)))
    """
)


def test_two_processes_building_the_same_table_leave_a_valid_file(tmp_cache):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    runs = [subprocess.Popen([sys.executable, "-c", BUILDER], env=env, stdout=subprocess.PIPE, text=True)
            for _ in range(2)]
    outs = [r.communicate()[0] for r in runs]
    assert [r.returncode for r in runs] == [0, 0]
    assert outs[0] == outs[1]
    assert [p.name for p in tmp_cache.iterdir()] == [only_file(tmp_cache, "value_table").name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        table = fresh("value_table", **TINY)
    assert float(np.nansum(table.w)) == float(outs[0])


@pytest.mark.slow
def test_a_tampered_rotation_table_does_not_change_the_optimal_evader(tmp_cache):
    # The attack: an edited cache file made the optimal evader head elsewhere (capture in 3.34 s, not
    # 3.78 s). Now the file is rejected and rebuilt, and the evader's direction is the exact one.
    q = np.array([[1.5, 0.75], [2.0, 0.5], [-1.0, -3.0], [0.4, 1.3]])
    before = V.optimal_evader_direction(q, P)
    path = only_file(tmp_cache, "rotation_phase")
    rewrite(path, lambda d: d.__setitem__("heading", d["heading"] + 0.6), recompute_checksum=True)
    V._TABLES.clear()
    with pytest.warns(cache.CacheWarning):
        after = V.optimal_evader_direction(q, P)
    assert np.array_equal(before, after)
    exact = V.optimal_evader_direction(q, P, use_table=False)
    assert np.allclose(after, exact, atol=0.01)


def test_tables_work_without_a_writable_cache(tmp_cache, monkeypatch):
    blocker = tmp_cache / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("PURSUIT_ENV_CACHE", str(blocker / "cache"))
    with pytest.warns(cache.CacheWarning, match="could not write"):
        table = V.value_table(P, **TINY)
    assert np.all(np.isfinite(table.w))
