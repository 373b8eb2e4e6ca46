import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pursuit_env import GameParams, game_value
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition as part
from pursuit_env.game.value import optimal_evader_direction, universal_surface_value

P = GameParams()


def test_paper_section_6_1_value():
    # The paper's Sec. 6.1: both players optimal from (1.08, 0) -> capture in 3.71 s.
    assert game_value(1.08, 0.0) == pytest.approx(3.71, abs=0.005)


def test_zero_on_the_usable_part_and_inside():
    s = np.linspace(-P.S, P.S, 21)
    assert np.allclose(game_value(np.sin(s), np.cos(s)), 0.0, atol=1e-12)
    assert np.allclose(game_value(np.sin(s), -np.cos(s)), 0.0, atol=1e-12)
    assert game_value(0.2, 0.1) == 0.0


def test_on_the_axis_below_yc_it_is_the_head_on_chase():
    y = np.linspace(P.l, P.y_c, 11)
    assert np.allclose(game_value(0.0, y), (y - P.l) / (P.v_pursuer - P.v_evader))


@pytest.mark.parametrize("params", [P, GameParams(1.0, 0.3, 0.5, 1.0)])
def test_universal_surface_value_solves_its_sliding_ode(params):
    y = np.linspace(params.y_c + 0.01, 30, 50)
    h = 1e-5
    slope = (universal_surface_value(y + h, params) - universal_surface_value(y - h, params)) / (2 * h)
    expected = 1.0 / (params.v_pursuer - params.v_evader * np.sqrt(1 + (params.b / y) ** 2))
    assert np.allclose(slope, expected, rtol=1e-6)
    assert universal_surface_value(np.array(params.y_c), params) == pytest.approx(params.l / params.v_evader)


def test_symmetries():
    q = np.random.default_rng(3).uniform(-4, 4, (40, 2))
    v = game_value(q[:, 0], q[:, 1])
    assert np.allclose(v, game_value(-q[:, 0], q[:, 1]))
    assert np.allclose(v, game_value(q[:, 0], -q[:, 1]))


@settings(max_examples=25, deadline=None)
@given(st.floats(1.1, 5.0), st.floats(0.0, np.pi / 2))
def test_continuous_away_from_the_barrier(r, phi):
    q = kin.from_polar(r, phi)
    # Stay clear of the barrier segment (the value jumps across it).
    bs = part.barrier_surface(P, 200)
    if np.min(np.hypot(*(bs - q).T)) < 0.05:
        return
    v0 = float(game_value(*q))
    for d in ([1e-3, 0], [0, 1e-3], [-1e-3, 0], [0, -1e-3]):
        step = abs(float(game_value(*(q + d))) - v0)
        tenth = abs(float(game_value(*(q + 0.1 * np.array(d)))) - v0)
        # continuous: the change shrinks with the step (a jump would not); the value's slope reaches ~10 s/l by
        # Region I's barrier's end (e.g. 10.3 at (0.540, 1.066)), so no fixed small bound holds everywhere
        assert tenth <= 0.15 * step + 1e-4  # (+ 1e-4 s: a near-stationary point, where curvature rules)
        assert step < 0.05


def test_value_jumps_across_the_barrier():
    bs = part.barrier_surface(P, 3)
    mid = bs[1]
    normal = np.array([bs[2][1] - bs[0][1], -(bs[2][0] - bs[0][0])])
    normal /= np.linalg.norm(normal)
    inside, outside = game_value(*(mid - 1e-4 * normal)), game_value(*(mid + 1e-4 * normal))
    assert abs(inside - outside) > 0.5


def test_monotone_along_rays_in_region_one_and_on_the_axis():
    y = np.linspace(1.01, 10, 40)
    assert np.all(np.diff(game_value(0.0, y)) > 0)


def test_bad_input():
    with pytest.raises(ValueError, match="finite"):
        game_value(np.nan, 1.0)


