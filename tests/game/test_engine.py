"""The one game engine (pursuit_env.game.engine): the float step, the batched step, and their agreement."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies import FeedbackPursuer, OptimalEvader, RandomEvader, StraightLineEvader, UnpredictableEvader
from policies.batched import BatchFeedbackPursuer, BatchRandomEvader
from pursuit_env.envs.pursuit_parallel import parallel_env
from pursuit_env.envs.simulate import simulate
from pursuit_env.envs.single_agent import EvaderEnv, PursuerEnv
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.game.engine import BatchGame, Game, world_to_reduced_floats, zoh_step, zoh_step_batch
from pursuit_env.params import GameParams


def test_zoh_step_matches_kinematics() -> None:
    params = GameParams()
    rng = np.random.default_rng(0)
    for _ in range(200):
        pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-10, 10))
        e = (pose[0] + rng.uniform(2, 4), pose[1] + rng.uniform(-4, 4))
        u = tuple(rng.uniform(-1, 1, 2))
        if rng.random() < 0.2:
            u = (u[0], u[0])  # straight: omega = 0 exactly
        v = tuple(0.5 * rng.uniform(-0.7, 0.7, 2))
        new_pose, new_e, vw, step, captured = zoh_step(pose, e, u, v, 0.01, params)
        nu, omega = kin.wheel_speeds_to_twist(np.array(u), params.b)
        np.testing.assert_allclose(new_pose, kin.ddr_pose_after(np.array(pose), nu, omega, 0.01), rtol=0, atol=1e-13)
        vw_ref = kin.reduced_vector_to_world(pose[2], np.array(v))
        np.testing.assert_allclose(vw, vw_ref, atol=1e-15)
        np.testing.assert_allclose(new_e, np.array(e) + vw_ref * 0.01, atol=1e-13)
        np.testing.assert_allclose(
            world_to_reduced_floats(pose, e), kin.world_to_reduced(np.array(pose), e), atol=1e-13
        )
        assert step == 0.01 and not captured


def test_zoh_step_stops_at_the_exact_capture() -> None:
    params = GameParams()
    # Evader dead ahead at 1.005 m, both driving at each other: closing speed 1.5 m/s.
    pose, e = (0.0, 0.0, math.pi / 2), (0.0, 1.005)
    new_pose, new_e, _, step, captured = zoh_step(pose, e, (1.0, 1.0), (0.0, -0.5), 0.01, params)
    assert captured
    assert step == pytest.approx(0.005 / 1.5, abs=1e-12)
    assert math.hypot(new_e[0] - new_pose[0], new_e[1] - new_pose[1]) == pytest.approx(1.0, abs=1e-12)


def _random_steps(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """n random states and controls, a third of them close enough to be captured within the step."""
    pose = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n)])
    r = np.where(rng.random(n) < 0.35, rng.uniform(1.0, 1.02, n), rng.uniform(1.02, 5.0, n))
    a = rng.uniform(-np.pi, np.pi, n)
    e = pose[:, :2] + np.column_stack([r * np.cos(a), r * np.sin(a)])
    u = rng.uniform(-1, 1, (n, 2))
    straight = rng.random(n) < 0.2
    u[straight, 1] = u[straight, 0]  # omega = 0 exactly
    u[rng.random(n) < 0.2] = [-1.0, 1.0]  # rotation in place: nu = 0 exactly
    v = 0.5 * rng.uniform(-0.7, 0.7, (n, 2))
    return pose, e, u, v


def test_batched_step_equals_the_float_step() -> None:
    """zoh_step_batch on N games gives zoh_step's result game by game: same captures, same crossing times."""
    params = GameParams()
    pose, e, u, v = _random_steps(np.random.default_rng(5), 400)
    duration = np.full(len(pose), 0.01)
    duration[::7] = 0.004  # the shortened last step of a game
    bp, be, bvw, bstep, bcap = zoh_step_batch(pose, e, u, v, duration, params)
    assert 10 < bcap.sum() < 200
    for i in range(len(pose)):
        sp_, se, svw, sstep, scap = zoh_step(tuple(pose[i]), tuple(e[i]), tuple(u[i]), tuple(v[i]), duration[i], params)
        assert scap == bcap[i]
        assert sstep == pytest.approx(bstep[i], rel=0, abs=1e-15)
        np.testing.assert_allclose(sp_, bp[i], rtol=0, atol=1e-13)
        np.testing.assert_allclose(se, be[i], rtol=0, atol=1e-13)
        np.testing.assert_allclose(svw, bvw[i], rtol=0, atol=1e-15)


