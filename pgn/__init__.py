"""pgn: parametric policy search in MDPs (Furmston & Barber, NIPS 2012).

Data path: simulator -> estimator -> direction -> step -> trainer. See README.md.

The public names below are imported on first use (PEP 562), so `import pgn` and the command-line
tools start without loading torch until they need it (and a Ctrl-C during start-up is theirs to
report).
"""

from importlib import import_module, metadata

_EXPORTS = {
    "pgn.directions": ("approximate_newton", "approximate_newton_cg", "diagonal_gauss_newton",
                       "diagonal_newton", "em", "gauss_newton", "natural", "natural_cg", "newton",
                       "steepest"),
    "pgn.envs": ("GymnasiumVector", "TabularMDP", "gibbs_observer", "random_mdp"),
    "pgn.estimators": ("EpisodeSampling", "ForwardSampling", "RecurrentState",
                       "WeightedLikelihood"),
    "pgn.core.linalg": ("conjugate_gradient", "safeguarded_divide", "safeguarded_solve"),
    "pgn.policies": ("GibbsPolicy", "LinearGaussianPolicy", "PerturbationPolicy", "Policy",
                     "TorchPolicy"),
    "pgn.core.seeds": ("SeedPlan", "generator"),
    "pgn.core.statistics": ("Direction", "Statistics"),
    "pgn.trainer.loop": ("train",),
    "pgn.trainer.cli": ("compose",),
    "pgn.steps": ("Evaluation", "Fixed", "InverseSqrt", "KLRadius", "LinearAnneal", "LineSearch",
                  "Step", "StepSet", "TrustRegion"),
}  # fmt: skip
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__version__ = metadata.version("pgn")  # the one version string: pyproject.toml's
__all__ = ["__version__", "exact", *sorted(_WHERE)]


def __getattr__(name: str):
    if name == "exact":
        return import_module("pgn.exact")
    if name in _WHERE:
        value = getattr(import_module(_WHERE[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pgn' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
