"""The evader's body as solids, and which of its markers a camera sees (self-occlusion, paper Sec. 5).

The paper assumes that at least 7 points of the visual target stay visible, and notes that the target "can
be occluded by the evader's body" (Sec. 5). Here the body is a union of convex solids (`ConvexPrism`: a
top-view convex polygon swept over a z range, i.e. an intersection of half-spaces ``n . x <= d`` with unit
outward normals n), and a marker point p on the body's surface is visible from a camera centre c when

(a) at least one face that p lies on has its outward normal towards the camera, ``n . (c - p) > 0`` (a
    marker belongs to every face whose plane it is within `SURFACE_TOLERANCE` of, inside the solid: a
    marker on a vertical edge belongs to both faces that meet there, so it is seen while either is), and
(b) the segment from p to c meets the interior of no solid of the body. Each solid is shrunk by
    `SURFACE_TOLERANCE` (``n . x <= d - tol``), so that the marker's own face does not count, and the
    segment is clipped against its half-spaces (Cyrus-Beck): it is blocked when a piece of positive length
    is left.

For a convex solid, (a) alone decides whether the solid hides its own markers; (b) adds the other solids
(another copy of the target, the hub joining them) and the concave corners where solids meet. Grazing
lines of sight (the camera in a face's plane, a segment along a seam between two solids) are measure-zero
cases and are not treated specially: a face seen exactly edge-on does not show its markers. Markers are
points; a disc's own extent (it is partly hidden when its centre is just visible) is not modelled.

Both cameras are central: the pinhole's optical centre and the unified model's single viewpoint (the
sphere's centre, the mirror frame's origin) are where every line of sight meets, `camera_center_world`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Protocol

import numpy as np

from pursuit_env.cameras.models import Camera, OmnidirectionalCamera, PinholeCamera, _as_pose

if TYPE_CHECKING:
    from pursuit_env.cameras.markers import MarkerPattern

SURFACE_TOLERANCE = 1.0e-9
"""Distance (m) within which a marker counts as lying on a face's plane, and by which each solid is shrunk
for the line-of-sight test. Marker positions are computed to ~1e-16 m, far below; a real gap between a
marker and a face is far above."""


class ConvexSolid(Protocol):
    """A convex solid ``{x : normals @ x <= offsets}`` with unit outward normals."""

    @property
    def normals(self) -> np.ndarray: ...

    @property
    def offsets(self) -> np.ndarray: ...


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class ConvexPrism:
    """A right prism: the convex top-view `polygon` (x, y vertices, counter-clockwise seen from above, no
    three in a row) swept from `z_min` to `z_max`. Faces: one side face per polygon edge (edge i runs from
    vertex i to vertex i + 1), then the bottom and the top.

    Arrays are accepted for `polygon` and stored as a tuple of float pairs (hashable, comparable).
    """

    polygon: tuple[tuple[float, float], ...]
    z_min: float
    z_max: float

    def __post_init__(self) -> None:
        try:
            V = np.asarray(self.polygon, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"ConvexPrism.polygon must be a sequence of (x, y) vertices, got {self.polygon!r}"
            ) from None
        if V.ndim != 2 or V.shape[1] != 2 or len(V) < 3:
            raise ValueError(f"ConvexPrism.polygon must be at least 3 (x, y) vertices, got shape {V.shape}")
        if not np.isfinite(V).all():
            raise ValueError(f"ConvexPrism.polygon vertices must be finite, got {V.tolist()}")
        z_min = _finite("ConvexPrism.z_min", self.z_min)
        z_max = _finite("ConvexPrism.z_max", self.z_max)
        if not z_min < z_max:
            raise ValueError(f"ConvexPrism needs z_min < z_max, got z_min={z_min!r}, z_max={z_max!r}")
        e = np.roll(V, -1, axis=0) - V  # edge i: vertex i -> i + 1
        cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)  # turn at vertex i + 1
        scale = np.linalg.norm(e, axis=1) * np.roll(np.linalg.norm(e, axis=1), -1)
        bad = np.flatnonzero(~(cross > 1e-12 * scale))
        if bad.size:
            i = int((bad[0] + 1) % len(V))
            raise ValueError(
                f"ConvexPrism.polygon must be strictly convex and counter-clockwise: it does not turn left at "
                f"vertex {i} {V[i].tolist()}"
            )
        turning = np.sum(np.arctan2(cross, np.einsum("ij,ij->i", e, np.roll(e, -1, axis=0))))
        if not math.isclose(turning, 2.0 * math.pi, rel_tol=1e-9):
            raise ValueError(f"ConvexPrism.polygon winds {turning / (2 * math.pi):.3g} times: not a simple polygon")
        object.__setattr__(self, "polygon", tuple((float(x), float(y)) for x, y in V))
        object.__setattr__(self, "z_min", z_min)
        object.__setattr__(self, "z_max", z_max)

    @cached_property
    def vertices(self) -> np.ndarray:
        """Top-view vertices (V, 2) (read-only)."""
        V = np.array(self.polygon)
        V.flags.writeable = False
        return V

    @property
    def n_faces(self) -> int:
        return len(self.polygon) + 2

    @cached_property
    def normals(self) -> np.ndarray:
        """Unit outward normals (F, 3): the side faces in edge order, then bottom (-z) and top (+z) (read-only)."""
        e = np.roll(self.vertices, -1, axis=0) - self.vertices
        side = np.column_stack((e[:, 1], -e[:, 0], np.zeros(len(e)))) / np.linalg.norm(e, axis=1)[:, None]
        n = np.vstack((side, [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]))
        n.flags.writeable = False
        return n

    @cached_property
    def offsets(self) -> np.ndarray:
        """Offsets d (F,) of the half-spaces ``normals @ x <= d`` (read-only)."""
        side = np.einsum("ij,ij->i", self.normals[:-2, :2], self.vertices)
        d = np.concatenate((side, [-self.z_min, self.z_max]))
        d.flags.writeable = False
        return d

    @property
    def halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """(normals (F, 3), offsets (F,)): the prism is ``{x : normals @ x <= offsets}``."""
        return self.normals, self.offsets

    def contains(self, points: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
        """Mask (...,) of points (..., 3) within `tolerance` (m) of the prism (negative: of its interior)."""
        P = np.asarray(points, dtype=float)
        if P.ndim == 0 or P.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {P.shape}")
        return np.all(P @ self.normals.T - self.offsets <= tolerance, axis=-1)

    def transformed(self, M: np.ndarray, t: np.ndarray) -> ConvexPrism:
        """The prism moved by the rigid map ``x -> x @ M + t`` (row vectors, as `MarkerPattern.world_transform`
        gives), which must be a rotation about z (a prism stays a prism) and a translation."""
        M = np.asarray(M, dtype=float)
        t = np.asarray(t, dtype=float)
        if M.shape != (3, 3) or t.shape != (3,) or not (np.isfinite(M).all() and np.isfinite(t).all()):
            raise ValueError(f"transformed needs a finite (3, 3) M and (3,) t, got shapes {M.shape}, {t.shape}")
        R = M[:2, :2]
        if (
            not np.allclose(M[2], (0.0, 0.0, 1.0), atol=1e-12)
            or not np.allclose(M[:2, 2], 0.0, atol=1e-12)
            or not np.allclose(R @ R.T, np.eye(2), atol=1e-12)
            or np.linalg.det(R) < 0
        ):
            raise ValueError(f"transformed needs a rotation about z, got M={M.tolist()}")
        return ConvexPrism(self.vertices @ R + t[:2], self.z_min + t[2], self.z_max + t[2])


def _stack(solids: Sequence[ConvexSolid]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Half-spaces of all solids, padded to a common face count: normals (S, F, 3), offsets (S, F), real (S, F).

    Padding faces are ``0 . x <= 1``, satisfied everywhere (they bound nothing)."""
    if len(solids) == 0:
        raise ValueError("the body needs at least one solid")
    F = max(len(s.offsets) for s in solids)
    normals = np.zeros((len(solids), F, 3))
    offsets = np.ones((len(solids), F))
    real = np.zeros((len(solids), F), bool)
    for i, s in enumerate(solids):
        n, d = np.asarray(s.normals, dtype=float), np.asarray(s.offsets, dtype=float)
        if n.ndim != 2 or n.shape[1] != 3 or d.shape != (len(n),):
            raise ValueError(f"solid {i} must have normals (F, 3) and offsets (F,), got {n.shape}, {d.shape}")
        normals[i, : len(n)], offsets[i, : len(n)], real[i, : len(n)] = n, d, True
    return normals, offsets, real


