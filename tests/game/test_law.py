"""Theorem 1 / Table 1 as the core's pure law (pursuit_env.game.law)."""

import numpy as np
import pytest

from pursuit_env import GameParams
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.law import feedback_control, feedback_wheel_speeds, straight_region_with_margin


def test_scalar_law_equals_the_vectorized_law():
    p = GameParams()
    q = np.random.default_rng(0).uniform(-5, 5, (2000, 2))
    q[:5] = [[0.0, 3.0], [1e-4, 3.0], [2.0, 0.0], [0.0, -2.0], [-1e-4, -3.0]]
    vec = feedback_wheel_speeds(q, p, 0.01)
    assert np.allclose([feedback_control(x, y, p, 0.01) for x, y in q], vec, atol=1e-15)


def test_table_1_controls_in_each_quadrant():
    p = GameParams()
    # Quadrant 1, R_R: u1 = +Vp, u2 = -Vp (turn right); R_S: both +Vp. Mirrors for the other quadrants.
    assert feedback_control(2.0, 2.0, p, 0.01) == (1.0, -1.0)
    assert feedback_control(0.2, 1.2, p, 0.01) == (1.0, 1.0)
    assert feedback_control(-2.0, 2.0, p, 0.01) == (-1.0, 1.0)
    assert feedback_control(2.0, -2.0, p, 0.01) == (-1.0, 1.0)  # behind-right: back turns to the right
    assert feedback_control(0.2, -1.2, p, 0.01) == (-1.0, -1.0)  # drive backward


def test_the_law_lands_on_the_universal_surface_instead_of_chattering():
    p = GameParams()
    x, y = 0.002, 4.0  # needs atan(0.002/4) = 5e-4 rad of turn, less than one step's 0.01 rad
    u = np.array(feedback_control(x, y, p, 0.01))
    nu, omega = kin.wheel_speeds_to_twist(u, p.b)
    assert omega == pytest.approx(-np.arctan2(x, y) / 0.01)
    assert abs(nu) + p.b * abs(omega) == pytest.approx(p.v_pursuer)  # drives with what Eq. 3 leaves
    assert kin.control_is_feasible(u, p)
    q_next = kin.world_to_reduced(kin.ddr_pose_after(np.array([0, 0, np.pi / 2]), nu, omega, 0.01), [x, y])
    assert abs(q_next[0]) < 1e-4  # on the US after one step (the evader standing still)
    assert partition.classify(np.array([x, y]), p) == partition.REGION_ROTATE


def test_boundary_layer_drives_straight_inside_and_falls_short_outside():
    p, dt, band = GameParams(), 0.01, 1e-3
    assert feedback_control(0.002, 4.0, p, dt, boundary_layer=band) == (1.0, 1.0)  # 5e-4 rad: on the US
    assert feedback_control(0.002, -4.0, p, dt, boundary_layer=band) == (-1.0, -1.0)  # behind: backward
    x, y = 0.012, 4.0  # 3e-3 rad off: rotate by 2e-3 rad only
    nu, omega = kin.wheel_speeds_to_twist(np.array(feedback_control(x, y, p, dt, boundary_layer=band)), p.b)
    assert omega * dt == pytest.approx(-(np.arctan2(x, y) - band))
    assert abs(nu) + p.b * abs(omega) == pytest.approx(p.v_pursuer)
    # below y_c (Region I and the rotation region around it) the law is Theorem 1's, band or not
    for q in [(0.2, 1.2), (0.05, 1.5), (1.5, 1.0), (-1.2, -1.5), (0.001, 1.9)]:
        assert feedback_control(*q, p, dt, boundary_layer=band) == feedback_control(*q, p, dt)
    # far off the axis it rotates at full rate either way (the band only delays the last step)
    assert feedback_control(2.0, 2.0, p, dt, boundary_layer=band) == feedback_control(2.0, 2.0, p, dt)