def straight_line_lower_bound(q, params, n_heading=360, n_turn=1440):
    """The tempting shortcut: max over evader world headings of min over rotate-then-drive plans."""
    heading = np.linspace(-np.pi, np.pi, n_heading, endpoint=False)[:, None]
    turn = np.linspace(-np.pi, np.pi, n_turn, endpoint=False)[None, :]
    t_rot = np.abs(turn) * params.b / params.v_pursuer
    d = np.stack([np.cos(heading), np.sin(heading)], -1) * params.v_evader
    e1 = q + d * t_rot[..., None]
    best = np.full(heading.shape[0], np.inf)
    for direction in (1.0, -1.0):  # drive forward or backward after the turn
        h = direction * np.stack([np.cos(np.pi / 2 - turn), np.sin(np.pi / 2 - turn)], -1) * params.v_pursuer
        w = d - h
        a = np.sum(w * w, -1)
        b = 2 * np.sum(e1 * w, -1)
        c = np.sum(e1 * e1, -1) - params.l**2
        disc = b * b - 4 * a * c
        with np.errstate(invalid="ignore"):
            t = np.where(c <= 0, 0.0, (-b - np.sqrt(disc)) / (2 * a))
        t = np.where((disc >= 0) & (t >= 0), t, np.inf)
        best = np.minimum(best, np.min(t_rot + t, axis=1))
    return float(np.max(best))


def test_the_straight_line_max_min_is_only_a_lower_bound():
    # The warning: from (1.08, 0) the shortcut gives ~3.09 s where the value is 3.71 s.
    low = straight_line_lower_bound(np.array([1.08, 0.0]), P)
    assert low == pytest.approx(3.09, abs=0.02)
    assert low < float(game_value(1.08, 0.0)) - 0.5


def test_partition_agrees_with_the_values_own_first_move():
    # The value's Hamiltonian: rotating beats driving where |Vx y - Vy x| > b |Vy| (Eqs. 2-3, Eq. 8).
    rng = np.random.default_rng(7)
    r = rng.uniform(1.1, 5.0, 120)
    phi = rng.uniform(0.02, np.pi / 2 - 0.02, 120)
    q = kin.from_polar(r, phi)
    h = 1e-5
    vx = (game_value(q[:, 0] + h, q[:, 1]) - game_value(q[:, 0] - h, q[:, 1])) / (2 * h)
    vy = (game_value(q[:, 0], q[:, 1] + h) - game_value(q[:, 0], q[:, 1] - h)) / (2 * h)
    rotate_first = np.abs(vx * q[:, 1] - vy * q[:, 0]) > P.b * np.abs(vy)
    switching = np.abs(np.abs(vx * q[:, 1] - vy * q[:, 0]) - P.b * np.abs(vy)) / (np.abs(vy) + 1e-9)
    region = part.classify(q, P) == part.REGION_ROTATE
    # Away from the surfaces (where the two moves tie), the first moves agree.
    clear = switching > 0.02
    assert clear.sum() > 90
    assert np.array_equal(rotate_first[clear], region[clear])


@pytest.mark.parametrize(
    ("q", "use_table"),
    [
        (np.array([[0.2, 1.1], [-0.3, 1.05], [0.3, -1.1]]), True),  # Region I: closed form
        (np.array([[0.4, 1.3], [-0.5, 1.2], [2.0, 0.5], [-1.0, -3.0]]), False),  # R_R: exact search
    ],
)
def test_optimal_evader_direction_is_the_value_gradient(q, use_table):
    d = optimal_evader_direction(q, P, use_table=use_table)
    h = 1e-6
    grad = np.stack(
        [
            (game_value(q[:, 0] + h, q[:, 1]) - game_value(q[:, 0] - h, q[:, 1])) / (2 * h),
            (game_value(q[:, 0], q[:, 1] + h) - game_value(q[:, 0], q[:, 1] - h)) / (2 * h),
        ],
        -1,
    )
    assert np.allclose(d, grad / np.linalg.norm(grad, axis=1, keepdims=True), atol=1e-4)


def test_rotation_phase_table_matches_the_exact_search():
    rng = np.random.default_rng(0)
    q = rng.uniform(-5, 5, (200, 2))
    q = q[part.classify(q, P) == part.REGION_ROTATE]
    fast = optimal_evader_direction(q, P)
    exact = optimal_evader_direction(q, P, use_table=False)
    angle = np.abs(np.angle((fast[:, 0] + 1j * fast[:, 1]) / (exact[:, 0] + 1j * exact[:, 1])))
    assert np.median(angle) < 1e-3 and angle.max() < 0.01


