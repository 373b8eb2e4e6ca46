"""The PettingZoo parallel env of the DDR pursuer vs omnidirectional evader game (Secs. 2-4).

`PursuitGame` is the game engine shared by every env here: one game's state as plain floats, stepped by
`zoh_step` (the exact zero-order-hold step of `pursuit_env.game.simulate`, with its continuous-time
capture detection), and the observations of both players. `PursuitEvasionEnv` wraps it in PettingZoo's
ParallelEnv API.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from collections import deque
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from pettingzoo import ParallelEnv

from pursuit_env.cameras import Camera, ImageNoise, MarkerPattern, MarkerSensor, make_camera
from pursuit_env.envs import spaces as sp
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.simulate import (
    EVADER_BODY_MODES,
    evader_observation,
    next_body_heading,
    parse_start,
    validate_wheel_speeds,
)
from pursuit_env.params import GameParams
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker

RENDER_MODES = ("human", "rgb_array")
TRAIL_LENGTH = 2000
"""Number of past positions drawn as trails by the world view."""


class EpisodeEndedError(ResetNeeded, RuntimeError):
    """step() was called before reset() or after the episode ended (capture or time limit)."""


# --- the exact zero-order-hold step --------------------------------------------------------------------


def zoh_step(
    pose: tuple[float, float, float],
    evader: tuple[float, float],
    wheel_speeds: tuple[float, float],
    velocity_reduced: tuple[float, float],
    duration: float,
    params: GameParams,
) -> tuple[tuple[float, float, float], tuple[float, float], tuple[float, float], float, bool]:
    """One step of `simulate`'s loop on plain floats: (pose', evader', v_world, time taken, captured).

    The DDR moves on its exact arc at constant (nu, omega) (Eq. 3, `kin.ddr_pose_after`), the evader on a
    straight segment at its reduced-frame velocity rotated into the world at the start of the step. If the
    distance reaches l during the step, the step stops at the exact crossing (`kin.first_capture_time`,
    called only when the triangle inequality d(t) >= d0 - (|nu| + |v|) t allows a capture). Inputs must be
    validated (|u_i| <= Vp, |v| <= Ve).
    """
    xp, yp, th = pose
    xe, ye = evader
    u1, u2 = wheel_speeds
    s, c = math.sin(th), math.cos(th)
    vx = velocity_reduced[0] * s + velocity_reduced[1] * c  # reduced_vector_to_world
    vy = -velocity_reduced[0] * c + velocity_reduced[1] * s
    nu = 0.5 * (u1 + u2)
    omega = (u2 - u1) / (2.0 * params.b)
    step = duration
    captured = False
    d0 = math.hypot(xe - xp, ye - yp)
    if d0 - (abs(nu) + math.hypot(vx, vy)) * step <= params.l * (1.0 + 1e-9):
        tc = float(
            kin.first_capture_time(np.array(pose), nu, omega, np.array(evader), np.array([vx, vy]), step, params.l)
        )
        if math.isfinite(tc):
            step = tc
            captured = True
    new_pose = kin.ddr_pose_after_floats(xp, yp, th, nu, omega, step)
    return new_pose, (xe + vx * step, ye + vy * step), (vx, vy), step, captured


def world_to_reduced_floats(pose: tuple[float, float, float], evader: tuple[float, float]) -> tuple[float, float]:
    """Eq. 1 on plain floats (see `kin.world_to_reduced`)."""
    dx, dy = evader[0] - pose[0], evader[1] - pose[1]
    s, c = math.sin(pose[2]), math.cos(pose[2])
    return dx * s - dy * c, dx * c + dy * s


# --- the game engine ------------------------------------------------------------------------------------


class PursuitGame:
    """One game's state and observations; the engine behind every env of this package.

    Randomness: one Generator `rng`, (re)seeded by `reset(seed)`. Each episode spawns three children, in
    `simulate`'s order, for the pursuer policy, the evader policy and the camera noise; a random start is
    then drawn from `rng` itself (r uniform over the annulus area, r in [1.05 l, start_radius_max], any
    bearing). So a fixed start and the same seed give `simulate(..., seed=seed)`'s episode.
    """

    def __init__(
        self,
        *,
        pursuer_obs: str = "image",
        camera: str | Camera = "conventional",
        evader_body: str = "velocity",
        noise: ImageNoise | None = None,
        pattern: MarkerPattern | None = None,
        params: GameParams | None = None,
        dt: float = 0.01,
        max_time: float = 20.0,
        start: Any = None,
        start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX,
        max_cycles: int | None = None,
        shaping: float = 0.0,
        keep_trails: bool = False,
    ) -> None:
        self.params = params if params is not None else GameParams()
        if not isinstance(self.params, GameParams):
            raise ValueError(f"params must be a GameParams, got {params!r}")
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
        if (
            isinstance(max_time, bool)
            or not isinstance(max_time, (int, float))
            or not (math.isfinite(max_time) and max_time > 0)
        ):
            raise ValueError(f"max_time must be positive and finite, got {max_time!r}")
        if pursuer_obs not in sp.PURSUER_OBS_KINDS:
            raise ValueError(f"pursuer_obs must be one of {sp.PURSUER_OBS_KINDS}, got {pursuer_obs!r}")
        if evader_body not in EVADER_BODY_MODES:
            raise ValueError(f"evader_body must be one of {EVADER_BODY_MODES}, got {evader_body!r}")
        if noise is not None and not isinstance(noise, ImageNoise):
            raise ValueError(f"noise must be an ImageNoise or None, got {noise!r}")
        if max_cycles is not None and (isinstance(max_cycles, bool) or int(max_cycles) != max_cycles or max_cycles < 1):
            raise ValueError(f"max_cycles must be a positive integer or None, got {max_cycles!r}")
        if not (math.isfinite(shaping) and shaping >= 0):
            raise ValueError(f"shaping must be a non-negative finite weight, got {shaping!r}")
        r_min = sp.START_RADIUS_FACTOR * self.params.l
        if not (math.isfinite(start_radius_max) and start_radius_max > r_min):
            raise ValueError(
                f"start_radius_max must exceed {sp.START_RADIUS_FACTOR} l = {r_min}, got {start_radius_max!r}"
            )
        self.pursuer_obs = pursuer_obs
        self.camera = make_camera(camera)
        self.pattern = pattern if pattern is not None else MarkerPattern()
        self.noise = noise
        self.sensor = MarkerSensor(self.camera, self.pattern, noise)
        self.evader_body = evader_body
        self.dt = float(dt)
        self.max_time = float(max_time)
        self.start = None if start is None else parse_start(start, self.params)
        self.start_radius_min = r_min
        self.start_radius_max = float(start_radius_max)
        if self.start is not None:
            self.start_radius_max = max(self.start_radius_max, float(np.hypot(*self.start)))
        self.max_cycles = None if max_cycles is None else int(max_cycles)
        self.shaping = float(shaping)
        self.n_max = int(np.ceil(self.max_time / self.dt - 1e-9))
        self.region_constants = sp.RegionConstants.of(self.params)
        self.detector = MarkerDetector.from_pattern(self.pattern)
        self.keep_trails = keep_trails
        self.rng: np.random.Generator | None = None
        self.started = False
        self.done = True

    # -- spaces

    def pursuer_observation_space(self) -> spaces.Box:
        if self.pursuer_obs == "image":
            return sp.image_space(self.camera)
        if self.pursuer_obs == "bearings":
            return sp.bearings_space(self.pattern.n_markers)
        return sp.pursuer_state_space(self.params, self.max_time, self.start_radius_max)

    def evader_observation_space(self) -> spaces.Box:
        return sp.evader_observation_space(self.params, self.max_time, self.start_radius_max)

    # -- episode

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        """Start an episode (see the class docstring for the RNG); options may hold "start": (x, y)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        elif self.rng is None:
            self.rng = np.random.default_rng()
        self.p_rng, self.e_rng, self.s_rng = self.rng.spawn(3)
        start = None if options is None else options.get("start")
        if start is not None:
            q0 = parse_start(start, self.params)
            if np.hypot(*q0) > self.start_radius_max:
                raise ValueError(
                    f"options['start'] {tuple(q0)} lies beyond start_radius_max = {self.start_radius_max} m, "
                    "outside the observation space; construct the env with a larger start_radius_max"
                )
        elif self.start is not None:
            q0 = self.start
        else:
            r0, r1 = self.start_radius_min, self.start_radius_max
            r = math.sqrt(self.rng.uniform(r0 * r0, r1 * r1))
            phi = self.rng.uniform(-math.pi, math.pi)
            q0 = np.array([r * math.sin(phi), r * math.cos(phi)])
        # simulate's initial condition: pursuer at the origin facing +y, the evader's body facing it.
        self.pose = (0.0, 0.0, math.pi / 2)
        self.evader = (float(q0[0]), float(q0[1]))
        self.heading = math.atan2(-self.evader[1], -self.evader[0])
        self.q = world_to_reduced_floats(self.pose, self.evader)
        self.region = sp.region_code(*self.q, self.region_constants)
        self.t = 0.0
        self.k = 0
        self.last_u = (0.0, 0.0)
        self.last_v = (0.0, 0.0)
        self.captured = False
        self.capture_time = math.nan
        self.truncated = False
        self.started = True
        self.done = False
        self.image: np.ndarray | None = None
        self.tracker = MarkerTracker(self.detector) if self.pursuer_obs == "bearings" else None
        self.trail_pursuer: deque[tuple[float, float]] = deque([self.pose[:2]], maxlen=TRAIL_LENGTH)
        self.trail_evader: deque[tuple[float, float]] = deque([self.evader], maxlen=TRAIL_LENGTH)

    def check_can_step(self) -> None:
        if not self.started:
            raise EpisodeEndedError("step() called before reset(): call reset() first")
        if self.done:
            how = f"captured at t = {self.capture_time:.6g} s" if self.captured else f"truncated at t = {self.t:.6g} s"
            raise EpisodeEndedError(f"step() called after the episode ended ({how}); call reset() to start a new one")

    def step(self, wheel_speeds: np.ndarray, velocity_reduced: np.ndarray) -> float:
        """Advance by one step (validated inputs); returns the time taken (dt, less at capture or the time limit)."""
        u = wheel_speeds.tolist()
        v = velocity_reduced.tolist()
        duration = min(self.dt, self.max_time - self.t)
        pose, evader, v_world, step, captured = zoh_step(self.pose, self.evader, u, v, duration, self.params)
        self.heading = next_body_heading(self.evader_body, self.heading, v_world, pose, evader)
        self.pose, self.evader = pose, evader
        self.t += step
        self.k += 1
        self.last_u = (u[0], u[1])
        self.last_v = (v[0], v[1])
        self.q = world_to_reduced_floats(pose, evader)
        self.region = sp.region_code(self.q[0], self.q[1], self.region_constants)
        if captured:
            # The step stopped at the crossing d = l; round-off may leave r a hair above l.
            self.region = partition.REGION_CAPTURED
            self.captured = True
            self.capture_time = self.t
        elif self.k >= self.n_max or (self.max_cycles is not None and self.k >= self.max_cycles):
            self.truncated = True
        self.done = self.captured or self.truncated
        if self.keep_trails:
            self.trail_pursuer.append(pose[:2])
            self.trail_evader.append(evader)
        return step

    # -- observations

    def pursuer_observation(self) -> np.ndarray:
        """The pursuer's observation of kind `pursuer_obs`, a fresh array."""
        if self.pursuer_obs == "state":
            return np.array(self.q, dtype=np.float32)
        self.image = self.sensor.render(self.pose, self.evader, self.heading, self.s_rng)
        if self.pursuer_obs == "image":
            return self.image
        return sp.bearings_observation(self.camera, self.tracker.update(self.image))

    def evader_vector(self) -> np.ndarray:
        """The evader's observation vector (`spaces.EVADER_OBS_FIELDS`)."""
        x, y = self.q
        return sp.evader_vector_from_values(x, y, *self.last_u, self.t, self.region, self.params, self.max_time)

    def evader_policy_observation(self) -> dict[str, Any]:
        """The dict a scripted evader policy acts on (`simulate.evader_observation`)."""
        return evader_observation(np.array(self.pose), np.array(self.evader), self.t, np.array(self.last_u), self.dt)

    def info(self) -> dict[str, Any]:
        """Per-step info: the true reduced state (float64), the region name, the time; at the end the outcome."""
        out: dict[str, Any] = {
            "reduced_state": np.array(self.q),
            "region": partition.REGION_NAMES[self.region],
            "time": self.t,
        }
        if self.done:
            out["captured"] = self.captured
            out["capture_time"] = self.capture_time
        return out

    def distance(self) -> float:
        return math.hypot(*self.q)

    def render_frame(self, render_partition: bool = True) -> np.ndarray:
        """The rgb_array world view (see `world_view.render_world`)."""
        from pursuit_env.envs.world_view import render_world

        image = self.image
        if image is None:
            # No camera image this step (state observations): a noise-free one, so that rendering
            # never draws from the env's RNG.
            image = MarkerSensor(self.camera, self.pattern, None).render(self.pose, self.evader, self.heading, None)
        return render_world(
            params=self.params,
            pursuer_pose=self.pose,
            evader_position=self.evader,
            evader_heading=self.heading,
            pattern=self.pattern,
            camera=self.camera,
            trail_pursuer=self.trail_pursuer,
            trail_evader=self.trail_evader,
            camera_image=image,
            time=self.t,
            region=partition.REGION_NAMES[self.region],
            captured=self.captured,
            render_partition=render_partition,
        )


