"""The sensing studies: the README's preset images and the realistic-option ablation's worlds."""

from __future__ import annotations

from dataclasses import fields

import cv2
import numpy as np

from pursuit_env.experiments.studies import sensing_ablation, sensing_images
from pursuit_env.sensing import REALISTIC


def test_sensing_images_writes_one_row_per_preset_and_is_reproducible(tmp_path) -> None:
    assert sensing_images.main(["--out", str(tmp_path)]) == 0
    sheet = cv2.imread(str(tmp_path / "sensing_presets.png"))
    row = sensing_images.PANEL_HEIGHT + 28
    assert sheet.shape[0] == 3 * (row + 8)
    realistic = sheet[2 * (row + 8) + 28 : 3 * (row + 8) - 8]
    ideal = sheet[28:row]
    # the realistic camera panels have a scene; the ideal ones are mostly black
    width = ideal.shape[1] // 3
    assert np.mean(ideal[:, width + 10 :] < 10) > 0.9
    assert np.mean(realistic[:, width + 10 : 2 * width] < 10) < 0.2
    again = sensing_images.preset_sheet("realistic", 3)
    np.testing.assert_array_equal(again, sensing_images.preset_sheet("realistic", 3))


def test_each_ablation_world_adds_exactly_one_realistic_option() -> None:
    worlds = sensing_ablation.worlds()
    base = worlds[0]
    assert worlds[-1] is REALISTIC and len(worlds) == len(sensing_ablation.OPTIONS) + 2
    for world, option in zip(worlds[1:-1], sensing_ablation.OPTIONS, strict=True):
        changed = [
            f.name for f in fields(world) if f.name != "name" and getattr(world, f.name) != getattr(base, f.name)
        ]
        assert changed == [option] and getattr(world, option) == getattr(REALISTIC, option)


def test_ablation_starts_are_in_the_conventional_cameras_view() -> None:
    from policies.registry import make_pursuer

    half = make_pursuer("visual-conventional").camera.half_fov
    for x, y in sensing_ablation.starts(20, 0):
        assert abs(np.arctan2(x, y)) <= 0.9 * half + 1e-12 and 1.5 <= np.hypot(x, y) <= 4.0
