"""Pursuer and evader policies (scripted, visual and learned) for pursuit-env."""

from policies.base import EvaderPolicy, PolicyBase, PursuerPolicy
from policies.evaders import (
    BarrierHuggerEvader,
    DispersalJukeEvader,
    OptimalEvader,
    RandomEvader,
    StraightLineEvader,
    UniversalJukeEvader,
    UnpredictableEvader,
)
from policies.pursuers import FeedbackPursuer, OpenLoopPursuer, PurePursuitPursuer

__all__ = [
    "BarrierHuggerEvader",
    "DispersalJukeEvader",
    "EvaderPolicy",
    "FeedbackPursuer",
    "OpenLoopPursuer",
    "OptimalEvader",
    "PolicyBase",
    "PurePursuitPursuer",
    "PursuerPolicy",
    "RandomEvader",
    "StraightLineEvader",
    "UniversalJukeEvader",
    "UnpredictableEvader",
]
