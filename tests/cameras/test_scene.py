"""The realistic renderer (pursuit_env.cameras.scene): identity with render_markers, determinism, and each
effect doing what docs/realistic.md says it does."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import OmnidirectionalCamera, PinholeCamera, observe
from pursuit_env.cameras.render import ImageNoise, render_markers
from pursuit_env.cameras.scene import EFFECTS, SceneConfig, SceneRenderer, realistic_camera, save_examples
from pursuit_env.vision.detection import MarkerDetector, detect_markers
from tests.cameras.realistic_study import Tally, random_frames

PATTERN = MarkerPattern()
CAMERAS = {
    "conventional": PinholeCamera.default(),
    "distorted": realistic_camera("conventional"),
    "omnidirectional": OmnidirectionalCamera(),
}
AHEAD = np.array([0.0, 0.0, math.pi / 2])  # the start pose: at the origin facing +y


def _frames(cam, n: int, seed: int):
    return random_frames(cam, n, np.random.default_rng(seed))


@pytest.mark.parametrize("name", CAMERAS)
def test_default_config_is_render_markers_bit_for_bit(name):
    cam = CAMERAS[name]
    renderer = SceneRenderer(cam, PATTERN, SceneConfig(), np.random.default_rng(0))
    noise = ImageNoise(pixel_std=0.5, blur_sigma=0.7, drop_probability=0.1)
    for k, (pose, evader, psi, omega) in enumerate(_frames(cam, 60, 1)):
        for nz in (None, noise):
            plain = render_markers(cam, PATTERN, pose, evader, psi, noise=nz, rng=np.random.default_rng(k))
            mine = renderer.render(pose, evader, psi, omega=omega, noise=nz, rng=np.random.default_rng(k))
            assert np.array_equal(plain, mine)
    buf = np.full((cam.height, cam.width, 3), 7, np.uint8)
    out = renderer.render(pose, evader, psi, visible=np.ones(9, bool), out=buf)
    assert out is buf and np.array_equal(buf, render_markers(cam, PATTERN, pose, evader, psi))


def test_visible_mask_hides_exactly_the_masked_markers():
    cam = CAMERAS["conventional"]
    renderer = SceneRenderer(cam, PATTERN, SceneConfig.realistic(("background",)), np.random.default_rng(0))
    evader = np.array([0.0, 3.0])
    mask = np.ones(9, bool)
    mask[[2, 5]] = False
    full = detect_markers(renderer.render(AHEAD, evader, math.pi / 2))
    part = detect_markers(renderer.render(AHEAD, evader, math.pi / 2, visible=mask))
    assert np.isfinite(full[:, 0]).all()
    assert np.isnan(part[~mask]).all() and np.isfinite(part[mask]).all()
    with pytest.raises(ValueError, match="visible must be a bool array of shape"):
        renderer.render(AHEAD, evader, 0.0, visible=np.ones(8, bool))


@pytest.mark.parametrize("name", CAMERAS)
def test_same_seed_same_images_other_seed_other_images(name):
    cam = CAMERAS[name]
    frames = _frames(cam, 6, 2)
    noise = ImageNoise(pixel_std=0.5, drop_probability=0.05)

    def episode(seed: int) -> list[np.ndarray]:
        r = SceneRenderer(cam, PATTERN, SceneConfig.realistic(), np.random.default_rng(seed))
        return [r.render(p, e, psi, omega=om, noise=noise) for p, e, psi, om in frames]

    a, b, c = episode(5), episode(5), episode(6)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not any(np.array_equal(x, y) for x, y in zip(a, c, strict=True))
    # reset(rng) with the same seed replays the episode
    r = SceneRenderer(cam, PATTERN, SceneConfig.realistic(), np.random.default_rng(9))
    r.reset(np.random.default_rng(5))
    assert all(
        np.array_equal(r.render(p, e, psi, omega=om, noise=noise), x)
        for (p, e, psi, om), x in zip(frames, a, strict=True)
    )


@pytest.mark.parametrize("name", CAMERAS)
def test_background_is_unsaturated_and_never_detected(name):
    cam = CAMERAS[name]
    det = MarkerDetector()
    cfg = SceneConfig.realistic(("background", "illumination"))  # gains up to 1.2 x 1.15 clip some pixels
    hidden = np.zeros(9, bool)  # no markers: the background alone
    for seed in range(6):
        r = SceneRenderer(cam, PATTERN, cfg, np.random.default_rng(seed))
        for level in range(len(cfg.exposure_factors)):
            hsv = cv2.cvtColor(np.ascontiguousarray(r.background(level)), cv2.COLOR_BGR2HSV_FULL)
            lit = hsv[..., 2] >= det.min_value
            assert hsv[..., 1][lit].max() < det.min_saturation  # below the detector's saturation gate
        img = r.render(AHEAD, np.array([0.0, 2.0]), 0.0, visible=hidden)
        assert img.mean() > 30  # there is a background
        assert np.isnan(detect_markers(img)).all()


@pytest.mark.parametrize("name", ["conventional", "omnidirectional"])
def test_distractors_are_world_fixed_blobs_in_the_marker_colours(name):
    cam = CAMERAS[name]
    cfg = SceneConfig(n_distractors=60, distractor_size=(1.5, 3.0))
    r = SceneRenderer(cam, PATTERN, cfg, np.random.default_rng(3))
    lut = MarkerDetector().class_lut
    far = np.array([0.0, -40.0])  # the evader far behind: no markers in the images
    checked = 0
    for pose in (AHEAD, np.array([1.0, 2.0, 0.3]), np.array([-4.0, 9.0, -2.0])):
        img = r.render(pose, far, 0.0)
        hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV_FULL)
        layout = r.distractors
        cell = cfg.distractor_cell
        xy = layout.positions[:, :2] + cell * np.floor((pose[:2] - layout.positions[:, :2]) / cell + 0.5)
        P = np.column_stack((xy, layout.positions[:, 2]))
        obs = observe(cam, P, pose)
        sep = np.linalg.norm(obs.pixels[:, None] - obs.pixels[None], axis=-1)
        np.fill_diagonal(sep, np.inf)
        for k in np.flatnonzero(obs.visible & (np.nanmin(sep, axis=1) > 20)):
            u, v = np.rint(obs.pixels[k]).astype(int)
            if not (2 <= u < cam.width - 2 and 2 <= v < cam.height - 2):
                continue
            # the blob sits where the camera projects the distractor's world point, in its marker colour
            assert lut[hsv[v, u, 0], hsv[v, u, 1]] == layout.color_index[k]
            checked += 1
    assert checked >= 15
    # the attack surface: in a window around a lone distractor the detector reports it as its marker
    u, v = obs.pixels[k]
    found = detect_markers(img, roi=(int(u) - 12, int(v) - 12, int(u) + 13, int(v) + 13))
    assert np.flatnonzero(np.isfinite(found[:, 0])).tolist() == [layout.color_index[k]]
    assert np.linalg.norm(found[layout.color_index[k]] - obs.pixels[k]) < 0.1


def test_exposure_and_gain_scale_intensities_within_the_documented_range():
    cam = CAMERAS["conventional"]
    cfg = SceneConfig.realistic(("background", "illumination"), vignetting=0.0, shading=0.0)
    lo, hi = cfg.gain_range
    j = cfg.exposure_jitter
    gains = []
    for seed in range(8):
        r = SceneRenderer(cam, PATTERN, cfg, np.random.default_rng(seed))
        gains.append(r.gain)
        base = np.asarray(r.background(), float)  # exposure 1
        seen = set()
        for _ in range(40):
            img = r.render(AHEAD, np.array([0.0, -5.0]), 0.0).astype(float)
            e = r.last_exposure
            seen.add(e)
            assert 1 - j - 1e-12 <= e <= 1 + j + 1e-12
            assert np.any(np.isclose(e, cfg.exposure_factors))
            m = (base > 20) & (base < 200)  # neither dark (rounding) nor clipping
            ratio = np.median(img[m] / base[m])
            assert ratio == pytest.approx(e, abs=0.01)
        assert len(seen) >= 6  # the jitter does vary from frame to frame
    assert all(lo <= g <= hi for g in gains) and max(gains) - min(gains) > 0.2
    # markers take the same gain x exposure: a fully saturated marker channel reads 255 g e, clipped
    r = SceneRenderer(cam, PATTERN, replace(cfg, floor_brightness=0.0, wall_brightness=0.0), np.random.default_rng(1))
    for _ in range(20):
        img = r.render(AHEAD, np.array([0.0, 1.6]), math.pi / 2)
        peak = int(img.max())
        assert peak == min(255, round(255 * r.gain * r.last_exposure))


def _blob_extent(img: np.ndarray, marker: int) -> tuple[float, float, float]:
    """(horizontal extent, vertical extent, summed V) of a marker's pixels at >= half its peak V."""
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV_FULL)
    label = MarkerDetector().class_lut[hsv[..., 0], hsv[..., 1]]
    V = hsv[..., 2].astype(float)
    mine = label == marker
    core = mine & (V >= 0.5 * V[mine].max())
    ys, xs = np.nonzero(core)
    return xs.max() - xs.min() + 1.0, ys.max() - ys.min() + 1.0, float(V[mine].sum())


