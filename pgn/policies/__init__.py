"""Policies: pure per-sample log-densities with torch.func derivatives."""

from pgn.policies.gaussian import LinearGaussianPolicy
from pgn.policies.gibbs import GibbsPolicy
from pgn.policies.perturbation import PerturbationPolicy
from pgn.policies.policy import Policy
from pgn.policies.torch_policy import TorchPolicy

__all__ = ["GibbsPolicy", "LinearGaussianPolicy", "PerturbationPolicy", "Policy", "TorchPolicy"]
