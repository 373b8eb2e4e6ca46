"""Tests of the visual pursuer (Sec. 4, Algorithm 1, Theorem 2): images in, Theorem 1 wheel speeds out."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from policies.evaders import BarrierHuggerEvader, OptimalEvader, StraightLineEvader, UnpredictableEvader
from policies.pursuers import FeedbackPursuer
from policies.registry import make_pursuer
from policies.visual import (
    STATUS_FEW_MARKERS,
    STATUS_OK,
    STATUS_OUT_OF_VIEW,
    VisualPursuer,
    join_truth,
)
from pursuit_env.cameras import ImageNoise
from pursuit_env.envs.simulate import simulate
from pursuit_env.params import GameParams
from pursuit_env.sensing import InitializationViews, VisualObservation
from pursuit_env.vision.detection import detect_markers

PARAMS = GameParams()
N05 = ImageNoise(0.5)  # the reference image noise the world renders with
AUX = 40  # auxiliary frames where the test is not about accuracy (the default 400 costs ~0.4 s per reset)
CAMERAS = ("conventional", "omnidirectional")


def _pursuer_after_one_frame(start: tuple[float, float]) -> tuple[VisualPursuer, np.ndarray]:
    vp = VisualPursuer("conventional", noise=None)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    pose = np.array([0.0, 0.0, math.pi / 2])
    img = vp.sensor.render(pose, np.array(start), math.atan2(-start[1], -start[0]), None)
    vp.act(img)
    return vp, img


def test_out_of_view_rotates_towards_the_last_sighting() -> None:
    vp, img = _pursuer_after_one_frame((1.5, 2.0))  # evader on the right
    u = vp.act(np.zeros_like(img))
    assert vp.episode_record()["status"][-1] == STATUS_OUT_OF_VIEW
    assert np.allclose(u, [PARAMS.v_pursuer, -PARAMS.v_pursuer])  # clockwise, in place
    vp, img = _pursuer_after_one_frame((-1.5, 2.0))
    assert np.allclose(vp.act(np.zeros_like(img)), [-PARAMS.v_pursuer, PARAMS.v_pursuer])


def test_too_few_markers_uses_the_measured_bearing() -> None:
    vp, img = _pursuer_after_one_frame((1.5, 2.0))
    px = detect_markers(img, vp.detector)
    keep = np.zeros_like(img)
    for cu, cv in px[:2]:  # leave 2 markers (the estimator needs 4)
        y0, x0 = int(cv) - 6, int(cu) - 6
        keep[y0 : y0 + 13, x0 : x0 + 13] = img[y0 : y0 + 13, x0 : x0 + 13]
    u = vp.act(keep)
    rec = vp.episode_record()
    assert rec["status"][-1] == STATUS_FEW_MARKERS and rec["n_visible"][-1] == 2
    assert rec["state"][-1][0] > 0.5  # still to the right, at the predicted range
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= PARAMS.v_pursuer)


def test_act_rejects_what_is_not_a_camera_image() -> None:
    vp = VisualPursuer("conventional", noise=None)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    with pytest.raises(ValueError, match="uint8"):
        vp.act(np.array([1.07, 1.97]))
    with pytest.raises(ValueError, match="camera is 640x480"):
        vp.act(np.zeros((10, 10, 3), np.uint8))


def test_pursuer_sees_only_the_worlds_sensing_and_its_actions_are_a_function_of_it() -> None:
    """No ground truth: act() only receives the world's VisualObservations (a uint8 camera frame and the
    wheel encoders' reading) and reset only the world's initialization views; replaying the recorded views and
    observations to a fresh pursuer with no simulator at all reproduces every wheel speed bit for bit."""
    vp = VisualPursuer("conventional", aux_frames=AUX)
    seen: list[object] = []
    init_frames: list[np.ndarray] = []
    act, receive = vp.act, vp.receive_initialization

    def spy_act(obs: object) -> np.ndarray:
        seen.append(obs)
        return act(obs)

    def spy_receive(views: InitializationViews) -> None:
        take = views.frame

        def record(pose: np.ndarray) -> np.ndarray:
            img = take(pose)
            init_frames.append(img.copy())
            return img

        views.frame = record  # type: ignore[method-assign]
        receive(views)

    vp.act, vp.receive_initialization = spy_act, spy_receive  # type: ignore[method-assign]
    ep = simulate(vp, OptimalEvader(), (1.07, 1.97), seed=3, noise=ImageNoise(0.5), max_time=1.0)
    assert all(isinstance(o, VisualObservation) for o in seen) and len(seen) == len(ep.wheel_speeds)
    assert all(o.image.dtype == np.uint8 and o.image.shape == (480, 640, 3) for o in seen)
    assert seen[0].odometry is None and all(o.odometry is not None for o in seen[1:])
    assert len(init_frames) == 2 * AUX  # I1 and I2
    frames = iter(init_frames)
    views = InitializationViews(vp.camera, vp.pattern, AUX, render=lambda pose: next(frames))
    replay = VisualPursuer("conventional", aux_frames=AUX)
    replay.reset(ep.params, np.random.default_rng(3).spawn(3)[0], ep.dt)
    replay.receive_initialization(views)
    u = np.array([replay.act(o) for o in seen])
    assert np.array_equal(u, ep.wheel_speeds)
    assert "true" not in ep.extras["pursuer"]  # the record holds estimates only; join_truth adds truth
    rec = join_truth(ep)
    assert rec["true"].shape == rec["state"].shape and np.all(rec["error"] < 0.1)


def test_same_seed_same_game_bit_for_bit() -> None:
    a = simulate(
        VisualPursuer("omni", aux_frames=AUX), UnpredictableEvader(), (1.5, 0.75), seed=5, max_time=0.5, noise=N05
    )
    b = simulate(
        VisualPursuer("omni", aux_frames=AUX), UnpredictableEvader(), (1.5, 0.75), seed=5, max_time=0.5, noise=N05
    )
    assert np.array_equal(a.wheel_speeds, b.wheel_speeds)
    assert np.array_equal(a.extras["pursuer"]["raw"], b.extras["pursuer"]["raw"], equal_nan=True)


def test_cli_plays_the_visual_pursuer(capsys: pytest.CaptureFixture[str]) -> None:
    from pursuit_env.cli import main

    argv = ["play", "--pursuer", "visual-conventional", "--evader", "optimal", "--start", "1.07,1.97", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["captured"] and abs(out["capture_time"] - out["game_value"]) < 0.1
    assert repr(make_pursuer("visual-omni:svd")) == "VisualPursuer(camera='omnidirectional', estimator='svd')"


def test_fixed_pursuer_of_the_evader_env_and_the_parallel_env() -> None:
    from pursuit_env.envs import parallel_env
    from pursuit_env.envs.single_agent import EvaderEnv

    env = EvaderEnv(pursuer=VisualPursuer("conventional", aux_frames=AUX), start=(1.07, 1.97))
    env.reset(seed=0)
    for _ in range(20):
        _, _, term, trunc, _ = env.step(np.array([0.0, 1.0], np.float32))
    assert env.pursuer.episode_record()["status"].tolist() == [STATUS_OK] * 20
    penv = parallel_env(pursuer_obs="image", camera="omnidirectional", start=(1.5, 0.75), noise=ImageNoise(0.5))
    penv.reset(seed=0)
    vp = VisualPursuer("omnidirectional", aux_frames=AUX)
    vp.reset(penv.world.params, penv.world.p_rng, penv.world.dt)
    for _ in range(20):
        obs = penv.policy_observation("pursuer_0")
        u = vp.act(obs).astype(np.float32)
        penv.step({"pursuer_0": u, "evader_0": np.array([1.0, 0.0], np.float32)})
    assert vp.episode_record()["status"].tolist() == [STATUS_OK] * 20


# --- Theorem 2 (Sec. 5) -------------------------------------------------------------------------------


def max_bearing_until_capture(camera: str, evader: object, start: tuple[float, float], seed: int) -> float:
    ep = simulate(VisualPursuer(camera, aux_frames=AUX), evader, start, seed=seed, max_time=10.0, noise=N05)
    assert ep.captured
    q = ep.reduced_state[:-1]
    return float(np.max(np.abs(np.arctan2(q[:, 0], q[:, 1]))))


def test_theorem2_default_fov_keeps_the_evader_in_view() -> None:
    """Half-FOV 65 deg > S = 60 deg: from a start in view the evader stays in view until capture."""
    half = VisualPursuer("conventional").camera.half_fov
    assert half > PARAMS.S
    for evader, start in ((BarrierHuggerEvader(), (1.1, 0.9)), (StraightLineEvader(0.0), (1.8, 1.0))):
        assert max_bearing_until_capture("conventional", evader, start, 0) < half


def test_theorem2_narrow_fov_loses_the_evader() -> None:
    """Half-FOV 40 deg < S: in Region I the pursuer drives straight while the evader's bearing grows past 40."""
    half = VisualPursuer("conventional-narrow").camera.half_fov
    assert half < PARAMS.S
    start = (1.3 * math.sin(math.radians(20)), 1.3 * math.cos(math.radians(20)))  # 20 deg: in view
    assert max_bearing_until_capture("conventional-narrow", OptimalEvader(), start, 0) > half


