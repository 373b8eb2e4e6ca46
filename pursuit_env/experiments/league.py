"""The pursuer-evader league: every pursuer against every evader over a seeded set of starts.

Pure pieces (``league_tasks``, ``play_task``, ``summarize``) so that any backend can run the games: the local
process pool here, or Ray (``--backend ray``). Same seeds, same numbers, whatever the backend.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from policies.registry import SCRIPTED_EVADERS, SENSING_ADVERSARIES
from pursuit_env.experiments.arguments import (
    add_overwrite,
    command_parser,
    dumps_strict,
    evader_spec,
    positive_float,
    positive_int,
    prepare_output,
    pursuer_spec,
)
from pursuit_env.params import GameParams
from pursuit_env.sensing import REFERENCE_NOISE, SENSING_PRESETS, Sensing

DEFAULT_PURSUERS = ("feedback", "visual-conventional", "visual-omni", "open-loop", "pure-pursuit")
DEFAULT_EVADERS = SCRIPTED_EVADERS


@dataclass(frozen=True)
class GameTask:
    """One game of the league: picklable, so that a process pool or a Ray task can play it."""

    pursuer: str
    evader: str
    start_index: int
    start: tuple[float, float]
    seed: int
    dt: float
    max_time: float
    params: GameParams
    trust_model: bool = False
    """Let ``model:PATH`` load SB3's own zip (runs code from the file; `policies.registry.make_pursuer`)."""
    sensing: str = "ideal"
    """The world's sensing preset (`pursuit_env.sensing`); the ideal world adds the reference 0.5 px noise."""


def league_starts(n: int, seed: int, r_min: float = 1.05, r_max: float = 5.0, half_angle: float = np.pi) -> np.ndarray:
    """``n`` seeded starts, uniform in area over the annulus r_min <= r <= r_max, at bearings |phi| <=
    ``half_angle`` (all angles by default), in units of l."""
    if n < 1:
        raise ValueError(f"the league needs at least one start, got {n}")
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(r_min**2, r_max**2, n))
    phi = rng.uniform(-half_angle, half_angle, n)
    return np.stack([r * np.sin(phi), r * np.cos(phi)], axis=-1)


def start_cone(pursuer: str) -> float:
    """Half-angle of the bearings a pursuer can start from: a forward camera's pursuer starts with the
    evader in view (Theorem 2's premise: "if the evader is initially visible"), 90 % of its half-FOV;
    every other pursuer from all around (pi)."""
    from policies.registry import make_pursuer
    from pursuit_env.cameras import PinholeCamera

    camera = getattr(make_pursuer(pursuer), "camera", None) if pursuer.startswith("visual") else None
    return 0.9 * camera.half_fov if isinstance(camera, PinholeCamera) else float(np.pi)


def resolve_evader_spec(spec: str, start_index: int, seed: int) -> str:
    """``straight`` without a heading gets a seeded random world heading per start."""
    if spec == "straight":
        heading = np.random.default_rng([seed, start_index, 7]).uniform(-np.pi, np.pi)
        return f"straight:{heading:.6f}"
    return spec


def league_tasks(
    pursuers: Sequence[str],
    evaders: Sequence[str],
    starts: np.ndarray,
    *,
    seed: int,
    dt: float,
    max_time: float,
    params: GameParams,
    trust_model: bool = False,
    sensing: str | Sequence[str] = "ideal",
) -> list[GameTask]:
    """All (sensing, pursuer, evader, start) games; the seed depends on the start only, so every pair sees the
    same randomness from the same start in every world. ``starts`` is an array, or a function of the pursuer's
    spec returning one (so that camera pursuers get starts in view). ``sensing``: one preset or several (the
    league's sensing axis); ``trust_model``: see `GameTask`."""
    presets = [sensing] if isinstance(sensing, str) else list(sensing)
    if not presets:
        raise ValueError("the league needs at least one sensing preset")
    for preset in presets:
        Sensing.of(preset)  # a bad preset name fails here, before any game is played
    tasks = []
    for preset in presets:
        for p in pursuers:
            ps = starts(p) if callable(starts) else starts
            for e in evaders:
                for i, s in enumerate(ps):
                    start = (float(s[0]), float(s[1]))
                    tasks.append(
                        GameTask(p, e, i, start, seed + 1000 * i, dt, max_time, params, trust_model, preset)
                    )
    return tasks


