"""A multilayer perceptron in float64 whose initial weights come from a seed, not the global RNG:
the network of env=gymnasium's policy (pgn.TorchPolicy) and of its critic."""

from __future__ import annotations

import math

import torch

from pgn.core.seeds import generator

ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}
INITS = ("uniform", "orthogonal")


def mlp(
    sizes: list[int], activation: str, init_seed: int, init: str = "uniform", head_gain: float = 1.0
) -> torch.nn.Sequential:
    """Linear layers through `sizes` (input, hidden..., output), `activation` between them, in
    float64, drawn from a generator seeded with init_seed (no global RNG). init "uniform":
    weights and biases ~ U[-1/sqrt(fan_in), 1/sqrt(fan_in)], torch.nn.Linear's default;
    "orthogonal": orthogonal weights of gain sqrt(2) in the hidden layers and `head_gain` in the
    last (Stable-Baselines3's: 0.01 for a policy's head, 1 for a value's), biases 0."""
    if init not in INITS:
        raise ValueError(f"mlp: init must be one of {INITS}, got {init!r}")
    g, layers = generator(init_seed), []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        if layers:
            layers.append(ACTIVATIONS[activation]())
        layer = torch.nn.utils.skip_init(torch.nn.Linear, fan_in, fan_out, dtype=torch.float64)
        with torch.no_grad():
            if init == "uniform":
                for parameter in (layer.weight, layer.bias):
                    uniform = torch.rand(parameter.shape, generator=g, dtype=torch.float64)
                    parameter.copy_((2 * uniform - 1) / math.sqrt(fan_in))
            else:
                gain = head_gain if len(layers) == 2 * (len(sizes) - 2) else math.sqrt(2)
                torch.nn.init.orthogonal_(layer.weight, gain=gain, generator=g)
                layer.bias.zero_()
        layers.append(layer)
    return torch.nn.Sequential(*layers)
