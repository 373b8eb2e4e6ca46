import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pursuit_env import GameParams
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition as part

PARAMS = [GameParams(), GameParams(v_pursuer=1.0, v_evader=0.3, b=0.5, l=1.0), GameParams(2.0, 1.5, 0.8, 1.6)]


def random_quadrant1(n, rng, r_max=6.0):
    r = rng.uniform(0.0, r_max, n)
    phi = rng.uniform(0.0, np.pi / 2, n)
    return r, phi, kin.from_polar(r, phi)


@pytest.mark.parametrize("params", PARAMS)
def test_classifier_agrees_with_theorem1_radial_form(params):
    r, phi, q = random_quadrant1(100_000, np.random.default_rng(0))
    rotate = part.classify(q, params) == part.REGION_ROTATE
    assert np.array_equal(rotate, part.classify_theorem1(r, phi, params))


def test_eq7_has_extraneous_roots_and_the_unsquared_form_does_not():
    # ERRATA: at phi = 0.57 deg, Eq. 7 changes sign near r = 1.95, 2.14 and ~50; only the first is the TS.
    params = GameParams()
    phi = np.deg2rad(0.57)
    r = np.linspace(1.0, 80.0, 400_001)
    eq7 = part.lemma2_polynomial(r, np.full_like(r, phi), params)
    roots7 = r[1:][np.diff(np.sign(eq7)) != 0]
    h = part.transition_surface_function(kin.from_polar(r, np.full_like(r, phi)), params)
    roots_h = r[1:][np.diff(np.sign(h)) != 0]
    assert len(roots7) == 3
    assert roots7[0] == pytest.approx(1.95, abs=0.01)
    assert roots7[1] == pytest.approx(2.14, abs=0.01)
    assert 40 < roots7[2] < 60
    assert len(roots_h) == 1 and roots_h[0] == pytest.approx(roots7[0], abs=1e-3)
    # The printed test drives straight at r = 10 where the state is above the TS (R_R).
    assert not part.classify_theorem1(np.array([10.0]), np.array([phi]), params, ts_test="eq7")[0]
    assert part.classify_theorem1(np.array([10.0]), np.array([phi]), params)[0]
    assert part.classify(kin.from_polar(10.0, phi), params) == part.REGION_ROTATE


@pytest.mark.parametrize("params", PARAMS)
def test_partition_is_symmetric_in_both_axes(params):
    q = np.random.default_rng(1).uniform(-6, 6, (20_000, 2))
    c = part.classify(q, params)
    assert np.array_equal(c, part.classify(q * [-1, 1], params))
    assert np.array_equal(c, part.classify(q * [1, -1], params))
    assert np.array_equal(c, part.classify(-q, params))


def test_capture_circle_universal_and_dispersal_surfaces():
    p = GameParams()
    assert part.classify(np.array([0.3, 0.5]), p) == part.REGION_CAPTURED
    assert part.classify(np.array([0.0, 5.0]), p) == part.REGION_STRAIGHT  # the US
    assert part.classify(np.array([1e-3, 5.0]), p) == part.REGION_ROTATE  # just off the US, above y_c
    assert part.classify(np.array([1e-3, 1.5]), p) == part.REGION_STRAIGHT  # below y_c: Region I
    assert part.classify(np.array([1.08, 0.0]), p) == part.REGION_ROTATE  # the DS
    assert part.classify(np.array([0.0, -3.0]), p) == part.REGION_STRAIGHT  # behind: drive backward


@pytest.mark.parametrize("params", PARAMS)
def test_straight_paths_run_from_the_usable_part_to_the_focal_point(params):
    # Geometry: pursuer drives at Vp, the evader runs along the outward normal (sin s, cos s) at Ve
    # (Lemma 7's gradient). Starting at Eq. 11's point, the exact kinematics reach C(s) at time tau.
    s = np.linspace(-params.S, params.S, 9)
    tau = np.full_like(s, 0.7)
    start = part.straight_path_point(s, tau, params)
    for si, ti, q0 in zip(s, tau, start, strict=True):
        pose = kin.ddr_pose_after(np.array([0, 0, np.pi / 2]), params.v_pursuer, 0.0, ti)
        e = q0 + params.v_evader * ti * np.array([np.sin(si), np.cos(si)])
        assert np.allclose(kin.world_to_reduced(pose, e), params.l * np.array([np.sin(si), np.cos(si)]))
    focal = part.straight_path_point(s, np.full_like(s, params.l / params.v_evader), params)
    assert np.allclose(focal, [0.0, params.y_c])
    s_back, tau_back = part.straight_characteristic(np.abs(start), params)
    assert np.allclose(s_back, np.abs(s)) and np.allclose(tau_back, tau)


@pytest.mark.parametrize("params", PARAMS)
def test_transition_surface_is_where_eq8_switches(params):
    ts = part.transition_surface(params, 50)
    s = np.linspace(params.tributary_angle, params.S, 50)
    # Eq. 8 with the gradient (sin s, cos s) of Lemma 7: y Vx - x Vy - b Vy = 0 on the TS.
    eq8 = ts[:, 1] * np.sin(s) - ts[:, 0] * np.cos(s) - params.b * np.cos(s)
    assert np.allclose(eq8, 0.0, atol=1e-12)
    assert np.allclose(part.transition_surface_function(ts, params), 0.0, atol=1e-12)
    # Lemma 1: the TS ends where the barrier does, at phi_TS; it starts at (0, y_c) (Lemma 8).
    assert np.allclose(ts[-1], params.lemma1_point)
    assert np.allclose(ts[0], [0.0, params.y_c])