@pytest.mark.parametrize("name", ["conventional", "omnidirectional"])
def test_motion_blur_elongates_a_blob_along_the_motion_by_the_documented_length(name):
    cam = CAMERAS[name]
    pattern = MarkerPattern(marker_radius=0.06)  # ~6 px discs
    cfg = SceneConfig.realistic(("motion_blur",))
    assert cfg.exposure_time == 0.02
    r = SceneRenderer(cam, pattern, cfg, np.random.default_rng(0))
    marker = 0
    only = np.zeros(9, bool)
    only[marker] = True
    evader = np.array([0.8, 1.6]) if name == "conventional" else np.array([-1.3, 0.4])
    P = pattern.world_points(*evader, math.pi / 2)[marker]
    for omega in (1.0, -1.0, 3.0):
        still = r.render(AHEAD, evader, math.pi / 2, visible=only)
        blurred = r.render(AHEAD, evader, math.pi / 2, visible=only, omega=omega)
        h = 0.5 * omega * cfg.exposure_time
        ends = [cam.project(cam.to_camera_frame(P, AHEAD + (0.0, 0.0, a)))[0] for a in (-h, h)]
        L = float(np.linalg.norm(ends[1] - ends[0]))
        assert L > 2.0  # long enough to measure
        w0, h0, e0 = _blob_extent(still, marker)
        w1, h1, e1 = _blob_extent(blurred, marker)
        if name == "conventional":  # the motion is horizontal here
            assert abs(ends[1][1] - ends[0][1]) < 0.1 * L
            assert w1 - w0 == pytest.approx(L, abs=1.0)
            assert h1 == pytest.approx(h0, abs=1.0)
        else:  # along the circle about the mirror centre: measure along and across the chord
            d = (ends[1] - ends[0]) / L
            assert abs(d @ (0.5 * (ends[0] + ends[1]) - (cam.u0, cam.v0))) < 0.01 * L  # tangential
            assert math.hypot(w1 - w0, h1 - h0) == pytest.approx(L, abs=1.5)
        assert e1 == pytest.approx(e0, rel=0.06)  # the streak keeps the still disc's summed intensity
        # the turn's sense: turning left (omega > 0) sweeps the image to the right (u grows) ahead
        if name == "conventional":
            assert (ends[1][0] - ends[0][0]) * omega > 0


