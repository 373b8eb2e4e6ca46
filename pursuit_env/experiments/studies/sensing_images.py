"""Images of each sensing preset: the world view and both cameras' frames of the same moment (README).

The same game in each preset (same seed, same start, the same actions: the pursuer turning in place, the
evader running sideways with its body controlled and turned partly away), captured after a few steps, so that
the realistic preset shows its occlusion, scene, distortion and motion blur. Per preset, the world view
(``render_mode="rgb_array"``) beside the conventional and the omnidirectional frame as the pursuer receives
them (its observation, latency included): one row per preset, in one PNG.

Usage: ``pursuit-env study sensing-images [--out docs/img] [--seed 3]``
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from pursuit_env.envs import parallel_env
from pursuit_env.experiments.arguments import command_parser
from pursuit_env.sensing import SENSING_PRESETS

START = (0.9, 2.4)
STEPS = 12
PURSUER_ACTION = np.array([-1.0, 1.0], np.float32)  # turning left in place (motion blur)
EVADER_ACTION = np.array([1.0, 0.0, -0.6], np.float32)  # sideways, its body turning away
PANEL_HEIGHT = 360


def frames(sensing: str, camera: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(world view RGB, the pursuer's image observation as RGB) after `STEPS` steps of the fixed actions."""
    env = parallel_env(
        pursuer_obs="image",
        camera=camera,
        sensing=sensing,
        evader_body="controlled",
        start=START,
        render_mode="rgb_array",
    )
    obs, _ = env.reset(seed=seed)
    for _ in range(STEPS):
        obs, *_ = env.step({"pursuer_0": PURSUER_ACTION, "evader_0": EVADER_ACTION})
    world = env.render()
    env.close()
    return world, cv2.cvtColor(obs["pursuer_0"], cv2.COLOR_BGR2RGB)


def _panel(image: np.ndarray, title: str) -> np.ndarray:
    h, w = image.shape[:2]
    out = cv2.resize(image, (round(w * PANEL_HEIGHT / h), PANEL_HEIGHT), interpolation=cv2.INTER_AREA)
    bar = np.full((28, out.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, title, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([bar, out])


def preset_sheet(sensing: str, seed: int) -> np.ndarray:
    """One row: world view | conventional camera | omnidirectional camera (RGB)."""
    world, conventional = frames(sensing, "conventional", seed)
    _, omni = frames(sensing, "omnidirectional", seed)
    gap = np.full((PANEL_HEIGHT + 28, 6, 3), 255, np.uint8)
    return np.hstack(
        [
            _panel(world, f"{sensing}: world view"),
            gap,
            _panel(conventional, f"{sensing}: conventional camera"),
            gap,
            _panel(omni, f"{sensing}: omnidirectional camera"),
        ]
    )


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env study sensing-images", __doc__)
    ap.add_argument("--out", type=Path, default=Path("docs/img"), help="folder for the PNGs")
    ap.add_argument("--seed", type=int, default=3, help="seed of the game")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = [preset_sheet(sensing, args.seed) for sensing in SENSING_PRESETS]
    width = max(r.shape[1] for r in rows)
    sheet = np.vstack([np.pad(r, ((0, 8), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows])
    path = args.out / "sensing_presets.png"
    cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
