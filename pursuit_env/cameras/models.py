"""Pursuer cameras: a forward-looking pinhole and an upward-looking catadioptric (Sec. 4, Fig. 3).

Frames follow docs/conventions.md. A camera rides on the pursuer at `mount_offset` metres ahead of its
centre along the heading, `height_above_ground` metres up, with its optical axis along the heading (the
omnidirectional camera's mirror axis points up). A point's bearing `t` is its top-view angle from the
heading, positive to the camera's right (same sense as the reduced-space phi of Eq. 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple, Protocol

import numpy as np

DEFAULT_HALF_FOV = math.radians(65.0)
"""Default horizontal half field of view; above S = acos(Ve/Vp) = 60 deg for default params (Theorem 2)."""
NARROW_HALF_FOV = math.radians(40.0)
"""Half field of view of the `narrow` preset (below S: Theorem 2 does not apply)."""
DEFAULT_CAMERA_HEIGHT = 0.5
OMNI_CAMERA_HEIGHT = 0.42
"""Camera height above the ground (m); the default marker pattern is centred at the same height."""
REALISTIC_DISTORTION = (-0.01, 0.0)
"""(k1, k2) of the conventional camera in the "realistic" sensing preset (docs/realistic.md): barrel distortion.
On the 65 deg default camera the image edge at mid-height shows the ray the ideal camera puts 17.2 px (5.4 %)
farther out, a corner 37.6 px (9.4 %); the half field of view grows to 66.1 deg. A stronger k1 = -0.05 folds
over (the distorted radius peaks at 1.72) before this wide camera's edge column (distorted radius 2.14)."""
_NEWTON_STEPS = 60  # safeguarded Newton on the distorted radius: <= 5 steps for the tested cameras
_SCALAR_POINTS = 32  # up to this many points undistort in scalar arithmetic (`_undistort_small`): fewer calls


def _check_positive_int(name: str, value: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")


def _check_finite(name: str, value: float) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating))
        or not math.isfinite(value)
    ):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")


def _as_points(points: np.ndarray, name: str = "points") -> np.ndarray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {arr.shape}")
    return arr


def _as_pixels(pixels: np.ndarray) -> np.ndarray:
    arr = np.asarray(pixels, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"pixels must have shape (..., 2), got {arr.shape}")
    return arr


def _as_pose(pursuer_pose: np.ndarray) -> tuple[float, float, float]:
    try:
        xp, yp, theta = (float(v) for v in pursuer_pose)
    except (TypeError, ValueError):
        raise ValueError(f"pursuer_pose must be a finite (xp, yp, theta), got {pursuer_pose!r}") from None
    if not (math.isfinite(xp) and math.isfinite(yp) and math.isfinite(theta)):
        raise ValueError(f"pursuer_pose must be a finite (xp, yp, theta), got {pursuer_pose!r}")
    return xp, yp, theta


def heading_frame_transform(
    pursuer_pose: np.ndarray, mount_offset: float, height_above_ground: float
) -> tuple[np.ndarray, np.ndarray]:
    """(M, t) with ``world_to_heading_frame(P) = P @ M + t``: the rigid map of Eq. 1 lifted to 3D."""
    xp, yp, theta = _as_pose(pursuer_pose)
    c, s = math.cos(theta), math.sin(theta)
    cx, cy = xp + mount_offset * c, yp + mount_offset * s
    M = np.array([[s, c, 0.0], [-c, s, 0.0], [0.0, 0.0, 1.0]])
    return M, np.array([cy * c - cx * s, -(cx * c + cy * s), -height_above_ground])


def world_to_heading_frame(
    points_world: np.ndarray, pursuer_pose: np.ndarray, mount_offset: float, height_above_ground: float
) -> np.ndarray:
    """World points (..., 3) -> (right, forward, up) about the camera centre (Eq. 1's reduced frame, lifted).

    right = dx sin(theta) - dy cos(theta), forward = dx cos(theta) + dy sin(theta) with (dx, dy) measured
    from the camera centre, which sits `mount_offset` ahead of the pursuer; up = z - height_above_ground.
    """
    P = _as_points(points_world, "points_world")
    M, t = heading_frame_transform(pursuer_pose, mount_offset, height_above_ground)
    return P @ M + t


