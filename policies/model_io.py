"""Trained models on disk: the metadata JSON, the safe export (weights as arrays) and SB3's own zip.

A trained model ``PATH`` is up to three files side by side (``PATH`` may also be a training output folder,
whose files are ``model.*``):

``PATH.json``
    The metadata: the role, the algorithm, the GameParams, dt and max_time it was trained for, the
    observation layout, the opponent, the training steps, the seed, the evaluation results and, in
    ``"policy"``, everything needed to rebuild the network (see `policy_spec`).
``PATH.npz``
    The safe export: the arrays of the SB3 policy's ``state_dict``, written by `numpy.savez` and read back
    with ``numpy.load(..., allow_pickle=False)``. Loading it runs no code from the file: the network is
    rebuilt from an allow-list of SB3 policy classes and activations named in the JSON, then the arrays
    are copied in with a strict ``load_state_dict``.
``PATH.zip``
    SB3's own ``save``: kept for resuming training. Its ``data`` entry holds cloudpickled objects, so
    ``load`` **runs code from the file**; it is read only with ``trust=True`` (``--trust-model``).

`load_policy` / `load_model` is the loader of `policies.learned`; `export_safe` turns a (trusted) zip into
the safe export (``python -m policies.model_io export PATH``). See docs/models.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pursuit_env.envs import spaces as sp
from pursuit_env.params import GameParams

METADATA_FORMAT = "pursuit-env-learned-policy"
METADATA_VERSION = 2
"""2: the metadata describes the safe export in ``"policy"``; 1 (before): only SB3's zip."""
METADATA_VERSIONS = (1, 2)
OBS_LAYOUT_VERSION = 1
"""Bumped whenever an observation layout below changes; models saved under another version are refused."""
POLICY_FORMAT = "sb3-policy-state-dict-npz"
POLICY_FORMAT_VERSION = 1

PURSUER_STATE_FIELDS = ("x", "y")
"""Layout of `PursuerEnv(pursuer_obs="state")`'s observation: the reduced state (Eq. 1), float32."""

ROLES = ("evader", "pursuer")
ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg")

POLICY_CLASSES = {
    "ppo": "ActorCriticPolicy",
    "a2c": "ActorCriticPolicy",
    "sac": "SACPolicy",
    "td3": "TD3Policy",
    "ddpg": "TD3Policy",
}
"""The SB3 policy class each algorithm's ``MlpPolicy`` is (the only classes the safe loader builds)."""

ACTIVATIONS = ("Tanh", "ReLU", "LeakyReLU", "ELU", "GELU", "SiLU", "Sigmoid", "Identity")
"""Activation names the safe loader accepts; each maps to the torch.nn class of that name (nothing else)."""

MAX_METADATA_BYTES = 16 * 2**20
MAX_WEIGHTS_BYTES = 256 * 2**20
MAX_LAYERS = 8
MAX_LAYER_WIDTH = 1024
MAX_CRITICS = 4
MAX_OBS_DIM = 4096
MAX_ABS_FLOAT = 1e6
"""Bounds on what a metadata file may ask the loader to build (a hostile file could ask for a huge network)."""

_NET_ARCH_KEYS = {"ActorCriticPolicy": ("pi", "vf"), "SACPolicy": ("pi", "qf"), "TD3Policy": ("pi", "qf")}
_KWARGS: dict[str, dict[str, str]] = {
    "ActorCriticPolicy": {
        "net_arch": "net_arch",
        "activation_fn": "activation",
        "ortho_init": "bool",
        "use_sde": "bool",
        "log_std_init": "float",
        "full_std": "bool",
        "use_expln": "bool",
        "squash_output": "bool",
        "share_features_extractor": "bool",
        "normalize_images": "bool",
    },
    "SACPolicy": {
        "net_arch": "net_arch",
        "activation_fn": "activation",
        "use_sde": "bool",
        "log_std_init": "float",
        "use_expln": "bool",
        "clip_mean": "float",
        "n_critics": "critics",
        "share_features_extractor": "bool",
        "normalize_images": "bool",
    },
    "TD3Policy": {
        "net_arch": "net_arch",
        "activation_fn": "activation",
        "n_critics": "critics",
        "share_features_extractor": "bool",
        "normalize_images": "bool",
    },
}
"""Per policy class: the constructor keywords the export stores (all of them required) and their kind."""
_SPACE_DTYPES = ("float32", "float64")
_WEIGHT_DTYPES = ("float16", "float32", "float64")


class UntrustedModelError(ValueError):
    """Only SB3's own zip is there, and loading it would run code from the file (``trust`` not given)."""


# --- files ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ModelFiles:
    """The files of the model at one path: SB3's zip, the metadata JSON and the safe export's weights."""

    zip: Path
    metadata: Path
    weights: Path


