"""Trajectory figures of every experiment: the realistic space (Figs. 8a, 9a, 11a, 13a, 17a), the reduced
space (Figs. 8b, 9b, 11b, 13b, 17b), and Sec. 6.2's snapshot with the field of view (Fig. 15a)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pursuit_env.cameras import PinholeCamera
from pursuit_env.envs.simulate import Episode
from pursuit_env.experiments.reproduce.experiments import VERTEX_MARKERS
from pursuit_env.experiments.reproduce.games import ExperimentResult
from pursuit_env.experiments.reproduce.images import estimated_states
from pursuit_env.experiments.reproduce.plotting import (
    _EVADER_COLOR,
    _PURSUER_COLOR,
    _RR_COLOR,
    _RS_COLOR,
    _draw_surfaces,
    _pyplot,
    _shade_policy_regions,
)
from pursuit_env.experiments.reproduce.results import Outcome, format_outcome, format_start
from pursuit_env.game import partition
from pursuit_env.params import GameParams


def _draw_ddr(ax: Any, pose: np.ndarray, params: GameParams, color: str, alpha: float = 1.0) -> None:
    """The DDR as its two wheels (2b apart) and a heading arrow."""
    x, y, th = pose
    axle = np.array([[x, y]]) + params.b * np.array([[np.sin(th), -np.cos(th)], [-np.sin(th), np.cos(th)]])
    ax.plot(axle[:, 0], axle[:, 1], color="0.4", lw=0.8, alpha=alpha)
    fwd = np.array([np.cos(th), np.sin(th)])
    right = np.array([np.sin(th), -np.cos(th)])
    for side in (-1.0, 1.0):
        w = np.array([x, y]) + side * params.b * right
        seg = np.array([w - 0.3 * fwd, w + 0.3 * fwd])
        ax.plot(seg[:, 0], seg[:, 1], color="0.15", lw=3.5, alpha=alpha, solid_capstyle="butt")
    ax.annotate(
        "",
        (x + 1.3 * params.b * fwd[0], y + 1.3 * params.b * fwd[1]),
        (x, y),
        arrowprops=dict(arrowstyle="-|>", color=color, lw=1.5, alpha=alpha),
    )


def _side_away(pose: np.ndarray, others: np.ndarray) -> np.ndarray:
    """The unit vector across the heading (left or right) whose side is farther from ``others`` (N, 2):
    where a pursuer label goes without covering the evader's."""
    left = np.array([-np.sin(pose[2]), np.cos(pose[2])])
    d = float(np.min(np.hypot(*(others - (pose[:2] + 0.3 * left)).T)))
    d_right = float(np.min(np.hypot(*(others - (pose[:2] - 0.3 * left)).T)))
    return left if d >= d_right else -left


def _square_limits(ax: Any, points: np.ndarray, margin: float) -> None:
    """Equal axes with a square view around ``points`` (N, 2)."""
    lo, hi = points.min(0) - margin, points.max(0) + margin
    c, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_aspect("equal")


