"""Throughput benchmark: every figure is a ratio against a peer measured in the same run.

``pursuit-env benchmark speed [--quick] [--out results/speed]``. It pins itself to one thread (OpenCV, BLAS)
so that "steps per second" means on one core. Peers: mpe2's ``simple_tag`` (``simple_tag_v4`` in mpe2 >= 1.2,
``simple_tag_v3`` before; the table names the version; PettingZoo parallel API, random actions), VMAS's
``simple_tag`` at the same batch size when VMAS is installed, and our own step written as plain batched numpy
(the floor of the native vector env). A goal against a peer that is not installed is reported as not measured,
never as met; `pip install 'pursuit-env[bench]'` installs the pinned peers.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tracemalloc
from collections.abc import Callable, Sequence
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from pursuit_env.experiments.arguments import command_parser  # noqa: E402
from pursuit_env.experiments.speed_peers import (  # noqa: E402
    MPE2_TAG_VERSIONS,
    TIMING_WINDOWS,
    NumpyFloor,
    batched_rate,
    floor_rate,
    mpe2_env,
    mpe2_tag,
    parallel_rate,
    timed,
    vmas_rate,
)
from pursuit_env.params import GameParams  # noqa: E402

GOALS = {
    "parallel_state_vs_mpe2": 10.0,
    "parallel_image_steps_per_s": 3000.0,
    "parallel_image_vs_mpe2_rgb": 5.0,
    "vector_feedback_vs_floor": 0.5,
    "visual_fps": 2000.0,
    "parallel_realistic_steps_per_s": 2000.0,
    "game_value_fast_states_per_s": 1e6,
}
"""The project's speed goals; a goal that compares with a peer is *not measured* when the peer is missing."""

VECTOR_GOAL_MIN_GAMES = 1000
"""The vector env's goal (>= 0.5x the plain-numpy floor with the feedback law in the loop) holds at every N >= this."""


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, Python {platform.python_version()}, numpy {np.__version__}"


NOT_MEASURED = "not measured (peer missing)"
"""What a goal that compares with a missing peer reports: never "met"."""


def ours_env(
    pursuer_obs: str, camera: str = "conventional", render: bool = False, **options: object
) -> Callable[[], object]:
    from pursuit_env.envs import parallel_env

    return lambda: parallel_env(
        pursuer_obs=pursuer_obs, camera=camera, render_mode="rgb_array" if render else None, **options
    )


def vector_rate(n: int, learner: str, budget: float) -> float:
    """Game-steps per second of the native vector env (random actions for the learner)."""
    from policies.batched import BatchFeedbackPursuer, BatchRandomEvader
    from pursuit_env.envs.vector import EvaderVectorEnv, PursuerVectorEnv

    env = EvaderVectorEnv(n, BatchFeedbackPursuer) if learner == "evader" else PursuerVectorEnv(n, BatchRandomEvader)
    env.reset(seed=0)
    env.action_space.seed(0)
    rate = batched_rate(env.step, [env.action_space.sample() for _ in range(8)], n, budget)
    env.close()
    return rate


VISUAL_STAGES = {
    None: "detect + identify + estimate + law",
    "fresh": "render (fresh image) + detect + identify + estimate + law",
    "buffer": "render (frame buffer) + detect + identify + estimate + law",
}
"""The visual pipeline's measured stages: without rendering, rendering a fresh image per frame, or into one."""