@settings(max_examples=40, deadline=None)
@given(st.floats(-P.S, P.S), st.sampled_from([1.0, -1.0]))
def test_zero_on_the_usable_part_property(s, side):
    assert game_value(P.l * np.sin(s), side * P.l * np.cos(s)) == pytest.approx(0.0, abs=1e-12)


# --- the domain of the closed form, far-field accuracy and the bounds (issue: fast evaders, far states) --------

from scipy import integrate  # noqa: E402

from pursuit_env.game.value import (  # noqa: E402
    ValueDomainError,
    rotation_phase_value,
)

FAST_EVADER = GameParams(v_evader=0.85)


def test_fast_evader_parameters_are_refused_naming_the_condition():
    # Ve/Vp = 0.85 with b = l: rho_v^2 (1 + rho_v^2 rho_d^2) = 1.24 >= 1. The old code printed -5.12 s at (0, 1.5).
    assert not FAST_EVADER.closed_form_value
    for call in (
        lambda: game_value(0.0, 1.5, FAST_EVADER),
        lambda: game_value(0.0, 1.5, FAST_EVADER, method="fast"),
        lambda: universal_surface_value(np.array(2.0), FAST_EVADER),
        lambda: optimal_evader_direction(np.array([[0.0, 1.5]]), FAST_EVADER),
        lambda: rotation_phase_value(np.array([[1.0, 1.0]]), FAST_EVADER),
    ):
        with pytest.raises(ValueDomainError, match=r"rho_v\^2 \(1 \+ rho_v\^2 rho_d\^2\) < 1") as err:
            call()
        assert "closed_form_value" in str(err.value) and "0.85" in str(err.value)
    assert issubclass(ValueDomainError, ValueError)


def test_the_domain_edge_with_b_equal_l():
    # With b = l the condition is rho^2 + rho^4 < 1: rho < sqrt((sqrt(5) - 1)/2) = 0.78615...
    edge = np.sqrt((np.sqrt(5) - 1) / 2)
    inside, outside = GameParams(v_evader=edge - 1e-4), GameParams(v_evader=edge + 1e-4)
    assert inside.closed_form_value and not outside.closed_form_value
    q = np.array([[0.0, 1.2], [0.0, 1.5], [0.0, 3.0], [1.08, 0.0], [2.0, 2.0]])
    v = game_value(q[:, 0], q[:, 1], inside)
    assert np.all(np.isfinite(v)) and np.all(v > 0)
    with pytest.raises(ValueDomainError):
        game_value(q[:, 0], q[:, 1], outside)


@pytest.mark.parametrize(
    "params", [P, GameParams(1.0, 0.3, 0.5, 1.0), GameParams(1.0, 0.5, 0.01, 0.01), GameParams(1.0, 0.78, 1.0, 1.0)]
)
def test_universal_surface_closed_form_matches_adaptive_quadrature_at_any_distance(params):
    # The issue: a fixed 48-point rule was 0.43 % off at r = 1,000 l and 99 % at 1e6 l. The reference
    # integrates dV/dy = 1/(Vp - Ve sqrt(1 + b^2/y^2)) adaptively in log y, piece by piece.
    vp, ve, b, l, yc = params.v_pursuer, params.v_evader, params.b, params.l, params.y_c

    def integrand(t):  # y = yc e^t, dy = y dt
        y = yc * np.exp(t)
        return y / (vp - ve * np.sqrt(1 + (b / y) ** 2))

    for factor in (1.001, 1.5, 10.0, 1e3, 1e6, 1e12):
        y = yc * factor
        edges = np.linspace(0.0, np.log(factor), 8)
        ref = l / ve + sum(integrate.quad(integrand, a, c, epsabs=0, epsrel=1e-13, limit=200)[0]
                           for a, c in zip(edges[:-1], edges[1:], strict=True))
        assert float(universal_surface_value(np.array(y), params)) == pytest.approx(ref, rel=1e-11)


