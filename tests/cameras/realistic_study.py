"""The measurements of docs/realistic.md: renderer speed and what each realistic effect does to detection.

Run from the repository root, on one thread:

    OMP_NUM_THREADS=1 python -m tests.cameras.realistic_study speed
    OMP_NUM_THREADS=1 python -m tests.cameras.realistic_study detection
    python -m tests.cameras.realistic_study examples docs/img

It lives with the tests because it needs the detector (`pursuit_env.vision`), which the cameras layer may
not import (tests/test_architecture.py); the tests in test_scene.py check the same properties on fewer frames.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import Camera, PinholeCamera, observe
from pursuit_env.cameras.render import render_markers
from pursuit_env.cameras.scene import EFFECTS, SceneConfig, SceneRenderer, realistic_camera, save_examples
from pursuit_env.vision.detection import MarkerTracker, detect_markers

CAMERAS = ("conventional", "omnidirectional")
WRONG_PX = 2.0
"""A detection farther than this from where the same marker is detected on the plain image is 'wrong'."""


def random_frames(
    camera: Camera, n: int, rng: np.random.Generator
) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """(pursuer pose, evader position, evader heading, omega) with the evader 1.2-4 m away in the field of view
    (conventional: within 1 rad of the heading) and omega uniform in [-1, 1] rad/s (the top rate Vp/b)."""
    half = 1.0 if isinstance(camera, PinholeCamera) else math.pi
    out = []
    for _ in range(n):
        pose = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi)])
        direction = pose[2] - rng.uniform(-half, half)
        evader = pose[:2] + rng.uniform(1.2, 4.0) * np.array([math.cos(direction), math.sin(direction)])
        out.append((pose, evader, float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(-1.0, 1.0))))
    return out


def configs() -> list[tuple[str, SceneConfig]]:
    """The plain renderer, each effect alone and all of them (the "realistic" preset)."""
    return (
        [("none", SceneConfig())]
        + [(e, SceneConfig.realistic((e,))) for e in EFFECTS]
        + [("realistic", SceneConfig.realistic())]
    )


# --- speed ---------------------------------------------------------------------------------------------------


def speed(frames: int = 100, blocks: int = 30, seed: int = 0) -> list[tuple[str, str, float]]:
    """(camera, renderer, frames/s): the best of `blocks` interleaved blocks of `frames` frames each."""
    cv2.setNumThreads(1)
    pattern = MarkerPattern()
    rows = []
    for name in CAMERAS:
        cam = realistic_camera(name)
        poses = random_frames(cam, frames, np.random.default_rng(seed))
        fns: dict[str, Callable] = {
            "render_markers": lambda p, cam=cam: render_markers(cam, pattern, p[0], p[1], p[2]),
        }
        for label, cfg in configs():
            r = SceneRenderer(cam, pattern, cfg, np.random.default_rng(seed))
            fns[label] = lambda p, r=r: r.render(p[0], p[1], p[2], omega=p[3])
        best = dict.fromkeys(fns, math.inf)
        for _ in range(blocks):
            for k, f in fns.items():
                t0 = time.perf_counter()
                for p in poses:
                    f(p)
                best[k] = min(best[k], (time.perf_counter() - t0) / frames)
        rows += [(name, k, 1.0 / v) for k, v in best.items()]
        r = SceneRenderer(cam, pattern, SceneConfig.realistic(), np.random.default_rng(seed))
        resets, levels = math.inf, math.inf
        for k in range(10):
            t0 = time.perf_counter()
            r.reset(np.random.default_rng(k))
            t1 = time.perf_counter()
            for level in range(len(r.config.exposure_factors)):
                r.background(level)
            t2 = time.perf_counter()
            resets, levels = min(resets, t1 - t0), min(levels, (t2 - t1) / len(r.config.exposure_factors))
        rows += [
            (name, "reset (per s)", 1.0 / resets),
            (name, "first frame at an exposure level (per s)", 1.0 / levels),
        ]
    return rows


# --- detection ------------------------------------------------------------------------------------------------


@dataclass
class Tally:
    """What an effect does to the detected centroids, against the same frames rendered plain."""

    shifts: list[np.ndarray]
    found_plain: int = 0  # markers detected on the plain images
    lost: int = 0  # ... and not on the effect's
    wrong: int = 0  # ... detected on both, but more than WRONG_PX apart (a distractor taken for the marker)
    absent: int = 0  # markers not detected on the plain images (out of view)
    phantom: int = 0  # ... but detected on the effect's: a distractor taken for a marker not in view

    def add(self, plain: np.ndarray, found: np.ndarray) -> None:
        p_ok, f_ok = np.isfinite(plain[:, 0]), np.isfinite(found[:, 0])
        both = p_ok & f_ok
        d = np.linalg.norm(found[both] - plain[both], axis=1)
        self.shifts.append(d[d <= WRONG_PX])
        self.found_plain += int(p_ok.sum())
        self.lost += int((p_ok & ~f_ok).sum())
        self.wrong += int((d > WRONG_PX).sum())
        self.absent += int((~p_ok).sum())
        self.phantom += int((~p_ok & f_ok).sum())

    def row(self) -> dict[str, float]:
        s = np.concatenate(self.shifts) if self.shifts else np.zeros(0)
        return {
            "median_px": float(np.median(s)) if s.size else math.nan,
            "p95_px": float(np.percentile(s, 95)) if s.size else math.nan,
            "lost": self.lost / max(self.found_plain, 1),
            "wrong": self.wrong / max(self.found_plain, 1),
            "phantom": self.phantom / max(self.absent, 1),
            "n": self.found_plain,
            "n_lost": self.lost,
            "n_wrong": self.wrong,
            "n_phantom": self.phantom,
            "n_absent": self.absent,
        }


def detection(episodes: int = 30, frames: int = 20, seed: int = 0) -> list[tuple[str, str, dict[str, float]]]:
    """Per camera and effect: the shift of `detect_markers`' centroids (full-image search) against the plain
    image of the same frame (median / p95 px over markers within WRONG_PX), and the lost / wrong / phantom
    rates; one renderer (episode) per `frames` random frames."""
    pattern = MarkerPattern()
    rows = []
    for name in CAMERAS:
        cam = realistic_camera(name)
        for label, cfg in configs()[1:]:
            tally = Tally([])
            for ep in range(episodes):
                renderer = SceneRenderer(cam, pattern, cfg, np.random.default_rng([seed, ep]))
                for pose, evader, psi, omega in random_frames(cam, frames, np.random.default_rng([seed, ep, 1])):
                    plain = detect_markers(render_markers(cam, pattern, pose, evader, psi))
                    tally.add(plain, detect_markers(renderer.render(pose, evader, psi, omega=omega)))
            rows.append((name, label, tally.row()))
    return rows


def chase(camera: Camera, rng: np.random.Generator, n: int, dt: float = 0.05):
    """A pursuer turning toward an evader that wanders (omega = clip(2 bearing, -1, 1)), n frames."""
    pose = np.array([0.0, 0.0, math.pi / 2])
    evader = np.array([rng.uniform(-1.5, 1.5), rng.uniform(2.0, 3.5)])
    heading = rng.uniform(-math.pi, math.pi)
    velocity = np.zeros(2)
    for _ in range(n):
        d = evader - pose[:2]
        bearing = math.atan2(
            d[0] * math.sin(pose[2]) - d[1] * math.cos(pose[2]), d @ [math.cos(pose[2]), math.sin(pose[2])]
        )
        omega = float(np.clip(-2.0 * bearing, -1.0, 1.0))  # bearing > 0 (right): turn right (omega < 0)
        yield pose.copy(), evader.copy(), heading, omega
        speed = 0.6 if np.hypot(*d) > 1.5 else 0.0
        pose += dt * np.array([speed * math.cos(pose[2]), speed * math.sin(pose[2]), omega])
        velocity = 0.9 * velocity + 0.1 * rng.normal(0.0, 0.8, 2)
        evader += dt * velocity
        heading += dt * rng.normal(0.0, 1.0)


def tracking(sequences: int = 10, frames: int = 100, seed: int = 0) -> list[tuple[str, str, dict[str, float]]]:
    """As `detection`, with `MarkerTracker` over chases (its window ignores far distractors once locked)."""
    pattern = MarkerPattern()
    rows = []
    for name in CAMERAS:
        cam = realistic_camera(name)
        for label, cfg in configs()[1:]:
            tally = Tally([])
            for k in range(sequences):
                renderer = SceneRenderer(cam, pattern, cfg, np.random.default_rng([seed, k]))
                plain_tracker, tracker = MarkerTracker(), MarkerTracker()
                for pose, evader, psi, omega in chase(cam, np.random.default_rng([seed, k, 1]), frames):
                    plain = plain_tracker.update(render_markers(cam, pattern, pose, evader, psi))
                    tally.add(plain, tracker.update(renderer.render(pose, evader, psi, omega=omega)))
            rows.append((name, label, tally.row()))
    return rows


def distortion_bearings(frames: int = 400, seed: int = 0) -> dict[str, float]:
    """Bearing error (deg) of detected centroids on the distorted camera's images (plain renderer), undistorted
    with the camera's own (k1, k2) ("knows") or read as if it had none ("ignores"), and, for reference, on the
    ideal camera's images ("ideal"): median, p95, max."""
    pattern = MarkerPattern()
    cam = realistic_camera("conventional")
    ideal = cam.without_distortion()
    knows, ignores, reference = [], [], []
    for pose, evader, psi, _ in random_frames(cam, frames, np.random.default_rng(seed)):
        found = detect_markers(render_markers(cam, pattern, pose, evader, psi))
        true = observe(cam, pattern.world_points(*evader, psi), pose).bearings
        ok = np.isfinite(found[:, 0])
        knows.append(np.abs(cam.pixel_to_bearing(found[ok]) - true[ok]))
        ignores.append(np.abs(ideal.pixel_to_bearing(found[ok]) - true[ok]))
        found = detect_markers(render_markers(ideal, pattern, pose, evader, psi))
        ok = np.isfinite(found[:, 0])
        reference.append(np.abs(ideal.pixel_to_bearing(found[ok]) - true[ok]))
    out = {}
    for key, errs in (("knows", knows), ("ignores", ignores), ("ideal", reference)):
        e = np.degrees(np.concatenate(errs))
        out |= {
            f"{key}_median": float(np.median(e)),
            f"{key}_p95": float(np.percentile(e, 95)),
            f"{key}_max": float(e.max()),
        }
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("speed", "detection", "examples"))
    ap.add_argument("folder", nargs="?", default="docs/img")
    args = ap.parse_args(argv)
    if args.what == "examples":
        for p in save_examples(args.folder):
            print(p)
    elif args.what == "speed":
        for cam, label, fps in speed():
            print(f"{cam:16s} {label:42s} {fps:8.0f}")
    else:
        for title, rows in (("detect_markers", detection()), ("MarkerTracker", tracking())):
            print(title)
            for cam, label, r in rows:
                print(
                    f"  {cam:16s} {label:12s} shift median {r['median_px']:.3f} px, p95 {r['p95_px']:.3f} px; "
                    f"lost {100 * r['lost']:.1f} % ({r['n_lost']}), wrong {100 * r['wrong']:.1f} % ({r['n_wrong']}) "
                    f"of {r['n']}; phantom {r['n_phantom']} of {r['n_absent']}"
                )
        print("distortion (deg)", {k: round(v, 4) for k, v in distortion_bearings().items()})


if __name__ == "__main__":
    main()