# --- the paper's Sec. 6.2 / 6.3 games -----------------------------------------------------------------

SEC6 = [
    ("conventional", (1.07, 1.97), OptimalEvader),
    ("conventional", (1.07, 1.97), UnpredictableEvader),
    ("omnidirectional", (1.5, 0.75), UnpredictableEvader),
]


def test_boundary_layer_scales_with_the_bearing_noise_and_is_validated() -> None:
    vp = VisualPursuer("conventional", aux_frames=AUX)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    assert vp._boundary_layer_rad == pytest.approx(0.3 * 0.5 / vp.camera.fx)
    quiet = VisualPursuer("conventional", noise=None, boundary_layer=0.0)
    quiet.reset(PARAMS, np.random.default_rng(0), 0.01)
    quiet.initialize_standalone()
    assert quiet._boundary_layer_rad == 0.0
    for bad in (-0.1, math.nan, True, "wide"):
        with pytest.raises(ValueError, match="boundary_layer"):
            VisualPursuer(boundary_layer=bad)


@pytest.mark.slow
@pytest.mark.parametrize("camera", CAMERAS)
def test_regret_against_the_optimal_evader_is_within_the_discretization_error(camera: str) -> None:
    """The league's claim (docs/league.md) on four of its starts, the worst ones without the boundary layer."""
    from pursuit_env.experiments.league import league_starts, start_cone
    from pursuit_env.game.value import game_value

    spec = "visual-conventional" if camera == "conventional" else "visual-omni"
    starts = league_starts(20, 0, half_angle=start_cone(spec))[4:8]
    regret = {}
    for layer in (0.0, 0.3):
        regret[layer] = []
        for i, s in enumerate(starts, start=4):
            ep = simulate(
                VisualPursuer(camera, boundary_layer=layer), OptimalEvader(), tuple(s), seed=1000 * i, noise=N05
            )
            assert ep.captured
            regret[layer].append(ep.capture_time - float(game_value(*s, PARAMS)))
    assert max(regret[0.3]) < 2 * 0.01
    assert np.mean(regret[0.3]) < 0.5 * np.mean(regret[0.0])


