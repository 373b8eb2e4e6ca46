"""The league benchmark's games as Ray tasks (`pursuit-env benchmark league --backend ray`).

Each task plays a chunk of consecutive `GameTask`s with `league.play_task`, the same pure function
the local backend runs, and the rows come back in the order of ``tasks``: the same seeds give the same
numbers, so the tables are identical to `run_local`'s. ``address`` joins a running cluster (``"auto"``, or
``"ray://head:10001"`` through Ray Client); without one, a local runtime of ``num_cpus`` CPUs is started
(and stopped at the end). A runtime already initialized by the caller is used as is.

Speed-up from 1 to 2 local workers (prints both times and checks the tables agree):
``pursuit-env benchmark ray-speedup --starts 6 --workers 1 2``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

from pursuit_env.experiments import league
from pursuit_env.experiments.arguments import command_parser, positive_float, positive_int

DISTRIBUTED_HINT = (
    "the Ray backend needs Ray, which pins gymnasium 1.2.2: install it in a venv of its own (README, 'Scaling out on "
    "Ray'): python3 -m venv .venv-ray && .venv-ray/bin/pip install torch==2.13.0 && "
    ".venv-ray/bin/pip install -e '.[distributed]'"
)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError(DISTRIBUTED_HINT) from err
    return ray


def _play_chunk(chunk: Sequence[league.GameTask]) -> list[dict]:
    return [league.play_task(t) for t in chunk]


def chunked(tasks: Sequence[league.GameTask], chunksize: int) -> list[list[league.GameTask]]:
    """Consecutive chunks of ``chunksize`` tasks (the last one shorter), in order."""
    if isinstance(chunksize, bool) or int(chunksize) != chunksize or chunksize < 1:
        raise ValueError(f"chunksize must be a positive integer, got {chunksize!r}")
    n = int(chunksize)
    return [list(tasks[i : i + n]) for i in range(0, len(tasks), n)]


def default_chunksize(n_tasks: int, n_cpus: int) -> int:
    """About 4 chunks per CPU (load balance), at most 16 games per chunk (so that progress moves)."""
    return max(1, min(16, math.ceil(n_tasks / (4 * max(1, n_cpus)))))


def run_ray(
    tasks: Sequence[league.GameTask],
    address: str | None = None,
    progress: bool = True,
    *,
    num_cpus: int | None = None,
    chunksize: int | None = None,
    runtime_env: dict[str, Any] | None = None,
) -> list[dict]:
    """Play the games as Ray tasks (1 CPU each); the rows in the order of ``tasks``, as `league.run_local`.

    ``num_cpus`` sizes a local runtime (ignored with ``address``); ``runtime_env`` is passed to `ray.init`
    (e.g. ``{"working_dir": "."}`` for a cluster whose nodes lack the package).
    """
    if num_cpus is not None and (isinstance(num_cpus, bool) or int(num_cpus) != num_cpus or num_cpus < 1):
        raise ValueError(f"num_cpus must be a positive integer or None, got {num_cpus!r}")
    tasks = list(tasks)
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        init: dict[str, Any] = {"include_dashboard": False, "runtime_env": runtime_env}
        if address is not None:
            ray.init(address=address, **init)
        else:
            ray.init(num_cpus=num_cpus, **init)
        started = True
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        chunks = chunked(tasks, chunksize or default_chunksize(len(tasks), cpus)) if tasks else []
        remote = ray.remote(num_cpus=1)(_play_chunk)
        refs = [remote.remote(c) for c in chunks]
        index = {ref: i for i, ref in enumerate(refs)}
        results: list[list[dict] | None] = [None] * len(refs)
        bar = league._progress(len(tasks), progress)
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                results[index[ref]] = ray.get(ref)
                bar(len(chunks[index[ref]]))
        bar(0, close=True)
        return [row for chunk_rows in results for row in chunk_rows]
    finally:
        if started:
            ray.shutdown()


# --- speed-up measurement ----------------------------------------------------------------------------------


def _cpu_burn(n: int) -> int:
    x = 0
    for i in range(n):
        x += i * i
    return x


def process_speedup(workers: int = 2, n: int = 4_000_000) -> float:
    """What the machine allows right now: the speed-up of ``workers`` plain processes (a warm spawn pool)
    over one, on the same pure-Python work; on a shared machine it bounds the speed-up Ray can show."""
    import multiprocessing as mp

    t0 = time.perf_counter()
    for _ in range(workers):
        _cpu_burn(n)
    serial = time.perf_counter() - t0
    with mp.get_context("spawn").Pool(workers) as pool:
        pool.map(_cpu_burn, [1] * workers)
        t0 = time.perf_counter()
        pool.map(_cpu_burn, [n] * workers, chunksize=1)
        parallel = time.perf_counter() - t0
    return serial / parallel


def main(argv: Sequence[str] | None = None) -> int:
    """Time the league on local Ray runtimes of 1, 2, ... CPUs and check every table equals `run_local`'s."""
    parser = command_parser("pursuit-env benchmark ray-speedup", main.__doc__)
    parser.add_argument("--pursuers", nargs="+", default=["feedback", "pure-pursuit"], help="pursuers (registry names)")
    parser.add_argument(
        "--evaders", nargs="+", default=["optimal", "random", "straight"], help="evaders (registry names)"
    )
    parser.add_argument("--starts", type=positive_int, default=6, help="starts per pursuer")
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts and games")
    parser.add_argument("--dt", type=positive_float, default=0.01, help="time step (s)")
    parser.add_argument("--max-time", type=positive_float, default=20.0, help="a game's time limit (s)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="local runtime sizes (CPUs)")
    args = parser.parse_args(argv)
    from pursuit_env.params import GameParams

    starts = league.league_starts(args.starts, args.seed)
    tasks = league.league_tasks(
        args.pursuers, args.evaders, starts, seed=args.seed, dt=args.dt, max_time=args.max_time, params=GameParams()
    )
    t0 = time.perf_counter()
    reference = league.run_local(tasks, workers=1, progress=False)
    t_local = time.perf_counter() - t0
    print(f"{len(tasks)} games; local backend, 1 process: {t_local:.2f} s")
    table = league.markdown_table(league.summarize(reference, args.pursuers, args.evaders))
    ray = _import_ray()
    base = None
    for w in args.workers:
        t0 = time.perf_counter()
        ray.init(num_cpus=w, include_dashboard=False)
        t1 = time.perf_counter()
        try:
            rows = run_ray(tasks, progress=False)
        finally:
            elapsed = time.perf_counter() - t1
            ray.shutdown()
        same = league.markdown_table(league.summarize(rows, args.pursuers, args.evaders)) == table
        base = base or elapsed
        print(
            f"ray backend, {w} worker(s): {elapsed:.2f} s for the games (+{t1 - t0:.1f} s runtime start-up); "
            f"speed-up {base / elapsed:.2f}x; table identical to local: {same}; "
            f"rows identical: {_same_rows(rows, reference)}"
        )
    print(
        f"load average (1 min) {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; the same work in plain "
        f"processes, 1 -> {max(args.workers)}: {process_speedup(max(args.workers)):.2f}x (the ceiling here, now)"
    )
    return 0


def _same_rows(a: list[dict], b: list[dict]) -> bool:
    """Equal row by row, NaN equal to NaN."""

    def key(row: dict) -> tuple:
        return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in row.values())

    return len(a) == len(b) and all(key(x) == key(y) for x, y in zip(a, b, strict=True))


if __name__ == "__main__":
    sys.exit(main())
