"""The visual pursuer with unknown intrinsics: Algorithm 1 step 3 at reset (issue 5)."""

import numpy as np
import pytest

from policies import OptimalEvader
from policies.visual import VisualPursuer
from pursuit_env import GameParams, simulate
from pursuit_env.cameras import ImageNoise, PinholeCamera
from pursuit_env.vision.calibration import CalibrationError

PARAMS = GameParams()


def test_self_calibration_recovers_the_intrinsics_at_reset():
    vp = VisualPursuer("conventional", intrinsics="self-calibrate")
    assert vp.intrinsics is None  # unknown until the calibration views are taken
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    fx, u0 = vp.intrinsics
    assert vp.calibration is not None and vp.calibration.ok
    assert abs(fx - vp.camera.fx) / vp.camera.fx < 0.02  # the recipe's goal at 0.5 px
    assert abs(u0 - vp.camera.u0) < 2.0


def test_self_calibration_reports_failure_instead_of_a_wrong_calibration():
    vp = VisualPursuer("conventional", intrinsics="self-calibrate", noise=ImageNoise(pixel_std=3.0), aux_frames=1)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    with pytest.raises(CalibrationError, match="self-calibration failed"):
        vp.initialize_standalone()


def test_self_calibration_bad_arguments():
    with pytest.raises(ValueError, match="conventional camera only"):
        VisualPursuer("omnidirectional", intrinsics="self-calibrate")
    with pytest.raises(ValueError, match="mount_offset"):
        VisualPursuer(PinholeCamera.from_half_fov(np.deg2rad(65), mount_offset=0.2), intrinsics="self-calibrate")
    with pytest.raises(ValueError, match="self-calibrate"):
        VisualPursuer("conventional", intrinsics="guess")


@pytest.mark.slow
def test_self_calibrated_pursuer_plays_the_section_6_2_game_like_the_calibrated_one():
    truth = simulate(VisualPursuer("conventional"), OptimalEvader(), (1.07, 1.97), seed=1, noise=ImageNoise(0.5))
    calibrated = simulate(
        VisualPursuer("conventional", intrinsics="self-calibrate"),
        OptimalEvader(),
        (1.07, 1.97),
        seed=1,
        noise=ImageNoise(0.5),
    )
    assert truth.captured and calibrated.captured
    assert abs(calibrated.capture_time - truth.capture_time) <= 0.02 * truth.capture_time
