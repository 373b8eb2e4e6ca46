"""Scripted sensing adversaries: evaders that attack the pursuer's camera rather than the feedback law.

The visual pursuer estimates the evader's state from the markers it sees (Sec. 4, Algorithm 1); its range error
grows like r^2 / (pattern size), it needs enough markers spread over more than one face (a flat set of markers is
degenerate, `pursuit_env.cameras.markers`), the evader's own body can hide them (Sec. 5's occlusion), and a
forward camera sees only bearings within its half field of view (Theorem 2: a half-FOV above
S = acos(Ve/Vp) keeps the evader in view under the law). Each evader here attacks one of these:

* `BodyTurnEvader` ("body-turner"): flees optimally while turning its body to show the fewest markers.
* `FovEdgeEvader` ("fov-edge"): holds its bearing at the edge of a forward camera's field of view.
* `LongRangeEvader` ("long-range"): maximises the range (radial flight), where the range error is largest.
* `SwitchHiderEvader` ("switch-hider"): flees optimally, hiding its markers only near Theorem 1's switches.

Velocities are reduced-frame (x right of the pursuer, y along its heading), norm Ve, as every evader's
(`policies.evaders`). The body-turning ones declare ``evader_body = "controlled"``: `simulate` then plays them
with a controlled body and their action is (vx, vy, body_rate) with |body_rate| <= `MAX_BODY_RATE` rad/s.

Without a controlled body. `envs.world.evader_controls` rejects a 3-vector unless the world's body is
"controlled" (it checks the shape (2,)), and the evader's observation does not say the body's mode. So each
evader returns its 3-vector only when ``observation["body_controlled"]`` is true where that key exists, and
otherwise when its own ``evader_body`` is "controlled". Built with ``control_body=False`` it declares
``evader_body = "velocity"`` and returns the plain 2-vector: the same flight, with the body following its
velocity. Use that to drive it in an env made with another body mode (`simulate` raises a clear error instead).

Which markers a heading hides is computed, not guessed: the camera's centre on the pursuer
(`cameras.body.camera_center_world`) is moved into the body frame of each candidate heading and the pattern's
self-occlusion model (`MarkerPattern.surface`, rules (a) and (b) of `pursuit_env.cameras.body`) says which
markers it sees. For the paper's single triangular target the fewest is 4: one side face turned towards the
camera, its four markers coplanar. Self-occlusion applies only where the sensing models it ("realistic":
``Sensing.occlusion``); under "ideal" and "paper" every marker in the image is seen whatever the heading.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from policies.base import PolicyBase
from policies.evaders import OptimalEvader
from pursuit_env.cameras import DEFAULT_HALF_FOV, Camera, MarkerPattern, camera_center_world, make_camera
from pursuit_env.cameras.body import heading_rotations
from pursuit_env.game import partition
from pursuit_env.game.engine import MAX_BODY_RATE
from pursuit_env.params import GameParams

HEADING_SAMPLES = 360
"""Candidate body headings (one degree apart) searched for the fewest visible markers."""

TABLE_TOLERANCE = 0.02
"""Relative change of the camera's distance after which the table of visible markers over body headings is
recomputed; in between, the nearer faces' small change of visibility with distance is covered by
``robust_width``."""


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def visible_marker_counts(
    pattern: MarkerPattern,
    camera: Camera,
    pursuer_pose: np.ndarray,
    evader_position: np.ndarray,
    headings: np.ndarray,
) -> np.ndarray:
    """Markers of the best target (the one showing most) that the camera sees, per body heading (P,) -> (P,).

    Self-occlusion only (`MarkerPattern.visible_markers` for each heading, vectorized); the image bounds are
    not applied: the body's heading does not move its markers in or out of the image by more than its size.
    """
    psi = np.asarray(headings, dtype=float)
    centre = camera_center_world(camera, np.asarray(pursuer_pose, dtype=float))
    t = np.array([float(evader_position[0]), float(evader_position[1]), 0.0])
    M = heading_rotations(psi)
    body_centres = np.einsum("d,ped->pe", centre - t, M)  # world -> body frame: (c - t) @ M.T
    seen = pattern.surface.visible_from(body_centres)
    counts = np.stack([seen[:, pattern.target_of == j].sum(axis=1) for j in range(pattern.targets)], axis=1)
    return counts.max(axis=1)


def _is_real(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a bool, got {value!r}")
    return bool(value)


class BodyControl(PolicyBase):
    """The body-turning half of a sensing adversary: where to point the body, and the action that turns it.

    Args:
        camera: the pursuer's camera (a preset name or model): only its centre on the pursuer is used.
        pattern: the evader's marker pattern (default ``MarkerPattern()``, the world's under every preset).
        control_body: False to leave the body to the world (a 2-vector action; module docstring).
        robust_width: half-width (rad) of the window of headings that must all show the fewest markers, so
            that the chosen heading stays hidden while the pursuer moves between steps.
    """

    evader_body = "controlled"

    def __init__(
        self,
        camera: str | Camera = "conventional",
        pattern: MarkerPattern | None = None,
        *,
        control_body: bool = True,
        robust_width: float = math.radians(10.0),
    ) -> None:
        name = type(self).__name__
        if pattern is not None and not isinstance(pattern, MarkerPattern):
            raise ValueError(f"{name}: pattern must be a MarkerPattern or None, got {pattern!r}")
        if not (_is_real(robust_width) and 0.0 <= robust_width <= math.pi / 6):
            raise ValueError(f"{name}: robust_width must lie in [0, pi/6] rad, got {robust_width!r}")
        self.camera = make_camera(camera)
        self.pattern = pattern if pattern is not None else MarkerPattern()
        self.control_body = _check_bool(f"{name}: control_body", control_body)
        if not self.control_body:
            self.evader_body = "velocity"
        self.robust_width = float(robust_width)
        self._offsets = np.linspace(-math.pi, math.pi, HEADING_SAMPLES, endpoint=False)
        self._window = int(round(self.robust_width / (2.0 * math.pi / HEADING_SAMPLES)))
        # The camera is rigid on the pursuer: its centre for the pose (0, 0, 0), turned and moved with the pose.
        self._camera_offset = camera_center_world(self.camera, np.zeros(3))

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._table_distance = math.nan
        self._table: np.ndarray | None = None

    def body_controlled(self, observation: dict[str, Any]) -> bool:
        """Whether the world turns the body by this evader's action (module docstring)."""
        flag = observation.get("body_controlled")
        return bool(flag) if flag is not None else self.evader_body == "controlled"

    def facing_heading(self, observation: dict[str, Any]) -> float:
        """The heading that points the body's front (its target's apex) at the pursuer: the most markers."""
        p, e = observation["pursuer_pose"], observation["evader_position"]
        return math.atan2(p[1] - e[1], p[0] - e[0])

    def _hidden_offsets(self, distance: float, height: float) -> np.ndarray:
        """Offsets delta (rad) of the body heading from the camera's azimuth (seen from the evader) whose whole
        ``robust_width`` window shows the fewest markers, for a camera ``distance`` (m, top view) away."""
        if self._table is None or abs(distance - self._table_distance) > TABLE_TOLERANCE * self._table_distance:
            # For heading psi = azimuth + delta the camera sits at (d sin delta, d cos delta, height) in the
            # body frame (heading_rotations), whatever the azimuth: one table over delta serves every azimuth.
            centres = np.column_stack(
                (distance * np.sin(self._offsets), distance * np.cos(self._offsets), np.full(HEADING_SAMPLES, height))
            )
            seen = self.pattern.surface.visible_from(centres)
            counts = np.stack([seen[:, self.pattern.target_of == j].sum(axis=1) for j in range(self.pattern.targets)])
            counts = counts.max(axis=0)
            robust = counts.copy()
            for k in range(1, self._window + 1):
                robust = np.maximum(robust, np.maximum(np.roll(counts, k), np.roll(counts, -k)))
            self._table = self._offsets[robust == robust.min()]
            self._table_distance = distance
        return self._table

    def hiding_heading(self, observation: dict[str, Any]) -> float:
        """The heading nearest the current one among those whose whole ``robust_width`` window shows the fewest
        markers of the best target to the pursuer's camera (the self-occlusion model; module docstring)."""
        xp, yp, theta = (float(v) for v in observation["pursuer_pose"])
        ox, oy, oz = self._camera_offset
        c, s = math.cos(theta), math.sin(theta)
        dx = xp + c * ox - s * oy - float(observation["evader_position"][0])
        dy = yp + s * ox + c * oy - float(observation["evader_position"][1])
        offsets = self._hidden_offsets(math.hypot(dx, dy), float(oz))
        heading = float(observation["body_heading"])
        turns = (math.atan2(dy, dx) + offsets - heading + math.pi) % (2.0 * math.pi) - math.pi
        return heading + float(turns[np.argmin(np.abs(turns))])

    def hiding_or_facing(self, velocity: np.ndarray, observation: dict[str, Any], hide: bool) -> np.ndarray:
        """The action: ``velocity``, with the body turning to hide the markers (``hide``) or to face the pursuer,
        where the body is controlled (the heading search runs only then)."""
        if not self.body_controlled(observation):
            return velocity
        target = self.hiding_heading(observation) if hide else self.facing_heading(observation)
        return self.with_body(velocity, target, observation)

    def with_body(self, velocity: np.ndarray, target: float, observation: dict[str, Any]) -> np.ndarray:
        """The action: ``velocity``, plus the body rate turning towards ``target`` (rad, world) as fast as
        `MAX_BODY_RATE` allows where the body is controlled."""
        if not self.body_controlled(observation):
            return velocity
        turn = wrap_angle(target - float(observation["body_heading"]))
        dt = float(observation.get("dt", self.dt))
        rate = min(max(turn / dt, -MAX_BODY_RATE), MAX_BODY_RATE)
        return np.array([velocity[0], velocity[1], rate])

    def __repr__(self) -> str:
        return f"{type(self).__name__}(control_body={self.control_body})"


