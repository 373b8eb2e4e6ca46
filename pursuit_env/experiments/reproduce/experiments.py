"""The Sec. 6 experiments (Secs. 6.1-6.3): each game's start, players and horizon, the paper's time, and the
files it writes (Figs. 2 and 8-18, the GIF)."""

from __future__ import annotations

from dataclasses import dataclass, field

FEEDBACK_MAX_TIME = 20.0
"""Horizon (s) of the state-feedback comparison games and of the visual games."""
AUX_DISTANCES = (1.0, 2.0)
"""Distances (m) of the auxiliary views C2 and C1 from the evader, d_e and d_e + d_i (Sec. 6.2, Fig. 10)."""
VERTEX_MARKERS = (0, 3, 6)
"""Indices of the triangle's vertices in MarkerPattern: the paper tracks these 3 points (Figs. 12c, 15b)."""
ANIMATED_EXPERIMENT = "6.2-unpredictable"
GALLERY = (
    "fig02a_partition_q1.png",
    "fig02c_partition_all.png",
    "fig11a_world.png",
    "fig11b_reduced.png",
    "fig15a_snapshot_fov.png",
    "fig18c_image_tracks.png",
)
"""Figures copied to the README gallery by ``--gallery``."""


@dataclass(frozen=True)
class Experiment:
    """One simulation of Sec. 6 and the paper's figures of it."""

    key: str
    section: str
    description: str
    start: tuple[float, float]
    paper_time: str
    pursuer: str  # "open-loop", "visual-conventional" or "visual-omnidirectional"
    evader: str  # "optimal", "suboptimal" (straight line) or "unpredictable"
    max_time: float
    figures: tuple[tuple[str, str], ...] = field(default=())  # (file name, caption)


EXPERIMENTS = (
    Experiment(
        "6.1-optimal",
        "6.1 (Fig. 8)",
        "open-loop pursuer vs optimal evader",
        (1.08, 0.0),
        "3.71 s",
        "open-loop",
        "optimal",
        FEEDBACK_MAX_TIME,
        (
            ("fig08a_world.png", "Fig. 8a: open-loop pursuer vs optimal evader, realistic space"),
            ("fig08b_reduced.png", "Fig. 8b: the same game in the reduced space"),
        ),
    ),
    Experiment(
        "6.1-open-loop",
        "6.1 (Fig. 9)",
        "open-loop pursuer vs suboptimal evader",
        (1.08, 0.0),
        "not captured by 3.71 s, distance grew",
        "open-loop",
        "suboptimal",
        3.71,
        (
            ("fig09a_world.png", "Fig. 9a: open-loop pursuer vs a suboptimal (straight-line) evader, realistic space"),
            ("fig09b_reduced.png", "Fig. 9b: the same game in the reduced space"),
        ),
    ),
    Experiment(
        "6.2-optimal",
        "6.2 (Figs. 10-12)",
        "conventional camera, optimal evader",
        (1.07, 1.97),
        "3.51 s",
        "visual-conventional",
        "optimal",
        FEEDBACK_MAX_TIME,
        (
            ("fig10a_aux_image_1m.png", "Fig. 10a: auxiliary image I2, conventional camera 1 m from the evader"),
            ("fig10b_aux_image_2m.png", "Fig. 10b: auxiliary image I1, conventional camera 2 m from the evader"),
            ("fig11a_world.png", "Fig. 11a: visual pursuer (conventional camera) vs optimal evader, realistic space"),
            ("fig11b_reduced.png", "Fig. 11b: the same game in the reduced space"),
            ("fig12a_target_start.png", "Fig. 12a: target image at the start of the game"),
            ("fig12b_target_end.png", "Fig. 12b: target image at capture"),
            ("fig12c_image_tracks.png", "Fig. 12c: image tracks of the marker points"),
        ),
    ),
    Experiment(
        "6.2-unpredictable",
        "6.2 (Figs. 13-15)",
        "conventional camera, unpredictable evader",
        (1.07, 1.97),
        "3.46 s",
        "visual-conventional",
        "unpredictable",
        FEEDBACK_MAX_TIME,
        (
            ("fig13a_world.png", "Fig. 13a: visual pursuer (conventional) vs unpredictable evader, realistic space"),
            ("fig13b_reduced.png", "Fig. 13b: the same game in the reduced space"),
            ("fig14a_target_start.png", "Fig. 14a: target image at the start of the game"),
            ("fig14b_target_end.png", "Fig. 14b: target image at capture"),
            ("fig15a_snapshot_fov.png", "Fig. 15a: snapshot of the game with the camera's field of view"),
            ("fig15b_image_tracks.png", "Fig. 15b: image tracks of the marker points"),
        ),
    ),
    Experiment(
        "6.3-unpredictable",
        "6.3 (Figs. 16-18)",
        "omnidirectional camera, unpredictable evader",
        (1.5, 0.75),
        "3.42 s",
        "visual-omnidirectional",
        "unpredictable",
        FEEDBACK_MAX_TIME,
        (
            ("fig16a_aux_image_1m.png", "Fig. 16a: auxiliary image I2, omnidirectional camera 1 m from the evader"),
            ("fig16b_aux_image_2m.png", "Fig. 16b: auxiliary image I1, omnidirectional camera 2 m from the evader"),
            ("fig17a_world.png", "Fig. 17a: visual pursuer (omnidirectional) vs unpredictable evader, realistic space"),
            ("fig17b_reduced.png", "Fig. 17b: the same game in the reduced space"),
            ("fig18a_target_start.png", "Fig. 18a: target image at the start of the game"),
            ("fig18b_target_end.png", "Fig. 18b: target image at capture"),
            ("fig18c_image_tracks.png", "Fig. 18c: image tracks of the marker points in the omnidirectional image"),
        ),
    ),
)

PARTITION_FIGURES = (
    ("fig02a_partition_q1.png", "Fig. 2a: partition of the first quadrant and its singular surfaces"),
    ("fig02b_partition_q1_policy.png", "Fig. 2b: the partition the feedback law uses, R_S and R_R"),
    ("fig02c_partition_all.png", "Fig. 2 in all four quadrants (the DDR drives backward to an evader behind)"),
)
ANIMATION = ("animation_6.2_unpredictable.gif", "Animation of Sec. 6.2's unpredictable-evader game")


def expected_files() -> tuple[str, ...]:
    """Every file the job writes into the output folder."""
    names = [n for n, _ in PARTITION_FIGURES]
    for exp in EXPERIMENTS:
        names += [n for n, _ in exp.figures]
    return (*names, ANIMATION[0], "results.md", "results.json")