def test_motion_blur_keeps_the_centroid_and_needs_a_turn():
    cam = CAMERAS["conventional"]
    r = SceneRenderer(cam, PATTERN, SceneConfig.realistic(("motion_blur",)), np.random.default_rng(0))
    tally = Tally([])
    for pose, evader, psi, omega in _frames(cam, 80, 4):
        still = r.render(pose, evader, psi)
        assert np.array_equal(still, render_markers(cam, PATTERN, pose, evader, psi))  # no turn: no blur
        tally.add(detect_markers(still), detect_markers(r.render(pose, evader, psi, omega=omega)))
    row = tally.row()
    assert row["median_px"] < 0.06 and row["p95_px"] < 0.3 and row["lost"] < 0.01  # docs/realistic.md


@pytest.mark.filterwarnings("error")
def test_streaks_whose_ends_cannot_be_projected_fall_back_to_discs():
    cam = CAMERAS["conventional"]
    r = SceneRenderer(cam, PATTERN, SceneConfig.realistic(("motion_blur",)), np.random.default_rng(0))
    evader = np.array([1.5, 1.5])  # ahead-right: turned by +-2.5 rad, the markers fall behind the camera
    img = r.render(AHEAD, evader, 0.3, omega=250.0)  # no warning (filterwarnings: error), no crash
    # every blob drawn as its still disc: full brightness, centroids on the projections
    assert cv2.cvtColor(img, cv2.COLOR_BGR2HSV_FULL)[..., 2].max() == 255
    plain = render_markers(cam, PATTERN, AHEAD, evader, 0.3)
    np.testing.assert_allclose(detect_markers(img), detect_markers(plain), atol=0.01)
    # a fast turn streaks them all: long, dim streaks (the summed intensity spread over ~20-30 px)
    streaked = r.render(AHEAD, evader, 0.3, omega=10.0)
    assert cv2.cvtColor(streaked, cv2.COLOR_BGR2HSV_FULL)[..., 2].max() < 100
    assert np.count_nonzero(streaked.max(axis=2)) > 3 * np.count_nonzero(plain.max(axis=2))