class BodyTurnEvader(BodyControl):
    """Flees as `OptimalEvader` does while turning its body to show the pursuer's camera the fewest markers.

    Attacks Sec. 4's estimator through Sec. 5's occlusion: the paper's SVD needs at least 7 points of the
    target, the pattern estimator 4 not all on one face; turned side-on, the single target shows one face, 4
    coplanar markers (a degenerate set). Its flight is the optimal evader's, so against the state law
    (`FeedbackPursuer`) it is the optimal evader; only a pursuer that sees through a camera under occlusion
    is attacked. Arguments: `BodyControl`.
    """

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._optimal = OptimalEvader()
        self._optimal.reset(params, rng, dt)

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        return self.hiding_or_facing(self._optimal.act(observation), observation, hide=True)


class FovEdgeEvader(BodyControl):
    """Runs along the edge of a forward camera's field of view: its bearing off the pursuer's heading near
    +-``half_fov``.

    Attacks Theorem 2's premise: the law keeps the evader in view only if the camera's half-FOV exceeds
    S = acos(Ve/Vp); the conventional preset's 65 deg does (S = 60 deg), the narrow preset's 40 deg does not,
    and at the edge the marker pattern is the first thing to leave the image (its extent, not its centre) and
    the realistic camera's radial distortion is largest. Inside the view it runs tangentially, away from the
    pursuer's axis (the bearing's fastest growth, Ve / r); within ``band`` of the edge it blends into radial
    flight, which holds the bearing against a pursuer that does not turn; beyond the edge (out of view) it
    blends back the other way, so that the edge attracts the bearing from both sides. A pursuer rotating in
    place at Vp / b outturns the tangential run (Ve / r < Vp / b beyond r = b Ve / Vp, and r >= l >= b), so
    against Theorem 1 the bearing is held only until the pursuer turns.

    With ``hide`` (default) it also turns its body to show the fewest markers (`BodyTurnEvader`): at the
    edge of the view the fewer markers there are, the sooner they are all out of the image or too few to fit.

    Args:
        half_fov: the edge (rad) it runs along, in (0, pi) (default: the conventional camera's, 65 deg).
        band: width (rad) of the blend from tangential to radial flight below the edge, > 0.
        hide: turn the body to hide markers (else face the pursuer, as `simulate`'s start does).
        camera, pattern, control_body, robust_width: `BodyControl`.
    """

    def __init__(
        self,
        half_fov: float = DEFAULT_HALF_FOV,
        band: float = 0.1,
        *,
        hide: bool = True,
        camera: str | Camera = "conventional",
        pattern: MarkerPattern | None = None,
        control_body: bool = True,
        robust_width: float = math.radians(10.0),
    ) -> None:
        if not (_is_real(half_fov) and 0.0 < half_fov < math.pi):
            raise ValueError(f"FovEdgeEvader: half_fov must lie in (0, pi) rad, got {half_fov!r}")
        if not (_is_real(band) and 0.0 < band <= half_fov):
            raise ValueError(f"FovEdgeEvader: band must lie in (0, half_fov] rad, got {band!r}")
        super().__init__(camera, pattern, control_body=control_body, robust_width=robust_width)
        self.half_fov = float(half_fov)
        self.band = float(band)
        self.hide = _check_bool("FovEdgeEvader: hide", hide)

    def velocity(self, observation: dict[str, Any]) -> np.ndarray:
        """The reduced-frame velocity (class docstring)."""
        x, y = (float(v) for v in observation["reduced_state"])
        r = math.hypot(x, y)
        phi = math.atan2(x, y)
        side = 1.0 if phi >= 0.0 else -1.0
        radial = np.array([x, y]) / r
        outward = side * np.array([radial[1], -radial[0]])  # tangent that increases |phi|
        w = min(max((self.half_fov - abs(phi)) / self.band, -1.0), 1.0)  # < 0: beyond the edge, run back in
        direction = w * outward + (1.0 - abs(w)) * radial
        return self.params.v_evader * direction / np.linalg.norm(direction)

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        velocity = self.velocity(observation)
        return self.hiding_or_facing(velocity, observation, self.hide)

    def __repr__(self) -> str:
        return f"FovEdgeEvader(half_fov={self.half_fov:g}, band={self.band:g}, hide={self.hide})"


