"""Reproduce the paper's Sec. 6: the five experiments, Figs. 2 and 8-18, an animation and a results table.

Usage: ``pursuit-env reproduce [--out results] [--seed 0] [--quick] [--gallery docs/img]``.

Every game uses the paper's parameters (Vp = 1, Ve = 0.5, b = l = 1, Sec. 6) and the seed given. Each
experiment is played twice: with the paper's pursuer (open-loop in Sec. 6.1, the image-only
``VisualPursuer`` in Secs. 6.2-6.3) and with the state-feedback law of Theorem 1 on the true state, for
comparison. Output: PNG figures named by the paper's figure numbers, a GIF of one visual game (camera view
beside the world view), ``results.md`` (one table and the figure list) and ``results.json`` (raw numbers).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from policies import FeedbackPursuer, OpenLoopPursuer, OptimalEvader, StraightLineEvader, UnpredictableEvader
from pursuit_env.cameras import MarkerPattern, OmnidirectionalCamera, PinholeCamera, render_markers
from pursuit_env.game import partition
from pursuit_env.game.simulate import Episode, simulate
from pursuit_env.game.value import game_value
from pursuit_env.params import GameParams
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker

FEEDBACK_MAX_TIME = 20.0
"""Horizon (s) of the state-feedback comparison games and of the visual games."""
AUX_DISTANCES = (1.0, 2.0)
"""Distances (m) of the auxiliary views C2 and C1 from the evader, d_e and d_e + d_i (Sec. 6.2, Fig. 10)."""
VERTEX_MARKERS = (0, 3, 6)
"""Indices of the triangle's vertices in MarkerPattern: the paper tracks these 3 points (Figs. 12c, 15b)."""
ANIMATED_EXPERIMENT = "6.2-unpredictable"
GALLERY = (
    "fig02a_partition_q1.png",
    "fig02c_partition_all.png",
    "fig11a_world.png",
    "fig11b_reduced.png",
    "fig15a_snapshot_fov.png",
    "fig18c_image_tracks.png",
)
"""Figures copied to the README gallery by ``--gallery``."""

_PURSUER_COLOR = "#1f5fbf"
_EVADER_COLOR = "#c8302a"
_RS_COLOR = "#dbe9f7"
_RR_COLOR = "#fbe3c8"
_REGION_COLORS = {"I": "#cfe3f5", "II": "#f7d6ae", "III": "#fdeedd"}


@dataclass(frozen=True)
class Experiment:
    """One simulation of Sec. 6 and the paper's figures of it."""

    key: str
    section: str
    description: str
    start: tuple[float, float]
    paper_time: str
    pursuer: str  # "open-loop", "visual-conventional" or "visual-omnidirectional"
    evader: str  # "optimal", "suboptimal" (straight line) or "unpredictable"
    max_time: float
    figures: tuple[tuple[str, str], ...] = field(default=())  # (file name, caption)


