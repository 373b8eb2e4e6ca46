"""Loading a model must not run code from its files: hostile models in every format the project reads.

Each payload writes a marker file when it runs. By default (no ``trust``), ``model:PATH`` / `LearnedEvader` /
``pursuit-env play`` / the league's task runner refuse: (a) SB3 zips whose ``data`` or ``.pth`` entries hold
a pickled payload, next to a valid-looking metadata JSON; (b) weights ``.npz`` files with a pickled object
array or a pickle in disguise; (c) metadata JSON with hostile content (wrong types, huge numbers, names of
modules where an activation or a class is expected). The marker never appears and nothing named in the JSON
is imported. With ``trust=True`` / ``--trust-model`` the zip's payload does run: that is what the flag risks.
"""

from __future__ import annotations

import base64
import builtins
import json
import pickle
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from policies import model_io
from policies.learned import LearnedEvader, LearnedPursuer, model_files, save_metadata
from policies.registry import make_evader, make_pursuer
from pursuit_env import cli
from pursuit_env.experiments import league
from pursuit_env.params import GameParams
from tests.policies.test_learned import model_metadata, observation_batch, save_safe, sb3_model

pytest.importorskip("stable_baselines3")


class Payload:
    """Unpickling this runs ``exec`` of code that writes ``marker`` (the pickle refers only to builtins.exec)."""

    def __init__(self, marker: Path) -> None:
        self.code = f"import pathlib; pathlib.Path({str(marker)!r}).write_text('payload ran')"

    def __reduce__(self) -> tuple[Callable[..., Any], tuple[str]]:
        return (builtins.exec, (self.code,))


def test_the_payload_runs_when_unpickled(tmp_path):
    """The payload is live: pickle.loads of it writes the marker (so its absence below means it did not run)."""
    marker = tmp_path / "marker"
    pickle.loads(pickle.dumps(Payload(marker)))
    assert marker.read_text() == "payload ran"


def evil_zip(path: Path, marker: Path, entry: str = "data", role: str = "evader") -> Path:
    """A real SB3 PPO zip at ``path``.zip with a payload in ``entry`` (``data``: its cloudpickled
    ``lr_schedule``; a ``.pth``: the whole entry), and a valid metadata JSON beside it (no safe export)."""
    zip_path = Path(str(path) + ".zip")
    sb3_model("ppo", role).save(str(zip_path))
    with zipfile.ZipFile(zip_path) as z:
        entries = {name: z.read(name) for name in z.namelist()}
    payload = pickle.dumps(Payload(marker))
    if entry == "data":
        data = json.loads(entries["data"])
        data["lr_schedule"][":serialized:"] = base64.b64encode(payload).decode()
        entries["data"] = json.dumps(data).encode()
    else:
        assert entry in entries
        entries[entry] = payload
    with zipfile.ZipFile(zip_path, "w") as z:
        for name, blob in entries.items():
            z.writestr(name, blob)
    save_metadata(path, model_metadata(role, "ppo"))
    return zip_path


ZIP_ENTRIES = ["data", "policy.optimizer.pth", "pytorch_variables.pth"]


def _league_task(evader: str = "random", pursuer: str = "feedback", trust: bool = False) -> league.GameTask:
    starts = np.array([[2.0, 1.0]])
    (task,) = league.league_tasks(
        [pursuer], [evader], starts, seed=0, dt=0.05, max_time=2.0, params=GameParams(), trust_model=trust
    )
    return task


# --- (a) SB3 zips ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("entry", ZIP_ENTRIES)
def test_a_hostile_sb3_zip_is_refused_by_every_default_loader(tmp_path, capsys, entry):
    marker = tmp_path / "marker"
    path = tmp_path / "evil"
    evil_zip(path, marker, entry)
    loaders: list[Callable[[], Any]] = [
        lambda: LearnedEvader(path),
        lambda: LearnedEvader(f"{path}.zip"),
        lambda: make_evader(f"model:{path}"),
        lambda: make_evader(f"model:{path}.zip"),
        lambda: league.play_task(_league_task(evader=f"model:{path}")),
        lambda: league.run_local([_league_task(evader=f"model:{path}")], workers=1, progress=False),
    ]
    for load in loaders:
        with pytest.raises(model_io.UntrustedModelError, match="stable-baselines3 zip without a safe export"):
            load()
        assert not marker.exists()
    with pytest.raises(SystemExit) as err:
        cli.main(["play", "--evader", f"model:{path}", "--start", "2,1", "--max-time", "1"])
    message = capsys.readouterr().err
    assert err.value.code == 2
    assert "python -m policies.model_io export" in message and "--trust-model" in message
    assert "runs any code" in message and "run code on this machine" in message
    assert not marker.exists()


