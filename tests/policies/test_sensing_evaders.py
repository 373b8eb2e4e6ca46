"""The scripted sensing adversaries (policies.sensing_evaders): their bounds, what each attacks, and that they
play whole games (simulate picks up their controlled body)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies.evaders import OptimalEvader
from policies.pursuers import FeedbackPursuer
from policies.registry import SCRIPTED_EVADERS, SENSING_ADVERSARIES, check_evader_spec, make_evader
from policies.sensing_evaders import (
    BodyTurnEvader,
    FovEdgeEvader,
    LongRangeEvader,
    SwitchHiderEvader,
    near_switch,
    visible_marker_counts,
)
from pursuit_env.cameras import DEFAULT_HALF_FOV, MarkerPattern, make_camera
from pursuit_env.envs.simulate import simulate
from pursuit_env.game import partition
from pursuit_env.game.engine import MAX_BODY_RATE
from pursuit_env.params import GameParams

ADVERSARIES = {
    "body-turner": BodyTurnEvader,
    "fov-edge": FovEdgeEvader,
    "long-range": LongRangeEvader,
    "switch-hider": SwitchHiderEvader,
}
PARAMS = GameParams()
PATTERN = MarkerPattern()
CAMERA = make_camera("conventional")


class Recorder:
    """Passes an evader's actions through and keeps them (it declares the evader's body mode)."""

    def __init__(self, evader):
        self.evader = evader
        self.evader_body = evader.evader_body
        self.actions: list[np.ndarray] = []

    def reset(self, params, rng, dt):
        self.evader.reset(params, rng, dt)

    def act(self, observation):
        a = np.asarray(self.evader.act(observation), dtype=float)
        self.actions.append(a)
        return a


class StandStill:
    """A pursuer that does not move (wheel speeds 0)."""

    observation_kind = "state"

    def reset(self, params, rng, dt):
        pass

    def act(self, observation):
        return np.zeros(2)


def seen(ep, k: int, heading: float | None = None) -> int:
    """Markers the pursuer's conventional camera sees at step k (self-occlusion; `MarkerPattern.visible_markers`)."""
    h = ep.evader_heading[k] if heading is None else heading
    return int(PATTERN.visible_markers(CAMERA, ep.pursuer_pose[k], ep.evader_position[k], h).sum())


def facing(ep, k: int) -> float:
    d = ep.pursuer_pose[k, :2] - ep.evader_position[k]
    return math.atan2(d[1], d[0])


def bearing(ep) -> np.ndarray:
    return np.arctan2(ep.reduced_state[:, 0], ep.reduced_state[:, 1])


@pytest.mark.parametrize("name", SENSING_ADVERSARIES)
@pytest.mark.parametrize("start", [(1.6, 2.2), (-3.4, 2.2), (2.0, -1.5)])
def test_speed_at_most_ve_and_body_rate_within_max(name, start):
    rec = Recorder(ADVERSARIES[name]())
    ep = simulate(FeedbackPursuer(), rec, start, seed=0, max_time=6.0)
    a = np.array(rec.actions)
    assert a.shape == (len(ep.time) - 1, 3)
    assert np.all(np.hypot(a[:, 0], a[:, 1]) <= PARAMS.v_evader * (1 + 1e-12))
    assert np.all(np.abs(a[:, 2]) <= MAX_BODY_RATE)
    turn = np.abs((np.diff(ep.evader_heading) + np.pi) % (2 * np.pi) - np.pi)
    assert np.all(turn <= MAX_BODY_RATE * np.diff(ep.time) + 1e-12)


def test_visible_marker_counts_is_the_patterns_own_occlusion():
    rng = np.random.default_rng(3)
    pattern = MarkerPattern.ring(2)
    for _ in range(20):
        pose = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)])
        e = rng.uniform(-5, 5, 2)
        headings = rng.uniform(-np.pi, np.pi, 4)
        got = visible_marker_counts(pattern, CAMERA, pose, e, headings)
        for h, n in zip(headings, got, strict=True):
            mask = pattern.visible_markers(CAMERA, pose, e, h)
            assert n == max(mask[pattern.target_of == j].sum() for j in range(pattern.targets))


