"""The per-frame fast paths of the camera models, the body's visibility and the scene renderer give the same bits
as the general (array) arithmetic they stand in for, on random inputs and the edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.cameras import models
from pursuit_env.cameras.body import BodySurface
from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import (
    REALISTIC_DISTORTION,
    OmnidirectionalCamera,
    PinholeCamera,
    heading_frame_transform,
)
from pursuit_env.cameras.scene import _clip

DISTORTED = [
    PinholeCamera.default(k1=REALISTIC_DISTORTION[0], k2=REALISTIC_DISTORTION[1]),
    PinholeCamera.default(k1=-0.02, k2=0.001),  # never folds: the bracket grows
    PinholeCamera.narrow(k1=0.05),  # pincushion, never folds
    PinholeCamera.narrow(k1=-0.1, k2=-0.01),
    PinholeCamera.narrow(k1=0.1, k2=-0.01),  # folds beyond the radius it reaches first: a zero derivative inside
]
IDS = ["realistic", "barrel+k2", "pincushion", "narrow-barrel", "pincushion-fold"]


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _normalized_cases(cam: PinholeCamera, rng: np.random.Generator) -> list[np.ndarray]:
    """Distorted normalized coordinates (n, 2) for n = 0 .. 32: the image and far beyond, the model's reach and
    fold, zeros of both signs, NaN, infinities, huge and subnormal values."""
    reach = cam.max_reach if math.isfinite(cam.max_reach) else 10.0
    fold = cam.fold_radius if math.isfinite(cam.fold_radius) else 10.0
    special = np.array(
        [
            [0.0, 0.0],
            [-0.0, 0.0],
            [0.0, -0.0],
            [reach, 0.0],
            [0.0, -reach],
            [np.nextafter(reach, 0.0), 0.0],
            [fold, 0.0],
            [fold / math.sqrt(2.0), fold / math.sqrt(2.0)],
            [np.nan, 0.3],
            [0.3, np.nan],
            [np.nan, np.nan],
            [np.inf, 0.0],
            [-np.inf, np.inf],
            [1e200, -1e200],
            [5e-324, 0.0],
            [1e-300, -1e-300],
            [cam.max_distorted_radius, 0.0],
        ]
    )
    cases = [np.zeros((0, 2)), special, special[:1], special[3:9]]
    for n in range(1, models._SCALAR_POINTS + 1):
        scale = rng.choice([0.1, 1.0, 1.2 * cam.max_distorted_radius, 3.0 * reach])
        cases.append(rng.uniform(-scale, scale, (n, 2)))
        mix = rng.uniform(-reach, reach, (n, 2))
        mix[rng.random((n, 2)) < 0.2] = np.nan
        cases.append(mix)
    return cases


@pytest.mark.parametrize("cam", DISTORTED, ids=IDS)
def test_scalar_undistortion_matches_the_array_path(cam, monkeypatch):
    rng = np.random.default_rng(0)
    cases = _normalized_cases(cam, rng)
    fast = [cam.undistort_normalized(xy) for xy in cases]
    monkeypatch.setattr(models, "_SCALAR_POINTS", -1)  # every size takes the array path
    for xy, got in zip(cases, fast, strict=True):
        with np.errstate(invalid="ignore", over="ignore"):  # the array path's bracket on infinite radii
            assert _same_bits(got, cam.undistort_normalized(xy)), xy


@pytest.mark.parametrize("cam", DISTORTED, ids=IDS)
def test_scalar_pixel_to_normalized_matches_the_array_path(cam, monkeypatch):
    rng = np.random.default_rng(1)
    cases = []
    for xy in _normalized_cases(cam, rng):
        with np.errstate(invalid="ignore", over="ignore"):
            cases.append(np.column_stack((cam.u0 + cam.fx * xy[:, 0], cam.v0 - cam.fy * xy[:, 1])))
    cases += [np.array([320.0, 240.0]), rng.uniform(0, 480, (2, 3, 2)), np.zeros((3, 0, 2))]  # other shapes
    fast = [cam.pixel_to_normalized(px) for px in cases]
    monkeypatch.setattr(models, "_SCALAR_POINTS", -1)
    for px, got in zip(cases, fast, strict=True):
        with np.errstate(invalid="ignore", over="ignore"):
            assert _same_bits(got, cam.pixel_to_normalized(px)), px


def test_large_inputs_take_the_array_path_and_agree(monkeypatch):
    cam = DISTORTED[0]
    px = np.random.default_rng(2).uniform(-50, 700, (500, 2))
    got = cam.pixel_to_normalized(px)
    monkeypatch.setattr(models, "_SCALAR_POINTS", 10**9)  # now even 500 points go scalar
    assert _same_bits(got, cam.pixel_to_normalized(px))


def _points_cam(rng: np.random.Generator, n: int) -> np.ndarray:
    P = rng.normal(0.0, 2.0, (n, 3))
    P[: n // 4, 2] = 0.0  # on the camera's plane
    P[n // 4 : n // 3] = 0.0  # the centre itself
    P[-5:] = [[np.nan, 0.0, 1.0], [0.0, 0.0, np.inf], [1e200, 1e200, 1.0], [1.0, 1.0, 1e-300], [0.1, 0.1, -0.0]]
    return rng.permutation(P)


def _pinhole_project_reference(cam: PinholeCamera, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`PinholeCamera.project` as first written."""
    Z = P[..., 2]
    front = Z > 0.0
    inv = np.divide(1.0, Z, out=np.full(Z.shape, np.nan), where=front)
    uv = P[..., :2] * inv[..., None]
    if cam.is_distorted:
        s = uv[..., 0] * uv[..., 0] + uv[..., 1] * uv[..., 1]
        front &= s < cam.fold_radius**2
        uv *= np.where(front, 1.0 + s * (cam.k1 + cam.k2 * s), np.nan)[..., None]
    uv *= (cam.fx, -cam.fy)
    uv += (cam.u0, cam.v0)
    inside = np.all((uv >= -0.5) & (uv < (cam.width - 0.5, cam.height - 0.5)), axis=-1)
    return uv, front & inside