def test_a_hostile_pursuer_zip_is_refused_too(tmp_path):
    marker = tmp_path / "marker"
    evil_zip(tmp_path / "evil", marker, role="pursuer")
    with pytest.raises(model_io.UntrustedModelError):
        make_pursuer(f"model:{tmp_path / 'evil'}")
    with pytest.raises(model_io.UntrustedModelError):
        league.play_task(_league_task(pursuer=f"model:{tmp_path / 'evil'}"))
    with pytest.raises(model_io.UntrustedModelError):
        LearnedPursuer(tmp_path / "evil")
    assert not marker.exists()


def test_a_metadata_claiming_a_safe_export_does_not_open_the_zip(tmp_path):
    """A JSON with a (forged) policy section and no .npz: "missing weights", the zip beside it untouched."""
    marker = tmp_path / "marker"
    _, good = save_safe(tmp_path, name="good")
    path = tmp_path / "evil"
    evil_zip(path, marker)
    (tmp_path / "evil.json").write_text(model_files(good).metadata.read_text())
    with pytest.raises(ValueError, match=r"no weights file .*evil.npz \(the model\).*there is evil.zip"):
        LearnedEvader(path)
    with pytest.raises(ValueError, match="no weights file"):
        LearnedEvader(path, trust=False)
    assert not marker.exists()


def test_the_safe_export_wins_over_a_zip_beside_it_even_when_trusted(tmp_path):
    marker = tmp_path / "marker"
    model, path = save_safe(tmp_path, name="m")
    evil_zip(tmp_path / "zipped", marker)
    model_files(path).zip.write_bytes((tmp_path / "zipped.zip").read_bytes())  # a hostile m.zip next to m.npz
    obs = observation_batch("evader")
    for trust in (False, True):
        evader = LearnedEvader(path, trust=trust)
        want = model.predict(obs, deterministic=True)[0]
        np.testing.assert_array_equal(evader.model.predict(obs, deterministic=True)[0], want)
    assert not marker.exists()


def test_trust_runs_the_zip_payload_which_is_why_it_is_opt_in(tmp_path, capsys):
    """Documents the risk of ``trust=True`` / ``--trust-model``: SB3's load unpickles ``data`` and the payload
    runs (here harmlessly, writing a marker in a tmp dir); the model then loads and plays as if nothing happened."""
    marker = tmp_path / "marker"
    path = tmp_path / "evil"
    evil_zip(path, marker)
    evader = LearnedEvader(path, trust=True)
    assert marker.read_text() == "payload ran"
    assert type(evader.model).__name__ == "PPO"
    marker.unlink()
    argv = ["play", "--evader", f"model:{path}", "--start", "2,1", "--max-time", "1", "--json", "--trust-model"]
    assert cli.main(argv) == 0
    assert json.loads(capsys.readouterr().out)["evader"] == f"model:{path}"
    assert marker.exists()
    marker.unlink()
    row = league.play_task(_league_task(evader=f"model:{path}", trust=True))
    assert row["evader"] == f"model:{path}" and marker.exists()


def test_trusted_zips_are_still_checked_against_the_role(tmp_path):
    sb3_model("ppo", "pursuer").save(str(tmp_path / "p.zip"))
    meta = model_metadata("evader", "ppo")  # a pursuer's network labelled as an evader
    save_metadata(tmp_path / "p", meta)
    with pytest.raises(ValueError, match=r"observes \(2,\) float32, but the evader's observation layout"):
        LearnedEvader(tmp_path / "p", trust=True)
    save_metadata(tmp_path / "p", {**model_metadata("pursuer", "ppo"), "algo": "sac"})  # another algorithm
    with pytest.raises(ValueError, match="does not load as a SAC model"):
        LearnedPursuer(tmp_path / "p", trust=True)


# --- (b) weights files ----------------------------------------------------------------------------------------------


def _refit_digest(path: Path) -> None:
    """Make the metadata's sha256 match the (tampered) weights, so that only the content checks stand."""
    files = model_files(path)
    meta = json.loads(files.metadata.read_text())
    meta["policy"]["weights"]["sha256"] = model_io.file_sha256(files.weights)
    files.metadata.write_text(json.dumps(meta))


