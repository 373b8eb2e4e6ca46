"""Registers the envs with Gymnasium (`PursuitEvasion/...-v0`) and PettingZoo 1.27's registry; idempotent."""

from __future__ import annotations

import gymnasium

NAMESPACE = "PursuitEvasion"
PARALLEL_ID = f"{NAMESPACE}/PursuitEvasion-v0"
"""PettingZoo id of the two-player game (both `pettingzoo.make("parallel", ...)` and `("aec", ...)`)."""

GYMNASIUM_IDS = {
    f"{NAMESPACE}/Evader-v0": dict(
        entry_point="pursuit_env.envs.single_agent:EvaderEnv",
        vector_entry_point="pursuit_env.envs.vector:make_evader_vector_env",
        kwargs={},
    ),
    f"{NAMESPACE}/Pursuer-v0": dict(
        entry_point="pursuit_env.envs.single_agent:PursuerEnv",
        vector_entry_point="pursuit_env.envs.vector:make_pursuer_vector_env",
        kwargs={"pursuer_obs": "state"},
    ),
    f"{NAMESPACE}/PursuerImage-v0": dict(
        entry_point="pursuit_env.envs.single_agent:PursuerEnv",
        kwargs={"pursuer_obs": "image"},
    ),
    f"{NAMESPACE}/PursuerBearings-v0": dict(
        entry_point="pursuit_env.envs.single_agent:PursuerEnv",
        kwargs={"pursuer_obs": "bearings"},
    ),
}
"""Gymnasium ids: the evader vs FeedbackPursuer, the pursuer (state / image / bearings obs) vs RandomEvader."""


def register_envs() -> None:
    """Register every id above with Gymnasium and the game with PettingZoo, once (safe to call again)."""
    for env_id, spec in GYMNASIUM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, disable_env_checker=False, **spec)
    try:
        import pettingzoo
    except ImportError:  # pragma: no cover - pettingzoo is a dependency
        return
    registries = {"parallel": pettingzoo.parallel_registry, "aec": pettingzoo.aec_registry}
    entry = {"parallel": "pursuit_env.envs:parallel_env", "aec": "pursuit_env.envs:env"}
    for kind, registry in registries.items():
        if PARALLEL_ID not in registry:
            pettingzoo.register(kind, PARALLEL_ID, entry_point=entry[kind])