def test_batch_game_plays_the_games_of_game() -> None:
    """The same starts and the same per-game controls: BatchGame and N Games follow the same trajectories,
    with the same captures at the same steps and the same truncations, and the evader's body heading of the
    "velocity" mode (the vector env's exact bearings read it)."""
    params, dt, max_time, n = GameParams(), 0.01, 1.5, 60
    rng = np.random.default_rng(1)
    r, a = rng.uniform(1.01, 2.0, n), rng.uniform(-1.0, 1.0, n)  # ahead, so that some are caught
    starts = np.column_stack([r * np.sin(a), r * np.cos(a)])
    batch = BatchGame(n, params, dt, max_time)
    batch.reset_games(np.arange(n), starts)
    games = [Game(params, dt, max_time) for _ in range(n)]
    for g, s in zip(games, starts, strict=True):
        g.reset_state(s)
    np.testing.assert_array_equal(batch.heading, [g.heading for g in games])
    controls = rng.uniform(-1, 1, (int(max_time / dt) + 1, n, 4)) * [0.5, 0.5, 0.35, 0.35] + [0.5, 0.5, 0, 0]
    controls[::7, ::3, 2:] = 0.0  # a standing evader keeps its heading
    ended = np.zeros(n, dtype=bool)
    for c in controls:
        step, captured, truncated = batch.advance(c[:, :2], c[:, 2:], ~ended)
        for i, g in enumerate(games):
            if ended[i]:
                continue
            s = g.advance(c[i, :2].tolist(), c[i, 2:].tolist())
            assert (g.captured, g.truncated) == (bool(captured[i]), bool(truncated[i]))
            assert s == pytest.approx(step[i], rel=0, abs=1e-15)
            np.testing.assert_allclose(g.pose, batch.pose[i], rtol=0, atol=1e-12)
            np.testing.assert_allclose(g.q, batch.q[i], rtol=0, atol=1e-12)
            assert g.heading == pytest.approx(batch.heading[i], rel=0, abs=1e-12)
            assert g.region == batch.region[i]
        ended |= captured | truncated
        if ended.all():
            break
    assert ended.all() and 0 < sum(g.captured for g in games) < n


@pytest.mark.parametrize(
    "pursuer, evader, start",
    [
        (FeedbackPursuer, OptimalEvader, (1.07, 1.97)),
        (FeedbackPursuer, RandomEvader, (-3.0, -2.0)),
        (FeedbackPursuer, UnpredictableEvader, (1.5, 0.75)),
    ],
)
def test_simulate_and_the_envs_play_the_same_game_bit_for_bit(pursuer, evader, start) -> None:
    """One engine: simulate, PursuerEnv and EvaderEnv (same start, same seed) give the same floats."""
    ref = simulate(pursuer(), evader(), start, seed=7)
    env = PursuerEnv(evader(), start=start)
    _, info = env.reset(seed=7)
    p = pursuer()
    p.reset(env.params, env.world.p_rng, env.world.dt)
    states, done = [info["reduced_state"]], False
    while not done:
        _, _, term, trunc, info = env.step(p.act(info["reduced_state"]))
        states.append(info["reduced_state"])
        done = term or trunc
    assert np.array_equal(np.array(states), ref.reduced_state)
    assert info["capture_time"] == ref.capture_time
    straight = StraightLineEvader(heading=1.0)
    ref = simulate(pursuer(), StraightLineEvader(heading=1.0), start, seed=7)
    env = EvaderEnv(pursuer, start=start)
    env.reset(seed=7)
    straight.reset(env.params, env.world.e_rng, env.world.dt)
    poses, done = [env.world.pose], False
    while not done:
        action = straight.act(env.world.evader_policy_observation()) / env.params.v_evader
        _, _, term, trunc, info = env.step(action)
        poses.append(env.world.pose)
        done = term or trunc
    assert np.array_equal(np.array(poses), ref.pursuer_pose) and info["capture_time"] == ref.capture_time