def test_a_pickled_object_array_in_the_weights_is_refused(tmp_path):
    marker = tmp_path / "marker"
    model, path = save_safe(tmp_path)
    weights = model_files(path).weights
    arrays = {k: v.detach().numpy() for k, v in model.policy.state_dict().items()}
    key = "action_net.bias"
    arrays[key] = np.array([Payload(marker)], dtype=object)
    with weights.open("wb") as f:
        np.savez(f, **arrays)  # savez pickles object arrays (allow_pickle=True)
    _refit_digest(path)
    with np.load(weights, allow_pickle=True) as npz:  # the array really is a pickle: loading it unsafely runs it
        npz[key]
    assert marker.exists()
    marker.unlink()
    for load in (lambda: LearnedEvader(path), lambda: make_evader(f"model:{path}"), lambda: model_io.load_policy(path)):
        with pytest.raises(ValueError, match=f"array '{key}' is a pickled object array; refused"):
            load()
    with pytest.raises(ValueError, match="pickled object array"):
        league.play_task(_league_task(evader=f"model:{path}"))
    assert not marker.exists()


def test_a_pickle_posing_as_the_weights_is_refused(tmp_path):
    marker = tmp_path / "marker"
    _, path = save_safe(tmp_path)
    weights = model_files(path).weights
    weights.write_bytes(pickle.dumps(Payload(marker)))
    _refit_digest(path)
    with pytest.raises(ValueError, match=r"is not an \.npz archive of arrays \(refused"):
        LearnedEvader(path)
    assert not marker.exists()


def test_weights_that_do_not_fit_the_network_are_refused(tmp_path):
    model, path = save_safe(tmp_path)
    weights = model_files(path).weights
    good = {k: v.detach().numpy() for k, v in model.policy.state_dict().items()}

    def write(arrays: dict[str, np.ndarray]) -> None:
        with weights.open("wb") as f:
            np.savez(f, **arrays)
        _refit_digest(path)

    cases: list[tuple[dict[str, np.ndarray], str]] = [
        ({k: v for k, v in good.items() if k != "value_net.bias"}, r"missing \['value_net.bias'\], unexpected none"),
        ({**good, "extra.weight": np.zeros(3, np.float32)}, r"missing none, unexpected \['extra.weight'\]"),
        ({**good, "log_std": np.zeros(3, np.float32)}, r"log_std: file \(3,\) float32, network \(2,\) float32"),
        ({**good, "log_std": good["log_std"].astype(np.float64)}, r"log_std: file \(2,\) float64, network \(2,"),
        ({**good, "log_std": np.array(["a", "b"])}, r"array 'log_std' has dtype <U1"),
    ]
    for arrays, message in cases:
        write(arrays)
        with pytest.raises(ValueError, match=message):
            LearnedEvader(path)
    with weights.open("wb") as f:
        np.save(f, good["log_std"])  # a single .npy array
    _refit_digest(path)
    with pytest.raises(ValueError, match=r"single \.npy array"):
        LearnedEvader(path)
    weights.write_bytes(b"PK\x03\x04 not really a zip")
    _refit_digest(path)
    with pytest.raises(ValueError, match=r"not (a readable|an) \.npz"):
        LearnedEvader(path)


def test_weights_of_another_export_are_refused_by_their_digest(tmp_path):
    _, a = save_safe(tmp_path, name="a", seed=1)
    _, b = save_safe(tmp_path, name="b", seed=2)
    model_files(a).weights.write_bytes(model_files(b).weights.read_bytes())
    with pytest.raises(ValueError, match="is not the one its metadata .* describes .*different exports"):
        LearnedEvader(a)


# --- (c) hostile metadata -------------------------------------------------------------------------------------------


def _set(*keys: str, value: Any) -> Callable[[Any], Any]:
    def edit(meta: Any) -> Any:
        d = meta
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
        return meta

    return edit


def _drop(*keys: str) -> Callable[[Any], Any]:
    def edit(meta: Any) -> Any:
        d = meta
        for k in keys[:-1]:
            d = d[k]
        del d[keys[-1]]
        return meta

    return edit


