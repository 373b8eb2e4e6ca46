"""The PettingZoo parallel env: official checkers, determinism, physics, rewards, bad input, pickling."""

from __future__ import annotations

import math
import pickle
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, seed_test

import pursuit_env.envs as envs_module
from pursuit_env.cameras import ImageNoise, MarkerSensor, PinholeCamera
from pursuit_env.cameras.render import marker_radii_px
from pursuit_env.cameras.strip import StripCamera
from pursuit_env.envs import EpisodeEndedError, env, parallel_env
from pursuit_env.envs import spaces as sp
from pursuit_env.game import partition
from pursuit_env.game.engine import evader_observation
from tests.envs.info_schema import assert_info_schema

P, E = sp.PURSUER, sp.EVADER


def _actions(rng: np.random.Generator, n: int) -> list[dict[str, np.ndarray]]:
    return [
        {P: rng.uniform(-1, 1, 2).astype(np.float32), E: rng.uniform(-1, 1, 2).astype(np.float32)} for _ in range(n)
    ]


# --- official checkers ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"pursuer_obs": "state"},
        {"pursuer_obs": "image"},
        {"pursuer_obs": "bearings", "camera": "omnidirectional"},
        {"pursuer_obs": "strip", "strip": StripCamera(position_noise=0.2, intensity_noise=0.02)},
        {"pursuer_obs": "image", "camera": "conventional-narrow", "evader_body": "facing"},
    ],
)
def test_parallel_api_test(kwargs: dict) -> None:
    parallel_api_test(parallel_env(**kwargs), num_cycles=300)


