"""The reference's networks: stacks of `nn.Linear` with torch's default init, and gymlab's params layout."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


class MLP(nn.Module):
    """The tutorial's `DQN` module for any widths `sizes` (input first): Linear, ReLU, ..., Linear."""

    def __init__(self, sizes: tuple[int, ...]):
        super().__init__()
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers[:-1]:
            x = F.relu(layer(x))
        return self.layers[-1](x)


def to_gymlab(net: MLP) -> dict[str, dict[str, np.ndarray]]:
    """`net`'s parameters as gymlab's `{"layer_i": {"w": [in, out], "b": [out]}}` (w is torch's weight.T)."""
    return {f"layer_{i}": {"w": layer.weight.detach().numpy().T.copy(), "b": layer.bias.detach().numpy().copy()}
            for i, layer in enumerate(net.layers)}


def load_gymlab(net: MLP, params: dict) -> MLP:
    """`net` with its parameters set from gymlab's layout (the inverse of `to_gymlab`)."""
    with torch.no_grad():
        for i, layer in enumerate(net.layers):
            layer.weight.copy_(torch.as_tensor(np.asarray(params[f"layer_{i}"]["w"]).T.copy()))
            layer.bias.copy_(torch.as_tensor(np.array(params[f"layer_{i}"]["b"])))
    return net


def all_finite(*nets: nn.Module) -> bool:
    """True when every parameter of `nets` is finite."""
    return all(bool(torch.isfinite(p).all()) for net in nets for p in net.parameters())
