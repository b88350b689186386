"""The Q-network's features extractor: a small CNN over the map window plus the scalars."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import Tensor, nn


class MapExtractor(BaseFeaturesExtractor):
    """``map`` ``[B, C, W, W]`` → 3×3 convolutions (the first keeps the size, each later one
    halves it with stride 2), ReLU, flattened and joined with ``scalars`` ``[B, S]`` → a linear
    layer with ReLU → ``[B, features_dim]``.

    Args:
        observation_space: the environment's dict space (``map``, ``scalars``).
        features_dim: output width.
        channels: output channels of each convolution (a 15-cell window with ``[16, 32]``
            gives 32 × 8 × 8 features before the linear layer).
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        features_dim: int = 128,
        channels: Sequence[int] = (16, 32),
    ) -> None:
        super().__init__(observation_space, features_dim)
        map_shape = observation_space["map"].shape
        scalars_shape = observation_space["scalars"].shape
        assert map_shape is not None and scalars_shape is not None  # Box spaces
        c = map_shape[0]
        layers: list[nn.Module] = []
        for k, out in enumerate(channels):
            layers += [nn.Conv2d(c, out, 3, stride=1 if k == 0 else 2, padding=1), nn.ReLU()]
            c = out
        self.cnn = nn.Sequential(*layers, nn.Flatten())
        with torch.no_grad():
            n_flat = self.cnn(torch.zeros(1, *map_shape)).shape[1]
        n_scalars = scalars_shape[0]
        self.head = nn.Sequential(nn.Linear(n_flat + n_scalars, features_dim), nn.ReLU())

    def forward(self, observations: dict[str, Tensor]) -> Tensor:
        """Features ``[B, features_dim]``."""
        x = self.cnn(observations["map"])
        return self.head(torch.cat([x, observations["scalars"]], dim=1))
