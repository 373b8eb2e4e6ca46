"""Registers the envs with Gymnasium (`PursuitEvasion/...-v0`, `-v1`) and PettingZoo's registry; idempotent.

The v0 ids are the ideal world with the evader's body turning with its mode, kept as they were. The v1 ids are
the sensing world's game (issue 14): ``sensing="realistic"`` and ``evader_body="controlled"`` (the evader's
action gains a body turn rate), and the evader's default opponent is the visual pursuer (the conventional
camera, Algorithm 1 with the world's images), so that a learned evader can try to blind it.

Part of the composition root: the entry points here resolve the fixed opponent's name (``pursuer="feedback"``,
``evader="model:PATH"``, ...) with `policies.registry` and hand the policy object to the core env.
"""

from __future__ import annotations

from typing import Any

import gymnasium

NAMESPACE = "PursuitEvasion"
PARALLEL_ID = f"{NAMESPACE}/PursuitEvasion-v0"
"""PettingZoo id of the two-player game (both `pettingzoo.make("parallel", ...)` and `("aec", ...)`)."""
PARALLEL_V1_ID = f"{NAMESPACE}/PursuitEvasion-v1"
"""PettingZoo id of the sensing world's game: realistic sensing, the evader's body controlled."""

SENSING_WORLD = {"sensing": "realistic", "evader_body": "controlled"}
"""What the v1 ids add to the v0 defaults."""

_HERE = "pursuit_env.registration"

GYMNASIUM_IDS = {
    f"{NAMESPACE}/Evader-v0": dict(
        entry_point=f"{_HERE}:make_evader_env",
        vector_entry_point=f"{_HERE}:make_evader_vector_env",
        kwargs={},
    ),
    f"{NAMESPACE}/Pursuer-v0": dict(
        entry_point=f"{_HERE}:make_pursuer_env",
        vector_entry_point=f"{_HERE}:make_pursuer_vector_env",
        kwargs={"pursuer_obs": "state"},
    ),
    f"{NAMESPACE}/PursuerImage-v0": dict(
        entry_point=f"{_HERE}:make_pursuer_env",
        kwargs={"pursuer_obs": "image"},
    ),
    f"{NAMESPACE}/PursuerBearings-v0": dict(
        entry_point=f"{_HERE}:make_pursuer_env",
        vector_entry_point=f"{_HERE}:make_pursuer_vector_env",
        kwargs={"pursuer_obs": "bearings"},
    ),
    f"{NAMESPACE}/Evader-v1": dict(
        entry_point=f"{_HERE}:make_evader_env",
        kwargs={"pursuer": "visual-conventional:robust", **SENSING_WORLD},
    ),
}
"""Gymnasium ids: v0, the evader vs FeedbackPursuer, the pursuer (state / image / bearings obs) vs RandomEvader;
v1, the evader (with its body's turn rate) vs the robust visual pursuer (`VisualPursuer(preset="robust")`, the
pursuer built for it) in the realistic world. The vector entry point
of PursuerBearings-v0 computes the bearings from exact projections (`envs.bearings`), the single env from its
rendered and detected frames."""


def _named(policy: Any, make: Any) -> Any:
    return make(policy) if isinstance(policy, str) else policy


def make_evader_env(pursuer: Any = "feedback", **kwargs: Any) -> Any:
    """`EvaderEnv` against ``pursuer``: a name of `policies.registry` (default the Theorem 1 law) or a policy."""
    from policies.registry import make_pursuer
    from pursuit_env.envs.single_agent import EvaderEnv

    return EvaderEnv(_named(pursuer, make_pursuer), **kwargs)


def make_pursuer_env(evader: Any = "random", **kwargs: Any) -> Any:
    """`PursuerEnv` against ``evader``: a name of `policies.registry` (default `RandomEvader`) or a policy."""
    from policies.registry import make_evader
    from pursuit_env.envs.single_agent import PursuerEnv

    return PursuerEnv(_named(evader, make_evader), **kwargs)


def make_evader_vector_env(num_envs: int = 1, pursuer: Any = "feedback", **kwargs: Any) -> Any:
    """`vector_entry_point` of PursuitEvasion/Evader-v0: N evaders against a batched pursuer (by name)."""
    from policies.registry import make_batch_pursuer
    from pursuit_env.envs.vector import EvaderVectorEnv

    return EvaderVectorEnv(num_envs, _named(pursuer, make_batch_pursuer), **kwargs)


def make_pursuer_vector_env(num_envs: int = 1, evader: Any = "random", **kwargs: Any) -> Any:
    """`vector_entry_point` of PursuitEvasion/Pursuer-v0: N pursuers against a batched evader (by name)."""
    from policies.registry import make_batch_evader
    from pursuit_env.envs.vector import PursuerVectorEnv

    return PursuerVectorEnv(num_envs, _named(evader, make_batch_evader), **kwargs)


def parallel_env_v1(**kwargs: Any) -> Any:
    """PursuitEvasion-v1: the parallel env with `SENSING_WORLD`'s defaults (any keyword still overrides)."""
    from pursuit_env.envs import parallel_env

    return parallel_env(**{**SENSING_WORLD, **kwargs})


def env_v1(**kwargs: Any) -> Any:
    """PursuitEvasion-v1 as an AEC env (PettingZoo's ``parallel_to_aec`` of `parallel_env_v1`)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env_v1(**kwargs))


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
    entries = {
        PARALLEL_ID: {"parallel": "pursuit_env.envs:parallel_env", "aec": "pursuit_env.envs:env"},
        PARALLEL_V1_ID: {"parallel": f"{_HERE}:parallel_env_v1", "aec": f"{_HERE}:env_v1"},
    }
    for env_id, entry in entries.items():
        for kind, registry in registries.items():
            if env_id not in registry:
                pettingzoo.register(kind, env_id, entry_point=entry[kind])
