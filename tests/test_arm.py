"""The planar arm: feedback linearisation turns the torque-level model into q'' = a."""

import torch

from pgn.envs.arm import PlanarArm, double_integrator

f64 = torch.float64


def rk4(f, x, dt):
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_linearised_arm_follows_the_double_integrator():
    """Integrate M q'' + c + g = tau under tau = M a + c + g (RK4, 10 ms) for 1 s, fixed a:
    q must follow q0 + q0' t + a t^2 / 2, while without the law the arm falls away from it."""
    arm = PlanarArm()
    a = torch.tensor([0.3, -0.2, 0.5], dtype=f64)
    q0 = torch.tensor([0.4, 0.3, -0.2], dtype=f64)
    v0 = torch.tensor([0.1, 0.0, -0.1], dtype=f64)

    def linearised(x):
        q, v = x[:3], x[3:]
        return torch.cat([v, arm.acceleration(q, v, arm.linearising_torque(q, v, a))])

    def unlinearised(x):  # the same torque as at rest: tau = M a only
        q, v = x[:3], x[3:]
        return torch.cat([v, arm.acceleration(q, v, arm.mass_matrix(q) @ a)])

    x = y = torch.cat([q0, v0])
    for _ in range(100):  # q'' = a is quadratic in t, which RK4 integrates exactly
        x, y = rk4(linearised, x, 1e-2), rk4(unlinearised, y, 1e-2)
    expected = q0 + v0 + 0.5 * a
    torch.testing.assert_close(x[:3], expected, rtol=0, atol=1e-9)
    torch.testing.assert_close(x[3:], v0 + a, rtol=0, atol=1e-9)
    assert (y[:3] - expected).abs().max() > 0.1


def test_mass_matrix_is_symmetric_positive_definite_and_matches_energy():
    """M(q) is the Hessian of the kinetic energy in q': check against torch.func."""
    arm = PlanarArm(masses=(1.0, 2.0, 0.5), lengths=(0.5, 1.0, 0.7))
    q = torch.tensor([0.2, -1.0, 0.7], dtype=f64)

    def kinetic(v):
        velocities = torch.func.jvp(arm.positions, (q,), (v,))[1]  # (N, 2)
        return 0.5 * (torch.tensor(arm.masses, dtype=f64) * (velocities**2).sum(1)).sum()

    M = arm.mass_matrix(q)
    torch.testing.assert_close(M, torch.func.hessian(kinetic)(torch.zeros(3, dtype=f64)))
    assert torch.linalg.eigvalsh(M).min() > 0


def test_zero_order_hold_is_exact_for_constant_acceleration():
    A, B = double_integrator(3, 0.1)
    s = torch.tensor([0.1, 0.2, 0.3, 1.0, -1.0, 0.5], dtype=f64)
    a = torch.tensor([2.0, 0.0, -1.0], dtype=f64)
    following = A @ s + B @ a
    torch.testing.assert_close(following[:3], s[:3] + 0.1 * s[3:] + 0.005 * a)
    torch.testing.assert_close(following[3:], s[3:] + 0.1 * a)
