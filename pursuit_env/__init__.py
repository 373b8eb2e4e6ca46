"""pursuit-env: a DDR pursuer vs an omnidirectional evader, with the paper's time-optimal visual feedback law."""

from pursuit_env.envs import env, parallel_env, raw_env
from pursuit_env.envs.simulate import Episode, simulate
from pursuit_env.game.value import game_value
from pursuit_env.params import GameParams
from pursuit_env.registration import register_envs

register_envs()

__all__ = ["Episode", "GameParams", "env", "game_value", "parallel_env", "raw_env", "simulate"]
__version__ = "0.1.0"