def visual_rate(camera: str, budget: float, render: str | None) -> float | None:
    """Frames per second of the visual pursuer's act(image) (detect + identify + estimate + law), optionally
    with the rendering of each frame: ``render="fresh"`` (a new image per frame, as the envs return) or
    ``"buffer"`` (a ``FrameBuffer``: one image drawn into again and again, as a camera's frame buffer)."""
    try:
        from policies.visual import VisualPursuer
    except ImportError:
        return None
    from pursuit_env.cameras.render import FrameBuffer

    pursuer = VisualPursuer(camera=camera)
    params = GameParams()
    pursuer.reset(params, np.random.default_rng(0), 0.01)
    rng = np.random.default_rng(1)
    # A slowly moving evader in view, so that the tracker works as in a game.
    poses = [np.array([0.0, 0.0, np.pi / 2 - 0.002 * k]) for k in range(200)]
    evader = [np.array([1.2 + 0.003 * k, 2.2 + 0.002 * k]) for k in range(200)]
    images = [pursuer.sensor.render(poses[k], evader[k], -2.0, rng) for k in range(200)]
    frames = FrameBuffer(pursuer.camera)
    sensor = pursuer.sensor
    k = [0]

    def frame(i: int) -> np.ndarray:
        if render == "fresh":
            return sensor.render(poses[i], evader[i], -2.0, rng)
        if render == "buffer":
            return frames.render(sensor.pattern, poses[i], evader[i], -2.0, noise=sensor.noise, rng=rng)
        return images[i]

    def run() -> int:
        for _ in range(100):
            pursuer.act(frame(k[0] % 200))
            k[0] += 1
        return 100

    return timed(run, budget)


def game_value_figures(budget: float, n: int = 100_000, n_exact: int = 256) -> tuple[float, float, float]:
    """(states/s of ``game_value(method="fast")`` on n states, states/s of the exact path on n_exact of them,
    max |fast - exact| in s on those n_exact). States: r ~ U(1.05, 5) m at uniform bearings (the env's starts);
    the fast path's table is built (or loaded from the cache) before timing."""
    from pursuit_env.game.value import game_value, value_table

    params = GameParams()
    rng = np.random.default_rng(0)
    r, a = rng.uniform(1.05, 5.0, n), rng.uniform(-np.pi, np.pi, n)
    x, y = r * np.sin(a), r * np.cos(a)
    value_table(params)
    fast = timed(lambda: (game_value(x, y, params, method="fast"), n)[1], budget)
    xs, ys = x[:n_exact], y[:n_exact]
    exact = timed(lambda: (game_value(xs, ys, params, method="exact"), n_exact)[1], budget, windows=1)
    difference = game_value(xs, ys, params, method="fast") - game_value(xs, ys, params, method="exact")
    error = float(np.max(np.abs(difference)))
    return fast, exact, error


def memory_per_env(make: Callable[[], object]) -> float:
    """Bytes allocated by creating, resetting and stepping one env (tracemalloc, Python + numpy)."""
    tracemalloc.start()
    env = make()
    env.reset(seed=0)
    for _ in range(5):
        if not env.agents:
            env.reset(seed=1)
        env.step({a: env.action_space(a).sample() for a in env.agents})
    current, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    env.close()
    return float(current)


def memory_vector(n: int) -> float:
    from policies.batched import BatchFeedbackPursuer
    from pursuit_env.envs.vector import EvaderVectorEnv

    tracemalloc.start()
    env = EvaderVectorEnv(n, BatchFeedbackPursuer)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    current, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return float(current)


