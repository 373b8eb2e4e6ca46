"""The ``"policy"`` section of the metadata: what rebuilds the network. The allow-listed SB3 policy classes
and activations, `policy_spec` (the section of a policy), the Box spaces as JSON and `validate_policy_spec`
(its checks: nothing named in it is imported)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from policies.model_io.checks import _exact_keys, _integer, _number, _short, _type, check_strip_cnn_kwargs
from policies.model_io.constants import (
    _KWARGS,
    _NET_ARCH_KEYS,
    _SPACE_DTYPES,
    ACTIVATIONS,
    ALGOS,
    MAX_ABS_FLOAT,
    MAX_CRITICS,
    MAX_LAYER_WIDTH,
    MAX_LAYERS,
    MAX_OBS_DIM,
    POLICY_CLASSES,
    POLICY_FORMAT,
    POLICY_FORMAT_VERSION,
)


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
    extractor = _extractor_spec(policy, name)
    if extractor is None and (
        policy.features_extractor_class is not FlattenExtractor or policy.features_extractor_kwargs
    ):
        raise ValueError(
            f"cannot export a policy with features extractor {policy.features_extractor_class.__name__} "
            f"{policy.features_extractor_kwargs}: the safe format rebuilds FlattenExtractor, and StripCNN for "
            "ActorCriticPolicy, only"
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
    if extractor is not None:
        kwargs["features_extractor"] = extractor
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


FEATURES_EXTRACTOR_KEYS = ("class", "width", "channels", "features_dim")
"""The optional ``features_extractor`` keyword of an ActorCriticPolicy's spec: `policies.strip_cnn.StripCNN`'s."""


def _extractor_spec(policy: Any, name: str) -> dict[str, Any] | None:
    """The ``features_extractor`` section of a policy whose extractor is `StripCNN` (None for any other)."""
    if policy.features_extractor_class.__name__ != "StripCNN" or name != "ActorCriticPolicy":
        return None
    from policies.strip_cnn import StripCNN

    if policy.features_extractor_class is not StripCNN:
        return None
    kw = dict(policy.features_extractor_kwargs)
    if set(kw) - {"width", "channels", "features_dim"}:
        raise ValueError(
            f"cannot export StripCNN keywords {sorted(kw)}: the safe format stores width, channels, features_dim"
        )
    spec = {
        "class": "StripCNN",
        "width": kw.get("width"),
        "channels": [int(c) for c in kw.get("channels", [])],
        "features_dim": int(kw.get("features_dim", 128)),
    }
    _check_extractor(spec, "policy")
    return spec


def _check_extractor(spec: Any, where: str) -> None:
    if not isinstance(spec, dict):
        raise ValueError(f"{where}['features_extractor'] must be an object, got {_type(spec)}")
    _exact_keys(spec, FEATURES_EXTRACTOR_KEYS, f"{where}['features_extractor']")
    if spec["class"] != "StripCNN":
        raise ValueError(f"{where}: features extractor {_short(spec['class'])} is not on the allow-list (StripCNN)")
    check_strip_cnn_kwargs(spec["width"], spec["channels"], spec["features_dim"], f"{where}['features_extractor']")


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
    if name == "ActorCriticPolicy" and "features_extractor" in kwargs:  # optional: absent = SB3's Flatten
        _check_extractor(kwargs["features_extractor"], where)
        kwargs = {k: v for k, v in kwargs.items() if k != "features_extractor"}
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
