"""Tests of the visual pursuer's filter under the realistic sensing's latency and odometry (docs/filter.md):
latency compensation, the dead reckoning's drift as process noise, the slip bias, and the pattern fit's own
measurement covariance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies.evaders import OptimalEvader, UnpredictableEvader
from policies.visual import STATUS_OK, FilterConfig, VisualPursuer, join_truth
from policies.visual.kalman import EvaderFilter, odometry_process_noise, realistic_filter_config
from pursuit_env.cameras import ImageNoise
from pursuit_env.envs.simulate import simulate
from pursuit_env.game.kinematics import ddr_pose_after, ddr_pose_after_floats, world_to_reduced
from pursuit_env.params import GameParams
from pursuit_env.sensing import OdometryNoise, Sensing
from pursuit_env.sensing.odometry import Odometry
from pursuit_env.vision.pattern_pose import marker_bearings

PARAMS = GameParams()
AUX = 40  # auxiliary frames where the test is not about accuracy
N05 = ImageNoise(0.5)
REALISTIC_ODOMETRY = OdometryNoise(encoder_std=0.01, slip=0.03)  # Sensing.preset("realistic").odometry


def _ok_error(ep: object) -> float:
    rec = join_truth(ep)
    return float(np.mean(rec["error"][rec["status"] == STATUS_OK]))


# --- arguments -------------------------------------------------------------------------------------


def test_latency_frames_and_the_odometry_terms_are_validated() -> None:
    for bad in (-1, 1.5, True, "1"):
        with pytest.raises(ValueError, match="latency_frames"):
            VisualPursuer("conventional", latency_frames=bad)
    for name, bad in (("odometry_std", -0.1), ("odometry_std", True), ("slip", 0.6), ("slip", math.nan),
                      ("slip_bias", 1), ("fit_covariance", "yes")):
        with pytest.raises(ValueError, match=f"FilterConfig.{name}"):
            FilterConfig(**{name: bad})


def test_realistic_filter_config_matches_the_realistic_odometry() -> None:
    cfg, odo = realistic_filter_config(), Sensing.preset("realistic").odometry
    assert (cfg.odometry_std, cfg.slip, cfg.slip_bias, cfg.fit_covariance) == (odo.encoder_std, odo.slip, True, True)
    assert cfg.odometry_variance == pytest.approx(0.01**2 + 0.03**2 / 12) and cfg.slip_correction == 0.985
    assert realistic_filter_config(slip_bias=False).odometry_variance == pytest.approx(0.01**2 + 0.03**2 / 3)
    plain = FilterConfig()
    assert (plain.odometry_variance, plain.slip_correction, plain.fit_covariance) == (0.0, 1.0, False)


# --- latency ---------------------------------------------------------------------------------------


def test_a_late_frame_is_fused_through_the_pose_at_its_capture() -> None:
    """With latency k the estimate is mapped through the odometry pose of k steps ago (the oldest kept at an
    episode's start), and the law's state is the filter's prediction k steps ahead in the current frame."""
    vp = VisualPursuer("conventional", aux_frames=AUX, latency_frames=2)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    raw = (0.4, 2.0)
    vp._advance(0.3, 0.9)  # one step into the episode: the first frame, captured at the start pose
    status, q = vp._fuse(STATUS_OK, raw)
    start = (0.0, 0.0, math.pi / 2)
    assert status == STATUS_OK and vp._last_seen == vp._to_odometry(raw, start)
    poses = [vp.pose]
    for u in ((1.0, 1.0), (-0.5, 0.5), (0.8, 0.2)):
        vp._advance(*u)
        poses.append(vp.pose)
    raw = (0.45, 1.95)
    status, q = vp._fuse(STATUS_OK, raw)
    assert status == STATUS_OK and vp._last_seen == vp._to_odometry(raw, poses[-3])
    assert q == vp._to_reduced(vp.filter.predicted_position(2 * vp.dt)) == vp._predicted_state()
    assert math.hypot(*vp.filter.x[2:]) > 0  # the two sightings gave it a velocity: the prediction moves


def test_latency_compensation_lowers_the_state_error() -> None:
    """A world one frame late (the realistic preset's latency): the pursuer that knows it has a smaller state
    error than the one that takes each frame as current, on the same seeded game, and captures sooner."""
    world = Sensing.preset("ideal", noise=N05, latency_frames=1)
    start = (1.07, 1.97)
    late = simulate(VisualPursuer("conventional", aux_frames=AUX), OptimalEvader(), start, seed=0, sensing=world,
                    max_time=5.0)
    known = simulate(VisualPursuer("conventional", aux_frames=AUX, latency_frames=1), OptimalEvader(), start, seed=0,
                     sensing=world, max_time=5.0)
    assert late.captured and known.captured
    assert _ok_error(known) < 0.8 * _ok_error(late)  # measured 8.3 mm vs 12.1 mm (docs/filter.md)
    assert known.capture_time < late.capture_time


# --- odometry drift --------------------------------------------------------------------------------


def test_odometry_process_noise_is_the_dead_reckonings_error() -> None:
    """Monte Carlo of the world's odometry (true wheels slipped, readings noisy): the apparent displacement of a
    fixed evader in the pursuer's odometry frame, with the expected slip removed, has zero mean and the
    covariance the per-step ``odometry_process_noise`` sums to; without the correction it is biased."""
    cfg = FilterConfig(odometry_std=0.01, slip=0.03, slip_bias=True)
    n, steps, dt, b = 4000, 40, 0.01, PARAMS.b
    command = np.array([0.2, 1.0])  # a left turn: translation and rotation errors, correlated
    rng = np.random.default_rng(11)
    check = Odometry(REALISTIC_ODOMETRY, np.random.default_rng(3))
    draws = np.random.default_rng(3)
    s, e = draws.uniform(0.0, 0.03, 2), draws.normal(0.0, 0.01, 2)
    np.testing.assert_allclose(check.wheels(tuple(command)), (command * (1 - s), command * (1 + e)))  # the model
    evader = np.array([0.8, 2.5])
    true = np.tile([0.0, 0.0, math.pi / 2], (n, 1))
    believed, raw_believed = true.copy(), true.copy()
    Q = np.zeros(4)
    nominal = (0.0, 0.0, math.pi / 2)
    for _ in range(steps):
        wheels_true = command * (1.0 - rng.uniform(0.0, 0.03, (n, 2)))
        read = command * (1.0 + rng.normal(0.0, 0.01, (n, 2)))
        for pose, w in ((true, wheels_true), (believed, read * cfg.slip_correction), (raw_believed, read)):
            pose[:] = ddr_pose_after(pose, w.mean(axis=1), (w[:, 1] - w[:, 0]) / (2 * b), dt)
        u1, u2 = command * cfg.slip_correction
        nominal = ddr_pose_after_floats(*nominal, 0.5 * (u1 + u2), (u2 - u1) / (2 * b), dt)
        Q += odometry_process_noise(u1, u2, dt, b, nominal[2], evader[0] - nominal[0], evader[1] - nominal[1],
                                    cfg.odometry_variance)

    def apparent(pose: np.ndarray) -> np.ndarray:  # the evader seen from the true pose, placed by the belief
        x, y = world_to_reduced(true, evader).T
        s, c = np.sin(pose[:, 2]), np.cos(pose[:, 2])
        return np.column_stack((pose[:, 0] + x * s + y * c, pose[:, 1] - x * c + y * s)) - evader

    d = apparent(believed)
    predicted = Q.reshape(2, 2)
    np.testing.assert_allclose(np.cov(d.T), predicted, rtol=0.08, atol=0.08 * np.sqrt(np.prod(np.diag(predicted))))
    sigma = np.sqrt(np.diag(predicted) / n)
    assert np.all(np.abs(d.mean(axis=0)) < 4 * sigma + 1e-6)
    assert np.max(np.abs(apparent(raw_believed).mean(axis=0)) / sigma) > 50  # the slip's bias, uncorrected


def test_advance_removes_the_slip_bias_and_grows_the_position_noise() -> None:
    cfg = FilterConfig(odometry_std=0.01, slip=0.03, slip_bias=True)
    vp = VisualPursuer("conventional", aux_frames=AUX, filter=cfg)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    R = (1e-4, 0.0, 0.0, 1e-4)
    vp.filter.start((0.5, 2.0), R, 0.5)
    plain = EvaderFilter(FilterConfig())
    plain.start((0.5, 2.0), R, 0.5)
    vp._advance(1.0, 0.6)
    plain.predict(0.01)
    u1, u2 = 1.0 * 0.985, 0.6 * 0.985
    pose = ddr_pose_after_floats(0.0, 0.0, math.pi / 2, 0.5 * (u1 + u2), (u2 - u1) / (2 * PARAMS.b), 0.01)
    assert vp.pose == pose
    Q = odometry_process_noise(u1, u2, 0.01, PARAMS.b, pose[2], 0.5 - pose[0], 2.0 - pose[1], cfg.odometry_variance)
    np.testing.assert_allclose(vp.filter.P[:2, :2] - plain.P[:2, :2], np.reshape(Q, (2, 2)), rtol=1e-9, atol=1e-18)
    np.testing.assert_array_equal(vp.filter.P[2:, 2:], plain.P[2:, 2:])


def test_the_drift_aware_filter_lowers_the_state_error() -> None:
    """Under the realistic odometry alone (encoder noise 1 %, slip up to 3 %), the filter that removes the
    expected slip and counts the dead reckoning's error as process noise tracks better over three games."""
    world = Sensing.preset("ideal", odometry=REALISTIC_ODOMETRY)
    aware = FilterConfig(odometry_std=0.01, slip=0.03, slip_bias=True)
    errors = {}
    for name, cfg in (("unaware", FilterConfig()), ("aware", aware)):
        errors[name] = sum(
            _ok_error(simulate(VisualPursuer("conventional", estimator="pattern", aux_frames=AUX, filter=cfg),
                               UnpredictableEvader(), start, seed=0, sensing=world, max_time=8.0))
            for start in ((1.07, 1.97), (2.0, 3.0), (-1.5, 2.0))
        )
    assert errors["aware"] < errors["unaware"]


# --- the pattern fit's measurement covariance ------------------------------------------------------


def test_the_pattern_fit_gives_its_own_measurement_covariance() -> None:
    """estimator="pattern" with fit_covariance: sigma_b^2 (J^T J)^-1 of the fit over the markers seen (J checked
    by finite differences of the bearings), its radial / lateral stds times the gains, in the odometry frame."""
    cfg = FilterConfig(fit_covariance=True)
    vp = VisualPursuer("conventional", estimator="pattern", noise=None, filter=cfg)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    evader = np.array([0.5, 2.0])
    img = vp.sensor.render(np.array([0.0, 0.0, math.pi / 2]), evader, 0.4, None)
    vp.act(img)
    rec = vp.episode_record()
    assert rec["status"][0] == STATUS_OK
    raw = tuple(rec["raw"][0])
    cov = vp._pattern_fit_covariance(raw)
    assert cov is not None
    fit = vp.estimator.last_fit  # the markers the fit took, and its pose
    state, mxy = np.asarray(fit.state, dtype=float), vp.estimator.markers_xy[fit.assignment >= 0]
    eps, e = 1e-6, np.eye(3)
    J = np.column_stack([marker_bearings(state + eps * e[i], mxy) - marker_bearings(state - eps * e[i], mxy)
                         for i in range(3)]) / (2 * eps)
    expected = vp._sigma_b**2 * np.linalg.inv(J.T @ J)[:2, :2]
    np.testing.assert_allclose(cov, expected, rtol=1e-5)
    # the measurement covariance: gains along / across the line of sight, rotated to the odometry frame (at the
    # start pose theta = pi/2 the reduced frame's x is the odometry's x, its y the odometry's y)
    start = (0.0, 0.0, math.pi / 2)
    u = np.array(raw) / math.hypot(*raw)
    L = np.column_stack((u, [-u[1], u[0]]))
    G = L @ np.diag([cfg.range_gain, cfg.bearing_gain]) @ L.T
    np.testing.assert_allclose(np.reshape(vp._measurement_cov(raw, start), (2, 2)), G @ cov @ G.T, rtol=1e-9)
    plain = VisualPursuer("conventional", estimator="pattern", noise=None)
    plain.reset(PARAMS, np.random.default_rng(0), 0.01)
    plain.initialize_standalone()
    plain.act(img)
    # by default the trifocal model
    assert not np.allclose(plain._measurement_cov(raw, start), vp._measurement_cov(raw, start))