class LongRangeEvader(BodyControl):
    """Keeps the range as long as it can: full speed radially away from the pursuer.

    Attacks Sec. 4's range estimate, whose error grows like r^2 / (pattern size): the longer the range the
    worse the pursuer's estimate. It gives up the optimal evader's timing (the value's gradient is not radial
    off the axis), so the state law captures it sooner; the attack pays only if the estimate's error costs
    the visual pursuer more. With ``hide`` (default) it also turns its body side-on to show the fewest
    markers (`BodyTurnEvader`), a smaller and flat set to fit at the longest range.

    Args:
        hide: turn the body to hide markers (else face the pursuer).
        camera, pattern, control_body, robust_width: `BodyControl`.
    """

    def __init__(
        self,
        *,
        hide: bool = True,
        camera: str | Camera = "conventional",
        pattern: MarkerPattern | None = None,
        control_body: bool = True,
        robust_width: float = math.radians(10.0),
    ) -> None:
        super().__init__(camera, pattern, control_body=control_body, robust_width=robust_width)
        self.hide = _check_bool("LongRangeEvader: hide", hide)

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        q = np.asarray(observation["reduced_state"], dtype=float)
        velocity = self.params.v_evader * q / math.hypot(q[0], q[1])
        return self.hiding_or_facing(velocity, observation, self.hide)

    def __repr__(self) -> str:
        return f"LongRangeEvader(hide={self.hide})"