def _omni_project_reference(cam: OmnidirectionalCamera, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`OmnidirectionalCamera.project` as first written."""
    norm = np.sqrt(np.einsum("...i,...i->...", P, P))
    with np.errstate(divide="ignore", invalid="ignore"):
        pz = P[..., 2] / norm
        k = cam.gamma / (norm * (pz + cam.xi))
    ok = (norm > 0.0) & (pz + cam.xi > 0.0)
    k = np.where(ok, k, np.nan)
    uv = np.stack((cam.u0 + k * P[..., 0], cam.v0 - k * P[..., 1]), axis=-1)
    lo, hi = math.sin(cam.min_elevation), math.sin(cam.max_elevation)
    inside = np.all((uv >= -0.5) & (uv < (cam.width - 0.5, cam.height - 0.5)), axis=-1)
    return uv, ok & (pz >= lo) & (pz <= hi) & inside


@pytest.mark.parametrize(
    "cam", [*DISTORTED, PinholeCamera(), OmnidirectionalCamera(), OmnidirectionalCamera(xi=0.8, width=320)]
)
def test_project_matches_its_reference_arithmetic(cam):
    rng = np.random.default_rng(3)
    reference = _pinhole_project_reference if isinstance(cam, PinholeCamera) else _omni_project_reference
    for shape in [(0,), (1,), (25,), (3, 25), (400,)]:
        P = _points_cam(rng, max(int(np.prod(shape)), 8))[: int(np.prod(shape))].reshape(shape + (3,))
        with np.errstate(invalid="ignore", over="ignore"):
            uv, vis = cam.project(P)
            ref_uv, ref_vis = reference(cam, P)
        assert _same_bits(uv, ref_uv) and _same_bits(vis, ref_vis)


@pytest.mark.parametrize("cam", [PinholeCamera(mount_offset=0.13), PinholeCamera.default(k1=-0.01)])
def test_pinhole_frame_transform_is_the_heading_frame_reordered(cam):
    rng = np.random.default_rng(4)
    for pose in rng.uniform(-50, 50, (200, 3)):
        M, t = cam.camera_frame_transform(pose)
        Mh, th = heading_frame_transform(pose, cam.mount_offset, cam.height_above_ground)
        reordered = Mh[:, [0, 2, 1]]
        assert _same_bits(M, reordered) and _same_bits(t, th[[0, 2, 1]])
        assert M.strides == reordered.strides  # the layout too: BLAS matmuls may round differently for another


@pytest.mark.parametrize(
    "pattern", [MarkerPattern(), MarkerPattern.small(), MarkerPattern(scale=1.7, center_height=0.2)]
)
def test_one_solid_visibility_matches_the_array_path(pattern):
    surface: BodySurface = pattern.surface
    assert len(surface.solids) == 1
    rng = np.random.default_rng(5)
    # random centres, and centres on the faces' planes through each marker (edge-on: the sign of a zero)
    centres = [rng.normal(0.0, 10.0 ** rng.uniform(-3, 2), 3) for _ in range(3000)]
    normals = surface._normals.reshape(-1, 3)
    for p in surface.points:
        for n in normals:
            along = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.5 else np.array([1.0, 0.0, 0.0])
            for a in (0.0, 1e-12, 1.0, 7.3):
                centres.append(p + a * along + rng.normal(0.0, 1e-17, 3))
                centres.append(p + a * along)
    for c in centres:
        c = np.asarray(c, dtype=float)
        fast = surface._visible(c, 0.0)
        general = surface._visible(c[None], 0.0)[0]  # batched centres take the einsum path
        assert fast.dtype == bool and _same_bits(fast, general), c


def test_clip_matches_np_clip():
    rng = np.random.default_rng(6)
    a = rng.normal(0.0, 300.0, 1000)
    a[::7] = np.nan
    a[::11] = np.inf
    a[::13] = -np.inf
    a[::17] = -0.0
    for lo, hi in ((2.5, 12.0), (0.0, 255.0), (np.array([-1.0, 0.0]), np.array([1.0, np.inf]))):
        x = a.reshape(-1, 2) if isinstance(lo, np.ndarray) else a
        assert np.array_equal(_clip(x.copy(), lo, hi), np.clip(x, lo, hi), equal_nan=True)
