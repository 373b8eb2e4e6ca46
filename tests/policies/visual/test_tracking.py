"""Tests of the visual pursuer's per-frame tracking (Sec. 4, Algorithm 1 steps 4-7): pixels -> 1D points ->
trifocal estimate, and the degenerate case of the current view equal to an auxiliary view."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies.visual import STATUS_DEGENERATE, VisualPursuer, aux_camera_pose
from pursuit_env.cameras import ImageNoise, observe
from pursuit_env.game.kinematics import world_to_reduced
from pursuit_env.params import GameParams
from pursuit_env.vision.detection import detect_markers
from pursuit_env.vision.trifocal import TrifocalEstimator

PARAMS = GameParams()
AUX = 40  # auxiliary frames where the test is not about accuracy (the default 400 costs ~0.4 s per reset)
CAMERAS = ("conventional", "omnidirectional")


def exact_pixels(vp: VisualPursuer, pose: np.ndarray, evader: np.ndarray, psi: float) -> np.ndarray:
    """Marker pixels straight from the camera model (no rendering), NaN where not visible."""
    ob = observe(vp.camera, vp.pattern.world_points(float(evader[0]), float(evader[1]), psi), pose)
    return np.where(ob.visible[:, None], ob.pixels, np.nan)


def random_scene(rng: np.random.Generator, camera: str) -> tuple[np.ndarray, np.ndarray, float]:
    """A pursuer anywhere; the evader 1-5 m away, inside +-50 deg for the pinhole, any body heading."""
    pose = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)])
    r = rng.uniform(1.0, 5.0)
    a = rng.uniform(-0.9, 0.9) if camera == "conventional" else rng.uniform(-np.pi, np.pi)
    heading = pose[2] - a  # bearing a, positive to the right of the heading
    evader = pose[:2] + r * np.array([math.cos(heading), math.sin(heading)])
    return pose, evader, rng.uniform(-np.pi, np.pi)


def exact_pursuer(camera: str, estimator: str) -> VisualPursuer:
    """A pursuer whose auxiliary views come straight from the camera model (Algorithm 1's geometry)."""
    vp = VisualPursuer(camera, estimator, noise=None, filter=None)
    u, v = (
        vp.points_1d(exact_pixels(vp, aux_camera_pose(d, 0.0), np.zeros(2), math.pi / 2))
        for d in (vp.d_e + vp.d_i, vp.d_e)
    )
    vp.estimator.initialize(u, v)
    return vp


@pytest.mark.parametrize("camera", CAMERAS)
@pytest.mark.parametrize("estimator", ["constrained", "svd", "constrained-linear"])
def test_noise_free_estimates_are_exact_through_the_pipeline(camera: str, estimator: str) -> None:
    """Camera-model pixels -> 1D points (Eq. 23 / [sin t, cos t]) -> tensor -> Eq. 29 give the true reduced
    state to 1e-9 relative over many random poses, so the twin (-x, -y) is never picked."""
    rng = np.random.default_rng(1)
    vp = exact_pursuer(camera, estimator)
    worst = 0.0
    checked = 0
    for _ in range(80):
        pose, evader, psi = random_scene(rng, camera)
        pixels = exact_pixels(vp, pose, evader, psi)
        if estimator == "svd" and np.isfinite(pixels[:, 0]).sum() < 7:
            continue  # close by, the 0.9 m pattern's low markers leave the mirror's elevation band
        res = vp.estimate_frame(pixels)
        truth = world_to_reduced(pose, evader)
        assert res.ok, res.reason
        checked += 1
        worst = max(worst, float(np.hypot(*(res.position - truth)) / np.hypot(*truth)))
    assert checked >= 60 and worst < 1e-9


@pytest.mark.parametrize("camera", CAMERAS)
def test_noise_free_images_are_limited_by_the_renderer_only(camera: str) -> None:
    rng = np.random.default_rng(2)
    vp = VisualPursuer(camera, noise=None, filter=None)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    rel = []
    for _ in range(30):
        pose, evader, psi = random_scene(rng, camera)
        res = vp.estimate_frame(detect_markers(vp.sensor.render(pose, evader, psi, None), vp.detector))
        truth = world_to_reduced(pose, evader)
        assert res.ok
        rel.append(np.hypot(*(res.position - truth)) / np.hypot(*truth))
    assert np.median(rel) < 0.01  # sub-pixel rendering, not noise: ~0.1-0.5 % (docs/accuracy_visual.md)


def test_degenerate_tensor_triggers_the_drive_straight_fallback() -> None:
    """Algorithm 1: the current view equal to an auxiliary view (C3 = C2) makes the paper's SVD tensor
    degenerate (E > threshold): drive straight at +Vp."""
    vp = VisualPursuer("conventional", "svd", noise=None, filter=None)
    vp.reset(PARAMS, np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    img = vp.sensor.render(aux_camera_pose(vp.d_e, 0.0), np.zeros(2), math.pi / 2, None)
    res = vp.estimator.estimate(vp.points_1d(detect_markers(img, vp.detector)))
    assert not res.ok and res.degenerate and res.transfer_error > vp.estimator.e_threshold
    u = vp.act(img)
    assert vp.episode_record()["status"][0] == STATUS_DEGENERATE
    assert np.array_equal(u, [PARAMS.v_pursuer, PARAMS.v_pursuer])


@pytest.mark.parametrize("d", [1.0, 2.0])
def test_current_view_equal_to_an_auxiliary_view_drives_straight_with_either_estimator(d: float) -> None:
    """With w = v (C3 = C2) the constrained linear system loses its cos(phi3) column too (its estimate is
    ~9 % off and E stays small), so the pursuer tests the coincidence with I1/I2 directly."""
    for estimator in ("constrained", "svd"):
        vp = VisualPursuer("conventional", estimator, noise=ImageNoise(0.5), aux_frames=AUX)
        vp.reset(PARAMS, np.random.default_rng(0), 0.01)
        vp.initialize_standalone()
        img = vp.sensor.render(aux_camera_pose(d, 0.0), np.zeros(2), math.pi / 2, np.random.default_rng(1))
        assert np.array_equal(vp.act(img), [PARAMS.v_pursuer, PARAMS.v_pursuer])
        assert vp.episode_record()["status"][0] == STATUS_DEGENERATE


def test_estimator_rejects_too_few_points() -> None:
    est = TrifocalEstimator(1.0, 1.0, method="svd")
    pts = np.column_stack([np.linspace(-0.2, 0.2, 6), np.ones(6)])
    with pytest.raises(ValueError, match="at least 7"):
        est.initialize(pts, pts * [1.1, 1.0])
    with pytest.raises(ValueError, match="estimator must be one of"):
        VisualPursuer(estimator="ransac")
    with pytest.raises(ValueError, match="intrinsics"):
        VisualPursuer("omnidirectional", intrinsics=(150.0, 320.0))


def test_the_self_occlusion_test_on_floats_is_the_array_forms_and_falls_back_edge_on() -> None:
    """`TrackingMixin._visible_markers` decides each face's sign on Python floats (`tracking._facing_markers`);
    it must give the matrix product's answer everywhere, and hand a camera on a face's plane to it."""
    from policies.visual.tracking import _facing_markers

    vp = VisualPursuer("conventional", preset="robust")
    normals, on_face = vp._side_faces()
    body = vp.pattern.body_points[:, :2]
    faces = vp._marker_faces()
    rng = np.random.default_rng(3)
    for _ in range(3000):
        state = np.array([rng.uniform(-3, 3), rng.uniform(-1, 6), rng.uniform(-4, 4)])
        x, y, psi = state
        s, c = math.sin(psi), math.cos(psi)
        centre = np.array((-x * s + y * c, -x * c - y * s))
        expected = (on_face & ((centre - body) @ normals.T > 0.0)).any(axis=1)
        np.testing.assert_array_equal(vp._visible_markers(state), expected)
    # a camera in the plane of a face through one of its markers: within rounding of edge-on, no float answer
    marker = int(np.flatnonzero(on_face.any(axis=1))[0])
    face = int(np.flatnonzero(on_face[marker])[0])
    along = np.array((-normals[face, 1], normals[face, 0]))
    cx, cy = body[marker] + 3.0 * along
    assert _facing_markers(faces, float(cx), float(cy)) is None
