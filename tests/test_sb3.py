"""pgn.sb3.ApproximateNewton: sb3-contrib's TRPO with approximate Newton's curvature, told apart
from TRPO, and TRPO itself when the weights are constant."""

import copy

import numpy as np
import pytest
import torch

pytest.importorskip("sb3_contrib", reason="pgn[sb3] installs sb3-contrib (the dev extra too)")

from sb3_contrib import TRPO  # noqa: E402

from pgn.sb3 import ApproximateNewton  # noqa: E402

SMALL = {"n_steps": 256, "batch_size": 64, "seed": 3, "device": "cpu", "verbose": 0}


def actor(model) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1) for n, p in model.policy.named_parameters()])


def test_constant_weights_are_trpo_bit_for_bit():
    trpo = TRPO("MlpPolicy", "Pendulum-v1", **SMALL).learn(768)
    same = ApproximateNewton("MlpPolicy", "Pendulum-v1", h2_weights="ones", **SMALL).learn(768)
    assert torch.equal(actor(trpo), actor(same))


def test_q_shifted_weights_move_the_policy_elsewhere_and_log_their_solve():
    trpo = TRPO("MlpPolicy", "Pendulum-v1", **SMALL).learn(512)
    model = ApproximateNewton("MlpPolicy", "Pendulum-v1", log_cosine=True, **SMALL).learn(512)
    assert not torch.equal(actor(trpo), actor(model))
    logged = model.logger.name_to_value
    assert 0 < logged["train/cg_iterations"] <= model.cg_max_steps
    assert -1 <= logged["train/curvature_cosine"] < 1 and logged["train/cg_residual"] >= 0


def _batch(model):
    """A collected, flattened rollout buffer (as train() sees it)."""
    from stable_baselines3.common.callbacks import CallbackList

    _, callback = model._setup_learn(model.n_steps, CallbackList([]))
    model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)
    next(model.rollout_buffer.get(batch_size=None))  # flattens it, as train() does


def test_the_weighted_product_with_constant_weights_is_trpos_and_is_positive_semidefinite():
    model = ApproximateNewton("MlpPolicy", "CartPole-v1", **SMALL)
    _batch(model)
    generator = torch.Generator().manual_seed(0)
    d = sum(p.numel() for n, p in model.policy.named_parameters() if "value" not in n)
    probes = [torch.randn(d, generator=generator) for _ in range(5)]
    weighted = model.curvature_product()
    for v in probes:  # q_shift >= 0: v^T (-H2_GN) v >= 0, plus the damping
        assert float(v @ weighted(v)) >= model.cg_damping * float(v @ v) * (1 - 1e-4)
    model.h2_weights = "ones"
    ones = model.curvature_product()
    data = model.rollout_buffer
    obs = data.to_torch(data.observations.reshape(-1, *data.obs_shape))
    from stable_baselines3.common.distributions import kl_divergence

    with torch.no_grad():
        old = copy.copy(model.policy.get_distribution(obs))
    kl = kl_divergence(model.policy.get_distribution(obs), old).mean()
    params, _, grad_kl, _ = model._compute_actor_grad(kl, kl)
    damped = model.cg_damping
    for v in probes:  # TRPO's own product on the same batch, each without its damping
        theirs = model.hessian_vector_product(params, grad_kl, v) - damped * v
        ours, shifted = ones(v) - damped * v, weighted(v) - damped * v
        np.testing.assert_allclose(ours.numpy(), theirs.numpy(), rtol=1e-4, atol=1e-9)
        assert (shifted - theirs).norm() > 0.05 * theirs.norm()


def test_save_load_keeps_the_curvature_and_bad_weights_are_named(tmp_path):
    model = ApproximateNewton("MlpPolicy", "CartPole-v1", h2_weights="q", **SMALL)
    model.save(tmp_path / "an")
    loaded = ApproximateNewton.load(tmp_path / "an", device="cpu")
    assert (loaded.h2_weights, loaded.log_cosine) == ("q", False)
    with pytest.raises(ValueError, match="h2_weights must be one of .* got 'advantage'"):
        ApproximateNewton("MlpPolicy", "CartPole-v1", h2_weights="advantage")