def _barrier_point_and_normal(p: GameParams, frac: float) -> tuple[np.ndarray, np.ndarray]:
    """A point of Region I's edge s = S (the segment from C(S) towards the focal point F = (0, y_c), cut at
    the switching time, partition's module docstring) at ``frac`` of its length, and its outward unit normal."""
    c = p.l * np.array([np.sin(p.S), np.cos(p.S)])
    f = np.array([0.0, p.y_c])
    tau_s = float(partition.switching_retro_time(p.S, p))
    end = partition.straight_path_point(p.S, tau_s, p)
    assert abs((end - c)[0] * (f - c)[1] - (end - c)[1] * (f - c)[0]) < 1e-12  # the edge points at F
    along = (end - c) / np.linalg.norm(end - c)
    normal = np.array([along[1], -along[0]]) if along[1] > 0 else np.array([-along[1], along[0]])
    normal = normal if normal[0] > 0 else -normal  # away from the axis: out of Region I
    return c + frac * (end - c), normal


def test_the_hysteresis_band_widens_and_narrows_r_s_by_its_margin():
    p, m = GameParams(), 0.01
    q0, n = _barrier_point_and_normal(p, 0.5)
    assert straight_region_with_margin(*(q0 - 1e-4 * n), p, 0.0)  # the edge derived from the geometry
    assert not straight_region_with_margin(*(q0 + 1e-4 * n), p, 0.0)
    for d in (0.002, 0.005, 0.009):
        inside, outside = q0 - d * n, q0 + d * n
        assert straight_region_with_margin(*outside, p, m)  # widened: R_S within m
        assert not straight_region_with_margin(*inside, p, -m)  # narrowed: the edge within m
        assert feedback_control(*outside, p, 0.01, straight_margin=m) == (1.0, 1.0)
        assert feedback_control(*inside, p, 0.01, straight_margin=-m) == feedback_control(*outside, p, 0.01)
    for d in (0.011, 0.02):  # beyond the band: Theorem 1's regions
        assert not straight_region_with_margin(*(q0 + d * n), p, m)
        assert straight_region_with_margin(*(q0 - d * n), p, -m)
    # a probe across the dispersal surface never counts: behind, the law drives the other way
    assert not straight_region_with_margin(3.0, 0.004, p, m)
    # the mirrored quadrants see the same band
    for sx, sy in ((-1, 1), (1, -1), (-1, -1)):
        out = (sx * (q0 + 0.005 * n)[0], sy * (q0 + 0.005 * n)[1])
        assert feedback_control(*out, p, 0.01, straight_margin=m) == (sy * 1.0, sy * 1.0)


def test_a_zero_margin_is_theorem_1_and_a_margin_never_touches_the_universal_surface():
    p = GameParams()
    q = np.random.default_rng(1).uniform(-4, 4, (500, 2))
    for x, y in q:
        assert feedback_control(x, y, p, 0.01, straight_margin=0.0) == feedback_control(x, y, p, 0.01)
        if abs(y) >= p.y_c:  # beyond y_c the boundary layer's branch decides, whatever the margin
            assert feedback_control(x, y, p, 0.01, 1.0, 1e-3, 0.05) == feedback_control(x, y, p, 0.01, 1.0, 1e-3)


def test_across_region_one_edge_the_value_jumps_and_a_wrong_step_costs_on_either_side():
    """Why the robust pursuer needs the band: V jumps across the barrier s = S; one step of rotation just inside
    lets the evader cross it (the jump's cost), one step of driving straight just outside costs ~0.04 s, so
    neither a bias to one side nor Theorem 1 on an estimate is free: fewer flips are what help."""
    from pursuit_env.game.value import game_value

    p, dt = GameParams(), 0.01
    q0, n = _barrier_point_and_normal(p, 0.5)
    inside, outside = q0 - 0.002 * n, q0 + 0.002 * n
    assert float(game_value(*outside, p)) - float(game_value(*inside, p)) > 0.3
    heading = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    ve = p.v_evader * np.stack([np.cos(heading), np.sin(heading)], axis=-1)

    def after(q: np.ndarray, u: tuple[float, float]) -> float:  # the evader's best one-step reply
        nxt = q + dt * (kin.reduced_dynamics(q, np.array(u), ve, p))
        return float(game_value(nxt[:, 0], nxt[:, 1], p).max())

    loss_inside = after(inside, (1.0, -1.0)) - after(inside, (1.0, 1.0))  # rotating in Region I
    loss_outside = after(outside, (1.0, 1.0)) - after(outside, (1.0, -1.0))  # driving straight in R_R
    assert loss_outside > 0.02
    assert loss_inside > 0.5 * (float(game_value(*outside, p)) - float(game_value(*inside, p)))


