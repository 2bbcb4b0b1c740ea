"""rl-baselines3-zoo's tuned hyperparameters as presets (conf/zoo/trpo.yml, conf/zoo/ppo.yml):
the peers trained as the zoo trains them, and pgn's directions on the TRPO preset's rollout,
critic and trust region.

A preset file holds the zoo's entries as the zoo resolves them (anchors merged, !!float tags as
numbers), each under the id it is used for, `entry` naming the zoo's own key (its MuJoCo entries
are for v4), and the file's `source`: repository, file, commit, the file's git blob and rl_zoo3's
version. Read as the zoo reads an entry (rl_zoo3's ExperimentManager):
    normalize      true: VecNormalize with its defaults (observations and rewards, clip 10);
                   a dict, or the text of one, its arguments; gamma the algorithm's
    n_envs         sub-environments (make_vec_env); n_timesteps the budget it was tuned for
    policy_kwargs  the text of a dict(...) call, names from torch.nn as nn.X
    lin_<x>        a schedule, x times the progress remaining (learning_rate, clip_range)
every other key an argument of the algorithm.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

import torch
import yaml

PRESETS = Path(__file__).resolve().parent.parent / "conf" / "zoo"
ALGORITHMS = ("trpo", "ppo")
OWN_KEYS = ("entry", "normalize", "n_envs", "n_timesteps", "policy", "policy_kwargs")
SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")


@dataclass(frozen=True)
class Preset:
    """One zoo entry: the algorithm's keyword arguments (schedules still as their text), the
    VecNormalize arguments (None: no normalisation) and the rest of the zoo's own keys."""

    algorithm: str
    env_id: str
    arguments: dict
    normalize: dict | None
    n_envs: int = 1
    n_timesteps: int = 1_000_000
    policy: str = "MlpPolicy"
    policy_kwargs: str | None = None
    source: dict = field(default_factory=dict)


def entries(algorithm: str) -> dict:
    """The preset file's entries by id, and its `source` under "source"."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"zoo: algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
    return yaml.safe_load((PRESETS / f"{algorithm}.yml").read_text())


def preset(algorithm: str, env_id: str, table: dict | None = None) -> Preset:
    """The zoo's tuned entry of `algorithm` for env_id (ValueError naming the ids it has), from
    its preset file or from `table`, a hyperparameter file in the zoo's format, read."""
    table = entries(algorithm) if table is None else table
    if env_id not in table or env_id == "source":
        known = sorted(k for k in table if k != "source")
        raise ValueError(f"zoo: no {algorithm} preset for {env_id!r}; presets: {known}")
    entry = dict(table[env_id])
    own = {key: entry.pop(key) for key in OWN_KEYS if key in entry}
    normalize = normalisation(own.get("normalize", False), entry.get("gamma"))
    return Preset(
        algorithm,
        env_id,
        entry,
        normalize,
        int(own.get("n_envs", 1)),
        int(own.get("n_timesteps", 1_000_000)),
        own.get("policy", "MlpPolicy"),
        own.get("policy_kwargs"),
        {**table.get("source", {}), "entry": own.get("entry")},
    )


def normalisation(value, gamma: float | None) -> dict | None:
    """VecNormalize's keyword arguments for a zoo `normalize` value, or None for false."""
    if value is False:
        return None
    kwargs = (
        {} if value is True else dict(ast.literal_eval(value) if isinstance(value, str) else value)
    )
    return {**kwargs, **({"gamma": gamma} if gamma is not None else {})}


def schedules(arguments: dict) -> dict:
    """The arguments with each "lin_<x>" of SCHEDULED as progress_remaining -> x times it."""

    def linear(start: float):
        return lambda progress_remaining: progress_remaining * start

    return {
        key: linear(float(value.split("_", 1)[1]))
        if key in SCHEDULED and isinstance(value, str) and value.startswith("lin_")
        else value
        for key, value in arguments.items()
    }


def policy_keywords(text: str | None) -> dict:
    """A zoo policy_kwargs text, "dict(log_std_init=-2, activation_fn=nn.ReLU, net_arch=
    dict(pi=[256], vf=[256]))", as a dict: literals, dict(...) and nn.<Module> only."""
    if text is None:
        return {}

    def value(node):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "dict"
        ):
            return {keyword.arg: value(keyword.value) for keyword in node.keywords}
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "nn"
            and hasattr(torch.nn, node.attr)
        ):
            return getattr(torch.nn, node.attr)
        if isinstance(node, ast.List):
            return [value(item) for item in node.elts]
        return ast.literal_eval(node)

    try:
        return value(ast.parse(text, mode="eval").body)
    except (SyntaxError, ValueError):
        raise ValueError(
            f"zoo: policy_kwargs {text!r} is not literals, dict(...) and nn.<Module>"
        ) from None


def pgn_overrides(trpo: Preset) -> list[str]:
    """pgn's overrides that take a TRPO preset's rollout, critic, solver, trust region and
    normalisation, TRPO's own defaults where the preset is silent (pgn.experiments.
    trpo_recorded: TRPO_KEYS, TRPO_DEFAULTS); a preset pgn cannot follow (gSDE, sub-sampling,
    another network) is refused by name."""
    from pgn.experiments.trpo_recorded import TRPO_DEFAULTS, TRPO_KEYS

    if trpo.algorithm != "trpo":
        raise ValueError(f"zoo: pgn takes a TRPO preset's settings, not {trpo.algorithm}'s")
    settings = {**TRPO_DEFAULTS, **trpo.arguments, "n_envs": trpo.n_envs}
    refused = {
        k: v
        for k, v in trpo.arguments.items()
        if k not in TRPO_DEFAULTS and (k, v) != ("sub_sampling_factor", 1)
    }
    if refused or trpo.policy_kwargs is not None:
        reason = refused or {"policy_kwargs": trpo.policy_kwargs}
        raise ValueError(f"zoo: pgn cannot take {trpo.env_id}'s TRPO preset: {reason}")
    overrides = []
    for key, (name, _) in TRPO_KEYS.items():
        value = settings[name] - 1 if name == "line_search_max_iter" else settings[name]
        overrides.append(f"{key}={_text(value)}")
    overrides.append(f"step.damping={_text(settings['cg_damping'])}")  # TRPO's alpha_0's
    # what SB3's TRPO does whatever its preset: rollouts that go on across batches, and its
    # MlpPolicy's orthogonal initialisation (ortho_init) of the policy and the value network
    overrides += ["env.episodes=continue", "policy.init=orthogonal", "env.critic_init=orthogonal"]
    normalize = trpo.normalize
    for key in ("norm_obs", "norm_reward"):
        overrides.append(f"env.{key}={_text(normalize is not None and normalize.get(key, True))}")
    for key in ("clip_obs", "clip_reward"):
        if normalize and key in normalize:
            overrides.append(f"env.{key}={_text(float(normalize[key]))}")
    return overrides


def _text(value) -> str:
    """A value as Hydra's override grammar reads it."""
    return str(value).lower() if isinstance(value, bool) else repr(value)