EXPERIMENTS = (
    Experiment(
        "6.1-optimal",
        "6.1 (Fig. 8)",
        "open-loop pursuer vs optimal evader",
        (1.08, 0.0),
        "3.71 s",
        "open-loop",
        "optimal",
        FEEDBACK_MAX_TIME,
        (
            ("fig08a_world.png", "Fig. 8a: open-loop pursuer vs optimal evader, realistic space"),
            ("fig08b_reduced.png", "Fig. 8b: the same game in the reduced space"),
        ),
    ),
    Experiment(
        "6.1-open-loop",
        "6.1 (Fig. 9)",
        "open-loop pursuer vs suboptimal evader",
        (1.08, 0.0),
        "not captured by 3.71 s, distance grew",
        "open-loop",
        "suboptimal",
        3.71,
        (
            ("fig09a_world.png", "Fig. 9a: open-loop pursuer vs a suboptimal (straight-line) evader, realistic space"),
            ("fig09b_reduced.png", "Fig. 9b: the same game in the reduced space"),
        ),
    ),
    Experiment(
        "6.2-optimal",
        "6.2 (Figs. 10-12)",
        "conventional camera, optimal evader",
        (1.07, 1.97),
        "3.51 s",
        "visual-conventional",
        "optimal",
        FEEDBACK_MAX_TIME,
        (
            ("fig10a_aux_image_1m.png", "Fig. 10a: auxiliary image I2, conventional camera 1 m from the evader"),
            ("fig10b_aux_image_2m.png", "Fig. 10b: auxiliary image I1, conventional camera 2 m from the evader"),
            ("fig11a_world.png", "Fig. 11a: visual pursuer (conventional camera) vs optimal evader, realistic space"),
            ("fig11b_reduced.png", "Fig. 11b: the same game in the reduced space"),
            ("fig12a_target_start.png", "Fig. 12a: target image at the start of the game"),
            ("fig12b_target_end.png", "Fig. 12b: target image at capture"),
            ("fig12c_image_tracks.png", "Fig. 12c: image tracks of the marker points"),
        ),
    ),
    Experiment(
        "6.2-unpredictable",
        "6.2 (Figs. 13-15)",
        "conventional camera, unpredictable evader",
        (1.07, 1.97),
        "3.46 s",
        "visual-conventional",
        "unpredictable",
        FEEDBACK_MAX_TIME,
        (
            ("fig13a_world.png", "Fig. 13a: visual pursuer (conventional) vs unpredictable evader, realistic space"),
            ("fig13b_reduced.png", "Fig. 13b: the same game in the reduced space"),
            ("fig14a_target_start.png", "Fig. 14a: target image at the start of the game"),
            ("fig14b_target_end.png", "Fig. 14b: target image at capture"),
            ("fig15a_snapshot_fov.png", "Fig. 15a: snapshot of the game with the camera's field of view"),
            ("fig15b_image_tracks.png", "Fig. 15b: image tracks of the marker points"),
        ),
    ),
    Experiment(
        "6.3-unpredictable",
        "6.3 (Figs. 16-18)",
        "omnidirectional camera, unpredictable evader",
        (1.5, 0.75),
        "3.42 s",
        "visual-omnidirectional",
        "unpredictable",
        FEEDBACK_MAX_TIME,
        (
            ("fig16a_aux_image_1m.png", "Fig. 16a: auxiliary image I2, omnidirectional camera 1 m from the evader"),
            ("fig16b_aux_image_2m.png", "Fig. 16b: auxiliary image I1, omnidirectional camera 2 m from the evader"),
            ("fig17a_world.png", "Fig. 17a: visual pursuer (omnidirectional) vs unpredictable evader, realistic space"),
            ("fig17b_reduced.png", "Fig. 17b: the same game in the reduced space"),
            ("fig18a_target_start.png", "Fig. 18a: target image at the start of the game"),
            ("fig18b_target_end.png", "Fig. 18b: target image at capture"),
            ("fig18c_image_tracks.png", "Fig. 18c: image tracks of the marker points in the omnidirectional image"),
        ),
    ),
)

PARTITION_FIGURES = (
    ("fig02a_partition_q1.png", "Fig. 2a: partition of the first quadrant and its singular surfaces"),
    ("fig02b_partition_q1_policy.png", "Fig. 2b: the partition the feedback law uses, R_S and R_R"),
    ("fig02c_partition_all.png", "Fig. 2 in all four quadrants (the DDR drives backward to an evader behind)"),
)
ANIMATION = ("animation_6.2_unpredictable.gif", "Animation of Sec. 6.2's unpredictable-evader game")


def expected_files() -> tuple[str, ...]:
    """Every file the job writes into the output folder."""
    names = [n for n, _ in PARTITION_FIGURES]
    for exp in EXPERIMENTS:
        names += [n for n, _ in exp.figures]
    return (*names, ANIMATION[0], "results.md", "results.json")


# --- outcomes and the table ---