def test_hiding_heading_shows_the_fewest_markers_of_any_heading():
    evader = BodyTurnEvader()
    evader.reset(PARAMS, np.random.default_rng(0), 0.01)
    rng = np.random.default_rng(1)
    grid = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    for _ in range(20):
        pose = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi)])
        e = pose[:2] + rng.uniform(1.2, 5.0) * np.array([math.cos(a := rng.uniform(-np.pi, np.pi)), math.sin(a)])
        obs = {"pursuer_pose": pose, "evader_position": e, "body_heading": rng.uniform(-np.pi, np.pi)}
        h = evader.hiding_heading(obs)
        fewest = visible_marker_counts(PATTERN, CAMERA, pose, e, grid).min()
        assert fewest == 4  # one side face of the triangular target
        assert PATTERN.visible_markers(CAMERA, pose, e, h).sum() == fewest
        # robust: the headings 5 deg either side hide as well
        assert visible_marker_counts(PATTERN, CAMERA, pose, e, h + np.radians([-5.0, 5.0])).max() == fewest
        assert PATTERN.visible_markers(CAMERA, pose, e, evader.facing_heading(obs)).sum() == 7


def test_body_turner_shows_fewer_markers_than_a_facing_body_and_flees_optimally():
    start = (1.6, 2.2)
    ep = simulate(FeedbackPursuer(), BodyTurnEvader(), start, seed=0, max_time=8.0)
    opt = simulate(FeedbackPursuer(), OptimalEvader(), start, seed=0, max_time=8.0)
    np.testing.assert_array_equal(ep.evader_position, opt.evader_position)  # the body does not change the flight
    after_turn = np.flatnonzero(ep.time >= 0.5)  # the body starts facing; turning to hide takes < 0.5 s
    assert after_turn.size > 100
    for k in after_turn[:-1]:  # the last step ends on the capture circle
        assert seen(ep, k) == 4 < seen(ep, k, facing(ep, k)) == 7


def test_fov_edge_holds_a_wider_bearing_than_the_optimal_evader_against_the_law():
    phi0 = 0.9 * DEFAULT_HALF_FOV
    start = (3.0 * math.sin(phi0), 3.0 * math.cos(phi0))
    ep = simulate(FeedbackPursuer(), FovEdgeEvader(), start, seed=0, max_time=3.0)
    opt = simulate(FeedbackPursuer(), OptimalEvader(), start, seed=0, max_time=3.0)
    first = slice(1, 101)  # the first second: the pursuer turns at Vp/b > Ve/r, so it cannot be held longer
    assert np.all(np.abs(bearing(ep)[first]) > np.abs(bearing(opt)[first]))
    # while the pursuer rotates in place the bearing moves at -Vp/b + Ve/r: the tangential run wins back Ve/r
    rate = PARAMS.v_pursuer / PARAMS.b - 0.8 * PARAMS.v_evader / 3.0
    assert abs(bearing(ep)[20]) > phi0 - rate * ep.time[20]


@pytest.mark.parametrize("phi0", [0.3, -0.8, 1.4])
def test_fov_edge_runs_to_the_edge_and_stays_there(phi0):
    start = (2.5 * math.sin(phi0), 2.5 * math.cos(phi0))
    ep = simulate(StandStill(), FovEdgeEvader(), start, seed=0, max_time=8.0)
    phi = np.abs(bearing(ep))
    late = ep.time >= 5.0
    assert np.all(np.abs(phi[late] - DEFAULT_HALF_FOV) < 0.02)
    narrow = simulate(StandStill(), FovEdgeEvader(half_fov=math.radians(40.0)), start, seed=0, max_time=8.0)
    assert np.all(np.abs(np.abs(bearing(narrow))[late] - math.radians(40.0)) < 0.02)


def test_long_range_flees_radially_and_outruns_the_optimal_evader_in_range():
    start = (1.6, 2.2)
    for pursuer in (StandStill, FeedbackPursuer):
        ep = simulate(pursuer(), LongRangeEvader(), start, seed=0, max_time=4.0)
        away = ep.evader_position[:-1] - ep.pursuer_pose[:-1, :2]
        unit = away / np.linalg.norm(away, axis=1)[:, None]
        np.testing.assert_allclose(ep.evader_velocity, PARAMS.v_evader * unit, atol=1e-12)
    k = int(round(2.0 / 0.01))
    ep = simulate(StandStill(), LongRangeEvader(), start, seed=0, max_time=4.0)
    opt = simulate(StandStill(), OptimalEvader(), start, seed=0, max_time=4.0)
    assert ep.time[k] == pytest.approx(2.0)
    # radial-flight geometry: against a pursuer standing still the range grows at exactly Ve
    assert ep.distance[k] == pytest.approx(math.hypot(*start) + 2.0 * PARAMS.v_evader, abs=1e-9)
    assert ep.distance[k] > opt.distance[k]
    # against the law it gives up the optimal evader's timing (the value's gradient is not radial)
    fb = simulate(FeedbackPursuer(), LongRangeEvader(), start, seed=0)
    fb_opt = simulate(FeedbackPursuer(), OptimalEvader(), start, seed=0)
    assert fb.captured and fb_opt.captured and fb.capture_time < fb_opt.capture_time


