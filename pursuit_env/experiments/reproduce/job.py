"""Reproduce the paper's Sec. 6: the five experiments, Figs. 2 and 8-18, an animation and a results table.

Usage: ``pursuit-env reproduce [--out results] [--seed 0] [--quick] [--gallery docs/img]``.

Every game uses the paper's parameters (Vp = 1, Ve = 0.5, b = l = 1, Sec. 6) and the seed given. Each
experiment is played twice: with the paper's pursuer (open-loop in Sec. 6.1, the image-only
``VisualPursuer`` in Secs. 6.2-6.3) and with the state-feedback law of Theorem 1 on the true state, for
comparison. Output: PNG figures named by the paper's figure numbers, a GIF of one visual game (camera view
beside the world view), ``results.md`` (one table and the figure list) and ``results.json`` (raw numbers).
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from pursuit_env.experiments.arguments import command_parser
from pursuit_env.experiments.reproduce.animation import write_animation
from pursuit_env.experiments.reproduce.camera_figures import plot_camera_image, plot_image_tracks
from pursuit_env.experiments.reproduce.experiments import (
    ANIMATED_EXPERIMENT,
    ANIMATION,
    EXPERIMENTS,
    GALLERY,
    PARTITION_FIGURES,
    expected_files,
)
from pursuit_env.experiments.reproduce.games import ExperimentResult, run_experiment
from pursuit_env.experiments.reproduce.images import auxiliary_images, frame_image, marker_tracks
from pursuit_env.experiments.reproduce.partition_figures import plot_partition_all, plot_partition_q1
from pursuit_env.experiments.reproduce.results import format_outcome, format_seconds, results_table, write_results
from pursuit_env.experiments.reproduce.trajectory_figures import plot_reduced, plot_snapshot, plot_world, snapshot_step
from pursuit_env.params import GameParams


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
    parser = command_parser("pursuit-env reproduce", __doc__)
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
    write_results(out, rows, args.seed, args.quick, wall, fallback)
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
