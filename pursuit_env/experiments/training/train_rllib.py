"""Train the evader (or both sides) of the game with Ray RLlib PPO (`pursuit-env train-rllib`).

The pursuer and the evader are separate RLlib modules (`pursuit_env.rllib`): ``--pursuer feedback`` fixes the
pursuer to the Theorem 1 law, ``--pursuer learned`` makes it a PPO network, trained with ``--train both``
(or frozen, e.g. restored, with ``--train evader``). Sampling runs on ``--num-env-runners`` Ray actors (1 CPU
each; default: one per CPU of the cluster), learning in this process. Without ``--address`` a local Ray
runtime of ``--num-cpus`` CPUs is started. Checkpoints: ``<checkpoint-dir>/checkpoint`` at the end (and
``checkpoint_NNNN`` every ``--checkpoint-every`` iterations); ``--restore`` continues from one.

Examples: ``pursuit-env train-rllib --iterations 20 --checkpoint-dir runs/rllib-evader``;
``pursuit-env train-rllib --pursuer learned --train both --address auto``;
sampling speed-up of 1 vs 2 env runners: ``pursuit-env train-rllib --measure-sampling 1 2``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from pursuit_env.experiments.arguments import command_parser, positive_float, positive_int

DISTRIBUTED_HINT = (
    "train-rllib needs Ray, which pins gymnasium 1.2.2: install it in a venv of its own (README, 'Scaling out on "
    "Ray'): python3 -m venv .venv-ray && .venv-ray/bin/pip install torch==2.13.0 && "
    ".venv-ray/bin/pip install -e '.[distributed]'"
)


@dataclass(frozen=True)
class IterationLog:
    """One `Algorithm.train()` iteration, in plain numbers."""

    iteration: int
    env_steps: int
    episodes: int
    evader_return: float
    pursuer_return: float
    episode_length: float
    seconds: float


def iteration_log(result: dict[str, Any], seconds: float) -> IterationLog:
    from pursuit_env import rllib

    runners = result.get("env_runners", {})
    returns = rllib.episode_returns(result)
    return IterationLog(
        iteration=int(result.get("training_iteration", 0)),
        env_steps=int(result.get("num_env_steps_sampled_lifetime", runners.get("num_env_steps_sampled_lifetime", 0))),
        episodes=int(runners.get("num_episodes_lifetime", 0)),
        evader_return=returns[rllib.EVADER_MODULE],
        pursuer_return=returns[rllib.PURSUER_MODULE],
        episode_length=float(runners.get("episode_len_mean", math.nan)),
        seconds=seconds,
    )


def init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Join ``address`` or start a local runtime of ``num_cpus`` CPUs, unless Ray is up; True if started here."""
    import ray

    if ray.is_initialized():
        return False
    if address is not None:
        ray.init(address=address, include_dashboard=False)
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False)
    return True


def auto_env_runners() -> int:
    """One env runner per CPU of the cluster: PPO samples and learns in turn, so they do not compete."""
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def train(
    config: Any,
    iterations: int,
    checkpoint_dir: Path | None,
    *,
    restore: Path | None = None,
    checkpoint_every: int = 0,
    log: Callable[[IterationLog], None] | None = None,
) -> tuple[list[IterationLog], Path | None]:
    """Build the algorithm of ``config`` (a `PPOConfig`), restore ``restore`` (its weights, optimizer and
    connector states; the new config's resources stand), train ``iterations`` times, save the final
    checkpoint to ``checkpoint_dir/checkpoint``. Returns the per-iteration logs and that path."""
    from pursuit_env import rllib

    if isinstance(iterations, bool) or int(iterations) != iterations or iterations < 0:
        raise ValueError(f"iterations must be a non-negative integer, got {iterations!r}")
    if checkpoint_every < 0:
        raise ValueError(f"checkpoint_every must be >= 0, got {checkpoint_every!r}")
    if restore is not None and not Path(restore).is_dir():
        raise ValueError(f"restore: no checkpoint folder at {restore}")
    algo = rllib.build_algorithm(config)
    history: list[IterationLog] = []
    final = None
    try:
        if restore is not None:
            algo.restore_from_path(str(Path(restore).resolve()))
        for _ in range(int(iterations)):
            t0 = time.perf_counter()
            entry = iteration_log(algo.train(), time.perf_counter() - t0)
            history.append(entry)
            if log is not None:
                log(entry)
            if checkpoint_dir is not None and checkpoint_every and entry.iteration % checkpoint_every == 0:
                algo.save_to_path(str((Path(checkpoint_dir) / f"checkpoint_{entry.iteration:04d}").resolve()))
        if checkpoint_dir is not None:
            final = Path(checkpoint_dir) / "checkpoint"
            algo.save_to_path(str(final.resolve()))
    finally:
        algo.stop()
    return history, final