@pytest.mark.slow
def test_sec62_conventional_vs_optimal_matches_the_feedback_pursuer() -> None:
    ref = simulate(FeedbackPursuer(), OptimalEvader(), (1.07, 1.97), seed=0)
    ep = simulate(VisualPursuer("conventional"), OptimalEvader(), (1.07, 1.97), seed=0, noise=N05)
    assert ep.captured and abs(ep.capture_time / ref.capture_time - 1) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("noise", [0.0, 0.5])
@pytest.mark.parametrize(("camera", "start", "evader"), SEC6)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sec6_games_from_images(camera: str, start: tuple, evader: type, noise: float, seed: int) -> None:
    ref = simulate(FeedbackPursuer(), evader(), start, seed=seed)
    vp = VisualPursuer(camera, noise=ImageNoise(noise) if noise else None)
    ep = simulate(vp, evader(), start, seed=seed, noise=vp.sensor.noise)
    assert ep.captured and abs(ep.capture_time / ref.capture_time - 1) < 0.02


def test_theorem2_with_the_bodys_extent_counts_the_markers_in_view() -> None:
    """Theorem 2 keeps the centre's bearing inside the half-FOV; the markers spread R around it. Frame by frame,
    wherever half-FOV - |phi| >= asin(R / r) all 9 markers are in the image, and the count the geometry gives
    is the count of markers the pursuer could detect."""
    from pursuit_env.experiments.studies.theorem2 import all_markers_condition, markers_in_view

    vp = VisualPursuer("conventional", aux_frames=AUX)
    ep = simulate(vp, StraightLineEvader(0.0), (2.2, 1.3), seed=0, max_time=10.0, noise=N05)
    assert ep.captured
    counts = markers_in_view(ep, vp.camera, vp.pattern)
    ok = all_markers_condition(ep, vp.camera, vp.pattern)
    assert ok.any() and np.all(counts[ok] == 9)
    q = ep.reduced_state[:-1]
    assert np.max(np.abs(np.arctan2(q[:, 0], q[:, 1]))) < vp.camera.half_fov  # Theorem 2: the centre stays in
    detected = ep.extras["pursuer"]["n_visible"]
    assert np.all(detected <= counts) and counts.min() >= vp.estimator.min_points