@pytest.mark.parametrize("pursuer_obs", ["state", "image"])
def test_aec_api_test(pursuer_obs: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "different observation space sizes" etc.: by design
        api_test(env(pursuer_obs=pursuer_obs), num_cycles=200)


def test_max_cycles_test() -> None:
    max_cycles_test(envs_module)


@pytest.mark.parametrize("pursuer_obs", ["state", "image"])
def test_seed_tests(pursuer_obs: str) -> None:
    noise = ImageNoise(pixel_std=0.5, drop_probability=0.1)
    cycles = 40 if pursuer_obs == "image" else 200
    seed_test(lambda: env(pursuer_obs=pursuer_obs, noise=noise, start=(0.5, 3.0)), num_cycles=cycles)
    parallel_seed_test(lambda: parallel_env(pursuer_obs=pursuer_obs, noise=noise))


@pytest.mark.parametrize("pursuer_obs", ["image", "bearings", "state", "strip"])
def test_many_step_determinism_bit_for_bit(pursuer_obs: str) -> None:
    """Same seed and actions: identical observations (images included, with noise) over several episodes."""
    noise = ImageNoise(pixel_std=0.7, blur_sigma=0.8, drop_probability=0.1)
    strip = StripCamera(position_noise=0.5, intensity_noise=0.05)
    kw = dict(pursuer_obs=pursuer_obs, noise=noise, max_time=1.5, strip=strip)
    a, b = parallel_env(**kw), parallel_env(**kw)
    acts = _actions(np.random.default_rng(3), 400)
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    lit = 0
    for act in acts:
        for agent in (P, E):
            assert oa[agent].dtype == ob[agent].dtype and oa[agent].tobytes() == ob[agent].tobytes()
        lit += int(np.any(oa[P]))
        oa, ra, ta, tra, ia = a.step(act)
        ob, rb, tb, trb, ib = b.step(act)
        assert ra == rb and ta == tb and tra == trb
        np.testing.assert_array_equal(ia[E]["reduced_state"], ib[E]["reduced_state"])
        if not a.agents:
            oa, _ = a.reset()
            ob, _ = b.reset()
    assert lit > 50  # the camera did see the evader: the comparison is not between empty images
    c = parallel_env(**kw)
    oc, _ = c.reset(seed=12)
    oa, _ = a.reset(seed=11)
    assert oc[E].tobytes() != oa[E].tobytes()


# --- physics, rewards and info ------------------------------------------------------------------------------


def test_rewards_are_zero_sum_and_sum_to_the_capture_time() -> None:
    penv = parallel_env(pursuer_obs="state", start=(0.4, 2.5))
    obs, infos = penv.reset(seed=0)
    total = {P: 0.0, E: 0.0}
    steps = 0
    while penv.agents:
        q = infos[P]["reduced_state"]
        u = np.array([1.0, 1.0]) if abs(q[0]) < 0.05 else (np.array([1.0, -1.0]) if q[0] > 0 else np.array([-1.0, 1.0]))
        obs, rew, term, trunc, infos = penv.step({P: u, E: np.array([0.0, 1.0])})
        assert rew[P] == -rew[E]
        for a in total:
            total[a] += rew[a]
        steps += 1
    assert term[P] and term[E] and not trunc[E]
    assert infos[E]["captured"] and infos[E]["region"] == partition.REGION_CAPTURED
    assert total[E] == pytest.approx(infos[E]["capture_time"], abs=1e-12)
    assert total[E] < steps * penv.world.dt  # the last step was cut at the crossing
    assert np.hypot(*infos[E]["reduced_state"]) == pytest.approx(penv.params.l, abs=1e-9)


def test_time_limit_truncates_with_the_remainder() -> None:
    penv = parallel_env(pursuer_obs="state", start=(0.0, -4.0), max_time=0.105, dt=0.01)
    penv.reset(seed=0)
    rewards = []
    while penv.agents:
        _, rew, term, trunc, infos = penv.step({P: np.zeros(2), E: np.array([0.0, -1.0])})
        rewards.append(rew[E])
    assert len(rewards) == 11 and trunc[E] and not term[E]
    assert rewards[-1] == pytest.approx(0.005, abs=1e-12)
    assert sum(rewards) == pytest.approx(0.105, abs=1e-12)
    assert not infos[E]["captured"] and infos[E]["capture_time"] == math.inf


def test_region_names_are_partitions_codes() -> None:
    assert sp.REGION_NAMES[partition.REGION_CAPTURED] == "captured"
    assert sp.REGION_NAMES[partition.REGION_STRAIGHT] == "R_S"
    assert sp.REGION_NAMES[partition.REGION_ROTATE] == "R_R"
    assert len(sp.REGION_NAMES) == len(partition.REGION_NAMES) == 3


def test_info_has_one_schema_from_reset_to_capture_and_to_truncation() -> None:
    """Both agents, every step: the keys and dtypes of INFO_FIELDS; the outcome fields flip only at capture."""
    penv = parallel_env(pursuer_obs="state", max_time=0.1)
    ends = []
    for start, act in (((0.0, 1.035), {P: np.ones(2), E: np.zeros(2)}), ((0.0, 4.0), {P: np.zeros(2), E: np.zeros(2)})):
        _, infos = penv.reset(seed=0, options={"start": start})
        while True:
            assert set(infos) == {P, E} and infos[P] is not infos[E]
            assert infos[P]["reduced_state"] is not infos[E]["reduced_state"]
            for agent in (P, E):
                assert_info_schema(infos[agent])
                np.testing.assert_array_equal(infos[agent]["reduced_state"], penv.world.q)
                assert infos[agent]["time"] == penv.world.t
            if not penv.agents:
                break
            assert not infos[E]["captured"]
            assert infos[E]["region"] == partition.classify_state(*penv.world.q, penv.params)
            _, _, term, trunc, infos = penv.step(act)
        ends.append((term[E], trunc[E], infos[E]))
    (term, trunc, info), (term2, trunc2, info2) = ends
    assert term and not trunc and info["captured"] and info["region"] == partition.REGION_CAPTURED
    assert info["capture_time"] == pytest.approx(0.035, abs=1e-12)
    assert trunc2 and not term2 and not info2["captured"] and info2["capture_time"] == math.inf
    assert info2["region"] == partition.classify_state(*info2["reduced_state"], penv.params)
    assert info2["region"] != partition.REGION_CAPTURED
    assert info2["time"] == pytest.approx(0.1, abs=1e-12)


def test_shaping_adds_the_distance_change() -> None:
    kw = dict(pursuer_obs="state", start=(1.0, 3.0))
    plain, shaped = parallel_env(**kw), parallel_env(shaping=2.0, **kw)
    plain.reset(seed=0)
    shaped.reset(seed=0)
    act = {P: np.array([1.0, 0.5]), E: np.array([0.6, 0.6])}
    r0 = np.hypot(1.0, 3.0)
    _, rp, *_ = plain.step(act)
    _, rs, _, _, info = shaped.step(act)
    assert rs[E] - rp[E] == pytest.approx(2.0 * (np.hypot(*info[E]["reduced_state"]) - r0), abs=1e-12)
    assert rs[P] == -rs[E]


def test_observations_match_the_state_and_stay_in_their_spaces() -> None:
    penv = parallel_env(pursuer_obs="state", max_time=3.0)
    obs, infos = penv.reset(seed=4)
    for act in _actions(np.random.default_rng(5), 400):
        for agent in (P, E):
            assert penv.observation_space(agent).contains(obs[agent])
        q = infos[E]["reduced_state"]
        np.testing.assert_allclose(obs[P], q, rtol=1e-6)
        r = np.hypot(*q)
        np.testing.assert_allclose(obs[E][:5], [q[0], q[1], r, q[0] / r, q[1] / r], rtol=1e-6)
        assert obs[E][7] == float(infos[E]["region"] == partition.REGION_ROTATE)
        assert obs[E][8] == pytest.approx(infos[E]["time"] / 3.0, rel=1e-6)
        # the dict API gives the same vector
        d = penv.policy_observation(E)
        np.testing.assert_array_equal(sp.evader_observation_vector(d, penv.params, 3.0), obs[E])
        obs, _, _, _, infos = penv.step(act)
        if not penv.agents:
            obs, infos = penv.reset()
        np.testing.assert_allclose(
            obs[E][5:7],
            [
                0.5 * (act[P][0] + act[P][1]) if penv.world.k else 0.0,
                0.5 * (act[P][1] - act[P][0]) if penv.world.k else 0.0,
            ],
            atol=1e-6,
        )


def test_evader_velocity_is_reduced_frame_and_clipped_to_the_disc() -> None:
    penv = parallel_env(pursuer_obs="state", start=(0.0, 3.0))
    penv.reset(seed=0)
    # Pursuer still; evader action (1, 1) -> speed Ve along the pursuer's (x right, y forward) diagonal.
    _, _, _, _, infos = penv.step({P: np.zeros(2), E: np.array([1.0, 1.0])})
    d = infos[E]["reduced_state"] - np.array([0.0, 3.0])
    np.testing.assert_allclose(d, 0.5 * 0.01 * np.array([1, 1]) / np.sqrt(2), atol=1e-15)
    pose = penv.world.pose
    np.testing.assert_allclose(penv.world.evader, (0.5 * 0.01 / np.sqrt(2), 3.0 + 0.5 * 0.01 / np.sqrt(2)))
    assert pose == (0.0, 0.0, math.pi / 2)


def test_out_of_range_wheel_speeds_are_clipped() -> None:
    a, b = parallel_env(pursuer_obs="state", start=(2.0, 2.0)), parallel_env(pursuer_obs="state", start=(2.0, 2.0))
    a.reset(seed=0)
    b.reset(seed=0)
    _, _, _, _, ia = a.step({P: np.array([7.0, -3.0]), E: np.array([3.0, 4.0])})
    _, _, _, _, ib = b.step({P: np.array([1.0, -1.0]), E: np.array([0.6, 0.8])})
    np.testing.assert_array_equal(ia[E]["reduced_state"], ib[E]["reduced_state"])


# --- bad input -------------------------------------------------------------------------------------


@pytest.mark.parametrize("agent", [P, E])
@pytest.mark.parametrize(
    "bad",
    [np.array([np.nan, 0.0]), np.array([0.0, np.inf]), np.array([1.0, 2.0, 3.0]), 0.5, np.array([0.5j, 0]), ["1", "0"]],
)
def test_bad_actions_raise_value_error_naming_the_agent(agent: str, bad) -> None:
    penv = parallel_env(pursuer_obs="state")
    penv.reset(seed=0)
    act = {P: np.zeros(2), E: np.zeros(2), agent: bad}
    with pytest.raises(ValueError, match=agent):
        penv.step(act)


def test_missing_or_unknown_agents_raise() -> None:
    penv = parallel_env(pursuer_obs="state")
    penv.reset(seed=0)
    with pytest.raises(ValueError, match="missing"):
        penv.step({P: np.zeros(2)})
    with pytest.raises(ValueError, match="unknown"):
        penv.step({P: np.zeros(2), "evader_1": np.zeros(2)})
    with pytest.raises(ValueError, match="dict"):
        penv.step([np.zeros(2), np.zeros(2)])


def test_step_before_reset_and_after_the_end_raise() -> None:
    penv = parallel_env(pursuer_obs="state", max_time=0.02)
    act = {P: np.zeros(2), E: np.zeros(2)}
    with pytest.raises(EpisodeEndedError, match="reset"):
        penv.step(act)
    penv.reset(seed=0)
    penv.step(act)
    penv.step(act)
    assert penv.agents == []
    with pytest.raises(EpisodeEndedError, match="after the episode ended"):
        penv.step(act)
    with pytest.raises(RuntimeError):  # also a RuntimeError (and gymnasium's ResetNeeded)
        penv.step(act)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"pursuer_obs": "lidar"}, "pursuer_obs"),
        ({"camera": "fisheye"}, "camera"),
        ({"evader_body": "spinning"}, "evader_body"),
        ({"dt": 0.0}, "dt"),
        ({"max_time": float("inf")}, "max_time"),
        ({"start": (0.1, 0.2)}, "capture circle"),
        ({"start": (1.0, np.nan)}, "start"),
        ({"render_mode": "ansi"}, "render_mode"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"noise": 0.5}, "noise"),
        ({"shaping": -1.0}, "shaping"),
    ],
)
def test_bad_construction_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        parallel_env(**kwargs)