def measure_sampling(
    runners: Sequence[int], env_steps: int, repeats: int = 3, **config_kwargs: Any
) -> list[dict[str, float]]:
    """Env steps per second of RLlib sampling with each number of env runners, for a fixed total of
    ``env_steps`` split evenly (strong scaling; best of ``repeats`` after one warm-up round), and the CPU
    seconds the runners spent (their sum stays put when the work splits; wall time halves only on idle cores)."""
    from pursuit_env import rllib

    out = []
    for n in runners:
        if n < 1:
            raise ValueError(f"measure_sampling needs at least one env runner, got {n}")
        algo = rllib.build_algorithm(rllib.multi_agent_config(num_env_runners=n, **config_kwargs))
        per_runner = math.ceil(env_steps / n)

        def sample(runner: Any, k: int = per_runner) -> tuple[int, float]:
            c0 = time.process_time()
            return sum(len(e) for e in runner.sample(num_timesteps=k)), time.process_time() - c0

        try:
            algo.env_runner_group.foreach_env_runner(sample, local_env_runner=False)
            best, steps, cpu = math.inf, 0, 0.0
            for _ in range(repeats):
                t0 = time.perf_counter()
                res = algo.env_runner_group.foreach_env_runner(sample, local_env_runner=False)
                elapsed = time.perf_counter() - t0
                if elapsed < best:
                    best, steps, cpu = elapsed, sum(r[0] for r in res), sum(r[1] for r in res)
        finally:
            algo.stop()
        out.append(
            {
                "env_runners": n,
                "env_steps": steps,
                "seconds": best,
                "steps_per_second": steps / best,
                "cpu_seconds": cpu,
            }
        )
    return out


