"""The files of a model on disk: SB3's zip, the metadata JSON and the safe export's weights (``PATH.*``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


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