def test_a_distorted_lens_is_undone_with_the_cameras_model() -> None:
    """On a lens with the realistic preset's radial distortion the pursuer adopts the world camera's model and
    undoes it: its 1D points (Eq. 23) are the distortion-free camera's, and the Sec. 6.2 game ends as on an
    ideal lens."""
    from pursuit_env.cameras.models import REALISTIC_DISTORTION  # noqa: PLC0415
    from pursuit_env.sensing import Sensing  # noqa: PLC0415

    distorted = Sensing.preset("ideal", distortion=REALISTIC_DISTORTION)
    vp = VisualPursuer("conventional", aux_frames=AUX)
    ep = simulate(vp, OptimalEvader(), (1.07, 1.97), seed=1, noise=N05, sensing=distorted, max_time=5.0)
    assert vp.camera.is_distorted and (vp.camera.k1, vp.camera.k2) == REALISTIC_DISTORTION
    ideal_cam = vp.camera.without_distortion()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-1.5, 1.5, 50), rng.uniform(-0.8, 0.8, 50), rng.uniform(1.5, 4.0, 50)])
    px_distorted, _ = vp.camera.project(pts)  # camera frame: X right, Y up, Z forward
    px_ideal, _ = ideal_cam.project(pts)
    assert np.abs(px_distorted - px_ideal).max() > 1.0  # the lens moves the markers by pixels...
    np.testing.assert_allclose(vp.undistorted(px_distorted), px_ideal, atol=1e-6)  # ...which the pursuer undoes
    plain = simulate(VisualPursuer("conventional", aux_frames=AUX), OptimalEvader(), (1.07, 1.97), seed=1,
                     noise=N05, max_time=5.0)
    assert ep.captured and plain.captured and abs(ep.capture_time - plain.capture_time) <= 0.02


def test_self_calibration_on_a_distorted_lens_is_refused_naming_the_fix() -> None:
    from pursuit_env.cameras.models import REALISTIC_DISTORTION  # noqa: PLC0415
    from pursuit_env.sensing import Sensing  # noqa: PLC0415

    vp = VisualPursuer("conventional", intrinsics="self-calibrate", aux_frames=AUX)
    with pytest.raises(ValueError, match=r"radial distortion k1=-0.01.*intrinsics=None"):
        simulate(vp, OptimalEvader(), (1.07, 1.97), seed=0, max_time=0.1,
                 sensing=Sensing.preset("ideal", distortion=REALISTIC_DISTORTION))


