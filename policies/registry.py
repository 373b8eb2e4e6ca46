"""Policies by name, as the CLI, the benchmarks and the envs spell them (``NAME[:ARG]``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from policies import evaders, pursuers, sensing_evaders
from policies.batched import BatchFeedbackPursuer, BatchOptimalEvader, BatchRandomEvader


def _visual(camera: str) -> Callable[[str | None], Any]:
    def make(arg: str | None) -> Any:
        from policies.visual import VisualPursuer

        if arg is None:
            return VisualPursuer(camera=camera)
        if arg in ("paper", "robust"):  # Algorithm 1 as printed (PAPER_PIPELINE); ROBUST_PIPELINE
            return VisualPursuer(camera=camera, preset=arg)
        return VisualPursuer(camera=camera, estimator=arg)

    return make


def _model_evader(arg: str | None, trust: bool = False) -> Any:
    if not arg:
        raise ValueError("evader 'model' needs a path: model:PATH")
    from policies.learned import LearnedEvader

    return LearnedEvader(arg, trust=trust)


def _model_pursuer(arg: str | None, trust: bool = False) -> Any:
    if not arg:
        raise ValueError("pursuer 'model' needs a path: model:PATH")
    from policies.learned import LearnedPursuer

    return LearnedPursuer(arg, trust=trust)


def _no_arg(cls: type) -> Callable[[str | None], Any]:
    def make(arg: str | None) -> Any:
        if arg is not None:
            raise ValueError(f"{cls.__name__} takes no argument, got {arg!r}")
        return cls()

    return make


def _straight(arg: str | None) -> Any:
    try:
        heading = float(arg) if arg is not None else 0.0
    except ValueError as err:
        raise ValueError(f"straight:HEADING needs a number in radians, got {arg!r}") from err
    return evaders.StraightLineEvader(heading)


PURSUERS: dict[str, Callable[[str | None], Any]] = {
    "feedback": _no_arg(pursuers.FeedbackPursuer),
    "open-loop": _no_arg(pursuers.OpenLoopPursuer),
    "pure-pursuit": _no_arg(pursuers.PurePursuitPursuer),
    "visual-conventional": _visual("conventional"),
    "visual-omni": _visual("omnidirectional"),
    "model": _model_pursuer,
}

EVADERS: dict[str, Callable[[str | None], Any]] = {
    "optimal": _no_arg(evaders.OptimalEvader),
    "random": _no_arg(evaders.RandomEvader),
    "straight": _straight,
    "dispersal-juke": _no_arg(evaders.DispersalJukeEvader),
    "universal-juke": _no_arg(evaders.UniversalJukeEvader),
    "barrier-hugger": _no_arg(evaders.BarrierHuggerEvader),
    "unpredictable": _no_arg(evaders.UnpredictableEvader),
    "body-turner": _no_arg(sensing_evaders.BodyTurnEvader),
    "fov-edge": _no_arg(sensing_evaders.FovEdgeEvader),
    "long-range": _no_arg(sensing_evaders.LongRangeEvader),
    "switch-hider": _no_arg(sensing_evaders.SwitchHiderEvader),
    "model": _model_evader,
}

SCRIPTED_EVADERS = (
    "optimal",
    "unpredictable",
    "random",
    "straight",
    "dispersal-juke",
    "universal-juke",
    "barrier-hugger",
)

SENSING_ADVERSARIES = ("body-turner", "fov-edge", "long-range", "switch-hider")
"""Evaders that attack the pursuer's camera (`policies.sensing_evaders`), not in the league's default
`SCRIPTED_EVADERS`: against the state law they are merely suboptimal (or optimal) evaders."""


def _split(spec: str) -> tuple[str, str | None]:
    if not isinstance(spec, str) or not spec:
        raise ValueError(f"a policy spec must be a non-empty string, got {spec!r}")
    name, sep, arg = spec.partition(":")
    return name, (arg if sep else None)


def make_pursuer(spec: str, *, trust_model: bool = False) -> Any:
    """A pursuer from ``NAME[:ARG]``: feedback, open-loop, pure-pursuit, visual-conventional, visual-omni
    (``:paper`` for Algorithm 1 as printed, ``:robust`` for the pursuer built for the realistic sensing,
    ``:ESTIMATOR`` for another estimator), model:PATH.
    ``model:PATH`` loads the safe export (no code from the files runs); ``trust_model=True`` also
    loads SB3's own zip, which runs code from it (docs/models.md)."""
    name, arg = _split(spec)
    if name not in PURSUERS:
        raise ValueError(f"unknown pursuer {name!r}; choose from {sorted(PURSUERS)}")
    if name == "model":
        return _model_pursuer(arg, trust=trust_model)
    return PURSUERS[name](arg)


