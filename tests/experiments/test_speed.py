import numpy as np

from pursuit_env import GameParams
from pursuit_env.experiments import speed, speed_peers


def test_batched_rate_counts_game_steps():
    calls = []
    rate = speed.batched_rate(calls.append, [1, 2, 3], n=500, budget=0.05)
    assert rate > 0 and set(calls) <= {1, 2, 3}
    assert len(calls) % 4 == 0  # 2,000 // 500 steps per chunk


def test_numpy_floor_is_the_games_step():
    floor = speed.NumpyFloor(64, feedback=True, params=GameParams())
    pose, e = floor.pose.copy(), floor.e.copy()
    action = np.zeros((64, 2))
    floor.step(action)
    moved = np.hypot(*(floor.pose[:, :2] - pose[:, :2]).T) + np.abs(floor.pose[:, 2] - pose[:, 2])
    assert np.all(moved > 0)  # the feedback law always drives or turns
    still = np.hypot(*(floor.e - floor.pose[:, :2]).T) >= 1.0
    assert np.all(floor.e[still] == e[still])  # a standing evader stays put unless its game was reset


def test_markdown_marks_missed_goals():
    result = {
        "machine": "test box",
        "budget_s": 1.0,
        "rows": [
            {
                "figure": "a",
                "ours": 10.0,
                "unit": "steps/s",
                "peer": "p",
                "peer_value": 5.0,
                "ratio": 2.0,
                "goal": ">= 3x",
                "met": False,
                "note": "",
            },
        ],
    }
    text = speed.markdown(result)
    assert "test box" in text and "**no**" in text and "2.00x" in text


def test_mpe2_peer_is_found_whatever_its_version():
    """mpe2 1.2 renamed simple_tag_v3 to simple_tag_v4: the peer is found under either name, version recorded."""
    from importlib import metadata

    module, name = speed.mpe2_tag()
    assert name == f"mpe2 {metadata.version('mpe2')} {module.__name__.split('.')[-1]}"
    assert module.__name__.split(".")[-1] in speed.MPE2_TAG_VERSIONS
    env = speed.mpe2_env(False)()
    env.reset(seed=0)
    assert env.agents


def test_a_missing_peer_is_not_measured_never_met(monkeypatch):
    monkeypatch.setattr(speed_peers, "MPE2_TAG_VERSIONS", ("simple_tag_v999",))  # an mpe2 without the env
    assert speed.mpe2_tag() is None and speed.mpe2_env(True) is None
    row = {
        "figure": "parallel env, state obs",
        "ours": 50_000.0,
        "unit": "steps/s",
        "peer": "mpe2 simple_tag (not installed)",
        "peer_value": None,
        "ratio": None,
        "goal": ">= 10x",
        "met": None,
        "note": speed.NOT_MEASURED,
    }
    text = speed.markdown({"machine": "m", "budget_s": 1.0, "rows": [row]})
    assert "| >= 10x | not measured (peer missing) |" in text and "yes" not in text
