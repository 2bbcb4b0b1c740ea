"""The actor-critic estimator (issue 23): GAE against hand computations and episodes.py's
reward-to-go, truncation against termination, the batch's masks, the surrogate and the KL,
TRPO's step, rescaling, and a bitwise resume with the critic."""

import json

import pytest
import torch

from pgn.estimators.advantages import gae
from pgn.estimators.critic import Critic
from pgn.estimators.episode_stream import EpisodeStream
from pgn.estimators.episodes import Episodes, EpisodeSampling
from pgn.estimators.step_batches import StepBatch, StepSampling, collect
from pgn.steps.trust_region import TrustRegion
from pgn.trainer.config import ConfigError
from pgn.trainer.loop import train
from tests.test_gymnasium import NETWORK, small_policy
from tests.test_train import config

f64 = torch.float64


def flags(*rows):
    return torch.tensor(rows, dtype=torch.bool)


def test_gae_with_lambda_one_and_no_critic_is_the_reward_to_go_of_episodes():
    """gamma^age A_t = G_t, episodes.py's discounted reward-to-go, on two episodes of different
    lengths (the second padded: its padding is the batch's invalid steps)."""
    gamma = 0.9
    rewards = torch.tensor([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 0.0, 0.0]], dtype=f64)
    mask = flags([True, True, True, True], [True, True, False, False])
    ended = flags([False, False, False, True], [False, True, False, False])
    zeros = torch.zeros_like(rewards)
    A, _ = gae(rewards, zeros, zeros, ended, flags([False] * 4, [False] * 4), mask, gamma, 1.0)
    episodes = Episodes(torch.zeros(2, 4, 1), torch.zeros(2, 4), rewards, mask)
    sampling = EpisodeSampling(None, None, 4, gamma)
    _, c, _ = sampling.weights(episodes)
    to_go = c * 2  # c = mask G / N
    ages = torch.arange(4, dtype=f64)
    assert torch.allclose(gamma**ages * A, to_go, atol=1e-14, rtol=0)
    assert A[0, 0].item() == pytest.approx(1 + 0.9 * 2 + 0.81 * 3 + 0.729 * 4, abs=1e-14)


def test_truncation_bootstraps_and_termination_does_not():
    """One 3-step episode, V(s_t) = 0.5, V(s'_2) = 2, gamma 0.9, lambda 0.5, by hand."""
    r = torch.ones(1, 3, dtype=f64)
    v = torch.full((1, 3), 0.5, dtype=f64)
    nv = torch.tensor([[0.5, 0.5, 2.0]], dtype=f64)
    valid, last, none = flags([True] * 3), flags([False, False, True]), flags([False] * 3)
    ended, _ = gae(r, v, nv, last, none, valid, 0.9, 0.5)  # terminated at t = 2
    cut, returns = gae(r, v, nv, none, last, valid, 0.9, 0.5)  # truncated at t = 2
    delta = [1 + 0.45 - 0.5, 1 + 0.45 - 0.5]
    assert ended[0, 2].item() == pytest.approx(0.5)  # 1 - 0.5: nothing after a terminal state
    assert cut[0, 2].item() == pytest.approx(1 + 0.9 * 2 - 0.5)  # 2.3: the future is V(s'_2)
    assert ended[0, 1].item() == pytest.approx(delta[1] + 0.45 * 0.5)
    assert cut[0, 0].item() == pytest.approx(delta[0] + 0.45 * (delta[1] + 0.45 * 2.3))
    assert torch.allclose(returns, cut + v)


def test_an_episode_boundary_and_a_reset_step_stop_the_recursion():
    """Episode 1 ends (terminated) at t = 1, t = 2 is the reset (invalid), episode 2 runs from
    t = 3: its advantages do not reach back, and the reset step has none."""
    r = torch.tensor([[1.0, 1.0, 0.0, 1.0, 1.0]], dtype=f64)
    v = torch.zeros_like(r)
    term = flags([False, True, False, False, False])
    valid = flags([True, True, False, True, True])
    A, _ = gae(r, v, v, term, flags([False] * 5), valid, 0.5, 1.0)
    assert A.tolist() == [[1.5, 1.0, 0.0, 1.5, 1.0]]


