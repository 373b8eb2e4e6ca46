"""The game simulator: one game between two policies, driven on the engine of `pursuit_env.game.engine`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.engine import (
    Game,
    evader_observation,
    parse_start,
    validate_evader_velocity,
    validate_wheel_speeds,
)
from pursuit_env.params import GameParams


class ImageSensor(Protocol):
    """Anything that renders the pursuer's camera image of the evader (see pursuit_env.cameras)."""

    def render(
        self,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        rng: np.random.Generator,
    ) -> np.ndarray: ...


@dataclass
class Episode:
    """One game: ``captured``, ``capture_time`` (exact crossing time, NaN if not captured) and per-step
    arrays. Arrays of states have T+1 rows (t_0 ... t_T), arrays of controls T rows."""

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
    sensor: ImageSensor | None = None,
    evader_body: str = "velocity",
) -> Episode:
    """Play one game and return its ``Episode``.

    ``start = (x, y)`` is the evader's reduced-space position at t = 0 with the pursuer at the world origin
    facing +y, so world and reduced coordinates agree at t = 0. The evader's body initially faces the
    pursuer. A pursuer whose ``observation_kind`` is ``"image"`` receives only the camera image rendered by
    ``sensor`` (default: the pursuer's own ``sensor`` attribute), never the state.
    """
    params = params or GameParams()
    game = Game(params, dt, max_time, evader_body)  # checks dt and max_time
    dt = game.dt
    q0 = parse_start(start, params)
    rng = np.random.default_rng(seed)
    p_rng, e_rng, s_rng = rng.spawn(3)
    pursuer.reset(params, p_rng, dt)
    evader.reset(params, e_rng, dt)
    kind = getattr(pursuer, "observation_kind", "state")
    if kind == "image":
        sensor = sensor or getattr(pursuer, "sensor", None)
        if sensor is None:
            raise ValueError("an image pursuer needs a sensor (pass sensor= or give the pursuer one)")

    game.reset_state(q0)
    times, poses, evs, heads = [game.t], [game.pose], [game.evader], [game.heading]
    us: list[np.ndarray] = []
    vs: list[tuple[float, float]] = []
    while not game.done:
        pose, e = np.array(game.pose), np.array(game.evader)
        if kind == "image":
            obs: Any = sensor.render(pose, e, game.heading, s_rng)
        else:
            obs = np.array(game.q)
        u = validate_wheel_speeds(pursuer.act(obs), params)
        v_red = validate_evader_velocity(
            evader.act(evader_observation(pose, e, game.t, np.array(game.last_u), dt)), params
        )
        game.advance(u.tolist(), v_red.tolist())
        times.append(game.t)
        poses.append(game.pose)
        evs.append(game.evader)
        heads.append(game.heading)
        us.append(u)
        vs.append(game.last_v_world)
    poses_a, evs_a = np.array(poses), np.array(evs)
    reduced = kin.world_to_reduced(poses_a, evs_a)
    region = partition.classify(reduced, params)
    if game.captured:
        region[-1] = partition.REGION_CAPTURED  # the crossing d = l; round-off may leave r a hair above l
    extras: dict[str, Any] = {}
    record = getattr(pursuer, "episode_record", None)
    if callable(record):
        extras["pursuer"] = record()
    return Episode(
        captured=game.captured,
        capture_time=game.capture_time,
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