@pytest.mark.parametrize("params", PARAMS)
def test_barrier_radius_eq15_lies_on_the_barrier_line(params):
    bs = part.barrier_surface(params, 20)
    r, phi = kin.to_polar(bs)
    assert np.allclose(part.barrier_radius(phi, params), r)
    assert part.barrier_radius(np.array(params.S), params) == pytest.approx(params.l)


@pytest.mark.parametrize("params", PARAMS)
def test_usable_part_is_where_driving_straight_closes_in_against_any_evader(params):
    s = np.linspace(0, np.pi / 2, 1001)
    closing = params.v_pursuer * np.cos(s) - params.v_evader > 0  # dr/dt < 0 for the worst evader
    assert np.array_equal(closing, s < params.S)
    assert np.allclose(np.arctan2(*part.usable_part(params)[-1]), params.S)


@pytest.mark.parametrize("params", PARAMS)
def test_barrier_is_tangent_to_the_capture_circle_at_the_bup(params):
    # Its direction (-Ve sin S, Vp - Ve cos S) is orthogonal to the radius (sin S, cos S) since cos S = rho_v.
    bs = part.barrier_surface(params, 2)
    direction = bs[1] - bs[0]
    assert np.dot(direction, bs[0]) == pytest.approx(0.0, abs=1e-12)


def test_eq19_misprint_and_its_correction():
    # On the barrier (Eqs. 16-17), tau = (l cos S - y)/(Ve cos S - Vp); the printed sin-form is wrong.
    p = GameParams()
    tau = np.linspace(0.05, p.barrier_end_retro_time, 5)
    x, y = part.straight_path_point(np.full_like(tau, p.S), tau, p).T
    S, ve, vp, l = p.S, p.v_evader, p.v_pursuer, p.l
    assert np.allclose((l * np.sin(S) - x) / (ve * np.sin(S)), tau)  # Eq. 18
    assert np.allclose((l * np.cos(S) - y) / (ve * np.cos(S) - vp), tau)  # corrected Eq. 19
    assert not np.allclose((l * np.sin(S) - y) / (ve * np.sin(S) - vp), tau)  # printed Eq. 19
    # Eq. 20 as printed holds.
    assert np.allclose(-vp * l * np.sin(S) + x * vp, -ve * y * np.sin(S) + ve * x * np.cos(S))


@pytest.mark.parametrize("params", PARAMS)
def test_scalar_classifier_equals_the_vectorized_one(params):
    rng = np.random.default_rng(5)
    q = np.vstack(
        [
            rng.uniform(-6, 6, (3000, 2)),
            part.transition_surface(params, 20),
            part.barrier_surface(params, 20),
            [[0.0, params.y_c], [0.0, 3.0], [2.0, 0.0], [0.0, -1.5]],
        ]
    )
    expected = part.classify(q, params)
    assert [part.classify_state(x, y, params) for x, y in q] == expected.tolist()


@settings(max_examples=300, deadline=None)
@given(st.floats(-8, 8, allow_nan=False), st.floats(-8, 8, allow_nan=False))
def test_partition_symmetry_property(x, y):
    p = GameParams()
    c = part.classify_state(x, y, p)
    assert c == part.classify_state(-x, y, p) == part.classify_state(x, -y, p) == part.classify_state(-x, -y, p)


def test_scalar_classifier_matches_the_vectorized_one_with_its_region_one_box() -> None:
    """classify_state (the per-step float path) equals classify, whose Region I test runs only in its box."""
    others = (GameParams(v_pursuer=1.0, v_evader=0.8, b=0.5, l=1.5), GameParams(v_evader=0.1, b=0.2, l=0.3))
    for params in (GameParams(), *others):
        rng = np.random.default_rng(1)
        q = rng.uniform(-8, 8, (20000, 2))
        special = [
            (0.0, 3.0),
            (0.0, -3.0),
            (3.0, 0.0),
            (0.0, params.y_c),
            (0.0, 0.5),
            (params.l, 0.0),
            *part.transition_surface(params, 50),
            *part.barrier_surface(params, 20),
        ]
        q = np.vstack([q, np.array(special), np.array(special) * [-1, 1], np.array(special) * [1, -1]])
        ref = part.classify(q, params)
        got = np.array([part.classify_state(x, y, params) for x, y in q])
        np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize(
    "params",
    [GameParams(), GameParams(v_evader=0.9), GameParams(v_evader=0.1, b=0.3, l=0.5), GameParams(2, 1.5, 0.2, 1)],
)
def test_region_one_box_holds_all_of_region_one(params: GameParams) -> None:
    """The box is only a shortcut: classify equals Region I's test run on every state, box or not."""
    rng = np.random.default_rng(2)
    x_max, y_min, y_max = part.region_one_box(params)
    edges = np.column_stack([rng.uniform(-1, 1, 4000) * x_max * 1.01, rng.uniform(y_min * 0.99, y_max * 1.01, 4000)])
    q = np.vstack([rng.uniform(-6, 6, (40000, 2)), edges, part.barrier_surface(params), part.usable_part(params)])
    a = np.abs(q)
    full = np.where((a[:, 0] == 0) | part.in_region_one(a, params), part.REGION_STRAIGHT, part.REGION_ROTATE)
    full = np.where(np.hypot(a[:, 0], a[:, 1]) < params.l, part.REGION_CAPTURED, full)
    np.testing.assert_array_equal(part.classify(q, params), full)
    assert (part.classify(q, params) == part.REGION_STRAIGHT).sum() > 100
    inside = part.in_region_one(a, params)
    assert np.all(a[inside, 0] <= x_max) and np.all((a[inside, 1] >= y_min) & (a[inside, 1] <= y_max))