def test_reset_start_option_and_its_bound() -> None:
    penv = parallel_env(pursuer_obs="state")
    _, infos = penv.reset(seed=0, options={"start": (1.5, -2.0)})
    np.testing.assert_allclose(infos[P]["reduced_state"], [1.5, -2.0], atol=1e-15)  # cos(pi/2) ~ 6e-17
    with pytest.raises(ValueError, match="start_radius_max"):
        penv.reset(options={"start": (30.0, 0.0)})


def test_random_starts_cover_the_annulus() -> None:
    penv = parallel_env(pursuer_obs="state")
    penv.reset(seed=0)
    q = np.array([penv.reset()[1][P]["reduced_state"] for _ in range(2000)])
    r = np.hypot(q[:, 0], q[:, 1])
    assert r.min() >= 1.05 and r.max() <= 5.0
    # uniform over the area: P(r < 3.05) = (3.05^2 - 1.05^2) / (5^2 - 1.05^2)
    assert np.mean(r < 3.05) == pytest.approx((3.05**2 - 1.05**2) / (25 - 1.05**2), abs=0.04)
    phi = np.arctan2(q[:, 0], q[:, 1])
    assert np.histogram(phi, bins=4, range=(-np.pi, np.pi))[0].min() > 400


# --- cameras and bearings ----------------------------------------------------------------------------


