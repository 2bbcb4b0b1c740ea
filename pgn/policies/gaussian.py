"""Linear-Gaussian policy a ~ N(K s + m, sigma^2 I) (the arm experiment's policy, supplement 6.7).

Parameters, flattened: [K (n_a x n_s, row-major), m (n_a), rho], with rho = log sigma: one
shared noise parameter, 22 parameters for n_s = 6, n_a = 3. The log standard deviation keeps every
parameter vector valid (sigma > 0 always) and log pi concave in rho alone; jointly in (K, m, rho)
it is not concave, so H2 may be indefinite away from the data and directions safeguard it.

An observation is s (n_s,), an action a (n_a,); batched (N, n_s) and (N, n_a).
"""

from __future__ import annotations

import math

import torch

from pgn.policies.policy import Policy


class LinearGaussianPolicy(Policy):
    def __init__(self, n_states: int, n_actions: int):
        if n_states < 1 or n_actions < 1:
            raise ValueError(
                f"LinearGaussianPolicy needs n_states, n_actions >= 1, got {n_states}, {n_actions}"
            )
        self.n_states, self.n_actions = n_states, n_actions
        self.n_params = n_actions * n_states + n_actions + 1

    def unflatten(self, params):
        """params (..., d) -> K (..., n_a, n_s), m (..., n_a), rho (...)."""
        na, ns = self.n_actions, self.n_states
        gain = params[..., : na * ns].reshape(*params.shape[:-1], na, ns)
        return gain, params[..., na * ns : na * ns + na], params[..., -1]

    def flatten(self, gain, offset, rho) -> torch.Tensor:
        return torch.cat([gain.reshape(-1), offset.reshape(-1), rho.reshape(1)])

    def log_prob(self, params, obs, action):
        gain, offset, rho = self.unflatten(params)
        residual = action - gain @ obs - offset  # (n_a,)
        n = self.n_actions
        return (
            -0.5 * (residual @ residual) * torch.exp(-2 * rho)
            - n * rho
            - 0.5 * n * math.log(2 * math.pi)
        )

    def mean(self, params, obs):
        gain, offset, _ = self.unflatten(params)
        return obs @ gain.T + offset  # (N, n_a)

    def sample(self, params, obs, generator):
        mean = self.mean(params, obs)
        noise = torch.randn(mean.shape, generator=generator, dtype=mean.dtype)
        return mean + torch.exp(params[-1]) * noise

    def _augmented(self, obs):
        return torch.cat([obs, torch.ones_like(obs[:, :1])], dim=1)  # (N, n_s + 1)

    def scores(self, params, obs, actions):
        residual = actions - self.mean(params, obs)  # (N, n_a)
        precision = torch.exp(-2 * params[-1])
        linear = (residual[:, :, None] * self._augmented(obs)[:, None, :]) * precision
        na, ns = self.n_actions, self.n_states
        d_gain = linear[:, :, :ns].reshape(-1, na * ns)
        d_offset = linear[:, :, ns]
        d_rho = (residual**2).sum(1) * precision - na
        return torch.cat([d_gain, d_offset, d_rho[:, None]], dim=1)

    def _order(self) -> list[int]:
        """Positions of (K | m) in the row-major blocks of Theta = [K m]: the flat order."""
        na, ns = self.n_actions, self.n_states
        return [i * (ns + 1) + j for i in range(na) for j in range(ns)] + [
            i * (ns + 1) + ns for i in range(na)
        ]

    def _mean_block(self, gram, precision):
        """precision (delta_ik gram_jl) over (K, m) in the flat order, -d^2 log pi / d(K, m)^2
        summed with y = (s, 1) and gram = sum y y^T: gram (..., n_s+1, n_s+1), precision (...)
        -> (..., d-1, d-1)."""
        na, ns = self.n_actions, self.n_states
        eye = torch.eye(na, dtype=gram.dtype)
        scale = precision[..., None, None, None, None]
        block = torch.einsum("ik,...jl->...ijkl", eye, gram) * scale
        order = self._order()
        flat = block.reshape(*gram.shape[:-2], na * (ns + 1), na * (ns + 1))
        return flat[..., order, :][..., :, order]

    def _per_sample_gram(self, obs):
        z = self._augmented(obs)  # (N, n_s + 1)
        return z[:, :, None] * z[:, None, :]

    def hessians(self, params, obs, actions):
        n = obs.shape[0]
        residual = actions - self.mean(params, obs)
        precision = torch.exp(-2 * params[-1])
        out = torch.zeros(n, self.n_params, self.n_params, dtype=obs.dtype)
        out[:, :-1, :-1] = -self._mean_block(self._per_sample_gram(obs), precision)
        cross = -2 * self.scores(params, obs, actions)[:, :-1]
        out[:, :-1, -1] = cross
        out[:, -1, :-1] = cross
        out[:, -1, -1] = -2 * (residual**2).sum(1) * precision
        return out

    def fisher(self, params, obs):
        n = obs.shape[0]
        out = torch.zeros(n, self.n_params, self.n_params, dtype=obs.dtype)
        out[:, :-1, :-1] = self._mean_block(self._per_sample_gram(obs), torch.exp(-2 * params[-1]))
        out[:, -1, -1] = 2.0 * self.n_actions
        return out

    def _state_gram(self, weight, first, second):
        """E[y y^T] (..., n_s+1, n_s+1) of y = (s, 1) from the states' total weight (...), first
        (..., n_s) and second (..., n_s, n_s) moments (sums of weights times s and s s^T)."""
        top = torch.cat([second, first[..., :, None]], -1)
        bottom = torch.cat([first[..., None, :], weight[..., None, None]], -1)
        return torch.cat([top, bottom], -2)

    def expected_hessian(self, params, weight, first, second):
        """sum_n w_n grad grad^T log pi(a_n|s_n) for any weighted set of z = (s, a) with total
        weight (...), first moment sum w z (..., n_z) and second sum w z z^T (..., n_z, n_z):
        (..., d, d), exactly (the Hessian is quadratic in z; `hessians` summed over samples with
        these moments gives the same). params (..., d)."""
        gain, offset, rho = self.unflatten(params)
        theta = torch.cat([gain, offset[..., None]], -1)  # (..., n_a, n_s+1)
        precision = torch.exp(-2 * rho)
        ns = self.n_states
        gram = self._state_gram(weight, first[..., :ns], second[..., :ns, :ns])
        action_moment = torch.cat([second[..., ns:, :ns], first[..., ns:, None]], -1)  # E[a y^T]
        cross = action_moment - theta @ gram  # E[eps y^T]
        squared = (
            torch.diagonal(second[..., ns:, ns:], dim1=-2, dim2=-1).sum(-1)
            - 2 * (theta * action_moment).sum((-2, -1))
            + (theta @ gram * theta).sum((-2, -1))
        )  # E|eps|^2
        out = torch.zeros(*params.shape, params.shape[-1], dtype=params.dtype)
        out[..., :-1, :-1] = -self._mean_block(gram, precision)
        column = (-2 * precision[..., None] * cross.flatten(-2))[..., self._order()]
        out[..., :-1, -1] = column
        out[..., -1, :-1] = column
        out[..., -1, -1] = -2 * precision * squared
        return out

    def expected_fisher(self, params, weight, first, second):
        """sum_n w_n E_{a ~ pi(.|s_n)}[grad log pi grad^T log pi] from the states' total weight
        (...), first (..., n_s) and second (..., n_s, n_s) moments: (..., d, d), exactly (the
        same as `fisher` summed over samples with these moments). params (..., d)."""
        precision = torch.exp(-2 * self.unflatten(params)[2])
        out = torch.zeros(*params.shape, params.shape[-1], dtype=params.dtype)
        out[..., :-1, :-1] = self._mean_block(self._state_gram(weight, first, second), precision)
        out[..., -1, -1] = 2.0 * self.n_actions * weight
        return out

    def m_step(self, obs, actions, weights):
        """Weighted least squares for (K, m), then sigma^2 = weighted mean squared residual."""
        z = self._augmented(obs)  # (N, n_s + 1)
        gram = torch.einsum("n,ni,nj->ij", weights, z, z)
        moment = torch.einsum("n,ni,na->ia", weights, z, actions)
        coef = torch.linalg.solve(gram, moment)  # (n_s + 1, n_a)
        residual = actions - z @ coef
        variance = (weights * (residual**2).sum(1)).sum() / (self.n_actions * weights.sum())
        return self.flatten(coef[:-1].T, coef[-1], 0.5 * torch.log(variance))
