"""Learned policies: stable-baselines3 models trained on the single-agent envs, played as scripted policies.

A trained model is ``NAME.npz`` (the weights of its SB3 policy), ``NAME.json`` (its metadata: the role, the
algorithm, the network, the GameParams, dt and max_time it was trained for, the observation layout, the
opponent, the training steps, the seed and the evaluation results) and ``NAME.zip`` (SB3's own save, for
resuming training). ``model:PATH`` in `policies.registry` loads either role from ``PATH`` (with or without a
suffix, or a training output folder): from the ``.npz`` + ``.json``, which runs no code from the files; SB3's
``.zip`` is read only with ``trust=True`` (``--trust-model``), because loading it runs code from it. The
formats and their checks are in `policies.model_io` (docs/models.md).

A `LearnedEvader` sees exactly what it saw in training: `spaces.evader_observation_vector` of the simulator's
evader dict (the env builds its observations with the same arithmetic). A `LearnedPursuer` sees the reduced
state (x, y) (Eq. 1), the "state" observation of `PursuerEnv`, or its "bearings" observation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from policies.model_io import (
    METADATA_FORMAT,
    METADATA_VERSION,
    OBS_LAYOUT_VERSION,
    PURSUER_STATE_FIELDS,
    ROLES,
    UntrustedModelError,
    check_observation_layout,
    check_params,
    controls_body,
    export_policy,
    export_safe,
    load_metadata,
    load_model,
    load_sb3_model,
    model_files,
    model_paths,
    observation_layout,
    params_from_dict,
    params_to_dict,
    save_metadata,
    validate_metadata,
)
from policies.model_io.metadata import model_pursuer_obs, model_strip, model_symmetry
from policies.symmetry import fold_state, unfold_wheels
from pursuit_env.cameras.strip import StripCamera
from pursuit_env.envs import spaces as sp
from pursuit_env.game.engine import validate_wheel_speeds
from pursuit_env.params import GameParams


class _Learned:
    """Common parts: the model, its metadata and the params check at reset.

    ``path``: the model on disk, loaded from its safe export (`policies.model_io.load_model`); ``trust=True``
    also accepts SB3's own zip where there is no safe export, **which runs code from the file**. Or
    ``model=`` (anything with ``predict(obs, deterministic=True)``, e.g. an SB3 model in memory) with its
    ``metadata=``.
    """

    role: str

    def __init__(
        self,
        path: str | Path | None = None,
        *,
        model: Any = None,
        metadata: dict[str, Any] | None = None,
        params: GameParams | None = None,
        trust: bool = False,
    ) -> None:
        if model is None:
            if path is None:
                raise ValueError(f"{type(self).__name__} needs a model path (or model= and metadata=)")
            model, metadata = load_model(path, self.role, trust=trust)
        elif metadata is None:
            raise ValueError(f"{type(self).__name__}(model=...) needs its metadata too")
        else:
            # in-memory metadata (training's) need not carry the file's format stamp
            metadata = validate_metadata({"format": METADATA_FORMAT, **metadata}, f"{type(self).__name__} metadata")
            check_observation_layout(metadata, self.role)
        self.model = model
        self.metadata = metadata
        self.path = None if path is None else str(path)
        self.trained_params = params_from_dict(metadata["params"])
        self.max_time = float(metadata["max_time"])  # positive and finite (validate_metadata)
        if params is not None:  # fail at load time rather than at the first reset
            check_params(metadata, params, type(self).__name__)

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        check_params(self.metadata, params, type(self).__name__)
        self.params = params
        self.dt = float(dt)

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The model's deterministic action for one observation."""
        return np.asarray(self.model.predict(obs, deterministic=True)[0], dtype=float)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.path!r})"


class LearnedEvader(_Learned):
    """An evader driven by an SB3 model trained on `PursuitEvasion/Evader-v0` (scripts/train_evader.py).

    ``act`` builds the (9,) observation of `spaces.EVADER_OBS_FIELDS` from the simulator's dict (with the
    training max_time for the time fraction) and returns the model's velocity (reduced frame, |v| <= Ve).
    A model trained with ``evader_body="controlled"`` (`PursuitEvasion/Evader-v1`, its metadata's
    ``evader_body``) turns its own body: it also observes `spaces.EVADER_BODY_OBS_FIELDS` and returns
    (vx, vy, body rate in rad/s); its ``evader_body`` attribute tells `simulate` to play it in that mode.
    """

    role = "evader"

    @property
    def evader_body(self) -> str:
        """The body mode the model was trained in ("controlled": it turns its body; else "velocity")."""
        return "controlled" if controls_body(self.metadata) else "velocity"

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        vec = sp.evader_observation_vector(observation, self.params, self.max_time)
        if not controls_body(self.metadata):
            return sp.evader_action_to_velocity(self.predict(vec), self.params, "LearnedEvader")
        if "body_heading" not in observation:
            raise ValueError("LearnedEvader: this model turns its body; the observation lacks 'body_heading'")
        pose, evader = observation["pursuer_pose"], observation["evader_position"]
        body = sp.body_relative_heading(
            (float(pose[0]), float(pose[1]), float(pose[2])),
            (float(evader[0]), float(evader[1])),
            float(observation["body_heading"]),
        )
        vec = np.append(vec, np.array(body, dtype=np.float32))
        v, rate = sp.evader_action(self.predict(vec), self.params, "LearnedEvader", controlled=True)
        return np.array([v[0], v[1], rate])


