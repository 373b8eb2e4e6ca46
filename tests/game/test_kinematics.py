import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pursuit_env import GameParams
from pursuit_env.game import kinematics as kin

finite = st.floats(-50, 50, allow_nan=False)
angle = st.floats(-10, 10, allow_nan=False)


@given(finite, finite, angle, finite, finite)
def test_world_reduced_world_is_identity(xp, yp, th, xe, ye):
    pose = np.array([xp, yp, th])
    e = np.array([xe, ye])
    q = kin.world_to_reduced(pose, e)
    assert np.allclose(kin.reduced_to_world(pose, q), e, atol=1e-9)
    assert np.hypot(*q) == pytest.approx(np.hypot(xe - xp, ye - yp), abs=1e-9)


def test_reduced_frame_axes():
    # Heading +y (theta = pi/2): reduced = world offsets; heading +x: a point ahead has y > 0, right has x > 0.
    assert np.allclose(kin.world_to_reduced([0, 0, np.pi / 2], [0.3, 2.0]), [0.3, 2.0])
    assert np.allclose(kin.world_to_reduced([1, 1, 0.0], [3.0, 1.0]), [0.0, 2.0])
    assert np.allclose(kin.world_to_reduced([1, 1, 0.0], [1.0, 0.0]), [1.0, 0.0])  # below = right of +x
    r, phi = kin.to_polar(np.array([1.0, 1.0]))
    assert r == pytest.approx(np.sqrt(2)) and phi == pytest.approx(np.pi / 4)
    assert np.allclose(kin.from_polar(r, phi), [1.0, 1.0])


@given(st.floats(-1, 1), st.floats(-1, 1))
def test_twist_roundtrip_and_feasibility(u1, u2):
    p = GameParams()
    nu, om = kin.wheel_speeds_to_twist(np.array([u1, u2]), p.b)
    assert np.allclose(kin.twist_to_wheel_speeds(nu, om, p.b), [u1, u2])
    # Eq. 3: |omega| <= (Vp - |nu|)/b exactly when both wheels are within [-Vp, Vp].
    assert abs(om) <= (p.v_pursuer - abs(nu)) / p.b + 1e-12
    assert kin.control_is_feasible(np.array([u1, u2]), p)
    assert not kin.control_is_feasible(np.array([u1, 1.2]), p)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-1, 1),
    st.floats(-1, 1),
    angle,
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-np.pi, np.pi),
    st.floats(0, 0.5),
)
def test_eq2_matches_finite_difference_of_the_exact_step(u1, u2, th, xe, ye, ev_heading, ev_speed):
    p = GameParams()
    pose = np.array([0.2, -0.4, th])
    e = np.array([xe, ye])
    v_world = ev_speed * np.array([np.cos(ev_heading), np.sin(ev_heading)])
    nu, om = kin.wheel_speeds_to_twist(np.array([u1, u2]), p.b)
    h = 1e-6
    q_plus = kin.world_to_reduced(kin.ddr_pose_after(pose, nu, om, h), e + v_world * h)
    q_minus = kin.world_to_reduced(kin.ddr_pose_after(pose, nu, om, -h), e - v_world * h)
    fd = (q_plus - q_minus) / (2 * h)
    q = kin.world_to_reduced(pose, e)
    v_red = kin.world_vector_to_reduced(th, v_world)
    assert np.allclose(fd, kin.reduced_dynamics(q, np.array([u1, u2]), v_red, p), atol=1e-6)


def test_exact_step_arc_rotation_and_straight():
    pose = np.array([0.0, 0.0, 0.0])
    # Quarter circle of radius 1 (nu = 1, omega = 1) ends at (1, 1) facing +y.
    assert np.allclose(kin.ddr_pose_after(pose, 1.0, 1.0, np.pi / 2), [1, 1, np.pi / 2])
    assert np.allclose(kin.ddr_pose_after(pose, 0.0, 2.0, 0.5), [0, 0, 1.0])
    assert np.allclose(kin.ddr_pose_after(pose, 2.0, 0.0, 0.5), [1, 0, 0])
    # Tiny omega is continuous with the straight segment.
    assert np.allclose(kin.ddr_pose_after(pose, 1.0, 1e-12, 1.0), [1, 0, 1e-12], atol=1e-12)


