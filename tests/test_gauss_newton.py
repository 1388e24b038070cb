"""Gauss-Newton (iterative LQR): step Jacobians, exactness on a linear-quadratic problem, same optimum."""

import numpy as np
import pytest

from ridecontrol import kernels
from ridecontrol.params import BoucWenParams, Horizon

from .conftest import SMOOTH_BOUC_WEN, config_with


def one_step(problem, z, u, k):
    """``z_{k+1} = F(z_k, u_k)`` of the RK4 scheme, through the forward kernel."""
    Z = np.empty((2, problem.model.n_states))
    W = np.ascontiguousarray(problem.W[2 * k:2 * k + 3])
    kernels.forward(problem.model.rhs, np.ascontiguousarray(z), np.array([u], dtype=float).reshape(1, -1), W,
                    problem.model.p, problem.dt, Z, np.empty((0, 3, problem.model.n_states)))
    return Z[1]


def test_step_jacobians_match_finite_differences():
    problem = config_with(bouc_wen=SMOOTH_BOUC_WEN, horizon=Horizon(T=0.05, dt=0.001)).problem()
    u = 200.0 * np.random.default_rng(3).standard_normal(problem.control_shape)
    problem.cost_and_gradient(u)  # fills the state and stage buffers
    n, nz = problem.n_steps, problem.model.n_states
    A, B = np.empty((n, nz, nz)), np.empty((n, nz, 1))
    kernels.step_jacobians(problem.model.jac, problem._Z, problem._Y, u, problem.W, problem.model.p, problem.dt, A, B)
    for k in (0, 17, n - 1):
        z = problem._Z[k]
        h = 1e-6
        A_fd = np.column_stack([(one_step(problem, z + h * e, u[k], k) - one_step(problem, z - h * e, u[k], k)) / (2 * h)
                                for e in np.eye(nz)])
        B_fd = (one_step(problem, z, u[k] + 1e-3, k) - one_step(problem, z, u[k] - 1e-3, k)) / 2e-3
        np.testing.assert_allclose(A[k], A_fd, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(B[k, :, 0], B_fd, rtol=1e-7, atol=1e-12)


def test_one_iteration_solves_a_linear_quadratic_problem():
    """beta = gamma = 0 makes the whole model linear: one Gauss-Newton step is the exact optimum."""
    problem = config_with(bouc_wen=BoucWenParams(beta=0.0, gamma=0.0), horizon=Horizon(T=1.0)).problem()
    result = problem.solve("gn", max_iter=1)
    assert result.grad_norm_history[-1] <= 1e-10 * result.grad_norm_history[0]
    reference = problem.solve("lbfgs", tol=0.0, gtol=0.0, max_iter=5000)
    assert abs(result.cost - reference.cost) / reference.cost <= 1e-10


def test_reaches_the_same_optimum_as_lbfgs():
    problem = config_with(horizon=Horizon(T=1.0)).problem()
    gn = problem.solve("gn")
    lbfgs = problem.solve("lbfgs")
    assert gn.success and gn.iterations <= 20
    assert abs(gn.cost - lbfgs.cost) / lbfgs.cost <= 1e-7
    assert np.all(np.diff(gn.cost_history) <= 0)
    assert gn.n_forward > gn.n_adjoint == gn.iterations + 1


def test_default_method_switches_to_lbfgs_under_a_force_limit():
    problem = config_with(horizon=Horizon(T=0.3)).problem(u_max=500.0)
    result = problem.solve()
    assert result.method == "lbfgs" and np.abs(result.u).max() <= 500.0 * (1 + 1e-12)
    with pytest.raises(ValueError, match="u_max"):
        problem.solve("gn")


def test_a_callback_that_runs_the_problem_does_not_disturb_it():
    problem = config_with(horizon=Horizon(T=0.5)).problem()
    plain = problem.solve("gn")
    busy = problem.solve("gn", callback=lambda info: problem.cost(None) and False)
    assert busy.success and busy.iterations == plain.iterations and busy.cost == plain.cost