class LearnedPursuer(_Learned):
    """A pursuer driven by an SB3 model trained on `PursuitEvasion/Pursuer-v0` (scripts/train_pursuer.py) or on
    `PursuitEvasion/PursuerBearings-v0`.

    A state model observes the reduced state (x, y) (Eq. 1); a bearings model (metadata ``pursuer_obs`` =
    "bearings") observes its markers' bearings through its metadata's ``camera`` (`spaces.bearings_space`; no state
    estimate), and `simulate` renders that camera for it; a strip model ("strip") observes the one-row image of its
    metadata's ``strip`` camera (`cameras.strip`), which `simulate` renders for it. Each returns wheel speeds (u1,
    u2) clipped to [-Vp, Vp]. A model trained with a mirror fold (its metadata's ``symmetry``, `policies.symmetry`)
    is fed the folded state and its wheel speeds are unfolded, as in training.
    """

    role = "pursuer"

    @property
    def observation_kind(self) -> str:
        """What `simulate` hands ``act``: "state" or "bearings" (the model's metadata ``pursuer_obs``)."""
        return model_pursuer_obs(self.metadata)

    @property
    def camera(self) -> str | None:
        """The camera preset a bearings model was trained with (None for a state model: no camera)."""
        return self.metadata.get("camera") if self.observation_kind == "bearings" else None

    @property
    def strip(self) -> StripCamera | None:
        """The one-row camera a strip model was trained with (None for the other models)."""
        return model_strip(self.metadata) if self.observation_kind == "strip" else None

    @property
    def symmetry(self) -> str:
        """The model's mirror fold ("none", "front-back" or "mirror")."""
        return model_symmetry(self.metadata)

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        kind = self.observation_kind
        if kind != "state":
            n = len(self.metadata["observation"]["fields"])
            if obs.shape != (n,):
                what = "markers' bearings" if kind == "bearings" else "strip image"
                raise ValueError(f"LearnedPursuer: the observation is the {what} ({n},), got {obs.shape}")
            return validate_wheel_speeds(self.predict(obs), self.params, "LearnedPursuer")
        if obs.shape != (2,):
            raise ValueError(f"LearnedPursuer: the observation is the reduced state (2,), got shape {obs.shape}")
        symmetry = self.symmetry
        if symmetry == "none":
            return validate_wheel_speeds(self.predict(obs), self.params, "LearnedPursuer")
        folded, sx, sy = fold_state(obs, symmetry)
        u = unfold_wheels(self.predict(folded), sx, sy)
        return validate_wheel_speeds(u, self.params, "LearnedPursuer")


class ModelEvader:
    """An `EvaderPolicy` driven by a trained model: `predict(obs_vector) -> action in Box(-1, 1, (2,))`.

    ``predict`` may be an SB3 model (its ``predict(obs, deterministic=True)`` is used) or any callable.
    The observation is `evader_observation_vector` of the simulator's dict, so the model sees what it
    saw in training; ``max_time`` must be the training env's.
    """

    def __init__(self, predict: Any, max_time: float = 20.0) -> None:
        if hasattr(predict, "predict"):
            model = predict

            def _predict(obs: np.ndarray) -> np.ndarray:
                return model.predict(obs, deterministic=True)[0]

            self._predict: Callable[[np.ndarray], Any] = _predict
        elif callable(predict):
            self._predict = predict
        else:
            raise ValueError(f"ModelEvader needs a model with .predict or a callable, got {predict!r}")
        if not (math.isfinite(max_time) and max_time > 0):
            raise ValueError(f"max_time must be positive and finite, got {max_time!r}")
        self.max_time = float(max_time)

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        self.params = params

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        vec = sp.evader_observation_vector(observation, self.params, self.max_time)
        return sp.evader_action_to_velocity(self._predict(vec), self.params, "ModelEvader")


__all__ = [
    "METADATA_FORMAT",
    "METADATA_VERSION",
    "OBS_LAYOUT_VERSION",
    "PURSUER_STATE_FIELDS",
    "ROLES",
    "LearnedEvader",
    "LearnedPursuer",
    "ModelEvader",
    "UntrustedModelError",
    "check_observation_layout",
    "check_params",
    "export_policy",
    "export_safe",
    "load_metadata",
    "load_model",
    "load_sb3_model",
    "model_files",
    "model_paths",
    "observation_layout",
    "params_from_dict",
    "params_to_dict",
    "save_metadata",
]