@dataclass(frozen=True)
class Outcome:
    """What one game gave: capture (and when) or the distance at the horizon."""

    captured: bool
    capture_time: float
    final_distance: float
    duration: float

    @classmethod
    def of(cls, ep: Episode) -> Outcome:
        return cls(bool(ep.captured), float(ep.capture_time), float(ep.distance[-1]), ep.duration)

    def as_dict(self) -> dict[str, Any]:
        return {
            "captured": self.captured,
            "capture_time": self.capture_time if self.captured else None,
            "final_distance": self.final_distance,
            "duration": self.duration,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Outcome:
        t = d["capture_time"]
        return cls(bool(d["captured"]), math.nan if t is None else float(t), d["final_distance"], d["duration"])


def format_seconds(t: float) -> str:
    """A time to the paper's precision (two decimals)."""
    if not math.isfinite(t):
        raise ValueError(f"format_seconds: time must be finite, got {t!r}")
    return f"{t:.2f} s"


def format_outcome(outcome: Outcome) -> str:
    """Table cell of a game: its capture time, or the distance at the horizon when it ended uncaptured."""
    if outcome.captured:
        return format_seconds(outcome.capture_time)
    return f"not captured by {format_seconds(outcome.duration)}, distance {outcome.final_distance:.2f} m"


def format_start(start: Sequence[float]) -> str:
    return f"({start[0]:g}, {start[1]:g})"


@dataclass
class ExperimentResult:
    """Both games of one experiment and what the figures need."""

    experiment: Experiment
    pursuer_label: str  # e.g. "visual, conventional camera" or "state feedback (fallback)"
    visual: bool  # whether the paper's pursuer really saw only images
    main: Outcome
    feedback: Outcome
    value: float
    episode: Episode
    feedback_episode: Episode
    seed: int = 0
    pursuer: Any = None  # the paper's pursuer, after its game
    sensor: Any = None  # the sensor the images come from (visual experiments): camera, pattern, render()
    record: Any = None  # the visual pursuer's episode record, if any

    def as_dict(self) -> dict[str, Any]:
        exp = self.experiment
        return {
            "key": exp.key,
            "section": exp.section,
            "description": exp.description,
            "start": list(exp.start),
            "paper": exp.paper_time,
            "pursuer": self.pursuer_label,
            "visual": self.visual,
            "ours": self.main.as_dict(),
            "state_feedback": self.feedback.as_dict(),
            "game_value": self.value,
        }


TABLE_HEADER = (
    "| experiment | set-up | start (x, y) | paper | ours, paper's pursuer | ours, state feedback | game value |"
)


def table_row(d: dict[str, Any]) -> str:
    """One Markdown table row from a result dict (``ExperimentResult.as_dict``)."""
    main = format_outcome(Outcome.from_dict(d["ours"]))
    fb = format_outcome(Outcome.from_dict(d["state_feedback"]))
    return (
        f"| {d['section']} | {d['description']} | {format_start(d['start'])} | {d['paper']} | "
        f"{main} ({d['pursuer']}) | {fb} | {format_seconds(d['game_value'])} |"
    )


def results_table(rows: Sequence[dict[str, Any]]) -> str:
    """The Markdown results table: per experiment the paper's capture time, ours and the game value."""
    lines = [TABLE_HEADER, "|" + "---|" * TABLE_HEADER.count(" | ") + "---|"]
    lines += [table_row(d) for d in rows]
    return "\n".join(lines)


def parse_table(markdown: str) -> list[list[str]]:
    """Cells of every body row of the results table in a Markdown text (for checks and tests)."""
    lines = markdown.splitlines()
    try:
        start = lines.index(TABLE_HEADER)
    except ValueError as err:
        raise ValueError("parse_table: no results table in the text") from err
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


# --- the games ---


def _visual_pursuer_class() -> tuple[type | None, str]:
    """policies.visual.VisualPursuer, or None and the reason it could not be imported."""
    try:
        from policies.visual import VisualPursuer
    except ImportError as err:
        return None, f"{type(err).__name__}: {err}"
    return VisualPursuer, ""


def make_evader(kind: str) -> Any:
    if kind == "optimal":
        return OptimalEvader()
    if kind == "suboptimal":
        return StraightLineEvader(np.pi / 2)  # runs straight ahead of the pursuer's initial heading
    if kind == "unpredictable":
        return UnpredictableEvader()
    raise ValueError(f"unknown evader kind {kind!r}")


def default_camera(kind: str) -> Any:
    if kind == "conventional":
        return PinholeCamera.default()
    if kind == "omnidirectional":
        return OmnidirectionalCamera()
    raise ValueError(f"unknown camera {kind!r}")


class _Sensor:
    """The camera and marker pattern of a visual experiment, rendering noise-free images (fallback sensor)."""

    def __init__(self, camera: Any, pattern: MarkerPattern) -> None:
        self.camera = camera
        self.pattern = pattern

    def render(
        self, pursuer_pose: np.ndarray, evader_position: np.ndarray, evader_heading: float, rng: Any = None
    ) -> np.ndarray:
        return render_markers(self.camera, self.pattern, pursuer_pose, evader_position, evader_heading)


def make_pursuer(kind: str, warn: Callable[[str], None]) -> tuple[Any, str, bool, Any]:
    """(pursuer, label, visual?, sensor) for an experiment's pursuer kind; falls back loudly."""
    if kind == "open-loop":
        return OpenLoopPursuer(), "open loop", False, None
    camera_kind = kind.removeprefix("visual-")
    cls, why = _visual_pursuer_class()
    if cls is not None:
        pursuer = cls(camera=camera_kind)
        sensor = getattr(pursuer, "sensor", None)
        if sensor is None:
            sensor = _Sensor(default_camera(camera_kind), MarkerPattern())
        return pursuer, f"visual, {camera_kind} camera", True, sensor
    warn(
        f"WARNING: policies.visual.VisualPursuer is not importable ({why}); the {camera_kind}-camera "
        "experiment falls back to the state-feedback law, and its images are rendered from the played game"
    )
    sensor = _Sensor(default_camera(camera_kind), MarkerPattern())
    return FeedbackPursuer(), f"state feedback, FALLBACK for the {camera_kind} camera", False, sensor


def run_experiment(
    exp: Experiment, params: GameParams, seed: int, warn: Callable[[str], None] = print
) -> ExperimentResult:
    """Play the experiment with the paper's pursuer and with the state-feedback law (same evader, same seed)."""
    pursuer, label, visual, sensor = make_pursuer(exp.pursuer, warn)
    kwargs: dict[str, Any] = {}
    if visual:
        kwargs["sensor"] = sensor
    ep = simulate(
        pursuer, make_evader(exp.evader), exp.start, params=params, seed=seed, max_time=exp.max_time, **kwargs
    )
    fb = simulate(
        FeedbackPursuer(), make_evader(exp.evader), exp.start, params=params, seed=seed, max_time=FEEDBACK_MAX_TIME
    )
    return ExperimentResult(
        experiment=exp,
        pursuer_label=label,
        visual=visual,
        main=Outcome.of(ep),
        feedback=Outcome.of(fb),
        value=float(game_value(*exp.start, params)),
        episode=ep,
        feedback_episode=fb,
        seed=seed,
        pursuer=pursuer,
        sensor=sensor,
        record=ep.extras.get("pursuer"),
    )


# --- the visual pursuer's record, or the same quantities recomputed from the played game ---


def _record_field(record: Any, name: str) -> np.ndarray | None:
    """A per-step array of the visual pursuer's episode record (a mapping), else None."""
    if not isinstance(record, dict) or record.get(name) is None:
        return None
    return np.asarray(record[name], dtype=float)


def estimated_states(result: ExperimentResult) -> dict[str, np.ndarray]:
    """The visual pursuer's estimates per step: ``raw`` (trifocal tensor) and ``state`` (what its law used)."""
    out = {}
    for name in ("raw", "state"):
        est = _record_field(result.record, name)
        if est is not None and est.ndim == 2 and est.shape[1] == 2:
            out[name] = est
    return out


def auxiliary_images(result: ExperimentResult) -> tuple[np.ndarray, np.ndarray]:
    """(I2 at d_e, I1 at d_e + d_i): the auxiliary views of Algorithm 1, noise-free.

    The camera stands straight in front of the evader, facing it (``policies.visual.aux_camera_pose``).
    """
    d_e = float(getattr(result.pursuer, "d_e", AUX_DISTANCES[0]))
    d_i = float(getattr(result.pursuer, "d_i", AUX_DISTANCES[1] - AUX_DISTANCES[0]))
    cam, pattern = result.sensor.camera, result.sensor.pattern
    images = []
    for d in (d_e, d_e + d_i):
        pose = np.array([0.0, d + cam.mount_offset, -np.pi / 2])  # evader at the origin facing +y
        images.append(render_markers(cam, pattern, pose, np.zeros(2), np.pi / 2))
    return images[0], images[1]


def frame_image(result: ExperimentResult, k: int) -> np.ndarray:
    """The pursuer's camera image at step k of the played game, noise-free."""
    ep = result.episode
    cam, pattern = result.sensor.camera, result.sensor.pattern
    return render_markers(cam, pattern, ep.pursuer_pose[k], ep.evader_position[k], float(ep.evader_heading[k]))


def observed_images(result: ExperimentResult) -> Iterator[np.ndarray]:
    """The images of every state of the game (T + 1) as the sensor rendered them, its noise included.

    ``simulate`` renders step k's image from the third of ``default_rng(seed).spawn(3)``, in step order;
    replaying that stream gives the frames the visual pursuer saw (and one more, at capture).
    """
    ep = result.episode
    s_rng = np.random.default_rng(result.seed).spawn(3)[2]
    for k in range(len(ep.time)):
        yield result.sensor.render(ep.pursuer_pose[k], ep.evader_position[k], float(ep.evader_heading[k]), s_rng)


def marker_tracks(result: ExperimentResult) -> np.ndarray:
    """Marker centroids (T+1, K, 2) per step, NaN where not found, tracked in the observed images as the
    pursuer's own detector (``MarkerTracker``) does."""
    tracker = MarkerTracker(MarkerDetector.from_pattern(result.sensor.pattern))
    return np.stack([tracker.update(img) for img in observed_images(result)])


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


def write_animation(result: ExperimentResult, path: Path, n_frames: int, seconds: float) -> int:
    """GIF of the game: the world view (with the partition in the pursuer's frame) beside the camera view.

    The world view is ``render_world``'s picture at twice the size, cropped to its central half (a 6 m
    square around the players, where the whole game of Sec. 6.2 takes place) so that the players are large.
    """
    import cv2
    import imageio.v3 as iio

    from pursuit_env.envs.world_view import MIN_HALF_EXTENT, render_world

    ep = result.episode
    cam = result.sensor.camera
    size = 360
    cam_w = int(round(size * cam.width / cam.height))
    crop = bool(np.max(ep.distance) / 2 + ep.params.b + 0.3 < MIN_HALF_EXTENT / 2)
    steps = np.unique(np.linspace(0, len(ep.time) - 1, n_frames).round().astype(int))
    font = cv2.FONT_HERSHEY_SIMPLEX
    frames = []
    for k in steps:
        last = k == len(ep.time) - 1
        region = partition.REGION_NAMES[int(ep.region[k])]
        world = render_world(
            params=ep.params,
            pursuer_pose=ep.pursuer_pose[k],
            evader_position=ep.evader_position[k],
            evader_heading=float(ep.evader_heading[k]),
            pattern=result.sensor.pattern,
            camera=cam,
            trail_pursuer=ep.pursuer_pose[: k + 1, :2],
            trail_evader=ep.evader_position[: k + 1],
            time=float(ep.time[k]),
            region=region,
            captured=bool(ep.captured and last),
            size=2 * size if crop else size,
        )
        if crop:
            world = np.ascontiguousarray(world[size // 2 : size // 2 + size, size // 2 : size // 2 + size])
            status = "CAPTURED" if ep.captured and last else region
            text = f"t = {ep.time[k]:5.2f} s  r = {ep.distance[k]:4.2f} m  {status}"
            cv2.putText(world, text, (8, size - 10), font, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
            cv2.putText(world, "shaded: R_R (rotate)  yellow: field of view", (8, 18), font, 0.4, (60, 60, 60), 1)
        img = frame_image(result, k)
        small = np.maximum(
            cv2.resize(img, (cam_w, size), interpolation=cv2.INTER_AREA),
            cv2.resize(img, (cam_w, size), interpolation=cv2.INTER_NEAREST),
        )
        small = cv2.dilate(small, np.ones((2, 2), np.uint8))[..., ::-1].copy()  # keep markers visible
        label = f"camera view ({type(cam).__name__}, {cam.width}x{cam.height})"
        cv2.putText(small, label, (8, 20), font, 0.45, (230, 230, 230), 1, cv2.LINE_AA)
        frames.append(np.hstack([world, np.full((size, 4, 3), 60, np.uint8), small]))
    durations = [int(1000 * seconds / len(frames))] * len(frames)
    durations[-1] = 1500  # hold the capture
    iio.imwrite(path, np.stack(frames), duration=durations, loop=0)
    return len(frames)


def figures_for(result: ExperimentResult, out: Path, dpi: int) -> None:
    """All paper figures of one experiment."""
    exp = result.experiment
    ep = result.episode
    names = dict(exp.figures)
    cam = result.sensor.camera if result.sensor is not None else None
    for name, caption in names.items():
        kind = name.split("_", 1)[1].removesuffix(".png")
        target = out / name
        if kind == "world":
            plot_world(result, ep, target, caption, dpi)
        elif kind == "reduced":
            plot_reduced(result, ep, target, caption, dpi)
        elif kind.startswith("aux_image"):
            near, far = auxiliary_images(result)
            plot_camera_image(near if kind.endswith("1m") else far, cam, target, caption, dpi)
        elif kind == "target_start":
            plot_camera_image(frame_image(result, 0), cam, target, f"{caption} (t = 0)", dpi)
        elif kind == "target_end":
            k = len(ep.time) - 1
            plot_camera_image(frame_image(result, k), cam, target, f"{caption} (t = {ep.time[k]:.2f} s)", dpi)
        elif kind == "image_tracks":
            plot_image_tracks(result, marker_tracks(result), target, caption, dpi)
        elif kind == "snapshot_fov":
            plot_snapshot(result, snapshot_step(ep), target, caption, dpi)
        else:  # pragma: no cover - guarded by the EXPERIMENTS table
            raise ValueError(f"no plot for figure {name!r}")


# --- the report ---


def _cell(d: dict[str, Any], which: str) -> str:
    return format_outcome(Outcome.from_dict(d[which]))


def results_notes(rows: Sequence[dict[str, Any]]) -> str:
    """The paragraph under the table explaining the differences, with this run's numbers."""
    by_key = {d["key"]: d for d in rows}
    lines = ["Notes on the differences:", ""]
    d = by_key.get("6.1-optimal")
    if d:
        lines.append(
            f"- **6.1 (Fig. 8).** Against the optimal evader the open-loop plan is as good as feedback: "
            f"{_cell(d, 'ours')} open loop, {_cell(d, 'state_feedback')} feedback, value "
            f"{format_seconds(d['game_value'])}; the paper's 3.71 s."
        )
    d = by_key.get("6.1-open-loop")
    if d:
        grew = d["ours"]["final_distance"] > d["start"][0]
        lines.append(
            f"- **6.1 (Fig. 9).** The suboptimal evader runs straight ahead of the pursuer's initial heading "
            f"instead of playing the dispersal surface; the open-loop pursuer replays the plan made for the "
            f"optimal evader and is {_cell(d, 'ours')}: the distance "
            f"{'grew' if grew else 'changed'} from {d['start'][0]:g} m, as in the paper. The feedback law "
            f"catches the same evader in {_cell(d, 'state_feedback')}."
        )
    d = by_key.get("6.2-optimal")
    if d:
        lines.append(
            f"- **6.2, optimal evader.** The paper's 3.51 s is *below* the game value of (1.07, 1.97), "
            f"{format_seconds(d['game_value'])}: against an optimal evader no pursuer beats the value, so the "
            f"paper's evader was not optimal. Our state-feedback game takes {_cell(d, 'state_feedback')}; the "
            f"visual pursuer {_cell(d, 'ours')}, the excess coming from its image-based estimate (0.5 px "
            "image noise; the law acts on the estimate, not the state)."
        )
    unpredictable = [d for d in rows if d["key"].endswith("unpredictable")]
    if unpredictable:
        ours = ", ".join(f"{_cell(d, 'ours')} (value {format_seconds(d['game_value'])})" for d in unpredictable)
        lines.append(
            "- **6.2 and 6.3, unpredictable evader.** An evader that does not play optimally is caught faster "
            f"than the value: ours {ours}, the paper's 3.46 s and 3.42 s. The exact times depend on the random "
            "evader, i.e. on the seed."
        )
    return "\n".join(lines) + "\n"


def results_markdown(rows: Sequence[dict[str, Any]], seed: int, wall: float, fallback: bool) -> str:
    """results.md: the table, the notes, the figure list."""
    parts = [
        "# Paper Sec. 6, reproduced",
        "",
        f"Produced by `pursuit-env reproduce` (seed {seed}, {wall:.0f} s). Parameters as in the paper: "
        "Vp = 1 m/s, Ve = 0.5 m/s, b = l = 1 m; time step 10 ms; capture times are the exact crossing times "
        "of r = l. The game value is the optimal capture time of the start state (`pursuit_env.game_value`).",
        "",
    ]
    if fallback:
        parts += [
            "> **WARNING: `policies.visual.VisualPursuer` was not importable. The visual experiments (6.2, 6.3) "
            "were played with the state-feedback law on the true state; their images are rendered from the "
            "played game.**",
            "",
        ]
    parts += [results_table(rows), "", results_notes(rows), "## Figures", ""]
    captions = list(PARTITION_FIGURES)
    for exp in EXPERIMENTS:
        captions += list(exp.figures)
    captions.append(ANIMATION)
    parts += [f"- [`{name}`]({name}): {caption}" for name, caption in captions]
    return "\n".join(parts) + "\n"


def copy_gallery(out: Path, dest: Path) -> list[Path]:
    """Copy the GALLERY figures from the output folder to ``dest`` (docs/img for the README)."""
    dest.mkdir(parents=True, exist_ok=True)
    copied = []
    for name in GALLERY:
        src = out / name
        if not src.exists():
            raise ValueError(f"gallery figure {src} is missing: run the job first")
        copied.append(Path(shutil.copy2(src, dest / name)))
    return copied


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pursuit-env reproduce", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results/)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every game (default 0)")
    parser.add_argument("--quick", action="store_true", help="fewer animation frames, lower-resolution figures")
    parser.add_argument("--gallery", type=Path, default=None, help="also copy the gallery figures here")
    args = parser.parse_args(argv)
    params = GameParams()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    dpi = 70 if args.quick else 110
    t0 = time.perf_counter()
    n_steps = 2 + 2 * len(EXPERIMENTS) + 2

    def progress(i: int, text: str) -> None:
        print(f"[{i:2d}/{n_steps}] {time.perf_counter() - t0:6.1f} s  {text}", flush=True)

    def warn(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    progress(1, "Fig. 2: partition of the first quadrant (2a, 2b)")
    plot_partition_q1(params, out / PARTITION_FIGURES[0][0], True, dpi)
    plot_partition_q1(params, out / PARTITION_FIGURES[1][0], False, dpi)
    progress(2, "Fig. 2 in all four quadrants")
    plot_partition_all(params, out / PARTITION_FIGURES[2][0], dpi)
    results: list[ExperimentResult] = []
    step = 2
    for exp in EXPERIMENTS:
        step += 1
        progress(step, f"{exp.section}: {exp.description}: playing (paper's pursuer, then state feedback)")
        res = run_experiment(exp, params, args.seed, warn)
        results.append(res)
        print(
            f"          ours {format_outcome(res.main)} ({res.pursuer_label}); state feedback "
            f"{format_outcome(res.feedback)}; paper {exp.paper_time}; value {format_seconds(res.value)}",
            flush=True,
        )
        step += 1
        progress(step, f"{exp.section}: figures {', '.join(n for n, _ in exp.figures)}")
        figures_for(res, out, dpi)
    step += 1
    anim = next(r for r in results if r.experiment.key == ANIMATED_EXPERIMENT)
    progress(step, f"animation of {anim.experiment.section} ({anim.experiment.description})")
    n = write_animation(anim, out / ANIMATION[0], 30 if args.quick else 130, 12.0)
    print(f"          {n} frames, {(out / ANIMATION[0]).stat().st_size / 1e6:.1f} MB", flush=True)
    step += 1
    rows = [r.as_dict() for r in results]
    fallback = any(r.experiment.pursuer.startswith("visual") and not r.visual for r in results)
    wall = time.perf_counter() - t0
    progress(step, "results.md, results.json")
    (out / "results.md").write_text(results_markdown(rows, args.seed, wall, fallback))
    meta = {"seed": args.seed, "quick": args.quick, "wall_time_s": wall, "fallback": fallback}
    (out / "results.json").write_text(json.dumps({"meta": meta, "experiments": rows}, indent=2) + "\n")
    if args.gallery is not None:
        for p in copy_gallery(out, args.gallery):
            print(f"          gallery: {p}", flush=True)
    print(results_table(rows))
    print(f"wrote {len(expected_files())} files to {out}/ in {time.perf_counter() - t0:.1f} s")
    if fallback:
        warn("WARNING: the visual experiments ran with the state-feedback FALLBACK (see results.md)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