def test_background_and_illumination_move_centroids_little():
    # docs/realistic.md: median ~0.12 px, p95 ~0.23 px for the background; illumination ~0.003 px
    for name in ("conventional", "omnidirectional"):
        cam = CAMERAS[name]
        for effect, med, p95 in (("background", 0.2, 0.35), ("illumination", 0.02, 0.08)):
            tally = Tally([])
            for ep in range(4):
                r = SceneRenderer(cam, PATTERN, SceneConfig.realistic((effect,)), np.random.default_rng(ep))
                for pose, evader, psi, _ in _frames(cam, 8, 10 + ep):
                    tally.add(
                        detect_markers(render_markers(cam, PATTERN, pose, evader, psi)),
                        detect_markers(r.render(pose, evader, psi)),
                    )
            row = tally.row()
            assert row["median_px"] < med and row["p95_px"] < p95, (name, effect, row)
            assert row["lost"] < 0.01 and row["wrong"] == 0, (name, effect, row)


def test_distorted_images_read_back_with_the_cameras_own_calibration():
    cam = CAMERAS["distorted"]
    r = SceneRenderer(cam, PATTERN, SceneConfig.realistic(("background",)), np.random.default_rng(0))
    errs, naive = [], []
    for pose, evader, psi, _ in _frames(cam, 40, 5):
        found = detect_markers(r.render(pose, evader, psi))
        obs = observe(cam, PATTERN.world_points(*evader, psi), pose)
        ok = np.isfinite(found[:, 0])
        errs.append(np.abs(cam.pixel_to_bearing(found[ok]) - obs.bearings[ok]))
        naive.append(np.abs(cam.without_distortion().pixel_to_bearing(found[ok]) - obs.bearings[ok]))
    e, n = np.degrees(np.concatenate(errs)), np.degrees(np.concatenate(naive))
    # knowing k1, k2: the background's ~0.1 px; ignoring them: the distortion's bearing error
    assert np.median(e) < 0.05 and np.median(n) > 3 * np.median(e) and np.percentile(n, 95) > 0.5