def model_files(path: str | Path) -> ModelFiles:
    """The files of ``PATH`` given with or without a ``.zip`` / ``.json`` / ``.npz`` suffix, or of the training
    output folder ``PATH`` (its ``model.*``)."""
    p = Path(path)
    if p.is_dir():
        p = p / "model"
    if p.suffix in (".zip", ".json", ".npz"):
        p = p.with_suffix("")
    return ModelFiles(p.with_suffix(".zip"), p.with_suffix(".json"), p.with_suffix(".npz"))


def model_paths(path: str | Path) -> tuple[Path, Path]:
    """(SB3 .zip, metadata .json) of `model_files`."""
    files = model_files(path)
    return files.zip, files.metadata


# --- metadata ---------------------------------------------------------------------------------------------------


def observation_layout(role: str) -> dict[str, Any]:
    """The observation layout a model of ``role`` is trained on, as stored in its metadata."""
    if role == "evader":
        return {"version": OBS_LAYOUT_VERSION, "kind": "evader-vector", "fields": list(sp.EVADER_OBS_FIELDS)}
    if role == "pursuer":
        return {"version": OBS_LAYOUT_VERSION, "kind": "pursuer-state", "fields": list(PURSUER_STATE_FIELDS)}
    raise ValueError(f"role must be one of {ROLES}, got {role!r}")


def params_to_dict(params: GameParams) -> dict[str, float]:
    """GameParams as a JSON-ready dict of its fields."""
    return {k: float(v) for k, v in asdict(params).items()}


_PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(GameParams))


def params_from_dict(d: Any, where: str = "metadata 'params'") -> GameParams:
    """Inverse of `params_to_dict`: the GameParams fields as finite numbers (GameParams checks the rest)."""
    if not isinstance(d, dict) or set(d) != set(_PARAM_FIELDS):
        raise ValueError(f"{where} must hold {', '.join(_PARAM_FIELDS[:-1])} and {_PARAM_FIELDS[-1]}, got {_short(d)}")
    values = {k: _number(d[k], f"{where}[{k!r}]") for k in _PARAM_FIELDS}
    try:
        return GameParams(**values)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{where} are not valid game parameters: {err}") from err


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, GameParams):
        return params_to_dict(obj)
    raise TypeError(f"not JSON serializable: {obj!r}")


def save_metadata(path: str | Path, metadata: dict[str, Any]) -> Path:
    """Write ``metadata`` (with format/version stamps) next to the model at ``path``; returns the JSON path."""
    meta_path = model_files(path).metadata
    version = METADATA_VERSION if "policy" in metadata else 1
    out = {**metadata, "format": METADATA_FORMAT, "format_version": version}
    meta_path.parent.mkdir(parents=True, exist_ok=True)
    meta_path.write_text(json.dumps(out, indent=2, sort_keys=True, default=_json_default, allow_nan=True) + "\n")
    return meta_path


def load_metadata(path: str | Path) -> dict[str, Any]:
    """Read the metadata JSON of the model at ``path`` and check its types and values (`validate_metadata`)."""
    files = model_files(path)
    meta_path = files.metadata
    if not meta_path.is_file():
        have = [p for p in (files.weights, files.zip) if p.is_file()]
        if have:
            raise ValueError(
                f"no metadata file {meta_path} next to the model {have[0]}: a model is played only with the "
                "metadata JSON written with it (role, game parameters, observation layout)"
            )
        raise ValueError(
            f"no model at {path}: expected {files.weights} (weights) and {meta_path} (metadata), as "
            "pursuit-env train-evader / train-pursuer write them"
        )
    size = meta_path.stat().st_size
    if size > MAX_METADATA_BYTES:
        raise ValueError(f"metadata {meta_path} is {size} bytes, more than the {MAX_METADATA_BYTES} a model needs")
    try:
        meta = json.loads(meta_path.read_bytes())
    except (ValueError, RecursionError) as err:  # JSONDecodeError, bad UTF-8, too many digits, too deep
        raise ValueError(f"metadata {meta_path} is not valid JSON: {str(err)[:200]}") from err
    return validate_metadata(meta, str(meta_path))


