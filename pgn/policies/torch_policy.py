"""Any torch.nn.Module as a policy on a flat parameter vector (issue 10).

TorchPolicy(module, head) reads the module's parameters through
`torch.func.functional_call`, so a policy is still a pure function of a flat vector w (d,):
    head "categorical"  module(obs) -> logits (n_actions,);  a ~ Categorical(softmax(logits))
    head "gaussian"     module(obs) -> mean (n_a,), with log_std
                        "state_independent": n_a extra parameters at the end of w (init 0)
                        "learned": the module outputs (mean, log_std) as 2 n_a values
Derivatives (torch.func): per-sample scores by vmap(grad) (Policy.scores); the Hessian-vector
product of the weighted log-likelihood Q(w, w_k) = sum_n c_n log pi(a_n|s_n; w), whose Hessian
at w_k is H2 (eq. (9); paper-notes 4.6b), by jvp(grad) (forward over reverse), and the
Fisher-vector product
sum_n c_n J_n^T F_n J_n v with J_n the Jacobian of the head's inputs and F_n the head's Fisher in
closed form (a jvp, then a vjp). Neither product forms a d x d matrix, so memory grows linearly
in d; `hessians` and `fisher` give the dense (N, d, d) ones for small networks and tests.
An observation is a tensor of the module's input shape; a batch stacks them on a leading axis N.
"""

from __future__ import annotations

import math

import torch
from torch.func import functional_call, grad, jvp, vjp, vmap

from pgn.policies.policy import Policy

HEADS = ("categorical", "gaussian")
LOG_STDS = ("state_independent", "learned")


