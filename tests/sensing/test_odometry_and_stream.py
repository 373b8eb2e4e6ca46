"""Wheel odometry (slip, encoder noise) and the frame stream (latency, drops)."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.sensing import FrameStream, Odometry, OdometryNoise


def test_exact_odometry_reads_and_moves_as_commanded() -> None:
    odo = Odometry(OdometryNoise(), np.random.default_rng(0))
    assert odo.wheels((0.3, -1.0)) == ((0.3, -1.0), (0.3, -1.0))


def test_slip_slows_the_wheels_and_the_encoders_do_not_see_it() -> None:
    odo = Odometry(OdometryNoise(slip=0.1), np.random.default_rng(0))
    trues, reads = zip(*(odo.wheels((1.0, -0.5)) for _ in range(2000)), strict=True)
    trues, reads = np.array(trues), np.array(reads)
    assert np.all(reads == [1.0, -0.5])  # no encoder noise: the reading is the command
    ratio = trues / [1.0, -0.5]
    assert np.all((ratio >= 0.9) & (ratio <= 1.0)) and abs(ratio.mean() - 0.95) < 0.005  # U(0, 0.1) slip


def test_encoder_noise_is_relative_and_seeded() -> None:
    a = Odometry(OdometryNoise(encoder_std=0.02), np.random.default_rng(3))
    b = Odometry(OdometryNoise(encoder_std=0.02), np.random.default_rng(3))
    ra = np.array([a.wheels((1.0, 1.0))[1] for _ in range(4000)])
    rb = np.array([b.wheels((1.0, 1.0))[1] for _ in range(4000)])
    assert np.array_equal(ra, rb)
    assert abs(ra.std() - 0.02) < 0.002 and abs(ra.mean() - 1.0) < 0.002


def test_latency_delivers_the_frame_of_k_steps_ago() -> None:
    stream = FrameStream(2, 0.0, None)
    got = [stream.push(k) for k in range(6)]
    assert got == [0, 0, 0, 1, 2, 3]  # the first frame stands in for the two before it


def test_dropped_frames_arrive_as_none_at_the_documented_rate() -> None:
    stream = FrameStream(0, 0.25, np.random.default_rng(1))
    got = [stream.push(k) for k in range(4000)]
    dropped = sum(g is None for g in got)
    assert abs(dropped / 4000 - 0.25) < 0.03
    assert all(g == k for k, g in enumerate(got) if g is not None)
    with pytest.raises(ValueError, match="rng"):
        FrameStream(0, 0.1, None)


def test_the_first_frame_of_an_episode_is_never_dropped() -> None:
    for seed in range(20):
        stream = FrameStream(1, 0.9, np.random.default_rng(seed))
        assert stream.push("first") == "first"
        assert sum(stream.push(k) is None for k in range(200)) > 150  # later frames drop at the rate
