"""Self-occlusion by the evader's body (paper Sec. 5): solids, camera centres and which markers are seen.

The expected visibility is derived here from the triangle's own geometry, not from the code's half-spaces:
the single target's top view is an equilateral triangle of side s, apex V0 forward (+y), circumradius
R = s / sqrt(3), inradius r = R / 2. Its side faces have outward normals at 60, 180 and 300 deg clockwise
from forward (face V0V1, V1V2, V2V0), and carry markers {0, 1, 2, 3}, {3, 4, 5, 6}, {6, 7, 8, 0} (the
documented perimeter order V0, two thirds, V1, two, V2, two). A vertical face is turned towards a camera
at top-view position c (body frame) exactly when n . c > r, and the markers seen are those of those faces.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.cameras import (
    BodySurface,
    ConvexPrism,
    MarkerPattern,
    OmnidirectionalCamera,
    PinholeCamera,
    camera_center_world,
    visible_points,
)

CAMERAS = [PinholeCamera.default(), OmnidirectionalCamera(), PinholeCamera.default(mount_offset=0.3)]
CAMERA_IDS = ["pinhole", "omni", "pinhole-offset"]
FACE_NORMAL_DEG = (60.0, 180.0, 300.0)  # clockwise from forward
FACE_MARKERS = ({0, 1, 2, 3}, {3, 4, 5, 6}, {6, 7, 8, 0})


def _face_normals() -> np.ndarray:
    a = np.radians(FACE_NORMAL_DEG)
    return np.column_stack((np.sin(a), np.cos(a)))  # clockwise from +y: (sin, cos)


def _body_xy(rel_world: np.ndarray, psi: float) -> np.ndarray:
    """World offset from the evader -> body frame (x right = (sin psi, -cos psi), y forward = (cos, sin))."""
    return np.array(
        [rel_world[0] * math.sin(psi) - rel_world[1] * math.cos(psi), rel_world @ (math.cos(psi), math.sin(psi))]
    )


def _expected_visible(c_body_xy: np.ndarray, scale: float) -> set[int]:
    r = scale / (2.0 * math.sqrt(3.0))
    out: set[int] = set()
    for n, markers in zip(_face_normals(), FACE_MARKERS, strict=True):
        if n @ c_body_xy > r:
            out |= markers
    return out


def _pursuer_with_camera_at(camera, centre_xy: np.ndarray, look_at: np.ndarray) -> np.ndarray:
    """Pursuer pose whose camera centre is at centre_xy, heading at look_at."""
    d = look_at - centre_xy
    theta = math.atan2(d[1], d[0])
    return np.array([*(centre_xy - camera.mount_offset * np.array([math.cos(theta), math.sin(theta)])), theta])


# --- solids ---------------------------------------------------------------------------------------------


def test_prism_half_spaces_of_a_square():
    sq = ConvexPrism(((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)), -1.0, 3.0)
    np.testing.assert_allclose(sq.normals, [[0, -1, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, 0, -1], [0, 0, 1]])
    np.testing.assert_allclose(sq.offsets, [0.0, 2.0, 1.0, 0.0, 1.0, 3.0])
    assert sq.n_faces == 6
    inside = sq.contains(np.array([[1.0, 0.5, 0.0], [2.5, 0.5, 0.0], [1.0, 0.5, 3.5], [2.0, 1.0, 3.0]]))
    np.testing.assert_array_equal(inside, [True, False, False, True])
    moved = sq.transformed(*MarkerPattern().world_transform(1.0, 2.0, 0.0))  # psi = 0: body y -> world x
    np.testing.assert_allclose(moved.vertices, [[1, 2], [1, 0], [2, 0], [2, 2]], atol=1e-15)
    assert moved == ConvexPrism(moved.polygon, -1.0, 3.0)


@pytest.mark.parametrize(
    ("polygon", "z", "match"),
    [
        (((0, 0), (1, 0)), (0, 1), "at least 3"),
        (((0, 0), (0, 1), (1, 0)), (0, 1), "counter-clockwise.*vertex"),  # clockwise
        (((0, 0), (1, 0), (2, 0), (1, 1)), (0, 1), "vertex 1"),  # three in a row at vertex 1
        (((0, 0), (2, 0), (1, 0.2), (2, 2), (0, 2)), (0, 1), "vertex 2"),  # dent
        (((0, 0), (1, 0), (0, 1)), (1, 1), "z_min < z_max"),
        (((0, 0), (1, 0), (np.nan, 1)), (0, 1), "finite"),
        (((0, 0), (1, 0), (0, 1)), (0, np.inf), "z_max"),
    ],
)
def test_prism_rejects_bad_shapes(polygon, z, match):
    with pytest.raises(ValueError, match=match):
        ConvexPrism(polygon, *z)


def test_prism_transform_must_be_a_rotation_about_z():
    tri = MarkerPattern().body_solids_local[0]
    tilt = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
    with pytest.raises(ValueError, match="rotation about z"):
        tri.transformed(tilt, np.zeros(3))
    with pytest.raises(ValueError, match="rotation about z"):
        tri.transformed(np.diag([1.0, -1.0, 1.0]), np.zeros(3))  # a mirror


def test_markers_must_lie_on_the_surface():
    tri = MarkerPattern().body_solids_local[0]
    pts = MarkerPattern().body_points.copy()
    pts[4, 1] -= 1e-6  # 1e-6 m off its face (the back face, y = -R/2), outside
    with pytest.raises(ValueError, match=r"markers \[4\] lie on no face"):
        BodySurface(pts, (tri,))
    pts = MarkerPattern().body_points.copy()
    pts[7, 2] = 10.0  # in the plane of its face, far above the prism
    with pytest.raises(ValueError, match=r"markers \[7\] lie on no face"):
        BodySurface(pts, (tri,))
    inner = ConvexPrism(((-0.05, -0.05), (0.05, -0.05), (0.05, 0.05), (-0.05, 0.05)), 0.0, 1.0)
    with pytest.raises(ValueError, match=r"markers \[0\] lie inside a solid"):
        BodySurface(np.array([[0.0, 0.0, 0.5], [0.05, 0.0, 0.5]]), (inner, inner.transformed(np.eye(3), [1, 0, 0])))
    with pytest.raises(ValueError, match="at least one solid"):
        BodySurface(pts, ())
    surf = MarkerPattern().surface
    for bad in (np.zeros(2), np.full(3, np.nan)):
        with pytest.raises(ValueError, match="centers"):
            surf.visible_from(bad)
    with pytest.raises(ValueError, match="min_cos"):
        surf.visible_from(np.array([0.0, 3.0, 0.5]), min_cos=1.0)


# --- camera centres ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "camera",
    [PinholeCamera(mount_offset=0.4, height_above_ground=0.7), OmnidirectionalCamera(mount_offset=-0.2)],
    ids=["pinhole", "omni"],
)
def test_camera_center_world_is_the_mount_point(camera):
    rng = np.random.default_rng(2)
    for _ in range(20):
        xp, yp, th = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4)
        c = camera_center_world(camera, np.array([xp, yp, th]))
        # docs/conventions.md: mount_offset ahead along the heading, height_above_ground up
        expect = [xp + camera.mount_offset * math.cos(th), yp + camera.mount_offset * math.sin(th)]
        np.testing.assert_allclose(c, [*expect, camera.height_above_ground], atol=1e-12)
        np.testing.assert_allclose(camera.to_camera_frame(c, np.array([xp, yp, th])), 0.0, atol=1e-12)


def test_camera_center_world_rejects_bad_arguments():
    with pytest.raises(ValueError, match="pursuer_pose"):
        camera_center_world(PinholeCamera(), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="camera_frame_transform"):
        camera_center_world(object(), np.zeros(3))


# --- the single target: analytic visibility -------------------------------------------------------------


@pytest.mark.parametrize("camera", CAMERAS, ids=CAMERA_IDS)
@pytest.mark.parametrize("face", [0, 1, 2])
def test_a_face_seen_head_on_shows_exactly_its_markers(camera, face):
    pat = MarkerPattern()
    psi = 0.7
    ev = np.array([1.0, -2.0])
    n_body = _face_normals()[face]
    # body -> world for a top-view direction: x right -> (sin, -cos), y forward -> (cos, sin)
    n_world = n_body[0] * np.array([math.sin(psi), -math.cos(psi)]) + n_body[1] * np.array(
        [math.cos(psi), math.sin(psi)]
    )
    pose = _pursuer_with_camera_at(camera, ev + 3.0 * n_world, ev)
    vis = pat.visible_markers(camera, pose, ev, psi)
    assert set(np.flatnonzero(vis).tolist()) == FACE_MARKERS[face]  # the face and its two vertical edges
    hidden = set(range(9)) - FACE_MARKERS[face]
    assert not vis[sorted(hidden)].any()  # markers on the two faces turned away are absent


@pytest.mark.parametrize("camera", CAMERAS, ids=CAMERA_IDS)
def test_a_vertex_seen_head_on_shows_seven(camera):
    pat = MarkerPattern()
    ev, psi = np.array([0.0, 0.0]), 0.0  # forward = +x
    pose = _pursuer_with_camera_at(camera, np.array([2.5, 0.0]), ev)  # in front of the apex
    vis = pat.visible_markers(camera, pose, ev, psi)
    assert set(np.flatnonzero(vis).tolist()) == {0, 1, 2, 3, 6, 7, 8}  # the back face's thirds (4, 5) hidden
    pose = _pursuer_with_camera_at(camera, np.array([-2.5, 0.0]), ev)  # behind: the back face head on
    assert set(np.flatnonzero(pat.visible_markers(camera, pose, ev, psi)).tolist()) == {3, 4, 5, 6}


@pytest.mark.parametrize("camera", CAMERAS, ids=CAMERA_IDS)
@pytest.mark.parametrize("distance", [1.5, 3.0])
def test_count_as_the_body_turns_matches_the_triangle(camera, distance):
    """The body turns through 360 deg in front of a fixed camera: at every heading the markers seen are
    those of the faces with n . c > r; the fraction of headings showing 7 is acos(r/d)/60deg - 1."""
    pat = MarkerPattern()
    ev = np.array([0.4, 1.1])
    pose = _pursuer_with_camera_at(camera, ev + distance * np.array([math.cos(2.0), math.sin(2.0)]), ev)
    centre = camera_center_world(camera, pose)
    n = 3600
    psis = (np.arange(n) + 0.5) * (2 * math.pi / n)  # half-step offset: no heading on a face's plane
    counts = []
    for psi in psis:
        vis = pat.visible_markers(camera, pose, ev, float(psi))
        expect = _expected_visible(_body_xy(centre[:2] - ev, float(psi)), pat.scale)
        assert set(np.flatnonzero(vis).tolist()) == expect, f"heading {math.degrees(psi):.2f} deg"
        counts.append(vis.sum())
    counts = np.array(counts)
    assert set(counts.tolist()) == {4, 7}  # one face or two; never three, never none
    r = pat.scale / (2.0 * math.sqrt(3.0))
    frac7 = math.degrees(math.acos(r / distance)) / 60.0 - 1.0
    assert abs(np.mean(counts == 7) - frac7) <= 6.0 / n  # 6 transitions, each within half a step
    # each turn of 120 deg repeats the same counts (3-fold symmetry of the triangle)
    np.testing.assert_array_equal(counts, np.roll(counts, n // 3))


def test_min_cos_hides_faces_seen_at_a_grazing_angle():
    pat = MarkerPattern()
    r = pat.scale / (2.0 * math.sqrt(3.0))
    d = 3.0
    n0 = _face_normals()[0]
    for deg in (50.0, 70.0, 80.0):  # from the face normal, in the top view (the camera at mid height)
        a = math.radians(FACE_NORMAL_DEG[0] + deg)
        c = np.array([d * math.sin(a), d * math.cos(a), pat.center_height])
        m = pat.body_points[1]  # a thirds point of face 0 (V0V1) only
        cos = n0 @ (c[:2] - m[:2]) / np.linalg.norm(c - m)
        assert n0 @ c[:2] > r  # face 0 turned towards the camera ...
        assert pat.surface.visible_from(c)[1]
        assert pat.surface.visible_from(c, min_cos=cos - 1e-9)[1]
        assert not pat.surface.visible_from(c, min_cos=cos + 1e-9)[1]  # ... but not steeply enough


def test_camera_inside_the_body_sees_nothing():
    pat = MarkerPattern.ring(3)
    assert not pat.surface.visible_from(np.array([0.0, 0.0, pat.center_height])).any()  # in the hub


# --- several targets: occlusion by another copy -------------------------------------------------------------


def _in_prism(points: np.ndarray, tri: np.ndarray, z0: float, z1: float, margin: float) -> np.ndarray:
    """Points (..., 3) at least `margin` inside the convex polygon tri (counter-clockwise) x [z0, z1]."""
    ok = (points[..., 2] > z0 + margin) & (points[..., 2] < z1 - margin)
    for a, b in zip(tri, np.roll(tri, -1, axis=0), strict=True):
        e = b - a
        cross = e[0] * (points[..., 1] - a[1]) - e[1] * (points[..., 0] - a[0])
        ok &= cross > margin * np.linalg.norm(e)
    return ok


def test_a_line_of_sight_through_another_copy_is_blocked():
    """ring(2): copy 1 sits behind the body (-y), copy 0 in front. From far in front and to the left, the
    side face of copy 1 whose normal points forward-left is turned towards the camera, yet the segment
    from its markers to the camera crosses copy 0's prism."""
    pat = MarkerPattern.ring(2)
    B = pat.body_points
    copy1 = B[9:18]
    # copy 1's faces: (V0, V1), (V1, V2), (V2, V0) = markers (9, 12), (12, 15), (15, 9); find the one with a
    # normal forward-left from its own vertices (counter-clockwise order V0, V2, V1)
    tri1 = copy1[[0, 6, 3], :2]
    tri0 = B[[0, 6, 3], :2]
    z0, z1 = pat.body_solids_local[0].z_min, pat.body_solids_local[0].z_max
    cam = np.array([-0.35, 4.0, pat.center_height])
    blocked_somewhere = 0
    for i in range(9):
        p = copy1[i]
        # faces of copy 1 containing marker i (the test's own geometry): edges of tri1 through p
        facing = False
        for a, b in zip(tri1, np.roll(tri1, -1, axis=0), strict=True):
            e = b - a
            on = abs(e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])) < 1e-12 and -1e-12 <= (p[:2] - a) @ e <= e @ e + 1e-12
            n = np.array([e[1], -e[0]]) / np.linalg.norm(e)
            facing |= on and n @ (cam[:2] - p[:2]) > 0
        t = np.linspace(0.0, 1.0, 20001)[1:, None]
        seg = p + t * (cam - p)
        through0 = _in_prism(seg, tri0, z0, z1, 1e-6).any()
        vis = pat.surface.visible_from(cam)[9 + i]
        if facing and through0:
            blocked_somewhere += 1
            assert not vis, f"marker {9 + i} seen through copy 0"
            alone = BodySurface(copy1, (pat.body_solids_local[1],))  # copy 0 and the hub removed
            assert alone.visible_from(cam)[i]
    assert blocked_somewhere >= 3  # the construction does exercise the rule