def test_capture_time_is_the_exact_crossing_not_a_multiple_of_dt():
    # Evader 2.3 m ahead, standing still, pursuer drives at 1 m/s, l = 1: capture at exactly t = 1.3.
    pose = np.array([0.0, 0.0, np.pi / 2])
    t = kin.first_capture_time(pose, 1.0, 0.0, np.array([0.0, 0.3 + 1.0 - 0.0]), np.zeros(2), 0.7, 1.0)
    assert t == pytest.approx(0.3, abs=1e-12)
    # During rotation in place the distance does not change: no capture.
    assert np.isnan(kin.first_capture_time(pose, 0.0, 1.0, np.array([0.0, 1.5]), np.zeros(2), 0.5, 1.0))
    # Vectorized over states.
    ts = kin.first_capture_time(
        np.tile(pose, (3, 1)),
        np.array([1.0, 1.0, 0.0]),
        0.0,
        np.array([[0, 1.2], [0, 5.0], [0, 1.2]]),
        np.zeros((3, 2)),
        0.5,
        1.0,
    )
    assert ts[0] == pytest.approx(0.2, abs=1e-12) and np.isnan(ts[1]) and np.isnan(ts[2])


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-5, 5), st.floats(-5, 5), st.floats(-4, 4), st.floats(-1, 1), st.floats(-1, 1), st.floats(0, 0.1)
)
def test_float_pose_step_is_the_vectorized_one(xp, yp, th, nu, omega, t):
    ref = kin.ddr_pose_after(np.array([xp, yp, th]), nu, omega, t)
    assert np.array_equal(np.array(kin.ddr_pose_after_floats(xp, yp, th, nu, omega, t)), ref)


def test_the_float_capture_solver_is_the_vectorized_one() -> None:
    """capture_time_floats (the engines' path) finds the crossings first_capture_time finds, to round-off."""
    rng = np.random.default_rng(4)
    n = 3000
    pose = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n)])
    r, a = rng.uniform(0.999, 1.03, n), rng.uniform(-np.pi, np.pi, n)
    e = pose[:, :2] + np.column_stack([r * np.cos(a), r * np.sin(a)])
    u = rng.uniform(-1, 1, (n, 2))
    u[::5, 1] = u[::5, 0]
    u[1::5] = [-1.0, 1.0]
    nu, om = 0.5 * (u[:, 0] + u[:, 1]), (u[:, 1] - u[:, 0]) / 2
    v = 0.5 * rng.uniform(-1, 1, (n, 2))
    dt = np.where(rng.random(n) < 0.2, rng.uniform(0.001, 0.01, n), 0.01)
    ref = kin.first_capture_time(pose, nu, om, e, v, dt, 1.0)
    got = np.array(
        [kin.capture_time_floats(*pose[i], nu[i], om[i], *e[i], *v[i], dt[i], 1.0) for i in range(n)]
    )
    hit = np.isfinite(ref)
    assert 100 < hit.sum() < n and np.array_equal(np.isfinite(got), hit)
    np.testing.assert_allclose(got[hit], ref[hit], rtol=0, atol=5e-15)
    assert np.all(got[r < 1.0] == 0.0)  # already inside


def test_a_dip_below_l_inside_one_step_is_caught_by_both_solvers() -> None:
    """The evader crosses in front of a pursuer rotating in place: the distance dips below l mid-step and is
    above l at both ends; the float solver's shortcut must not skip it."""
    pose = np.array([0.0, 0.0, np.pi / 2])
    e0, ve = np.array([-0.02, 0.99999]), np.array([4.0, 0.0])  # a fast pass 1e-5 inside l at its closest
    t_ref = kin.first_capture_time(pose, 0.0, 0.0, e0, ve, 0.01, 1.0)
    t = kin.capture_time_floats(*pose, 0.0, 0.0, *e0, *ve, 0.01, 1.0)
    end = np.hypot(*(e0 + ve * 0.01))
    assert end > 1.0 and np.hypot(*e0) > 1.0  # outside at both ends
    assert np.isfinite(t_ref) and t == pytest.approx(float(t_ref), abs=1e-15)
    assert np.hypot(*(e0 + ve * t)) == pytest.approx(1.0, abs=1e-12)