def test_near_switch_marks_the_universal_surface_and_the_region_one_boundary():
    m = 0.3
    assert near_switch(np.array([0.0, 4.0]), PARAMS, m)
    assert near_switch(np.array([-0.25, 3.0]), PARAMS, m)
    assert not near_switch(np.array([3.0, 3.0]), PARAMS, m)
    assert not near_switch(np.array([-2.0, -2.0]), PARAMS, m)
    assert not near_switch(np.array([0.0, 0.5]), PARAMS, m)  # captured
    # Region I's boundary where the switching time cuts it (Lemma 6), off the US by more than the margin
    s = 0.9 * PARAMS.S
    edge = partition.straight_path_point(s, partition.switching_retro_time(s, PARAMS), PARAMS)
    inside, outside = 0.97 * edge, 1.03 * edge
    assert min(abs(inside[0]), abs(outside[0])) > m
    assert partition.classify_state(*inside, PARAMS) == partition.REGION_STRAIGHT
    assert partition.classify_state(*outside, PARAMS) == partition.REGION_ROTATE
    assert near_switch(inside, PARAMS, m) and near_switch(outside, PARAMS, m)
    assert not near_switch(edge + 1.5, PARAMS, m)


def test_switch_hider_hides_only_near_the_switching_surface():
    start = (-3.4, 2.2)
    evader = SwitchHiderEvader()
    ep = simulate(FeedbackPursuer(), evader, start, seed=0, max_time=12.0)
    opt = simulate(FeedbackPursuer(), OptimalEvader(), start, seed=0, max_time=12.0)
    np.testing.assert_array_equal(ep.evader_position, opt.evader_position)
    near = np.array([near_switch(q, PARAMS, evader.margin) for q in ep.reduced_state])
    settle = 50  # steps (0.5 s): the body turns between showing and hiding in under 0.3 s
    checked = {True: 0, False: 0}
    for k in range(settle, len(ep.time) - 1):
        window = near[k - settle : k]
        if window.all() or not window.any():
            hidden = bool(window[0])
            assert seen(ep, k) == (4 if hidden else 7)
            checked[hidden] += 1
    assert checked[True] > 100 and checked[False] > 20


@pytest.mark.parametrize("name", SENSING_ADVERSARIES)
@pytest.mark.parametrize(("sensing", "max_time"), [("realistic", 1.0), ("ideal", 4.0)])
def test_plays_a_whole_game_against_the_visual_pursuer(name, sensing, max_time):
    from policies.visual import VisualPursuer

    ep = simulate(VisualPursuer(camera="conventional"), make_evader(name), (1.6, 2.2), seed=1, max_time=max_time,
                  sensing=sensing)
    assert ep.captured or ep.duration == pytest.approx(max_time)
    assert np.all(np.isfinite(ep.evader_heading))


@pytest.mark.slow
@pytest.mark.parametrize("name", SENSING_ADVERSARIES)
def test_plays_a_longer_game_against_the_visual_pursuer_under_realistic_sensing(name):
    from policies.visual import VisualPursuer

    ep = simulate(VisualPursuer(camera="conventional"), make_evader(name), (1.0, 2.5), seed=0, max_time=4.0,
                  sensing="realistic")
    assert ep.captured or ep.duration == pytest.approx(4.0)
    after_turn = np.flatnonzero(ep.time >= 1.0)
    if name != "switch-hider":  # the others hide all the time (the body-turner and, by default, the other two)
        assert all(seen(ep, k) == 4 for k in after_turn[:-1:10])