def run(quick: bool) -> dict:
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover
        pass
    b = 1.0 if quick else 3.0
    out: dict = {"machine": machine(), "budget_s": b, "rows": []}

    def row(
        name: str,
        ours: float | None,
        unit: str,
        peer_name: str,
        peer: float | None,
        goal: str,
        met: bool | None,
        note: str = "",
    ) -> None:
        ratio = (ours / peer) if (ours and peer) else None
        out["rows"].append(
            {
                "figure": name,
                "ours": ours,
                "unit": unit,
                "peer": peer_name,
                "peer_value": peer,
                "ratio": ratio,
                "goal": goal,
                "met": met,
                "note": note,
            }
        )
        r = f"{ratio:.2f}x" if ratio else "n/a"
        print(
            f"  {name}: {ours:,.0f} {unit} vs {peer_name} {peer if peer is None else f'{peer:,.0f}'} -> {r}", flush=True
        )

    print("PettingZoo parallel env (one core, random actions)", flush=True)
    tag = mpe2_tag()
    mpe_name = tag[1] if tag else "mpe2 simple_tag (not installed)"
    mpe_plain, mpe_rgb = mpe2_env(False), mpe2_env(True)
    mpe = parallel_rate(mpe_plain, b) if mpe_plain else None
    mpe_r = parallel_rate(mpe_rgb, b, render=True, chunk=50) if mpe_rgb else None
    state = parallel_rate(ours_env("state"), b)
    row(
        "parallel env, state obs",
        state,
        "steps/s",
        mpe_name,
        mpe,
        ">= 10x",
        (state / mpe >= GOALS["parallel_state_vs_mpe2"]) if mpe else None,
        note="" if mpe else NOT_MEASURED,
    )
    ideal_image = {}
    for cam in ("conventional", "omnidirectional"):
        img = ideal_image[cam] = parallel_rate(ours_env("image", cam), b)
        fast = img >= GOALS["parallel_image_steps_per_s"]
        met = (fast and img / mpe_r >= GOALS["parallel_image_vs_mpe2_rgb"]) if mpe_r else None
        row(
            f"parallel env, image obs 640x480 ({cam})",
            img,
            "steps/s",
            f"{mpe_name} rgb_array",
            mpe_r,
            ">= 3,000 steps/s and >= 5x",
            met,
            note="" if mpe_r else f"{NOT_MEASURED}; >= 3,000 steps/s: {'yes' if fast else 'no'}",
        )
    for cam in ("conventional", "omnidirectional"):
        # PursuitEvasion-v1's world: every realistic option on, the evader's body controlled
        real = parallel_rate(ours_env("image", cam, sensing="realistic", evader_body="controlled"), b)
        row(
            f"parallel env, image obs 640x480, realistic sensing ({cam})",
            real,
            "steps/s",
            "ours, ideal sensing (above)",
            ideal_image[cam],
            ">= 2,000 steps/s",
            real >= GOALS["parallel_realistic_steps_per_s"],
        )
    rgb = parallel_rate(ours_env("image", "conventional", render=True), b, render=True, chunk=50)
    row(
        "parallel env, image obs + rgb_array render",
        rgb,
        "steps/s",
        f"{mpe_name} rgb_array",
        mpe_r,
        "(information)",
        None,
    )

    print("Native vector env (game-steps/s)", flush=True)
    sizes = (1, 1000, 10_000) if quick else (1, 1000, 10_000, 100_000)
    for n in sizes:
        for learner, feedback in (("pursuer", False), ("evader", True)):
            ours = vector_rate(n, learner, b)
            floor = floor_rate(n, feedback, b)
            label = "feedback pursuer in the loop" if feedback else "random actions"
            goal = ">= 0.5x the floor" if (feedback and n >= VECTOR_GOAL_MIN_GAMES) else "(information)"
            met = (ours / floor >= GOALS["vector_feedback_vs_floor"]) if goal.startswith(">=") else None
            row(f"vector env N={n:,}, {label}", ours, "game-steps/s", "plain numpy floor", floor, goal, met)
        vm = vmas_rate(n, b) if n in (1, 1000, 100_000) else None
        if vm is not None:
            ours = vector_rate(n, "pursuer", b)
            row(
                f"vector env N={n:,}, random actions",
                ours,
                "game-steps/s",
                "VMAS simple_tag",
                vm,
                "(information)",
                None,
            )

    print("Visual pipeline (frames/s, 640x480)", flush=True)
    for cam in ("conventional", "omnidirectional"):
        for render, what in VISUAL_STAGES.items():
            fps = visual_rate(cam, b, render)
            if fps is None:
                print("  policies.visual not importable: skipped", flush=True)
                break
            row(
                f"visual pipeline ({cam}): {what}",
                fps,
                "frames/s",
                "a real camera",
                30.0,
                ">= 2,000 frames/s",
                fps >= GOALS["visual_fps"],
            )

    print("Game value (states/s, one core)", flush=True)
    fast, exact, error = game_value_figures(b)
    goal = GOALS["game_value_fast_states_per_s"]
    row("game_value (fast), 100,000 states", fast, "states/s", "exact path", exact, ">= 1,000,000 states/s",
        fast >= goal)
    row("game_value (fast), max error vs the exact path, 256 states", error * 1e6, "us", "-", None,
        "(information)", None)

    print("Memory", flush=True)
    mem_state = memory_per_env(ours_env("state"))
    mem_image = memory_per_env(ours_env("image"))
    mem_mpe = memory_per_env(mpe_plain) if mpe_plain else None
    row(
        "memory per env, state obs",
        mem_state / 1e3,
        "kB",
        mpe_name,
        (mem_mpe or 0) / 1e3 or None,
        "(information)",
        None,
    )
    row(
        "memory per env, image obs",
        mem_image / 1e3,
        "kB",
        mpe_name,
        (mem_mpe or 0) / 1e3 or None,
        "(information)",
        None,
    )
    n = sizes[-1]
    mem_vec = memory_vector(n)
    row(
        f"memory per {n:,} vectorized games",
        mem_vec / 1e6,
        "MB",
        "-",
        None,
        "(information)",
        None,
        note=f"{mem_vec / n:.0f} bytes per game",
    )
    return out


