"""The metadata JSON: its schema and checks (role, algorithm, GameParams, observation layout), reading and
writing it, and the checks of a model against it (observation layout, params, the spaces of its role's env).
The ``"policy"`` section is `policies.model_io.spec`'s."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from policies.model_io.checks import _number, _short, _type
from policies.model_io.constants import (
    ALGOS,
    MAX_METADATA_BYTES,
    METADATA_FORMAT,
    METADATA_VERSION,
    METADATA_VERSIONS,
    OBS_LAYOUT_VERSION,
    PURSUER_STATE_FIELDS,
    ROLES,
)
from policies.model_io.files import model_files
from policies.symmetry import SYMMETRIES
from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import CAMERA_PRESETS
from pursuit_env.cameras.strip import DEFAULT_STRIP_WIDTH, StripCamera
from pursuit_env.envs import spaces as sp
from pursuit_env.game.engine import EVADER_BODY_MODES
from pursuit_env.params import GameParams

PURSUER_OBS = ("state", "bearings", "strip")
"""What a learned pursuer may observe: the reduced state (Eq. 1), its markers' bearings, or the one-row strip
image (`cameras.strip`; the last two with no state estimate)."""


def bearings_fields(n_markers: int) -> list[str]:
    """Names of `spaces.bearings_space`'s entries: per marker i, sin_t{i}, cos_t{i}, detected{i}."""
    return [f"{name}{i}" for i in range(n_markers) for name in ("sin_t", "cos_t", "detected")]


def strip_fields(width: int) -> list[str]:
    """Names of `spaces.strip_space`'s entries: per pixel c, b{c}, g{c}, r{c}."""
    return [f"{ch}{c}" for c in range(width) for ch in ("b", "g", "r")]


def observation_layout(
    role: str, controlled_body: bool = False, pursuer_obs: str = "state", strip_width: int = DEFAULT_STRIP_WIDTH
) -> dict[str, Any]:
    """The observation layout a model of ``role`` is trained on, as stored in its metadata; an evader that turns
    its own body (``evader_body="controlled"``) also observes `spaces.EVADER_BODY_OBS_FIELDS`; a pursuer with
    ``pursuer_obs="bearings"`` observes the default `MarkerPattern`'s markers' bearings (`spaces.bearings_space`),
    with "strip" the one-row image of ``strip_width`` pixels (`spaces.strip_space`)."""
    if pursuer_obs not in PURSUER_OBS:
        raise ValueError(f"pursuer_obs must be one of {PURSUER_OBS}, got {pursuer_obs!r}")
    if pursuer_obs != "state" and role != "pursuer":
        raise ValueError(f"pursuer_obs {pursuer_obs!r} is a pursuer's observation, not the {role!r}'s")
    if pursuer_obs == "bearings":
        fields = bearings_fields(MarkerPattern().n_markers)
        return {"version": OBS_LAYOUT_VERSION, "kind": "pursuer-bearings", "fields": fields}
    if pursuer_obs == "strip":
        return {"version": OBS_LAYOUT_VERSION, "kind": "pursuer-strip", "fields": strip_fields(strip_width)}
    if role == "evader":
        if controlled_body:
            fields = [*sp.EVADER_OBS_FIELDS, *sp.EVADER_BODY_OBS_FIELDS]
            return {"version": OBS_LAYOUT_VERSION, "kind": "evader-vector-body", "fields": fields}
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
    body = meta.get("evader_body", "velocity")
    if not isinstance(body, str) or body not in EVADER_BODY_MODES:
        raise ValueError(f"{where}: 'evader_body' must be one of {EVADER_BODY_MODES}, got {_short(body)}")
    if body == "controlled" and role != "evader":
        raise ValueError(f"{where}: 'evader_body' 'controlled' is an evader's, but the role is {role!r}")
    symmetry = meta.get("symmetry", "none")  # older models have none
    if not isinstance(symmetry, str) or symmetry not in SYMMETRIES:
        raise ValueError(f"{where}: 'symmetry' must be one of {SYMMETRIES}, got {_short(symmetry)}")
    if symmetry != "none" and role != "pursuer":
        raise ValueError(f"{where}: 'symmetry' {symmetry!r} folds a pursuer's reduced state, but the role is {role!r}")
    _check_pursuer_obs(meta, where, role, symmetry)
    return {**meta, "algo": algo.lower()}


