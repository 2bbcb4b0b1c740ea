"""Exact oracles: `pgn.exact.tabular(mdp, features, w)` and friends (no sampling)."""

from pgn.estimators.exact_tabular import average_reward, cycle, tabular

__all__ = ["average_reward", "cycle", "tabular"]
