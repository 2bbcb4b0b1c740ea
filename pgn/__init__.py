"""pgn: parametric policy search in MDPs (Furmston & Barber, NIPS 2012).

Data path: simulator -> estimator -> direction -> step -> trainer. See README.md.
"""

from importlib import metadata

from pgn import exact
from pgn.directions import (
    approximate_newton,
    approximate_newton_cg,
    diagonal_newton,
    em,
    natural,
    natural_cg,
    newton,
    steepest,
)
from pgn.envs import GymnasiumVector, TabularMDP, gibbs_observer, random_mdp
from pgn.estimators import EpisodeSampling, ForwardSampling, RecurrentState, WeightedLikelihood
from pgn.linalg import conjugate_gradient, safeguarded_divide, safeguarded_solve
from pgn.policies import (
    GibbsPolicy,
    LinearGaussianPolicy,
    PerturbationPolicy,
    Policy,
    TorchPolicy,
)
from pgn.seeds import SeedPlan, generator
from pgn.statistics import Direction, Statistics
from pgn.steps import Evaluation, Fixed, InverseSqrt, LinearAnneal, LineSearch, Step, StepSet

__version__ = metadata.version("pgn")  # the one version string: pyproject.toml's

__all__ = [
    "__version__",
    "Direction",
    "EpisodeSampling",
    "Evaluation",
    "Fixed",
    "ForwardSampling",
    "GibbsPolicy",
    "GymnasiumVector",
    "InverseSqrt",
    "LinearAnneal",
    "LineSearch",
    "LinearGaussianPolicy",
    "PerturbationPolicy",
    "Policy",
    "TorchPolicy",
    "RecurrentState",
    "SeedPlan",
    "Statistics",
    "Step",
    "StepSet",
    "TabularMDP",
    "WeightedLikelihood",
    "approximate_newton",
    "approximate_newton_cg",
    "conjugate_gradient",
    "diagonal_newton",
    "em",
    "exact",
    "generator",
    "gibbs_observer",
    "natural",
    "natural_cg",
    "newton",
    "random_mdp",
    "safeguarded_divide",
    "safeguarded_solve",
    "steepest",
]
