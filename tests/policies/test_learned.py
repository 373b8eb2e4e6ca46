"""LearnedEvader / LearnedPursuer: metadata, layout and parameter checks, and the act() arithmetic."""

from __future__ import annotations

import json

import numpy as np
import pytest

from policies.learned import (
    METADATA_FORMAT,
    LearnedEvader,
    LearnedPursuer,
    check_observation_layout,
    load_metadata,
    model_paths,
    observation_layout,
    params_from_dict,
    params_to_dict,
    save_metadata,
)
from pursuit_env.envs import spaces as sp
from pursuit_env.game.simulate import evader_observation
from pursuit_env.params import GameParams


class FakeModel:
    """An SB3-like model returning a fixed action and recording what it saw."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = np.asarray(action, dtype=np.float32)
        self.seen: list[np.ndarray] = []

    def predict(self, obs: np.ndarray, deterministic: bool = False) -> tuple[np.ndarray, None]:
        assert deterministic
        self.seen.append(np.array(obs))
        return self.action, None


def _meta(role: str, params: GameParams | None = None, max_time: float = 20.0) -> dict:
    return {
        "format": METADATA_FORMAT,
        "role": role,
        "algo": "ppo",
        "params": params_to_dict(params or GameParams()),
        "dt": 0.05,
        "max_time": max_time,
        "observation": observation_layout(role),
    }


def test_model_paths_accept_prefix_suffixes_and_folder(tmp_path):
    assert model_paths(tmp_path / "m") == (tmp_path / "m.zip", tmp_path / "m.json")
    assert model_paths(tmp_path / "m.zip") == (tmp_path / "m.zip", tmp_path / "m.json")
    assert model_paths(tmp_path / "m.json") == (tmp_path / "m.zip", tmp_path / "m.json")
    assert model_paths(tmp_path) == (tmp_path / "model.zip", tmp_path / "model.json")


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
    with pytest.raises(ValueError, match="no metadata file"):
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
