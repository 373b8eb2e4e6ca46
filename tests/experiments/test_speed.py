import numpy as np

from pursuit_env import GameParams
from pursuit_env.experiments import speed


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
