"""The validated, atomic .npz cache (pursuit_env.game.cache): every way a file can be wrong is rejected."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pursuit_env.game import cache

KEY = {"kind": "test", "version": 3, "a": 1.5}
SHAPES = {"x": (4,), "m": (2, 3)}


def arrays(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"x": rng.normal(size=4), "m": rng.normal(size=(2, 3))}


@pytest.fixture
def path(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("PURSUIT_ENV_CACHE", str(tmp_path))
    return cache.cache_path("test", KEY)


def load_quietly(path: Path, key=KEY, shapes=SHAPES):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a valid file must load without any warning
        return cache.load(path, key, shapes)


def test_roundtrip_and_path(path, tmp_path):
    assert path.parent == tmp_path and path.name.startswith("test_") and path.suffix == ".npz"
    cache.save(path, arrays(), KEY)
    got = load_quietly(path)
    assert set(got) == set(SHAPES)
    for name, a in arrays().items():
        assert np.array_equal(got[name], a)
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_missing_file_is_none_without_warning(path):
    assert load_quietly(path) is None


def test_key_text_holds_the_format_version_and_the_path_depends_on_every_entry():
    assert f'"cache_format":{cache.CACHE_FORMAT}' in cache.key_text(KEY)
    assert cache.cache_path("test", {**KEY, "version": 4}) != cache.cache_path("test", KEY)
    assert cache.cache_path("test", {**KEY, "a": 1.5000000001}) != cache.cache_path("test", KEY)


def tamper(path: Path, name: str, change) -> None:
    """Rewrite one array of the npz in place, keeping the stored checksum (an edit that does not recompute it)."""
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    data[name] = change(data[name])
    with open(path, "wb") as f:
        np.savez(f, **data)


@pytest.mark.parametrize(
    ("corrupt", "why"),
    [
        (lambda p: tamper(p, "x", lambda a: a + 1e-12), "checksum"),
        (lambda p: tamper(p, "m", lambda a: a[:, :2]), "shape"),
        (lambda p: tamper(p, "m", lambda a: a.astype(np.float32)), "dtype"),
        (lambda p: tamper(p, "__key__", lambda a: np.array(cache.key_text({**KEY, "version": 2}))), "key"),
        (lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]), "unreadable"),
        (lambda p: p.write_bytes(b""), "unreadable"),
        (lambda p: p.write_bytes(b"not a zip file at all"), "unreadable"),
    ],
    ids=["edited", "reshaped", "retyped", "other-version", "truncated", "empty", "garbage"],
)
def test_an_invalid_file_is_rejected_with_a_warning(path, corrupt, why):
    cache.save(path, arrays(), KEY)
    corrupt(path)
    with pytest.warns(cache.CacheWarning, match=why):
        assert cache.load(path, KEY, SHAPES) is None


def test_extra_or_missing_entries_are_rejected(path):
    with open(path, "wb") as f:
        np.savez(f, x=np.zeros(4), __key__=np.array(cache.key_text(KEY)), __sha256__=np.array("0"))
    with pytest.warns(cache.CacheWarning, match="entries"):
        assert cache.load(path, KEY, SHAPES) is None


def test_pickled_content_is_never_loaded(path):
    # An object array needs pickle: np.load(allow_pickle=False) refuses it, so the file is rejected.
    with open(path, "wb") as f:
        np.savez(f, x=np.array([{"evil": 1}] * 4, dtype=object), m=np.zeros((2, 3)),
                 __key__=np.array(cache.key_text(KEY)), __sha256__=np.array("0"))
    with pytest.warns(cache.CacheWarning, match="unreadable"):
        assert cache.load(path, KEY, SHAPES) is None


def test_reserved_names_are_refused(path):
    with pytest.raises(ValueError, match="__"):
        cache.save(path, {"__key__": np.zeros(1)}, KEY)
    with pytest.raises(ValueError, match="identifier"):
        cache.cache_path("../evil", KEY)


def test_a_failed_write_leaves_the_old_file_and_no_temporary_file(path, tmp_path, monkeypatch):
    cache.save(path, arrays(0), KEY)

    def crash(f, **kwargs):  # a writer killed half-way through
        f.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt

    monkeypatch.setattr(cache.np, "savez", crash)
    with pytest.raises(KeyboardInterrupt):
        cache.save(path, arrays(1), KEY)
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == [path]
    assert np.array_equal(load_quietly(path)["x"], arrays(0)["x"])


WRITER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from pathlib import Path
    from pursuit_env.game import cache
    path, seed = Path(sys.argv[1]), int(sys.argv[2])
    key = {"kind": "test", "version": 3, "a": 1.5}
    for k in range(60):
        rng = np.random.default_rng(seed * 1000 + k)
        cache.save(path, {"x": rng.normal(size=4000), "m": rng.normal(size=(2, 3))}, key)
    """
)


def test_two_processes_writing_at_once_leave_a_valid_file(path):
    shapes = {"x": (4000,), "m": (2, 3)}
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[2]),
                                                         os.environ.get("PYTHONPATH", "")])}
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(path), str(s)], env=env) for s in (1, 2)]
    seen = 0
    while any(w.poll() is None for w in writers):
        if path.exists():
            # Readers only ever see a complete file of one writer or the other (os.replace is atomic).
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                got = cache.load(path, KEY, shapes)
            assert got is not None and got["x"].shape == (4000,)
            seen += 1
    assert [w.wait() for w in writers] == [0, 0]
    assert seen > 0
    assert load_quietly(path, shapes=shapes) is not None
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # every temporary file was renamed
    assert zipfile.is_zipfile(path)


def test_an_unwritable_directory_warns_unless_strict(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    path = blocker / "sub" / "test_x.npz"  # its parent cannot be created
    with pytest.raises(OSError):
        cache.save(path, arrays(), KEY)
    with pytest.warns(cache.CacheWarning, match="could not write"):
        cache.save(path, arrays(), KEY, strict=False)
