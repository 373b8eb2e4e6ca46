"""Gymnasium single-agent views of the game: the learning evader vs a fixed pursuer, and vice versa.

Both run the same `PursuitWorld` (the one game engine) as the parallel env, with the other player a policy
object handed in by the caller (or a factory that makes one), driven exactly as `pursuit_env.world.simulate`
drives it, so a fixed start and a seed reproduce `simulate(pursuer, evader, start, seed=seed)`'s episode.
Policy names such as ``"feedback"`` are resolved above the core: by the Gymnasium entry points
(`pursuit_env.registration`) or by `policies.registry`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from pursuit_env.cameras import Camera, ImageNoise, MarkerPattern
from pursuit_env.cameras.strip import StripCamera
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.rendering import RENDER_MODES, HumanWindow, WorldRendering, check_render_mode
from pursuit_env.envs.world import POLICY_OBS_KINDS, PursuitWorld, evader_controls, resolve_evader_body
from pursuit_env.game.engine import validate_wheel_speeds
from pursuit_env.params import GameParams
from pursuit_env.sensing import Sensing


def is_policy(obj: Any) -> bool:
    """Whether ``obj`` is a policy instance: it has ``reset(params, rng, dt)`` and ``act(observation)``."""
    return not isinstance(obj, type) and callable(getattr(obj, "reset", None)) and callable(getattr(obj, "act", None))


def opponent_policy(opponent: Any, role: str) -> Any:
    """The fixed opponent: a policy instance, or one made by calling a factory (a class or a function)."""
    if isinstance(opponent, str):
        raise TypeError(
            f"{role} {opponent!r} is a name: the env takes a policy object or a factory. Resolve names with "
            f"policies.registry.make_{role}({opponent!r}), or use gymnasium.make('PursuitEvasion/...', "
            f"{role}={opponent!r})"
        )
    if is_policy(opponent):
        return opponent
    if callable(opponent):
        made = opponent()
        if is_policy(made):
            return made
        raise ValueError(f"{role} factory {opponent!r} returned {made!r}, which is not a policy")
    raise ValueError(f"{role} {opponent!r} is not a policy: it needs reset(params, rng, dt) and act(observation)")


class _SingleAgentEnv(WorldRendering, gym.Env):
    """Common parts: the engine, seeding, rendering and the step guard."""

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 100}

    def _setup(self, world: PursuitWorld, render_mode: str | None, render_partition: bool) -> None:
        check_render_mode(render_mode)
        self.world = world
        self.world.keep_trails = render_mode is not None
        self.render_mode = render_mode
        self.render_partition = bool(render_partition)
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / world.dt))}
        self._window: HumanWindow | None = None

    @property
    def params(self) -> GameParams:
        return self.world.params

    def _reset_game(self, seed: int | None, options: dict[str, Any] | None) -> None:
        self.world.reset(seed, options)
        self._np_random = self.world.rng  # `env.np_random` is the game's generator
        self._np_random_seed = seed if seed is not None else getattr(self, "_np_random_seed", None)

    def _warn(self, message: str) -> None:
        gym.logger.warn(message)


class EvaderEnv(_SingleAgentEnv):
    """The learning evader against a fixed pursuer (`PursuitEvasion/Evader-v0`: the Theorem 1 feedback law).

    ## Description
    The game of `PursuitEvasionEnv` (Secs. 2-4) from the evader's side: the pursuer is the policy object
    handed in (e.g. `policies.FeedbackPursuer()`), or a factory that makes one (e.g. the class); by name
    through `gymnasium.make("PursuitEvasion/Evader-v0", pursuer="feedback")` (the default there),
    `"pure-pursuit"`, `"open-loop"`, `"visual-omni"`, `"model:PATH"`, ... It receives what its
    `observation_kind` asks for, as in `simulate`: the float64 reduced state for "state", the camera image
    for "image" (rendered with the policy's own `sensor` if it has one, else with this env's camera, pattern
    and noise; a camera, noise or pattern given to the env that differs from the pursuer's own sensor is a
    ValueError, not silently ignored), the bearings array for "bearings".

    ## Action Space
    `Box(-1, 1, (2,), float32)`: the evader's velocity / Ve in the pursuer's reduced frame (x right,
    y forward) at the start of the step, clipped to the unit disc, held constant in the world over the step.
    Non-finite or wrongly shaped actions raise ValueError naming `evader_0`.

    ## Observation Space
    `Box((9,), float32)`, fields `spaces.EVADER_OBS_FIELDS`: x, y, r, sin(phi), cos(phi), the pursuer's last
    nu/Vp and omega/(Vp/b), 1.0 in R_R else 0.0, elapsed time / max_time (`evader_observation_vector`).

    ## Rewards
    dt per step survived (on the capturing step the exact time until capture), plus the optional
    potential-based shaping `shaping * (r' - r)/Vp`, or with `shaping="value"` V(s') - V(s) (V the game value;
    `pursuit_env.envs.shaping`); off by default. The unshaped return is the survival time.

    ## Starting State, Episode End, Info, Determinism
    As `PursuitEvasionEnv`: random start with 1.05 l <= r <= start_radius_max (or `start`, or
    `reset(options={"start": (x, y)})`); terminated at capture, truncated at max_time; the info has its fixed
    schema (`spaces.INFO_FIELDS`: `reduced_state`, `region` code, `time`, `captured`, `capture_time` = +inf
    until capture) from reset on; same seed, same episode.

    ## Arguments
    `pursuer`, `camera`, `evader_body`, `noise`, `pattern`, `params`, `dt` (0.01), `max_time` (20),
    `start`, `start_radius_max` (5), `shaping` (0), `render_mode`, `render_partition`.

    ## Version History
    * v0: initial version.
    """

    def __init__(
        self,
        pursuer: Any,
        *,
        camera: str | Camera | None = None,
        evader_body: str = "velocity",
        noise: ImageNoise | None = None,
        pattern: MarkerPattern | None = None,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float | str = 0.0,
        render_mode: str | None = None,
        render_partition: bool = True,
        sensing: str | Sensing = "ideal",
    ) -> None:
        self.pursuer = opponent_policy(pursuer, "pursuer")
        kind = getattr(self.pursuer, "observation_kind", "state")
        if kind not in POLICY_OBS_KINDS:
            raise ValueError(f"pursuer.observation_kind must be one of {POLICY_OBS_KINDS}, got {kind!r}")
        if camera is None:  # the robot's camera: the one the pursuer models, else the conventional preset
            camera = getattr(self.pursuer, "camera", None) or "conventional"
        world = PursuitWorld(
            pursuer_obs=kind,
            camera=camera,
            evader_body=evader_body,
            noise=noise,
            pattern=pattern,
            sensing=sensing,
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            shaping=shaping,
        )
        self._setup(world, render_mode, render_partition)
        self.observation_space = world.evader_observation_space()
        self.action_space = sp.evader_action_space(world.controlled_body)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        self._reset_game(seed, options)
        self.pursuer.reset(self.world.params, self.world.p_rng, self.world.dt)
        self.world.initialize_pursuer(self.pursuer)
        if self.render_mode == "human":
            self.render()
        return self.world.evader_vector(), self.world.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        world = self.world
        world.check_can_step()
        v, rate = sp.evader_action(action, world.params, sp.EVADER, world.controlled_body)
        u = validate_wheel_speeds(self.pursuer.act(world.policy_observation()), world.params, "pursuer policy")
        before = world.shaping_term()
        reward = world.evader_reward(world.step(u, v, rate), before)
        if self.render_mode == "human":
            self.render()
        return world.evader_vector(), reward, world.captured, world.truncated, world.info()


class PursuerEnv(_SingleAgentEnv):
    """The learning pursuer against a fixed evader (`PursuitEvasion/Pursuer-v0`: the unpredictable RandomEvader).

    ## Description
    The game of `PursuitEvasionEnv` (Secs. 2-4) from the pursuer's side, the evader being the policy object
    handed in (e.g. `policies.RandomEvader()`) or a factory that makes one, acting on `simulate`'s evader
    dict; by name through `gymnasium.make("PursuitEvasion/Pursuer-v0", evader="optimal")` (default
    `"random"`), `"straight:HEADING"`, `"model:PATH"`, ...

    ## Action Space
    `Box([-Vp, -Vp], [Vp, Vp], float32)`: wheel speeds (u1, u2) = (left, right) (Eq. 3), clipped to
    [-Vp, Vp]. Non-finite or wrongly shaped actions raise ValueError naming `pursuer_0`.

    ## Observation Space
    By `pursuer_obs`: `"state"` (default; the reduced state (x, y), `Box((2,), float32)`), `"image"` (the
    camera image, `Box(0, 255, (H, W, 3), uint8)`, BGR), `"bearings"` (`Box(-1, 1, (27,), float32)`:
    sin t, cos t, detected per marker), `"strip"` (the one-row panoramic image of `strip`, a
    `cameras.StripCamera`: `Box(0, 1, (3 W,), float32)`, BGR pixel by pixel; the paper's 1D projection in pixels).

    ## Rewards
    -dt per step until capture (on the capturing step minus the exact time until capture), minus the
    optional shaping (`shaping * (r' - r)/Vp`, or with `shaping="value"` the pursuer's reward is -dt + V(s) - V(s'),
    zero along optimal play). The unshaped return is minus the capture time.

    ## Starting State, Episode End, Info, Determinism
    As `EvaderEnv`.

    ## Arguments
    `evader`, `pursuer_obs`, `camera`, `evader_body`, `noise`, `pattern`, `params`, `dt`, `max_time`,
    `start`, `start_radius_max`, `shaping`, `render_mode`, `render_partition`, `sensing`, `strip` (the
    `StripCamera` of "strip", default 256 px, noise-free). `evader_body` defaults to the
    evader policy's own mode (`world.resolve_evader_body`: a sensing adversary turns its body itself).

    ## Version History
    * v0: initial version.
    """

    def __init__(
        self,
        evader: Any,
        *,
        pursuer_obs: str = "state",
        camera: str | Camera = "conventional",
        evader_body: str | None = None,
        noise: ImageNoise | None = None,
        pattern: MarkerPattern | None = None,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        shaping: float | str = 0.0,
        render_mode: str | None = None,
        render_partition: bool = True,
        sensing: str | Sensing = "ideal",
        strip: StripCamera | None = None,
    ) -> None:
        self.evader = opponent_policy(evader, "evader")
        world = PursuitWorld(
            strip=strip,
            sensing=sensing,
            pursuer_obs=pursuer_obs,
            camera=camera,
            evader_body=resolve_evader_body(self.evader, evader_body),
            noise=noise,
            pattern=pattern,
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            shaping=shaping,
        )
        self._setup(world, render_mode, render_partition)
        self.observation_space = world.pursuer_observation_space()
        self.action_space = sp.pursuer_action_space(world.params)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        self._reset_game(seed, options)
        self.evader.reset(self.world.params, self.world.e_rng, self.world.dt)
        obs = self.world.pursuer_observation()
        if self.render_mode == "human":
            self.render()
        return obs, self.world.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        world = self.world
        world.check_can_step()
        u = validate_wheel_speeds(action, world.params, sp.PURSUER)
        action_e = self.evader.act(world.evader_policy_observation())
        v, rate = evader_controls(action_e, world.params, world.controlled_body, "evader policy")
        before = world.shaping_term()
        reward = -world.evader_reward(world.step(u, v, rate), before)
        obs = world.pursuer_observation()
        if self.render_mode == "human":
            self.render()
        return obs, reward, world.captured, world.truncated, world.info()


__all__ = ["EvaderEnv", "PursuerEnv"]