def test_barrier_distance_is_the_distance_to_region_one_edge_s_equal_s():
    """`partition.barrier_distance` against the edge derived from the geometry (C(S) towards F, cut at the
    switching time): 0 on it, d at d along its normal, the endpoint's distance beyond its ends, every quadrant."""
    p = GameParams()
    c = p.l * np.array([np.sin(p.S), np.cos(p.S)])
    for frac in (0.0, 0.3, 0.7, 1.0):
        q0, n = _barrier_point_and_normal(p, frac)
        assert partition.barrier_distance(*q0, p) == pytest.approx(0.0, abs=1e-12)
        if 0 < frac < 1:
            for d in (0.003, 0.04):
                assert partition.barrier_distance(*(q0 + d * n), p) == pytest.approx(d, rel=1e-9)
                assert partition.barrier_distance(*(q0 - d * n), p) == pytest.approx(d, rel=1e-9)
    end, _ = _barrier_point_and_normal(p, 1.0)
    beyond = end + 0.1 * (end - c) / np.linalg.norm(end - c)
    assert partition.barrier_distance(*beyond, p) == pytest.approx(0.1, rel=1e-9)
    q, _ = _barrier_point_and_normal(p, 0.4)
    q = q + np.array([0.01, 0.02])
    d = partition.barrier_distance(*q, p)
    for sx, sy in ((-1, 1), (1, -1), (-1, -1)):
        assert partition.barrier_distance(sx * q[0], sy * q[1], p) == d


def test_a_band_with_a_reach_acts_at_the_barrier_and_not_at_the_transition_surface():
    """``margin_reach`` tapers the hysteresis band to the barrier: a state 5 mm outside the barrier is driven
    straight by a 1 cm band reaching 5 cm, while a state 5 mm outside the transition surface, 0.37 l from the
    barrier, gets Theorem 1's rotation (with an unlimited reach the band takes both); the width falls linearly,
    1 - d / reach: 8 mm out, a reach of 5 cm leaves 8.4 mm of band (straight), one of 2 cm 6 mm (rotate)."""
    p, m, reach = GameParams(), 0.01, 0.05
    q0, n = _barrier_point_and_normal(p, 0.5)
    at_barrier = q0 + 0.005 * n
    ts = partition.transition_surface(p, 7)[4]  # s between the tributary angle and S
    at_ts = ts + 0.005 * ts / np.linalg.norm(ts)
    assert partition.classify_state(*at_barrier, p) == partition.classify_state(*at_ts, p) == partition.REGION_ROTATE
    assert partition.barrier_distance(*at_ts, p) > 0.3
    rotate_ts = feedback_control(*at_ts, p, 0.01)
    assert rotate_ts[0] != rotate_ts[1]
    assert feedback_control(*at_barrier, p, 0.01, straight_margin=m, margin_reach=reach) == (1.0, 1.0)
    assert feedback_control(*at_ts, p, 0.01, straight_margin=m, margin_reach=reach) == rotate_ts
    assert feedback_control(*at_ts, p, 0.01, straight_margin=m) == (1.0, 1.0)
    eight_out = q0 + 0.008 * n
    assert feedback_control(*eight_out, p, 0.01, straight_margin=m, margin_reach=0.05) == (1.0, 1.0)
    assert feedback_control(*eight_out, p, 0.01, straight_margin=m, margin_reach=0.02) == feedback_control(
        *eight_out, p, 0.01
    )