@pytest.mark.parametrize("targets", [1, 2, 3, 4])
def test_clipping_agrees_with_dense_sampling(targets):
    """Rules (a) and (b) together equal walking along each segment from the marker to the camera and testing
    every solid at each step: hidden iff some step is inside a solid. Steps grow geometrically from 0.1 mm
    to 1 cm, then every <= 1.5 mm; a step decides only when it is inside or outside by more than a tenth of
    its distance from the marker (1 mm beyond 1 cm), larger than the change between steps, so a pose is
    either decided without sampling error or counted as grazing."""
    pat = MarkerPattern.ring(targets)
    solids = pat.body_solids_local
    rng = np.random.default_rng(targets)
    checked = grazing = 0
    n_cams = 60
    for _ in range(n_cams):
        a, d = rng.uniform(-np.pi, np.pi), rng.uniform(pat.body_radius + 0.2, 5.0)
        cam = np.array([d * math.cos(a), d * math.sin(a), rng.choice([0.42, 0.5])])
        vis = pat.surface.visible_from(cam)
        for i, p in enumerate(pat.body_points):
            L = float(np.linalg.norm(cam - p))
            dist = np.concatenate((np.geomspace(1e-4, 1e-2, 30), np.linspace(1e-2, L, 4000)))
            seg = p + (dist / L)[:, None] * (cam - p)
            depth = np.max([np.min(s.offsets - seg @ s.normals.T, axis=1) for s in solids], axis=0)
            tol = 1e-3 * np.minimum(1.0, dist / 1e-2)
            if np.any(depth > tol):
                expect = False
            elif np.all(depth < -tol):
                expect = True
            else:
                grazing += 1
                continue
            checked += 1
            assert vis[i] == expect, f"marker {i} from {cam}"
    total = n_cams * pat.n_markers
    assert checked > 0.95 * total and grazing < 0.05 * total