class TorchPolicy(Policy):
    def __init__(
        self,
        module: torch.nn.Module,
        head: str,
        n_actions: int,
        log_std: str = "state_independent",
    ):
        if head not in HEADS:
            raise ValueError(f"TorchPolicy: head must be one of {HEADS}, got {head!r}")
        if log_std not in LOG_STDS:
            raise ValueError(f"TorchPolicy: log_std must be one of {LOG_STDS}, got {log_std!r}")
        if n_actions < 1:
            raise ValueError(f"TorchPolicy: n_actions must be >= 1, got {n_actions}")
        self.module, self.head, self.n_actions, self.log_std = module, head, n_actions, log_std
        self._names = [name for name, _ in module.named_parameters()]
        self._shapes = [p.shape for _, p in module.named_parameters()]
        self._sizes = [p.numel() for _, p in module.named_parameters()]
        self._extra = n_actions if head == "gaussian" and log_std == "state_independent" else 0
        self.n_params = sum(self._sizes) + self._extra

    def initial(self) -> torch.Tensor:
        """The module's current parameters as w (d,), float64 (log-stds 0)."""
        flat = [p.detach().reshape(-1).to(torch.float64) for p in self.module.parameters()]
        return torch.cat([*flat, torch.zeros(self._extra, dtype=torch.float64)])

    def _outputs(self, params: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        """The head's inputs for a batch obs (N, ...): (N, n_out), n_out = n_actions (logits or
        means; then state-independent log-stds appended) or 2 n_actions (learned)."""
        weights = params[: params.shape[0] - self._extra] if self._extra else params
        pieces = torch.split(weights, self._sizes)
        named = {n: p.reshape(s) for n, p, s in zip(self._names, pieces, self._shapes, strict=True)}
        out = functional_call(self.module, named, (obs,))
        learned = self.log_std == "learned" and self.head == "gaussian"
        expected = 2 * self.n_actions if learned else self.n_actions
        if out.shape[-1] != expected:
            raise ValueError(
                f"TorchPolicy: the module outputs {out.shape[-1]} values per observation; the "
                f"{self.head} head with n_actions={self.n_actions} and log_std={self.log_std!r} "
                f"needs {expected}"
            )
        if self._extra:
            log_std = params[-self._extra :].expand(*out.shape[:-1], self._extra)
            out = torch.cat([out, log_std], -1)
        return out

    def _log_likelihood(self, out: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """log pi(a) from one observation's head inputs out (n_out,): ()."""
        if self.head == "categorical":
            return torch.log_softmax(out, -1).gather(0, action.long().reshape(1))[0]
        mean, log_std = out[: self.n_actions], out[self.n_actions :]
        residual = (action - mean) * torch.exp(-log_std)
        return (
            -0.5 * (residual @ residual)
            - log_std.sum()
            - 0.5 * self.n_actions * math.log(2 * math.pi)
        )

    def log_prob(self, params, obs, action):
        return self._log_likelihood(self._outputs(params, obs[None])[0], action)

    def sample(self, params, obs, generator):
        out = self._outputs(params, obs).detach()
        if self.head == "categorical":
            probabilities = torch.softmax(out, -1)
            return torch.multinomial(probabilities, 1, generator=generator).squeeze(-1)
        mean, log_std = out[:, : self.n_actions], out[:, self.n_actions :]
        noise = torch.randn(mean.shape, generator=generator, dtype=mean.dtype)
        return mean + torch.exp(log_std) * noise

    def _head_fisher(self, out: torch.Tensor) -> torch.Tensor:
        """The head's Fisher in its inputs, E_a[d log pi d log pi^T] for one observation:
        (n_out, n_out). Categorical: diag(p) - p p^T; Gaussian: diag(exp(-2 log_std)) for the
        means and 2 I for the log-stds."""
        if self.head == "categorical":
            p = torch.softmax(out, -1)
            return torch.diag(p) - p[:, None] * p[None, :]
        precision = torch.exp(-2 * out[self.n_actions :])
        return torch.diag(torch.cat([precision, torch.full_like(precision, 2.0)]))

    def fisher(self, params, obs):
        """(N, d, d), dense: J^T F J per observation."""
        jacobian = vmap(
            torch.func.jacrev(lambda w, o: self._outputs(w, o[None])[0]), in_dims=(None, 0)
        )(params, obs)  # (N, n_out, d)
        heads = vmap(self._head_fisher)(self._outputs(params, obs).detach())  # (N, n_out, n_out)
        return jacobian.transpose(1, 2) @ heads @ jacobian

    def fisher_vector_product(self, params, obs, weights, vector) -> torch.Tensor:
        """sum_n weights_n G_n v without forming G: (d,). obs (N, ...), weights (N,)."""
        outputs = lambda w: self._outputs(w, obs)  # noqa: E731
        out, tangent = jvp(outputs, (params,), (vector,))  # J v: (N, n_out)
        heads = vmap(self._head_fisher)(out.detach())
        weighted = weights[:, None] * (heads @ tangent[:, :, None])[:, :, 0]
        _, pull = vjp(outputs, params)
        return pull(weighted)[0]

    def weighted_log_likelihood(self, params, obs, actions, weights) -> torch.Tensor:
        """Q(w) = sum_n weights_n log pi(a_n|s_n; w) for obs (N, ...), actions (N, ...), weights
        (N,): ()."""
        logs = vmap(self._log_likelihood)(self._outputs(params, obs), actions)
        return (weights * logs).sum()

    def log_probs(self, params, obs, actions) -> torch.Tensor:
        """log pi(a_n|s_n; w) for obs (N, ...), actions (N, ...): (N,)."""
        return vmap(self._log_likelihood)(self._outputs(params, obs), actions)

    def kl(self, params, other, obs) -> torch.Tensor:
        """KL(pi_params(.|s_n) || pi_other(.|s_n)) in closed form for obs (N, ...): (N,).
        Categorical: sum_a p (log p - log q); Gaussian: sum_i log(s'_i / s_i) + (s_i^2 + (m_i -
        m'_i)^2) / (2 s'_i^2) - 1/2."""
        out, new = self._outputs(params, obs), self._outputs(other, obs)
        if self.head == "categorical":
            log_p, log_q = torch.log_softmax(out, -1), torch.log_softmax(new, -1)
            return (log_p.exp() * (log_p - log_q)).sum(-1)
        k = self.n_actions
        mean, log_std, mean_q, log_std_q = out[:, :k], out[:, k:], new[:, :k], new[:, k:]
        ratio = torch.exp(2 * (log_std - log_std_q))
        shift = (mean - mean_q) ** 2 * torch.exp(-2 * log_std_q)
        return (log_std_q - log_std + 0.5 * (ratio + shift) - 0.5).sum(-1)

    def surrogate(self, params, obs, actions, weights, kl_scale: float = 1.0):
        """(w', order="old_new") -> (sum_n weights_n (pi(a_n|s_n; w') / pi(a_n|s_n; w) - 1),
        mean_n KL(pi_w(.|s_n) || pi_w'(.|s_n))): the importance-weighted surrogate's change from
        w and TRPO's mean per-state KL, on these samples (Statistics.surrogate), as floats;
        order="new_old" takes KL(pi_w' || pi_w), the order sb3-contrib's TRPO checks; the KL is
        multiplied by kl_scale."""
        old = self.log_probs(params, obs, actions).detach()

        def at(other, order="old_new"):
            ratio = torch.exp(self.log_probs(other, obs, actions) - old)
            pair = (params, other) if order == "old_new" else (other, params)
            kl = kl_scale * self.kl(*pair, obs).mean()
            return (weights * (ratio - 1)).sum().item(), kl.item()

        return at

    def likelihood_gn_product(self, params, obs, actions, weights, vector) -> torch.Tensor:
        """H2_GN v = sum_n weights_n J_n^T (grad^2_z log pi(a_n | z_n)) J_n v, the Gauss-Newton
        part of H2 (z the head's inputs, J_n = dz_n/dw): a jvp, the head's Hessian per sample,
        a vjp; no d x d matrix. H2 - H2_GN is the network's term, sum_n weights_n sum_k
        (d log pi / dz_k) grad^2 z_k, which vanishes for a policy linear in w. For weights >= 0,
        -H2_GN is positive semidefinite whatever the network where the head is log-concave in
        z: the categorical head (grad^2_z log pi = -(diag p - p p^T), so H2_GN is minus the
        weights' Fisher product), and the Gaussian head in its means. A Gaussian's log pi is not
        concave in (mean, log std) jointly (their 2 x 2 block has determinant -2 r^2 / s^4, r =
        a - mean), so along the log-stds -H2_GN can be indefinite, and CG stops there as it does
        for the full H2. (d,)."""
        outputs = lambda w: self._outputs(w, obs)  # noqa: E731
        out, tangent = jvp(outputs, (params,), (vector,))  # J v: (N, n_out)
        heads = vmap(torch.func.hessian(self._log_likelihood))(out.detach(), actions)
        weighted = weights[:, None] * (heads @ tangent[:, :, None])[:, :, 0]
        _, pull = vjp(outputs, params)
        return pull(weighted)[0]

    def likelihood_hvp(self, params, obs, actions, weights, vector) -> torch.Tensor:
        """H2 v: the Hessian of Q(w) (weighted_log_likelihood) at params times v, by forward over
        reverse (jvp of grad), without forming H2: (d,)."""
        total = lambda w: self.weighted_log_likelihood(w, obs, actions, weights)  # noqa: E731
        return jvp(grad(total), (params,), (vector,))[1]
