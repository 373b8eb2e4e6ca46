"""Common plotting helpers and styles: headless matplotlib (Agg), the colours, and the partition's R_S / R_R
shading and singular surfaces (Fig. 2 and every reduced-space figure)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pursuit_env.game import partition
from pursuit_env.params import GameParams

_PURSUER_COLOR = "#1f5fbf"
_EVADER_COLOR = "#c8302a"
_RS_COLOR = "#dbe9f7"
_RR_COLOR = "#fbe3c8"
_REGION_COLORS = {"I": "#cfe3f5", "II": "#f7d6ae", "III": "#fdeedd"}


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as err:  # pragma: no cover - depends on the install
        raise SystemExit("pursuit-env reproduce needs matplotlib: pip install 'pursuit-env[plot]'") from err
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _mirrors(curve: np.ndarray) -> list[np.ndarray]:
    return [curve * np.array([sx, sy]) for sx in (1.0, -1.0) for sy in (1.0, -1.0)]


def _shade_policy_regions(ax: Any, params: GameParams, extent: tuple[float, float, float, float], n: int) -> None:
    """R_S / R_R of Theorem 1 (the classifier the pursuer runs) as a background image over ``extent``."""
    from matplotlib.colors import ListedColormap

    x0, x1, y0, y1 = extent
    xs = np.linspace(x0, x1, n)
    ys = np.linspace(y0, y1, n)
    X, Y = np.meshgrid(xs, ys)
    region = partition.classify(np.stack([X, Y], -1), params)
    cmap = ListedColormap(["white", _RS_COLOR, _RR_COLOR])
    ax.imshow(region, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=2.5, interpolation="nearest", zorder=0)


def _draw_surfaces(ax: Any, params: GameParams, r_max: float, quadrants: str, labels: bool) -> None:
    """The singular surfaces (US, TS, BS, DS), the usable part (UP), BUP and the tributary frontier."""
    mirror = _mirrors if quadrants == "all" else (lambda c: [c])
    curves = [
        (partition.universal_surface(params, r_max), dict(color="black", lw=2.6), "US"),
        (partition.transition_surface(params), dict(color="red", lw=1.8), "TS"),
        (partition.barrier_surface(params), dict(color="magenta", lw=2.2), "BS"),
        (partition.dispersal_surface(params, r_max), dict(color="darkorange", lw=2.2), "DS"),
        (partition.tributary_boundary(params), dict(color="green", lw=1.4, ls="--"), "tributary (II / III)"),
        (partition.usable_part(params), dict(color="black", lw=3.2), "UP"),
    ]
    t = np.linspace(0, 2 * np.pi, 361) if quadrants == "all" else np.linspace(0, np.pi / 2, 91)
    ax.plot(params.l * np.sin(t), params.l * np.cos(t), color="0.35", lw=1.0, label="terminal surface (r = l)")
    for curve, style, name in curves:
        for i, c in enumerate(mirror(curve)):
            ax.plot(c[:, 0], c[:, 1], label=name if (labels and i == 0) else None, **style)
    bup = params.l * np.array([np.sin(params.S), np.cos(params.S)])
    for i, c in enumerate(mirror(bup[None])):
        ax.plot(c[0, 0], c[0, 1], "ko", ms=5, label="BUP" if (labels and i == 0) else None, zorder=5)
