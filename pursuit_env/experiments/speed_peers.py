"""The speed benchmark's peers and the timing loops that measure them and our envs alike (`speed` is the
benchmark's driver and table).

Every figure is the best window of `timed`; `parallel_rate` times a PettingZoo parallel env (ours or mpe2's
``simple_tag``, found by `mpe2_tag` whatever its version), `batched_rate` a batched step (our vector env, VMAS's
``simple_tag`` through `vmas_rate`, or `NumpyFloor`, our own game step as plain batched numpy: the floor of the
native vector env). A peer that is not installed gives None. The one-thread pinning is `speed`'s, done before
numpy is imported.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from pursuit_env.params import GameParams

TIMING_WINDOWS = 5
"""A figure is the best of this many windows of budget / TIMING_WINDOWS seconds (peers alike): on a shared
machine a neighbour's burst slows a window down, never speeds one up, so the best window is the stable one."""


def timed(fn: Callable[[], int], budget: float, windows: int = TIMING_WINDOWS) -> float:
    """Run ``fn`` (one chunk of work returning how many units it did) for ``budget`` seconds after a warm-up,
    in ``windows`` windows; the best window's units/s."""
    fn()  # warm-up
    best, window = 0.0, budget / windows
    for _ in range(windows):
        done, t0 = 0, time.perf_counter()
        while True:
            done += fn()
            elapsed = time.perf_counter() - t0
            if elapsed >= window:
                break
        best = max(best, done / elapsed)
    return best


def parallel_rate(make_env: Callable[[], object], budget: float, render: bool = False, chunk: int = 200) -> float:
    """Steps per second of a PettingZoo parallel env with random actions (pre-drawn), resetting at episode end."""
    env = make_env()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    spaces = {a: env.action_space(a) for a in env.possible_agents}
    for space in spaces.values():
        space.seed(0)
    pools = {a: [spaces[a].sample() for _ in range(256)] for a in env.possible_agents}

    def run() -> int:
        for k in range(chunk):
            if not env.agents:
                env.reset(seed=int(rng.integers(1 << 30)))
            actions = {a: pools[a][(k * 7 + i) % 256] for i, a in enumerate(env.agents)}
            env.step(actions)
            if render:
                env.render()
        return chunk

    rate = timed(run, budget)
    env.close()
    return rate


MPE2_TAG_VERSIONS = ("simple_tag_v4", "simple_tag_v3")
"""mpe2's predator-prey env by its names, newest first (mpe2 1.2 renamed simple_tag_v3 to simple_tag_v4)."""


def mpe2_tag() -> tuple[object, str] | None:
    """mpe2's simple_tag module, whatever its version, and its name with mpe2's version; None without mpe2."""
    import importlib
    from importlib import metadata

    for name in MPE2_TAG_VERSIONS:
        try:
            module = importlib.import_module(f"mpe2.{name}")
        except ImportError:
            continue
        try:
            version = metadata.version("mpe2")
        except metadata.PackageNotFoundError:  # pragma: no cover - an uninstalled checkout of mpe2
            version = "?"
        return module, f"mpe2 {version} {name}"
    return None


def mpe2_env(render: bool) -> Callable[[], object] | None:
    found = mpe2_tag()
    if found is None:
        return None
    module = found[0]
    return lambda: module.parallel_env(render_mode="rgb_array" if render else None, max_cycles=10**9)


def batched_rate(step: Callable[[object], object], actions: list, n: int, budget: float) -> float:
    """Game-steps per second of ``step`` on batches of ``n`` games, cycling through pre-drawn ``actions``."""
    k = [0]

    def run() -> int:
        steps = max(1, 2_000 // n)
        for _ in range(steps):
            step(actions[k[0] % len(actions)])
            k[0] += 1
        return steps * n

    return timed(run, budget)


class NumpyFloor:
    """The same game step as plain batched numpy, with nothing else: feedback law (or random wheels), exact
    DDR arc, straight evader segment, capture at the end of the step, reset of captured games."""

    def __init__(self, n: int, feedback: bool, params: GameParams, dt: float = 0.01, seed: int = 0) -> None:
        self.n, self.feedback, self.params, self.dt = n, feedback, params, dt
        self.rng = np.random.default_rng(seed)
        self.pose = np.zeros((n, 3))
        self.pose[:, 2] = np.pi / 2
        self.e = self._starts(n)

    def _starts(self, m: int) -> np.ndarray:
        r = self.rng.uniform(1.05, 5.0, m)
        a = self.rng.uniform(-np.pi, np.pi, m)
        return np.stack([r * np.sin(a), r * np.cos(a)], -1)

    def step(self, action: np.ndarray) -> None:
        from pursuit_env.game import kinematics as kin
        from pursuit_env.game.law import feedback_wheel_speeds

        p = self.params
        q = kin.world_to_reduced(self.pose, self.e)
        if self.feedback:
            u = feedback_wheel_speeds(q, p, self.dt)
            v = action * p.v_evader
        else:
            u = action * p.v_pursuer
            v = np.zeros((self.n, 2))
        nu, om = kin.wheel_speeds_to_twist(u, p.b)
        self.pose = kin.ddr_pose_after(self.pose, nu, om, self.dt)
        self.e = self.e + kin.reduced_vector_to_world(self.pose[:, 2], v) * self.dt
        d = self.e - self.pose[:, :2]
        done = np.hypot(d[:, 0], d[:, 1]) < p.l
        if np.any(done):
            k = int(done.sum())
            self.pose[done] = (0.0, 0.0, np.pi / 2)
            self.e[done] = self._starts(k)


def floor_rate(n: int, feedback: bool, budget: float) -> float:
    env = NumpyFloor(n, feedback, GameParams())
    rng = np.random.default_rng(0)
    return batched_rate(env.step, [np.clip(rng.uniform(-1, 1, (n, 2)), -0.7, 0.7) for _ in range(8)], n, budget)


def vmas_rate(n: int, budget: float) -> float | None:
    try:
        import torch
        import vmas
    except ImportError:
        return None
    torch.set_num_threads(1)
    env = vmas.make_env("simple_tag", num_envs=n, device="cpu", continuous_actions=True, seed=0)
    env.reset()
    gen = torch.Generator().manual_seed(0)
    return batched_rate(
        env.step, [[torch.rand((n, 2), generator=gen) * 2 - 1 for _ in env.agents] for _ in range(4)], n, budget
    )