def test_simulate_takes_the_body_mode_from_the_evader():
    class Spinner:
        evader_body = "controlled"

        def reset(self, params, rng, dt):
            pass

        def act(self, observation):
            return np.array([0.0, 0.0, 1.0])

    ep = simulate(FeedbackPursuer(), Spinner(), (0.0, 3.0), seed=0, max_time=0.5)
    np.testing.assert_allclose(np.diff(ep.evader_heading), np.diff(ep.time) * 1.0, atol=1e-12)
    with pytest.raises(ValueError, match="BodyTurnEvader.*controlled"):
        simulate(FeedbackPursuer(), BodyTurnEvader(), (0.0, 3.0), evader_body="velocity")
    with pytest.raises(ValueError, match="Spinner"):
        simulate(FeedbackPursuer(), Spinner(), (0.0, 3.0), evader_body="facing")
    # an explicit mode wins for an evader that declares none or one that is not "controlled"
    opt = simulate(FeedbackPursuer(), OptimalEvader(), (1.0, 3.0), seed=0, max_time=0.5, evader_body="fixed")
    assert np.all(opt.evader_heading == opt.evader_heading[0])
    plain = simulate(FeedbackPursuer(), OptimalEvader(), (1.0, 3.0), seed=0, max_time=0.5)
    v = plain.evader_velocity[-1]
    assert plain.evader_heading[-1] == pytest.approx(math.atan2(v[1], v[0]))  # "velocity" by default


@pytest.mark.parametrize("name", SENSING_ADVERSARIES)
def test_without_a_controlled_body_they_return_the_velocity_alone(name):
    evader = ADVERSARIES[name](control_body=False)
    assert evader.evader_body == "velocity" and ADVERSARIES[name].evader_body == "controlled"
    rec = Recorder(evader)
    ep = simulate(FeedbackPursuer(), rec, (1.6, 2.2), seed=0, max_time=1.0, evader_body="facing")
    assert all(a.shape == (2,) for a in rec.actions)
    assert seen(ep, len(ep.time) - 1) == 7  # the world faces it at the pursuer
    # an observation that says the body is not controlled wins over the evader's own mode
    controlled = ADVERSARIES[name]()
    controlled.reset(PARAMS, np.random.default_rng(0), 0.01)
    obs = {
        "reduced_state": np.array([1.0, 3.0]),
        "pursuer_pose": np.array([0.0, 0.0, math.pi / 2]),
        "evader_position": np.array([1.0, 3.0]),
        "time": 0.0,
        "last_wheel_speeds": np.zeros(2),
        "dt": 0.01,
        "body_heading": 0.0,
    }
    assert controlled.act(dict(obs, body_controlled=False)).shape == (2,)
    assert controlled.act(dict(obs)).shape == (3,)


def test_games_are_deterministic():
    for name in SENSING_ADVERSARIES:
        a = simulate(FeedbackPursuer(), make_evader(name), (1.6, 2.2), seed=4, max_time=2.0)
        b = simulate(FeedbackPursuer(), make_evader(name), (1.6, 2.2), seed=4, max_time=2.0)
        np.testing.assert_array_equal(a.evader_heading, b.evader_heading)
        np.testing.assert_array_equal(a.evader_position, b.evader_position)


def test_registry_builds_them_apart_from_the_league_default():
    assert SENSING_ADVERSARIES == ("body-turner", "fov-edge", "long-range", "switch-hider")
    for name, cls in ADVERSARIES.items():
        assert type(make_evader(name)) is cls
        assert name not in SCRIPTED_EVADERS
        check_evader_spec(name)
        with pytest.raises(ValueError, match="takes no argument"):
            make_evader(f"{name}:1")


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: FovEdgeEvader(half_fov=0.0), "half_fov"),
        (lambda: FovEdgeEvader(half_fov=4.0), "half_fov"),
        (lambda: FovEdgeEvader(band=0.0), "band"),
        (lambda: FovEdgeEvader(hide=1), "hide"),
        (lambda: SwitchHiderEvader(margin=-0.1), "margin"),
        (lambda: SwitchHiderEvader(margin=math.inf), "margin"),
        (lambda: BodyTurnEvader(camera="fisheye"), "camera"),
        (lambda: BodyTurnEvader(pattern="big"), "pattern"),
        (lambda: BodyTurnEvader(robust_width=1.0), "robust_width"),
        (lambda: LongRangeEvader(control_body="yes"), "control_body"),
    ],
)
def test_bad_arguments_raise(build, match):
    with pytest.raises(ValueError, match=match):
        build()
