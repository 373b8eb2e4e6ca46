"""Benchmark: render, detect and track times per 640x480 frame for both cameras (median over many frames).

Run: pursuit-env benchmark camera [--frames N]
The pursuer follows a smooth path around a wandering evader so that the tracker sees realistic motion.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from functools import partial

import cv2
import numpy as np

from pursuit_env.cameras import (
    ImageNoise,
    MarkerPattern,
    OmnidirectionalCamera,
    PinholeCamera,
    render_markers,
)
from pursuit_env.experiments.arguments import command_parser, positive_int
from pursuit_env.vision.detection import MarkerTracker, detect_markers


def _poses(n: int, dt: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pursuer poses, evader positions and headings for n frames: the evader 1.5-4 m away, in view."""
    t = np.arange(n) * dt
    r = 2.75 + 1.25 * np.sin(0.3 * t)
    phi = 0.5 * np.sin(0.7 * t + rng.uniform(0, 2 * np.pi))  # reduced-space bearing
    theta = np.pi / 2 + 0.4 * np.sin(0.5 * t)
    pursuer = np.column_stack((0.1 * t, 0.2 * t, theta))
    heading_world = theta - phi  # phi is measured to the right
    evader = pursuer[:, :2] + r[:, None] * np.column_stack((np.cos(heading_world), np.sin(heading_world)))
    psi = 0.8 * t
    return pursuer, evader, psi


def _median_us(fn, args_list) -> float:
    times = np.empty(len(args_list))
    for i, args in enumerate(args_list):
        t0 = time.perf_counter()
        fn(*args)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env benchmark camera", __doc__)
    parser.add_argument("--frames", type=positive_int, default=3000, help="frames per camera")
    args = parser.parse_args(argv)
    n = args.frames
    cv2.setNumThreads(1)  # the project's budget is one core
    rng = np.random.default_rng(0)
    pattern = MarkerPattern()
    pursuer, evader, psi = _poses(n, 0.02, rng)
    noise = ImageNoise(pixel_std=0.3, blur_sigma=0.8, drop_probability=0.02)
    cameras = {
        "pinhole (65 deg)": PinholeCamera.default(),
        "pinhole narrow (40 deg)": PinholeCamera.narrow(),
        "omnidirectional": OmnidirectionalCamera(),
    }
    print(f"{n} frames, 640x480, median per frame (us)")
    for name, cam in cameras.items():
        frames = [(cam, pattern, pursuer[i], evader[i], psi[i]) for i in range(n)]
        t_render = _median_us(render_markers, frames)
        buf = np.empty((cam.height, cam.width, 3), np.uint8)
        t_render_out = _median_us(partial(render_markers, out=buf), frames)
        nrng = np.random.default_rng(1)
        t_render_noise = _median_us(partial(render_markers, noise=noise, rng=nrng), frames)
        images = [render_markers(*f) for f in frames]
        t_full = _median_us(detect_markers, [(im,) for im in images])
        tracker = MarkerTracker()
        t_track = _median_us(tracker.update, [(im,) for im in images])
        noisy = [render_markers(*f, noise=noise, rng=nrng) for f in frames]
        tracker_noisy = MarkerTracker()
        t_track_noisy = _median_us(tracker_noisy.update, [(im,) for im in noisy])
        print(
            f"{name:24s} render {t_render:6.1f}  render(out=) {t_render_out:6.1f}"
            f"  render+noise {t_render_noise:6.1f}  | full detect {t_full:6.1f}"
            f"  track {t_track:6.1f} (full searches {tracker.n_full_searches}/{n})"
            f"  track noisy {t_track_noisy:6.1f} (full searches {tracker_noisy.n_full_searches}/{n})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