def test_the_pursuer_adopts_the_worlds_single_target_and_refuses_several() -> None:
    from pursuit_env.cameras.markers import MarkerPattern  # noqa: PLC0415
    from pursuit_env.sensing import Sensing  # noqa: PLC0415

    small = MarkerPattern(scale=0.6)
    vp = VisualPursuer("omnidirectional", aux_frames=AUX)
    assert vp.pattern != small
    ep = simulate(vp, OptimalEvader(), (1.5, 0.75), seed=0, noise=N05, pattern=small, max_time=0.3)
    assert vp.pattern == small and len(ep.wheel_speeds) == 30
    with pytest.raises(ValueError, match="estimates from one target.*carries 4 copies"):
        simulate(VisualPursuer("omnidirectional", aux_frames=AUX), OptimalEvader(), (1.5, 0.75), seed=0,
                 max_time=0.1, sensing=Sensing.preset("ideal", targets=4))


def test_too_few_markers_in_the_auxiliary_views_leaves_the_pursuer_on_bearings_not_crashed() -> None:
    """Under occlusion and distractors the initialization views can show fewer markers than the estimator
    needs: the episode then runs on the markers' bearings (Theorem 1 on the predicted range), no exception."""
    vp = VisualPursuer("conventional", aux_frames=1)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    black = np.zeros((480, 640, 3), np.uint8)
    vp.receive_initialization(InitializationViews(vp.camera, vp.pattern, 1, render=lambda pose: black))
    assert "at least 4 markers" in vp.initialization_failure and not vp.estimator.initialized
    img = vp.sensor.render(np.array([0.0, 0.0, math.pi / 2]), np.array([0.5, 2.5]), 0.3, np.random.default_rng(2))
    u = vp.act(img)
    assert np.all(np.isfinite(u)) and vp._log["status"][-1] == STATUS_FEW_MARKERS
    # the next episode with good views estimates again
    vp.reset(PARAMS, np.random.default_rng(1), 0.01)
    vp.initialize_standalone()
    assert vp.initialization_failure == "" and vp.estimator.initialized


def test_the_pattern_estimator_estimates_through_occlusion() -> None:
    """estimator="pattern" fits the pose to whichever markers are seen, given the pattern: under self-occlusion,
    where the trifocal tensor loses the markers common to the auxiliary views, it still captures."""
    from dataclasses import replace  # noqa: PLC0415

    from pursuit_env.sensing import IDEAL  # noqa: PLC0415

    occluded = replace(IDEAL, noise=N05, occlusion=True)
    start = (0.9, 2.6)
    default = simulate(VisualPursuer("conventional", aux_frames=AUX), OptimalEvader(), start, seed=0,
                       sensing=occluded, max_time=8.0)
    pattern = simulate(VisualPursuer("conventional", estimator="pattern", aux_frames=AUX), OptimalEvader(), start,
                       seed=0, sensing=occluded, max_time=8.0)
    law = simulate(FeedbackPursuer(), OptimalEvader(), start, seed=0)
    assert not default.captured
    assert pattern.captured and pattern.capture_time < law.capture_time + 0.3


def test_four_targets_and_the_pattern_estimator_make_occlusion_cost_nothing() -> None:
    """Sec. 5's remedy: with copies of the target around the body the pattern fit always sees markers of one."""
    from dataclasses import replace  # noqa: PLC0415

    from pursuit_env.game.value import game_value  # noqa: PLC0415
    from pursuit_env.sensing import IDEAL  # noqa: PLC0415

    world = replace(IDEAL, noise=N05, occlusion=True, targets=4)
    start = (0.9, 2.6)
    ep = simulate(VisualPursuer("omnidirectional", estimator="pattern", aux_frames=AUX), OptimalEvader(), start,
                  seed=0, sensing=world, max_time=8.0)
    assert ep.captured and ep.capture_time - float(game_value(*start)) < 0.03
    with pytest.raises(ValueError, match="estimates from one target"):
        simulate(VisualPursuer("omnidirectional", aux_frames=AUX), OptimalEvader(), start, seed=0, sensing=world,
                 max_time=0.1)
