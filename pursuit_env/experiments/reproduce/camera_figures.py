"""Camera-image figures (Secs. 6.2-6.3): the auxiliary views (Figs. 10, 16), the target images (Figs. 12a-b,
14, 18a-b) and the marker points' image tracks (Figs. 12c, 15b, 18c)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pursuit_env.cameras import OmnidirectionalCamera
from pursuit_env.experiments.reproduce.experiments import VERTEX_MARKERS
from pursuit_env.experiments.reproduce.games import ExperimentResult
from pursuit_env.experiments.reproduce.plotting import _pyplot


def _draw_omni_rims(ax: Any, cam: Any, labels: bool) -> None:
    """The omnidirectional image's visible annulus: the mirror's lowest and highest elevations."""
    from matplotlib.patches import Circle

    for elev, name in ((cam.min_elevation, "lowest"), (cam.max_elevation, "highest")):
        r = float(cam.gamma * cam.radius_at_elevation(elev))
        ax.add_patch(Circle((cam.u0, cam.v0), r, fill=False, ec="0.55", ls=":", lw=1))
        if labels:
            ax.text(cam.u0 + r * 0.72, cam.v0 - r * 0.72, f"{name} elevation", fontsize=7, color="0.45")
    ax.plot(cam.u0, cam.v0, "+", color="0.55")


def _zoom_box(points: np.ndarray, pad: float) -> tuple[float, float, float, float] | None:
    """Square box (u0, u1, v0, v1) around finite pixel points (N, 2), or None if there are none."""
    ok = points[np.all(np.isfinite(points), axis=1)]
    if len(ok) == 0:
        return None
    lo, hi = ok.min(0), ok.max(0)
    c, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + pad
    return c[0] - half, c[0] + half, c[1] - half, c[1] + half


def _add_zoom(ax: Any, box: tuple[float, float, float, float], draw: Callable[[Any], None], size: tuple[int, int]):
    """An inset that redraws the panel (``draw(inset)``) zoomed on ``box``, in the corner farthest from it."""
    w, h = size
    cu, cv = 0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3])
    fx = 0.02 if cu > w / 2 else 0.6
    fy = 0.02 if cv < h / 2 else 0.6  # axes fraction from the bottom; image v grows downward
    ins = ax.inset_axes([fx, fy, 0.38, 0.38])
    draw(ins)
    ins.set_xlim(box[0], box[1])
    ins.set_ylim(box[3], box[2])
    ins.set_aspect("equal")
    ins.set_xticks([])
    ins.set_yticks([])
    for spine in ins.spines.values():
        spine.set_color("goldenrod")
    ax.indicate_inset_zoom(ins, edgecolor="goldenrod")
    return ins


def plot_camera_image(image_bgr: np.ndarray, camera: Any, path: Path, title: str, dpi: int) -> None:
    """A camera image as the pursuer sees it, zoomed on the markers (Figs. 10, 12a-b, 14, 16, 18a-b)."""
    plt = _pyplot()
    rgb = image_bgr[..., ::-1]
    h, w = rgb.shape[:2]
    omni = isinstance(camera, OmnidirectionalCamera)
    fig, ax = plt.subplots(figsize=(6.4, 5.2))

    def draw(a: Any) -> None:
        a.imshow(rgb, interpolation="nearest")
        if omni:
            _draw_omni_rims(a, camera, labels=a is ax)

    draw(ax)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    kind = "omnidirectional" if omni else "conventional"
    ax.set_title(f"{title}\n{kind} camera, {w}x{h} px", fontsize=10)
    lit = np.argwhere(rgb.max(axis=2) > 10)[:, ::-1].astype(float)
    box = _zoom_box(lit, 12.0)
    if box is not None and box[1] - box[0] < 0.5 * min(h, w):
        _add_zoom(ax, box, draw, (w, h))
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def plot_image_tracks(result: ExperimentResult, tracks: np.ndarray, path: Path, title: str, dpi: int) -> None:
    """Image trajectories of the marker points (Figs. 12c, 15b, 18c), the image border drawn."""
    from matplotlib.patches import Rectangle

    plt = _pyplot()
    cam = result.sensor.camera
    colors = result.sensor.pattern.colors[:, ::-1] / 255.0
    fig, ax = plt.subplots(figsize=(6.6, 5.4))

    def draw(a: Any) -> None:
        a.add_patch(Rectangle((-0.5, -0.5), cam.width, cam.height, fill=False, ec="black", lw=1.5))
        if isinstance(cam, OmnidirectionalCamera):
            _draw_omni_rims(a, cam, labels=a is ax)
        for k in range(tracks.shape[1]):
            if k not in VERTEX_MARKERS:
                a.plot(*tracks[:, k].T, color="0.7", lw=0.8, label="other markers" if k == 1 else None)
        for i, k in enumerate(VERTEX_MARKERS):
            tr = tracks[:, k]
            a.plot(*tr.T, color=colors[k], lw=2.0, label=f"vertex {i + 1}")
            ok = np.flatnonzero(np.isfinite(tr[:, 0]))
            if ok.size:
                a.plot(*tr[ok[0]], "o", color=colors[k], mec="black", ms=7)
                a.plot(*tr[ok[-1]], "X", color=colors[k], mec="black", ms=8)

    draw(ax)
    ax.plot([], [], "o", color="white", mec="black", label="start")
    ax.plot([], [], "X", color="white", mec="black", label="capture")
    seen = np.isfinite(tracks[..., 0])
    ax.set_xlim(-20, cam.width + 20)
    ax.set_ylim(cam.height + 20, -20)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(
        f"{title}\ndetected in the observed images; all {tracks.shape[1]} markers found in "
        f"{seen.all(axis=1).mean():.0%} of {len(tracks)} frames",
        fontsize=10,
    )
    ax.legend(loc="lower right", fontsize=7, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