def cartpole(num_envs=3):
    from pgn.envs.gymnasium_env import GymnasiumVector

    return GymnasiumVector("CartPole-v1", num_envs, "sync")


def test_a_batch_masks_its_reset_steps_and_counts_its_episodes():
    env = cartpole()
    policy = small_policy(0, n_obs=4)
    batch, _ = collect(env, policy, policy.initial(), 7, 80)
    ended = (batch.terminated | batch.truncated) & batch.valid
    assert ended.any()
    after = torch.zeros_like(ended)
    after[:, 1:] = ended[:, :-1]
    assert torch.equal(~batch.valid, after)  # invalid exactly after an end
    assert (batch.rewards[~batch.valid] == 0).all()
    first = torch.zeros_like(ended)
    first[:, 0], first[:, 1:] = True, ~batch.valid[:, :-1]
    assert (batch.age[first & batch.valid] == 0).all()
    returns = batch.returns()
    assert len(returns) == int(ended.sum())
    assert (returns == returns.round()).all() and (returns >= 1).all()  # CartPole: 1 a step
    env.close()


@pytest.mark.parametrize("discrete", [True, False])
def test_the_kl_is_torch_distributions_kl(discrete):
    policy = small_policy(3, n_obs=4, discrete=discrete)
    w = policy.initial()
    other = w + 0.3 * torch.randn(len(w), generator=torch.Generator().manual_seed(1), dtype=f64)
    obs = torch.randn(6, 4, generator=torch.Generator().manual_seed(2), dtype=f64)
    out, new = policy._outputs(w, obs), policy._outputs(other, obs)
    if discrete:
        p, q = (torch.distributions.Categorical(logits=o) for o in (out, new))
    else:
        k = policy.n_actions
        normal = lambda o: torch.distributions.Normal(o[:, :k], o[:, k:].exp())  # noqa: E731
        p, q = (torch.distributions.Independent(normal(o), 1) for o in (out, new))
    expected = torch.distributions.kl_divergence(p, q)
    assert torch.allclose(policy.kl(w, other, obs), expected, atol=1e-12, rtol=0)
    assert policy.kl(w, w, obs).abs().max() < 1e-14


def estimate(**options):
    env = cartpole()
    policy = small_policy(0, n_obs=4)
    sampling = StepSampling(EpisodeStream(env, "restart"), policy, None, 64, **options)
    return policy, sampling(policy.initial(), 11), env


def test_the_surrogate_is_flat_at_w_and_its_slope_is_the_gradient():
    policy, stats, env = estimate()
    w = policy.initial()
    assert stats.surrogate(w) == (0.0, 0.0)
    v = stats.gradient / stats.gradient.norm()
    eps = 1e-6
    slope = (stats.surrogate(w + eps * v)[0] - stats.surrogate(w - eps * v)[0]) / (2 * eps)
    assert slope == pytest.approx((stats.gradient @ v).item(), rel=1e-5)
    env.close()


def test_rescaling_the_rewards_rescales_gradient_and_h2_alike():
    """Without normalisation and critic, c x rewards gives c x the gradient's and H2's weights
    (so no approximate Newton direction changes); with normalisation the gradient is unchanged."""
    g = torch.Generator().manual_seed(4)
    shape = (2, 6)
    batch = StepBatch(torch.zeros(*shape, 4, dtype=f64), torch.zeros(shape, dtype=torch.long),
                      torch.rand(shape, generator=g, dtype=f64), torch.zeros(*shape, 4, dtype=f64),
                      flags([False] * 5 + [True], [False] * 6), flags([False] * 6, [False] * 6),
                      flags([True] * 6, [True] * 6), torch.arange(6).expand(2, 6),
                      torch.zeros(2, dtype=f64))  # fmt: skip
    scaled = StepBatch(**{**vars(batch), "rewards": 3.0 * batch.rewards})
    for weights in ("q", "q_shift", "reward_to_go"):
        plain = StepSampling(None, None, None, 6, normalize_advantage=False, h2_weights=weights)
        a, b = plain.weights(batch), plain.weights(scaled)
        assert torch.allclose(3 * a["gradient"], b["gradient"], atol=1e-14, rtol=1e-12)
        assert torch.allclose(3 * a["h2"], b["h2"], atol=1e-14, rtol=1e-12)
    normalised = StepSampling(None, None, None, 6)
    a, b = normalised.weights(batch), normalised.weights(scaled)
    assert torch.allclose(a["gradient"], b["gradient"], atol=1e-12)


