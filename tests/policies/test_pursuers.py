import numpy as np
import pytest

from policies import FeedbackPursuer, PurePursuitPursuer
from pursuit_env import GameParams
from pursuit_env.game import kinematics as kin


def test_dispersal_surface_is_randomized_with_the_policy_rng():
    p = GameParams()
    picks = set()
    for seed in range(20):
        fp = FeedbackPursuer()
        fp.reset(p, np.random.default_rng(seed), 0.01)
        picks.add(tuple(fp.act(np.array([2.0, 0.0]))))
    assert picks == {(1.0, -1.0), (-1.0, 1.0)}  # front turns right, or back turns left


def test_pure_pursuit_turns_towards_the_evader_and_never_reverses():
    p = GameParams()
    pp = PurePursuitPursuer()
    pp.reset(p, np.random.default_rng(0), 0.01)
    nu, omega = kin.wheel_speeds_to_twist(pp.act(np.array([1.0, -3.0])), p.b)
    assert nu >= 0 and omega < 0
    with pytest.raises(ValueError, match="gain"):
        PurePursuitPursuer(gain=0.0)
