"""Soak run of the parallel env: random actions for many steps, reporting exceptions, NaNs and memory growth.

Run: pursuit-env benchmark soak [--steps 1000000] [--modes state image] [--seed 0]
     pursuit-env benchmark soak --bench [--steps 20000]   # steps/s of the bare step loop, one core

Actions are drawn uniformly from 1.2x the action boxes, so clipping is exercised too. Memory is the
resident set size from /proc/self/statm (Linux), sampled after a warm-up tenth of the run and at the end.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Sequence
from typing import Any

import numpy as np

from pursuit_env.envs import parallel_env
from pursuit_env.envs.spaces import EVADER, PURSUER
from pursuit_env.experiments.arguments import command_parser, positive_int

_BLOCK = 4096


def rss_mb() -> float:
    """Resident set size of this process in MiB (NaN where /proc is not available)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return math.nan
    import os

    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def _action_blocks(rng: np.random.Generator, vp: float):
    while True:
        pu = rng.uniform(-1.2 * vp, 1.2 * vp, (_BLOCK, 2)).astype(np.float32)
        ev = rng.uniform(-1.2, 1.2, (_BLOCK, 2)).astype(np.float32)
        yield from zip(pu, ev, strict=True)


def soak(pursuer_obs: str, steps: int, seed: int = 0, **env_kwargs: Any) -> dict[str, Any]:
    """Run `steps` random-action steps (resetting at episode ends) and report what went wrong, if anything."""
    env = parallel_env(pursuer_obs=pursuer_obs, **env_kwargs)
    rng = np.random.default_rng(seed)
    actions = _action_blocks(rng, env.params.v_pursuer)
    env.reset(seed=seed)
    episodes = exceptions = non_finite = 0
    first_error = ""
    warm = max(steps // 10, 1)
    rss_warm = math.nan
    t0 = time.perf_counter()
    for k in range(steps):
        if k == warm:
            rss_warm = rss_mb()
        pu, ev = next(actions)
        try:
            obs, rew, term, trunc, infos = env.step({PURSUER: pu, EVADER: ev})
        except Exception:  # noqa: BLE001 - a soak run counts every failure
            exceptions += 1
            first_error = first_error or traceback.format_exc()
            env.reset()
            continue
        if not (math.isfinite(rew[EVADER]) and np.all(np.isfinite(obs[EVADER]))):
            non_finite += 1
        if obs[PURSUER].dtype != np.uint8 and not np.all(np.isfinite(obs[PURSUER])):
            non_finite += 1
        if not np.all(np.isfinite(infos[EVADER]["reduced_state"])):
            non_finite += 1
        if term[EVADER] or trunc[EVADER]:
            episodes += 1
            env.reset()
    seconds = time.perf_counter() - t0
    rss_end = rss_mb()
    return {
        "mode": pursuer_obs,
        "steps": steps,
        "episodes": episodes,
        "exceptions": exceptions,
        "non_finite": non_finite,
        "seconds": seconds,
        "steps_per_s": steps / seconds,
        "rss_after_warmup_mb": rss_warm,
        "rss_end_mb": rss_end,
        "rss_growth_mb": rss_end - rss_warm,
        "first_error": first_error,
    }


def bench(pursuer_obs: str, steps: int, seed: int = 0, **env_kwargs: Any) -> float:
    """Steps per second of the bare `step` loop (actions precomputed, resets counted), one process."""
    env = parallel_env(pursuer_obs=pursuer_obs, **env_kwargs)
    rng = np.random.default_rng(seed)
    acts = [
        {PURSUER: a, EVADER: b}
        for a, b in zip(
            rng.uniform(-1, 1, (1000, 2)).astype(np.float32),
            rng.uniform(-1, 1, (1000, 2)).astype(np.float32),
            strict=True,
        )
    ]
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(acts[k % 1000])
        if not env.agents:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env benchmark soak", __doc__)
    parser.add_argument("--steps", type=positive_int, default=1_000_000, help="steps per mode")
    parser.add_argument(
        "--modes",
        nargs="+",
        default=["state", "image"],
        choices=["state", "image", "bearings"],
        help="pursuer observation kinds to soak",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and the actions")
    parser.add_argument("--bench", action="store_true", help="only time the bare step loop")
    args = parser.parse_args(argv)
    if args.bench:
        for mode in args.modes:
            print(f"{mode:8s} {bench(mode, args.steps, args.seed):10.0f} steps/s")
        return 0
    failed = False
    for mode in args.modes:
        r = soak(mode, args.steps, args.seed)
        print(
            f"{mode:8s} steps {r['steps']}  episodes {r['episodes']}  exceptions {r['exceptions']}  "
            f"non-finite {r['non_finite']}  {r['steps_per_s']:.0f} steps/s  "
            f"RSS {r['rss_after_warmup_mb']:.1f} -> {r['rss_end_mb']:.1f} MiB ({r['rss_growth_mb']:+.1f})"
        )
        if r["first_error"]:
            print(r["first_error"])
        failed |= bool(r["exceptions"] or r["non_finite"] or r["rss_growth_mb"] > 50)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
