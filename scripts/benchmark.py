"""Benchmarks: ``league`` (every pursuer vs every evader) and ``speed`` (throughput against peers).

Usage: ``pursuit-env benchmark league [--starts 40] [--out results/league]`` and
``pursuit-env benchmark speed [--out results/speed]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from pursuit_env.params import GameParams
from scripts import league


def league_main(argv: Sequence[str] | None) -> int:
    parser = argparse.ArgumentParser(prog="pursuit-env benchmark league", description=league.__doc__)
    parser.add_argument("--pursuers", nargs="+", default=list(league.DEFAULT_PURSUERS))
    parser.add_argument("--evaders", nargs="+", default=list(league.DEFAULT_EVADERS))
    parser.add_argument("--pursuer-model", action="append", default=[], help="add a learned pursuer (SB3 .zip)")
    parser.add_argument("--evader-model", action="append", default=[], help="add a trained evader (SB3 .zip)")
    parser.add_argument("--starts", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--max-time", type=float, default=30.0)
    parser.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local")
    parser.add_argument("--ray-address", default=None, help="Ray cluster address (default: a local runtime)")
    parser.add_argument("--out", type=Path, default=Path("results/league"))
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    params = GameParams()
    pursuers = list(args.pursuers) + [f"model:{p}" for p in args.pursuer_model]
    evaders = list(args.evaders) + [f"model:{p}" for p in args.evader_model]
    cones = {p: league.start_cone(p) for p in pursuers}

    def starts(pursuer: str):
        return league.league_starts(args.starts, args.seed, half_angle=cones[pursuer])

    tasks = league.league_tasks(
        pursuers, evaders, starts, seed=args.seed, dt=args.dt, max_time=args.max_time, params=params
    )
    t0 = time.perf_counter()
    if args.backend == "ray":
        from scripts import league_ray

        rows = league_ray.run_ray(tasks, address=args.ray_address, progress=not args.no_progress)
    else:
        rows = league.run_local(tasks, workers=args.workers, progress=not args.no_progress)
    elapsed = time.perf_counter() - t0
    summary = league.summarize(rows, pursuers, evaders)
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
    }
    paths = league.write_outputs(args.out, rows, summary, meta)
    print(league.markdown_table(summary))
    print(f"{len(tasks)} games in {elapsed:.1f} s ({args.backend}); wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("league", "speed"):
        print("usage: pursuit-env benchmark {league,speed} [options]   (see --help of each)", file=sys.stderr)
        return 2
    if argv[0] == "league":
        return league_main(argv[1:])
    from scripts import speed

    return speed.main(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