def test_q_shift_weights_are_non_negative_and_q_is_v_plus_a():
    batch, _ = collect(
        cartpole(), small_policy(0, n_obs=4), small_policy(0, n_obs=4).initial(), 3, 40
    )
    shifted = StepSampling(None, None, None, 40).weights(batch)
    assert (shifted["h2"] >= 0).all() and (shifted["h2"][batch.valid] == 0).any()
    q = StepSampling(None, None, None, 40, h2_weights="q").weights(batch)
    M = batch.valid.sum()
    assert torch.allclose(q["h2"] * M, q["returns"] * batch.valid, atol=1e-12)


class Direction:
    def __init__(self, vector):
        self.vector = vector


def test_a_trust_region_step_keeps_its_kl_and_improves_the_surrogate():
    policy, stats, env = estimate()
    w, rule = policy.initial(), TrustRegion(max_kl=0.005)
    metric = stats.operator("fisher", "test")
    step = rule(w, Direction(stats.gradient), None, iteration=1, metric=metric, stats=stats)
    assert step.reason == "accepted" and step.size > 0
    gain, kl = stats.surrogate(w + step.size * stats.gradient, rule.kl_order)
    assert kl < 0.005 and gain > 0
    assert step.info["kl"] == kl and step.info["surrogate_gain"] == gain
    backwards = rule(w, Direction(-stats.gradient), None, iteration=1, metric=metric, stats=stats)
    assert (backwards.size, backwards.reason) == (0.0, "no_improvement")  # no ascent: no step
    assert backwards.info["backtracks"] == rule.max_backtracks
    env.close()


STEPS = [*NETWORK, "env.rollout=steps", "env.n_steps=32", "env.critic=mlp", "env.critic_hidden=[8]",
         "step=trust_region", "optimiser.cg_iterations=5", "optimiser.cg_damping=0.1"]  # fmt: skip


def rows(run_dir):
    lines = (run_dir / "history.jsonl").read_text().splitlines()
    return [
        {k: v for k, v in json.loads(line).items() if not k.startswith("time/")} for line in lines
    ]


def test_a_run_with_a_critic_resumes_bitwise(tmp_path):
    train(config(*STEPS, "iterations=4"), tmp_path / "whole")
    train(config(*STEPS, "iterations=2"), tmp_path / "cut")
    train(config(*STEPS, "iterations=4", "resume=true"), tmp_path / "cut")
    whole = rows(tmp_path / "whole")
    assert whole == rows(tmp_path / "cut")
    losses = [r["estimator/critic_loss_before"] for r in whole[1:]]
    assert len(set(losses)) == 4  # the critic learns, and its state came back on resume


def test_step_options_are_refused_for_the_episodic_estimator(tmp_path):
    with pytest.raises(ConfigError, match="env.critic='mlp' is invalid: rollout=steps only"):
        train(config(*NETWORK, "step=fixed", "env.critic=mlp"), tmp_path)
    with pytest.raises(ConfigError, match="env.h2_weights='signed' is invalid"):
        train(config(*STEPS, "env.h2_weights=signed"), tmp_path)


def test_evaluation_returns_the_undiscounted_return_libraries_report():
    """CartPole pays 1 a step: an episode's undiscounted return U is its length, and its
    discounted one (1 - gamma^U) / (1 - gamma)."""
    env = cartpole(4)
    policy = small_policy(0, n_obs=4)
    sampling = EpisodeSampling(env, policy, 500, 0.99)
    discounted, undiscounted, samples = sampling.returns(policy.initial(), 5)
    assert samples == int(undiscounted.sum())
    assert torch.allclose(discounted, (1 - 0.99**undiscounted) / 0.01, atol=1e-9, rtol=0)
    env.close()


