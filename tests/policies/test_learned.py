"""LearnedEvader / LearnedPursuer: metadata, layout and parameter checks, the act() arithmetic, and the safe
export (weights .npz + JSON) that rebuilds SB3's policy and predicts exactly what the SB3 model predicts."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from policies import model_io
from policies.learned import (
    METADATA_FORMAT,
    LearnedEvader,
    LearnedPursuer,
    check_observation_layout,
    export_policy,
    export_safe,
    load_metadata,
    model_files,
    model_paths,
    observation_layout,
    params_from_dict,
    params_to_dict,
    save_metadata,
)
from pursuit_env.envs import spaces as sp
from pursuit_env.game.engine import evader_observation
from pursuit_env.params import GameParams

MAX_TIME, R_MAX = 6.0, 4.0


class FakeModel:
    """An SB3-like model returning a fixed action and recording what it saw."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = np.asarray(action, dtype=np.float32)
        self.seen: list[np.ndarray] = []

    def predict(self, obs: np.ndarray, deterministic: bool = False) -> tuple[np.ndarray, None]:
        assert deterministic
        self.seen.append(np.array(obs))
        return self.action, None


def _meta(
    role: str, params: GameParams | None = None, max_time: float = 20.0, algo: str = "ppo", r_max: float | None = None
) -> dict:
    meta = {
        "format": METADATA_FORMAT,
        "role": role,
        "algo": algo,
        "params": params_to_dict(params or GameParams()),
        "dt": 0.05,
        "max_time": max_time,
        "observation": observation_layout(role),
    }
    if r_max is not None:
        meta["start_distribution"] = {"kind": "annulus", "r_max": r_max}
    return meta


# --- SB3 models of the two roles, untrained, with seeded random weights ------------------------------------------


def sb3_model(algo: str, role: str, params: GameParams | None = None, seed: int = 0, **policy_kwargs: Any) -> Any:
    """An SB3 model of ``algo`` on the ``role``'s single-agent env (MAX_TIME, R_MAX), its weights perturbed by
    seeded noise so that they are nobody's default initialization."""
    sb3 = pytest.importorskip("stable_baselines3")
    import torch as th

    from policies.registry import make_evader, make_pursuer
    from pursuit_env.envs.single_agent import EvaderEnv, PursuerEnv

    params = params or GameParams()
    common = dict(params=params, dt=0.05, max_time=MAX_TIME, start_radius_max=R_MAX)
    if role == "evader":
        env = EvaderEnv(make_pursuer("feedback"), **common)
    else:
        env = PursuerEnv(make_evader("random"), pursuer_obs="state", **common)
    kw: dict[str, Any] = dict(policy_kwargs={"net_arch": [16, 16], **policy_kwargs}, device="cpu", seed=seed)
    if algo in ("sac", "td3", "ddpg"):
        kw["buffer_size"] = 100
    if algo == "ppo":
        kw.update(n_steps=32, batch_size=32)
    model = getattr(sb3, algo.upper())("MlpPolicy", env, **kw)
    gen = th.Generator().manual_seed(seed + 1)
    with th.no_grad():
        for t in model.policy.state_dict().values():
            t.add_(0.3 * th.randn(t.shape, generator=gen))
    return model


def model_metadata(role: str, algo: str, params: GameParams | None = None) -> dict:
    """Metadata of an `sb3_model` (as training writes it, without the file stamps)."""
    meta = _meta(role, params, max_time=MAX_TIME, algo=algo, r_max=R_MAX)
    del meta["format"]
    return meta


def observation_batch(role: str, n: int = 64, seed: int = 0) -> np.ndarray:
    """``n`` observations of the role's layout, inside and a little outside the env's Box."""
    rng = np.random.default_rng(seed)
    if role == "evader":
        vec = rng.uniform(-1.2, 1.2, (n, sp.N_EVADER_OBS))
        vec[:, :3] *= R_MAX
        return vec.astype(np.float32)
    return rng.uniform(-R_MAX, R_MAX, (n, 2)).astype(np.float32)


def save_safe(tmp_path: Path, algo: str = "ppo", role: str = "evader", name: str = "m", **kw: Any) -> tuple[Any, Path]:
    """An `sb3_model` exported to ``tmp_path / name`` (.npz + .json); returns (model, path prefix)."""
    params = kw.pop("params", None)
    model = sb3_model(algo, role, params, **kw)
    export_policy(model, tmp_path / name, model_metadata(role, algo, params))
    return model, tmp_path / name


