"""The world's camera: the frames a pursuer's camera captures of the evader, under the world's `Sensing`.

``Perception`` renders one frame (markers on black with `render_markers`, or the realistic scene), hides the
markers the evader's body occludes, applies the image noise, and gives the exact pixel projections of the visible
markers (the paper's point features). The same object renders Algorithm 1's initialization views.
"""

from __future__ import annotations

import math

import numpy as np

from pursuit_env.cameras import Camera, MarkerPattern, PinholeCamera, render_markers
from pursuit_env.sensing.config import Sensing
from pursuit_env.sensing.observation import InitializationViews

AUX_EVADER_POSITION = np.zeros(2)
"""Where the evader stands for the initialization views (the world origin) ..."""
AUX_EVADER_HEADING = math.pi / 2
"""... and its body heading there (facing +y): Algorithm 1's C1, C2 lie on its +y axis."""


def scene_effects(sensing: Sensing) -> tuple[str, ...]:
    """The scene renderer's effect groups (`pursuit_env.cameras.scene.EFFECTS`) a sensing switches on: the
    scene's background, distractors and illumination, and the motion blur (which needs no scene)."""
    effects = ("background", "distractors", "illumination") if sensing.scene else ()
    return effects + (("motion_blur",) if sensing.motion_blur else ())


def world_camera(camera: Camera, sensing: Sensing) -> Camera:
    """The camera the world renders with: ``camera`` with the sensing's radial distortion (conventional only)."""
    k1, k2 = sensing.distortion
    if (k1, k2) == (0.0, 0.0) or not isinstance(camera, PinholeCamera):
        return camera
    from dataclasses import replace

    return replace(camera, k1=k1, k2=k2)


class Perception:
    """One episode's camera pipeline: ``render`` a frame, ``features`` of the visible markers, and
    ``initialization_views`` for Algorithm 1. ``noise`` (the frames' `ImageNoise`) draws from the rng passed
    to ``render``; the scene (when ``sensing.scene``) draws its layout from ``scene_rng`` once. ``reuse``: the
    previous episode's `Perception`, whose scene renderer (its precomputed geometry) is reset, not rebuilt.
    """

    def __init__(
        self,
        camera: Camera,
        pattern: MarkerPattern,
        sensing: Sensing,
        scene_rng: np.random.Generator | None = None,
        *,
        reuse: Perception | None = None,
    ) -> None:
        self.camera = camera
        self.pattern = pattern
        self.sensing = sensing
        self.noise = sensing.noise
        self.scene = None
        effects = scene_effects(sensing)
        if effects:
            from pursuit_env.cameras.scene import SceneConfig, SceneRenderer

            if scene_rng is None:
                raise ValueError("a realistic scene needs an rng for its layout")
            config = SceneConfig.realistic(effects)
            old = reuse.scene if reuse is not None else None
            if old is not None and old.camera == camera and old.pattern == pattern and old.config == config:
                old.reset(scene_rng)  # a new episode's layout, the same draws as a new renderer's
                self.scene = old
            else:
                self.scene = SceneRenderer(camera, pattern, config, scene_rng)

    def visible(
        self, pursuer_pose: np.ndarray, evader_position: np.ndarray, evader_heading: float
    ) -> np.ndarray | None:
        """Markers not hidden by the evader's own body (None: no occlusion modelled, all may be drawn)."""
        if not self.sensing.occlusion:
            return None
        return self.pattern.visible_markers(self.camera, pursuer_pose, evader_position, evader_heading)

    def render(
        self,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        rng: np.random.Generator | None,
        omega: float = 0.0,
    ) -> np.ndarray:
        """One frame (uint8 (H, W, 3) BGR) from ``pursuer_pose``; ``omega`` (rad/s) is the pursuer's rotation
        rate during the exposure (motion blur, when enabled)."""
        visible = self.visible(pursuer_pose, evader_position, evader_heading)
        if self.scene is not None:
            return self.scene.render(
                pursuer_pose,
                evader_position,
                evader_heading,
                omega=omega,
                visible=visible,
                noise=self.noise,
                rng=rng,
            )
        if visible is None:  # the original renderer's call, for the same pixels
            return render_markers(
                self.camera, self.pattern, pursuer_pose, evader_position, evader_heading, noise=self.noise, rng=rng
            )
        return render_markers(
            self.camera,
            self.pattern,
            pursuer_pose,
            evader_position,
            evader_heading,
            noise=self.noise,
            rng=rng,
            visible=visible,
        )

    def features(
        self,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """Pixel projections (N, 2) of the markers, NaN for those out of view or hidden: exact, plus the image
        noise's ``pixel_std`` when there is one (N x 2 normal draws from ``rng``, after the frame's own draws;
        the paper's noise on its points, Sec. 6). Nothing else of the image noise applies to them."""
        Me, te = self.pattern.world_transform(
            float(evader_position[0]), float(evader_position[1]), float(evader_heading)
        )
        Mc, tc = self.camera.camera_frame_transform(pursuer_pose)
        pixels, in_view = self.camera.project(self.pattern.body_points @ (Me @ Mc) + (te @ Mc + tc))
        visible = self.visible(pursuer_pose, evader_position, evader_heading)
        if visible is not None:
            in_view = in_view & visible
        if self.noise is not None and self.noise.pixel_std > 0:
            if rng is None:
                raise ValueError("noisy point features need an rng")
            pixels = pixels + rng.normal(0.0, self.noise.pixel_std, pixels.shape)
        return np.where(in_view[:, None], pixels, np.nan)

    def initialization_views(self, rng: np.random.Generator | None) -> InitializationViews:
        """Algorithm 1's views: frames of the evader at the origin facing +y, ``sensing.aux_frames`` per pose."""

        def render(pose: np.ndarray) -> np.ndarray:
            return self.render(pose, AUX_EVADER_POSITION, AUX_EVADER_HEADING, rng)

        def features(pose: np.ndarray) -> np.ndarray:
            return self.features(pose, AUX_EVADER_POSITION, AUX_EVADER_HEADING, rng)

        return InitializationViews(
            camera=self.camera,
            pattern=self.pattern,
            frames_per_view=self.sensing.aux_frames,
            render=render,
            features=features if self.sensing.exact_features else None,
        )


__all__ = ["AUX_EVADER_HEADING", "AUX_EVADER_POSITION", "Perception", "scene_effects", "world_camera"]