HOSTILE_METADATA: list[tuple[str, Callable[[Any], Any] | str, str]] = [
    ("a list", lambda m: [m], "must be a JSON object, got a list"),
    ("a string", lambda m: "model", "must be a JSON object, got a string"),
    ("not JSON", "{'role': 'evader'", "is not valid JSON"),
    ("deeply nested", "[" * 100_000 + "]" * 100_000, "is not valid JSON"),
    ("a 5000-digit number", lambda m: {**m, "dt": "DIGITS"}, "is not valid JSON"),
    ("other format", _set("format", value="sb3"), "is not a pursuit-env-learned-policy file"),
    ("format version", _set("format_version", value=99), "format_version 99 is not one of"),
    ("role", _set("role", value="admin"), "unknown role 'admin'"),
    ("role type", _set("role", value=["evader"]), r"unknown role \['evader'\]"),
    ("algorithm", _set("algo", value="os.system"), "unknown algorithm 'os.system'"),
    ("other algorithm", _set("algo", value="sac"), "algorithm 'sac', whose policy is SACPolicy, not ActorCriticPolicy"),
    ("params type", _set("params", value="fast"), "'params' must hold v_pursuer, v_evader, b and l, got 'fast'"),
    ("params value type", _set("params", "v_evader", value="0.5"), r"'params'\['v_evader'\] must be a number"),
    ("params extra", _set("params", "os", value=1.0), "'params' must hold"),
    ("params invalid", _set("params", "v_evader", value=3.0), "not valid game parameters"),
    ("max_time type", _set("max_time", value="20"), "'max_time' must be a number, got a string"),
    ("max_time boolean", _set("max_time", value=True), "'max_time' must be a number, got a boolean"),
    ("max_time infinite", lambda m: {**m, "max_time": "INF"}, "'max_time' must be finite"),
    ("dt huge", _set("dt", value=10**400), "'dt' is too large"),
    ("dt negative", _set("dt", value=-1.0), "'dt' must be positive"),
    ("observation type", _set("observation", value="evader-vector"), "'observation' must be an object"),
    ("observation fields", _set("observation", "fields", value="x,y"), r"'fields'\] must be a list of names"),
    ("policy type", _set("policy", value=["ActorCriticPolicy"]), "'policy' must be an object, got a list"),
    ("policy class", _set("policy", "class", value="antigravity.Fly"), "unknown policy class 'antigravity.Fly'"),
    ("policy format", _set("policy", "format", value="pickle"), "format 'pickle' v1 is not"),
    ("policy extra key", _set("policy", "loader", value="this"), r"unknown keys \['loader'\]"),
    ("activation", _set("policy", "kwargs", "activation_fn", value="os.system"), "activation 'os.system' is not one"),
    ("activation module", _set("policy", "kwargs", "activation_fn", value="antigravity"), "activation 'antigravity'"),
    ("activation type", _set("policy", "kwargs", "activation_fn", value={"cls": "Tanh"}), "activation {'cls'"),
    ("kwarg missing", _drop("policy", "kwargs", "ortho_init"), r"missing keys \['ortho_init'\]"),
    (
        "kwarg extra",
        _set("policy", "kwargs", "features_extractor_class", value="this.Extractor"),
        r"unknown keys \['features_extractor_class'\]",
    ),
    ("kwarg type", _set("policy", "kwargs", "ortho_init", value="yes"), r"\['ortho_init'\] must be true or false"),
    ("kwarg huge", _set("policy", "kwargs", "log_std_init", value=1e300), r"must lie within \+-1e\+06"),
    ("net_arch huge", _set("policy", "kwargs", "net_arch", value=[10**9]), r"must lie in \[1, 1024\]"),
    ("net_arch deep", _set("policy", "kwargs", "net_arch", value=[8] * 100), "at most 8 layer widths"),
    ("net_arch type", _set("policy", "kwargs", "net_arch", value="64,64"), "must be a list of at most"),
    ("net_arch float", _set("policy", "kwargs", "net_arch", value=[16.0, 16]), "must be an integer, got a float"),
    ("net_arch keys", _set("policy", "kwargs", "net_arch", value={"pi": [8], "qf": [8]}), r"missing keys \['vf'\]"),
    ("squash", _set("policy", "kwargs", "squash_output", value=True), "squash_output needs use_sde"),
    ("space type", _set("policy", "observation_space", "type", value="Dict"), "only Box spaces are supported"),
    ("space dtype", _set("policy", "observation_space", "dtype", value="object"), "'dtype' must be one of"),
    ("space shape", _set("policy", "observation_space", "shape", value=[1e10]), r"'shape'\[0\] must be an integer"),
    ("space size", _set("policy", "observation_space", "shape", value=[10**12]), r"must lie in \[1, 4096\]"),
    ("space image", _set("policy", "observation_space", "shape", value=[3, 64, 64]), "a list of one dimension"),
    ("space bounds", lambda m: _set("policy", "observation_space", "low", value=["NAN"] * 9)(m), "must be finite"),
    ("space bounds overflow", _set("policy", "observation_space", "high", value=[1e300] * 9), "overflows float32"),
    ("space bounds type", _set("policy", "observation_space", "low", value="-inf"), "must be a list of 9 numbers"),
    ("space length", _set("policy", "observation_space", "shape", value=[2]), "must be a list of 2 numbers"),
    ("action space", _set("policy", "action_space", "high", value=[5.0, 5.0]), "action space .* is not the evader"),
    ("digest", _set("policy", "weights", "sha256", value="0" * 64), "is not the one its metadata"),
    ("digest type", _set("policy", "weights", "sha256", value=12), "must be 64 lower-case hex digits"),
    ("weights extra", _set("policy", "weights", "file", value="/etc/passwd"), r"unknown keys \['file'\]"),
]


