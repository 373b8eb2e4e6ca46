"""The safe export's weights: the policy's ``state_dict`` as ``PATH.npz`` (plain numeric arrays, read back with
``allow_pickle=False`` and bounded sizes) and the sha256 digest the metadata records of it."""

from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from policies.model_io.constants import _WEIGHT_DTYPES, MAX_WEIGHTS_BYTES
from policies.model_io.files import model_files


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