def test_realistic_groups_overrides_and_defaults():
    off = SceneConfig()
    assert not off.has_background and off.n_distractors == 0 and off.exposure_time == 0
    full = SceneConfig.realistic()
    assert full == SceneConfig.realistic(EFFECTS)
    assert full.n_distractors == 16 and full.exposure_time == 0.02 and full.gain_range == (0.6, 1.2)
    only = SceneConfig.realistic("distractors")
    assert only.n_distractors == 16 and not only.has_background and only.exposure_jitter == 0
    assert SceneConfig.realistic(n_distractors=3).n_distractors == 3
    with pytest.raises(ValueError, match="effects must be among"):
        SceneConfig.realistic(("fog",))
    with pytest.raises(ValueError, match="no option 'fog'"):
        SceneConfig.realistic(fog=1.0)
    assert len(full.exposure_factors) == 9 and full.exposure_factors[4] == 1.0
    assert full.exposure_factors.min() == pytest.approx(0.85) and full.exposure_factors.max() == pytest.approx(1.15)


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("floor_brightness", -0.1),
        ("floor_brightness", 1.5),
        ("wall_brightness", math.nan),
        ("texture_contrast", 2.0),
        ("texture_scale", 0.0),
        ("background_saturation", 0.5),  # would let background pixels through the detector's gate
        ("wall_distance", -1.0),
        ("n_distractors", -1),
        ("n_distractors", 2.5),
        ("n_distractors", True),
        ("distractor_cell", 0.0),
        ("distractor_height", (1.0, 0.5)),
        ("distractor_height", (-0.1, 0.5)),
        ("distractor_size", (0.0, 1.0)),
        ("distractor_size", 1.0),
        ("gain_range", (0.0, 1.0)),
        ("gain_range", (1.2, 0.6)),
        ("exposure_jitter", 1.0),
        ("exposure_levels", 0),
        ("vignetting", 1.0),
        ("shading", -0.2),
        ("exposure_time", -0.01),
        ("exposure_time", "20 ms"),
    ],
)
def test_bad_option_values_raise_naming_the_option(option, value):
    with pytest.raises(ValueError, match=f"SceneConfig.{option}"):
        SceneConfig(**{option: value})


def test_bad_renderer_arguments_raise():
    cam = CAMERAS["conventional"]
    with pytest.raises(ValueError, match="exposure_levels must be >= 2 when exposure_jitter > 0"):
        SceneConfig(exposure_jitter=0.1, exposure_levels=1)
    with pytest.raises(ValueError, match="rng must be a numpy Generator"):
        SceneRenderer(cam, PATTERN, SceneConfig(), 0)
    with pytest.raises(ValueError, match="config must be a SceneConfig"):
        SceneRenderer(cam, PATTERN, {"n_distractors": 3}, np.random.default_rng(0))
    r = SceneRenderer("omnidirectional", PATTERN, SceneConfig(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="omega must be a finite real number"):
        r.render(AHEAD, np.zeros(2), 0.0, omega=math.inf)
    with pytest.raises(ValueError, match="out must be a uint8 array"):
        r.render(AHEAD, np.zeros(2), 0.0, out=np.zeros((480, 640, 3)))


def test_save_examples_writes_the_documented_images(tmp_path):
    paths = save_examples(tmp_path)
    assert [p.name for p in paths] == [
        "realistic_conventional.png",
        "realistic_conventional_turning.png",
        "realistic_omnidirectional.png",
    ]
    for p in paths:
        img = cv2.imread(str(p))
        assert img.shape == (480, 640, 3) and img.std() > 10
    assert [cv2.imread(str(p)).tobytes() for p in save_examples(tmp_path / "again")] == [
        cv2.imread(str(p)).tobytes() for p in paths
    ]