def test_env_gymnasium_defaults_to_the_competitive_configuration(tmp_path):
    """The actor-critic estimator, approximate Newton by CG and TRPO's step; the command that
    failed before (optimiser=approximate_newton_cg took a line search) runs."""
    cfg = config("env=gymnasium")
    assert (cfg.env.rollout, cfg.env.critic, cfg.step.name) == ("steps", "mlp", "trust_region")
    assert (cfg.optimiser.name, cfg.optimiser.cg_iterations) == ("approximate_newton_cg", 15)
    # sb3-contrib TRPO's settings where pgn has them (docs/trpo-parity.md)
    assert (cfg.step.max_kl, cfg.env.episodes, cfg.env.critic_minibatch) == (0.01, "continue", 128)
    assert (cfg.policy.init, cfg.env.norm_obs, cfg.optimiser.cg_damping_scale) == (
        "orthogonal", True, "absolute")  # fmt: skip
    small = ["env.n_steps=16", "policy.hidden=[4]", "env.critic_hidden=[4]", "iterations=2",
             "env.evaluation_episodes=4", "env.final_episodes=4", "env.max_steps=40",
             "tensorboard=false"]  # fmt: skip
    summary = train(config("env=gymnasium", "optimiser=approximate_newton_cg", *small), tmp_path)
    assert summary["iterations"] == 2 and "undiscounted_return" in summary["evaluation"]


def test_the_fisher_is_the_mean_per_state_kls_curvature():
    """Uniform weighting: (alpha^2 / 2) p^T G p is the exact mean per-state KL to second order,
    so TRPO's quadratic step is the rule's first trial."""
    policy, stats, env = estimate()
    w, p = policy.initial(), stats.gradient / stats.gradient.norm()
    model = 0.5 * (p @ stats.fisher_product(p)).item()
    for alpha in (1e-2, 1e-3):
        assert stats.surrogate(w + alpha * p)[1] / (alpha**2 * model) == pytest.approx(1, abs=0.02)
    env.close()


class Quadratic:
    """A surrogate whose exact KL is 1.5 x its quadratic model and whose gain is positive."""

    def __init__(self, curvature):
        self.curvature = curvature

    def surrogate(self, params, order="old_new"):
        alpha = params.norm().item()
        return alpha, 1.5 * 0.5 * alpha**2 * self.curvature


def test_the_trust_region_backtracks_until_the_exact_kl_fits():
    rule = TrustRegion(max_kl=0.01, shrink=0.9, damping=0.0)
    p = torch.tensor([1.0, 0.0], dtype=f64)
    stats = Quadratic(4.0)
    step = rule(torch.zeros(2, dtype=f64), Direction(p), None, iteration=1,
                metric=lambda v: 4.0 * v, stats=stats)  # fmt: skip
    full = (2 * 0.01 / 4.0) ** 0.5
    assert step.info["backtracks"] == 2.0  # KL ~ alpha^2: 1.5 x 0.9^4 = 0.98 <= 1 < 1.5 x 0.81
    assert step.size == pytest.approx(full * 0.9**2, rel=1e-12) and step.info["kl"] <= 0.01