def play_task(task: GameTask) -> dict:
    """Play one league game and return its row (plain types only)."""
    from policies.registry import make_evader, make_pursuer
    from pursuit_env.envs.simulate import simulate
    from pursuit_env.game.value import game_value

    pursuer = make_pursuer(task.pursuer, trust_model=task.trust_model)
    evader = make_evader(resolve_evader_spec(task.evader, task.start_index, task.seed), trust_model=task.trust_model)
    ep = simulate(
        pursuer,
        evader,
        task.start,
        params=task.params,
        dt=task.dt,
        max_time=task.max_time,
        seed=task.seed,
        sensing=task.sensing,
        # the ideal world's visual pursuers are benchmarked under the reference 0.5 px; the other presets
        # carry their own noise model
        noise=REFERENCE_NOISE if task.sensing == "ideal" else None,
    )
    value = float(game_value(*task.start, task.params))
    return {
        "sensing": task.sensing,
        "pursuer": task.pursuer,
        "evader": task.evader,
        "start_index": task.start_index,
        "x0": task.start[0],
        "y0": task.start[1],
        "captured": bool(ep.captured),
        "capture_time": float(ep.capture_time) if ep.captured else math.nan,
        "value": value,
        "regret": float(ep.capture_time - value) if ep.captured else math.nan,
        "final_distance": float(ep.distance[-1]),
    }


def run_local(tasks: Sequence[GameTask], workers: int | None = None, progress: bool = True) -> list[dict]:
    """Play the games on a local process pool (``workers`` processes; 1 = in this process)."""
    workers = workers or os.cpu_count() or 1
    bar = _progress(len(tasks), progress)
    rows: list[dict] = []
    if workers == 1:
        for t in tasks:
            rows.append(play_task(t))
            bar(1)
    else:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(workers) as pool:
            for row in pool.imap(play_task, tasks, chunksize=1):
                rows.append(row)
                bar(1)
    bar(0, close=True)
    return rows


def _progress(total: int, enabled: bool) -> Callable[..., None]:
    if not enabled:
        return lambda n, close=False: None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dev dependency
        return lambda n, close=False: None
    bar = tqdm(total=total, desc="league games", unit="game")

    def update(n: int, close: bool = False) -> None:
        if n:
            bar.update(n)
        if close:
            bar.close()

    return update


@dataclass(frozen=True)
class PairSummary:
    pursuer: str
    evader: str
    games: int
    capture_rate: float
    mean_time: float
    p95_time: float
    max_time: float
    mean_regret: float
    max_regret: float
    sensing: str = "ideal"


def summarize(
    rows: Iterable[dict], pursuers: Sequence[str], evaders: Sequence[str], sensings: Sequence[str] | None = None
) -> list[PairSummary]:
    """Per (sensing preset, pursuer, evader): capture rate, mean/95th-percentile/max capture time and mean/max
    regret against the game value (over captured games; an escape counts in the capture rate). ``sensings``:
    the presets in order (default: those of the rows, in their order)."""
    rows = list(rows)
    if sensings is None:
        sensings = list(dict.fromkeys(r.get("sensing", "ideal") for r in rows))
    out = []
    for preset, p, e in ((s, p, e) for s in sensings for p in pursuers for e in evaders):
        sel = [r for r in rows if r["pursuer"] == p and r["evader"] == e and r.get("sensing", "ideal") == preset]
        if not sel:
            continue
        t = np.array([r["capture_time"] for r in sel if r["captured"]])
        reg = np.array([r["regret"] for r in sel if r["captured"]])
        nan = math.nan
        out.append(
            PairSummary(
                p,
                e,
                len(sel),
                len(t) / len(sel),
                float(t.mean()) if len(t) else nan,
                float(np.percentile(t, 95)) if len(t) else nan,
                float(t.max()) if len(t) else nan,
                float(reg.mean()) if len(reg) else nan,
                float(reg.max()) if len(reg) else nan,
                preset,
            )
        )
    return out


