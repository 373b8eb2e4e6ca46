"""Realistic synthetic pursuer images: the sensing preset "realistic" (docs/realistic.md).

`SceneRenderer` draws the evader's markers with the geometry of `render.render_markers` (same projection,
radii, painter's order, sub-pixel anti-aliased discs) over

* a textured floor and background: a random, low-saturation three-octave value-noise texture mapped on the
  floor and on a cylindrical wall around the camera (conventional camera: horizon, floor below, wall above;
  omnidirectional camera: a floor ring outside a wall ring, black beyond the mirror's rim, the camera's own
  dark reflection at the centre). It is generated once per episode for the pursuer's start pose and stays
  fixed in the image (it does not move with the pursuer; only the blobs below do);
* distractor blobs in the marker colours, fixed in the world (a periodic layout, so there are some wherever
  the players go), projected with the camera every frame like the markers, some as large as markers;
* illumination and exposure changes: a per-episode gain, a per-frame exposure factor (one of
  `exposure_levels` values, so that each level's background is scaled once and then copied), vignetting and
  a smooth illumination field over the floor that markers and distractors take at their places;
* motion blur from the pursuer's rotation: each marker and distractor is swept from its projection at the
  start of the exposure to the one at its end (`exposure_time`, centred on the frame's pose; the pursuer
  turning at omega), drawn as one anti-aliased capsule polygon (the disc swept along the chord: the arc's
  sagitta is at most 0.012 px, at the omnidirectional mirror's rim, at the pursuer's top rate) whose colour
  is scaled so that its summed intensity is the still disc's;
* the conventional camera's radial distortion: it is the camera's (`PinholeCamera.k1`, `k2`), so both the
  blobs (through `project`) and the background (through `pixel_to_normalized`) are distorted, and
  `realistic_camera` gives the preset's camera.

With `SceneConfig()` (every effect off) `render` returns `render_markers`' image bit for bit. The cost per
640x480 frame is one copy of the frame plus one drawing call per blob (docs/realistic.md has the figures).
The options (`SceneConfig`, its effect groups `EFFECTS`) and `realistic_camera` are defined in `scene_config`
and re-exported here.
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import Camera, OmnidirectionalCamera, PinholeCamera, make_camera
from pursuit_env.cameras.render import MAX_RADIUS_PX, MIN_RADIUS_PX, ImageNoise, marker_radii_px
from pursuit_env.cameras.scene_config import EFFECTS, SceneConfig, realistic_camera

_SHIFT = 8  # fractional bits of the cv2 drawing coordinates (1/256 px), as in render.py
_ONE = float(1 << _SHIFT)
_COORD_LIMIT = 1.0e5  # px; keeps wild coordinates inside cv2's int range
_LATTICE = 64  # value-noise lattice size (cells), wrapped
_OCTAVES = ((1.0, 1.0), (4.0, 0.6), (16.0, 0.4))  # (frequency, amplitude) of the texture's octaves
_REFLECTION = 0.06  # brightness of the omnidirectional camera's own reflection (centre of the mirror)
_CAP_POINTS = 5  # polygon points inside each round end of a streak: 30 deg steps, as cv2 draws discs of 3-10 px
_MIN_STREAK_PX = 1.0 / _ONE  # shorter paths are drawn as still discs
_SPEC_LO = np.array([-_COORD_LIMIT * _ONE, -_COORD_LIMIT * _ONE, -np.inf, 0.0, 0.0, 0.0])
_SPEC_HI = np.array([_COORD_LIMIT * _ONE, _COORD_LIMIT * _ONE, np.inf, 255.0, 255.0, 255.0])
_ACROSS = np.array([-1.0, 1.0])  # (dx, dy) -> (-dy, dx) after swapping: the normal to a motion direction


def _clip(a: np.ndarray, lo: float | np.ndarray, hi: float | np.ndarray) -> np.ndarray:
    """``np.clip(a, lo, hi, out=a)`` (NaN stays NaN) without np.clip's Python-level dispatch; returns `a`."""
    np.maximum(a, lo, out=a)
    return np.minimum(a, hi, out=a)


class DistractorLayout(NamedTuple):
    """An episode's distractors: centres (D, 3) in [0, cell)^2 x heights (repeated every cell metres in x
    and y), physical radii (D,) in metres, marker colour index (D,)."""

    positions: np.ndarray
    radii: np.ndarray
    color_index: np.ndarray


