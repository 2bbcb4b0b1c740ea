"""The mean of independent samples and its standard error: the one place pgn computes them.

For n samples x_1..x_n, mean = sum x_i / n and stderr = s / sqrt(n), with s the sample standard
deviation (denominator n - 1, ddof 1). A single sample has no spread to estimate: its stderr is
`single` (nan unless the caller, a plot's band for instance, asks for another value).
plus_minus formats the pair for a table.
"""

from __future__ import annotations

import math

import numpy as np
import torch


def mean_and_stderr(values, axis: int = 0, single: float = math.nan):
    """(mean, stderr) of `values` along `axis`, shapes (...) with `axis` removed: a torch tensor
    gives tensors, anything else (numpy, a list) float64 numpy arrays, or floats for 1-D input."""
    if isinstance(values, torch.Tensor):
        n, mean = values.shape[axis], values.mean(axis)
        if n < 2:
            return mean, torch.full_like(mean, single)
        return mean, values.std(axis, correction=1) / n**0.5
    x = np.asarray(values, dtype=np.float64)
    n, mean = x.shape[axis], x.mean(axis)
    spread = x.std(axis, ddof=1) / n**0.5 if n > 1 else np.full_like(mean, single)
    if x.ndim == 1:
        return float(mean), float(spread)
    return mean, spread


def plus_minus(mean: float, stderr: float, spec: str = ".1f") -> str:
    """A table's "mean ± s.e." (the mean formatted by spec, the s.e. to one decimal), or the
    mean alone where the s.e. is nan (a single sample)."""
    return f"{mean:{spec}}" if math.isnan(stderr) else f"{mean:{spec}} ± {stderr:.1f}"