def validate_metadata(meta: Any, where: str = "metadata") -> dict[str, Any]:
    """Check the types and values of a model's metadata (the keys a loader uses); returns it with ``algo`` in
    lower case. Raises ValueError naming the offending key. The ``"policy"`` section is checked by
    `validate_policy_spec` when the weights are loaded."""
    if not isinstance(meta, dict):
        raise ValueError(f"{where} must be a JSON object, got {_type(meta)}")
    if meta.get("format") != METADATA_FORMAT:
        raise ValueError(f"{where} is not a {METADATA_FORMAT} file (format={_short(meta.get('format'))})")
    version = meta.get("format_version", 1)
    if isinstance(version, bool) or version not in METADATA_VERSIONS:
        raise ValueError(f"{where}: format_version {_short(version)} is not one of {METADATA_VERSIONS}")
    for key in ("role", "algo", "params", "dt", "max_time", "observation"):
        if key not in meta:
            raise ValueError(f"{where} lacks {key!r}")
    role, algo = meta["role"], meta["algo"]
    if not isinstance(role, str) or role not in ROLES:
        raise ValueError(f"{where}: unknown role {_short(role)}; expected one of {ROLES}")
    if not isinstance(algo, str) or algo.lower() not in ALGOS:
        raise ValueError(f"{where}: unknown algorithm {_short(algo)}; expected one of {ALGOS}")
    params_from_dict(meta["params"], f"{where}: 'params'")
    for key in ("dt", "max_time"):
        _number(meta[key], f"{where}: {key!r}", positive=True)
    obs = meta["observation"]
    if not isinstance(obs, dict):
        raise ValueError(f"{where}: 'observation' must be an object (version, kind, fields), got {_type(obs)}")
    fields = obs.get("fields")
    if not isinstance(fields, list) or not all(isinstance(f, str) for f in fields):
        raise ValueError(f"{where}: 'observation'['fields'] must be a list of names, got {_short(fields)}")
    if isinstance(obs.get("version"), bool) or not isinstance(obs.get("version"), int):
        raise ValueError(f"{where}: 'observation'['version'] must be an integer, got {_short(obs.get('version'))}")
    start = meta.get("start_distribution")
    if start is not None and not isinstance(start, dict):
        raise ValueError(f"{where}: 'start_distribution' must be an object, got {_type(start)}")
    if isinstance(start, dict) and start.get("r_max") is not None:
        _number(start["r_max"], f"{where}: 'start_distribution'['r_max']", positive=True)
    if "policy" in meta and not isinstance(meta["policy"], dict):
        raise ValueError(f"{where}: 'policy' must be an object, got {_type(meta['policy'])}")
    return {**meta, "algo": algo.lower()}


