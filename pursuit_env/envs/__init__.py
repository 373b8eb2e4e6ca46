"""The environments: PettingZoo parallel/AEC envs, Gymnasium single-agent envs and a native vector env."""

from pursuit_env.envs.pursuit_parallel import EpisodeEndedError, PursuitEvasionEnv, env, parallel_env, raw_env

__all__ = ["EpisodeEndedError", "PursuitEvasionEnv", "env", "parallel_env", "raw_env"]