def test_image_observation_is_the_camera_image() -> None:
    penv = parallel_env(pursuer_obs="image", start=(0.3, 3.0))
    obs, _ = penv.reset(seed=0)
    g = penv.world
    ref = MarkerSensor(g.camera, g.pattern).render(g.pose, g.evader, g.heading, None)
    assert obs[P].shape == (480, 640, 3) and obs[P].dtype == np.uint8
    np.testing.assert_array_equal(obs[P], ref)
    assert np.count_nonzero(obs[P]) > 100


@pytest.mark.parametrize("camera", ["conventional", "omnidirectional"])
def test_bearings_observation_matches_the_true_bearings(camera: str) -> None:
    penv = parallel_env(pursuer_obs="bearings", camera=camera, start=(-0.8, 3.0), evader_body="fixed")
    obs, _ = penv.reset(seed=0)
    g = penv.world
    for _ in range(20):
        obs, *_ = penv.step({P: np.array([0.3, 0.5]), E: np.array([0.5, 0.2])})
        pts = g.camera.to_camera_frame(g.pattern.world_points(*g.evader, g.heading), np.array(g.pose))
        true = g.camera.bearing(pts)
        got = sp.bearings_from_observation(obs[P])
        found = np.isfinite(got)
        assert found.sum() >= 7
        # Markers whose discs do not touch another's are read back within the rendering's resolution
        # (a few hundredths of a pixel); overlapping discs blend, which shifts a centroid by ~1 px.
        px, _ = g.camera.project(pts)
        radii = marker_radii_px(g.camera, g.pattern, pts)
        gap = np.linalg.norm(px[:, None] - px[None], axis=-1) - radii[:, None] - radii[None] + np.eye(len(px)) * 1e9
        isolated = found & (gap.min(axis=1) > 2.0)
        assert isolated.sum() >= 3
        np.testing.assert_allclose(got[isolated], true[isolated], atol=1e-3)
        np.testing.assert_allclose(got[found], true[found], atol=0.02)