class HumanWindow:
    """cv2.imshow where a display and a GUI-enabled OpenCV exist; otherwise one clear warning, then nothing."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.available: bool | None = None

    def show(self, frame_rgb: np.ndarray) -> None:
        import cv2

        if self.available is None:
            has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or os.name == "nt"
            self.available = has_display
            if has_display:
                try:
                    cv2.namedWindow(self.title, cv2.WINDOW_AUTOSIZE)
                except cv2.error:
                    self.available = False
            if not self.available:
                warnings.warn(
                    "render_mode='human' needs a display and a GUI build of OpenCV (opencv-python, not "
                    "-headless); none found, so frames are not shown. Use render_mode='rgb_array' to get them.",
                    stacklevel=3,
                )
        if self.available:
            cv2.imshow(self.title, frame_rgb[:, :, ::-1])
            cv2.waitKey(1)

    def close(self) -> None:
        if self.available:
            import cv2

            with contextlib.suppress(cv2.error):
                cv2.destroyWindow(self.title)
        self.available = None


def check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be None or one of {RENDER_MODES}, got {render_mode!r}")


# --- the PettingZoo env ------------------------------------------------------------------------------


class GameRendering:
    """``render()`` and ``close()`` shared by the parallel and the single-agent envs (they hold ``game``,
    ``render_mode``, ``render_partition`` and ``_window``)."""

    game: PursuitGame
    render_mode: str | None
    render_partition: bool
    _window: HumanWindow | None

    def _warn(self, message: str) -> None:
        warnings.warn(message, stacklevel=3)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            self._warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if not self.game.started:
            raise EpisodeEndedError("render() called before reset()")
        frame = self.game.render_frame(self.render_partition)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            self._window = HumanWindow("pursuit-env")
        self._window.show(frame)
        return None

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None


class PursuitEvasionEnv(GameRendering, ParallelEnv):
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
      disc; it is held constant in the world frame over the step.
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
    * `evader_0`: `Box((9,), float32)` with fields `spaces.EVADER_OBS_FIELDS`: x, y, r, sin(phi), cos(phi)
      (Eqs. 1, 4), the pursuer's last nu/Vp and omega/(Vp/b) (Eq. 3), 1.0 if the state is in R_R
      (Theorem 1) else 0.0, and the elapsed time / max_time. `spaces.evader_observation_vector` computes it
      from `simulate`'s evader dict.
    R = start_radius_max + (Vp + Ve) max_time bounds the distance, so observations never leave their Box.

    ## Rewards
    Zero-sum and time-based: the evader gets the time survived in the step (dt; the exact time until
    capture on the capturing step; the remainder on the last step before max_time), the pursuer its
    negative. With `shaping` = w > 0 both also get the potential-based term +-w (r' - r)/Vp (evader +).

    ## Starting State
    The pursuer at the world origin facing +y, so world and reduced coordinates agree at t = 0. The evader at
    `start` = (x, y), or (default) at a random reduced state with r uniform over the annulus area
    1.05 l <= r <= start_radius_max and any bearing, drawn from the env's RNG; `reset(options={"start":
    (x, y)})` overrides it for one episode. The evader's body faces the pursuer.

    ## Episode End
    Termination: capture (distance <= l). Truncation: t reaches max_time, or `max_cycles` steps if given.
    Both agents end together and leave `agents`.

    ## Info
    Every step, per agent: `reduced_state` (float64 (x, y)), `region` ("R_S", "R_R" or "captured"),
    `time`; at the end also `captured` and `capture_time` (the exact time, NaN when truncated).

    ## Arguments
    `pursuer_obs` ("image" | "state" | "bearings"), `camera` ("conventional" (65 deg half-FOV > S) |
    "conventional-narrow" (40 deg < S) | "omnidirectional" | a camera instance), `evader_body` ("velocity"
    | "fixed" | "facing": how the marker pattern turns), `noise` (`ImageNoise`: pixel noise, blur and
    dropped markers, drawn from the env's RNG), `pattern` (`MarkerPattern`), `params` (`GameParams`), `dt`,
    `max_time`, `start`, `start_radius_max` (5 m), `max_cycles`, `shaping`, `render_mode` (None |
    "rgb_array" | "human"), `render_partition` (draw the partition in the pursuer's frame).

    ## Determinism
    One np.random.Generator per env, seeded by `reset(seed=...)`; the same seed and actions give the same
    episode bit for bit, images included.

    ## Version History
    * v0: initial version.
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
        shaping: float = 0.0,
        render_partition: bool = True,
    ) -> None:
        check_render_mode(render_mode)
        self.game = PursuitGame(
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
        )
        self.render_mode = render_mode
        self.render_partition = bool(render_partition)
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.game.dt))}
        self.possible_agents = list(sp.AGENTS)
        self.agents: list[str] = []
        self._obs_spaces = {
            sp.PURSUER: self.game.pursuer_observation_space(),
            sp.EVADER: self.game.evader_observation_space(),
        }
        self._act_spaces = {sp.PURSUER: sp.pursuer_action_space(self.game.params), sp.EVADER: sp.evader_action_space()}
        self.observation_spaces = dict(self._obs_spaces)
        self.action_spaces = dict(self._act_spaces)
        self.state_space = self._obs_spaces[sp.EVADER]
        self._window: HumanWindow | None = None

    @property
    def params(self) -> GameParams:
        return self.game.params

    @property
    def max_cycles(self) -> int | None:
        return self.game.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int | None) -> None:
        # PettingZoo's parallel_api_test assigns this attribute.
        if value is not None and (isinstance(value, bool) or int(value) != value or value < 1):
            raise ValueError(f"max_cycles must be a positive integer or None, got {value!r}")
        self.game.max_cycles = None if value is None else int(value)

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        self.game.reset(seed, options)
        self.agents = list(self.possible_agents)
        obs = {sp.PURSUER: self.game.pursuer_observation(), sp.EVADER: self.game.evader_vector()}
        infos = {sp.PURSUER: self.game.info(), sp.EVADER: self.game.info()}
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        game = self.game
        game.check_can_step()
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict keyed by agent, got {type(actions).__name__}")
        if len(actions) != 2 or sp.PURSUER not in actions or sp.EVADER not in actions:
            missing = [a for a in self.agents if a not in actions]
            extra = [a for a in actions if a not in self.agents]
            raise ValueError(f"actions must hold exactly {self.agents}; missing {missing}, unknown {extra}")
        u = validate_wheel_speeds(actions[sp.PURSUER], game.params, sp.PURSUER)
        v = sp.evader_action_to_velocity(actions[sp.EVADER], game.params, sp.EVADER)
        r_before = game.distance() if game.shaping else 0.0
        reward = game.step(u, v)
        if game.shaping:
            reward += game.shaping * (game.distance() - r_before) / game.params.v_pursuer
        obs = {sp.PURSUER: game.pursuer_observation(), sp.EVADER: game.evader_vector()}
        rewards = {sp.PURSUER: -reward, sp.EVADER: reward}
        term, trunc = game.captured, game.truncated
        terminations = {sp.PURSUER: term, sp.EVADER: term}
        truncations = {sp.PURSUER: trunc, sp.EVADER: trunc}
        infos = {sp.PURSUER: game.info(), sp.EVADER: game.info()}
        if game.done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state for centralized critics: the evader's observation vector (the full reduced state)."""
        if not self.game.started:
            raise EpisodeEndedError("state() called before reset()")
        return self.game.evader_vector()

    def policy_observation(self, agent: str) -> Any:
        """What a scripted policy of `policies/` acts on: the evader's dict, or the pursuer's observation
        (the float64 reduced state for "state", the last image or bearings otherwise)."""
        if not self.game.started:
            raise EpisodeEndedError("policy_observation() called before reset()")
        if agent == sp.EVADER:
            return self.game.evader_policy_observation()
        if agent == sp.PURSUER:
            return np.array(self.game.q) if self.game.pursuer_obs == "state" else self.game.image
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
