"""Validated, atomically written ``.npz`` caches for derived tables (value tables, HJI grids).

A cache file is untrusted input: anything may have written, truncated or edited it. So each file holds, next
to its arrays,

* ``__key__``: the JSON text of its key (the kind of table, the code/format version and every parameter it
  depends on); the file name is a hash of the key, and a file whose stored key differs (another code
  version, a hash collision, a renamed file) is not used;
* ``__sha256__``: the SHA-256 over the arrays' names, dtypes, shapes and bytes.

``load`` reads with ``np.load(..., allow_pickle=False)`` and checks the key, the array names, their dtypes
and shapes and the checksum; on any failure it warns (`CacheWarning`) and returns None, and the caller
rebuilds and overwrites. ``save`` writes a temporary file in the same directory and renames it with
``os.replace``, which is atomic on POSIX and Windows: readers see the old file or the new one, never half of
one, and of two processes writing at once the last rename wins with a complete file.

The checksum catches truncation, bit rot and edits that do not recompute it. It is not a signature: a writer
that recomputes it can still plant a consistent file, which is why the value tables also spot-check a few
entries against the exact solver when they load one (`pursuit_env.game.value`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

CACHE_FORMAT = 1
"""Version of the file layout (key and checksum entries); part of every key."""

_KEY, _SUM = "__key__", "__sha256__"


class CacheWarning(UserWarning):
    """A cache file was missing pieces, corrupt, tampered with or from another version: it is rebuilt."""


def cache_dir() -> Path:
    """The cache directory: ``$PURSUIT_ENV_CACHE`` if set, else ``~/.cache/pursuit_env``."""
    env = os.environ.get("PURSUIT_ENV_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "pursuit_env"


def key_text(key: Mapping[str, object]) -> str:
    """Canonical JSON of a cache key (sorted keys; floats as repr, so that equal parameters give equal text)."""
    return json.dumps({"cache_format": CACHE_FORMAT, **key}, sort_keys=True, separators=(",", ":"))


def cache_path(kind: str, key: Mapping[str, object]) -> Path:
    """``cache_dir() / f"{kind}_{hash}.npz"``, the hash over ``key_text(key)``."""
    if not kind.isidentifier():
        raise ValueError(f"cache kind must be an identifier, got {kind!r}")
    digest = hashlib.sha256(key_text(key).encode()).hexdigest()[:20]
    return cache_dir() / f"{kind}_{digest}.npz"


def array_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over the arrays in name order: each name, dtype, shape and C-ordered bytes."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save(path: Path, arrays: Mapping[str, np.ndarray], key: Mapping[str, object], *, strict: bool = True) -> None:
    """Write ``arrays`` with their key and checksum to ``path`` atomically (temp file + ``os.replace``).

    With ``strict=False`` a directory that cannot be written (read-only home, full disk) costs a `CacheWarning`
    instead of an error: the caller keeps its table in memory and recomputes it in the next process.
    """
    path = Path(path)
    if any(name.startswith("__") for name in arrays):
        raise ValueError("cache array names must not start with '__'")
    arrays = {name: np.asarray(a) for name, a in arrays.items()}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _write(path, arrays, key)
    except OSError as err:
        if strict:
            raise
        warnings.warn(f"could not write cache file {path} ({err}); continuing without it", CacheWarning,
                      stacklevel=2)


def _write(path: Path, arrays: Mapping[str, np.ndarray], key: Mapping[str, object]) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays, **{_KEY: np.array(key_text(key)), _SUM: np.array(array_digest(arrays))})
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def load(
    path: Path,
    key: Mapping[str, object],
    shapes: Mapping[str, tuple[int, ...]],
    dtype: np.dtype | type = np.float64,
) -> dict[str, np.ndarray] | None:
    """The arrays of a valid cache file, or None (missing file: silently; invalid file: with a `CacheWarning`).

    Valid means: readable without pickle; exactly the names of ``shapes`` plus the key and checksum entries;
    the stored key equal to ``key``; every array of the expected shape and ``dtype``; the checksum matching.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            expected = set(shapes) | {_KEY, _SUM}
            if names != expected:
                return _reject(path, f"entries {sorted(names)} instead of {sorted(expected)}")
            stored_key = str(z[_KEY][()])
            if stored_key != key_text(key):
                return _reject(path, "its key (code version or parameters) differs from the one asked for")
            arrays = {name: z[name] for name in shapes}
            stored_sum = str(z[_SUM][()])
    except Exception as err:  # a truncated or foreign file can raise almost anything from zipfile/np.load
        return _reject(path, f"unreadable ({type(err).__name__}: {err})")
    for name, shape in shapes.items():
        a = arrays[name]
        if a.shape != tuple(shape) or a.dtype != np.dtype(dtype):
            return _reject(path, f"{name} has shape {a.shape} and dtype {a.dtype}, expected {tuple(shape)} {dtype}")
    if array_digest(arrays) != stored_sum:
        return _reject(path, "checksum mismatch (corrupt or edited)")
    return arrays


def _reject(path: Path, why: str) -> None:
    warnings.warn(f"ignoring cache file {path}: {why}; rebuilding it", CacheWarning, stacklevel=3)
    return None