def check_observation_layout(meta: dict[str, Any], role: str) -> None:
    """Raise ValueError unless the model's role is ``role`` and its observation layout is the one this code
    builds for it."""
    if meta.get("role") != role:
        raise ValueError(f"the model was trained as the {_short(meta.get('role'))}, not as the {role!r}")
    want, got = observation_layout(role), meta.get("observation")
    if not isinstance(got, dict):
        raise ValueError(f"the model's metadata 'observation' must be an object, got {_type(got)}")
    fields = got.get("fields")
    if got.get("version") != want["version"] or not isinstance(fields, list) or fields != want["fields"]:
        raise ValueError(
            f"the model was trained on observation layout v{got.get('version')} {_short(fields)}, but this "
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


# --- the spaces of a role ------------------------------------------------------------------------------------


def expected_spaces(meta: dict[str, Any]) -> tuple[Any, Any]:
    """(observation space or None, action space) of the env a model of this metadata was trained in. The
    observation space's bounds need the training start radius (``start_distribution.r_max``); without it
    only its shape and dtype are known (None is returned)."""
    role, params = meta["role"], params_from_dict(meta["params"])
    max_time = float(meta["max_time"])
    r_max = (meta.get("start_distribution") or {}).get("r_max")
    obs_space = None
    if r_max is not None:
        if role == "evader":
            obs_space = sp.evader_observation_space(params, max_time, float(r_max))
        else:
            obs_space = sp.pursuer_state_space(params, max_time, float(r_max))
    action_space = sp.evader_action_space() if role == "evader" else sp.pursuer_action_space(params)
    return obs_space, action_space


def check_spaces(observation_space: Any, action_space: Any, meta: dict[str, Any], who: str) -> None:
    """Raise ValueError unless the model's spaces are those of its role's env: observations of the role's
    layout (shape (len(fields),), float32, the env's bounds when known) and the env's action Box."""
    from gymnasium import spaces

    role = meta["role"]
    n_fields = len(observation_layout(role)["fields"])
    want_obs, want_act = expected_spaces(meta)
    for name, space in (("observation", observation_space), ("action", action_space)):
        if not isinstance(space, spaces.Box):
            raise ValueError(f"{who}: the model's {name} space must be a Box, got {space!r}")
    if observation_space.shape != (n_fields,) or observation_space.dtype != np.float32:
        raise ValueError(
            f"{who}: the model observes {observation_space.shape} {observation_space.dtype}, but the {role}'s "
            f"observation layout {observation_layout(role)['fields']} is ({n_fields},) float32"
        )
    if want_obs is not None and not _same_box(observation_space, want_obs):
        raise ValueError(
            f"{who}: the model's observation bounds [{observation_space.low}, {observation_space.high}] are not "
            f"the {role} env's [{want_obs.low}, {want_obs.high}] for its params, max_time and start radius"
        )
    if not _same_box(action_space, want_act):
        raise ValueError(
            f"{who}: the model's action space {action_space} is not the {role} env's {want_act} "
            f"for the params it was trained for"
        )


def _same_box(a: Any, b: Any) -> bool:
    return (
        a.shape == b.shape
        and a.dtype == b.dtype
        and np.array_equal(a.low, b.low)
        and np.array_equal(a.high, b.high)
    )


# --- the policy section of the metadata ------------------------------------------------------------------------


def policy_spec(policy: Any) -> dict[str, Any]:
    """The ``"policy"`` section of the metadata for an SB3 policy (``model.policy``), without the weights
    digest: its class, spaces and constructor keywords. Raises ValueError for a policy the safe loader cannot
    rebuild (another class, features extractor or activation)."""
    from stable_baselines3.common.torch_layers import FlattenExtractor

    classes = _policy_classes()
    name = next((n for n, cls in classes.items() if type(policy) is cls), None)
    if name is None:
        raise ValueError(
            f"cannot export a {type(policy).__module__}.{type(policy).__name__}: the safe format rebuilds only "
            f"{sorted(classes)} (SB3's MlpPolicy of {ALGOS})"
        )
    if policy.features_extractor_class is not FlattenExtractor or policy.features_extractor_kwargs:
        raise ValueError(
            f"cannot export a policy with features extractor {policy.features_extractor_class.__name__} "
            f"{policy.features_extractor_kwargs}: the safe format rebuilds FlattenExtractor only"
        )
    if name == "ActorCriticPolicy":
        dist = policy.dist_kwargs or {}
        activation = policy.activation_fn
        kwargs: dict[str, Any] = {
            "net_arch": policy.net_arch,
            "ortho_init": bool(policy.ortho_init),
            "use_sde": bool(policy.use_sde),
            "log_std_init": float(policy.log_std_init),
            "full_std": bool(dist.get("full_std", True)),
            "use_expln": bool(dist.get("use_expln", False)),
            "squash_output": bool(policy.squash_output),
            "share_features_extractor": bool(policy.share_features_extractor),
        }
    elif name == "SACPolicy":
        activation = policy.activation_fn
        actor = policy.actor_kwargs
        kwargs = {
            "net_arch": policy.net_arch,
            "use_sde": bool(actor["use_sde"]),
            "log_std_init": float(actor["log_std_init"]),
            "use_expln": bool(actor["use_expln"]),
            "clip_mean": float(actor["clip_mean"]),
            "n_critics": int(policy.critic_kwargs["n_critics"]),
            "share_features_extractor": bool(policy.share_features_extractor),
        }
    else:
        activation = policy.activation_fn
        kwargs = {
            "net_arch": policy.net_arch,
            "n_critics": int(policy.critic_kwargs["n_critics"]),
            "share_features_extractor": bool(policy.share_features_extractor),
        }
    activations = _activations()
    act_name = next((n for n, cls in activations.items() if activation is cls), None)
    if act_name is None:
        raise ValueError(f"cannot export activation {activation!r}: the safe format allows {ACTIVATIONS}")
    kwargs["activation_fn"] = act_name
    kwargs["normalize_images"] = bool(policy.normalize_images)
    kwargs["net_arch"] = json.loads(json.dumps(kwargs["net_arch"]))  # plain lists / dicts
    spec = {
        "format": POLICY_FORMAT,
        "version": POLICY_FORMAT_VERSION,
        "class": name,
        "observation_space": box_to_dict(policy.observation_space),
        "action_space": box_to_dict(policy.action_space),
        "kwargs": kwargs,
    }
    _check_kwargs(name, kwargs, "policy")  # what we write, we can read
    return spec


def box_to_dict(space: Any) -> dict[str, Any]:
    """A gymnasium Box as JSON: type, shape, dtype, low, high (float32 values are exact as JSON floats)."""
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise ValueError(f"the safe format stores Box spaces only, got {space!r}")
    return {
        "type": "Box",
        "shape": [int(n) for n in space.shape],
        "dtype": str(space.dtype),
        "low": [float(v) for v in np.asarray(space.low).ravel()],
        "high": [float(v) for v in np.asarray(space.high).ravel()],
    }


def box_from_dict(d: Any, where: str) -> Any:
    """Inverse of `box_to_dict`, with its checks: a 1-D Box of float32/float64, finite bounds, low <= high."""
    from gymnasium import spaces

    if not isinstance(d, dict):
        raise ValueError(f"{where} must be an object (type, shape, dtype, low, high), got {_type(d)}")
    _exact_keys(d, ("type", "shape", "dtype", "low", "high"), where)
    if d["type"] != "Box":
        raise ValueError(f"{where}: only Box spaces are supported, got type {_short(d['type'])}")
    shape = d["shape"]
    if not isinstance(shape, list) or len(shape) != 1:
        raise ValueError(f"{where}: 'shape' must be a list of one dimension (a vector), got {_short(shape)}")
    n = _integer(shape[0], f"{where}: 'shape'[0]", 1, MAX_OBS_DIM)
    if not isinstance(d["dtype"], str) or d["dtype"] not in _SPACE_DTYPES:
        raise ValueError(f"{where}: 'dtype' must be one of {_SPACE_DTYPES}, got {_short(d['dtype'])}")
    bounds = []
    for key in ("low", "high"):
        values = d[key]
        if not isinstance(values, list) or len(values) != n:
            raise ValueError(f"{where}: {key!r} must be a list of {n} numbers, got {_short(values)}")
        with np.errstate(over="ignore"):
            array = np.array([_number(v, f"{where}: {key!r}") for v in values], dtype=d["dtype"])
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{where}: {key!r} overflows {d['dtype']}: {_short(values)}")
        bounds.append(array)
    low, high = bounds
    if not np.all(low <= high):
        raise ValueError(f"{where}: 'low' must not exceed 'high', got low={low} high={high}")
    return spaces.Box(low, high, (n,), dtype=np.dtype(d["dtype"]))


def validate_policy_spec(spec: Any, algo: str, where: str = "policy") -> dict[str, Any]:
    """Check the ``"policy"`` section: format, the algorithm's class, the spaces and the keywords (exactly
    the class's, each of its kind and within bounds). Returns it. Nothing named in it is imported."""
    if not isinstance(spec, dict):
        raise ValueError(f"{where} must be an object, got {_type(spec)}")
    _exact_keys(spec, ("format", "version", "class", "observation_space", "action_space", "kwargs", "weights"), where)
    if spec["format"] != POLICY_FORMAT or spec["version"] != POLICY_FORMAT_VERSION or isinstance(spec["version"], bool):
        raise ValueError(
            f"{where}: format {_short(spec['format'])} v{_short(spec['version'])} is not "
            f"{POLICY_FORMAT!r} v{POLICY_FORMAT_VERSION}"
        )
    name = spec["class"]
    want = POLICY_CLASSES[algo]
    if not isinstance(name, str) or name not in _KWARGS:
        raise ValueError(f"{where}: unknown policy class {_short(name)}; the safe loader builds {sorted(_KWARGS)}")
    if name != want:
        raise ValueError(f"{where}: the metadata says algorithm {algo!r}, whose policy is {want}, not {name}")
    box_from_dict(spec["observation_space"], f"{where}: 'observation_space'")
    box_from_dict(spec["action_space"], f"{where}: 'action_space'")
    _check_kwargs(name, spec["kwargs"], f"{where}: 'kwargs'")
    weights = spec["weights"]
    if not isinstance(weights, dict):
        raise ValueError(f"{where}: 'weights' must be an object (sha256), got {_type(weights)}")
    _exact_keys(weights, ("sha256",), f"{where}: 'weights'")
    digest = weights["sha256"]
    if not (isinstance(digest, str) and len(digest) == 64 and all(c in "0123456789abcdef" for c in digest)):
        raise ValueError(f"{where}: 'weights'['sha256'] must be 64 lower-case hex digits, got {_short(digest)}")
    return spec


def _check_kwargs(name: str, kwargs: Any, where: str) -> None:
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where} must be an object, got {_type(kwargs)}")
    kinds = _KWARGS[name]
    _exact_keys(kwargs, tuple(kinds), where)
    for key, kind in kinds.items():
        value, at = kwargs[key], f"{where}[{key!r}]"
        if kind == "bool" and not isinstance(value, bool):
            raise ValueError(f"{at} must be true or false, got {_short(value)}")
        if kind == "float":
            _number(value, at, bound=MAX_ABS_FLOAT)
        if kind == "critics":
            _integer(value, at, 1, MAX_CRITICS)
        if kind == "activation" and (not isinstance(value, str) or value not in ACTIVATIONS):
            raise ValueError(f"{at}: activation {_short(value)} is not one of the allowed {ACTIVATIONS}")
        if kind == "net_arch":
            _check_net_arch(value, _NET_ARCH_KEYS[name], at)
    if name == "ActorCriticPolicy" and kwargs["squash_output"] and not kwargs["use_sde"]:
        raise ValueError(f"{where}: squash_output needs use_sde (SB3's ActorCriticPolicy)")