def test_it_trains_inside_vecnormalize_with_callbacks_and_tensorboard(tmp_path):
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0))
    evaluation = VecNormalize(make_vec_env("Pendulum-v1", n_envs=1, seed=1), training=False,
                              norm_reward=False)  # fmt: skip
    callback = EvalCallback(evaluation, eval_freq=256, n_eval_episodes=1, verbose=0)
    small = {**SMALL, "n_steps": 128, "tensorboard_log": str(tmp_path)}
    model = ApproximateNewton("MlpPolicy", env, **small).learn(512, callback=callback)
    assert model.num_timesteps == 512 and callback.n_calls > 0
    assert env.obs_rms.count > 512 and list(tmp_path.rglob("events.out.tfevents.*"))


def test_a_zoo_format_file_trains_approximate_newton_from_the_command_line(tmp_path):
    """conf/zoo/an.yml: the zoo's TRPO entry for Hopper-v5 plus h2_weights and curvature, read
    as the zoo reads it (2 sub-environments, VecNormalize saved beside the model)."""
    from pathlib import Path

    from pgn.sb3 import train

    shipped = Path(__file__).resolve().parent.parent / "conf" / "zoo" / "an.yml"
    args = ["--algo", "an", "--env", "Hopper-v5", "--hyperparams", str(shipped),
            "--n-timesteps", "2048", "--out", str(tmp_path)]  # fmt: skip
    assert train.main(args) == 0
    saved = tmp_path / "an-Hopper-v5-0"
    model = ApproximateNewton.load(saved / "model.zip", device="cpu")
    assert (model.h2_weights, model.n_envs, model.cg_max_steps) == ("q_shift", 2, 25)
    assert (saved / "vecnormalize.pkl").exists()
    bad = tmp_path / "bad.yml"
    bad.write_text("Hopper-v5: {curvature: full}\n")
    with pytest.raises(SystemExit, match="bad.yml, Hopper-v5: .*got 'full'"):
        train.main([*args[:4], "--hyperparams", str(bad), "--n-timesteps", "64"])


def test_its_product_is_pgns_gauss_newton_product_on_the_same_batch_and_weights():
    """In float64 (the parity tool's TRPO), for a categorical head: ApproximateNewton's weighted
    Fisher product is minus pgn's H2_GN product with the weights w_t / M, to 1e-8."""
    from pgn.experiments.trpo_recorded import _sb3, flat, named, pgn_order
    from pgn.policies.mlp import mlp
    from pgn.policies.torch_policy import TorchPolicy

    features, buffer, _ = _sb3()
    float64 = {
        "rollout_buffer_class": buffer,
        "policy_kwargs": {"features_extractor_class": features},
    }
    model = ApproximateNewton("MlpPolicy", "CartPole-v1", **float64, **SMALL)
    model.policy.double()
    _batch(model)
    data, order = model.rollout_buffer, pgn_order(model)
    obs = torch.as_tensor(data.observations.reshape(-1, 4).astype("float32"), dtype=torch.float64)
    actions = torch.as_tensor(data.actions.reshape(-1)).long()
    w = model.curvature_weights().double()
    policy = TorchPolicy(mlp([4, 64, 64, 2], "tanh", 0), "categorical", 2)
    params = flat(named(model, False))[order]
    v = torch.randn(len(params), generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    theirs = model.curvature_product()(v[torch.argsort(order)])[order] - model.cg_damping * v
    ours = -policy.likelihood_gn_product(params, obs, actions, w / len(w), v)
    torch.testing.assert_close(ours, theirs, rtol=1e-8, atol=1e-12)