def near_switch(reduced_state: np.ndarray, params: GameParams, margin: float, samples: int = 16) -> bool:
    """Whether the state lies within ``margin`` (m, in the reduced plane) of where Theorem 1's law switches:
    the universal surface (x = 0, R_S) or the boundary between Region I (R_S) and R_R.

    The US is a line of measure zero, tested by |x| <= margin; the Region I boundary by classifying
    ``samples`` points on the circle of radius ``margin`` about the state (`partition.classify_state`): a
    switch is near when one of them (outside the capture circle) lies in the other region.
    """
    x, y = float(reduced_state[0]), float(reduced_state[1])
    here = partition.classify_state(x, y, params)
    if here == partition.REGION_CAPTURED:
        return False
    if abs(x) <= margin:
        return True
    for a in np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False):
        there = partition.classify_state(x + margin * math.cos(a), y + margin * math.sin(a), params)
        if there != here and there != partition.REGION_CAPTURED:
            return True
    return False


class SwitchHiderEvader(BodyControl):
    """Plays `OptimalEvader`, showing its pattern (facing the pursuer) except near the law's switches, where
    it turns its body to show the fewest markers.

    Attacks the moments where Theorem 1's decision is marginal: the universal surface, where the law slides
    between rotating and driving straight, and the boundary of Region I (R_S) with R_R. There a small error
    of the estimate flips the pursuer's choice of control; elsewhere it does not (the control is constant on
    each side of these surfaces), so the evader gains little by hiding and shows its whole target, looking
    like an evader that never attacks the camera. The dispersal surface (y = 0, in R_R) is not counted: there
    the law's choice of side is randomized anyway (Sec. 3). ``margin`` (m, > 0, default 0.3 m) is the
    reduced-plane distance from the switching surfaces within which it hides (`near_switch`). The body turns
    at up to `MAX_BODY_RATE`, so it may take up to a second to hide or show. Other arguments: `BodyControl`.
    """

    def __init__(
        self,
        margin: float = 0.3,
        *,
        camera: str | Camera = "conventional",
        pattern: MarkerPattern | None = None,
        control_body: bool = True,
        robust_width: float = math.radians(10.0),
    ) -> None:
        if not (_is_real(margin) and math.isfinite(margin) and margin > 0.0):
            raise ValueError(f"SwitchHiderEvader: margin must be positive and finite (m), got {margin!r}")
        super().__init__(camera, pattern, control_body=control_body, robust_width=robust_width)
        self.margin = float(margin)

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._optimal = OptimalEvader()
        self._optimal.reset(params, rng, dt)

    def hiding(self, observation: dict[str, Any]) -> bool:
        """Whether it hides now: the state is within ``margin`` of a switching surface (`near_switch`)."""
        return near_switch(np.asarray(observation["reduced_state"], dtype=float), self.params, self.margin)

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        velocity = self._optimal.act(observation)
        if not self.body_controlled(observation):
            return velocity  # without a controlled body, skip the switching-surface test
        return self.hiding_or_facing(velocity, observation, self.hiding(observation))

    def __repr__(self) -> str:
        return f"SwitchHiderEvader(margin={self.margin:g})"


__all__ = [
    "BodyControl",
    "BodyTurnEvader",
    "FovEdgeEvader",
    "LongRangeEvader",
    "SwitchHiderEvader",
    "near_switch",
    "visible_marker_counts",
    "wrap_angle",
]
