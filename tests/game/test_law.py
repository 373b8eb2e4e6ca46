"""Theorem 1 / Table 1 as the core's pure law (pursuit_env.game.law)."""

import numpy as np
import pytest

from pursuit_env import GameParams
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.law import feedback_control, feedback_wheel_speeds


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
