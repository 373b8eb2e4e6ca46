"""What the visual pursuer saw (Secs. 6.2-6.3): its record, or the same quantities recomputed from the played
game: the auxiliary views (Figs. 10, 16), the camera frames and the marker tracks."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from pursuit_env.cameras import render_markers
from pursuit_env.experiments.reproduce.experiments import AUX_DISTANCES
from pursuit_env.experiments.reproduce.games import ExperimentResult
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker


def _record_field(record: Any, name: str) -> np.ndarray | None:
    """A per-step array of the visual pursuer's episode record (a mapping), else None."""
    if not isinstance(record, dict) or record.get(name) is None:
        return None
    return np.asarray(record[name], dtype=float)


def estimated_states(result: ExperimentResult) -> dict[str, np.ndarray]:
    """The visual pursuer's estimates per step: ``raw`` (trifocal tensor) and ``state`` (what its law used)."""
    out = {}
    for name in ("raw", "state"):
        est = _record_field(result.record, name)
        if est is not None and est.ndim == 2 and est.shape[1] == 2:
            out[name] = est
    return out


def auxiliary_images(result: ExperimentResult) -> tuple[np.ndarray, np.ndarray]:
    """(I2 at d_e, I1 at d_e + d_i): the auxiliary views of Algorithm 1, noise-free.

    The camera stands straight in front of the evader, facing it (``policies.visual.aux_camera_pose``).
    """
    d_e = float(getattr(result.pursuer, "d_e", AUX_DISTANCES[0]))
    d_i = float(getattr(result.pursuer, "d_i", AUX_DISTANCES[1] - AUX_DISTANCES[0]))
    cam, pattern = result.sensor.camera, result.sensor.pattern
    images = []
    for d in (d_e, d_e + d_i):
        pose = np.array([0.0, d + cam.mount_offset, -np.pi / 2])  # evader at the origin facing +y
        images.append(render_markers(cam, pattern, pose, np.zeros(2), np.pi / 2))
    return images[0], images[1]


def frame_image(result: ExperimentResult, k: int) -> np.ndarray:
    """The pursuer's camera image at step k of the played game, noise-free."""
    ep = result.episode
    cam, pattern = result.sensor.camera, result.sensor.pattern
    return render_markers(cam, pattern, ep.pursuer_pose[k], ep.evader_position[k], float(ep.evader_heading[k]))


def observed_images(result: ExperimentResult) -> Iterator[np.ndarray]:
    """The images of every state of the game (T + 1) as the sensor rendered them, its noise included.

    ``simulate`` renders step k's image from the third of ``default_rng(seed).spawn(3)``, in step order;
    replaying that stream gives the frames the visual pursuer saw (and one more, at capture).
    """
    ep = result.episode
    s_rng = np.random.default_rng(result.seed).spawn(3)[2]
    for k in range(len(ep.time)):
        yield result.sensor.render(ep.pursuer_pose[k], ep.evader_position[k], float(ep.evader_heading[k]), s_rng)


def marker_tracks(result: ExperimentResult) -> np.ndarray:
    """Marker centroids (T+1, K, 2) per step, NaN where not found, tracked in the observed images as the
    pursuer's own detector (``MarkerTracker``) does."""
    tracker = MarkerTracker(MarkerDetector.from_pattern(result.sensor.pattern))
    return np.stack([tracker.update(img) for img in observed_images(result)])
