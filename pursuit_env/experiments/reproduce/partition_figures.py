"""Fig. 2: the partition of the reduced space, in the first quadrant (Figs. 2a, 2b) and in all four."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pursuit_env.experiments.reproduce.plotting import _REGION_COLORS, _draw_surfaces, _pyplot, _shade_policy_regions
from pursuit_env.game import partition
from pursuit_env.params import GameParams

# --- partition geometry for the plots ---


def _arc(params: GameParams, a0: float, a1: float, n: int = 60) -> np.ndarray:
    s = np.linspace(a0, a1, n)
    return params.l * np.stack([np.sin(s), np.cos(s)], -1)


def region_polygons(params: GameParams) -> dict[str, np.ndarray]:
    """Quadrant-1 polygons of Region I and Region II (Region III is the rest of R_R outside the capture disc)."""
    ts = partition.transition_surface(params)  # F -> Lemma 1 point
    bs = partition.barrier_surface(params)  # BUP -> Lemma 1 point
    trib = partition.tributary_boundary(params)  # F -> DS
    region_one = np.vstack([_arc(params, 0.0, params.S), bs, ts[::-1], [[0.0, params.l]]])
    region_two = np.vstack([ts, bs[::-1], _arc(params, params.S, np.pi / 2), trib[::-1]])
    return {"I": region_one, "II": region_two}


# --- figures ---


def plot_partition_q1(params: GameParams, path: Path, detailed: bool, dpi: int) -> None:
    """Fig. 2a (Regions I/II/III and all singular surfaces) or Fig. 2b (R_S and R_R)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    lim = 3.2
    if detailed:
        from matplotlib.patches import Circle, Polygon

        ax.add_patch(Polygon([[0, 0], [lim, 0], [lim, lim], [0, lim]], color=_REGION_COLORS["III"], zorder=0))
        for name, poly in region_polygons(params).items():
            ax.add_patch(Polygon(poly, closed=True, color=_REGION_COLORS[name], zorder=0.5))
        ax.add_patch(Circle((0, 0), params.l, color="white", zorder=0.6))
        ax.text(0.22, 1.25, "I", fontsize=15, weight="bold")
        ax.text(0.96, 0.72, "II", fontsize=15, weight="bold")
        ax.text(2.2, 1.6, "III", fontsize=15, weight="bold")
        ax.set_title("Fig. 2a: partition of the first quadrant (Vp=1, Ve=0.5, b=l=1)")
    else:
        _shade_policy_regions(ax, params, (-0.08, lim, -0.08, lim), 400)
        ax.text(0.25, 1.3, r"$R_S$", fontsize=16)
        ax.text(2.0, 1.4, r"$R_R$", fontsize=16)
        ax.text(0.06, 2.5, "US (in $R_S$)", fontsize=9)
        ax.set_title("Fig. 2b: partition for the feedback law: $R_S$ (drive), $R_R$ (rotate)")
    _draw_surfaces(ax, params, 2 * lim, "q1", labels=True)
    bup = params.l * np.array([np.sin(params.S), np.cos(params.S)])
    ax.annotate("BUP", bup, bup + np.array([0.25, -0.22]), fontsize=9, arrowprops=dict(arrowstyle="->", lw=0.8))
    ax.annotate(r"$y_c = l/\rho_v$", (0, params.y_c), (0.12, params.y_c + 0.12), fontsize=9)
    ax.text(0.06, 2.85, "US", fontsize=10, weight="bold")
    ax.text(2.6, 0.07, "DS", fontsize=10, weight="bold", color="darkorange")
    ax.text(0.4, 0.68, "UP", fontsize=10, weight="bold")
    ax.set_xlim(-0.08, lim)
    ax.set_ylim(-0.08, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), to the pursuer's right")
    ax.set_ylabel("y (m), along the pursuer's heading")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def plot_partition_all(params: GameParams, path: Path, dpi: int) -> None:
    """Fig. 2 mirrored into all four quadrants, with the classifier's R_S / R_R shading."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 6.4))
    lim = 3.2
    _shade_policy_regions(ax, params, (-lim, lim, -lim, lim), 500)
    _draw_surfaces(ax, params, 2 * lim, "all", labels=True)
    for sx in (1, -1):
        for sy in (1, -1):
            ax.text(sx * 0.3 - 0.12, sy * 1.25 - 0.08, r"$R_S$", fontsize=11)
    ax.text(1.9, 1.9, r"$R_R$", fontsize=14)
    ax.text(0.08, 2.7, "US", fontsize=9)
    ax.text(2.3, 0.08, "DS", fontsize=9)
    ax.annotate("", (0, 0.9), (0, 0.2), arrowprops=dict(arrowstyle="->", lw=1.5))
    ax.text(0.06, 0.35, "heading", fontsize=8)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), to the pursuer's right")
    ax.set_ylabel("y (m), along the pursuer's heading")
    ax.set_title("Partition in all four quadrants (y < 0: the DDR drives backward)")
    ax.legend(loc="lower left", fontsize=7, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