def make_evader(spec: str, *, trust_model: bool = False) -> Any:
    """An evader from ``NAME[:ARG]``: optimal, random, straight:HEADING, dispersal-juke, universal-juke,
    barrier-hugger, unpredictable, the sensing adversaries (`SENSING_ADVERSARIES`: body-turner, fov-edge,
    long-range, switch-hider; they declare ``evader_body = "controlled"``), model:PATH. ``trust_model`` as in
    `make_pursuer`."""
    name, arg = _split(spec)
    if name not in EVADERS:
        raise ValueError(f"unknown evader {name!r}; choose from {sorted(EVADERS)}")
    if name == "model":
        return _model_evader(arg, trust=trust_model)
    return EVADERS[name](arg)


def _batch_model_pursuer(arg: str | None) -> Any:
    from policies.batched_learned import BatchLearnedPursuer

    return BatchLearnedPursuer(_model_pursuer(arg))


def _batch_model_evader(arg: str | None) -> Any:
    from policies.batched_learned import BatchLearnedEvader

    return BatchLearnedEvader(_model_evader(arg))


def _batch_model_evaders(arg: str | None) -> Any:
    from policies.batched_learned import BatchLearnedEvader

    if not arg:
        raise ValueError("evader 'models' needs paths: models:PATH1,PATH2,...")
    return BatchLearnedEvader([_model_evader(p) for p in arg.split(",")])


BATCH_PURSUERS: dict[str, Callable[[str | None], Any]] = {
    "feedback": _no_arg(BatchFeedbackPursuer),
    "model": _batch_model_pursuer,
}
"""Batched pursuers for the native vector env (`pursuit_env.envs.vector.BatchPolicy`); ``model:PATH`` is a
state `LearnedPursuer` (its safe export), batched."""
BATCH_EVADERS: dict[str, Callable[[str | None], Any]] = {
    "random": _no_arg(BatchRandomEvader),
    "optimal": _no_arg(BatchOptimalEvader),
    "model": _batch_model_evader,
    "models": _batch_model_evaders,
}
"""Batched evaders for the native vector env; ``model:PATH`` is a `LearnedEvader` (its safe export) whose
body follows its velocity, batched; ``models:PATH1,PATH2,...`` a uniform mixture of them, one drawn per game."""


def make_batch_pursuer(spec: str) -> Any:
    """A batched pursuer of the native vector env from its name: feedback, model:PATH."""
    name, arg = _split(spec)
    if name not in BATCH_PURSUERS:
        raise ValueError(f"the native vector env has no batched pursuer {name!r}; choose from {sorted(BATCH_PURSUERS)}")
    return BATCH_PURSUERS[name](arg)


def make_batch_evader(spec: str) -> Any:
    """A batched evader of the native vector env from its name: random, optimal, model:PATH."""
    name, arg = _split(spec)
    if name not in BATCH_EVADERS:
        raise ValueError(f"the native vector env has no batched evader {name!r}; choose from {sorted(BATCH_EVADERS)}")
    return BATCH_EVADERS[name](arg)


def _check_spec(spec: str, table: dict[str, Callable[..., Any]], role: str) -> None:
    name, arg = _split(spec)
    if name not in table:
        raise ValueError(f"unknown {role} {name!r}; choose from {sorted(table)}")
    if name == "model":
        if not arg:
            raise ValueError(f"{role} 'model' needs a path: model:PATH")
        from policies.model_io import model_files

        files = model_files(arg)
        if not (files.weights.is_file() or files.zip.is_file()):
            raise ValueError(f"no model at {arg}: expected {files.weights} (weights) and {files.metadata} (metadata)")
    elif name == "straight":
        _straight(arg)
    elif name.startswith("visual-"):
        from policies.visual import ESTIMATORS

        if arg is not None and arg not in ESTIMATORS and arg not in ("paper", "robust"):
            raise ValueError(
                f"{name}:ARG takes 'paper', 'robust' or an estimator of {sorted(ESTIMATORS)}, got {arg!r}"
            )
    elif arg is not None:
        raise ValueError(f"{role} {name!r} takes no argument, got {arg!r}")


def check_pursuer_spec(spec: str) -> None:
    """Raise ValueError unless ``spec`` names a pursuer `make_pursuer` can build (nothing is built or loaded)."""
    _check_spec(spec, PURSUERS, "pursuer")


def check_evader_spec(spec: str) -> None:
    """Raise ValueError unless ``spec`` names an evader `make_evader` can build (nothing is built or loaded)."""
    _check_spec(spec, EVADERS, "evader")