@dataclass(frozen=True, eq=False)
class BodySurface:
    """Marker points on a body made of convex solids, in one frame; `visible_from` answers for camera centres.

    Attributes:
        points: marker positions (N, 3) on the body's surface.
        solids: the body's convex solids (their union is the body).
    The face memberships are computed once (and checked: every marker must lie on the surface of some solid,
    and inside none). Compared by identity (it holds arrays)."""

    points: np.ndarray
    solids: tuple[ConvexSolid, ...]

    def __post_init__(self) -> None:
        P = np.asarray(self.points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or not np.isfinite(P).all():
            raise ValueError(f"BodySurface.points must be finite (N, 3), got shape {P.shape}")
        P = P.copy()
        P.flags.writeable = False
        object.__setattr__(self, "points", P)
        object.__setattr__(self, "solids", tuple(self.solids))
        normals, offsets, real = _stack(self.solids)
        dist = np.einsum("nd,sfd->nsf", P, normals) - offsets  # signed distance to each face plane, <= 0 inside
        dist = np.where(real, dist, -np.inf)
        tol = SURFACE_TOLERANCE
        in_solid = np.all(dist <= tol, axis=2)  # (N, S)
        interior = np.all(dist < -tol, axis=2)
        on_face = real & (np.abs(dist) <= tol) & in_solid[:, :, None]
        inside = np.flatnonzero(interior.any(axis=1))
        if inside.size:
            raise ValueError(f"markers {inside.tolist()} lie inside a solid of the body: they can never be seen")
        off = np.flatnonzero(~on_face.any(axis=(1, 2)))
        if off.size:
            raise ValueError(
                f"markers {off.tolist()} lie on no face of the body (farther than {tol} m from every face of "
                "every solid they touch): visibility is defined for points on the surface"
            )
        slack = -np.where(real, dist, -1.0) - tol  # room (m) inside each shrunken face; 1 - tol for padding
        for name, value in (("_normals", normals), ("_slack", slack), ("_on_face", on_face)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def n_points(self) -> int:
        return len(self.points)

    def visible_from(self, centers: np.ndarray, *, min_cos: float = 0.0) -> np.ndarray:
        """Mask (..., N) of the markers seen from camera centres (..., 3) given in the body's frame.

        `min_cos`: a marker's face counts as turned towards the camera when the cosine between its outward
        normal and the line of sight exceeds it (0: any face not seen from behind or edge-on)."""
        C = np.asarray(centers, dtype=float)
        if C.ndim == 0 or C.shape[-1] != 3 or not np.isfinite(C).all():
            raise ValueError(f"centers must be finite (..., 3), got shape {C.shape}")
        min_cos = _finite("min_cos", min_cos)
        if not -1.0 <= min_cos < 1.0:
            raise ValueError(f"min_cos must lie in [-1, 1), got {min_cos!r}")
        return self._visible(C, min_cos)

    @cached_property
    def _marker_faces(self) -> tuple[tuple[float, float, float, tuple[tuple[float, float, float], ...]], ...]:
        """Per marker, its position and the outward normals of the faces it lies on, as Python floats (`_facing`)."""
        normals = self._normals.tolist()
        return tuple(
            (px, py, pz, tuple(tuple(normals[s][f]) for s, f in zip(*np.nonzero(on), strict=True)))
            for (px, py, pz), on in zip(self.points.tolist(), self._on_face, strict=True)
        )

    def _facing(self, cx: float, cy: float, cz: float) -> np.ndarray:
        """Rule (a) for one camera centre, in scalar arithmetic: the same products and sums, in the same order, as
        `_visible`'s einsum (so the same signs; tested), without numpy's per-call cost on 9 markers."""
        out = []
        for px, py, pz, faces in self._marker_faces:
            dx, dy, dz = cx - px, cy - py, cz - pz
            seen = False
            for a, b, c in faces:
                if dx * a + dy * b + dz * c > 0.0:
                    seen = True
                    break
            out.append(seen)
        return np.array(out, dtype=bool)

    def _visible(self, C: np.ndarray, min_cos: float) -> np.ndarray:
        """`visible_from` on checked arguments (the per-frame path of `MarkerPattern.visible_markers`)."""
        if len(self.solids) == 1 and min_cos == 0.0 and C.shape == (3,):
            return self._facing(*C.tolist())  # one convex solid: rule (a) decides (below)
        D = C[..., None, :] - self.points  # (..., N, 3): marker -> camera
        nd = np.einsum("...nd,sfd->...nsf", D, self._normals)  # (..., N, S, F)
        # (a) a face the marker lies on turned towards the camera
        thresh = 0.0 if min_cos == 0.0 else min_cos * np.linalg.norm(D, axis=-1)[..., None, None]
        facing = np.any(self._on_face & (nd > thresh), axis=(-2, -1))
        if len(self.solids) == 1:
            # one convex solid: (b) never blocks a facing marker. Its face's slack is <= 0 (|dist| <= tol) and
            # its nd > thresh >= 0, so upper <= slack / nd <= 0 <= max(lower, 0), in floating point too
            return facing
        # (b) the segment p + s (c - p), s in [0, 1], against each shrunken solid: s * nd <= slack on every face
        slack = np.broadcast_to(self._slack, nd.shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = slack / nd
        lower = np.max(np.where(nd < 0.0, ratio, 0.0), axis=-1)
        upper = np.min(np.where(nd > 0.0, ratio, 1.0), axis=-1)
        parallel_out = np.any((nd == 0.0) & (slack < 0.0), axis=-1)
        blocked = np.any((np.maximum(lower, 0.0) < np.minimum(upper, 1.0)) & ~parallel_out, axis=-1)
        return facing & ~blocked


def visible_points(
    points: np.ndarray, solids: Sequence[ConvexSolid], camera_center: np.ndarray, *, min_cos: float = 0.0
) -> np.ndarray:
    """Mask (N,) (or (..., N) for centres (..., 3)) of marker points (N, 3) on the union of convex `solids`
    seen from `camera_center`, all in one frame: rules (a) and (b) of the module docstring."""
    return BodySurface(points, tuple(solids)).visible_from(camera_center, min_cos=min_cos)


def camera_center_world(camera: Camera, pursuer_pose: np.ndarray) -> np.ndarray:
    """World position (3,) of the camera's centre of projection on a pursuer at (xp, yp, theta).

    From the camera's own rigid map world -> camera, ``Pc = Pw @ M + t`` (`camera_frame_transform`): the
    centre is the point mapped to Pc = 0, ``Pw = -t @ M^-1 = -t @ M.T`` (M is a rotation). For the pinhole
    it is the optical centre; for the omnidirectional camera the unified model's viewpoint."""
    _as_pose(pursuer_pose)
    if not hasattr(camera, "camera_frame_transform"):
        raise ValueError(f"camera {camera!r} lacks camera_frame_transform: pass a pursuit_env.cameras model")
    M, t = camera.camera_frame_transform(pursuer_pose)
    M, t = np.asarray(M, dtype=float), np.asarray(t, dtype=float)
    if M.shape != (3, 3) or t.shape != (3,) or not np.allclose(M @ M.T, np.eye(3), atol=1e-12):
        raise ValueError(f"camera {camera!r}: camera_frame_transform must return a rotation (3, 3) and a (3,) shift")
    return -t @ M.T


def _default_cameras() -> dict[str, Camera]:
    return {"conventional": PinholeCamera.default(), "omnidirectional": OmnidirectionalCamera()}


def default_visibility_patterns() -> dict[str, MarkerPattern]:
    """The patterns of docs/occlusion.md: k = 1..4 copies of the default target at its size (0.9 m across),
    then k = 2..4 on a body as wide as the single target (`MarkerPattern.ring(k, body_radius=...)`)."""
    from pursuit_env.cameras.markers import MAX_TARGETS, MarkerPattern

    out: dict[str, MarkerPattern] = {f"ring({k})": MarkerPattern.ring(k) for k in range(1, MAX_TARGETS + 1)}
    ref = MarkerPattern().body_radius
    for k in range(2, MAX_TARGETS + 1):
        p = MarkerPattern.ring(k, body_radius=ref)
        out[f"ring({k}, body_radius={ref:.2f}): scale {p.scale:.3f}"] = p
    return out


def heading_rotations(psi: np.ndarray) -> np.ndarray:
    """Rotations (P, 3, 3) of `MarkerPattern.world_transform` for body headings psi (P,):
    ``world = body @ M + t``, body x (right) -> (sin psi, -cos psi), body y (forward) -> (cos psi, sin psi)."""
    psi = np.asarray(psi, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    M = np.zeros(psi.shape + (3, 3))
    M[..., 0, 0], M[..., 0, 1], M[..., 1, 0], M[..., 1, 1], M[..., 2, 2] = s, -c, c, s, 1.0
    return M


def _spread(visible: np.ndarray, xy: np.ndarray, scale: float) -> np.ndarray:
    """Mask (P,): the visible ones (P, n) of points xy (n, 2) are not all on one line in the top view."""
    n = visible.sum(axis=1).astype(float)
    w = visible / np.maximum(n, 1.0)[:, None]
    m = w @ xy
    sxx = w @ (xy[:, 0] ** 2) - m[:, 0] ** 2
    syy = w @ (xy[:, 1] ** 2) - m[:, 1] ** 2
    sxy = w @ (xy[:, 0] * xy[:, 1]) - m[:, 0] * m[:, 1]
    return sxx * syy - sxy**2 > 1e-9 * scale**4


def visibility_statistics(
    patterns: Mapping[str, MarkerPattern] | None = None,
    cameras: Mapping[str, Camera] | None = None,
    *,
    n_poses: int = 20000,
    distance: tuple[float, float] = (1.5, 5.0),
    seed: int = 0,
    chunk: int = 1024,
) -> list[dict[str, float | int | str | list[int]]]:
    """How many markers of the best single target each camera sees, over random relative poses.

    For each pattern (default: `default_visibility_patterns`) and camera (default: the conventional and the
    omnidirectional presets), the same `n_poses` poses drawn from ``rng = np.random.default_rng(seed)``: the
    camera centre ``d = rng.uniform(*distance, n_poses)`` m from the evader's centre, then the evader's body
    heading ``psi = rng.uniform(-pi, pi, n_poses)``; the pursuer at the origin heading along +x, straight at
    the evader's centre, which lies d ahead of the camera centre. A marker counts when it is not hidden by the body
    (`MarkerPattern.visible_markers`) and projects inside the image (`camera.project`), i.e. exactly the
    markers ``render_markers(..., visible=pattern.visible_markers(...))`` draws.

    A pattern is anything with `targets`, `target_of`, `body_points`, `surface` (a `BodySurface` in the body
    frame), `scale` and `body_radius`, as `MarkerPattern` has. One row per (camera, pattern): `mean_best`
    (markers of the best target, mean), `p_best_ge_7` (fraction of poses where one target shows at least 7,
    what the paper's SVD needs; `p_best_ge_7_se` its binomial standard error), `p_best_ge_4` (at least 4,
    the structured estimator's minimum), `p_ge_4_spread` (one target shows at least 4 that are not all on
    one line in the top view, i.e. not all on one face: a flat set is degenerate, markers.py), `mean_total`
    (markers of all targets) and `histogram` (poses by the best target's count, 0 to 9).
    """
    if isinstance(n_poses, bool) or not isinstance(n_poses, (int, np.integer)) or n_poses <= 0:
        raise ValueError(f"n_poses must be a positive integer, got {n_poses!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk <= 0:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    lo, hi = (_finite("distance[0]", distance[0]), _finite("distance[1]", distance[1]))
    if not 0.0 < lo <= hi:
        raise ValueError(f"distance must be (lo, hi) with 0 < lo <= hi, got {distance!r}")
    patterns = default_visibility_patterns() if patterns is None else dict(patterns)
    cameras = _default_cameras() if cameras is None else dict(cameras)
    rng = np.random.default_rng(seed)
    d = rng.uniform(lo, hi, n_poses)
    psi = rng.uniform(-np.pi, np.pi, n_poses)
    pose = np.array([0.0, 0.0, 0.0])  # the pursuer at the origin heading along +x, the evader ahead
    rows: list[dict[str, float | int | str | list[int]]] = []
    for cam_name, cam in cameras.items():
        centre = camera_center_world(cam, pose)
        for pat_name, pat in patterns.items():
            k, B = pat.targets, np.asarray(pat.body_points)
            targets = [np.flatnonzero(pat.target_of == j) for j in range(k)]
            best = np.empty(n_poses, np.int64)
            total = np.empty(n_poses, np.int64)
            spread = np.empty(n_poses, bool)
            for a in range(0, n_poses, chunk):
                b = min(a + chunk, n_poses)
                M = heading_rotations(psi[a:b])
                t = np.zeros((b - a, 3))
                t[:, 0] = centre[0] + d[a:b]  # the evader's centre, d ahead of the camera
                t[:, 1] = centre[1]
                body_centre = np.einsum("pd,ped->pe", centre - t, M)  # world -> body: (c - t) @ M.T
                world = np.einsum("nd,pde->pne", B, M) + t[:, None, :]
                _, in_image = cam.project(cam.to_camera_frame(world, pose))
                seen = pat.surface.visible_from(body_centre) & in_image  # (P, N)
                counts = np.stack([seen[:, idx].sum(axis=1) for idx in targets], axis=1)
                best[a:b] = counts.max(axis=1)
                total[a:b] = counts.sum(axis=1)
                flat_ok = np.zeros(b - a, bool)
                for j, idx in enumerate(targets):
                    flat_ok |= (counts[:, j] >= 4) & _spread(seen[:, idx], B[idx, :2], pat.scale)
                spread[a:b] = flat_ok
            p7 = float(np.mean(best >= 7))
            rows.append(
                {
                    "pattern": pat_name,
                    "targets": k,
                    "scale": float(pat.scale),
                    "body_radius": float(pat.body_radius),
                    "camera": cam_name,
                    "mean_best": float(best.mean()),
                    "p_best_ge_7": p7,
                    "p_best_ge_7_se": math.sqrt(p7 * (1.0 - p7) / n_poses),
                    "p_best_ge_4": float(np.mean(best >= 4)),
                    "p_ge_4_spread": float(np.mean(spread)),
                    "mean_total": float(total.mean()),
                    "histogram": np.bincount(best, minlength=10).tolist(),
                }
            )
    return rows


def visibility_table(rows: Sequence[Mapping[str, float | int | str | list[int]]]) -> str:
    """`visibility_statistics` rows as a markdown table."""
    lines = [
        "| pattern | body radius (m) | camera | best target: mean markers | P(>= 7 of one target) "
        "| P(>= 4 of one target) | P(>= 4 of one target, not on one face) | all targets: mean markers |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['pattern']} | {r['body_radius']:.2f} | {r['camera']} | {r['mean_best']:.2f} "
            f"| {r['p_best_ge_7']:.3f} +- {r['p_best_ge_7_se']:.3f} | {r['p_best_ge_4']:.3f} "
            f"| {r['p_ge_4_spread']:.3f} | {r['mean_total']:.2f} |"
        )
    return "\n".join(lines)