def _check_net_arch(value: Any, keys: tuple[str, str], where: str) -> None:
    def layers(v: Any, at: str) -> None:
        if not isinstance(v, list) or len(v) > MAX_LAYERS:
            raise ValueError(f"{at} must be a list of at most {MAX_LAYERS} layer widths, got {_short(v)}")
        for i, width in enumerate(v):
            _integer(width, f"{at}[{i}]", 1, MAX_LAYER_WIDTH)

    if isinstance(value, dict):
        _exact_keys(value, keys, where)
        for k in keys:
            layers(value[k], f"{where}[{k!r}]")
    else:
        layers(value, where)


# --- weights --------------------------------------------------------------------------------------------------


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def save_weights(path: str | Path, state_dict: dict[str, Any]) -> Path:
    """Write a torch ``state_dict`` as ``PATH.npz`` (plain numeric arrays; `numpy.savez`)."""
    arrays = {k: v.detach().cpu().numpy() for k, v in state_dict.items()}
    for k, a in arrays.items():
        if a.dtype.name not in _WEIGHT_DTYPES:
            raise ValueError(f"cannot export weight {k!r} of dtype {a.dtype}: the safe format stores {_WEIGHT_DTYPES}")
    out = model_files(path).weights
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("wb") as f:  # a file object: savez would append .npz to a name
        np.savez(f, **arrays)
    return out


