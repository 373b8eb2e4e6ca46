"""The safe export of an SB3 model (`export_policy`), of a trusted SB3 zip (`export_safe`) and its command
line, ``python -m policies.model_io export PATH`` (`main`)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from policies.model_io.constants import METADATA_FORMAT, METADATA_VERSION, POLICY_CLASSES
from policies.model_io.files import model_files
from policies.model_io.loading import load_sb3_model
from policies.model_io.metadata import check_spaces, load_metadata, save_metadata, validate_metadata
from policies.model_io.spec import policy_spec
from policies.model_io.weights import file_sha256, save_weights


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
