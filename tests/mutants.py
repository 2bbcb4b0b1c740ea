"""Mutation testing (issue 9): each formula swapped for its nearest neighbour must fail a test.

    python -m tests.mutants [--only NAME ...] [--own-tests-only] [--out docs/results/mutants.md]
                                                                                 (`make mutants`)

Each mutant replaces one exact snippet of one file (the snippet must occur once: a mutant that no
longer applies is reported as such, not silently skipped) in a copy of the tracked files, and runs
the tests named beside it there; the mutant is killed if they fail. One that they miss then meets
the whole fast suite (unless --own-tests-only), so the kill rate is the suite's. The table says
which tests killed each mutant and which survived (a survivor is a formula no test pins down).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


# Algorithm 1 written out against the kernel's traces, on games that fill every buffer
TRACES_TEST = "tests/test_tetris.py::test_long_games_and_resets_equal_algorithm_1"

MUTANTS = (
    Mutant("approximate Newton preconditioned by H2, not -H2 (the safeguard divides by magnitudes)",
           "pgn/directions/approximate_newton.py",
           "safeguarded_solve(-stats.h2, stats.gradient, floor)",
           "safeguarded_solve(stats.h2, stats.gradient, floor)",
           ("tests/test_directions.py",)),
    Mutant("diagonal approximate Newton divided by D2, not -D2",
           "pgn/directions/diagonal_newton.py",
           "safeguarded_divide(-stats.d2, stats.gradient, floor)",
           "safeguarded_divide(stats.d2, stats.gradient, floor)",
           ("tests/test_directions.py",)),
    Mutant("Dellacherie's wells: each well cell counts 1, without the empty cells below it",
           "pgn/envs/tetris/kernel.py",
           "                wells += 1 + empty_below\n",
           "                wells += 1 + min(empty_below, 0)\n",
           ("tests/test_dellacherie.py",)),
    Mutant("Dellacherie's column transitions without the empty space above the board",
           "pgn/envs/tetris/board.py",
           "after[:, c], [False]]",
           "after[:, c]]",
           ("tests/test_dellacherie.py",)),
    Mutant("Dellacherie's eroded cells: lines x 4, not x the piece's cells cleared",
           "pgn/envs/tetris/board.py",
           "eroded = int(full.sum() * piece[full].sum())",
           "eroded = int(full.sum() * 4)",
           ("tests/test_dellacherie.py",)),
    Mutant("natural gradient preconditioned by -H2, not the Fisher", "pgn/directions/natural.py",
           "safeguarded_solve(stats.fisher, stats.gradient, floor)",
           "safeguarded_solve(-stats.h2, stats.gradient, floor)",
           ("tests/test_directions.py",)),
    Mutant("approximate Newton preconditioned by the Fisher, not -H2",
           "pgn/directions/approximate_newton.py",
           "safeguarded_solve(-stats.h2, stats.gradient, floor)",
           "safeguarded_solve(stats.fisher, stats.gradient, floor)",
           ("tests/test_directions.py",)),
    Mutant("diagonal approximate Newton on diag(Fisher), not D2",
           "pgn/directions/diagonal_newton.py",
           "safeguarded_divide(-stats.d2, stats.gradient, floor)",
           "safeguarded_divide(stats.fisher.diagonal(), stats.gradient, floor)",
           ("tests/test_directions.py",)),
    Mutant("forward sampling: total reward instead of reward-to-go", "pgn/estimators/forward.py",
           "to_go = r.flip(1).cumsum(1).flip(1)  # (N, H)",
           "to_go = r.sum(1, keepdim=True).expand_as(r)  # (N, H)",
           ("tests/test_forward.py",)),
    Mutant("forward sampling: undiscounted Fisher", "pgn/estimators/forward.py",
           'per["fisher"].append(torch.einsum("t,ntij->nij", discount, fisher))',
           'per["fisher"].append(torch.einsum("t,ntij->nij", torch.ones_like(discount), fisher))',
           ("tests/test_forward.py",)),
    Mutant("episodes: total reward instead of reward-to-go", "pgn/estimators/episodes.py",
           "to_go = r.flip(1).cumsum(1).flip(1)", "to_go = r.sum(1, keepdim=True).expand_as(r)",
           ("tests/test_gymnasium.py",)),
    Mutant("exact tabular H2 weighted by the occupancy alone (the Fisher)",
           "pgn/estimators/exact_tabular.py",
           'h2 = -torch.einsum("s,sij->ij", d * (pi * Q).sum(1), state_fisher)',
           'h2 = -torch.einsum("s,sij->ij", d, state_fisher)',
           ("tests/test_exact_tabular.py",)),
    Mutant("arm adjoint: dr/dC without its 1/2", "pgn/estimators/gaussian_kernel.py",
           "0.5 * r[t, lane] * (u[t, i, lane] * u[t, j, lane] - G[t, i, j, lane])",
           "1.0 * r[t, lane] * (u[t, i, lane] * u[t, j, lane] - G[t, i, j, lane])",
           ("tests/test_exact_gaussian.py",)),
    Mutant("approximate Newton by CG on Fisher products, not H2's",
           "pgn/directions/approximate_newton_cg.py",
           'h2 = stats.operator(CURVATURE[curvature], "approximate_newton_cg")',
           'h2 = (lambda g: lambda v: -g(v))(stats.operator("fisher", "approximate_newton_cg"))',
           ("tests/test_conjugate_gradient.py",)),
    Mutant("episodes: undiscounted Fisher weights", "pgn/estimators/episodes.py",
           "return r, mask * to_go / N, mask * discount / N",
           "return r, mask * to_go / N, mask / N",
           ("tests/test_gymnasium.py",)),
    Mutant("natural gradient by CG on -H2 products, not the Fisher's",
           "pgn/directions/natural_cg.py",
           'fisher = stats.operator("fisher", "natural_cg")',
           'fisher = (lambda h: lambda v: -h(v))(stats.operator("h2", "natural_cg"))',
           ("tests/test_conjugate_gradient.py",)),
    Mutant("patience counts each single rise, not the rise since the anchor",
           "pgn/trainer/stopping.py",
           "anchor = stats.objective.item() if anchor is None else anchor",
           "anchor = stats.objective.item()",
           ("tests/test_arm_protocol.py",)),
    Mutant("strong Wolfe: curvature condition without the absolute value",
           "pgn/steps/line_search.py",
           'if abs(slope) <= -self.c2 * g0:\n                return alpha, value, "wolfe"',
           'if slope <= -self.c2 * g0:\n                return alpha, value, "wolfe"',
           ("tests/test_steps.py",)),
    Mutant("Holm's correction as Bonferroni", "pgn/experiments/paired.py",
           "scaled = np.minimum(1.0, (len(p) - np.arange(len(p))) * p[order])",
           "scaled = np.minimum(1.0, len(p) * p[order])",
           ("tests/test_paired.py",)),
    Mutant("patience stops one iteration late", "pgn/trainer/stopping.py",
           "impatient = cfg.patience is not None and flat >= cfg.patience",
           "impatient = cfg.patience is not None and flat > cfg.patience",
           ("tests/test_arm_protocol.py",)),
    Mutant("KL radius without the 2 of KL ~ alpha^2 p^T G p / 2", "pgn/steps/kl_radius.py",
           "return Step((2 * self.max_kl / curvature) ** 0.5",
           "return Step((self.max_kl / curvature) ** 0.5",
           ("tests/test_kl_radius.py",)),
    Mutant("CG damping absolute, not relative to the curvature along grad U", "pgn/core/linalg.py",
           "lam = max(damping * (p @ Ap).item() / squared, 0.0)",
           "lam = max(damping, 0.0)",
           ("tests/test_conjugate_gradient.py",)),
    Mutant("tetris_directions chooses alpha on the held-out half",
           "pgn/experiments/tetris_directions.py",
           "best = int(np.argmax([choice for choice, _ in scores]))",
           "best = int(np.argmax([held for _, held in scores]))",
           ("tests/test_tetris_directions.py",)),
    Mutant("sample size at a one-sided critical value", "pgn/experiments/paired.py",
           "critical = stats.t.ppf(1 - alpha / 2, n - 1)",
           "critical = stats.t.ppf(1 - alpha, n - 1)",
           ("tests/test_paired.py",)),
    Mutant("a target's attainability at the normal quantile, not Student's t",
           "pgn/experiments/paired.py",
           "critical = stats.t.ppf(0.5 + level / 2, n - 1)\n    return float(stats.nct",
           "critical = stats.norm.ppf(0.5 + level / 2)\n    return float(stats.nct",
           ("tests/test_paired.py",)),
    Mutant("a target's attainability with the noncentrality of one pair, not of n",
           "pgn/experiments/paired.py",
           "-margin * n**0.5 / sd",
           "-margin / sd",
           ("tests/test_paired.py",)),
    Mutant("tetris_claim scores iteration k with the policy after it",
           "pgn/experiments/tetris_claim.py",
           'lines = [r["objective/estimate"] for r in rows[1:]]',
           'lines = [r["objective/estimate"] for r in rows[2:]]',
           ("tests/test_tetris_claim.py",)),
    Mutant("tetris_claim's replication pools every repetition",
           "pgn/experiments/tetris_claim.py",
           "if r >= since)", "if r >= 0)",
           ("tests/test_tetris_claim.py",)),
    Mutant("verdict_mean blind to the sign of the mean", "pgn/experiments/paired.py",
           "if adjusted_p < level and mean > 0:", "if adjusted_p < level:",
           ("tests/test_tetris_claim.py",)),
    Mutant("a paired family counts inf - inf as a loss, not a tie", "pgn/experiments/paired.py",
           "differences = np.where(np.isnan(a - b), 0.0, a - b)",
           "differences = np.where(np.isnan(a - b), -np.inf, a - b)",
           ("tests/test_paired.py",)),
    Mutant("a pre-registered paired-t family without Holm's correction",
           "pgn/experiments/paired_family.py",
           "adjusted = holm([t.p for t in tests.values()])",
           "adjusted = [t.p for t in tests.values()]",
           ("tests/test_paired_family.py",)),
    Mutant("a pre-registered paired-t family's differences other - reference",
           "pgn/experiments/paired_family.py",
           "return {m: ref - np.array([final[(m, s)] for s in plan[\"seeds\"]])",
           "return {m: np.array([final[(m, s)] for s in plan[\"seeds\"]]) - ref",
           ("tests/test_paired_family.py",)),
    Mutant("the sign test ignores its resolution (rounding counts as a win)",
           "pgn/experiments/paired.py",
           "int((a < b - resolution).sum()), int((a > b + resolution).sum())",
           "int((a < b).sum()), int((a > b).sum())",
           ("tests/test_paired.py",)),
    Mutant("Tetris traces: Delta2 without the s s^T terms of H1' (Cov taken as G, not G - s s^T)",
           "pgn/estimators/tetris_traces.py",
           "    _add(sum_h2, 1.0, sum_h1)\n", "",
           (TRACES_TEST,)),
    Mutant("Tetris traces: H1' weighted by the segment's total reward, not the reward to go",
           "pgn/estimators/tetris_traces.py",
           "    _add(sum_h1, -1.0, weighted_outer)\n", "",
           (TRACES_TEST,)),
    Mutant("Tetris traces: the Fisher and H2 swapped", "pgn/estimators/tetris_traces.py",
           "_symmetric(h2, sum_h2)\n    _symmetric(fisher, sum_fisher)",
           "_symmetric(h2, sum_fisher)\n    _symmetric(fisher, sum_h2)",
           (TRACES_TEST,)),
    Mutant("every iteration reuses the first iteration's seed", "pgn/trainer/loop.py",
           "seeds = [int(run.direction_seeds[k - 1]) for run in runs]",
           "seeds = [int(run.direction_seeds[0]) for run in runs]",
           ("tests/test_train.py",)),
    Mutant("GAE: a truncation taken as a termination (no bootstrap)",
           "pgn/estimators/advantages.py", "alive = (~terminated).to(rewards.dtype)",
           "alive = (~(terminated | truncated)).to(rewards.dtype)",
           ("tests/test_step_batches.py",)),
    Mutant("GAE without its lambda", "pgn/estimators/advantages.py",
           "delta + gamma * lam * goes_on[:, t] * running",
           "delta + gamma * goes_on[:, t] * running", ("tests/test_step_batches.py",)),
    Mutant("q_shift weights not shifted (Q-hat itself)", "pgn/estimators/step_batches.py",
           "curvature = mask * (R - R[batch.valid].min())", "curvature = mask * R",
           ("tests/test_step_batches.py",)),
    Mutant("the step estimator's Fisher summed over states, not their mean",
           "pgn/estimators/step_batches.py", '"fisher": rho / M', '"fisher": rho',
           ("tests/test_step_batches.py",)),
    Mutant("the surrogate's KL summed over states, not their mean",
           "pgn/policies/torch_policy.py", "self.kl(params, other, obs).mean().item()",
           "self.kl(params, other, obs).sum().item()", ("tests/test_step_batches.py",)),
    Mutant("the trust region accepts a step whose exact KL exceeds the radius",
           "pgn/steps/trust_region.py", "if kl <= self.max_kl and gain > 0:", "if gain > 0:",
           ("tests/test_step_batches.py",)),
    Mutant("the trust region accepts a step that does not improve the surrogate",
           "pgn/steps/trust_region.py", "if kl <= self.max_kl and gain > 0:",
           "if kl <= self.max_kl:", ("tests/test_step_batches.py",)),
    Mutant("H2's Gauss-Newton part with the head's Fisher for its Hessian",
           "pgn/policies/torch_policy.py",
           "heads = vmap(torch.func.hessian(self._log_likelihood))(out.detach(), actions)",
           "heads = -vmap(self._head_fisher)(out.detach())",
           ("tests/test_gauss_newton_network.py",)),
    Mutant("exact H2 weighted by Q + 1, a constant shift of Q",
           "pgn/estimators/exact_tabular.py",
           "h2 = -torch.einsum(\"s,sij->ij\", d * (pi * Q).sum(1), state_fisher)",
           "h2 = -torch.einsum(\"s,sij->ij\", d * (pi * Q).sum(1) + d, state_fisher)",
           ("tests/test_exact_tabular.py",)),
    Mutant("a resume counts the keys of other components that a checkpoint recorded",
           "pgn/trainer/run_dir.py", "if k in now or not k.startswith((\"optimiser.\", \"step.\"))",
           "if k in now or k not in now", ("tests/test_lanes.py",)),
    Mutant("the standard error as the standard deviation (no 1 / sqrt(n))",
           "pgn/core/standard_error.py", "x.std(axis, ddof=1) / n**0.5", "x.std(axis, ddof=1)",
           ("tests/test_steps.py", "tests/test_standard_error.py")),
    Mutant("the standard error with the population's n, not n - 1",
           "pgn/core/standard_error.py", "x.std(axis, ddof=1) / n**0.5",
           "x.std(axis, ddof=0) / n**0.5", ("tests/test_standard_error.py",)),
    Mutant("the step tolerance takes the best score's step, not the smallest near it",
           "pgn/steps/step_set.py", "chosen = min(near, key=lambda i: self.candidates[i])",
           "chosen = max(near, key=lambda i: results[i].score)", ("tests/test_steps.py",)),
    # the verdict path of the claims report (issue 24, item 8)
    Mutant("the verdict rule supports without significance", "pgn/experiments/paired.py",
           "if adjusted_p < level and test.wins > test.losses:", "if test.wins > test.losses:",
           ("tests/test_claims.py",)),
    Mutant("'not testable' from the one-sided smallest p", "pgn/experiments/paired.py",
           "return min(1.0, 2.0 * 0.5**untied)", "return min(1.0, 0.5**untied)",
           ("tests/test_claims.py",)),
    Mutant("the median interval one order statistic too narrow", "pgn/experiments/paired.py",
           "median, float(d[k - 1]), float(d[n - k]), 1 - 2 * stats.binom.cdf(k - 1, n, 0.5)",
           "median, float(d[k]), float(d[n - k - 1]), 1 - 2 * stats.binom.cdf(k - 1, n, 0.5)",
           ("tests/test_paired.py",)),
    Mutant("time to target: a censored run read as reached at the budget",
           "pgn/experiments/claim_rows.py",
           "m = ttt.kaplan_meier_median(times, [r[key] is not None for r in records])",
           "m = ttt.kaplan_meier_median(times, [True for r in records])",
           ("tests/test_claims.py",)),
    Mutant("the Kaplan-Meier median's interval ends swapped", "pgn/experiments/time_to_target.py",
           "first(sf.probabilities), first(band.low.probabilities), first(band.high.probabilities)",
           "first(sf.probabilities), first(band.high.probabilities), first(band.low.probabilities)",
           ("tests/test_time_to_target.py",)),
    Mutant("Clopper-Pearson at a one-sided tail", "pgn/experiments/time_to_target.py",
           "tail = (1 - level) / 2", "tail = 1 - level", ("tests/test_time_to_target.py",)),
    Mutant("a family's tie tolerance ignored", "pgn/experiments/claim_rows.py",
           'higher=not lower, resolution=spec["tie"]', "higher=not lower, resolution=0.0",
           ("tests/test_claims.py",)),
    Mutant("a family's pair compared the wrong way round", "pgn/experiments/claim_rows.py",
           "found.append(((a, b), va, vb))", "found.append(((a, b), vb, va))",
           ("tests/test_claims.py",)),
    Mutant("time to target judged higher-is-better", "pgn/experiments/claim_rows.py",
           'higher=not lower, resolution=spec["tie"]', 'higher=True, resolution=spec["tie"]',
           ("tests/test_claims.py",)),
    Mutant("the natural-step rule supports an interval that merely holds 1",
           "pgn/experiments/claim_checks.py",
           "if increased == count and low <= interval.low and interval.high <= top:",
           "if increased == count and interval.low <= 1 <= interval.high:",
           ("tests/test_claims.py",)),
    Mutant("the mean per-state KL weighted as the episodic Fisher", "pgn/estimators/episodes.py",
           "fisher_vector_product(params, obs, uniform, v)",
           "fisher_vector_product(params, obs, f, v)",
           ("tests/test_kl_radius.py",)),
    Mutant("step.kl=states reads the Fisher", "pgn/steps/kl_radius.py",
           'KLS = {"states": "kl", "fisher": "fisher"}',
           'KLS = {"states": "fisher", "fisher": "fisher"}',
           ("tests/test_kl_radius.py",)),
    Mutant("the probability of improvement the wrong way round", "pgn/experiments/aggregate.py",
           "pairs = {m: [normalised[ref], normalised[m]]",
           "pairs = {m: [normalised[m], normalised[ref]]",
           ("tests/test_aggregate.py",)),
    Mutant("a TRPO target read off a 90% interval", "pgn/experiments/aggregate.py",
           'paired_t(d), plan["targets"][env_id]', 'paired_t(d, 0.90), plan["targets"][env_id]',
           ("tests/test_aggregate.py",)),
    Mutant("the max_kl rule ranks the lowest return first", "pgn/experiments/max_kl.py",
           "ranks[(env_id, direction)] = rankdata(-np.array(means))",
           "ranks[(env_id, direction)] = rankdata(np.array(means))",
           ("tests/test_max_kl.py",)),
    Mutant("the late window ends at the budget (the iteration past it dropped)",
           "pgn/experiments/learning_at_budget.py",
           "WINDOWS = ((0.6, 0.8), (0.8, None))", "WINDOWS = ((0.6, 0.8), (0.8, 1.0))",
           ("tests/test_compare.py",)),
    Mutant("the late rise taken the wrong way round", "pgn/experiments/learning_at_budget.py",
           "mean_and_stderr(late[:, 1] - late[:, 0])", "mean_and_stderr(late[:, 0] - late[:, 1])",
           ("tests/test_compare.py",)),
    Mutant("a batch's returns without the rewards its episodes gathered before it",
           "pgn/estimators/step_batches.py",
           "if start > 0 else -self.before[n]", "if start > 0 else 0.0",
           ("tests/test_episode_stream.py",)),
    Mutant("an episode's running sum not reset at its end (the next one inherits it)",
           "pgn/estimators/step_batches.py",
           "sums = torch.where(valid, sums + reward, 0.0)", "sums = sums + reward",
           ("tests/test_episode_stream.py",)),
    Mutant("continued episodes restart: the stream forgets where the last batch stopped",
           "pgn/estimators/episode_stream.py",
           "            self.carry = carry\n", "            self.carry = None\n",
           ("tests/test_episode_stream.py",)),
    Mutant("a restored simulator keeps a fresh random generator (its resets differ)",
           "pgn/envs/simulator_state.py",
           'env.unwrapped.np_random.bit_generator.state = state["rng"]',
           'env.unwrapped.np_random.bit_generator.state',
           ("tests/test_episode_stream.py",)),
    Mutant("a restored MuJoCo simulator without MjData's derived arrays (Ant reads them)",
           "pgn/envs/simulator_state.py",
           "        getattr(data, name)[...] = _decode(value)\n",
           "        getattr(data, name)[...] = getattr(data, name)\n",
           ("tests/test_episode_stream.py",)),
    Mutant("a shadow's metric cosine in the Euclidean inner product, not the rule's metric",
           "pgn/trainer/shadow.py", "mp, mq = metric(p), metric(v)", "mp, mq = p, v",
           ("tests/test_shadow.py",)),
    Mutant("a shadow's first-order gain without its step size", "pgn/trainer/shadow.py",
           'key + "gain_linear": step.size * q.slope', 'key + "gain_linear": q.slope',
           ("tests/test_shadow.py",)),
    Mutant("on natural gradient's path, its own gains read as approximate Newton's",
           "pgn/experiments/same_batch.py",
           "g_an, g_nat = (own, shadow) if ours else (shadow, own)",
           "g_an, g_nat = (own, shadow)", ("tests/test_same_batch.py",)),
    Mutant("a zero step credited with its last trial's surrogate", "pgn/experiments/same_batch.py",
           'r["step/surrogate_gain"] if r["step/size"] > 0 else 0.0', 'r["step/surrogate_gain"]',
           ("tests/test_same_batch.py",)),
    Mutant("CG damped relatively where the absolute damping is asked for", "pgn/core/linalg.py",
           "lam = 0.0 if relative else damping", "lam = 0.0",
           ("tests/test_conjugate_gradient.py", "tests/test_trpo_parity.py")),
    Mutant("CG's absolute residual rule read as the relative one", "pgn/core/linalg.py",
           "else (lambda rr: rr < tolerance)", "else (lambda rr: rr**0.5 <= tolerance * scale)",
           ("tests/test_conjugate_gradient.py",)),
    Mutant("the trust region's first trial sized without the damping", "pgn/steps/kl_radius.py",
           "+ self.damping * (p @ p).item()", "+ 0.0 * (p @ p).item()",
           ("tests/test_step_batches.py", "tests/test_trpo_parity.py")),
    Mutant("a trial whose KL equals max_kl accepted (TRPO's test is strict)",
           "pgn/steps/trust_region.py", "if kl < self.max_kl and gain > 0:",
           "if kl <= self.max_kl and gain > 0:", ("tests/test_step_batches.py",)),
    Mutant("the KL taken as KL(old || new) whatever the order asked",
           "pgn/policies/torch_policy.py",
           'pair = (params, other) if order == "old_new" else (other, params)',
           "pair = (params, other)", ("tests/test_step_batches.py",)),
    Mutant("a Gaussian's KL summed over its action dimensions under action_kl=mean",
           "pgn/estimators/step_batches.py",
           'return 1.0 / self.policy.n_actions if gaussian and self.action_kl == "mean" else 1.0',
           "return 1.0", ("tests/test_step_batches.py", "tests/test_trpo_parity.py")),
    Mutant("H2 not divided by its mean weight under h2_scale=mean",
           "pgn/estimators/step_batches.py",
           "h = h * (per / spread)", "h = h * per", ("tests/test_step_batches.py",)),
    Mutant("advantages centred but not scaled by their spread", "pgn/estimators/step_batches.py",
           "normalised = mask * (A - mean) / (spread.sqrt() + 1e-8)",
           "normalised = mask * (A - mean)", ("tests/test_trpo_parity.py",)),
    Mutant("the running variance without its between-batch term", "pgn/envs/normalization.py",
           "delta**2 * self.count * n / total", "delta**2 * n / total",
           ("tests/test_normalization.py",)),
    Mutant("evaluation updating the normalisation's moments", "pgn/envs/normalization.py",
           "        if self.training:\n", "        if True:\n", ("tests/test_normalization.py",)),
    Mutant("an ended episode's last observation taken into the moments",
           "pgn/envs/normalization.py", "return self._observe(observation, ~ended)",
           "return self._observe(observation, ended | ~ended)", ("tests/test_normalization.py",)),
    Mutant("TOST on the 95% interval, not the 90% one", "pgn/experiments/margins.py",
           "t = paired_t(differences, 1 - 2 * alpha)", "t = paired_t(differences, 1 - alpha)",
           ("tests/test_margins.py",)),
    Mutant("the zoo's line-search iterations taken as backtracks", "pgn/experiments/zoo.py",
           'value = settings[name] - 1 if name == "line_search_max_iter" else settings[name]',
           "value = settings[name]", ("tests/test_zoo.py",)),
    Mutant("ApproximateNewton's conjugate gradient handed TRPO's own product",
           "pgn/sb3/approximate_newton.py",
           "direction = original(counted, b, max_iter=max_iter, residual_tol=residual_tol)",
           "direction = original(kl_product, b, max_iter=max_iter, residual_tol=residual_tol)",
           ("tests/test_sb3.py",)),
)  # fmt: skip


def tracked_copy(destination: Path) -> None:
    """The tracked files of the checkout (git ls-files) copied to destination."""
    files = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    for name in files:
        source, target = ROOT / name, destination / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_symlink():  # pgn/conf -> ../conf: kept a link
            target.symlink_to(os.readlink(source))
        else:
            shutil.copy2(source, target)


def passes(tests: tuple[str, ...], copy: Path) -> bool:
    """Do these tests pass in the copy?"""
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
        cwd=copy,
        capture_output=True,
        env={**os.environ, "PYTHONPATH": str(copy)},
    )
    return done.returncode == 0


def run(mutant: Mutant, copy: Path, whole: bool) -> tuple[str, float]:
    """'killed', 'killed by the whole suite' (its own tests passed, the fast suite did not),
    'survived' or 'not applicable' (the snippet is not there exactly once). The whole fast suite
    runs only when `whole` and the mutant's own tests passed: a kill by them is a kill by it."""
    path = copy / mutant.path
    original = path.read_text()
    if original.count(mutant.old) != 1:
        return "not applicable", 0.0
    path.write_text(original.replace(mutant.old, mutant.new))
    begun = time.perf_counter()
    try:
        outcome = "killed" if not passes(mutant.tests, copy) else "survived"
        if outcome == "survived" and whole and not passes(("tests",), copy):
            outcome = "killed by the whole suite"
    finally:
        path.write_text(original)
    return outcome, time.perf_counter() - begun


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", help="mutants whose name contains one of these")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "mutants.md")
    parser.add_argument(
        "--own-tests-only", action="store_true", help="not the whole fast suite for survivors"
    )
    args = parser.parse_args(argv)
    chosen = [m for m in MUTANTS if not args.only or any(o in m.name for o in args.only)]
    rows, survivors = [], 0
    with tempfile.TemporaryDirectory() as scratch:
        tracked_copy(Path(scratch))
        for tests in sorted({m.tests for m in chosen}):  # a kill must be the mutant's doing
            if not passes(tests, Path(scratch)):
                raise SystemExit(f"mutants: {' '.join(tests)} fail without any mutant")
        for mutant in chosen:
            outcome, seconds = run(mutant, Path(scratch), not args.own_tests_only)
            survivors += not outcome.startswith("killed")
            rows.append(
                f"| {mutant.name} | `{mutant.path}` | {', '.join(mutant.tests)} | {outcome} "
                f"| {seconds:.0f} s |"
            )
            print(rows[-1], flush=True)
    against = (
        " by their own tests" if args.own_tests_only
        else " (a mutant its own tests miss meets the whole fast suite: `pytest tests`)"
    )  # fmt: skip
    table = "\n".join(
        ["| mutant | file | tests run | outcome | time |", "|---|---|---|---|---|", *rows]
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        "# Mutants: each formula swapped for its nearest neighbour\n\n"
        f"Written by `python -m tests.mutants` (`make mutants`): {len(rows) - survivors} of "
        f"{len(rows)} killed{against}.\n\n{table}\n"
    )
    return 1 if survivors else 0


if __name__ == "__main__":
    raise SystemExit(main())
