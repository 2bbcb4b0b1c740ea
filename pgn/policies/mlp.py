"""A multilayer perceptron in float64 whose initial weights come from a seed, not the global RNG:
the network of env=gymnasium's policy (pgn.TorchPolicy) and of its critic."""

from __future__ import annotations

import math

import torch

from pgn.core.seeds import generator

ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}


def mlp(sizes: list[int], activation: str, init_seed: int) -> torch.nn.Sequential:
    """Linear layers through `sizes` (input, hidden..., output), `activation` between them, in
    float64; weights and biases ~ U[-1/sqrt(fan_in), 1/sqrt(fan_in)] as torch.nn.Linear's
    default, but drawn from a generator seeded with init_seed (no global RNG)."""
    g, layers = generator(init_seed), []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        if layers:
            layers.append(ACTIVATIONS[activation]())
        layer = torch.nn.Linear(fan_in, fan_out, dtype=torch.float64)
        with torch.no_grad():
            for parameter in (layer.weight, layer.bias):
                uniform = torch.rand(parameter.shape, generator=g, dtype=torch.float64)
                parameter.copy_((2 * uniform - 1) / math.sqrt(fan_in))
        layers.append(layer)
    return torch.nn.Sequential(*layers)
