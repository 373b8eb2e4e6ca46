"""Learned policies: stable-baselines3 models trained on the single-agent envs, played as scripted policies.

A trained model is two files: ``NAME.zip`` (the SB3 model) and ``NAME.json`` (its metadata: the role, the
algorithm, the GameParams, dt and max_time it was trained for, the observation layout, the opponent, the
training steps, the seed and the evaluation results). ``model:PATH`` in `policies.registry` loads either
role from ``PATH`` (with or without ``.zip``).

A `LearnedEvader` sees exactly what it saw in training: `spaces.evader_observation_vector` of the simulator's
evader dict (the env builds its observations with the same arithmetic). A `LearnedPursuer` sees the reduced
state (x, y) (Eq. 1), the "state" observation of `PursuerEnv`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from pursuit_env.envs import spaces as sp
from pursuit_env.game.engine import validate_wheel_speeds
from pursuit_env.params import GameParams

METADATA_FORMAT = "pursuit-env-learned-policy"
METADATA_VERSION = 1
OBS_LAYOUT_VERSION = 1
"""Bumped whenever an observation layout below changes; models saved under another version are refused."""

PURSUER_STATE_FIELDS = ("x", "y")
"""Layout of `PursuerEnv(pursuer_obs="state")`'s observation: the reduced state (Eq. 1), float32."""

ROLES = ("evader", "pursuer")


def observation_layout(role: str) -> dict[str, Any]:
    """The observation layout a model of ``role`` is trained on, as stored in its metadata."""
    if role == "evader":
        return {"version": OBS_LAYOUT_VERSION, "kind": "evader-vector", "fields": list(sp.EVADER_OBS_FIELDS)}
    if role == "pursuer":
        return {"version": OBS_LAYOUT_VERSION, "kind": "pursuer-state", "fields": list(PURSUER_STATE_FIELDS)}
    raise ValueError(f"role must be one of {ROLES}, got {role!r}")


def params_to_dict(params: GameParams) -> dict[str, float]:
    """GameParams as a JSON-ready dict of its four fields."""
    return {k: float(v) for k, v in asdict(params).items()}


def params_from_dict(d: dict[str, Any]) -> GameParams:
    """Inverse of `params_to_dict` (GameParams validates the values)."""
    try:
        return GameParams(**{k: float(d[k]) for k in ("v_pursuer", "v_evader", "b", "l")})
    except (KeyError, TypeError) as err:
        raise ValueError(f"metadata 'params' must hold v_pursuer, v_evader, b and l, got {d!r}") from err


def model_paths(path: str | Path) -> tuple[Path, Path]:
    """(model .zip, metadata .json) for ``PATH`` given with or without its ``.zip`` / ``.json`` suffix, or for
    the training output folder ``PATH`` (its ``model.zip`` / ``model.json``)."""
    p = Path(path)
    if p.is_dir():
        p = p / "model"
    if p.suffix in (".zip", ".json"):
        p = p.with_suffix("")
    return p.with_suffix(".zip"), p.with_suffix(".json")


def save_metadata(path: str | Path, metadata: dict[str, Any]) -> Path:
    """Write ``metadata`` (with format/version stamps) next to the model at ``path``; returns the JSON path."""
    _, meta_path = model_paths(path)
    out = {"format": METADATA_FORMAT, "format_version": METADATA_VERSION, **metadata}
    meta_path.parent.mkdir(parents=True, exist_ok=True)
    meta_path.write_text(json.dumps(out, indent=2, sort_keys=True, default=_json_default) + "\n")
    return meta_path


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, GameParams):
        return params_to_dict(obj)
    raise TypeError(f"not JSON serializable: {obj!r}")


def load_metadata(path: str | Path) -> dict[str, Any]:
    """Read and check the metadata JSON of the model at ``path`` (format stamp, role, layout fields)."""
    _, meta_path = model_paths(path)
    if not meta_path.is_file():
        raise ValueError(f"no metadata file {meta_path} next to the model (train with scripts/train_*.py)")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"metadata {meta_path} is not valid JSON: {err}") from err
    if meta.get("format") != METADATA_FORMAT:
        raise ValueError(f"metadata {meta_path} is not a {METADATA_FORMAT} file (format={meta.get('format')!r})")
    for key in ("role", "algo", "params", "dt", "max_time", "observation"):
        if key not in meta:
            raise ValueError(f"metadata {meta_path} lacks {key!r}")
    return meta