def _check_pursuer_obs(meta: dict[str, Any], where: str, role: str, symmetry: str) -> None:
    pursuer_obs = meta.get("pursuer_obs", "state")  # older models observe the state
    if not isinstance(pursuer_obs, str) or pursuer_obs not in PURSUER_OBS:
        raise ValueError(f"{where}: 'pursuer_obs' must be one of {PURSUER_OBS}, got {_short(pursuer_obs)}")
    if pursuer_obs == "state":
        return
    if role != "pursuer":
        raise ValueError(f"{where}: 'pursuer_obs' {pursuer_obs!r} is a pursuer's observation, but the role is {role!r}")
    if symmetry != "none":
        raise ValueError(f"{where}: 'symmetry' {symmetry!r} folds the reduced state; a {pursuer_obs} pursuer has none")
    if pursuer_obs == "strip":
        model_strip(meta, where)
        return
    camera = meta.get("camera")
    if not isinstance(camera, str) or camera not in CAMERA_PRESETS:
        raise ValueError(f"{where}: a bearings pursuer needs 'camera', one of {CAMERA_PRESETS}, got {_short(camera)}")


STRIP_KEYS = ("width", "min_radius", "position_noise", "intensity_noise")
"""The `StripCamera` fields a strip pursuer's metadata records."""


def model_strip(meta: dict[str, Any], where: str = "metadata") -> StripCamera:
    """The `StripCamera` a strip pursuer was trained with (its metadata's ``strip``: width and noise)."""
    spec = meta.get("strip")
    if not isinstance(spec, dict) or set(spec) != set(STRIP_KEYS):
        raise ValueError(f"{where}: a strip pursuer needs 'strip' with the keys {list(STRIP_KEYS)}, got {_short(spec)}")
    try:
        return StripCamera(**spec)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{where}: 'strip': {err}") from None


def _layout_of(meta: dict[str, Any], role: str) -> dict[str, Any]:
    """The layout this code builds for a model of ``meta`` (its body mode, its pursuer observation)."""
    kind = model_pursuer_obs(meta)
    width = model_strip(meta).width if kind == "strip" and role == "pursuer" else DEFAULT_STRIP_WIDTH
    return observation_layout(role, controls_body(meta), kind if role == "pursuer" else "state", width)


def model_pursuer_obs(meta: dict[str, Any]) -> str:
    """What a pursuer model observes: "state", "bearings" (through its metadata's ``camera``) or "strip" (its
    metadata's ``strip`` camera); models from before the key observe the state."""
    return meta.get("pursuer_obs", "state")


def model_symmetry(meta: dict[str, Any]) -> str:
    """The mirror fold the model was trained with (`policies.symmetry`; "none" for models without the key)."""
    return meta.get("symmetry", "none")


def check_observation_layout(meta: dict[str, Any], role: str) -> None:
    """Raise ValueError unless the model's role is ``role`` and its observation layout is the one this code
    builds for it."""
    if meta.get("role") != role:
        raise ValueError(f"the model was trained as the {_short(meta.get('role'))}, not as the {role!r}")
    want, got = _layout_of(meta, role), meta.get("observation")
    if not isinstance(got, dict):
        raise ValueError(f"the model's metadata 'observation' must be an object, got {_type(got)}")
    fields = got.get("fields")
    if got.get("version") != want["version"] or not isinstance(fields, list) or fields != want["fields"]:
        raise ValueError(
            f"the model was trained on observation layout v{got.get('version')} {_short(fields)}, but this "
            f"code builds v{want['version']} {want['fields']}: retrain it"
        )


def controls_body(meta: dict[str, Any]) -> bool:
    """Whether the model (an evader) turns its own body: trained with ``evader_body="controlled"``."""
    return meta.get("evader_body", "velocity") == "controlled"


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
            obs_space = sp.evader_observation_space(params, max_time, float(r_max), controls_body(meta))
        elif model_pursuer_obs(meta) == "state":
            obs_space = sp.pursuer_state_space(params, max_time, float(r_max))
    if model_pursuer_obs(meta) == "bearings":
        obs_space = sp.bearings_space(MarkerPattern().n_markers)
    elif model_pursuer_obs(meta) == "strip":
        obs_space = sp.strip_space(model_strip(meta))
    action_space = sp.evader_action_space(controls_body(meta)) if role == "evader" else sp.pursuer_action_space(params)
    return obs_space, action_space


def check_spaces(observation_space: Any, action_space: Any, meta: dict[str, Any], who: str) -> None:
    """Raise ValueError unless the model's spaces are those of its role's env: observations of the role's
    layout (shape (len(fields),), float32, the env's bounds when known) and the env's action Box."""
    from gymnasium import spaces

    role = meta["role"]
    layout = _layout_of(meta, role)["fields"]
    n_fields = len(layout)
    want_obs, want_act = expected_spaces(meta)
    for name, space in (("observation", observation_space), ("action", action_space)):
        if not isinstance(space, spaces.Box):
            raise ValueError(f"{who}: the model's {name} space must be a Box, got {space!r}")
    if observation_space.shape != (n_fields,) or observation_space.dtype != np.float32:
        raise ValueError(
            f"{who}: the model observes {observation_space.shape} {observation_space.dtype}, but the {role}'s "
            f"observation layout {layout} is ({n_fields},) float32"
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
