"""A small 1D CNN over the one-row strip image (`pursuit_env.cameras.strip`): the pixel pursuer's features.

The strip is a circle of pixels, so the convolutions pad circularly: they respond to a marker's pattern the same
way wherever its bearing puts it (up to their stride), which an MLP on the flat pixels has to learn pixel position
by pixel position. Input: the strip observation (3 W,) float32, BGR pixel by pixel, read as 3 channels of W
pixels; then ``channels`` conv layers (kernel 5, stride 2 from the second on, ReLU), flattened, and one linear layer to
``features_dim`` (ReLU). `policies.model_io` rebuilds it from the metadata's ``features_extractor`` section (it is
the one extractor besides SB3's Flatten on the safe loader's allow-list).
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from policies.model_io.checks import check_strip_cnn_kwargs

STRIP_CNN_KERNEL = 5
DEFAULT_STRIP_CNN = {"channels": [16, 32, 32], "features_dim": 128}
"""The pixel pursuer's default extractor (with the strip's ``width``)."""


class StripCNN(BaseFeaturesExtractor):
    """SB3 features extractor: circular 1D convolutions over the strip's W pixels (module docstring)."""

    def __init__(self, observation_space: Any, width: int, channels: list[int], features_dim: int = 128) -> None:
        import torch as th
        from torch import nn

        check_strip_cnn_kwargs(width, list(channels), features_dim)
        if tuple(observation_space.shape) != (3 * width,):
            raise ValueError(
                f"StripCNN: the observation must be a strip of ({3 * width},), got {observation_space.shape}"
            )
        super().__init__(observation_space, features_dim)
        self.width, self.channels = int(width), [int(c) for c in channels]
        layers: list[nn.Module] = []
        c_in = 3
        for i, c in enumerate(self.channels):
            stride = 1 if i == 0 else 2
            layers += [
                nn.Conv1d(
                    c_in, c, STRIP_CNN_KERNEL, stride=stride, padding=STRIP_CNN_KERNEL // 2, padding_mode="circular"
                ),
                nn.ReLU(),
            ]
            c_in = c
        self.cnn = nn.Sequential(*layers, nn.Flatten())
        with th.no_grad():
            n_flat = int(self.cnn(th.zeros(1, 3, self.width)).shape[1])
        self.linear = nn.Sequential(nn.Linear(n_flat, features_dim), nn.ReLU())

    def forward(self, observations: Any) -> Any:
        x = observations.reshape(-1, self.width, 3).transpose(1, 2)  # (B, 3 channels, W pixels)
        return self.linear(self.cnn(x))


__all__ = ["DEFAULT_STRIP_CNN", "STRIP_CNN_KERNEL", "StripCNN"]