def test_batched_opponents_match_their_scalar_policies() -> None:
    """BatchFeedbackPursuer is FeedbackPursuer's law; BatchRandomEvader draws RandomEvader's segments."""
    params, dt = GameParams(), 0.01
    rng = np.random.default_rng(3)
    games = BatchGame(200, params, dt, 20.0)
    games.reset_games(np.arange(200), np.column_stack([rng.uniform(-4, 4, 200), rng.uniform(1.2, 4, 200)]))
    games.q[:5, 1] = 0.0  # on the dispersal surface
    pursuer = BatchFeedbackPursuer()
    pursuer.reset(params, np.random.default_rng(0), dt, 200)
    u = pursuer.act(games)
    single = FeedbackPursuer()
    single.reset(params, np.random.default_rng(0), dt)
    for i in range(5, 200):
        np.testing.assert_array_equal(u[i], single.act(games.q[i]))
    assert set(map(tuple, u[:5])) <= {(1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, 1.0)}
    evader = BatchRandomEvader()
    evader.reset(params, np.random.default_rng(0), dt, 200)
    v = evader.act(games)
    speed = np.hypot(v[:, 0], v[:, 1])
    assert np.all((speed >= 0.3 * params.v_evader - 1e-12) & (speed <= params.v_evader + 1e-12))
    assert np.array_equal(evader.act(games), v)  # the segments last at least 0.3 s


def test_the_parallel_env_runs_the_engine() -> None:
    env = parallel_env(pursuer_obs="state", start=(0.0, 1.004))
    env.reset(seed=0)
    *_, infos = env.step({"pursuer_0": np.array([1.0, 1.0]), "evader_0": np.array([0.0, -1.0])})
    assert isinstance(env.world, Game) and env.world.captured
    assert infos["evader_0"]["capture_time"] == pytest.approx(0.004 / 1.5, abs=1e-12)
    assert env.world.region == partition.REGION_CAPTURED and math.isclose(env.world.distance(), 1.0, abs_tol=1e-12)
    assert kin.world_to_reduced(np.array(env.world.pose), np.array(env.world.evader)).tolist() == list(env.world.q)


@pytest.mark.parametrize(
    "bad, what",
    [
        (np.array([1 + 0j, 0.0]), "complex128"),
        (["0.5", "0.5"], "str"),
        ("1.0", "str"),
        (np.array([True, False]), "bool"),
        ([0.5, None], "object"),
    ],
)
def test_controls_must_be_real_numbers(bad, what: str) -> None:
    """Complex, string, boolean and object inputs are refused by name, never silently converted."""
    from pursuit_env.game.engine import validate_evader_velocity, validate_wheel_speeds

    with pytest.raises(ValueError, match=f"pursuer: wheel speeds must be real numbers, got dtype {what}"):
        validate_wheel_speeds(bad, GameParams())
    with pytest.raises(ValueError, match=f"evader: velocity must be real numbers, got dtype {what}"):
        validate_evader_velocity(bad, GameParams())
    np.testing.assert_array_equal(validate_wheel_speeds(np.array([1, -3], dtype=np.int8), GameParams()), [1.0, -1.0])


def test_time_steps_numpy_scalars_and_subnormals() -> None:
    from pursuit_env.game.engine import MAX_STEPS, check_time_step

    assert check_time_step(np.float32(0.25), np.int64(20)) == (0.25, 20.0)
    for dt in (5e-324, 1e-300, 1e-12):  # subnormal, tiny, too many steps: a clear ValueError, not OverflowError
        with pytest.raises(ValueError, match="too small for max_time"):
            check_time_step(dt, 20.0)
    assert check_time_step(20.0 / MAX_STEPS, 20.0)[0] == 20.0 / MAX_STEPS
    with pytest.raises(ValueError, match="dt must be a real number"):
        check_time_step("0.01", 20.0)
    with pytest.raises(ValueError, match="max_time must be positive"):
        check_time_step(0.01, -1.0)
    game = simulate(FeedbackPursuer(), OptimalEvader(), (1.08, 0.0), dt=np.float32(0.01), seed=0)
    assert game.captured and game.dt == float(np.float32(0.01))


def test_simulate_allocates_for_the_steps_it_takes_not_for_max_time() -> None:
    """`play --max-time 1e8` used to preallocate max_time/dt steps (74.5 GiB); now memory follows the game."""
    import tracemalloc

    tracemalloc.start()
    ep = simulate(FeedbackPursuer(), OptimalEvader(), (1.08, 0.0), max_time=1e8, seed=0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert ep.captured and len(ep.time) == 373
    assert peak < 20e6