class _Geometry(NamedTuple):
    """Camera-only data of the background, at the half-resolution grid (h, w)."""

    region: np.ndarray  # 0 none (black), 1 floor, 2 wall, 3 the camera's own reflection
    world_x: np.ndarray  # world point seen (start pose: pursuer at the origin facing +y), m
    world_y: np.ndarray
    maps: tuple[tuple[np.ndarray, np.ndarray], ...]  # remap coordinates of each octave
    weights: np.ndarray  # (octaves, h, w) amplitude of each octave (faded where its cells are sub-pixel)
    vignette: np.ndarray


class SceneRenderer:
    """Realistic images of the evader's markers for one camera (module docstring, docs/realistic.md).

    `SceneRenderer(camera, pattern, config, rng)` draws the first episode (background texture, distractor
    layout, gain, illumination field) from `rng`; `reset(rng)` draws a new one. Per-episode draws, in
    this order: four seeds from `rng`, then texture and tints from the first, distractors from the second,
    gain from the third, illumination field from the fourth (so switching one effect leaves the others'
    draws alone). `rng` is kept for the per-frame draws of `render` when it is given none.
    """

    def __init__(
        self, camera: str | Camera, pattern: MarkerPattern, config: SceneConfig, rng: np.random.Generator
    ) -> None:
        if not isinstance(pattern, MarkerPattern):
            raise ValueError(f"pattern must be a MarkerPattern, got {pattern!r}")
        if not isinstance(config, SceneConfig):
            raise ValueError(f"config must be a SceneConfig, got {config!r}")
        self.camera = make_camera(camera)
        self.pattern = pattern
        self.config = config
        cam = self.camera
        if config.has_background and not isinstance(cam, (PinholeCamera, OmnidirectionalCamera)):
            raise ValueError(
                f"SceneRenderer's background needs a PinholeCamera or OmnidirectionalCamera, got {type(cam).__name__}"
            )
        self._colors = pattern.colors.astype(np.float64)
        self._exposures = config.exposure_factors
        self._vig_centre, radius2 = _vignette_frame(cam)
        self._vig_scale = config.vignetting / radius2
        self._geometry = _background_geometry(cam, config) if config.has_background else None
        self.reset(rng)

    # --- episode ----------------------------------------------------------------------------------------

    def reset(self, rng: np.random.Generator) -> None:
        """Draw a new episode's background, distractors, gain and illumination field from `rng`."""
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy Generator, got {rng!r}")
        cfg = self.config
        self.rng = rng
        seeds = rng.integers(0, 2**63 - 1, size=4)
        tex_rng, layout_rng, gain_rng, field_rng = (np.random.default_rng(int(s)) for s in seeds)
        lo, hi = cfg.gain_range
        self.gain = float(gain_rng.uniform(lo, hi)) if hi > lo else float(lo)
        if cfg.shading > 0:
            angle = field_rng.uniform(0.0, 2.0 * math.pi, 3)
            wavelength = field_rng.uniform(4.0, 10.0, 3)
            k = (2.0 * math.pi / wavelength)[:, None] * np.column_stack((np.cos(angle), np.sin(angle)))
            self._field = (np.ascontiguousarray(k.T), field_rng.uniform(0.0, 2.0 * math.pi, 3))
            kx, ky = self._field[0].tolist()
            self._field_terms = tuple(zip(kx, ky, self._field[1].tolist(), strict=True))
        else:
            self._field = None
            self._field_terms = ()
        self.distractors = self._draw_distractors(layout_rng)
        self._n_distractors = len(self.distractors.radii)
        self._distractor_xy = self.distractors.positions[:, :2]
        self._world = np.concatenate((np.zeros((self.pattern.n_markers, 3)), self.distractors.positions))
        self._physical_radii = np.concatenate(
            (np.full(self.pattern.n_markers, self.pattern.marker_radius), self.distractors.radii)
        )
        self._color_index = np.concatenate((np.arange(self.pattern.n_markers), self.distractors.color_index))
        # illumination of each blob: the markers' is evaluated every frame, a distractor's at its place in
        # the base cell (its copies share it)
        self._shade = np.concatenate((np.ones(self.pattern.n_markers), self.illumination(self._distractor_xy)))
        self._levels: dict[int, np.ndarray] = {}
        self._base = self._draw_background(tex_rng) if self._geometry is not None else None
        self.last_exposure = 1.0

    def illumination(self, xy: np.ndarray) -> np.ndarray:
        """Factor (...,) of the illumination field at world points (..., 2) (1 where shading is off)."""
        xy = np.asarray(xy, dtype=float)
        if self._field is None:
            return np.ones(xy.shape[:-1])
        kt, phase = self._field
        return 1.0 + np.cos(xy @ kt + phase) @ np.full(3, self.config.shading / 3.0)

    def _illumination_at(self, x: float, y: float) -> float:
        """`illumination` of one point, in scalar arithmetic (the evader's markers share their centre's)."""
        s = sum(math.cos(a * x + b * y + c) for a, b, c in self._field_terms)
        return 1.0 + self.config.shading * s / 3.0

    def _draw_distractors(self, rng: np.random.Generator) -> DistractorLayout:
        cfg = self.config
        D = cfg.n_distractors
        xy = rng.uniform(0.0, cfg.distractor_cell, (D, 2))
        z = rng.uniform(*cfg.distractor_height, D)
        radii = rng.uniform(*cfg.distractor_size, D) * self.pattern.marker_radius
        color = rng.integers(0, self.pattern.n_markers, D)
        layout = DistractorLayout(np.column_stack((xy, z)), radii, color)
        for a in layout:
            a.flags.writeable = False
        return layout

    def _draw_background(self, rng: np.random.Generator) -> np.ndarray:
        """The episode's background at exposure 1, half resolution, float32 BGR in 0-255 units."""
        cfg, g = self.config, self._geometry
        lattices = rng.standard_normal((len(_OCTAVES), _LATTICE, _LATTICE)).astype(np.float32)
        noise = np.zeros(g.region.shape, np.float32)
        for lattice, (mx, my), weight in zip(lattices, g.maps, g.weights, strict=True):
            noise += weight * cv2.remap(lattice, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        tints = np.zeros((4, 3), np.float32)
        for region, bright in ((1, cfg.floor_brightness), (2, cfg.wall_brightness)):
            hue, sat = rng.uniform(0.0, 360.0), rng.uniform(0.0, cfg.background_saturation)
            tints[region] = bright * _hsv_to_bgr(hue, sat)
        tints[3] = _REFLECTION
        lum = np.clip(1.0 + cfg.texture_contrast * noise, 0.0, 2.0)
        lum *= g.vignette
        if self._field is not None:
            lum *= self.illumination(np.stack((g.world_x, g.world_y), axis=-1)).astype(np.float32)
        lum *= np.float32(255.0 * self.gain)
        return lum[..., None] * tints[g.region]

    def background(self, level: int | None = None) -> np.ndarray:
        """The episode's uint8 (H, W, 3) background at exposure level `level` (index into
        `config.exposure_factors`; None: the level of factor 1, or the nearest). Read-only, cached."""
        if level is None:
            level = int(np.argmin(np.abs(self._exposures - 1.0)))
        img = self._levels.get(level)
        if img is None:
            cam = self.camera
            if self._base is None:
                img = np.zeros((cam.height, cam.width, 3), np.uint8)
            else:
                small = cv2.convertScaleAbs(self._base, alpha=float(self._exposures[level]))
                img = cv2.resize(small, (cam.width, cam.height), interpolation=cv2.INTER_LINEAR)
            img.flags.writeable = False
            self._levels[level] = img
        return img

    # --- frames -------------------------------------------------------------------------------------------

    def render(
        self,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        *,
        omega: float = 0.0,
        visible: np.ndarray | None = None,
        noise: ImageNoise | None = None,
        rng: np.random.Generator | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """A uint8 (H, W, 3) BGR image from a pursuer at (xp, yp, theta) turning at `omega` rad/s (CCW
        positive), of an evader at (xe, ye) with body heading `evader_heading`.

        `visible` (N,) bool masks markers out (self-occlusion); `noise` is applied to the markers as in
        `render_markers`. Per-frame draws from `rng` (else the episode's), in this order: the exposure level
        (if exposure_jitter > 0), then `noise`'s N x 2 centre offsets (pixel_std > 0) and N drop uniforms
        (drop_probability > 0). A fresh array is returned unless `out` (overwritten) is given.
        """
        cam, cfg, pattern = self.camera, self.config, self.pattern
        if isinstance(omega, (bool, np.bool_)) or not isinstance(omega, numbers.Real) or not math.isfinite(omega):
            raise ValueError(f"omega must be a finite real number (rad/s), got {omega!r}")
        omega = float(omega)
        if len(evader_position) != 2:
            raise ValueError(f"evader_position must be (xe, ye), got {evader_position!r}")
        N = pattern.n_markers
        if visible is not None:
            visible = np.asarray(visible)
            if visible.shape != (N,) or visible.dtype != np.bool_:
                raise ValueError(f"visible must be a bool array of shape ({N},), got {visible!r}")
        gen = rng if rng is not None else self.rng
        n_levels = len(self._exposures)
        level = min(int(gen.random() * n_levels), n_levels - 1) if cfg.exposure_jitter > 0 else None
        exposure = float(self._exposures[level]) if level is not None else 1.0
        self.last_exposure = exposure
        shape = (cam.height, cam.width, 3)
        if out is not None and (not isinstance(out, np.ndarray) or out.shape != shape or out.dtype != np.uint8):
            raise ValueError(f"out must be a uint8 array of shape {shape}, got {getattr(out, 'shape', out)}")
        if self._base is None:  # black: a fresh zeroed array costs only the pages that get drawn on
            img = np.zeros(shape, np.uint8) if out is None else out
            if out is not None:
                out.fill(0)
        else:
            background = self.background(level)
            img = background.copy() if out is None else out
            if out is not None:
                np.copyto(out, background)

        Me, te = pattern.world_transform(float(evader_position[0]), float(evader_position[1]), float(evader_heading))
        Mc, tc = cam.camera_frame_transform(pursuer_pose)
        D = self._n_distractors
        streaking = cfg.exposure_time > 0 and omega != 0
        if not (D or streaking or self._field is not None):
            # markers only: exactly render_markers' arithmetic (body -> world -> camera as one rigid map)
            Pc = pattern.body_points @ (Me @ Mc) + (te @ Mc + tc)
            Pw = None
        else:
            Pw = self._world  # markers, then each distractor's copy nearest to the pursuer
            np.matmul(pattern.body_points, Me, out=Pw[:N])
            Pw[:N] += te
            if D:
                cell = cfg.distractor_cell
                xy = self._distractor_xy
                Pw[N:, :2] = xy + cell * np.floor((np.array(pursuer_pose[:2], float) - xy) / cell + 0.5)
            if not streaking:
                Pc = Pw @ Mc + tc
        if streaking:  # the frame's pose and the exposure's first and last, projected in one call
            # turning the pursuer by -h about its centre C turns its view of the world by +h about C:
            # P -> (P - C) R + C, R the row-vector rotation by +h (start) or -h (end), then (Mc, tc)
            half = 0.5 * omega * cfg.exposure_time
            ch, sh = math.cos(half), math.sin(half)
            C = np.array([float(pursuer_pose[0]), float(pursuer_pose[1]), 0.0])
            R3 = np.array(
                (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
                + (ch, sh, 0.0, -sh, ch, 0.0, 0.0, 0.0, 1.0)
                + (ch, -sh, 0.0, sh, ch, 0.0, 0.0, 0.0, 1.0)
            ).reshape(3, 3, 3)
            M3 = R3 @ Mc
            P3 = Pw @ M3
            P3 += (C @ Mc + tc - C @ M3)[:, None, :]
            Pc = P3[0]
            px3, vis3 = cam.project(P3)
            pixels, vis = px3[0], vis3[0]
        else:
            pixels, vis = cam.project(Pc)
        if D:  # render.marker_radii_px for the markers, the same clipped scaling for the distractors
            radii = self._physical_radii * cam.pixel_scale(Pc)
            _clip(radii, MIN_RADIUS_PX, MAX_RADIUS_PX)
        else:
            radii = marker_radii_px(cam, pattern, Pc)
        if visible is not None:
            vis[:N] &= visible
        blur = 0.0
        shift = None  # the markers' pixel noise, which moves their streaks too
        if noise is not None and not noise.is_null:
            if noise.pixel_std > 0:
                shift = gen.normal(0.0, noise.pixel_std, (N, 2))
                pixels[:N] += shift
            if noise.drop_probability > 0:
                vis[:N] &= gen.random(N) >= noise.drop_probability
            blur = noise.blur_sigma

        K = int(np.count_nonzero(vis))
        if K == 0:
            return img
        # farthest first (render_markers' order; markers before distractors on ties), the hidden ones last
        key = np.einsum("ij,ij->i", Pc, Pc)
        np.negative(key, out=key)
        key[~vis] = np.inf
        order = np.argsort(key, kind="stable")[:K]
        centres = pixels[order]
        rads = radii[order]
        # brightness of each blob: gain, exposure, vignetting at its pixel, illumination at its place
        factor = np.full(K, self.gain * exposure)
        if cfg.vignetting > 0:
            d = centres - self._vig_centre
            factor *= np.maximum(1.0 - (d[:, 0] ** 2 + d[:, 1] ** 2) * self._vig_scale, 0.0)
        if Pw is not None and self._field is not None:
            self._shade[:N] = self._illumination_at(float(evader_position[0]), float(evader_position[1]))
            factor *= self._shade[order]

        polys: list[np.ndarray | None] = [None] * K
        if streaking:
            ends = px3[1:, order]  # (2, K, 2): where each blob is at the exposure's start and end
            if shift is not None:
                m = order < N
                ends[:, m] += shift[order[m]]
            seg = ends[1] - ends[0]
            length = np.hypot(seg[:, 0], seg[:, 1])
            ok = length >= _MIN_STREAK_PX  # False for NaN (an end not projectable): a still disc
            if ok.any():
                if not ok.all():  # those are drawn as discs: keep their (unused) polygons finite
                    ends = np.where(ok[None, :, None], ends, centres[None])
                    seg = np.where(ok[:, None], seg, 0.0)
                    length = np.where(ok, length, 1.0)
                pr = math.pi * rads
                factor = np.where(ok, factor * pr / (pr + 2.0 * length), factor)  # the still disc's sum
                rd = seg * (rads / length)[:, None]
                basis = np.concatenate((ends[0], ends[1], rd, rd[:, ::-1] * _ACROSS), axis=1).reshape(K, 4, 2)
                fixed = _CAPSULE @ basis
                fixed = np.rint(_clip(fixed, -_COORD_LIMIT * _ONE, _COORD_LIMIT * _ONE), out=fixed).astype(np.int32)
                polys = list(fixed) if ok.all() else [p if k else None for p, k in zip(fixed, ok.tolist(), strict=True)]
        # one fixed-point conversion for everything cv2 draws: centre (1/256 px), radius (1/256 px), BGR
        spec = np.empty((K, 6))
        spec[:, :2] = centres
        spec[:, 2] = rads
        spec[:, :3] *= _ONE
        color_index = self._color_index[order] if D else order
        np.multiply(self._colors[color_index], factor[:, None], out=spec[:, 3:])
        _clip(spec, _SPEC_LO, _SPEC_HI)
        for (cu, cv, r, c0, c1, c2), poly in zip(np.rint(spec).astype(np.int64).tolist(), polys, strict=True):
            if poly is None:
                cv2.circle(img, (cu, cv), r, (c0, c1, c2), -1, cv2.LINE_AA, _SHIFT)
            else:
                cv2.fillConvexPoly(img, poly, (c0, c1, c2), cv2.LINE_AA, _SHIFT)

        if blur > 0:
            m = order < N
            pts = centres[m]
            if streaking:
                e = ends[:, m].reshape(-1, 2)
                pts = np.concatenate((pts, e[np.all(np.isfinite(e), axis=1)]))
            _blur_box(img, pts, blur)
        return img


def _blur_box(img: np.ndarray, pts: np.ndarray, blur: float) -> None:
    """ImageNoise.blur_sigma: Gaussian blur of the box around the drawn markers, as render_markers does."""
    if pts.size == 0:
        return
    H, W = img.shape[:2]
    pad = MAX_RADIUS_PX + 2.0 + math.ceil(3.0 * blur)
    (lx, ly), (hx, hy) = pts.min(axis=0).tolist(), pts.max(axis=0).tolist()
    x0, y0 = min(max(int(lx - pad), 0), W), min(max(int(ly - pad), 0), H)
    x1, y1 = max(min(int(math.ceil(hx + pad)) + 1, W), 0), max(min(int(math.ceil(hy + pad)) + 1, H), 0)
    if x1 > x0 and y1 > y0:
        roi = img[y0:y1, x0:x1]
        roi[...] = cv2.GaussianBlur(roi, (0, 0), blur)


# Capsule outline: a disc split at +-90 deg from the motion, its front half about the streak's end, its back
# half about its start. Vertex = w0 start + w1 end + w2 (r d) + w3 (r n), d the unit motion, n across it.
def _capsule_template() -> np.ndarray:
    ang = np.concatenate(
        (
            np.linspace(-0.5 * math.pi, 0.5 * math.pi, _CAP_POINTS + 2),
            np.linspace(0.5 * math.pi, 1.5 * math.pi, _CAP_POINTS + 2),
        )
    )
    front = np.arange(ang.size) < _CAP_POINTS + 2
    return np.column_stack((~front, front, np.cos(ang), np.sin(ang))).astype(float) * _ONE  # fixed point


_CAPSULE = _capsule_template()


def _capsules(start: np.ndarray, end: np.ndarray, rd: np.ndarray) -> np.ndarray:
    """Polygons (K, 2 _CAP_POINTS + 4, 2), in pixels, of discs swept from start (K, 2) to end (K, 2); rd (K, 2)
    is the unit motion direction times each disc's radius."""
    basis = np.concatenate((start, end, rd, rd[:, ::-1] * (-1.0, 1.0)), axis=1).reshape(len(rd), 4, 2)
    return (_CAPSULE @ basis) / _ONE


def _hsv_to_bgr(hue_deg: float, sat: float) -> np.ndarray:
    """BGR (3,) float32 in [0, 1] of a colour with value 1."""
    h = (hue_deg % 360.0) / 60.0
    i, f = int(h) % 6, h - int(h)
    p, q, t = 1.0 - sat, 1.0 - sat * f, 1.0 - sat * (1.0 - f)
    r, g, b = ((1, t, p), (q, 1, p), (p, 1, t), (p, q, 1), (t, p, 1), (1, p, q))[i]
    return np.array([b, g, r], np.float32)


def _vignette_frame(cam: Camera) -> tuple[np.ndarray, float]:
    """Centre (2,) and squared radius of the vignetting: principal point and farthest corner (conventional),
    mirror centre and rim (omnidirectional, any other camera: image centre and corner)."""
    if isinstance(cam, OmnidirectionalCamera):
        rim = cam.gamma * float(cam.radius_at_elevation(cam.min_elevation))
        return np.array([cam.u0, cam.v0]), rim * rim
    u0 = getattr(cam, "u0", 0.5 * (cam.width - 1))
    v0 = getattr(cam, "v0", 0.5 * (cam.height - 1))
    dx = max(u0 + 0.5, cam.width - 0.5 - u0)
    dy = max(v0 + 0.5, cam.height - 0.5 - v0)
    return np.array([u0, v0]), dx * dx + dy * dy


def _background_geometry(cam: Camera, cfg: SceneConfig) -> _Geometry:
    """Rays of the half-resolution grid's pixels, the surface each meets and its texture coordinates."""
    H, W = cam.height, cam.width
    h, w = (H + 1) // 2, (W + 1) // 2
    # cv2.resize (INTER_LINEAR) maps the full image's pixel x to the small one's (x + 0.5) w/W - 0.5
    u = (np.arange(w) + 0.5) * (W / w) - 0.5
    v = (np.arange(h) + 0.5) * (H / h) - 0.5
    uu, vv = np.meshgrid(u, v)
    hc = cam.height_above_ground
    R = cfg.wall_distance
    if isinstance(cam, PinholeCamera):
        xy = cam.pixel_to_normalized(np.stack((uu, vv), axis=-1))  # ray (x, y, 1): right, up, forward
        ray = np.concatenate((xy, np.ones(xy.shape[:-1] + (1,))), axis=-1)
        right, up, fwd = ray[..., 0], ray[..., 1], ray[..., 2]
        valid = np.isfinite(right)
        own = np.zeros(valid.shape, bool)
    else:
        mx, my = (uu - cam.u0) / cam.gamma, (cam.v0 - vv) / cam.gamma
        r2 = mx * mx + my * my
        with np.errstate(invalid="ignore"):
            lam = (cam.xi + np.sqrt(1.0 + (1.0 - cam.xi**2) * r2)) / (r2 + 1.0)
        right, fwd, up = lam * mx, lam * my, lam - cam.xi  # on the unit sphere (mirror frame)
        with np.errstate(invalid="ignore"):
            elev = np.arcsin(np.clip(up, -1.0, 1.0))
            valid = np.isfinite(elev) & (elev >= cam.min_elevation)
            own = valid & (elev > cam.max_elevation)
        valid &= ~own
    horiz = np.hypot(right, fwd)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(up < 0, hc / -up, np.inf)  # ray parameter where it meets the floor
        t_wall = R / horiz
        floor = valid & (t_floor * horiz < R)
        t = np.where(floor, t_floor, t_wall)
        hit_x, hit_y, hit_z = right * t, fwd * t, hc + up * t
    wall = valid & ~floor
    region = np.zeros((h, w), np.intp)
    region[floor], region[wall], region[own] = 1, 2, 3
    az = np.arctan2(right, fwd)
    # texture coordinates (m): the floor point, or (arc length, height) on the wall
    a = np.where(floor, hit_x, R * az)
    b = np.where(floor, hit_y, hit_z)
    a = np.where(floor | wall, a, 0.0)
    b = np.where(floor | wall, b, 0.0)
    dist = np.where(floor | wall, np.sqrt(hit_x**2 + hit_y**2 + (hit_z - hc) ** 2), 0.0)
    # size (m) of a half-resolution pixel on the surface: distance over the local focal length, stretched
    # by the grazing angle on the floor
    if isinstance(cam, PinholeCamera):
        focal = cam.fx / np.sqrt(right**2 + up**2 + fwd**2)  # px per unit tangent angle, at the ray
    else:
        focal = cam.gamma / (up + cam.xi)
    with np.errstate(divide="ignore", invalid="ignore"):
        slant = np.where(floor, np.minimum(np.sqrt(right**2 + up**2 + fwd**2) / np.abs(up), 20.0), 1.0)
        footprint = np.where(floor | wall, 2.0 * dist * slant / focal, 0.0)
    # lattice coordinates; on the wall a whole number of lattice periods goes round (no seam behind)
    around = _LATTICE * max(1, round(2.0 * math.pi * R / (cfg.texture_scale * _LATTICE)))
    a = np.where(wall, az * (around / (2.0 * math.pi)), a / cfg.texture_scale)
    b = b / cfg.texture_scale
    maps = tuple(tuple(np.mod(c * f, _LATTICE).astype(np.float32) for c in (a, b)) for f, _ in _OCTAVES)
    # bilinear value noise has 2/3 of its lattice's std: the octaves sum to unit std where none fades
    norm = 1.5 / math.sqrt(sum(amp * amp for _, amp in _OCTAVES))
    weights = np.stack(
        [norm * amp / (1.0 + (2.0 * footprint * f / cfg.texture_scale) ** 2) for f, amp in _OCTAVES]
    ).astype(np.float32)
    # world point seen from the start pose (pursuer at the origin facing +y: right = +x, forward = +y)
    wx = np.where(floor, hit_x, np.where(wall, R * np.sin(az), 0.0))
    wy = np.where(floor, hit_y, np.where(wall, R * np.cos(az), 0.0)) + cam.mount_offset
    centre, radius2 = _vignette_frame(cam)
    vig = np.maximum(1.0 - cfg.vignetting * ((uu - centre[0]) ** 2 + (vv - centre[1]) ** 2) / radius2, 0.0)
    return _Geometry(region, wx, wy, maps, weights, vig.astype(np.float32))  # type: ignore[arg-type]


def save_examples(folder: str | Path, seed: int = 0) -> list[Path]:
    """Write example images of the "realistic" preset to `folder`: realistic_conventional.png (still),
    realistic_conventional_turning.png (the pursuer turning at 1 rad/s, its top rate), and
    realistic_omnidirectional.png (turning at 1 rad/s). Returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    pattern = MarkerPattern()
    config = SceneConfig.realistic()
    pose = np.array([0.0, 0.0, math.pi / 2])
    shots = [
        ("realistic_conventional.png", "conventional", 0.0, (0.4, 1.8)),
        ("realistic_conventional_turning.png", "conventional", 1.0, (-1.6, 1.4)),
        ("realistic_omnidirectional.png", "omnidirectional", 1.0, (1.0, 1.2)),
    ]
    paths = []
    for k, (name, camera, omega, evader) in enumerate(shots):
        rng = np.random.default_rng([seed, k])
        renderer = SceneRenderer(realistic_camera(camera), pattern, config, rng)
        img = renderer.render(pose, np.array(evader), 0.3, omega=omega)
        path = folder / name
        if not cv2.imwrite(str(path), img):
            raise OSError(f"could not write {path}")
        paths.append(path)
    return paths


__all__ = ["EFFECTS", "DistractorLayout", "SceneConfig", "SceneRenderer", "realistic_camera", "save_examples"]
