"""Simulators: vectorised environments that produce samples and know nothing about optimisers."""

from pgn.envs.gymnasium_env import GymnasiumVector
from pgn.envs.tabular import TabularMDP, gibbs_observer, random_mdp

__all__ = ["GymnasiumVector", "TabularMDP", "gibbs_observer", "random_mdp"]