def build_parser() -> argparse.ArgumentParser:
    p = command_parser("pursuit-env train-rllib", __doc__)
    p.add_argument(
        "--pursuer",
        choices=("feedback", "learned"),
        default="feedback",
        help="the pursuer: the Theorem 1 law, or a learned RLModule",
    )
    p.add_argument("--train", choices=("evader", "both"), default="evader", help="which side(s) learn")
    p.add_argument("--iterations", type=int, default=10, help="PPO iterations (each one train batch)")
    p.add_argument("--num-env-runners", type=int, default=None, help="sampling actors (default: one per CPU)")
    p.add_argument("--num-envs-per-env-runner", type=int, default=8, help="envs stepped together per runner")
    p.add_argument("--train-batch-size", type=int, default=2000, help="env steps per iteration")
    p.add_argument("--minibatch-size", type=positive_int, default=250, help="PPO minibatch size")
    p.add_argument("--num-epochs", type=positive_int, default=5, help="PPO epochs per iteration")
    p.add_argument("--lr", type=positive_float, default=3e-4, help="learning rate")
    p.add_argument("--gamma", type=positive_float, default=0.99, help="discount factor, in (0, 1]")
    p.add_argument("--seed", type=int, default=0, help="seed of the algorithm and the envs")
    p.add_argument(
        "--pursuer-obs", choices=("state", "bearings", "image"), default="state", help="the pursuer's observation kind"
    )
    p.add_argument("--dt", type=float, default=0.05, help="env time step (s)")
    p.add_argument("--max-time", type=float, default=20.0, help="episode length limit (s)")
    p.add_argument("--shaping", type=float, default=1.0, help="distance-shaping weight of the reward")
    p.add_argument("--checkpoint-dir", type=Path, default=Path("runs/rllib"), help="where the final checkpoint goes")
    p.add_argument("--checkpoint-every", type=int, default=0, help="also checkpoint every N iterations (0: no)")
    p.add_argument("--restore", type=Path, default=None, help="checkpoint folder to continue from")
    p.add_argument("--address", default=None, help="Ray cluster address (default: start a local runtime)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local runtime (default: all)")
    p.add_argument(
        "--measure-sampling",
        type=int,
        nargs="+",
        default=None,
        metavar="N",
        help="only measure sampling throughput with N env runners (e.g. 1 2) and exit",
    )
    p.add_argument("--measure-steps", type=int, default=4000, help="env steps per measurement")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        import ray  # noqa: F401

        from pursuit_env import rllib
    except ImportError:
        parser.exit(2, f"pursuit-env train-rllib: error: {DISTRIBUTED_HINT}\n")
    env_config = {"pursuer_obs": args.pursuer_obs, "dt": args.dt, "max_time": args.max_time, "shaping": args.shaping}
    common = dict(
        pursuer=args.pursuer,
        train=args.train,
        env_config=env_config,
        seed=args.seed,
        num_envs_per_env_runner=args.num_envs_per_env_runner,
        train_batch_size=args.train_batch_size,
        minibatch_size=args.minibatch_size,
        num_epochs=args.num_epochs,
        lr=args.lr,
        gamma=args.gamma,
    )
    started = init_ray(args.address, args.num_cpus)
    try:
        if args.measure_sampling:
            rows = measure_sampling(args.measure_sampling, args.measure_steps, **common)
            base = rows[0]["steps_per_second"]
            for r in rows:
                print(
                    f"{r['env_runners']} env runner(s): {r['env_steps']} env steps in {r['seconds']:.2f} s = "
                    f"{r['steps_per_second']:.0f} steps/s (speed-up {r['steps_per_second'] / base:.2f}x; "
                    f"runners' CPU time {r['cpu_seconds']:.2f} s)"
                )
            from pursuit_env.experiments.league_ray import process_speedup

            n = max(args.measure_sampling)
            print(
                f"load average (1 min) {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; the same work in plain "
                f"processes, 1 -> {n}: {process_speedup(n):.2f}x (the ceiling here, now)"
            )
            return 0
        n_runners = auto_env_runners() if args.num_env_runners is None else args.num_env_runners
        config = rllib.multi_agent_config(num_env_runners=n_runners, **common)
        print(
            f"PPO: pursuer {args.pursuer}, training {rllib.modules_to_train(args.pursuer, args.train)}, "
            f"{n_runners} env runner(s)"
        )

        def log(e: IterationLog) -> None:
            print(
                f"iter {e.iteration:3d}  env steps {e.env_steps:7d}  episodes {e.episodes:5d}  "
                f"evader return {e.evader_return:+.3f}  pursuer return {e.pursuer_return:+.3f}  "
                f"episode length {e.episode_length:6.1f}  ({e.seconds:.1f} s)",
                flush=True,
            )

        history, final = train(
            config,
            args.iterations,
            args.checkpoint_dir,
            restore=args.restore,
            checkpoint_every=args.checkpoint_every,
            log=log,
        )
        args.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        (args.checkpoint_dir / "history.json").write_text(
            json.dumps(
                {"args": {k: str(v) for k, v in vars(args).items()}, "iterations": [asdict(h) for h in history]},
                indent=1,
            )
        )
        print(f"checkpoint: {final}")
    except ValueError as err:
        parser.exit(2, f"pursuit-env train-rllib: error: {err}\n")
    finally:
        if started:
            ray.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
