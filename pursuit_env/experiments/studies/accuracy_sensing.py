"""The accuracy table: the per-frame range error of each visual pipeline under each sensing preset, occlusion on.

For each sensing preset ("paper", "ideal" with the reference 0.5 px image noise, "realistic"), each forced to
``occlusion=True`` (the evader's body hides its own markers, Sec. 5), both cameras and four pipelines:

* ``visual-CAMERA:paper``: Algorithm 1 as printed (Sec. 4: the SVD tensor of Eq. 24 on the raw 1D points, one
  frame per auxiliary view, no filter, no boundary layer);
* ``visual-CAMERA``: ours, the default pursuer: the structured (Eq. 26) trifocal estimator on normalized points,
  averaged auxiliary views, a Kalman filter and a boundary layer;
* ``visual-CAMERA:pattern``: ours, the pose fitted to whichever markers are seen, given the pattern;
* ``visual-CAMERA:robust``: ours, the pattern fit with the drift-aware filter and the frames' latency
  (``ROBUST_PIPELINE``), the pursuer built for the realistic sensing.

Games are played from league starts (in view for the conventional camera) against the chosen evaders, and every
step's RAW estimate (the estimator's output, before the filter) is compared with the true reduced state at the
frame's capture (``latency_frames`` steps back under "realistic"). Reported: the median and 95th percentile of
the relative range error |r_est - r_true| / r_true over the frames with an estimate, and the fraction of steps
with status OK. Seeded: the same arguments give the same table.

Usage: ``pursuit-env study accuracy-sensing [--starts 3] [--evaders optimal] [--max-time 6] [--workers 2]``
"""

from __future__ import annotations

import argparse
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pursuit_env.experiments.arguments import (
    command_parser,
    evader_spec,
    non_negative_int,
    positive_float,
    positive_int,
)
from pursuit_env.sensing import REFERENCE_NOISE, Sensing

OUTPUT = Path("docs") / "accuracy_sensing.md"
"""Where the study writes its table by default (relative to the working directory: run it from the checkout)."""
PRESETS = ("paper", "ideal", "realistic")
"""The presets, in the table's order (those of `pursuit_env.sensing.SENSING_PRESETS`)."""
CAMERAS = ("conventional", "omnidirectional")
SPEC_OF_CAMERA = {"conventional": "visual-conventional", "omnidirectional": "visual-omni"}
"""`policies.registry` names of each camera's visual pursuer."""
PIPELINES: tuple[tuple[str, str], ...] = (
    ("Algorithm 1 as printed", ":paper"),
    ("ours: structured trifocal (default)", ""),
    ("ours: pattern pose fit", ":pattern"),
    ("ours: robust (pattern fit, drift-aware filter, latency)", ":robust"),
)
"""(name, suffix of the pursuer spec): the pipelines compared, the paper's first."""
ESTIMATED = (0, 5)
"""Statuses whose step carries the estimator's accepted RAW estimate: OK, and REJECTED (refused by the Kalman
filter's gate, which comes after the estimator). Algorithm 1's degenerate frames (step 7) are not estimates."""


