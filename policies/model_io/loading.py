"""Loading a model: the SB3 policy rebuilt from the safe export (`load_policy`, `build_policy`), SB3's own zip
only when trusted (`load_sb3_model`), and `load_model`, which picks between them and refuses an untrusted zip."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from policies.model_io.constants import ALGOS
from policies.model_io.files import ModelFiles, model_files
from policies.model_io.metadata import check_observation_layout, check_spaces, load_metadata, validate_metadata
from policies.model_io.spec import _activations, _policy_classes, box_from_dict, validate_policy_spec
from policies.model_io.weights import file_sha256, read_weights


class UntrustedModelError(ValueError):
    """Only SB3's own zip is there, and loading it would run code from the file (``trust`` not given)."""


def build_policy(spec: dict[str, Any], arrays: dict[str, np.ndarray], where: str) -> Any:
    """Rebuild the SB3 policy of a checked ``spec`` on the CPU and copy ``arrays`` in (strict: every key, shape
    and dtype must be the network's)."""
    import torch as th

    cls = _policy_classes()[spec["class"]]
    kwargs = dict(spec["kwargs"])
    kwargs["activation_fn"] = _activations()[kwargs["activation_fn"]]
    extractor = kwargs.pop("features_extractor", None)
    if extractor is not None:  # checked by validate_policy_spec: StripCNN, bounded integers
        from policies.strip_cnn import StripCNN

        kwargs["features_extractor_class"] = StripCNN
        kwargs["features_extractor_kwargs"] = {k: extractor[k] for k in ("width", "channels", "features_dim")}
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