def plot_world(result: ExperimentResult, ep: Episode, path: Path, title: str, dpi: int) -> None:
    """Trajectories in the realistic space with P_I, E_I, P_F, E_F (Figs. 8a, 9a, 11a, 13a, 17a)."""
    from matplotlib.patches import Circle

    plt = _pyplot()
    params = ep.params
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    P, E = ep.pursuer_pose, ep.evader_position
    ax.plot(P[:, 0], P[:, 1], color=_PURSUER_COLOR, lw=2, label="pursuer (DDR centre)")
    ax.plot(E[:, 0], E[:, 1], color=_EVADER_COLOR, lw=2, label="evader")
    ticks = np.flatnonzero(np.isclose(np.mod(ep.time + 1e-9, 1.0), 0.0, atol=ep.dt / 2))[1:]
    ax.plot(P[ticks, 0], P[ticks, 1], "o", color=_PURSUER_COLOR, ms=3.5, label="every 1 s")
    ax.plot(E[ticks, 0], E[ticks, 1], "o", color=_EVADER_COLOR, ms=3.5)
    _draw_ddr(ax, P[0], params, _PURSUER_COLOR, 0.5)
    _draw_ddr(ax, P[-1], params, _PURSUER_COLOR)
    end_style = dict(fill=False, ls="--", lw=1.0)
    ax.add_patch(Circle(P[-1, :2], params.l, ec="0.3", label="capture circle r = l, at the end", **end_style))
    for name, pt, away in (
        ("$P_I$", P[0, :2], _side_away(P[0], E[[0, -1]])),
        ("$E_I$", E[0], E[0] - P[0, :2]),
        ("$P_F$", P[-1, :2], _side_away(P[-1], E[[0, -1]])),
        ("$E_F$", E[-1], E[-1] - P[-1, :2]),
    ):
        ax.plot(*pt, "k.", ms=8)
        d = away / max(float(np.hypot(*away)), 1e-9)
        ax.annotate(
            name, pt, xytext=16 * d, textcoords="offset points", fontsize=12, ha="center", va="center", zorder=6
        )
    outcome = format_outcome(Outcome.of(ep))
    ax.set_title(f"{title}\n{outcome}", fontsize=10)
    _square_limits(ax, np.vstack([P[:, :2], E]), 1.5)
    ax.grid(alpha=0.3)
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def plot_reduced(result: ExperimentResult, ep: Episode, path: Path, title: str, dpi: int) -> None:
    """The system's trajectory in the reduced space over the partition, I and F marked (Figs. 8b-17b)."""
    plt = _pyplot()
    params = ep.params
    q = ep.reduced_state
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    lim = max(2.6, float(np.max(np.abs(q))) + 0.6)
    x0, x1 = min(-0.6, float(q[:, 0].min()) - 0.6), max(lim, float(q[:, 0].max()) + 0.6)
    y0, y1 = min(-0.6, float(q[:, 1].min()) - 0.6), max(lim, float(q[:, 1].max()) + 0.6)
    _shade_policy_regions(ax, params, (x0, x1, y0, y1), 400)
    _draw_surfaces(ax, params, 2 * max(x1, y1, -x0, -y0), "all", labels=False)
    est = estimated_states(result) if ep is result.episode else {}
    if "raw" in est:
        raw = est["raw"]
        ok = np.all(np.isfinite(raw), axis=1)
        ax.plot(raw[ok, 0], raw[ok, 1], ".", color="0.45", ms=2.0, label="trifocal estimate (per frame)")
    if "state" in est:
        ax.plot(est["state"][:, 0], est["state"][:, 1], "--", color="0.1", lw=1.0, label="filtered estimate")
    ax.plot(q[:, 0], q[:, 1], color=_EVADER_COLOR, lw=2, label="evader (true)")
    ax.plot(*q[0], "ko", ms=5)
    ax.plot(*q[-1], "ks", ms=5)
    ax.annotate("I", q[0], q[0] + np.array([0.1, 0.1]), fontsize=13, weight="bold")
    ax.annotate("F", q[-1], q[-1] + np.array([0.1, -0.25]), fontsize=13, weight="bold")
    ax.plot([], [], color="black", lw=2.6, label="US")
    ax.plot([], [], color="red", lw=1.8, label="TS")
    ax.plot([], [], color="magenta", lw=2.2, label="BS")
    ax.plot([], [], color="darkorange", lw=2.2, label="DS")
    ax.plot([], [], color="black", lw=3.2, label="UP (bold arc), BUP (dot)")
    ax.plot([], [], color="green", lw=1.4, ls="--", label="Region II / III frontier")
    ax.fill([], [], color=_RS_COLOR, label="$R_S$ (drive)")
    ax.fill([], [], color=_RR_COLOR, label="$R_R$ (rotate)")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), to the pursuer's right")
    ax.set_ylabel("y (m), along the pursuer's heading")
    start = format_start(result.experiment.start)
    ax.set_title(f"{title}\nstart {start}, {format_outcome(Outcome.of(ep))}", fontsize=10)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def snapshot_step(ep: Episode) -> int:
    """The step shown in Fig. 15a: the DDR half-way through its first turn (|phi| down to half its start)."""
    phi = np.abs(np.arctan2(ep.reduced_state[:, 0], ep.reduced_state[:, 1]))
    half = np.flatnonzero(phi <= 0.5 * phi[0])
    return int(half[0]) if half.size and phi[0] > 0.05 else int(round((len(ep.time) - 1) / 5))


def plot_snapshot(result: ExperimentResult, k: int, path: Path, title: str, dpi: int) -> None:
    """Fig. 15a: the world at step k with the conventional camera's field of view drawn."""
    from matplotlib.patches import Circle, Polygon

    plt = _pyplot()
    ep = result.episode
    params = ep.params
    cam = result.sensor.camera
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    pose, e = ep.pursuer_pose[k], ep.evader_position[k]
    ax.plot(*ep.pursuer_pose[: k + 1, :2].T, color=_PURSUER_COLOR, lw=2, label="pursuer so far")
    ax.plot(*ep.evader_position[: k + 1].T, color=_EVADER_COLOR, lw=2, label="evader so far")
    ax.add_patch(Circle(pose[:2], params.l, fill=False, ls="--", ec="0.3", label="capture circle r = l"))
    half = cam.half_fov if isinstance(cam, PinholeCamera) else np.pi
    reach = 2.5 * float(np.hypot(*(e - pose[:2]))) + 2.0
    ang = pose[2] - np.linspace(-half, half, 40)
    origin = pose[:2] + cam.mount_offset * np.array([np.cos(pose[2]), np.sin(pose[2])])
    rim = origin + reach * np.stack([np.cos(ang), np.sin(ang)], -1)
    ax.add_patch(Polygon(np.vstack([origin, rim]), color="#ffe9a8", alpha=0.6, zorder=0, label="field of view"))
    for edge in (rim[0], rim[-1]):
        ax.plot([origin[0], edge[0]], [origin[1], edge[1]], color="#b08000", lw=1.5)
    _draw_ddr(ax, pose, params, _PURSUER_COLOR)
    pts = result.sensor.pattern.world_points(float(e[0]), float(e[1]), float(ep.evader_heading[k]))
    tri = pts[list(VERTEX_MARKERS) + [VERTEX_MARKERS[0]], :2]
    ax.plot(tri[:, 0], tri[:, 1], color=_EVADER_COLOR, lw=1.5)
    ax.scatter(pts[:, 0], pts[:, 1], c=result.sensor.pattern.colors[:, ::-1] / 255.0, s=18, zorder=4, ec="k", lw=0.3)
    q = ep.reduced_state[k]
    region = partition.REGION_NAMES[int(ep.region[k])]
    ax.set_title(
        f"{title}\nt = {ep.time[k]:.2f} s, half field of view {np.degrees(half):.0f} deg, "
        f"evader at phi = {abs(np.degrees(np.arctan2(q[0], q[1]))):.0f} deg to the "
        f"{'right' if q[0] >= 0 else 'left'} ({region})",
        fontsize=10,
    )
    c = 0.5 * (pose[:2] + e)
    span = max(3.5, 0.8 * float(np.hypot(*(e - pose[:2]))) + 2.0)
    ax.set_xlim(c[0] - span, c[0] + span)
    ax.set_ylim(c[1] - span, c[1] + span)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