class CameraObservation(NamedTuple):
    """Projection of world points into one camera: pixels (..., 2) (NaN where not projectable), true
    top-view bearings (...,) and the visibility mask (...,)."""

    pixels: np.ndarray
    bearings: np.ndarray
    visible: np.ndarray


class Camera(Protocol):
    """What the renderer and the detector need from a camera model."""

    width: int
    height: int
    height_above_ground: float
    mount_offset: float

    def to_camera_frame(self, points_world: np.ndarray, pursuer_pose: np.ndarray) -> np.ndarray: ...

    def camera_frame_transform(self, pursuer_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def bearing(self, points_cam: np.ndarray) -> np.ndarray: ...

    def pixel_scale(self, points_cam: np.ndarray) -> np.ndarray: ...

    def pixel_to_bearing(self, pixels: np.ndarray) -> np.ndarray: ...


def observe(camera: Camera, points_world: np.ndarray, pursuer_pose: np.ndarray) -> CameraObservation:
    """Project world points seen by `camera` on a pursuer at (xp, yp, theta): pixels, bearings, visibility."""
    P = camera.to_camera_frame(points_world, pursuer_pose)
    pixels, visible = camera.project(P)
    return CameraObservation(pixels, camera.bearing(P), visible)


@dataclass(frozen=True)
class PinholeCamera:
    """Conventional camera looking along the heading (Fig. 3b).

    Camera frame: X_c right, Y_c up, Z_c forward; `u = u0 + fx X_c/Z_c`, `v = v0 - fy Y_c/Z_c`.
    Left as None, fx follows from DEFAULT_HALF_FOV, fy = fx, and (u0, v0) is the image centre
    ((width - 1)/2, (height - 1)/2), pixel centres being at integer coordinates.

    Radial distortion (Brown-Conrady, OpenCV's k1, k2 with p1 = p2 = k3 = 0): the normalized coordinates
    (x, y) = (X_c/Z_c, Y_c/Z_c) become (x, y) (1 + k1 r^2 + k2 r^4), r^2 = x^2 + y^2, before the focal
    lengths apply. The camera carries its own (k1, k2), as a checkerboard calibration gives them, and its
    pixel -> ray methods (``pixel_to_normalized``, ``pixel_to_bearing``, ``column_to_bearing``,
    ``normalized_coordinate``, ``projective_1d``) undistort with them: they are inverses of ``project``.
    The distortion must be invertible over the whole image (checked); points beyond the radius where it
    folds over are not projectable (NaN pixels). k1 = k2 = 0 (the default) is the ideal camera, computed
    by the same arithmetic as before distortion existed.
    """

    width: int = 640
    height: int = 480
    fx: float | None = None
    fy: float | None = None
    u0: float | None = None
    v0: float | None = None
    height_above_ground: float = DEFAULT_CAMERA_HEIGHT
    mount_offset: float = 0.0
    k1: float = 0.0
    k2: float = 0.0

    def __post_init__(self) -> None:
        _check_positive_int("PinholeCamera.width", self.width)
        _check_positive_int("PinholeCamera.height", self.height)
        if self.fx is None:
            object.__setattr__(self, "fx", 0.5 * self.width / math.tan(DEFAULT_HALF_FOV))
        if self.fy is None:
            object.__setattr__(self, "fy", self.fx)
        if self.u0 is None:
            object.__setattr__(self, "u0", 0.5 * (self.width - 1))
        if self.v0 is None:
            object.__setattr__(self, "v0", 0.5 * (self.height - 1))
        for name in ("fx", "fy", "u0", "v0", "height_above_ground", "mount_offset"):
            _check_finite(f"PinholeCamera.{name}", getattr(self, name))
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"PinholeCamera.fx and fy must be positive, got fx={self.fx}, fy={self.fy}")
        if not -0.5 <= self.u0 < self.width - 0.5 or not -0.5 <= self.v0 < self.height - 0.5:
            raise ValueError(f"PinholeCamera principal point ({self.u0}, {self.v0}) lies outside the image")
        for name in ("k1", "k2"):
            _check_finite(f"PinholeCamera.{name}", getattr(self, name))
        if self.is_distorted and not self.max_distorted_radius < self.max_reach:
            raise ValueError(
                f"PinholeCamera.k1, k2 = ({self.k1!r}, {self.k2!r}) fold over at normalized radius "
                f"{self.fold_radius:.4g} (distorted radius {self.max_reach:.4g}), inside the image (its corner is "
                f"at distorted radius {self.max_distorted_radius:.4g}): the distortion is not invertible there"
            )

    @property
    def is_distorted(self) -> bool:
        """True when k1 or k2 is non-zero."""
        return self.k1 != 0.0 or self.k2 != 0.0

    @cached_property
    def fold_radius(self) -> float:
        """Smallest undistorted normalized radius r > 0 where r (1 + k1 r^2 + k2 r^4) stops increasing (inf if
        never): the distortion model is valid (one-to-one) only inside it."""
        k1, k2 = float(self.k1), float(self.k2)
        # d/dr [r + k1 r^3 + k2 r^5] = 1 + 3 k1 s + 5 k2 s^2, s = r^2
        if k2 == 0.0:
            return math.sqrt(-1.0 / (3.0 * k1)) if k1 < 0.0 else math.inf
        disc = 9.0 * k1 * k1 - 20.0 * k2
        if disc < 0.0:
            return math.inf
        roots = [(-3.0 * k1 + sg * math.sqrt(disc)) / (10.0 * k2) for sg in (-1.0, 1.0)]
        positive = [r for r in roots if r > 0.0]
        return math.sqrt(min(positive)) if positive else math.inf

    @cached_property
    def max_reach(self) -> float:
        """Largest distorted normalized radius the model reaches, at ``fold_radius`` (inf if it never folds)."""
        fold = self.fold_radius
        if not math.isfinite(fold):
            return math.inf
        return fold * (1.0 + self.k1 * fold**2 + self.k2 * fold**4)

    @cached_property
    def _radial(self) -> tuple[float, float, float]:
        """(k1, k2, fold_radius) as Python floats, as `_undistort_radius` takes them."""
        return float(self.k1), float(self.k2), self.fold_radius

    @cached_property
    def _fold2(self) -> float:
        return self.fold_radius**2

    @cached_property
    def _pixel_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-axis factors of `project`: (fx, -fy), (u0, v0) and the image's upper bound (width - 0.5,
        height - 0.5), read-only."""
        arrays = (
            np.array([self.fx, -self.fy]),
            np.array([self.u0, self.v0]),
            np.array([self.width - 0.5, self.height - 0.5]),
        )
        for a in arrays:
            a.flags.writeable = False
        return arrays

    @property
    def max_distorted_radius(self) -> float:
        """Distorted normalized radius of the image's farthest corner (pixel edges, not centres)."""
        xs = (np.array([-0.5, self.width - 0.5]) - self.u0) / self.fx
        ys = (np.array([-0.5, self.height - 0.5]) - self.v0) / self.fy
        return float(np.sqrt(np.max(xs**2) + np.max(ys**2)))

    def without_distortion(self) -> PinholeCamera:
        """The same camera with k1 = k2 = 0: what a pursuer that ignores the lens distortion assumes."""
        return replace(self, k1=0.0, k2=0.0)

    def distort_normalized(self, xy: np.ndarray) -> np.ndarray:
        """Ideal normalized coordinates (..., 2) -> distorted ones, (x, y) (1 + k1 r^2 + k2 r^4)."""
        xy = np.asarray(xy, dtype=float)
        s = xy[..., 0] * xy[..., 0] + xy[..., 1] * xy[..., 1]
        return xy * (1.0 + s * (self.k1 + self.k2 * s))[..., None]

    def undistort_normalized(self, xy_d: np.ndarray) -> np.ndarray:
        """Distorted normalized coordinates (..., 2) -> ideal ones (the inverse of ``distort_normalized``);
        NaN beyond the largest distorted radius the model reaches.

        Radial distortion keeps the direction, so only the radius is solved for: r (1 + k1 r^2 + k2 r^4) = r_d
        on [0, fold_radius) by Newton's method safeguarded with bisection, to machine precision.
        """
        xy_d = np.asarray(xy_d, dtype=float)
        if xy_d.ndim == 0 or xy_d.shape[-1] != 2:
            raise ValueError(f"normalized coordinates must have shape (..., 2), got {xy_d.shape}")
        if not self.is_distorted:
            return xy_d.copy()
        if xy_d.size <= 2 * _SCALAR_POINTS:
            return _undistort_small(xy_d.reshape(-1, 2).tolist(), *self._radial).reshape(xy_d.shape)
        rd = np.sqrt(np.einsum("...i,...i->...", xy_d, xy_d))
        r = _undistort_radius(rd, float(self.k1), float(self.k2), self.fold_radius)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(rd > 0.0, r / rd, 1.0)
        return xy_d * ratio[..., None]

    def pixel_to_normalized(self, pixels: np.ndarray) -> np.ndarray:
        """Ideal normalized coordinates (X_c/Z_c, Y_c/Z_c) (..., 2) of the rays through pixels (..., 2)."""
        px = _as_pixels(pixels)
        if self.is_distorted and px.size <= 2 * _SCALAR_POINTS:
            u0, v0, fx, fy = self.u0, self.v0, self.fx, self.fy
            xy = [((u - u0) / fx, (v0 - v) / fy) for u, v in px.reshape(-1, 2).tolist()]
            return _undistort_small(xy, *self._radial).reshape(px.shape)
        xy = np.stack(((px[..., 0] - self.u0) / self.fx, (self.v0 - px[..., 1]) / self.fy), axis=-1)
        return self.undistort_normalized(xy)

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) of this camera -> where ``without_distortion()`` would see the same rays."""
        xy = self.pixel_to_normalized(pixels)
        return np.stack((self.u0 + self.fx * xy[..., 0], self.v0 - self.fy * xy[..., 1]), axis=-1)

    @classmethod
    def from_half_fov(
        cls,
        half_fov: float,
        *,
        width: int = 640,
        height: int = 480,
        height_above_ground: float = DEFAULT_CAMERA_HEIGHT,
        mount_offset: float = 0.0,
        k1: float = 0.0,
        k2: float = 0.0,
    ) -> PinholeCamera:
        """Camera whose image spans +-half_fov (rad) horizontally about the centred principal point (before
        distortion: barrel distortion, k1 < 0, widens the field the same pixels see)."""
        _check_finite("half_fov", half_fov)
        if not 0.0 < half_fov < math.pi / 2:
            raise ValueError(f"half_fov must lie in (0, pi/2) rad for a pinhole camera, got {half_fov!r}")
        _check_positive_int("width", width)
        fx = 0.5 * width / math.tan(half_fov)
        return cls(width, height, fx, fx, None, None, height_above_ground, mount_offset, k1, k2)

    @classmethod
    def default(cls, **kwargs: float) -> PinholeCamera:
        """Preset with half-FOV 65 deg > S = 60 deg (default params): Theorem 2 keeps the evader in view."""
        return cls.from_half_fov(DEFAULT_HALF_FOV, **kwargs)

    @classmethod
    def narrow(cls, **kwargs: float) -> PinholeCamera:
        """Preset with half-FOV 40 deg < S: the evader can leave the image (Sec. 5)."""
        return cls.from_half_fov(NARROW_HALF_FOV, **kwargs)

    @property
    def half_fov(self) -> float:
        """Horizontal half field of view (rad): the smaller angle to the left or right image edge (on the
        principal row, undistorted)."""
        xd = min(self.u0 + 0.5, self.width - 0.5 - self.u0) / self.fx
        if self.is_distorted:
            xd = float(self.undistort_normalized(np.array([xd, 0.0]))[0])
        return math.atan(xd)

    def camera_frame_transform(self, pursuer_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, t) with ``to_camera_frame(P, pursuer_pose) = P @ M + t``: `heading_frame_transform`'s with its
        columns in the camera frame's order (right, up, forward), built directly."""
        xp, yp, theta = _as_pose(pursuer_pose)
        c, s = math.cos(theta), math.sin(theta)
        cx, cy = xp + self.mount_offset * c, yp + self.mount_offset * s
        # Column-major, as the column selection M[:, [0, 2, 1]] this replaces gave it: the matmuls it takes part in
        # (BLAS) may round differently for another memory layout
        M = np.array([[s, -c, 0.0], [0.0, 0.0, 1.0], [c, s, 0.0]]).T
        return M, np.array([cy * c - cx * s, -self.height_above_ground, -(cx * c + cy * s)])

    def to_camera_frame(self, points_world: np.ndarray, pursuer_pose: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> camera frame (X_c right, Y_c up, Z_c forward)."""
        M, t = self.camera_frame_transform(pursuer_pose)
        return _as_points(points_world, "points_world") @ M + t

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera-frame points (..., 3) -> pixels (..., 2), visibility (Z_c > 0 and inside the image).

        With distortion, points beyond ``fold_radius`` (far outside the image) get NaN pixels."""
        P = _as_points(points_cam, "points_cam")
        Z = P[..., 2]
        front = Z > 0.0
        inv = np.divide(1.0, Z, out=np.full(Z.shape, np.nan), where=front)
        uv = P[..., :2] * inv[..., None]
        if self.is_distorted:
            x, y = uv[..., 0], uv[..., 1]
            s = x * x + y * y
            front &= s < self._fold2  # NaN (behind) compares False
            uv *= np.where(front, 1.0 + s * (self.k1 + self.k2 * s), np.nan)[..., None]
        focal, centre, upper = self._pixel_map
        uv *= focal
        uv += centre
        # pixel (i, j) covers [i - 0.5, i + 0.5): the image spans [-0.5, width - 0.5)
        inside = (uv >= -0.5) & (uv < upper)
        front &= inside[..., 0]
        front &= inside[..., 1]
        return uv, front

    def bearing(self, points_cam: np.ndarray) -> np.ndarray:
        """Top-view bearing t = atan2(X_c, Z_c) of camera-frame points."""
        P = _as_points(points_cam, "points_cam")
        return np.arctan2(P[..., 0], P[..., 2])

    def pixel_scale(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixels per metre of a small object at each point (fx / depth)."""
        P = _as_points(points_cam, "points_cam")
        with np.errstate(divide="ignore"):
            return self.fx / np.abs(P[..., 2])

    def normalized_coordinate(self, u: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """u_n = (u - u0)/fx (Eq. 23); equals tan(t) for a point at bearing t.

        With distortion the column alone does not fix the ray: give the row `v` too (undistorted with k1, k2).
        """
        if not self.is_distorted:
            return (np.asarray(u, dtype=float) - self.u0) / self.fx
        if v is None:
            raise ValueError(
                f"PinholeCamera with radial distortion (k1={self.k1!r}, k2={self.k2!r}) needs the row v as well "
                "as the column u to undistort a pixel"
            )
        u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        return self.pixel_to_normalized(np.stack((u, v), axis=-1))[..., 0]

    def column_to_bearing(self, u: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """Bearing t = atan(u_n) of image column u (Eq. 23); with distortion, of pixel (u, v)."""
        return np.arctan(self.normalized_coordinate(u, v))

    def pixel_to_bearing(self, pixels: np.ndarray) -> np.ndarray:
        """Bearings of pixels (..., 2); without distortion only the column matters (Eq. 23)."""
        px = _as_pixels(pixels)
        if not self.is_distorted:
            return self.column_to_bearing(px[..., 0])
        return self.column_to_bearing(px[..., 0], px[..., 1])

    def projective_1d(self, pixels: np.ndarray) -> np.ndarray:
        """1D projective points [u_n, 1] (Eq. 23; ERRATA: not [u_n, 0]) of pixels (..., 2), undistorted."""
        px = _as_pixels(pixels)
        un = self.normalized_coordinate(px[..., 0], px[..., 1] if self.is_distorted else None)
        return np.stack((un, np.ones_like(un)), axis=-1)


def _undistort_radius(rd: np.ndarray, k1: float, k2: float, fold: float) -> np.ndarray:
    """r >= 0 with r (1 + k1 r^2 + k2 r^4) = rd, for r in [0, fold) (NaN where rd is beyond the model's reach)."""
    rd = np.asarray(rd, dtype=float)

    def f(r: np.ndarray) -> np.ndarray:
        s = r * r
        return r * (1.0 + s * (k1 + k2 * s))

    if math.isfinite(fold):
        hi = np.full(rd.shape, fold)
        reach = f(hi)
    else:  # increasing without bound: grow a bracket until it holds every root
        hi = np.maximum(2.0 * rd, 1.0)
        for _ in range(200):
            short = f(hi) < rd
            if not short.any():
                break
            hi = np.where(short, 2.0 * hi, hi)
        reach = np.full(rd.shape, np.inf)
    lo = np.zeros(rd.shape)
    r = np.clip(rd, lo, hi)
    beyond = ~(rd < reach)
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(_NEWTON_STEPS):
            s = r * r
            g = r * (1.0 + s * (k1 + k2 * s)) - rd
            lo = np.where(g < 0.0, r, lo)
            hi = np.where(g > 0.0, r, hi)
            step = g / (1.0 + s * (3.0 * k1 + 5.0 * k2 * s))
            new = r - step
            inside = (new >= lo) & (new <= hi)  # else outside the bracket (or NaN): bisect
            new = np.where(inside, new, 0.5 * (lo + hi))
            done = (np.abs(new - r) <= 1e-15 * np.maximum(r, 1.0)) | beyond
            r = new
            if done.all():
                break
    return np.where(rd < reach, r, np.nan)


def _undistort_small(
    xy_d: list[tuple[float, float]] | list[list[float]], k1: float, k2: float, fold: float
) -> np.ndarray:
    """`PinholeCamera.undistort_normalized` of a few points (n, 2), given as Python floats, in scalar arithmetic:
    the same operations in the same order as `_undistort_radius` and its caller, so the same bits (tested), without
    the per-call cost of numpy on tiny arrays. Returns a float array (n, 2)."""
    rd = [math.sqrt(x * x + y * y) for x, y in xy_d]
    r = _undistort_radius_small(rd, k1, k2, fold)
    out = []
    for (x, y), d, ri in zip(xy_d, rd, r, strict=True):
        ratio = ri / d if d > 0.0 else 1.0
        out.append((x * ratio, y * ratio))
    return np.array(out, dtype=float).reshape(len(out), 2)


def _undistort_radius_small(rd: list[float], k1: float, k2: float, fold: float) -> list[float]:
    """`_undistort_radius` on a list, in scalar arithmetic (bit for bit: see `_undistort_small`).

    Points beyond the model's reach (NaN and infinite radii among them) come out NaN whatever their iterates
    would be, so only the others iterate; like the array version, every one of them takes the same number of
    steps (until all have converged), since a converged iterate can still move by an ulp."""
    nan = math.nan
    out = [nan] * len(rd)
    active: list[int] = []
    his: list[float] = []
    if math.isfinite(fold):
        s = fold * fold
        reach = fold * (1.0 + s * (k1 + k2 * s))
        for i, d in enumerate(rd):
            if d < reach:
                active.append(i)
                his.append(fold)
    else:
        for i, d in enumerate(rd):
            if d < math.inf:  # finite (NaN compares False): the bracket's growth, per point
                h = max(2.0 * d, 1.0)
                for _ in range(200):
                    s = h * h
                    if not h * (1.0 + s * (k1 + k2 * s)) < d:
                        break
                    h = 2.0 * h
                active.append(i)
                his.append(h)
    if not active:
        return out
    targets = [rd[i] for i in active]
    los = [0.0] * len(active)
    rs = [d if d <= h else h for d, h in zip(targets, his, strict=True)]  # np.clip(rd, 0, hi) for rd >= 0
    c3, c5 = 3.0 * k1, 5.0 * k2
    for _ in range(_NEWTON_STEPS):
        done = True
        for j, d in enumerate(targets):
            r = rs[j]
            s = r * r
            g = r * (1.0 + s * (k1 + k2 * s)) - d
            if g < 0.0:
                los[j] = r
            elif g > 0.0:
                his[j] = r
            lo, hi = los[j], his[j]
            den = 1.0 + s * (c3 + c5 * s)
            # a zero derivative makes the array version's step infinite or NaN, outside the bracket: bisect
            new = r - g / den if den != 0.0 else nan
            if not lo <= new <= hi:
                new = 0.5 * (lo + hi)
            if not abs(new - r) <= 1e-15 * max(r, 1.0):
                done = False
            rs[j] = new
        if done:
            break
    for i, r in zip(active, rs, strict=True):
        out[i] = r
    return out


@dataclass(frozen=True)
class OmnidirectionalCamera:
    """Upward-looking central catadioptric camera, unified sphere model (Geyer-Daniilidis; Fig. 3a).

    Mirror frame: x_m right, y_m forward, z_m up. P -> p = P/|P| -> m = (p_x, p_y)/(p_z + xi) ->
    `u = u0 + gamma m_x`, `v = v0 - gamma m_y` (forward is up in the image). Elevation asin(p_z) must lie in
    [min_elevation, max_elevation] (the mirror's range) for a point to be visible. With gamma left as None,
    the lowest visible elevation (the mirror's outer rim) is fitted 2 px inside the image.
    """

    width: int = 640
    height: int = 480
    xi: float = 1.0
    gamma: float | None = None
    u0: float | None = None
    v0: float | None = None
    # A little below the pattern's centre, so that the 0.9 m pattern's lowest markers stay above the
    # mirror's -30 deg rim in the auxiliary view C2, 1 m from the evader.
    height_above_ground: float = OMNI_CAMERA_HEIGHT
    mount_offset: float = 0.0
    min_elevation: float = math.radians(-30.0)
    max_elevation: float = math.radians(45.0)

    def __post_init__(self) -> None:
        _check_positive_int("OmnidirectionalCamera.width", self.width)
        _check_positive_int("OmnidirectionalCamera.height", self.height)
        for name in ("xi", "min_elevation", "max_elevation"):
            _check_finite(f"OmnidirectionalCamera.{name}", getattr(self, name))
        if self.xi <= 0:
            raise ValueError(f"OmnidirectionalCamera.xi must be positive, got {self.xi!r}")
        if not -math.asin(min(self.xi, 1.0)) < self.min_elevation < self.max_elevation <= math.pi / 2:
            raise ValueError(
                "OmnidirectionalCamera elevations must satisfy -asin(min(xi, 1)) < min_elevation < "
                f"max_elevation <= pi/2, got {self.min_elevation!r}, {self.max_elevation!r} (xi={self.xi})"
            )
        if self.u0 is None:
            object.__setattr__(self, "u0", 0.5 * (self.width - 1))
        if self.v0 is None:
            object.__setattr__(self, "v0", 0.5 * (self.height - 1))
        for name in ("u0", "v0", "height_above_ground", "mount_offset"):
            _check_finite(f"OmnidirectionalCamera.{name}", getattr(self, name))
        if not -0.5 <= self.u0 < self.width - 0.5 or not -0.5 <= self.v0 < self.height - 0.5:
            raise ValueError(f"OmnidirectionalCamera centre ({self.u0}, {self.v0}) lies outside the image")
        if self.gamma is None:
            room = min(self.u0 + 0.5, self.width - 0.5 - self.u0, self.v0 + 0.5, self.height - 0.5 - self.v0)
            if room <= 2.0:
                raise ValueError("OmnidirectionalCamera image too small to fit the mirror rim")
            object.__setattr__(
                self, "gamma", (room - 2.0) / float(self.radius_at_elevation(self.min_elevation))
            )
        _check_finite("OmnidirectionalCamera.gamma", self.gamma)
        if self.gamma <= 0:
            raise ValueError(f"OmnidirectionalCamera.gamma must be positive, got {self.gamma!r}")

    def radius_at_elevation(self, elevation: np.ndarray) -> np.ndarray:
        """Normalized image radius |m| = cos(e)/(sin(e) + xi) of elevation e (times gamma for pixels)."""
        e = np.asarray(elevation, dtype=float)
        return np.cos(e) / (np.sin(e) + self.xi)

    def camera_frame_transform(self, pursuer_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, t) with ``to_camera_frame(P, pursuer_pose) = P @ M + t`` (the mirror frame is the heading frame)."""
        return heading_frame_transform(pursuer_pose, self.mount_offset, self.height_above_ground)

    def to_camera_frame(self, points_world: np.ndarray, pursuer_pose: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> mirror frame (x_m right, y_m forward, z_m up)."""
        return world_to_heading_frame(points_world, pursuer_pose, self.mount_offset, self.height_above_ground)

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mirror-frame points (..., 3) -> pixels (..., 2), visibility (elevation in the mirror's range)."""
        P = _as_points(points_cam, "points_cam")
        norm = np.sqrt(np.einsum("...i,...i->...", P, P))
        with np.errstate(divide="ignore", invalid="ignore"):
            pz = P[..., 2] / norm
            shifted = pz + self.xi
            k = self.gamma / (norm * shifted)
        ok = norm > 0.0
        ok &= shifted > 0.0
        k = np.where(ok, k, np.nan)
        uv = np.empty(P.shape[:-1] + (2,))
        u, v = uv[..., 0], uv[..., 1]
        np.multiply(k, P[..., 0], out=u)
        u += self.u0
        np.multiply(k, P[..., 1], out=v)
        np.subtract(self.v0, v, out=v)
        sin_lo, sin_hi, upper = self._limits
        ok &= pz >= sin_lo
        ok &= pz <= sin_hi
        inside = (uv >= -0.5) & (uv < upper)  # as the pinhole's
        ok &= inside[..., 0]
        ok &= inside[..., 1]
        return uv, ok

    @cached_property
    def _limits(self) -> tuple[float, float, np.ndarray]:
        """`project`'s bounds: the sines of the mirror's elevation range and the image's upper bound
        (width - 0.5, height - 0.5) (read-only)."""
        upper = np.array([self.width - 0.5, self.height - 0.5])
        upper.flags.writeable = False
        return math.sin(self.min_elevation), math.sin(self.max_elevation), upper

    def bearing(self, points_cam: np.ndarray) -> np.ndarray:
        """Top-view bearing t = atan2(x_m, y_m) of mirror-frame points."""
        P = _as_points(points_cam, "points_cam")
        return np.arctan2(P[..., 0], P[..., 1])

    def pixel_scale(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixels per metre of a small object at each point (tangential scale gamma/((p_z + xi)|P|))."""
        P = _as_points(points_cam, "points_cam")
        norm = np.sqrt(np.einsum("...i,...i->...", P, P))
        with np.errstate(divide="ignore"):
            return self.gamma / (P[..., 2] + self.xi * norm)

    def pixel_to_bearing(self, pixels: np.ndarray) -> np.ndarray:
        """Bearing t = atan2(u - u0, -(v - v0)) of pixels (..., 2)."""
        px = _as_pixels(pixels)
        return np.arctan2(px[..., 0] - self.u0, self.v0 - px[..., 1])

    def projective_1d(self, pixels: np.ndarray) -> np.ndarray:
        """1D projective points [sin t, cos t] of pixels (..., 2) (Sec. 4, Fig. 3a)."""
        t = self.pixel_to_bearing(pixels)
        return np.stack((np.sin(t), np.cos(t)), axis=-1)


CAMERA_PRESETS = ("conventional", "conventional-narrow", "omnidirectional")
"""Camera presets by name (`make_camera`)."""


def make_camera(camera: str | Camera) -> Camera:
    """A camera preset by name ("conventional": 65 deg half-FOV > S; "conventional-narrow": 40 deg < S;
    "omnidirectional": the unified catadioptric model) or a camera instance, returned as is."""
    if isinstance(camera, str):
        if camera == "conventional":
            return PinholeCamera.default()
        if camera == "conventional-narrow":
            return PinholeCamera.narrow()
        if camera == "omnidirectional":
            return OmnidirectionalCamera()
        raise ValueError(f"camera must be one of {CAMERA_PRESETS} or a camera instance, got {camera!r}")
    for attr in ("width", "height", "to_camera_frame", "project", "pixel_to_bearing"):
        if not hasattr(camera, attr):
            raise ValueError(f"camera {camera!r} lacks {attr!r}: pass a preset name or a pursuit_env.cameras model")
    return camera