def preset_name(text: str) -> str:
    """A sensing preset's name (argparse type): a bad one is refused with the presets listed."""
    try:
        Sensing.preset(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from err
    return text


def camera_name(text: str) -> str:
    """A camera of the study (argparse type)."""
    if text not in CAMERAS:
        raise argparse.ArgumentTypeError(f"camera must be one of {CAMERAS}, got {text!r}")
    return text


def world(preset: str) -> Sensing:
    """The preset with self-occlusion on; the ideal world gets the reference 0.5 px noise, as in the league."""
    extra: dict[str, Any] = {"noise": REFERENCE_NOISE} if preset == "ideal" else {}
    return Sensing.preset(preset, occlusion=True, **extra)


def pursuer_spec(camera: str, pipeline: int) -> str:
    """The `policies.registry` spec of a camera's pipeline (index into ``PIPELINES``)."""
    return SPEC_OF_CAMERA[camera] + PIPELINES[pipeline][1]


@dataclass(frozen=True)
class Game:
    """One game of the study: picklable, for the process pool."""

    preset: str
    camera: str
    pipeline: int
    evader: str
    start_index: int
    start: tuple[float, float]
    seed: int
    max_time: float


@dataclass(frozen=True)
class Frames:
    """What one game contributes: its steps, the steps with status OK, and the relative range errors of the
    steps with an estimate (``ESTIMATED``)."""

    game: Game
    steps: int
    ok: int
    rel: np.ndarray
    captured: bool


def relative_range_errors(raw: np.ndarray, true: np.ndarray, status: np.ndarray, latency: int = 0) -> np.ndarray:
    """|r_est - r_true| / r_true of each step with an estimate (status in ``ESTIMATED`` and a finite ``raw``).

    ``raw`` (T, 2) and ``status`` (T,) are the pursuer's record per step, ``true`` (>= T, 2) the true reduced
    state per step; a step's frame was captured ``latency`` steps earlier (the first frame stands in for those
    before it, as `pursuit_env.sensing.FrameStream` delivers them), so it is compared with that step's truth.
    """
    raw, true, status = np.asarray(raw, dtype=float), np.asarray(true, dtype=float), np.asarray(status)
    n = len(status)
    if raw.shape != (n, 2) or true.ndim != 2 or true.shape[1] != 2 or len(true) < n:
        raise ValueError(f"need raw (T, 2), status (T,) and true (>= T, 2); got {raw.shape}, {status.shape}, "
                         f"{true.shape}")
    if isinstance(latency, bool) or not isinstance(latency, int) or latency < 0:
        raise ValueError(f"latency must be a non-negative integer, got {latency!r}")
    at = true[np.maximum(np.arange(n) - latency, 0)]
    use = np.isin(status, ESTIMATED) & np.isfinite(raw).all(axis=1)
    r_true = np.hypot(at[use, 0], at[use, 1])
    return np.abs(np.hypot(raw[use, 0], raw[use, 1]) - r_true) / r_true


def play(game: Game) -> Frames:
    """Play one game and measure its frames (Sec. 4: the estimate of every step against the truth)."""
    from policies.registry import make_evader, make_pursuer
    from policies.visual import join_truth
    from policies.visual.tracking import STATUS_OK
    from pursuit_env.envs.simulate import simulate

    sensing = world(game.preset)
    ep = simulate(
        make_pursuer(pursuer_spec(game.camera, game.pipeline)),
        make_evader(game.evader),
        game.start,
        seed=game.seed,
        sensing=sensing,
        max_time=game.max_time,
    )
    rec = join_truth(ep)
    rel = relative_range_errors(rec["raw"], rec["true"], rec["status"], sensing.latency_frames)
    steps = len(rec["status"])
    return Frames(game, steps, int(np.count_nonzero(rec["status"] == STATUS_OK)), rel, bool(ep.captured))


def games(
    presets: tuple[str, ...],
    cameras: tuple[str, ...],
    evaders: tuple[str, ...],
    starts: dict[str, np.ndarray],
    seed: int,
    max_time: float,
) -> list[Game]:
    """Every (preset, camera, pipeline, evader, start) game, the realistic (slowest) first for the pool; a
    start's seed depends on the start only, so all pipelines see the same world from it."""
    order = sorted(presets, key=lambda p: p != "realistic")
    return [
        Game(p, c, k, e, i, (float(x[0]), float(x[1])), seed + 1000 * i, max_time)
        for p in order
        for c in cameras
        for k in range(len(PIPELINES))
        for e in evaders
        for i, x in enumerate(starts[c])
    ]


@dataclass(frozen=True)
class Row:
    """One line of the table: a preset, a camera and a pipeline, over all its games."""

    preset: str
    camera: str
    pipeline: int
    games: int
    captured: int
    steps: int
    ok: int
    estimates: int
    median: float
    p95: float

    @property
    def ok_fraction(self) -> float:
        return self.ok / self.steps if self.steps else math.nan


def summarize(results: list[Frames]) -> list[Row]:
    """The table's rows, in (preset, camera, pipeline) order of first appearance in ``PRESETS`` / ``CAMERAS``."""
    keys = sorted(
        {(f.game.preset, f.game.camera, f.game.pipeline) for f in results},
        key=lambda k: (PRESETS.index(k[0]), CAMERAS.index(k[1]), k[2]),
    )
    rows = []
    for key in keys:
        mine = [f for f in results if (f.game.preset, f.game.camera, f.game.pipeline) == key]
        rel = np.concatenate([f.rel for f in mine]) if mine else np.empty(0)
        med, p95 = (float(np.median(rel)), float(np.percentile(rel, 95))) if rel.size else (math.nan, math.nan)
        rows.append(
            Row(
                *key,
                games=len(mine),
                captured=sum(f.captured for f in mine),
                steps=sum(f.steps for f in mine),
                ok=sum(f.ok for f in mine),
                estimates=int(rel.size),
                median=med,
                p95=p95,
            )
        )
    return rows


def _pct(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{100 * x:.3g}"


def tables(rows: list[Row]) -> list[str]:
    """Markdown: the summary (median / p95 % and OK % per preset) and the detail, one line per row."""
    presets = [p for p in PRESETS if any(r.preset == p for r in rows)]
    lines = [
        "| camera | pipeline | " + " | ".join(f"{p}: median % | {p}: p95 % | {p}: OK %" for p in presets) + " |",
        "|---|---|" + "---:|" * (3 * len(presets)),
    ]
    by_key = {(r.preset, r.camera, r.pipeline): r for r in rows}
    for camera in CAMERAS:
        for k, (name, _) in enumerate(PIPELINES):
            mine = [by_key.get((p, camera, k)) for p in presets]
            if not any(mine):
                continue
            cells = []
            for r in mine:
                cells += ["-"] * 3 if r is None else [_pct(r.median), _pct(r.p95), _pct(r.ok_fraction)]
            lines.append(f"| {camera} | {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| preset | camera | pipeline (`pursuer spec`) | games | captured | steps | status OK | estimates "
        "| median % | p95 % |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.preset} | {r.camera} | {PIPELINES[r.pipeline][0]} (`{pursuer_spec(r.camera, r.pipeline)}`) | "
            f"{r.games} | {r.captured} | {r.steps} | {r.ok} ({_pct(r.ok_fraction)} %) | {r.estimates} | "
            f"{_pct(r.median)} | {_pct(r.p95)} |"
        )
    return lines


def machine() -> str:
    """The machine a run took its wall time on: its cores and how busy it was (1-min load average, Unix)."""
    load = f", 1-min load average {os.getloadavg()[0]:.1f} at the end" if hasattr(os, "getloadavg") else ""
    return f"{os.cpu_count()} CPU cores{load}"


def document(rows: list[Row], command: str, wall_s: float, workers: int, n_games: int, where: str = "") -> str:
    """The Markdown page: how it was made, what each column is, which pipeline is which, the tables."""
    lines = [
        "# The accuracy table: range error of each pipeline under each sensing preset, occlusion on",
        "",
        f"Generated by `{command}` ({n_games} games, {wall_s:.0f} s wall time with {workers} worker "
        f"process{'' if workers == 1 else 'es'}"
        f"{f' on {where}' if where else ''}). Seeded: the same command gives the same table.",
        "",
        "**Worlds.** The three sensing presets of `pursuit_env.sensing.Sensing.preset`, each with `occlusion=True` "
        "forced on (the evader's body hides its own markers, Sec. 5): \"paper\" (exact point projections, one "
        "frame per auxiliary view), \"ideal\" with the project's reference image noise `REFERENCE_NOISE` (0.5 px "
        "on every marker centre, as the league plays it; 400 frames per auxiliary view), and \"realistic\" "
        "(scene with distractors, distortion, motion blur, 0.5 px, a latency of one frame, 3 % dropped frames, "
        "odometry drift; 30 frames per auxiliary view). Games from `league_starts` (in the conventional camera's "
        "view: 90 % of its half-FOV; all around for the omnidirectional one), `dt` = 0.01 s.",
        "",
        "**Pipelines.**",
        "",
        "* *Algorithm 1 as printed* (`visual-CAMERA:paper`, the paper's Sec. 4): the linear SVD tensor of Eq. 24 on "
        "the raw 1D points, one image per auxiliary view, no filter, no boundary layer; a frame whose transfer "
        "error exceeds the threshold is degenerate (Algorithm 1, step 7) and gives no estimate.",
        "* *ours: structured trifocal (default)* (`visual-CAMERA`): the project's default pursuer, the Eq. "
        "26-structured (constrained-linear) trifocal estimator on normalized points, averaged auxiliary views, "
        "markers whose discs overlap dropped, a Kalman filter and a boundary layer. The table measures its RAW "
        "estimate, before the filter (the filter's prediction only sets the range of the overlap test).",
        "* *ours: pattern pose fit* (`visual-CAMERA:pattern`): the pose fitted to whichever markers are seen, "
        "given the pattern, in place of the trifocal tensor (no auxiliary views needed), with candidates per colour "
        "and a consensus over identities on images (distractor rejection, docs/realistic.md); filter as the "
        "default.",
        "* *ours: robust* (`visual-CAMERA:robust`, `ROBUST_PIPELINE`): the same fit, its tracking prior carried by "
        "the slip-corrected odometry, the filter with the odometry's drift and the fit's own covariance, each frame "
        "fused at its capture time (docs/filter.md).",
        "",
        "**Columns.** *median %* and *p95 %*: median and 95th percentile of the relative range error "
        "|r_est - r_true| / r_true (in % of the true range) of the per-frame RAW estimate (`raw` in the episode "
        "record, joined with the truth by `join_truth`), over every step with an estimate: status OK, or "
        "REJECTED (an estimate the Kalman filter's gate refused, after the estimator). The truth is the reduced "
        "state when the frame was captured (one step back under \"realistic\", its latency). *OK %*: the "
        "fraction of all steps (every frame of the games, dropped ones included) with status OK, i.e. an "
        "estimate accepted and used. *estimates*: steps the error percentiles are taken over; *captured*: games "
        "won before the time limit (a capture ends the game, so fewer frames). '-': no estimate at all.",
        "",
        *tables(rows),
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from pursuit_env.experiments.league import league_starts, start_cone

    ap = command_parser("pursuit-env study accuracy-sensing", __doc__)
    ap.add_argument("--presets", nargs="+", type=preset_name, default=list(PRESETS), help="sensing presets")
    ap.add_argument("--cameras", nargs="+", type=camera_name, default=list(CAMERAS), help="cameras")
    ap.add_argument("--evaders", nargs="+", type=evader_spec, default=["optimal"], help="evaders (registry names)")
    ap.add_argument("--starts", type=positive_int, default=3, help="league starts per camera")
    ap.add_argument("--seed", type=non_negative_int, default=0, help="seed of the starts and of every game")
    ap.add_argument("--max-time", type=positive_float, default=6.0, help="a game's time limit (s)")
    ap.add_argument("--workers", type=positive_int, default=2, help="processes (1: in this process)")
    ap.add_argument("--out", type=Path, default=OUTPUT, help="the Markdown file written")
    ap.add_argument("--no-write", action="store_true", help="print only, do not write --out")
    args = ap.parse_args(argv)
    if not args.no_write and args.out.is_dir():
        ap.error(f"--out {str(args.out)!r} is a folder, not a file")
    presets = tuple(dict.fromkeys(args.presets))
    cameras = tuple(dict.fromkeys(args.cameras))
    evaders = tuple(dict.fromkeys(args.evaders))
    t0 = time.perf_counter()
    starts = {c: league_starts(args.starts, args.seed, half_angle=start_cone(SPEC_OF_CAMERA[c])) for c in cameras}
    todo = games(presets, cameras, evaders, starts, args.seed, args.max_time)
    if args.workers == 1:
        results = [play(g) for g in todo]
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(pool.map(play, todo, chunksize=1))
    wall = time.perf_counter() - t0
    command = (
        f"pursuit-env study accuracy-sensing --presets {' '.join(presets)} --cameras {' '.join(cameras)} "
        f"--evaders {' '.join(evaders)} --starts {args.starts} --seed {args.seed} --max-time {args.max_time:g} "
        f"--workers {args.workers}"
    )
    text = document(summarize(results), command, wall, args.workers, len(todo), machine())
    print(text)
    if not args.no_write:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
