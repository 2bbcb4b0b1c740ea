"""Simulators: vectorised environments that produce samples and know nothing about optimisers."""

from pgn.envs.tabular import TabularMDP, gibbs_observer, random_mdp

__all__ = ["TabularMDP", "gibbs_observer", "random_mdp"]