def test_each_curvature_weight_is_its_own_quantity():
    """No critic (V = 0), lambda 0.5: reward_to_go is the discounted reward-to-go by hand, q
    the lambda-return (another number), advantage the gradient's own weights."""
    rewards = torch.tensor([[1.0, 2.0, 4.0]], dtype=f64)
    batch = StepBatch(torch.zeros(1, 3, 4, dtype=f64), torch.zeros(1, 3, dtype=torch.long),
                      rewards, torch.zeros(1, 3, 4, dtype=f64), flags([False, False, True]),
                      flags([False] * 3), flags([True] * 3), torch.arange(3)[None],
                      torch.zeros(1, dtype=f64))  # fmt: skip
    weights = lambda kind: StepSampling(None, None, None, 3, gamma=0.5, gae_lambda=0.5,  # noqa: E731
                                        h2_weights=kind).weights(batch)["h2"] * 3  # fmt: skip
    to_go = [1 + 0.5 * 2 + 0.25 * 4, 2 + 0.5 * 4, 4.0]
    assert weights("reward_to_go").tolist() == [to_go]
    q = weights("q").tolist()[0]  # lambda 0.5: 1 + 0.25 (2 + 0.25 x 4) = 1.75, 2 + 0.25 x 4 = 3
    assert q == pytest.approx([1.75, 3.0, 4.0])
    advantage = StepSampling(None, None, None, 3, h2_weights="advantage").weights(batch)
    assert torch.equal(advantage["h2"], advantage["gradient"])


class Fixed:
    """A surrogate of gain 1 whose KL is `kl` at every trial, recording the order asked for."""

    def __init__(self, kl):
        self.kl, self.orders = kl, []

    def surrogate(self, params, order="old_new"):
        self.orders.append(order)
        return 1.0, self.kl


def test_trpos_first_trial_is_sized_by_the_damped_metric_and_its_kl_must_stay_below():
    """alpha_0 = sqrt(2 max_kl / (p^T K p + damping |p|^2)); the KL asked for is KL(new || old)
    (sb3-contrib's); a trial whose KL equals max_kl is refused, as TRPO's `kl < target_kl`."""
    p = torch.tensor([1.0, 0.0], dtype=f64)
    rule, inside = TrustRegion(max_kl=0.01, damping=0.5, max_backtracks=0), Fixed(0.001)
    step = rule(torch.zeros(2, dtype=f64), Direction(p), None, iteration=1,
                metric=lambda v: 4.0 * v, stats=inside)  # fmt: skip
    assert step.size == pytest.approx((2 * 0.01 / 4.5) ** 0.5, rel=1e-14)
    assert inside.orders == ["new_old"]
    edge = rule(torch.zeros(2, dtype=f64), Direction(p), None, iteration=1,
                metric=lambda v: 4.0 * v, stats=Fixed(0.01))  # fmt: skip
    assert (edge.size, edge.reason) == (0.0, "no_improvement")
    assert TrustRegion().max_backtracks + 1 == 10  # TRPO's line_search_max_iter


def test_the_kl_averaged_over_action_dimensions_halves_a_2d_gaussians():
    """action_kl=mean divides G, K and the surrogate's KL by n_actions = 2 (sb3-contrib's TRPO
    averages its KL over the Gaussian's dimensions), and leaves the gradient and H2 alone."""
    from pgn.envs.gymnasium_env import GymnasiumVector
    from pgn.policies.mlp import mlp
    from pgn.policies.torch_policy import TorchPolicy

    env = GymnasiumVector("Reacher-v5", 2, "sync")
    policy = TorchPolicy(mlp([10, 8, 2], "tanh", 0), "gaussian", 2)
    w = policy.initial()
    stats = {kl: StepSampling(EpisodeStream(env, "restart"), policy, None, 16, action_kl=kl)(w, 3)
             for kl in ("sum", "mean")}  # fmt: skip
    v = torch.randn(len(w), generator=torch.Generator().manual_seed(0), dtype=f64)
    total, mean = stats["sum"], stats["mean"]
    torch.testing.assert_close(mean.gradient, total.gradient, rtol=0, atol=0)
    for product in ("kl_product", "fisher_product"):
        torch.testing.assert_close(2 * getattr(mean, product)(v), getattr(total, product)(v))
    torch.testing.assert_close(mean.h2_product(v), total.h2_product(v), rtol=0, atol=0)
    assert 2 * mean.surrogate(w + 0.01 * v)[1] == pytest.approx(total.surrogate(w + 0.01 * v)[1])
    env.close()


