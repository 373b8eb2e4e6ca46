"""Learned opponents of N games at once, for the native vector env (`envs.vector.BatchPolicy`): the batched
`LearnedEvader` (one model, or a mixture of several, one drawn per game) and the batched state `LearnedPursuer`.

They are what self-play trains against (`pursuit_env.experiments.self_play`): each act is one batched forward
pass of the model on the observations the scalar policy would build game by game.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from policies.learned import LearnedEvader, LearnedPursuer
from policies.symmetry import fold_state, unfold_wheels
from pursuit_env.envs.vector import evader_vectors
from pursuit_env.game.engine import BatchGame
from pursuit_env.params import GameParams


def _batch_predict(policy: LearnedEvader | LearnedPursuer, obs: np.ndarray) -> np.ndarray:
    action = np.asarray(policy.model.predict(obs, deterministic=True)[0], dtype=float)
    return action.reshape(len(obs), -1)


class BatchLearnedEvader:
    """`LearnedEvader` on N games; with several models, each game plays one of them, drawn uniformly from the
    env's Generator when the game starts (a fictitious-play mixture of past evaders).

    The observation is `vector.evader_vectors` with each model's training max_time (as `LearnedEvader.act`);
    the action is scaled by Ve and clipped to the disc of radius Ve (as `spaces.evader_action_to_velocity`).
    """

    def __init__(self, evaders: LearnedEvader | Sequence[LearnedEvader]) -> None:
        self.evaders = [evaders] if isinstance(evaders, LearnedEvader) else list(evaders)
        if not self.evaders or not all(isinstance(e, LearnedEvader) for e in self.evaders):
            raise ValueError(f"BatchLearnedEvader needs one or more LearnedEvader, got {evaders!r}")
        for e in self.evaders:
            if e.evader_body == "controlled":
                raise ValueError(f"{e!r} turns its body: the native vector env has no evader body")

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float, num_games: int) -> None:
        for e in self.evaders:
            e.reset(params, rng, dt)  # checks the params the models were trained for
        self.params, self.rng = params, rng
        self.member = np.zeros(int(num_games), dtype=np.intp)

    def reset_games(self, idx: np.ndarray) -> None:
        if len(self.evaders) > 1:
            self.member[idx] = self.rng.integers(len(self.evaders), size=np.size(idx))

    def act(self, games: BatchGame) -> np.ndarray:
        ve = self.params.v_evader
        out = np.zeros((games.num_games, 2))
        for k, e in enumerate(self.evaders):
            rows = np.flatnonzero(self.member == k)
            if rows.size == 0:
                continue
            obs = evader_vectors(
                games.q[rows], games.last_u[rows], games.t[rows], games.region[rows], self.params, e.max_time
            )
            out[rows] = _batch_predict(e, obs)[:, :2] * ve
        n = np.hypot(out[:, 0], out[:, 1])
        over = n > ve
        out[over] *= (ve / n[over])[:, None]
        return out

    def __repr__(self) -> str:
        return f"BatchLearnedEvader({[e.path for e in self.evaders]!r})"


class BatchLearnedPursuer:
    """A state `LearnedPursuer` on N games: the model on the (folded, if it was trained so) reduced states,
    its wheel speeds unfolded and clipped to [-Vp, Vp] (as `LearnedPursuer.act`)."""

    def __init__(self, pursuer: LearnedPursuer) -> None:
        if not isinstance(pursuer, LearnedPursuer) or pursuer.observation_kind != "state":
            raise ValueError(f"BatchLearnedPursuer needs a state LearnedPursuer, got {pursuer!r}")
        self.pursuer = pursuer

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float, num_games: int) -> None:
        self.pursuer.reset(params, rng, dt)
        self.params = params

    def reset_games(self, idx: np.ndarray) -> None:
        pass

    def act(self, games: BatchGame) -> np.ndarray:
        q = games.q.astype(np.float32)
        symmetry = self.pursuer.symmetry
        if symmetry == "none":
            u = _batch_predict(self.pursuer, q)
        else:
            folded, sx, sy = fold_state(q, symmetry)
            u = unfold_wheels(_batch_predict(self.pursuer, folded), sx, sy)
        vp = self.params.v_pursuer
        return np.clip(u, -vp, vp)

    def __repr__(self) -> str:
        return f"BatchLearnedPursuer({self.pursuer.path!r})"


__all__ = ["BatchLearnedEvader", "BatchLearnedPursuer"]