def test_visible_points_in_the_world_equals_the_body_frame_route():
    rng = np.random.default_rng(5)
    for k in (1, 3):
        pat = MarkerPattern.ring(k)
        for camera in CAMERAS[:2]:
            for _ in range(20):
                ev, psi = rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)
                a, d = rng.uniform(-np.pi, np.pi), rng.uniform(1.5, 5.0)
                pose = _pursuer_with_camera_at(camera, ev + d * np.array([math.cos(a), math.sin(a)]), ev)
                world = visible_points(
                    pat.world_points(*ev, psi), pat.body_solids(*ev, psi), camera_center_world(camera, pose)
                )
                np.testing.assert_array_equal(world, pat.visible_markers(camera, pose, ev, psi))


def test_visibility_is_deterministic():
    pat = MarkerPattern.ring(4)
    cams = np.random.default_rng(0).uniform(-4, 4, (200, 3))
    cams[:, 2] = 0.5
    first = pat.surface.visible_from(cams)
    assert first.shape == (200, 36)
    np.testing.assert_array_equal(first, pat.surface.visible_from(cams))
    np.testing.assert_array_equal(first, MarkerPattern.ring(4).surface.visible_from(cams))
    np.testing.assert_array_equal(first[17], pat.surface.visible_from(cams[17]))  # batched == one by one
