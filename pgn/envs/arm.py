"""An N-link planar rigid arm (supplement 6.7), its feedback linearisation, and the
linear-Gaussian control problem it becomes.

Model. Link i has length lengths[i] and a point mass masses[i] at its distal end; joint angles q
are relative (link i points at angle q_1 + ... + q_i); gravity g0 acts along -y. Then
    M(q) = sum_i m_i J_i(q)^T J_i(q),   J_i = d(x_i, y_i)/dq,
    c(q, q') = C(q, q') q',  c_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) q'_j q'_k,
    g(q) = dV/dq,  V = g0 sum_i m_i y_i,
and M(q) q'' + c(q, q') + g(q) = tau (paper eq. (16)). The law tau = M(q) a + c(q, q') + g(q)
turns it into q'' = a. M, c and g come from torch.func derivatives of the kinematics.

Control problem. With the arm linearised, the state s = (q, q') in R^2N follows the double
integrator, discretised exactly under a zero-order hold over dt (q_{t+1} = q_t + dt q'_t +
dt^2/2 a_t, q'_{t+1} = q'_t + dt a_t) plus Gaussian noise: s_{t+1} ~ N(A s_t + B a_t, Sigma).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.func import grad, jacfwd, jacrev


@dataclass(frozen=True)
class PlanarArm:
    masses: tuple[float, ...] = (1.0, 1.0, 1.0)  # kg, point masses at the distal link ends
    lengths: tuple[float, ...] = (1.0, 1.0, 1.0)  # m
    gravity: float = 9.81  # m s^-2 along -y

    def __post_init__(self):
        if len(self.masses) != len(self.lengths) or not self.masses:
            raise ValueError(
                f"PlanarArm: masses {self.masses} and lengths {self.lengths} must be equally long"
            )
        if min(self.masses) <= 0 or min(self.lengths) <= 0:
            raise ValueError(f"PlanarArm: masses and lengths must be > 0, got {self}")

    @property
    def n_links(self) -> int:
        return len(self.masses)

    def positions(self, q: torch.Tensor) -> torch.Tensor:
        """Cartesian positions of the point masses: q (N,) -> (N, 2)."""
        angles = torch.cumsum(q, 0)
        lengths = torch.tensor(self.lengths, dtype=q.dtype)
        return torch.cumsum(torch.stack([lengths * angles.cos(), lengths * angles.sin()], 1), 0)

    def mass_matrix(self, q: torch.Tensor) -> torch.Tensor:
        """M(q): (N, N)."""
        jacobians = jacrev(self.positions)(q)  # (N masses, 2, N joints)
        masses = torch.tensor(self.masses, dtype=q.dtype)
        return torch.einsum("i,ixj,ixk->jk", masses, jacobians, jacobians)

    def coriolis(self, q: torch.Tensor, qdot: torch.Tensor) -> torch.Tensor:
        """c(q, q') = C(q, q') q', the Coriolis and centrifugal torques: (N,)."""
        dM = jacfwd(self.mass_matrix)(q)  # (N, N, N): dM[i, j, k] = dM_ij / dq_k
        return torch.einsum("ijk,j,k->i", dM, qdot, qdot) - 0.5 * torch.einsum(
            "jki,j,k->i", dM, qdot, qdot
        )

    def potential(self, q: torch.Tensor) -> torch.Tensor:
        masses = torch.tensor(self.masses, dtype=q.dtype)
        return self.gravity * (masses * self.positions(q)[:, 1]).sum()

    def gravity_torque(self, q: torch.Tensor) -> torch.Tensor:
        """g(q) = dV/dq: (N,)."""
        return grad(self.potential)(q)

    def linearising_torque(self, q, qdot, acceleration) -> torch.Tensor:
        """tau = M(q) a + c(q, q') + g(q): (N,)."""
        return self.mass_matrix(q) @ acceleration + self.coriolis(q, qdot) + self.gravity_torque(q)

    def acceleration(self, q, qdot, torque) -> torch.Tensor:
        """Forward dynamics q'' = M^-1 (tau - c - g): (N,)."""
        rhs = torque - self.coriolis(q, qdot) - self.gravity_torque(q)
        return torch.linalg.solve(self.mass_matrix(q), rhs)


def double_integrator(n_links: int, dt: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Zero-order-hold discretisation: A (2N, 2N), B (2N, N) with s = (q, q')."""
    eye = torch.eye(n_links, dtype=torch.float64)
    zero = torch.zeros(n_links, n_links, dtype=torch.float64)
    A = torch.cat([torch.cat([eye, dt * eye], 1), torch.cat([zero, eye], 1)], 0)
    B = torch.cat([0.5 * dt**2 * eye, dt * eye], 0)
    return A, B