def read_weights(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a weights ``.npz``, read with ``allow_pickle=False``: a pickled object array, a pickle
    file or anything but plain float arrays is refused (ValueError naming the file and the array)."""
    if not path.is_file():
        raise ValueError(f"no weights file {path} (the model)")
    size = path.stat().st_size
    if size > MAX_WEIGHTS_BYTES:
        raise ValueError(f"weights file {path} is {size} bytes, more than the {MAX_WEIGHTS_BYTES} allowed")
    try:
        npz = np.load(path, allow_pickle=False)
    except ValueError as err:  # neither .npz nor .npy: numpy takes it for a pickle and refuses it
        raise ValueError(f"weights file {path} is not an .npz archive of arrays (refused: {err})") from err
    except (OSError, zipfile.BadZipFile, EOFError) as err:
        raise ValueError(f"weights file {path} is not a readable .npz archive: {err}") from err
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise ValueError(f"weights file {path} is a single .npy array, not an .npz archive of the state_dict")
    out: dict[str, np.ndarray] = {}
    with npz:
        declared = sum(info.file_size for info in npz.zip.infolist())
        if declared > MAX_WEIGHTS_BYTES:
            raise ValueError(f"weights file {path} unpacks to {declared} bytes, more than {MAX_WEIGHTS_BYTES}")
        for key in npz.files:
            try:
                arr = npz[key]
            except ValueError as err:  # "Object arrays cannot be loaded when allow_pickle=False"
                raise ValueError(
                    f"weights file {path}: array {key!r} is a pickled object array; refused (unpickling it would "
                    f"run code from the file): {err}"
                ) from err
            except (OSError, zipfile.BadZipFile, EOFError) as err:
                raise ValueError(f"weights file {path}: array {key!r} is unreadable: {err}") from err
            if arr.dtype.name not in _WEIGHT_DTYPES:
                raise ValueError(f"weights file {path}: array {key!r} has dtype {arr.dtype}, not {_WEIGHT_DTYPES}")
            out[key] = arr
    return out


def build_policy(spec: dict[str, Any], arrays: dict[str, np.ndarray], where: str) -> Any:
    """Rebuild the SB3 policy of a checked ``spec`` on the CPU and copy ``arrays`` in (strict: every key, shape
    and dtype must be the network's)."""
    import torch as th

    cls = _policy_classes()[spec["class"]]
    kwargs = dict(spec["kwargs"])
    kwargs["activation_fn"] = _activations()[kwargs["activation_fn"]]
    obs_space = box_from_dict(spec["observation_space"], f"{where}: 'observation_space'")
    act_space = box_from_dict(spec["action_space"], f"{where}: 'action_space'")
    policy = cls(obs_space, act_space, lr_schedule=_zero_schedule, **kwargs)
    expected = policy.state_dict()
    missing = sorted(set(expected) - set(arrays))
    unexpected = sorted(set(arrays) - set(expected))
    if missing or unexpected:
        raise ValueError(
            f"{where}: the weights do not fit the {spec['class']} the metadata describes: missing "
            f"{missing or 'none'}, unexpected {unexpected or 'none'}"
        )
    bad = [
        f"{k}: file {arrays[k].shape} {arrays[k].dtype}, network {tuple(t.shape)} {str(t.dtype).replace('torch.', '')}"
        for k, t in expected.items()
        if arrays[k].shape != tuple(t.shape) or str(arrays[k].dtype) != str(t.dtype).replace("torch.", "")
    ]
    if bad:
        raise ValueError(f"{where}: weights of the wrong shape or dtype for the network: {'; '.join(bad)}")
    policy.load_state_dict({k: th.from_numpy(np.array(a)) for k, a in arrays.items()}, strict=True)
    policy.set_training_mode(False)
    return policy


def _zero_schedule(progress_remaining: float) -> float:
    return 0.0


def _policy_classes() -> dict[str, type]:
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    return {"ActorCriticPolicy": ActorCriticPolicy, "SACPolicy": SACPolicy, "TD3Policy": TD3Policy}


def _activations() -> dict[str, type]:
    from torch import nn

    table = {
        "Tanh": nn.Tanh,
        "ReLU": nn.ReLU,
        "LeakyReLU": nn.LeakyReLU,
        "ELU": nn.ELU,
        "GELU": nn.GELU,
        "SiLU": nn.SiLU,
        "Sigmoid": nn.Sigmoid,
        "Identity": nn.Identity,
    }
    assert tuple(table) == ACTIVATIONS
    return table


# --- export and load ------------------------------------------------------------------------------------------


def export_policy(model: Any, path: str | Path, metadata: dict[str, Any]) -> dict[str, Any]:
    """Write the safe export of an SB3 ``model`` at ``path``: ``PATH.npz`` (its policy's state_dict) and
    ``PATH.json`` (``metadata`` with the ``"policy"`` section). Returns the metadata as written."""
    meta = validate_metadata({"format": METADATA_FORMAT, **metadata}, "metadata")
    check_spaces(model.policy.observation_space, model.policy.action_space, meta, "export")
    algo = meta["algo"]
    spec = policy_spec(model.policy)
    if spec["class"] != POLICY_CLASSES[algo]:
        raise ValueError(f"the metadata says {algo!r} (policy {POLICY_CLASSES[algo]}), the model has {spec['class']}")
    state = model.policy.state_dict()
    weights = save_weights(path, state)
    spec["weights"] = {"sha256": file_sha256(weights)}
    out = {k: v for k, v in metadata.items() if k not in ("format", "format_version")}
    out["policy"] = spec
    save_metadata(path, out)
    return {**out, "format": METADATA_FORMAT, "format_version": METADATA_VERSION}


def load_policy(path: str | Path, meta: dict[str, Any] | None = None) -> Any:
    """The SB3 policy of the safe export at ``path`` (``policy.predict(obs, deterministic=True)`` plays it),
    after every check: metadata types, policy class of the algorithm, spaces of the role's env, weights digest,
    plain arrays, strict state_dict. Runs no code from the files."""
    files = model_files(path)
    meta = load_metadata(path) if meta is None else validate_metadata(meta, f"metadata {files.metadata}")
    where = f"model {files.weights}"
    if "policy" not in meta:
        raise ValueError(f"metadata {files.metadata} has no 'policy' section: it does not describe {files.weights}")
    spec = validate_policy_spec(meta["policy"], meta["algo"], f"metadata {files.metadata}: 'policy'")
    obs_space = box_from_dict(spec["observation_space"], f"{where}: observation_space")
    act_space = box_from_dict(spec["action_space"], f"{where}: action_space")
    check_spaces(obs_space, act_space, meta, where)
    if not files.weights.is_file():
        raise ValueError(f"no weights file {files.weights} (the model) next to its metadata {files.metadata}")
    digest = file_sha256(files.weights)
    if digest != spec["weights"]["sha256"]:
        raise ValueError(
            f"weights file {files.weights} is not the one its metadata {files.metadata} describes (sha256 "
            f"{digest[:12]}..., expected {spec['weights']['sha256'][:12]}...): the files come from different exports"
        )
    arrays = read_weights(files.weights)
    return build_policy(spec, arrays, where)


def untrusted_zip_message(files: ModelFiles) -> str:
    return (
        f"{files.zip} is a stable-baselines3 zip without a safe export ({files.weights.name} next to "
        f"{files.metadata.name}); loading such a zip unpickles objects from it, which runs any code its author put "
        "there. If you trust the file (you trained it yourself), export it once: `python -m policies.model_io "
        f"export {files.zip}` (or policies.model_io.export_safe(path)), or load it as it is with --trust-model "
        "(trust=True), which lets the file run code on this machine"
    )


def load_sb3_model(path: str | Path, algo: str) -> Any:
    """Load SB3's own zip of algorithm ``algo`` on the CPU. **Runs code from the file** (SB3 unpickles its
    ``data``): only for models you trust."""
    try:
        import stable_baselines3 as sb3
    except ImportError as err:  # pragma: no cover - sb3 is in the train extra
        raise ValueError("learned policies need stable-baselines3: pip install 'pursuit-env[train]'") from err
    algo = str(algo).lower()
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r} in the metadata; expected one of {ALGOS}")
    zip_path = model_files(path).zip
    if not zip_path.is_file():
        raise ValueError(f"no model file {zip_path}")
    cls = getattr(sb3, algo.upper())
    try:
        model = cls.load(str(zip_path), device="cpu")
    except Exception as err:  # a zip of another algorithm, or a broken one: SB3 raises many kinds
        raise ValueError(f"{zip_path} does not load as a {algo.upper()} model: {type(err).__name__}: {err}") from err
    if type(model) is not cls:  # pragma: no cover - SB3's load returns cls
        raise ValueError(f"{zip_path} loaded as {type(model).__name__}, not {algo.upper()}")
    return model


def load_model(path: str | Path, role: str, *, trust: bool = False) -> tuple[Any, dict[str, Any]]:
    """(predictor, metadata) of the model of ``role`` at ``path``: the safe export by default; SB3's zip only
    with ``trust=True`` and no safe export. The predictor has ``predict(obs, deterministic=True)``."""
    files = model_files(path)
    meta = load_metadata(path)
    check_observation_layout(meta, role)
    if "policy" in meta and files.weights.is_file():
        return load_policy(path, meta), meta
    if trust and files.zip.is_file():
        model = load_sb3_model(path, meta["algo"])
        check_spaces(model.observation_space, model.action_space, meta, f"model {files.zip}")
        return model, meta
    if "policy" in meta:
        missing = f"no weights file {files.weights} (the model) next to its metadata {files.metadata}"
        if files.zip.is_file():
            raise UntrustedModelError(f"{missing}; there is {files.zip.name}: {untrusted_zip_message(files)}")
        raise ValueError(missing)
    if files.zip.is_file():
        raise UntrustedModelError(untrusted_zip_message(files))
    raise ValueError(
        f"no weights file {files.weights} (the model) next to its metadata {files.metadata}, which has no "
        "'policy' section either (metadata of a model saved before the safe format)"
    )


def export_safe(zip_path: str | Path, metadata: dict[str, Any] | None = None) -> Path:
    """Turn SB3's zip at ``zip_path`` (and its metadata JSON, or ``metadata``) into the safe export next to it;
    returns the weights path. **Loads the zip, which runs code from it**: only for a zip you trust."""
    files = model_files(zip_path)
    meta = load_metadata(zip_path) if metadata is None else validate_metadata(metadata)
    model = load_sb3_model(zip_path, meta["algo"])
    export_policy(model, zip_path, meta)
    return files.weights


def main(argv: Sequence[str] | None = None) -> int:
    """python -m policies.model_io export PATH: write the safe export of a trusted SB3 zip."""
    parser = argparse.ArgumentParser(prog="python -m policies.model_io", description=main.__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    exp = sub.add_parser("export", help="PATH.zip (trusted: it is loaded, which runs its code) -> PATH.npz + JSON")
    exp.add_argument("path", help="the model: PATH, PATH.zip or a training output folder")
    args = parser.parse_args(argv)
    try:
        out = export_safe(args.path)
    except ValueError as err:
        parser.exit(2, f"{parser.prog}: error: {err}\n")
    print(f"wrote {out} and the 'policy' section of {model_files(args.path).metadata}")
    return 0


# --- small checks ------------------------------------------------------------------------------------------------


def _type(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), f"a {type(value).__name__}"
    )


def _short(value: Any, n: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= n else text[: n - 3] + "..."


def _number(value: Any, where: str, *, positive: bool = False, bound: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} must be a number, got {_type(value)} {_short(value)}")
    try:
        x = float(value)
    except OverflowError as err:
        raise ValueError(f"{where} is too large: {_short(value)}") from err
    if not math.isfinite(x):
        raise ValueError(f"{where} must be finite, got {_short(value)}")
    if positive and x <= 0:
        raise ValueError(f"{where} must be positive, got {_short(value)}")
    if bound is not None and abs(x) > bound:
        raise ValueError(f"{where} must lie within +-{bound:g}, got {_short(value)}")
    return x


def _integer(value: Any, where: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{where} must be an integer, got {_type(value)} {_short(value)}")
    if not lo <= value <= hi:
        raise ValueError(f"{where} must lie in [{lo}, {hi}], got {_short(value)}")
    return value


def _exact_keys(d: dict[str, Any], keys: tuple[str, ...], where: str) -> None:
    missing = [k for k in keys if k not in d]
    unknown = sorted(str(k) for k in d if k not in keys)
    if missing or unknown:
        raise ValueError(
            f"{where}: missing keys {missing or 'none'}, unknown keys {_short(unknown)}; expected {list(keys)}"
        )


__all__ = [
    "ACTIVATIONS",
    "ALGOS",
    "METADATA_FORMAT",
    "METADATA_VERSION",
    "OBS_LAYOUT_VERSION",
    "POLICY_CLASSES",
    "POLICY_FORMAT",
    "PURSUER_STATE_FIELDS",
    "ROLES",
    "ModelFiles",
    "UntrustedModelError",
    "box_from_dict",
    "box_to_dict",
    "build_policy",
    "check_observation_layout",
    "check_params",
    "check_spaces",
    "expected_spaces",
    "export_policy",
    "export_safe",
    "load_metadata",
    "load_model",
    "load_policy",
    "load_sb3_model",
    "model_files",
    "model_paths",
    "observation_layout",
    "params_from_dict",
    "params_to_dict",
    "policy_spec",
    "read_weights",
    "save_metadata",
    "save_weights",
    "untrusted_zip_message",
    "validate_metadata",
    "validate_policy_spec",
]

if __name__ == "__main__":
    raise SystemExit(main())
