"""The animation: a GIF of one visual game (Sec. 6.2, unpredictable evader), world view beside camera view."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pursuit_env.experiments.reproduce.games import ExperimentResult
from pursuit_env.experiments.reproduce.images import frame_image
from pursuit_env.game import partition


def write_animation(result: ExperimentResult, path: Path, n_frames: int, seconds: float) -> int:
    """GIF of the game: the world view (with the partition in the pursuer's frame) beside the camera view.

    The world view is ``render_world``'s picture at twice the size, cropped to its central half (a 6 m
    square around the players, where the whole game of Sec. 6.2 takes place) so that the players are large.
    """
    import cv2
    import imageio.v3 as iio

    from pursuit_env.envs.world_view import MIN_HALF_EXTENT, render_world

    ep = result.episode
    cam = result.sensor.camera
    size = 360
    cam_w = int(round(size * cam.width / cam.height))
    crop = bool(np.max(ep.distance) / 2 + ep.params.b + 0.3 < MIN_HALF_EXTENT / 2)
    steps = np.unique(np.linspace(0, len(ep.time) - 1, n_frames).round().astype(int))
    font = cv2.FONT_HERSHEY_SIMPLEX
    frames = []
    for k in steps:
        last = k == len(ep.time) - 1
        region = partition.REGION_NAMES[int(ep.region[k])]
        world = render_world(
            params=ep.params,
            pursuer_pose=ep.pursuer_pose[k],
            evader_position=ep.evader_position[k],
            evader_heading=float(ep.evader_heading[k]),
            pattern=result.sensor.pattern,
            camera=cam,
            trail_pursuer=ep.pursuer_pose[: k + 1, :2],
            trail_evader=ep.evader_position[: k + 1],
            time=float(ep.time[k]),
            region=region,
            captured=bool(ep.captured and last),
            size=2 * size if crop else size,
        )
        if crop:
            world = np.ascontiguousarray(world[size // 2 : size // 2 + size, size // 2 : size // 2 + size])
            status = "CAPTURED" if ep.captured and last else region
            text = f"t = {ep.time[k]:5.2f} s  r = {ep.distance[k]:4.2f} m  {status}"
            cv2.putText(world, text, (8, size - 10), font, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
            cv2.putText(world, "shaded: R_R (rotate)  yellow: field of view", (8, 18), font, 0.4, (60, 60, 60), 1)
        img = frame_image(result, k)
        small = np.maximum(
            cv2.resize(img, (cam_w, size), interpolation=cv2.INTER_AREA),
            cv2.resize(img, (cam_w, size), interpolation=cv2.INTER_NEAREST),
        )
        small = cv2.dilate(small, np.ones((2, 2), np.uint8))[..., ::-1].copy()  # keep markers visible
        label = f"camera view ({type(cam).__name__}, {cam.width}x{cam.height})"
        cv2.putText(small, label, (8, 20), font, 0.45, (230, 230, 230), 1, cv2.LINE_AA)
        frames.append(np.hstack([world, np.full((size, 4, 3), 60, np.uint8), small]))
    durations = [int(1000 * seconds / len(frames))] * len(frames)
    durations[-1] = 1500  # hold the capture
    iio.imwrite(path, np.stack(frames), duration=durations, loop=0)
    return len(frames)