def check_observation_layout(meta: dict[str, Any], role: str) -> None:
    """Raise ValueError unless the model's observation layout is the one this code builds for ``role``."""
    if meta.get("role") != role:
        raise ValueError(f"the model was trained as the {meta.get('role')!r}, not as the {role!r}")
    want, got = observation_layout(role), meta["observation"]
    if got.get("version") != want["version"] or list(got.get("fields", [])) != want["fields"]:
        raise ValueError(
            f"the model was trained on observation layout v{got.get('version')} {got.get('fields')}, but this "
            f"code builds v{want['version']} {want['fields']}: retrain it"
        )


def check_params(meta: dict[str, Any], params: GameParams, who: str) -> None:
    """Raise ValueError unless ``params`` are the GameParams the model was trained for."""
    trained = params_from_dict(meta["params"])
    if trained != params:
        raise ValueError(
            f"{who}: the model was trained for {trained} but the game uses {params}; "
            "a policy does not transfer between games: retrain it for these parameters"
        )


_ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg")


def load_sb3_model(path: str | Path, algo: str) -> Any:
    """Load an SB3 model of algorithm ``algo`` (ppo, sac, td3, a2c, ddpg) on the CPU."""
    try:
        import stable_baselines3 as sb3
    except ImportError as err:  # pragma: no cover - sb3 is in the train extra
        raise ValueError("learned policies need stable-baselines3: pip install 'pursuit-env[train]'") from err
    algo = str(algo).lower()
    if algo not in _ALGOS:
        raise ValueError(f"unknown algorithm {algo!r} in the metadata; expected one of {_ALGOS}")
    zip_path, _ = model_paths(path)
    if not zip_path.is_file():
        raise ValueError(f"no model file {zip_path}")
    return getattr(sb3, algo.upper()).load(str(zip_path), device="cpu")


class _Learned:
    """Common parts: the model, its metadata and the params check at reset."""

    role: str

    def __init__(
        self,
        path: str | Path | None = None,
        *,
        model: Any = None,
        metadata: dict[str, Any] | None = None,
        params: GameParams | None = None,
    ) -> None:
        if model is None:
            if path is None:
                raise ValueError(f"{type(self).__name__} needs a model path (or model= and metadata=)")
            metadata = load_metadata(path)
            check_observation_layout(metadata, self.role)
            model = load_sb3_model(path, metadata["algo"])
        elif metadata is None:
            raise ValueError(f"{type(self).__name__}(model=...) needs its metadata too")
        else:
            check_observation_layout(metadata, self.role)
        self.model = model
        self.metadata = metadata
        self.path = None if path is None else str(path)
        self.trained_params = params_from_dict(metadata["params"])
        self.max_time = float(metadata["max_time"])
        if not (math.isfinite(self.max_time) and self.max_time > 0):
            raise ValueError(f"metadata max_time must be positive and finite, got {self.max_time!r}")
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
    """

    role = "evader"

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        vec = sp.evader_observation_vector(observation, self.params, self.max_time)
        return sp.evader_action_to_velocity(self.predict(vec), self.params, "LearnedEvader")


class LearnedPursuer(_Learned):
    """A pursuer driven by an SB3 model trained on `PursuitEvasion/Pursuer-v0` (scripts/train_pursuer.py).

    It observes the reduced state (x, y) (Eq. 1) and returns wheel speeds (u1, u2) clipped to [-Vp, Vp].
    """

    role = "pursuer"
    observation_kind = "state"

    def act(self, observation: np.ndarray) -> np.ndarray:
        q = np.asarray(observation, dtype=np.float32)
        if q.shape != (2,):
            raise ValueError(f"LearnedPursuer: the observation is the reduced state (2,), got shape {q.shape}")
        return validate_wheel_speeds(self.predict(q), self.params, "LearnedPursuer")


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
    "OBS_LAYOUT_VERSION",
    "PURSUER_STATE_FIELDS",
    "LearnedEvader",
    "LearnedPursuer",
    "ModelEvader",
    "check_observation_layout",
    "check_params",
    "load_metadata",
    "load_sb3_model",
    "model_paths",
    "observation_layout",
    "params_from_dict",
    "params_to_dict",
    "save_metadata",
]
