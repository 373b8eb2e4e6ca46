"""pursuit-env: a DDR pursuer vs an omnidirectional evader, with the paper's time-optimal visual feedback law."""

from pursuit_env.game.simulate import Episode, simulate
from pursuit_env.game.value import game_value
from pursuit_env.params import GameParams

__all__ = ["Episode", "GameParams", "game_value", "simulate"]
__version__ = "0.1.0"