def test_far_value_is_not_below_the_trivial_bound():
    # The issue: game_value(0, 1e6) was 18,708 s, below (r - l)/(Vp + Ve) = 666,666 s.
    v = float(game_value(0.0, 1e6))
    assert v >= (1e6 - 1) / (P.v_pursuer + P.v_evader)
    assert v >= (1e6 - 1) / (P.v_pursuer - P.v_evader)  # the evader runs straight away from the DDR


@pytest.mark.parametrize("k", [0.01, 100.0])
def test_the_value_scales_with_the_robot(k):
    # Lengths times k, speeds fixed: every time scales by k (the exact search marches in units of b/Vp).
    scaled = GameParams(P.v_pursuer, P.v_evader, k * P.b, k * P.l)
    q = np.random.default_rng(8).uniform(-5, 5, (60, 2))
    assert np.allclose(game_value(k * q[:, 0], k * q[:, 1], scaled, method="exact"),
                       k * game_value(q[:, 0], q[:, 1], P, method="exact"), rtol=1e-9, atol=1e-12)


def params_in_domain():
    """GameParams with closed_form_value: Vp, Ve/Vp, l, b/l drawn, rejected outside the domain."""
    return st.builds(
        lambda vp, rho, l, rd: GameParams(vp, rho * vp, rd * l, l),
        st.floats(0.2, 5.0), st.floats(0.05, 0.78), st.floats(0.05, 5.0), st.floats(0.05, 1.0),
    ).filter(lambda p: p.closed_form_value)


@settings(max_examples=30, deadline=None)
@given(params_in_domain(), st.floats(1.0, 1e6), st.floats(-np.pi, np.pi))
def test_value_bounds_property(params, r_over_l, phi):
    # Whatever the pursuer does, an evader running straight away from it survives (r - l)/(Vp - Ve); the weaker
    # trivial bound (r - l)/(Vp + Ve) follows.
    r = r_over_l * params.l
    v = float(game_value(r * np.sin(phi), r * np.cos(phi), params, method="exact"))
    # both to rounding: a start an ulp outside the circle (r = l (1 + 2e-16)) may read as on it, value 0
    assert v >= (r - params.l) / (params.v_pursuer + params.v_evader) * (1 - 1e-12) - 1e-12 * params.l
    assert v >= (r - params.l) / (params.v_pursuer - params.v_evader) * (1 - 1e-12) - 1e-12 * params.l


@settings(max_examples=20, deadline=None)
@given(params_in_domain(), st.floats(3.0, 12.0), st.floats(0.0, np.pi / 2))
def test_far_from_the_pursuer_the_value_grows_at_one_over_vp_minus_ve(params, log_r, phi):
    # V = r/(Vp - Ve) + W(phi) + O(1/r) far away: the slope along a ray tends to 1/(Vp - Ve).
    r = 10.0**log_r * max(params.l, params.y_c)
    d = np.array([np.sin(phi), np.cos(phi)])
    v0, v1 = (float(game_value(*(s * d), params, method="exact")) for s in (r, 1.01 * r))
    slope = (v1 - v0) / (0.01 * r)
    assert slope == pytest.approx(1 / (params.v_pursuer - params.v_evader), rel=1e-5)


def test_far_field_relative_accuracy_of_the_exact_path():
    # W = V - r/(Vp - Ve) converges far away, so at r = 1e12 l the value is known to |W(1e6) - W(1e12)| ~ 1e-6 s,
    # i.e. to ~1e-18 relative; the exact path must agree with r/(Vp - Ve) + W(1e6 l) to 1e-6 relative and better.
    for phi in (0.0, 0.3, 1.0, np.pi / 2):
        d = np.array([np.sin(phi), np.cos(phi)])
        w = [float(game_value(*(r * d), method="exact")) - r / (P.v_pursuer - P.v_evader) for r in (1e6, 1e9, 1e12)]
        assert abs(w[0] - w[1]) < 1e-5 and abs(w[1] - w[2]) < 1e-3  # rounding of V ~ 2e12 is ~4e-4 s
        assert abs(w[0]) < 10


def test_methods_are_validated():
    with pytest.raises(ValueError, match="method"):
        game_value(1.0, 1.0, method="table")
