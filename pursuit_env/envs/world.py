"""The world of the envs: the one game engine plus what the players sense (Secs. 2-5).

`PursuitWorld` is a `pursuit_env.game.engine.Game` (the exact zero-order-hold step) with the env's randomness,
its random starts, the pursuer's camera and odometry under the world's `Sensing`, and the observations of both
players. `simulate`, the parallel env and the single-agent envs drive it. The world owns the sensing: its camera
renders every frame (with its noise, occlusion, scene, distortion, blur), delivers it with its latency and
drops, reads the pursuer's wheel odometry, and takes Algorithm 1's initialization views for a visual pursuer.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from pursuit_env.cameras import Camera, ImageNoise, MarkerPattern, MarkerSensor, make_camera
from pursuit_env.cameras.strip import StripCamera, render_strip
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.shaping import Shaping
from pursuit_env.game import partition
from pursuit_env.game.engine import (
    MAX_BODY_RATE,
    Game,
    check_evader_body,
    check_time_step,
    evader_observation,
    parse_start,
    real_array,
    validate_evader_velocity,
)
from pursuit_env.params import GameParams
from pursuit_env.sensing import FrameStream, Odometry, Perception, Sensing, VisualObservation, world_camera
from pursuit_env.sensing.observation import InitializationViews
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker

POLICY_OBS_KINDS = (*sp.PURSUER_OBS_KINDS, "visual")
"""What a pursuer *policy* may ask for (its ``observation_kind``): the envs' kinds, or "visual", a
`VisualObservation` (the frame, the odometry reading, the paper's point features)."""

TRAIL_LENGTH = 2000
"""Number of past positions drawn as trails by the world view."""


class EpisodeEndedError(ResetNeeded, RuntimeError):
    """step() was called before reset() or after the episode ended (capture or time limit)."""


def evader_controls(action: Any, params: GameParams, controlled: bool, who: str = "evader") -> tuple[np.ndarray, float]:
    """An evader policy's action: a reduced-frame velocity (2,), or with a controlled body (3,) velocity and
    body turn rate (rad/s, clipped to `MAX_BODY_RATE`); a 2-vector leaves a controlled body still."""
    a = real_array(action, who, "action")
    if controlled and a.shape == (3,):
        rate = float(a[2])
        if not np.isfinite(rate):
            raise ValueError(f"{who}: the body rate must be finite, got {rate!r}")
        return validate_evader_velocity(a[:2], params, who), min(max(rate, -MAX_BODY_RATE), MAX_BODY_RATE)
    return validate_evader_velocity(a, params, who), 0.0


def resolve_evader_body(evader: Any, evader_body: str | None) -> str:
    """The body mode of a game with the evader policy ``evader``: ``evader_body`` if given, else the evader's own
    ``evader_body`` attribute, else "velocity". An evader that declares "controlled" (it turns its body by its
    action: the sensing adversaries, a model trained on Evader-v1) refuses any other mode, naming itself."""
    declared = getattr(evader, "evader_body", None)
    if evader_body is None:
        return check_evader_body(declared if declared is not None else "velocity")
    if declared == "controlled" and evader_body != "controlled":
        raise ValueError(
            f"evader {evader!r} turns its body by its action and needs evader_body='controlled', got {evader_body!r}"
        )
    return check_evader_body(evader_body)


class PursuitWorld(Game):
    """One game of the engine with the env's RNG, random starts, camera and observations.

    Randomness: one Generator `rng`, (re)seeded by `reset(seed)`. Each episode spawns three children, in
    `simulate`'s order, for the pursuer policy, the evader policy and the camera noise (`s_rng`); a random
    start is then drawn from `rng` itself (r uniform over the annulus area, r in [1.05 l, start_radius_max], any
    bearing). The sensing's other draws (the initialization views, the scene, dropped frames, odometry) come
    from children of `s_rng`, which leave its own stream as it was. So a fixed start and the same seed give
    `simulate(..., seed=seed)`'s episode.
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
        shaping: float | str = 0.0,
        keep_trails: bool = False,
        sensing: str | Sensing = "ideal",
        strip: StripCamera | None = None,
    ) -> None:
        params = params if params is not None else GameParams()
        if not isinstance(params, GameParams):
            raise ValueError(f"params must be a GameParams, got {params!r}")
        dt, max_time = check_time_step(dt, max_time)
        if pursuer_obs not in POLICY_OBS_KINDS:
            raise ValueError(f"pursuer_obs must be one of {sp.PURSUER_OBS_KINDS}, got {pursuer_obs!r}")
        check_evader_body(evader_body)
        if noise is not None and not isinstance(noise, ImageNoise):
            raise ValueError(f"noise must be an ImageNoise or None, got {noise!r}")
        if max_cycles is not None and (isinstance(max_cycles, bool) or int(max_cycles) != max_cycles or max_cycles < 1):
            raise ValueError(f"max_cycles must be a positive integer or None, got {max_cycles!r}")
        r_min = sp.START_RADIUS_FACTOR * params.l
        if not (math.isfinite(start_radius_max) and start_radius_max > r_min):
            raise ValueError(
                f"start_radius_max must exceed {sp.START_RADIUS_FACTOR} l = {r_min}, got {start_radius_max!r}"
            )
        super().__init__(params, dt, max_time, evader_body, None if max_cycles is None else int(max_cycles))
        self.pursuer_obs = pursuer_obs
        self.sensing = Sensing.of(sensing)
        if noise is not None:  # the env's noise= wins over the preset's
            from dataclasses import replace

            self.sensing = replace(self.sensing, noise=noise)
        self.noise = self.sensing.noise
        self.camera = world_camera(make_camera(camera), self.sensing)
        if strip is not None and not isinstance(strip, StripCamera):
            raise ValueError(f"strip must be a StripCamera or None, got {strip!r}")
        self.strip = strip if strip is not None else StripCamera()
        self.pattern = pattern if pattern is not None else self.sensing_pattern()
        self.controlled_body = evader_body == "controlled"
        self.start = None if start is None else parse_start(start, self.params)
        self.start_radius_min = r_min
        self.start_radius_max = float(start_radius_max)
        if self.start is not None:
            self.start_radius_max = max(self.start_radius_max, float(np.hypot(*self.start)))
        self.shaping = Shaping.of(shaping, self.params)
        self.detector = MarkerDetector.from_pattern(self.pattern)
        self.keep_trails = keep_trails
        self.rng: np.random.Generator | None = None

    @property
    def max_cycles(self) -> int | None:
        return self.max_steps

    @max_cycles.setter
    def max_cycles(self, value: int | None) -> None:
        self.max_steps = value

    def sensing_pattern(self) -> MarkerPattern:
        """The marker pattern the sensing asks for: the paper's single target, or ``targets`` copies around a body
        as wide as the paper's target (`MarkerPattern.ring`; docs/occlusion.md)."""
        if self.sensing.targets == 1:
            return MarkerPattern()
        return MarkerPattern.ring(self.sensing.targets, body_radius=MarkerPattern().body_radius)

    # -- spaces

    def pursuer_observation_space(self) -> spaces.Box:
        if self.pursuer_obs == "image":
            return sp.image_space(self.camera)
        if self.pursuer_obs == "bearings":
            return sp.bearings_space(self.pattern.n_markers)
        if self.pursuer_obs == "strip":
            return sp.strip_space(self.strip)
        return sp.pursuer_state_space(self.params, self.max_time, self.start_radius_max)

    def evader_observation_space(self) -> spaces.Box:
        return sp.evader_observation_space(self.params, self.max_time, self.start_radius_max, self.controlled_body)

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
        self.reset_state(q0)
        aux_rng, scene_rng, stream_rng, odometry_rng = self.s_rng.spawn(4)
        self.perception = Perception(
            self.camera, self.pattern, self.sensing, scene_rng, reuse=getattr(self, "perception", None)
        )
        self._aux_rng = aux_rng
        self.stream: FrameStream[tuple[np.ndarray, np.ndarray | None, float]] = FrameStream(
            self.sensing.latency_frames, self.sensing.frame_drop_probability, stream_rng
        )
        self.odometry = Odometry(self.sensing.odometry, odometry_rng)
        self.odometry_reading: tuple[float, float] | None = None
        self.image: np.ndarray | None = None
        self.delivered: tuple[np.ndarray, np.ndarray | None, float] | None = None
        self.tracker = MarkerTracker(self.detector) if self.pursuer_obs == "bearings" else None
        self.trail_pursuer: deque[tuple[float, float]] = deque([self.pose[:2]], maxlen=TRAIL_LENGTH)
        self.trail_evader: deque[tuple[float, float]] = deque([self.evader], maxlen=TRAIL_LENGTH)

    def check_can_step(self) -> None:
        if not self.started:
            raise EpisodeEndedError("step() called before reset(): call reset() first")
        if self.done:
            how = f"captured at t = {self.capture_time:.6g} s" if self.captured else f"truncated at t = {self.t:.6g} s"
            raise EpisodeEndedError(f"step() called after the episode ended ({how}); call reset() to start a new one")

    def step(self, wheel_speeds: np.ndarray, velocity_reduced: np.ndarray, body_rate: float = 0.0) -> float:
        """Advance by one step (validated inputs); returns the time taken (dt, less at capture or the time limit).

        The wheels turn as commanded up to the sensing's slip (the game steps with the true wheel speeds); the
        encoders' reading is kept for the pursuer (`odometry_reading`). ``body_rate`` (rad/s) turns the evader's
        body in "controlled" mode."""
        true, self.odometry_reading = self.odometry.wheels(wheel_speeds.tolist())
        step = self.advance(true, velocity_reduced.tolist(), body_rate)
        if self.keep_trails:
            self.trail_pursuer.append(self.pose[:2])
            self.trail_evader.append(self.evader)
        return step

    def shaping_term(self) -> float:
        """The current state's term of the shaping potential (0 without shaping)."""
        return self.shaping.state_term(self.q[0], self.q[1], self.params) if self.shaping.active else 0.0

    def evader_reward(self, step: float, before: float) -> float:
        """The evader's reward for a step that took ``step`` s: the time survived plus the optional
        potential-based shaping Phi(s') - Phi(s) (`envs.shaping`; the pursuer gets its negative);
        ``before`` is `shaping_term` of the state before the step."""
        if self.shaping.active:
            step += self.shaping.bonus(before, self.shaping_term(), self.params)
        return step

    # -- observations

    def capture(self) -> tuple[np.ndarray, np.ndarray | None, float] | None:
        """The camera captures this step's frame; returns what reaches the pursuer now (the frame of
        ``latency_frames`` steps ago, its point features and capture time), or None when it is dropped."""
        omega = (self.last_u[1] - self.last_u[0]) / (2.0 * self.params.b)
        frame = self.perception.render(self.pose, self.evader, self.heading, self.s_rng, omega)
        features = (
            self.perception.features(self.pose, self.evader, self.heading, self.s_rng)
            if self.sensing.exact_features
            else None
        )
        delivered = self.stream.push((frame, features, self.t))
        if delivered is not None:
            self.delivered = delivered
        return delivered

    def capture_strip(self) -> np.ndarray:
        """The one-row camera's frame (`cameras.strip`) that reaches the pursuer now: this step's, rendered from
        the geometry with the sensing's self-occlusion, through the sensing's latency and dropped frames (a
        dropped frame repeats the last one that arrived). The strip has no scene: only the markers."""
        visible = self.perception.visible(np.array(self.pose), np.array(self.evader), self.heading)
        frame = render_strip(
            self.strip,
            self.pattern,
            np.array([self.q]),
            np.array([self.heading - self.pose[2]]),
            self.s_rng,
            None if visible is None else visible[None],
        )[0]
        delivered = self.stream.push((frame, None, self.t))
        if delivered is not None:
            self.delivered = delivered
        return self.delivered[0].copy()

    def pursuer_observation(self) -> Any:
        """The pursuer's observation of kind `pursuer_obs`: a fresh array, or a `VisualObservation` ("visual").

        For the image and bearings kinds a dropped frame repeats the last frame that arrived."""
        if self.pursuer_obs == "state":
            return np.array(self.q, dtype=np.float32)
        if self.pursuer_obs == "strip":
            return self.capture_strip()
        delivered = self.capture()
        if self.pursuer_obs == "visual":
            image, features, frame_time = delivered if delivered is not None else (None, None, self.t)
            self.image = image if image is not None else self.image
            return VisualObservation(image, self.odometry_reading, features, frame_time)
        self.image = self.delivered[0]
        if self.pursuer_obs == "image":
            return self.image
        return sp.bearings_observation(self.camera, self.tracker.update(self.image))

    def initialization_views(self) -> InitializationViews:
        """Algorithm 1's initialization views with the world's camera, for a visual pursuer at reset."""
        return self.perception.initialization_views(self._aux_rng)

    def initialize_pursuer(self, pursuer: Any) -> None:
        """Hand an image pursuer Algorithm 1's initialization views, right after its reset (if it takes them)."""
        receive = getattr(pursuer, "receive_initialization", None)
        if callable(receive) and self.pursuer_obs in ("image", "visual"):
            receive(self.initialization_views())

    def policy_observation(self) -> Any:
        """What a pursuer *policy* acts on: the float64 reduced state ("state"), else `pursuer_observation`."""
        if self.pursuer_obs == "state":
            return np.array(self.q)
        return self.pursuer_observation()

    def evader_vector(self) -> np.ndarray:
        """The evader's observation vector (`spaces.EVADER_OBS_FIELDS`, + `EVADER_BODY_OBS_FIELDS` if controlled)."""
        x, y = self.q
        vec = sp.evader_vector_from_values(x, y, *self.last_u, self.t, self.region, self.params, self.max_time)
        if not self.controlled_body:
            return vec
        return np.append(vec, np.array(sp.body_relative_heading(self.pose, self.evader, self.heading), np.float32))

    def evader_policy_observation(self) -> dict[str, Any]:
        """The dict a scripted evader policy acts on (`engine.evader_observation`, and its body heading)."""
        obs = evader_observation(np.array(self.pose), np.array(self.evader), self.t, np.array(self.last_u), self.dt)
        obs["body_heading"] = self.heading
        return obs

    def info(self) -> dict[str, Any]:
        """Per-step info with one fixed schema from reset to the end (`spaces.INFO_FIELDS`), fresh each call.

        `reduced_state` (float64 (2,)), `region` (np.int8 code of `partition`; names `spaces.REGION_NAMES`),
        `time` (float), `captured` (bool) and `capture_time` (float, +inf until capture: never NaN, which
        compares unequal to itself and so fails the seed checks of Gymnasium and PettingZoo): the same keys
        and dtypes every step, so that wrappers inferring an info spec from the first reset (TorchRL) keep it.
        """
        return {
            "reduced_state": np.array(self.q, dtype=np.float64),
            "region": np.int8(self.region),
            "time": float(self.t),
            "captured": bool(self.captured),
            "capture_time": float(self.capture_time) if self.captured else math.inf,
        }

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