@pytest.mark.parametrize(("edit", "message"), [c[1:] for c in HOSTILE_METADATA], ids=[c[0] for c in HOSTILE_METADATA])
def test_hostile_metadata_is_refused_clearly_and_imports_nothing(tmp_path, edit, message):
    _, path = save_safe(tmp_path)
    meta_path = model_files(path).metadata
    if isinstance(edit, str):
        text = edit
    else:
        text = json.dumps(edit(json.loads(meta_path.read_text())))
        text = text.replace('"DIGITS"', "9" * 5000).replace('"INF"', "1e999").replace('"NAN"', "NaN")
    meta_path.write_text(text)
    before = set(sys.modules)
    for load in (lambda: LearnedEvader(path), lambda: make_evader(f"model:{path}")):
        with pytest.raises(ValueError, match=message):
            load()
    assert not {"antigravity", "this"} & (set(sys.modules) - before)


def test_the_evader_model_is_not_a_pursuer_and_other_games_are_refused(tmp_path):
    _, path = save_safe(tmp_path)
    with pytest.raises(ValueError, match="trained as the 'evader', not as the 'pursuer'"):
        make_pursuer(f"model:{path}")
    with pytest.raises(ValueError, match=r"trained for GameParams\(v_pursuer=1.0, v_evader=0.5.* retrain"):
        LearnedEvader(path, params=GameParams(v_evader=0.4))
    with pytest.raises(ValueError, match="retrain it for these parameters"):
        LearnedEvader(path).reset(GameParams(b=0.5), np.random.default_rng(0), 0.05)


def test_a_pursuer_network_labelled_as_an_evader_is_refused(tmp_path):
    """The role in the metadata must be the network's: its observation space is checked against the layout."""
    _, path = save_safe(tmp_path, "sac", "pursuer", name="p")
    meta = json.loads(model_files(path).metadata.read_text())
    meta["role"], meta["observation"] = "evader", model_io.observation_layout("evader")
    model_files(path).metadata.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"observes \(2,\) float32, but the evader's observation layout"):
        LearnedEvader(path)


def test_missing_files_are_named_for_what_they_are(tmp_path):
    with pytest.raises(ValueError, match=r"no model at .*nothing: expected .*nothing\.npz \(weights\) and"):
        LearnedEvader(tmp_path / "nothing")
    _, path = save_safe(tmp_path)
    files = model_files(path)
    weights = files.weights.read_bytes()
    files.weights.unlink()
    with pytest.raises(ValueError, match=r"^no weights file .*m\.npz \(the model\) next to its metadata .*m\.json$"):
        LearnedEvader(path)
    files.weights.write_bytes(weights)
    files.metadata.unlink()
    with pytest.raises(ValueError, match=r"^no metadata file .*m\.json next to the model .*m\.npz"):
        LearnedEvader(path)
    sb3_model("ppo", "evader").save(str(tmp_path / "z.zip"))
    with pytest.raises(ValueError, match=r"^no metadata file .*z\.json next to the model .*z\.zip"):
        LearnedEvader(tmp_path / "z", trust=True)
    save_metadata(tmp_path / "v1", model_metadata("evader", "ppo"))  # metadata of no model at all
    with pytest.raises(ValueError, match=r"^no weights file .*v1\.npz \(the model\) .*no 'policy' section"):
        LearnedEvader(tmp_path / "v1", trust=True)
