"""The games of Sec. 6: each experiment's players, and each experiment played twice, with the paper's pursuer
and with the state-feedback law of Theorem 1."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from policies import FeedbackPursuer, OpenLoopPursuer, OptimalEvader, StraightLineEvader, UnpredictableEvader
from pursuit_env.cameras import MarkerPattern, OmnidirectionalCamera, PinholeCamera, render_markers
from pursuit_env.envs.simulate import Episode, simulate
from pursuit_env.experiments.reproduce.experiments import FEEDBACK_MAX_TIME, Experiment
from pursuit_env.experiments.reproduce.results import Outcome
from pursuit_env.game.value import game_value
from pursuit_env.params import GameParams
from pursuit_env.sensing import REFERENCE_NOISE


@dataclass
class ExperimentResult:
    """Both games of one experiment and what the figures need."""

    experiment: Experiment
    pursuer_label: str  # e.g. "visual, conventional camera" or "state feedback (fallback)"
    visual: bool  # whether the paper's pursuer really saw only images
    main: Outcome
    feedback: Outcome
    value: float
    episode: Episode
    feedback_episode: Episode
    seed: int = 0
    pursuer: Any = None  # the paper's pursuer, after its game
    sensor: Any = None  # the sensor the images come from (visual experiments): camera, pattern, render()
    record: Any = None  # the visual pursuer's episode record, if any

    def as_dict(self) -> dict[str, Any]:
        exp = self.experiment
        return {
            "key": exp.key,
            "section": exp.section,
            "description": exp.description,
            "start": list(exp.start),
            "paper": exp.paper_time,
            "pursuer": self.pursuer_label,
            "visual": self.visual,
            "ours": self.main.as_dict(),
            "state_feedback": self.feedback.as_dict(),
            "game_value": self.value,
        }


def _visual_pursuer_class() -> tuple[type | None, str]:
    """policies.visual.VisualPursuer, or None and the reason it could not be imported."""
    try:
        from policies.visual import VisualPursuer
    except ImportError as err:
        return None, f"{type(err).__name__}: {err}"
    return VisualPursuer, ""


def make_evader(kind: str) -> Any:
    if kind == "optimal":
        return OptimalEvader()
    if kind == "suboptimal":
        return StraightLineEvader(np.pi / 2)  # runs straight ahead of the pursuer's initial heading
    if kind == "unpredictable":
        return UnpredictableEvader()
    raise ValueError(f"unknown evader kind {kind!r}")


def default_camera(kind: str) -> Any:
    if kind == "conventional":
        return PinholeCamera.default()
    if kind == "omnidirectional":
        return OmnidirectionalCamera()
    raise ValueError(f"unknown camera {kind!r}")


class _Sensor:
    """The camera and marker pattern of a visual experiment, rendering noise-free images (fallback sensor)."""

    def __init__(self, camera: Any, pattern: MarkerPattern) -> None:
        self.camera = camera
        self.pattern = pattern

    def render(
        self, pursuer_pose: np.ndarray, evader_position: np.ndarray, evader_heading: float, rng: Any = None
    ) -> np.ndarray:
        return render_markers(self.camera, self.pattern, pursuer_pose, evader_position, evader_heading)


def make_pursuer(kind: str, warn: Callable[[str], None]) -> tuple[Any, str, bool, Any]:
    """(pursuer, label, visual?, sensor) for an experiment's pursuer kind; falls back loudly."""
    if kind == "open-loop":
        return OpenLoopPursuer(), "open loop", False, None
    camera_kind = kind.removeprefix("visual-")
    cls, why = _visual_pursuer_class()
    if cls is not None:
        pursuer = cls(camera=camera_kind)
        sensor = getattr(pursuer, "sensor", None)
        if sensor is None:
            sensor = _Sensor(default_camera(camera_kind), MarkerPattern())
        return pursuer, f"visual, {camera_kind} camera", True, sensor
    warn(
        f"WARNING: policies.visual.VisualPursuer is not importable ({why}); the {camera_kind}-camera "
        "experiment falls back to the state-feedback law, and its images are rendered from the played game"
    )
    sensor = _Sensor(default_camera(camera_kind), MarkerPattern())
    return FeedbackPursuer(), f"state feedback, FALLBACK for the {camera_kind} camera", False, sensor


def run_experiment(
    exp: Experiment, params: GameParams, seed: int, warn: Callable[[str], None] = print
) -> ExperimentResult:
    """Play the experiment with the paper's pursuer and with the state-feedback law (same evader, same seed)."""
    pursuer, label, visual, sensor = make_pursuer(exp.pursuer, warn)
    # The world renders the visual pursuer's frames with the reference 0.5 px noise; ``sensor`` (the same
    # camera, pattern and noise) re-renders them for the figures from the same noise stream.
    ep = simulate(
        pursuer,
        make_evader(exp.evader),
        exp.start,
        params=params,
        seed=seed,
        max_time=exp.max_time,
        noise=REFERENCE_NOISE if visual else None,
    )
    fb = simulate(
        FeedbackPursuer(), make_evader(exp.evader), exp.start, params=params, seed=seed, max_time=FEEDBACK_MAX_TIME
    )
    return ExperimentResult(
        experiment=exp,
        pursuer_label=label,
        visual=visual,
        main=Outcome.of(ep),
        feedback=Outcome.of(fb),
        value=float(game_value(*exp.start, params)),
        episode=ep,
        feedback_episode=fb,
        seed=seed,
        pursuer=pursuer,
        sensor=sensor,
        record=ep.extras.get("pursuer"),
    )