def test_model_paths_accept_prefix_suffixes_and_folder(tmp_path):
    assert model_paths(tmp_path / "m") == (tmp_path / "m.zip", tmp_path / "m.json")
    assert model_paths(tmp_path / "m.zip") == (tmp_path / "m.zip", tmp_path / "m.json")
    assert model_paths(tmp_path / "m.json") == (tmp_path / "m.zip", tmp_path / "m.json")
    assert model_paths(tmp_path / "m.npz") == (tmp_path / "m.zip", tmp_path / "m.json")
    assert model_paths(tmp_path) == (tmp_path / "model.zip", tmp_path / "model.json")
    assert model_files(tmp_path / "m.zip").weights == tmp_path / "m.npz"
    assert model_files(tmp_path).weights == tmp_path / "model.npz"


def test_params_round_trip_and_bad_dict():
    p = GameParams(v_pursuer=2.0, v_evader=0.7, b=0.5, l=0.8)
    assert params_from_dict(json.loads(json.dumps(params_to_dict(p)))) == p
    with pytest.raises(ValueError, match="v_pursuer, v_evader, b and l"):
        params_from_dict({"v_pursuer": 1.0})


def test_metadata_round_trips_and_is_checked(tmp_path):
    meta = {**_meta("evader"), "seed": 3, "evaluations": [{"mean_regret": -0.25, "arr": np.arange(2)}]}
    path = save_metadata(tmp_path / "m", meta)
    back = load_metadata(tmp_path / "m")
    assert path == tmp_path / "m.json"
    assert back["seed"] == 3 and back["evaluations"][0]["arr"] == [0, 1]
    assert params_from_dict(back["params"]) == GameParams()
    with pytest.raises(ValueError, match="no model at .*missing: expected .*missing.npz"):
        load_metadata(tmp_path / "missing")
    (tmp_path / "bad.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="is not a"):
        load_metadata(tmp_path / "bad")
    (tmp_path / "short.json").write_text(json.dumps({"format": METADATA_FORMAT, "role": "evader"}))
    with pytest.raises(ValueError, match="lacks 'algo'"):
        load_metadata(tmp_path / "short")


def test_layout_and_role_mismatch_fail_clearly():
    meta = _meta("evader")
    check_observation_layout(meta, "evader")
    with pytest.raises(ValueError, match="trained as the 'evader'"):
        check_observation_layout(meta, "pursuer")
    old = {**meta, "observation": {"version": 0, "fields": ["x", "y"]}}
    with pytest.raises(ValueError, match="observation layout v0"):
        LearnedEvader(model=FakeModel([0, 1]), metadata=old)
    with pytest.raises(ValueError, match="needs its metadata"):
        LearnedEvader(model=FakeModel([0, 1]))
    with pytest.raises(ValueError, match="needs a model path"):
        LearnedPursuer()


def test_other_params_fail_at_load_and_at_reset():
    meta = _meta("evader")
    other = GameParams(v_evader=0.4)
    with pytest.raises(ValueError, match="trained for GameParams"):
        LearnedEvader(model=FakeModel([0, 1]), metadata=meta, params=other)
    ev = LearnedEvader(model=FakeModel([0, 1]), metadata=meta)
    with pytest.raises(ValueError, match="retrain it for these parameters"):
        ev.reset(other, np.random.default_rng(0), 0.01)


def test_learned_evader_sees_the_env_vector_and_moves_at_most_ve():
    params = GameParams()
    model = FakeModel([3.0, 4.0])  # outside the unit disc: clipped to Ve along (0.6, 0.8)
    ev = LearnedEvader(model=model, metadata=_meta("evader", max_time=10.0))
    ev.reset(params, np.random.default_rng(0), 0.01)
    pose, e = np.array([0.3, -0.2, 1.0]), np.array([2.0, 1.5])
    obs = evader_observation(pose, e, 2.5, np.array([0.5, -0.5]), 0.01)
    v = ev.act(obs)
    np.testing.assert_allclose(v, params.v_evader * np.array([0.6, 0.8]))
    np.testing.assert_array_equal(model.seen[0], sp.evader_observation_vector(obs, params, 10.0))
    assert model.seen[0][-1] == pytest.approx(0.25)  # time / the training max_time


def test_learned_pursuer_observes_the_state_and_clips_wheel_speeds():
    params = GameParams()
    model = FakeModel([5.0, -0.5])
    pu = LearnedPursuer(model=model, metadata=_meta("pursuer"))
    assert pu.observation_kind == "state"
    pu.reset(params, np.random.default_rng(0), 0.01)
    np.testing.assert_allclose(pu.act(np.array([1.5, 2.0])), [params.v_pursuer, -0.5])
    assert model.seen[0].dtype == np.float32 and model.seen[0].tolist() == [1.5, 2.0]
    with pytest.raises(ValueError, match="reduced state"):
        pu.act(np.zeros(3))


# --- the safe export: format and bit-for-bit predictions -----------------------------------------------------------


PARITY_CASES = [
    ("ppo", "evader", {}),
    ("ppo", "pursuer", {}),
    ("a2c", "pursuer", {}),
    ("sac", "evader", {}),
    ("sac", "pursuer", {"params": GameParams(v_pursuer=2.0, v_evader=0.7)}),  # actions unscaled to [-2, 2]
    ("td3", "evader", {}),
    ("ddpg", "pursuer", {}),
]


@pytest.mark.parametrize(("algo", "role", "kw"), PARITY_CASES, ids=[f"{a}-{r}" for a, r, _ in PARITY_CASES])
def test_the_safe_export_predicts_exactly_what_the_sb3_model_predicts(tmp_path, algo, role, kw):
    model, path = save_safe(tmp_path, algo, role, **kw)
    files = model_files(path)
    assert files.weights.is_file() and files.metadata.is_file() and not files.zip.exists()
    policy = model_io.load_policy(path)
    assert type(policy) is type(model.policy) and policy is not model.policy
    obs = observation_batch(role)
    want = model.predict(obs, deterministic=True)[0]
    got = policy.predict(obs, deterministic=True)[0]
    assert got.dtype == want.dtype and got.shape == (len(obs), 2)
    np.testing.assert_array_equal(got, want)  # bit for bit
    one = policy.predict(obs[3], deterministic=True)[0]  # one observation (a batch of one may round differently)
    np.testing.assert_array_equal(one, model.predict(obs[3], deterministic=True)[0])
    assert np.unique(want, axis=0).shape[0] > len(obs) // 2  # the network does depend on the observation
    # the policy the registry's class plays is this network
    cls = LearnedEvader if role == "evader" else LearnedPursuer
    learned = cls(path, params=kw.get("params", GameParams()))
    np.testing.assert_array_equal(learned.model.predict(obs, deterministic=True)[0], want)


def test_other_architectures_round_trip_exactly(tmp_path):
    from torch import nn

    arch = {"net_arch": {"pi": [8], "vf": [16, 8]}, "activation_fn": nn.ReLU, "share_features_extractor": False}
    cases = [("ppo", {**arch, "ortho_init": False}), ("sac", {"net_arch": {"pi": [8, 8], "qf": [4]}}), ("td3", {})]
    for i, (algo, kw) in enumerate(cases):
        model, path = save_safe(tmp_path, algo, "evader", name=f"m{i}", **kw)
        obs = observation_batch("evader", seed=i)
        got = model_io.load_policy(path).predict(obs, deterministic=True)[0]
        np.testing.assert_array_equal(got, model.predict(obs, deterministic=True)[0])
    spec = load_metadata(tmp_path / "m0")["policy"]
    assert spec["kwargs"]["net_arch"] == {"pi": [8], "vf": [16, 8]} and spec["kwargs"]["activation_fn"] == "ReLU"


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_gsde_policies_round_trip_exactly(tmp_path, algo):
    sb3 = pytest.importorskip("stable_baselines3")
    from policies.registry import make_pursuer
    from pursuit_env.envs.single_agent import EvaderEnv

    env = EvaderEnv(make_pursuer("feedback"), max_time=MAX_TIME, start_radius_max=R_MAX)
    kw: dict[str, Any] = dict(n_steps=32, batch_size=32) if algo == "ppo" else dict(buffer_size=100)
    model = getattr(sb3, algo.upper())("MlpPolicy", env, use_sde=True, device="cpu", seed=3, **kw)
    export_policy(model, tmp_path / "sde", model_metadata("evader", algo))
    assert load_metadata(tmp_path / "sde")["policy"]["kwargs"]["use_sde"] is True
    obs = observation_batch("evader")
    got = model_io.load_policy(tmp_path / "sde").predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(got, model.predict(obs, deterministic=True)[0])


def test_the_metadata_describes_the_network(tmp_path):
    model, path = save_safe(tmp_path, "sac", "pursuer")
    meta = load_metadata(path)
    assert meta["format_version"] == 2
    spec = meta["policy"]
    assert spec["format"] == model_io.POLICY_FORMAT and spec["class"] == "SACPolicy"
    assert spec["observation_space"] == {
        "type": "Box",
        "shape": [2],
        "dtype": "float32",
        "low": [-R_MAX - 1.5 * MAX_TIME] * 2,
        "high": [R_MAX + 1.5 * MAX_TIME] * 2,
    }
    assert spec["action_space"]["low"] == [-1.0, -1.0] and spec["action_space"]["high"] == [1.0, 1.0]
    assert spec["kwargs"] == {
        "net_arch": [16, 16],
        "activation_fn": "ReLU",
        "use_sde": False,
        "log_std_init": -3.0,
        "use_expln": False,
        "clip_mean": 2.0,
        "n_critics": 2,
        "share_features_extractor": False,
        "normalize_images": True,
    }
    with np.load(model_files(path).weights, allow_pickle=False) as npz:
        assert sorted(npz.files) == sorted(model.policy.state_dict())
    assert spec["weights"] == {"sha256": model_io.file_sha256(model_files(path).weights)}


def test_export_refuses_what_the_safe_loader_could_not_rebuild(tmp_path):
    from torch import nn

    model = sb3_model("ppo", "evader", activation_fn=nn.Softplus)
    with pytest.raises(ValueError, match="cannot export activation .*Softplus"):
        export_policy(model, tmp_path / "x", model_metadata("evader", "ppo"))
    model = sb3_model("ppo", "evader")
    with pytest.raises(ValueError, match=r"says 'sac' \(policy SACPolicy\), the model has ActorCriticPolicy"):
        export_policy(model, tmp_path / "x", model_metadata("evader", "sac"))
    with pytest.raises(ValueError, match="observes \\(9,\\).*pursuer"):
        export_policy(model, tmp_path / "x", model_metadata("pursuer", "ppo"))
    assert not model_files(tmp_path / "x").weights.exists()


def test_export_safe_turns_a_trusted_zip_into_the_safe_export(tmp_path, capsys):
    model = sb3_model("td3", "evader")
    path = tmp_path / "old"
    model.save(str(path) + ".zip")
    save_metadata(path, model_metadata("evader", "td3"))  # the metadata of a model saved before the safe format
    assert load_metadata(path)["format_version"] == 1
    with pytest.raises(model_io.UntrustedModelError, match="export .*old.zip"):
        LearnedEvader(path)
    assert export_safe(str(path) + ".zip") == tmp_path / "old.npz"
    obs = observation_batch("evader")
    np.testing.assert_array_equal(
        LearnedEvader(path).model.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )
    assert load_metadata(path)["format_version"] == 2
    # the same from the command line
    model.save(str(tmp_path / "cli.zip"))
    save_metadata(tmp_path / "cli", model_metadata("evader", "td3"))
    assert model_io.main(["export", str(tmp_path / "cli")]) == 0
    assert "wrote" in capsys.readouterr().out and (tmp_path / "cli.npz").is_file()
    with pytest.raises(SystemExit) as err:
        model_io.main(["export", str(tmp_path / "nothing")])
    assert err.value.code == 2 and "no model at" in capsys.readouterr().err


# --- evaders that turn their own body (evader_body="controlled", Evader-v1) -----------------------------------


def _body_meta() -> dict:
    meta = _meta("evader", max_time=MAX_TIME, r_max=R_MAX)
    meta["evader_body"] = "controlled"
    meta["observation"] = observation_layout("evader", controlled_body=True)
    return meta


def test_a_body_turning_evader_observes_its_body_and_returns_its_turn_rate() -> None:
    from pursuit_env.game.engine import MAX_BODY_RATE

    model = FakeModel([0.6, 0.8, -0.5])
    evader = LearnedEvader(model=model, metadata=_body_meta())
    assert evader.evader_body == "controlled"
    evader.reset(GameParams(), np.random.default_rng(0), 0.05)
    pose, position = np.array([0.0, 0.0, np.pi / 2]), np.array([1.0, 2.0])
    obs = evader_observation(pose, position, 0.5, np.zeros(2), 0.05)
    obs["body_heading"] = 0.3
    out = evader.act(obs)
    assert out.shape == (3,)
    np.testing.assert_allclose(out[:2], GameParams().v_evader * np.array([0.6, 0.8]), rtol=1e-6)
    assert out[2] == pytest.approx(-0.5 * MAX_BODY_RATE)
    seen = model.seen[-1]
    assert seen.shape == (sp.N_EVADER_OBS + 2,)
    want = sp.body_relative_heading(tuple(pose), tuple(position), 0.3)
    np.testing.assert_allclose(seen[-2:], want, rtol=1e-6)
    del obs["body_heading"]
    with pytest.raises(ValueError, match="body_heading"):
        evader.act(obs)


def test_the_body_layout_and_the_body_mode_must_agree() -> None:
    meta = _body_meta()
    meta["observation"] = observation_layout("evader")  # trained without the body fields, yet "controlled"
    with pytest.raises(ValueError, match="retrain"):
        LearnedEvader(model=FakeModel([0.0, 0.0, 0.0]), metadata=meta)
    plain = _meta("evader")
    assert LearnedEvader(model=FakeModel([0.0, 0.0]), metadata=plain).evader_body == "velocity"
    bad = {**_body_meta(), "evader_body": "sideways"}
    with pytest.raises(ValueError, match="evader_body"):
        LearnedEvader(model=FakeModel([0.0, 0.0, 0.0]), metadata=bad)
    pursuer = {**_meta("pursuer"), "evader_body": "controlled"}
    with pytest.raises(ValueError, match="evader_body"):
        LearnedPursuer(model=FakeModel([0.0, 0.0]), metadata=pursuer)


def test_a_body_turning_evaders_spaces_have_the_body_fields_and_the_rate() -> None:
    obs_space, act_space = model_io.expected_spaces(_body_meta())
    assert obs_space.shape == (sp.N_EVADER_OBS + 2,) and act_space.shape == (3,)
    model_io.check_spaces(obs_space, act_space, _body_meta(), "test")
    plain_obs, plain_act = model_io.expected_spaces(_meta("evader", max_time=MAX_TIME, r_max=R_MAX))
    with pytest.raises(ValueError, match="observes"):
        model_io.check_spaces(plain_obs, plain_act, _body_meta(), "test")


# --- a pursuer on its markers' bearings (issue 16) ----------------------------------------------------------------


def _bearings_meta(camera: str = "omnidirectional") -> dict:
    meta = _meta("pursuer", r_max=R_MAX)
    meta.update(
        observation=observation_layout("pursuer", pursuer_obs="bearings"), pursuer_obs="bearings", camera=camera
    )
    return meta


def test_a_bearings_pursuer_observes_the_bearings_through_its_camera_in_simulate() -> None:
    from policies import OptimalEvader
    from pursuit_env.envs.simulate import simulate

    model = FakeModel(np.array([0.4, 0.6]))
    pursuer = LearnedPursuer(model=model, metadata=_bearings_meta())
    assert pursuer.observation_kind == "bearings" and pursuer.camera == "omnidirectional"
    ep = simulate(pursuer, OptimalEvader(), (0.5, 2.0), dt=0.05, max_time=0.5, seed=0)
    assert len(model.seen) == len(ep.wheel_speeds) > 0
    seen = np.array(model.seen)
    assert seen.shape[1] == 27 and seen.dtype == np.float32
    assert seen[:, 2::3].mean() > 0.9  # the omnidirectional camera sees (nearly) every marker
    np.testing.assert_allclose(ep.wheel_speeds, np.tile([0.4, 0.6], (len(ep.wheel_speeds), 1)), atol=1e-7)
    with pytest.raises(ValueError, match=r"bearings \(27,\)"):
        pursuer.act(np.zeros(2, dtype=np.float32))
    state = LearnedPursuer(model=FakeModel(np.zeros(2)), metadata=_meta("pursuer"))
    assert state.observation_kind == "state" and state.camera is None


def test_the_bearings_metadata_is_checked() -> None:
    good = _bearings_meta()
    assert observation_layout("pursuer", pursuer_obs="bearings")["kind"] == "pursuer-bearings"
    obs_space, _ = model_io.expected_spaces(good)
    assert obs_space == sp.bearings_space(9)
    for change, match in [
        ({"camera": None}, "camera"),
        ({"camera": "fisheye"}, "camera"),
        ({"pursuer_obs": "pixels"}, "pursuer_obs"),
        ({"symmetry": "mirror"}, "symmetry"),
        ({"observation": observation_layout("pursuer")}, "layout"),
    ]:
        with pytest.raises(ValueError, match=match):
            LearnedPursuer(model=FakeModel(np.zeros(2)), metadata={**good, **change})
    evader = {**_meta("evader"), "pursuer_obs": "bearings", "camera": "omnidirectional"}
    with pytest.raises(ValueError, match="pursuer's observation"):
        LearnedEvader(model=FakeModel(np.zeros(2)), metadata=evader)
    with pytest.raises(ValueError, match="pursuer's observation"):
        observation_layout("evader", pursuer_obs="bearings")


# --- the strip pursuer's CNN (policies.strip_cnn) through the safe export -----------------------------------------


def _strip_cnn_model(width: int = 32, seed: int = 0) -> tuple[Any, dict]:
    sb3 = pytest.importorskip("stable_baselines3")
    import torch as th

    from policies.registry import make_evader
    from policies.strip_cnn import StripCNN
    from pursuit_env.cameras.strip import StripCamera
    from pursuit_env.envs.single_agent import PursuerEnv

    strip = StripCamera(width=width)
    env = PursuerEnv(make_evader("random"), pursuer_obs="strip", strip=strip, dt=0.05, max_time=MAX_TIME)
    kwargs = {"width": width, "channels": [4, 8], "features_dim": 16}
    model = sb3.PPO(
        "MlpPolicy",
        env,
        n_steps=32,
        batch_size=32,
        device="cpu",
        seed=seed,
        policy_kwargs={"net_arch": [16], "features_extractor_class": StripCNN, "features_extractor_kwargs": kwargs},
    )
    gen = th.Generator().manual_seed(seed + 1)
    with th.no_grad():
        for t in model.policy.state_dict().values():
            t.add_(0.3 * th.randn(t.shape, generator=gen))
    meta = _meta("pursuer", max_time=MAX_TIME)
    del meta["format"]
    meta.update(
        observation=observation_layout("pursuer", pursuer_obs="strip", strip_width=width),
        pursuer_obs="strip",
        strip={"width": width, "min_radius": 0.5, "position_noise": 0.0, "intensity_noise": 0.0},
    )
    return model, meta


def test_the_strip_cnn_round_trips_exactly_through_the_safe_export(tmp_path) -> None:
    from policies.strip_cnn import StripCNN

    model, meta = _strip_cnn_model()
    path = tmp_path / "cnn"
    saved = export_policy(model, path, meta)
    assert saved["policy"]["kwargs"]["features_extractor"] == {
        "class": "StripCNN",
        "width": 32,
        "channels": [4, 8],
        "features_dim": 16,
    }
    policy = model_io.load_policy(path)
    assert isinstance(policy.features_extractor, StripCNN)
    obs = np.random.default_rng(0).uniform(0, 1, (40, 96)).astype(np.float32)
    want = model.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(policy.predict(obs, deterministic=True)[0], want)
    assert np.unique(want, axis=0).shape[0] > 20
    pursuer = LearnedPursuer(path)
    assert pursuer.observation_kind == "strip" and pursuer.strip.width == 32


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"class": "NatureCNN"}, "allow-list"),
        ({"channels": [4, 8, 8, 8, 8]}, "channels"),
        ({"channels": [4, 1000]}, r"channels\[1\]"),
        ({"features_dim": 10**6}, "features_dim"),
        ({"width": 64}, "strip of"),
        ({"stride": 3}, "unknown keys"),
    ],
)
def test_the_loader_refuses_a_strip_cnn_it_should_not_build(tmp_path, change, match) -> None:
    model, meta = _strip_cnn_model()
    path = tmp_path / "cnn"
    saved = export_policy(model, path, meta)
    saved["policy"]["kwargs"]["features_extractor"].update(change)
    save_metadata(path, saved)
    with pytest.raises(ValueError, match=match):
        model_io.load_policy(path)