def test_camera_instance_is_accepted() -> None:
    cam = PinholeCamera.from_half_fov(math.radians(70), width=320, height=240)
    penv = parallel_env(camera=cam)
    obs, _ = penv.reset(seed=0)
    assert obs[P].shape == (240, 320, 3)
    assert penv.observation_space(P).shape == (240, 320, 3)


# --- pickling, SuperSuit and the global state ---------------------------------------------------------------


@pytest.mark.parametrize("pursuer_obs", ["state", "image", "bearings", "strip"])
def test_env_pickles_mid_episode_and_continues_identically(pursuer_obs: str) -> None:
    strip = StripCamera(position_noise=0.3, intensity_noise=0.05)
    penv = parallel_env(pursuer_obs=pursuer_obs, noise=ImageNoise(pixel_std=0.3), start=(0.5, 3.0), strip=strip)
    penv.reset(seed=5)
    acts = _actions(np.random.default_rng(0), 30)
    for act in acts[:10]:
        penv.step(act)
    clone = pickle.loads(pickle.dumps(penv))
    for act in acts[10:]:
        oa = penv.step(act)[0]
        ob = clone.step(act)[0]
        assert oa[P].tobytes() == ob[P].tobytes() and oa[E].tobytes() == ob[E].tobytes()


def test_supersuit_vector_conversion() -> None:
    ss = pytest.importorskip("supersuit")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        penv = ss.pad_observations_v0(parallel_env(pursuer_obs="state", max_time=0.5))
        venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(penv), 2, num_cpus=1, base_class="gymnasium")
        obs, _ = venv.reset(seed=0)
        assert obs.shape == (4, 9)
        for _ in range(80):  # through an episode end and the autoreset
            obs, rew, term, trunc, _ = venv.step(np.full((4, 2), 0.5, dtype=np.float32))
        assert obs.shape == (4, 9) and np.all(np.isfinite(obs))
        venv.close()


def test_state_is_the_evader_vector() -> None:
    penv = parallel_env(pursuer_obs="state")
    obs, _ = penv.reset(seed=0)
    np.testing.assert_array_equal(penv.state(), obs[E])
    assert penv.state_space.contains(penv.state())


def test_policy_observation_is_simulates_dict() -> None:
    penv = parallel_env(pursuer_obs="state", start=(1.0, 2.0))
    penv.reset(seed=0)
    penv.step({P: np.array([0.2, 0.9]), E: np.array([0.1, -0.3])})
    g = penv.world
    d = penv.policy_observation(E)
    ref = evader_observation(np.array(g.pose), np.array(g.evader), g.t, np.array([0.2, 0.9]), g.dt)
    ref["body_heading"] = g.heading
    assert d.keys() == ref.keys()
    for key in ref:
        np.testing.assert_array_equal(d[key], ref[key])
    np.testing.assert_array_equal(penv.policy_observation(P), g.q)
    with pytest.raises(ValueError, match="unknown agent"):
        penv.policy_observation("referee")


@pytest.mark.slow
@pytest.mark.parametrize("pursuer_obs", ["state", "image"])
def test_soak_short(pursuer_obs: str) -> None:
    """scripts/soak.py's check, shorter: no exception, no NaN, flat memory."""
    from pursuit_env.experiments.soak import soak

    r = soak(pursuer_obs, 40_000, seed=1)
    assert r["exceptions"] == 0, r["first_error"]
    assert r["non_finite"] == 0
    assert r["episodes"] > 10
    assert not r["rss_growth_mb"] > 20.0
