"""The PettingZoo parallel env of the DDR pursuer vs omnidirectional evader game (Secs. 2-4).

`PursuitEvasionEnv` wires a `PursuitWorld` (the one game engine plus the camera and the observations) to
PettingZoo's ParallelEnv API; `env` and `raw_env` are its AEC conversions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from pursuit_env.cameras import Camera, ImageNoise, MarkerPattern
from pursuit_env.cameras.strip import StripCamera
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.rendering import RENDER_MODES, HumanWindow, WorldRendering, check_render_mode
from pursuit_env.envs.world import EpisodeEndedError, PursuitWorld
from pursuit_env.game.engine import validate_wheel_speeds
from pursuit_env.params import GameParams
from pursuit_env.sensing import Sensing

__all__ = ["EpisodeEndedError", "PursuitEvasionEnv", "env", "parallel_env", "raw_env"]


class PursuitEvasionEnv(WorldRendering, ParallelEnv):
    """The DDR pursuer vs omnidirectional evader game of Ruiz et al. as a PettingZoo ParallelEnv.

    ## Description
    A differential-drive robot (the pursuer `pursuer_0`, wheel speeds up to Vp, half axle b) chases a
    slower omnidirectional evader (`evader_0`, speed up to Ve < Vp); the evader is captured when the
    distance drops to l (Sec. 2). The pursuer sees the evader through a camera (a pinhole looking along
    its heading, or an upward catadioptric camera) that images a pattern of 9 coloured markers on the
    evader's body (Sec. 4). Both players act every dt seconds; the actions are held over the step
    (zero-order hold, exact arcs and segments, capture detected at its exact time inside a step).

    ## Action Space
    * `pursuer_0`: `Box([-Vp, -Vp], [Vp, Vp], float32)`, the wheel speeds (u1, u2) = (left, right)
      (Eq. 3: nu = (u1 + u2)/2, omega = (u2 - u1)/(2b)). Out-of-range values are clipped to [-Vp, Vp].
    * `evader_0`: `Box(-1, 1, (2,), float32)`, the evader's velocity divided by Ve in the pursuer's reduced
      frame at the start of the step (x to the pursuer's right, y along its heading), clipped to the unit
      disc; it is held constant in the world frame over the step. With `evader_body="controlled"`:
      `Box(-1, 1, (3,))`, the third component the body's turn rate / `engine.MAX_BODY_RATE` (pi rad/s; CCW
      positive), with which the evader can turn its markers away from the camera.
    Non-finite or wrongly shaped actions raise ValueError naming the agent; a missing or unknown agent in
    the action dict raises ValueError; step() before reset() or after the episode ended raises
    `EpisodeEndedError` (a gymnasium `ResetNeeded`).

    ## Observation Space
    * `pursuer_0`, chosen by `pursuer_obs`:
      - `"image"` (default): the camera image, `Box(0, 255, (H, W, 3), uint8)`, BGR channel order (as
        OpenCV and `pursuit_env.vision.detection` use it); 640x480 for the presets.
      - `"state"`: the reduced state (x, y) (Eq. 1), `Box(-R, R, (2,), float32)`.
      - `"bearings"`: per marker (sin t, cos t, detected), `Box(-1, 1, (27,), float32)`, t being the
        camera bearing of the marker's centroid detected in the image (a `MarkerTracker`, Sec. 4), zeros
        for markers not detected; `spaces.bearings_from_observation` turns it back into angles.
      - `"strip"`: the one-row panoramic image of `strip` (`cameras.StripCamera`: the paper's 1D projection
        rendered into 3 W floats in [0, 1], BGR pixel by pixel; only the markers, no scene).
    * `evader_0`: `Box((9,), float32)` with fields `spaces.EVADER_OBS_FIELDS`: x, y, r, sin(phi), cos(phi)
      (Eqs. 1, 4), the pursuer's last nu/Vp and omega/(Vp/b) (Eq. 3), 1.0 if the state is in R_R
      (Theorem 1) else 0.0, and the elapsed time / max_time. `spaces.evader_observation_vector` computes it
      from `simulate`'s evader dict. With `evader_body="controlled"`: `Box((11,))`, adding the sine and cosine of
      its body heading relative to its line of sight to the pursuer (`spaces.EVADER_BODY_OBS_FIELDS`).
    R = start_radius_max + (Vp + Ve) max_time bounds the distance, so observations never leave their Box.

    ## Rewards
    Zero-sum and time-based: the evader gets the time survived in the step (dt; the exact time until
    capture on the capturing step; the remainder on the last step before max_time), the pursuer its
    negative. With `shaping` = w > 0 both also get the potential-based term +-w (r' - r)/Vp (evader +); with
    `shaping="value"` the term is +-(V(s') - V(s)), V the game value, so the pursuer's reward per step is
    -dt + V(s) - V(s'): zero along optimal play (`pursuit_env.envs.shaping`).

    ## Starting State
    The pursuer at the world origin facing +y, so world and reduced coordinates agree at t = 0. The evader at
    `start` = (x, y), or (default) at a random reduced state with r uniform over the annulus area
    1.05 l <= r <= start_radius_max and any bearing, drawn from the env's RNG; `reset(options={"start":
    (x, y)})` overrides it for one episode. The evader's body faces the pursuer.

    ## Episode End
    Termination: capture (distance <= l). Truncation: t reaches max_time, or `max_cycles` steps if given.
    Both agents end together and leave `agents`.

    ## Info
    One fixed schema of numeric values, the same for both agents from reset to the end (`spaces.INFO_FIELDS`):
    `reduced_state` (float64 (2,): the true (x, y)), `region` (np.int8 code of `pursuit_env.game.partition`:
    0 captured, 1 R_S, 2 R_R; names `spaces.REGION_NAMES`), `time` (float, s), `captured` (bool) and
    `capture_time` (float: the exact capture time, +inf until capture and so when truncated). Wrappers that
    infer an info spec from the first reset, such as TorchRL's `PettingZooWrapper`, keep it across episodes.

    ## Arguments
    `pursuer_obs` ("image" | "state" | "bearings" | "strip"), `strip` (its `StripCamera`), `camera` ("conventional"
    (65 deg half-FOV > S) | "conventional-narrow" (40 deg < S) | "omnidirectional" | a camera instance),
    `evader_body` ("velocity" | "fixed" | "facing" | "controlled": how the marker pattern turns), `sensing` ("ideal"
    (default) | "paper" | "realistic" | a `pursuit_env.sensing.Sensing`: the world's camera, frame stream and
    odometry), `noise` (`ImageNoise`: pixel noise, blur and dropped markers, drawn from the env's RNG; overrides the
    sensing's), `pattern` (`MarkerPattern`), `params` (`GameParams`), `dt`,
    `max_time`, `start`, `start_radius_max` (5 m), `max_cycles`, `shaping`, `render_mode` (None |
    "rgb_array" | "human"), `render_partition` (draw the partition in the pursuer's frame).

    ## Determinism
    One np.random.Generator per env, seeded by `reset(seed=...)`; the same seed and actions give the same
    episode bit for bit, images included.

    ## Version History
    * v0: initial version.
    * v1 (`PursuitEvasion/PursuitEvasion-v1`): `evader_body="controlled"` and `sensing="realistic"`.
    """

    metadata = {
        "name": "pursuit_evasion_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": 100,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        pursuer_obs: str = "image",
        camera: str | Camera = "conventional",
        evader_body: str = "velocity",
        noise: ImageNoise | None = None,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        render_mode: str | None = None,
        *,
        pattern: MarkerPattern | None = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        max_cycles: int | None = None,
        shaping: float | str = 0.0,
        render_partition: bool = True,
        sensing: str | Sensing = "ideal",
        strip: StripCamera | None = None,
    ) -> None:
        check_render_mode(render_mode)
        self.world = PursuitWorld(
            pursuer_obs=pursuer_obs,
            camera=camera,
            evader_body=evader_body,
            noise=noise,
            pattern=pattern,
            params=params,
            dt=dt,
            max_time=max_time,
            start=start,
            start_radius_max=start_radius_max,
            max_cycles=max_cycles,
            shaping=shaping,
            keep_trails=render_mode is not None,
            sensing=sensing,
            strip=strip,
        )
        self.render_mode = render_mode
        self.render_partition = bool(render_partition)
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.world.dt))}
        self.possible_agents = list(sp.AGENTS)
        self.agents: list[str] = []
        self._obs_spaces = {
            sp.PURSUER: self.world.pursuer_observation_space(),
            sp.EVADER: self.world.evader_observation_space(),
        }
        self._act_spaces = {
            sp.PURSUER: sp.pursuer_action_space(self.world.params),
            sp.EVADER: sp.evader_action_space(self.world.controlled_body),
        }
        self.observation_spaces = dict(self._obs_spaces)
        self.action_spaces = dict(self._act_spaces)
        self.state_space = self._obs_spaces[sp.EVADER]
        self._window: HumanWindow | None = None

    @property
    def params(self) -> GameParams:
        return self.world.params

    @property
    def max_cycles(self) -> int | None:
        return self.world.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int | None) -> None:
        # PettingZoo's parallel_api_test assigns this attribute.
        if value is not None and (isinstance(value, bool) or int(value) != value or value < 1):
            raise ValueError(f"max_cycles must be a positive integer or None, got {value!r}")
        self.world.max_cycles = None if value is None else int(value)

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        self.world.reset(seed, options)
        self.agents = list(self.possible_agents)
        obs = {sp.PURSUER: self.world.pursuer_observation(), sp.EVADER: self.world.evader_vector()}
        infos = {sp.PURSUER: self.world.info(), sp.EVADER: self.world.info()}
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        world = self.world
        world.check_can_step()
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict keyed by agent, got {type(actions).__name__}")
        if len(actions) != 2 or sp.PURSUER not in actions or sp.EVADER not in actions:
            missing = [a for a in self.agents if a not in actions]
            extra = [a for a in actions if a not in self.agents]
            raise ValueError(f"actions must hold exactly {self.agents}; missing {missing}, unknown {extra}")
        u = validate_wheel_speeds(actions[sp.PURSUER], world.params, sp.PURSUER)
        v, rate = sp.evader_action(actions[sp.EVADER], world.params, sp.EVADER, world.controlled_body)
        before = world.shaping_term()
        reward = world.evader_reward(world.step(u, v, rate), before)
        obs = {sp.PURSUER: world.pursuer_observation(), sp.EVADER: world.evader_vector()}
        rewards = {sp.PURSUER: -reward, sp.EVADER: reward}
        term, trunc = world.captured, world.truncated
        terminations = {sp.PURSUER: term, sp.EVADER: term}
        truncations = {sp.PURSUER: trunc, sp.EVADER: trunc}
        infos = {sp.PURSUER: world.info(), sp.EVADER: world.info()}
        if world.done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state for centralized critics: the evader's observation vector (the full reduced state)."""
        if not self.world.started:
            raise EpisodeEndedError("state() called before reset()")
        return self.world.evader_vector()

    def policy_observation(self, agent: str) -> Any:
        """What a scripted policy of `policies/` acts on: the evader's dict, or the pursuer's observation
        (the float64 reduced state for "state", the last image or bearings otherwise)."""
        if not self.world.started:
            raise EpisodeEndedError("policy_observation() called before reset()")
        if agent == sp.EVADER:
            return self.world.evader_policy_observation()
        if agent == sp.PURSUER:
            return np.array(self.world.q) if self.world.pursuer_obs == "state" else self.world.image
        raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")


def parallel_env(**kwargs: Any) -> PursuitEvasionEnv:
    """The PettingZoo ParallelEnv (see `PursuitEvasionEnv` for the arguments)."""
    return PursuitEvasionEnv(**kwargs)


def raw_env(**kwargs: Any):
    """The AEC env without PettingZoo's order-enforcing wrapper (`parallel_to_aec_wrapper`)."""
    from pettingzoo.utils.conversions import parallel_to_aec_wrapper

    return parallel_to_aec_wrapper(parallel_env(**kwargs))


def env(**kwargs: Any):
    """The AEC env (PettingZoo's `parallel_to_aec` conversion, order enforcing included)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(**kwargs))