def markdown_table(summary: Sequence[PairSummary]) -> str:
    """The league's table; with more than one sensing preset a first column names each row's."""
    axis = len({s.sensing for s in summary}) > 1
    lines = [
        ("| sensing " if axis else "")
        + "| pursuer | evader | games | captured | mean t (s) | p95 t (s) | max t (s) "
        "| mean regret (s) | max regret (s) |",
        ("|---" if axis else "") + "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]

    def num(value: float, spec: str) -> str:  # no capture: no time, no regret
        return format(value, spec) if math.isfinite(value) else "-"

    for s in summary:
        lines.append(
            (f"| {s.sensing} " if axis else "")
            + f"| {s.pursuer} | {s.evader} | {s.games} | {100 * s.capture_rate:.0f} % | {num(s.mean_time, '.2f')} | "
            f"{num(s.p95_time, '.2f')} | {num(s.max_time, '.2f')} | {num(s.mean_regret, '+.3f')} | "
            f"{num(s.max_regret, '+.3f')} |"
        )
    return "\n".join(lines)


REFERENCE_PURSUER = "feedback"
"""The state law (Theorem 1 on the true state): the in-world bound a visual pursuer is compared with."""


def excess_over_reference(
    rows: Iterable[dict], pursuers: Sequence[str], evaders: Sequence[str], reference: str = REFERENCE_PURSUER
) -> list[dict]:
    """Per (sensing, pursuer, evader) other than the reference: the capture time minus the reference pursuer's on
    the same start (the same coordinates: a forward camera's pursuer gets starts in its view, so compare it with
    ``--start-cone-of`` that pursuer), evader and world, as a fraction of the game value, over the starts both
    captured (mean and max), and how many starts the reference captured that the pursuer did not. In a world
    whose wheels slip the game value is out of every pursuer's reach; this is what the camera costs on top."""
    rows = list(rows)

    def key(r: dict) -> tuple:
        return r.get("sensing", "ideal"), r["evader"], r["x0"], r["y0"]

    ref = {key(r): r for r in rows if r["pursuer"] == reference}
    out = []
    sensings = list(dict.fromkeys(r.get("sensing", "ideal") for r in rows))
    for preset, p, e in ((s, p, e) for s in sensings for p in pursuers for e in evaders):
        if p == reference:
            continue
        pairs = [
            (r, ref[key(r)])
            for r in rows
            if r["pursuer"] == p and r["evader"] == e and r.get("sensing", "ideal") == preset and key(r) in ref
        ]
        if not pairs:
            continue
        both = np.array(
            [(a["capture_time"] - b["capture_time"]) / b["value"] for a, b in pairs if a["captured"] and b["captured"]]
        )
        missed = sum(1 for a, b in pairs if b["captured"] and not a["captured"])
        out.append(
            {
                "sensing": preset,
                "pursuer": p,
                "evader": e,
                "games": len(pairs),
                "both_captured": len(both),
                "missed": missed,
                "mean_excess": float(both.mean()) if len(both) else math.nan,
                "max_excess": float(both.max()) if len(both) else math.nan,
            }
        )
    return out


def excess_table(excess: Sequence[dict], reference: str = REFERENCE_PURSUER) -> str:
    """Markdown of `excess_over_reference`."""
    lines = [
        f"| sensing | pursuer | evader | games | captured by both | missed where {reference} captured "
        f"| mean excess over {reference} (% of value) | max excess (% of value) |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for x in excess:
        mean = f"{100 * x['mean_excess']:+.2f}" if math.isfinite(x["mean_excess"]) else "-"
        worst = f"{100 * x['max_excess']:+.2f}" if math.isfinite(x["max_excess"]) else "-"
        lines.append(
            f"| {x['sensing']} | {x['pursuer']} | {x['evader']} | {x['games']} | {x['both_captured']} | "
            f"{x['missed']} | {mean} | {worst} |"
        )
    return "\n".join(lines)


OUTPUT_FILES = {"markdown": "league.md", "csv": "league.csv", "games_csv": "league_games.csv", "json": "league.json"}
"""The files the league writes into its output folder."""


def pursuer_spec_or_exit(parser: argparse.ArgumentParser, spec: str, option: str) -> None:
    try:
        pursuer_spec(spec)
    except argparse.ArgumentTypeError as err:
        parser.error(f"argument {option}: {err}")


def evader_spec_or_exit(parser: argparse.ArgumentParser, spec: str, option: str) -> None:
    try:
        evader_spec(spec)
    except argparse.ArgumentTypeError as err:
        parser.error(f"argument {option}: {err}")


def write_outputs(out_dir: Path, rows: list[dict], summary: list[PairSummary], meta: dict) -> dict[str, Path]:
    """Markdown, CSV (per pair and per game) and JSON outputs (strict JSON: a NaN or inf is null)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {key: out_dir / name for key, name in OUTPUT_FILES.items()}
    text = f"# League\n\n{meta_line(meta)}\n\n{markdown_table(summary)}\n"
    pursuers = list(dict.fromkeys(s.pursuer for s in summary))
    evaders = list(dict.fromkeys(s.evader for s in summary))
    excess = excess_over_reference(rows, pursuers, evaders) if REFERENCE_PURSUER in pursuers else []
    if excess:
        text += (
            f"\nAgainst the state law in the same world (`{REFERENCE_PURSUER}`: Theorem 1 on the true state, same "
            "start, evader and seed): the capture time's excess over its capture time, as a % of the game value, "
            f"over the starts both captured.\n\n{excess_table(excess)}\n"
        )
    paths["markdown"].write_text(text)
    with paths["csv"].open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(asdict(summary[0])))
        w.writeheader()
        w.writerows(asdict(s) for s in summary)
    with paths["games_csv"].open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    paths["json"].write_text(
        dumps_strict({"meta": meta, "summary": [asdict(s) for s in summary], "games": rows}, indent=1)
    )
    return paths


def _world(sensing: str) -> str:
    return "the ideal world with the reference 0.5 px image noise" if sensing == "ideal" else f"the {sensing} world"


def meta_line(meta: dict) -> str:
    sensing = meta.get("sensing", "ideal")
    presets = [sensing] if isinstance(sensing, str) else list(sensing)
    world = _world(presets[0]) if len(presets) == 1 else "; ".join(_world(p) for p in presets) + ", one block each"
    return (
        f"Sensing: {world} (docs/sensing.md). "
        f"{meta['starts']} starts per pair (seed {meta['seed']}, r in [{meta['r_min']}, {meta['r_max']}] l, "
        + (
            f"every pursuer starts where {meta['start_cone_of']} does, "
            if meta.get("start_cone_of")
            else "all angles; "
        )
        + "the forward conventional camera's pursuer starts within 90 % of its half-FOV, Theorem 2's premise), "
        f"dt = {meta['dt']} s, max_time = {meta['max_time']} s, params {meta['params']}; regret = capture time "
        f"- game value, over captured games."
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``pursuit-env benchmark league``: play the league and write Markdown, CSV and JSON."""
    parser = command_parser("pursuit-env benchmark league", __doc__)
    parser.add_argument(
        "--pursuers", nargs="+", type=pursuer_spec, default=list(DEFAULT_PURSUERS), help="pursuers (registry names)"
    )
    parser.add_argument(
        "--evaders",
        nargs="+",
        type=evader_spec,
        default=list(DEFAULT_EVADERS),
        help="evaders (registry names; the sensing adversaries: " + ", ".join(SENSING_ADVERSARIES) + ")",
    )
    parser.add_argument(
        "--sensing-adversaries",
        action="store_true",
        help="add the scripted sensing adversaries (" + ", ".join(SENSING_ADVERSARIES) + ") to the evaders",
    )
    parser.add_argument("--pursuer-model", action="append", default=[], help="add a learned pursuer (model PATH)")
    parser.add_argument("--evader-model", action="append", default=[], help="add a trained evader (model PATH)")
    parser.add_argument(
        "--trust-model",
        action="store_true",
        help="let the models load from SB3's own .zip where there is no safe export; runs code from the file",
    )
    parser.add_argument(
        "--sensing",
        nargs="+",
        choices=SENSING_PRESETS,
        default=["ideal"],
        help="the world's sensing presets, the league's sensing axis (ideal: with the reference 0.5 px noise; "
        "docs/sensing.md)",
    )
    parser.add_argument("--starts", type=positive_int, default=40, help="starts per pursuer (seeded)")
    parser.add_argument(
        "--start-cone-of",
        type=pursuer_spec,
        default=None,
        help="give every pursuer the starts of this one (e.g. a forward camera's, in its view), so that all play "
        "the same starts and the table against the state law compares them all",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts and of every game")
    parser.add_argument("--dt", type=positive_float, default=0.01, help="time step (s)")
    parser.add_argument("--max-time", type=positive_float, default=30.0, help="a game's time limit (s)")
    parser.add_argument("--workers", type=positive_int, default=None, help="processes (default: all cores)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local", help="where the games run")
    parser.add_argument("--ray-address", default=None, help="Ray cluster address (default: a local runtime)")
    parser.add_argument("--out", type=Path, default=Path("results/league"), help="output folder")
    add_overwrite(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    for path in args.pursuer_model:
        pursuer_spec_or_exit(parser, f"model:{path}", "--pursuer-model")
    for path in args.evader_model:
        evader_spec_or_exit(parser, f"model:{path}", "--evader-model")
    prepare_output(parser, args.out, args.overwrite, list(OUTPUT_FILES.values()))
    params = GameParams()
    pursuers = list(args.pursuers) + [f"model:{p}" for p in args.pursuer_model]
    evaders = list(args.evaders) + [f"model:{p}" for p in args.evader_model]
    if args.sensing_adversaries:
        evaders += [e for e in SENSING_ADVERSARIES if e not in evaders]
    sensings = list(dict.fromkeys(args.sensing))
    cones = {p: start_cone(args.start_cone_of or p) for p in pursuers}

    def starts(pursuer: str):
        return league_starts(args.starts, args.seed, half_angle=cones[pursuer])

    tasks = league_tasks(
        pursuers,
        evaders,
        starts,
        seed=args.seed,
        dt=args.dt,
        max_time=args.max_time,
        params=params,
        trust_model=args.trust_model,
        sensing=sensings,
    )
    t0 = time.perf_counter()
    if args.backend == "ray":
        from pursuit_env.experiments import league_ray

        rows = league_ray.run_ray(tasks, address=args.ray_address, progress=not args.no_progress)
    else:
        rows = run_local(tasks, workers=args.workers, progress=not args.no_progress)
    elapsed = time.perf_counter() - t0
    summary = summarize(rows, pursuers, evaders, sensings)
    meta = {
        "starts": args.starts,
        "seed": args.seed,
        "r_min": 1.05,
        "r_max": 5.0,
        "dt": args.dt,
        "max_time": args.max_time,
        "params": asdict(params),
        "backend": args.backend,
        "wall_s": elapsed,
        "games": len(tasks),
        "sensing": sensings[0] if len(sensings) == 1 else sensings,
        "start_cone_of": args.start_cone_of,
    }
    paths = write_outputs(args.out, rows, summary, meta)
    print(markdown_table(summary))
    print(f"{len(tasks)} games in {elapsed:.1f} s ({args.backend}); wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