def test_h2_scaled_by_its_mean_weight_is_the_fisher_scaled_when_weights_are_constant():
    """h2_scale=mean divides H2 (and its Gauss-Newton part) by the batch's mean |W_t|: the
    products are the unscaled ones over that mean, read off the batch's own weights; so
    constant weights would give -H2_GN = K exactly for a categorical head."""
    import numpy as np

    policy, plain, env = estimate(h2_scale="none")
    _, scaled, _ = estimate(h2_scale="mean")
    w = policy.initial()
    batch_seed = int(np.random.SeedSequence(11).generate_state(2)[0])
    sampling = StepSampling(EpisodeStream(env, "restart"), policy, None, 64)
    weights = sampling.weights(sampling.stream.batch(policy, w, batch_seed, 64))
    spread = (weights["h2"].abs().sum() / weights["fisher"].sum()).item()
    v = torch.randn(len(w), generator=torch.Generator().manual_seed(4), dtype=f64)
    for product in ("h2_product", "h2_gn_product"):
        torch.testing.assert_close(getattr(scaled, product)(v) * spread, getattr(plain, product)(v))
    assert spread > 1  # q_shift's weights are returns, far from 1 on CartPole
    env.close()


def test_an_orthogonal_critic_is_sb3s_value_network():
    """critic_init=orthogonal: orthogonal weights of gain sqrt(2) in the hidden layers, 1 on
    V's output (a 1 x 64 orthogonal row has norm 1), biases 0, as SB3's ortho_init."""
    critic = Critic((3,), [64, 64], 1e-3, 1, 8, 0, "orthogonal")
    layers = [m for m in critic.module.modules() if isinstance(m, torch.nn.Linear)]
    first, _, head = layers
    torch.testing.assert_close(first.weight.T @ first.weight, 2 * torch.eye(3, dtype=f64))
    assert head.weight.norm().item() == pytest.approx(1.0, rel=1e-12)
    assert all(not layer.bias.any() for layer in layers)


def test_the_surrogate_takes_the_kl_in_the_order_asked():
    """order="new_old" is KL(pi_w' || pi_w), sb3-contrib TRPO's, and "old_new" KL(pi_w ||
    pi_w'): for a Gaussian whose spread moves they differ at third order."""
    import numpy as np

    from pgn.envs.gymnasium_env import GymnasiumVector
    from pgn.policies.mlp import mlp
    from pgn.policies.torch_policy import TorchPolicy

    env = GymnasiumVector("Reacher-v5", 2, "sync")
    policy = TorchPolicy(mlp([10, 8, 2], "tanh", 0), "gaussian", 2)
    w = policy.initial()
    stats = StepSampling(EpisodeStream(env, "restart"), policy, None, 16)(w, 3)
    batch_seed = int(np.random.SeedSequence(3).generate_state(2)[0])
    obs = EpisodeStream(env, "restart").batch(policy, w, batch_seed, 16).obs.reshape(-1, 10)
    moved = w.clone()
    moved[-2:] += 0.5  # both log-stds
    forward, backward = stats.surrogate(moved, "old_new")[1], stats.surrogate(moved, "new_old")[1]
    assert forward == pytest.approx(policy.kl(w, moved, obs).mean().item(), rel=1e-12)
    assert backward == pytest.approx(policy.kl(moved, w, obs).mean().item(), rel=1e-12)
    assert abs(forward - backward) > 0.1 * forward
    env.close()


class Bare:
    """A vector of one's own without `scores`: 2 sub-environments, reward 1 a step, no end."""

    num_envs = 2

    def reset(self, seeds):
        return torch.zeros(2, 4, dtype=f64)

    def transition(self, actions):
        never = torch.zeros(2, dtype=torch.bool)
        return torch.zeros(2, 4, dtype=f64), torch.ones(2, dtype=f64), never, never


def test_a_vector_without_scores_reports_its_rewards_as_its_own():
    policy = small_policy(0, n_obs=4)
    batch, carry = collect(Bare(), policy, policy.initial(), 5, 3)
    assert torch.equal(batch.scores, batch.rewards) and carry.sums.tolist() == [3.0, 3.0]
