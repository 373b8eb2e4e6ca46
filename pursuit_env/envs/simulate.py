"""The game simulator: one game between two policies in the world (`envs.world.PursuitWorld`).

The world is the envs' world, with its engine (`pursuit_env.game.engine.Game`) and its sensing (the camera that
renders, its noise, the frame stream, the odometry readings, Algorithm 1's initialization views): `simulate`
drives it exactly as `EvaderEnv` and `PursuerEnv` do, so a fixed start and a seed give the same episode in all.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pursuit_env.cameras import Camera, ImageNoise, MarkerPattern
from pursuit_env.cameras.strip import StripCamera
from pursuit_env.envs.world import POLICY_OBS_KINDS, PursuitWorld, evader_controls, resolve_evader_body
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.engine import validate_wheel_speeds
from pursuit_env.params import GameParams
from pursuit_env.sensing import Sensing


@dataclass
class Episode:
    """One game: ``captured``, ``capture_time`` (exact crossing time, NaN if not captured) and per-step
    arrays. Arrays of states have T+1 rows (t_0 ... t_T), arrays of controls T rows (``wheel_speeds``: the
    pursuer's commands; with wheel slip the wheels turned a little less)."""

    captured: bool
    capture_time: float
    time: np.ndarray
    pursuer_pose: np.ndarray
    evader_position: np.ndarray
    evader_heading: np.ndarray
    reduced_state: np.ndarray
    region: np.ndarray
    wheel_speeds: np.ndarray
    evader_velocity: np.ndarray
    params: GameParams
    dt: float
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.time[-1])

    @property
    def distance(self) -> np.ndarray:
        return np.hypot(self.reduced_state[:, 0], self.reduced_state[:, 1])


def simulate(
    pursuer: Any,
    evader: Any,
    start: Any,
    *,
    params: GameParams | None = None,
    dt: float = 0.01,
    max_time: float = 20.0,
    seed: int | None = None,
    sensing: str | Sensing = "ideal",
    noise: ImageNoise | None = None,
    camera: str | Camera | None = None,
    pattern: MarkerPattern | None = None,
    evader_body: str | None = None,
    strip: StripCamera | None = None,
) -> Episode:
    """Play one game and return its ``Episode``.

    ``start = (x, y)`` is the evader's reduced-space position at t = 0 with the pursuer at the world origin
    facing +y, so world and reduced coordinates agree at t = 0. The evader's body initially faces the pursuer.
    The pursuer receives what its ``observation_kind`` asks for ("state": the reduced state; "image": the
    camera frame; "bearings"; "strip": the one-row image of ``strip``, default the pursuer's own ``strip``;
    "visual": a `VisualObservation`), rendered by the world's camera (``camera``,
    default the pursuer's own ``camera`` model, else the conventional preset) under ``sensing`` (a preset
    name or a `Sensing`; ``noise`` overrides its image noise). A pursuer with ``receive_initialization``
    gets Algorithm 1's initialization views from the world after its reset. ``evader_body`` (how the evader's
    body and its markers turn, `engine.EVADER_BODY_MODES`) defaults to the evader's own ``evader_body``
    attribute, else "velocity"; an explicit mode wins, except that one other than "controlled" for an evader
    that declares "controlled" (it turns its body by its action) raises ValueError.
    """
    params = params or GameParams()
    evader_body = resolve_evader_body(evader, evader_body)
    kind = getattr(pursuer, "observation_kind", "state")
    if kind not in POLICY_OBS_KINDS:
        raise ValueError(f"pursuer.observation_kind must be one of {POLICY_OBS_KINDS}, got {kind!r}")
    if camera is None:
        camera = getattr(pursuer, "camera", None) or "conventional"
    if strip is None:
        strip = getattr(pursuer, "strip", None)
    world = PursuitWorld(
        strip=strip,
        pursuer_obs=kind,
        camera=camera,
        evader_body=evader_body,
        noise=noise,
        pattern=pattern,
        params=params,
        dt=dt,
        max_time=max_time,
        start=start,
        sensing=sensing,
    )
    world.reset(seed)
    dt = world.dt
    pursuer.reset(params, world.p_rng, dt)
    evader.reset(params, world.e_rng, dt)
    world.initialize_pursuer(pursuer)
    times, poses, evs, heads = [world.t], [world.pose], [world.evader], [world.heading]
    us: list[np.ndarray] = []
    vs: list[tuple[float, float]] = []
    while not world.done:
        u = validate_wheel_speeds(pursuer.act(world.policy_observation()), params)
        v_red, rate = evader_controls(evader.act(world.evader_policy_observation()), params, world.controlled_body)
        world.step(u, v_red, rate)
        times.append(world.t)
        poses.append(world.pose)
        evs.append(world.evader)
        heads.append(world.heading)
        us.append(u)
        vs.append(world.last_v_world)
    poses_a, evs_a = np.array(poses), np.array(evs)
    reduced = kin.world_to_reduced(poses_a, evs_a)
    region = partition.classify(reduced, params)
    if world.captured:
        region[-1] = partition.REGION_CAPTURED  # the crossing d = l; round-off may leave r a hair above l
    extras: dict[str, Any] = {"sensing": world.sensing}
    record = getattr(pursuer, "episode_record", None)
    if callable(record):
        extras["pursuer"] = record()
    return Episode(
        captured=world.captured,
        capture_time=world.capture_time,
        time=np.array(times),
        pursuer_pose=poses_a,
        evader_position=evs_a,
        evader_heading=np.array(heads),
        reduced_state=reduced,
        region=region,
        wheel_speeds=np.array(us).reshape(-1, 2),
        evader_velocity=np.array(vs).reshape(-1, 2),
        params=params,
        dt=dt,
        extras=extras,
    )


__all__ = ["Episode", "simulate"]