def markdown(result: dict) -> str:
    lines = [
        f"Machine: {result['machine']}; one thread; each figure is the best of {TIMING_WINDOWS} windows of "
        f"{result['budget_s'] / TIMING_WINDOWS:g} s after a warm-up, its peer's measured the same way in the same run "
        "(the machine is shared: a neighbour's load only ever slows a window down).",
        "",
        "| figure | ours | peer | peer's | ratio | goal | met |",
        "|---|---:|---|---:|---:|---|---|",
    ]
    for r in result["rows"]:
        ours = f"{r['ours']:,.0f} {r['unit']}" if r["ours"] is not None else "n/a"
        peer = f"{r['peer_value']:,.0f}" if r["peer_value"] is not None else "n/a"
        ratio = f"{r['ratio']:.2f}x" if r["ratio"] is not None else "-"
        met = {True: "yes", False: "**no**", None: "-"}[r["met"]]
        if r["met"] is None and r["note"].startswith(NOT_MEASURED):
            met = r["note"]
        lines.append(f"| {r['figure']} | {ours} | {r['peer']} | {peer} | {ratio} | {r['goal']} | {met} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env benchmark speed", __doc__)
    parser.add_argument("--quick", action="store_true", help="1 s per figure and N up to 10,000")
    parser.add_argument(
        "--out", type=Path, default=Path("results/speed"), help="output folder of speed.md and speed.json"
    )
    args = parser.parse_args(argv)
    result = run(args.quick)
    args.out.mkdir(parents=True, exist_ok=True)
    table = markdown(result)
    (args.out / "speed.md").write_text("# Speed\n\n" + table + "\n")
    (args.out / "speed.json").write_text(json.dumps(result, indent=1))
    print(table)
    missed = [r for r in result["rows"] if r["met"] is False]
    for r in missed:
        print(
            f"goal missed: {r['figure']}: {r['goal']} (measured {r['ours']:,.0f} {r['unit']}"
            + (f", ratio {r['ratio']:.2f}x" if r["ratio"] else "")
            + ")"
        )
    return 0


__all__ = [
    "GOALS",
    "MPE2_TAG_VERSIONS",
    "NOT_MEASURED",
    "TIMING_WINDOWS",
    "VECTOR_GOAL_MIN_GAMES",
    "VISUAL_STAGES",
    "NumpyFloor",
    "batched_rate",
    "floor_rate",
    "game_value_figures",
    "machine",
    "main",
    "markdown",
    "memory_per_env",
    "memory_vector",
    "mpe2_env",
    "mpe2_tag",
    "ours_env",
    "parallel_rate",
    "run",
    "timed",
    "vector_rate",
    "visual_rate",
    "vmas_rate",
]


if __name__ == "__main__":
    sys.exit(main())
