"""Gauss-Newton (iterative LQR): step Jacobians, exactness on a linear-quadratic problem, same optimum."""

from pathlib import Path

import numpy as np
import pytest

from ridecontrol import kernels
from ridecontrol.config import Config, load_config
from ridecontrol.params import BoucWenParams, Horizon

from .conftest import SMOOTH_BOUC_WEN, config_with

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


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


def assert_kkt(result, u_max, rtol):
    """First-order optimality under ``|u| <= u_max``: zero gradient on the free controls, and at a
    bound a gradient that pushes outwards (lowering J would need a larger force)."""
    u, g = result.u, result.gradient
    upper, lower = u >= u_max, u <= -u_max
    free = ~(upper | lower)
    scale = np.abs(g).max()
    assert np.all(np.abs(u) <= u_max)  # never beyond the limit, not even by a rounding
    assert np.abs(g[free]).max() <= rtol * scale
    assert np.all(g[upper] <= rtol * scale) and np.all(g[lower] >= -rtol * scale)
    return upper | lower


@pytest.fixture(scope="module")
def paper_3kN():
    """The paper's case with |u| <= 3 kN (examples/paper_3kN.toml): the limit is active at most steps."""
    problem = load_config(EXAMPLES / "paper_3kN.toml").problem()
    return problem, problem.solve("gn"), problem.solve("lbfgs", tol=0.0, gtol=0.0, max_iter=5000)


def test_bounded_paper_case_reaches_the_lbfgs_optimum(paper_3kN):
    problem, gn, lbfgs = paper_3kN
    assert gn.success and gn.method == "gn" and gn.iterations <= 20
    assert abs(gn.cost - lbfgs.cost) / lbfgs.cost <= 1e-6
    assert gn.cost <= lbfgs.cost * (1 + 1e-12)
    assert np.all(np.diff(gn.cost_history) <= 0)
    # the controls agree; L-BFGS-B's last steps, where the terminal weight acts, converge last
    n = problem.n_steps
    np.testing.assert_allclose(gn.u[:n - 100], lbfgs.u[:n - 100], rtol=0, atol=1e-3 * 3000.0)
    assert np.linalg.norm(gn.u - lbfgs.u) <= 2e-3 * np.linalg.norm(lbfgs.u)
    # and L-BFGS-B started at the Gauss-Newton optimum finds nothing lower
    again = problem.solve("lbfgs", u0=gn.u, tol=0.0, gtol=0.0)
    assert again.cost >= gn.cost * (1 - 1e-12)


def test_bounded_optimum_meets_the_kkt_conditions(paper_3kN):
    problem, gn, _ = paper_3kN
    active = assert_kkt(gn, 3000.0, rtol=1e-6)
    assert 0.5 < active.mean() < 1.0  # most, not all, controls at the limit
    assert gn.grad_norm_history[-1] <= 1e-6 * gn.grad_norm_history[0]  # the projected gradient
    assert gn.cost == pytest.approx(problem.cost(gn.u), rel=1e-14)


def test_bounded_linear_problem_is_the_convex_qp_optimum():
    """With beta = gamma = 0 the problem is a convex QP: one optimum, which L-BFGS-B also finds."""
    problem = config_with(bouc_wen=BoucWenParams(beta=0.0, gamma=0.0), horizon=Horizon(T=1.0)).problem(u_max=2000.0)
    gn = problem.solve("gn")
    lbfgs = problem.solve("lbfgs", tol=0.0, gtol=0.0, max_iter=5000)
    assert gn.success and gn.iterations <= 20
    assert abs(gn.cost - lbfgs.cost) / lbfgs.cost <= 1e-12
    np.testing.assert_allclose(gn.u, lbfgs.u, rtol=0, atol=0.1)  # L-BFGS-B's flat last digits, 5e-5 of u_max
    assert_kkt(gn, 2000.0, rtol=1e-9)


def test_bounded_half_car_keeps_both_limits():
    problem = load_config(EXAMPLES / "halfcar.toml").problem(u_max=(1500.0, 1000.0))
    gn = problem.solve()
    assert gn.method == "gn" and gn.success
    lbfgs = problem.solve("lbfgs", tol=0.0, gtol=0.0, max_iter=5000)
    assert abs(gn.cost - lbfgs.cost) / lbfgs.cost <= 1e-9
    np.testing.assert_allclose(gn.u, lbfgs.u, rtol=0, atol=1.0)
    for j, limit in enumerate((1500.0, 1000.0)):
        assert np.all(np.abs(gn.u[:, j]) <= limit)
        assert np.abs(gn.u[:, j]).max() == limit  # the limit is active on both
        u, g = gn.u[:, j], gn.gradient[:, j]
        free = np.abs(u) < limit
        assert np.abs(g[free]).max() <= 1e-6 * np.abs(gn.gradient).max()
        assert np.all(g[u >= limit] <= 0) and np.all(g[u <= -limit] >= 0)


def test_default_method_is_gauss_newton_under_a_force_limit():
    problem = config_with(horizon=Horizon(T=0.3)).problem(u_max=500.0)
    result = problem.solve()
    assert result.method == "gn" and np.abs(result.u).max() == 500.0


def test_boxed_sweep_without_bounds_is_the_unbounded_sweep_bit_for_bit():
    problem = config_with(horizon=Horizon(T=0.2)).problem()
    u = 300.0 * np.random.default_rng(5).standard_normal(problem.control_shape)
    problem.cost_and_gradient(u)
    n, nz = problem.n_steps, problem.model.n_states
    A, B = np.empty((n, nz, nz)), np.empty((n, nz, 1))
    kernels.step_jacobians(problem.model.jac, problem._Z, problem._Y, u, problem.W, problem.model.p, problem.dt, A, B)
    args = (A, B, problem._Z, u, problem.dt, problem.QT, problem.Qz, problem.Qu, 1e-9)
    out = [(np.empty((n, 1)), np.empty((n, 1, nz)), np.empty(2)) for _ in range(3)]
    assert kernels.riccati_sweep(*args, *out[0])
    assert kernels.riccati_sweep_boxed(*args, np.empty((0, 1)), np.empty((0, 1)), *out[1])
    assert kernels.riccati_sweep_boxed(*args, np.full((1, 1), -np.inf), np.full((1, 1), np.inf), *out[2])
    for a, b in zip(out[0], out[1]):
        assert np.array_equal(a, b)
    for a, c in zip(out[0], out[2]):  # infinite bounds: the box-QP's Newton step, to round-off
        np.testing.assert_allclose(c, a, rtol=1e-10, atol=1e-12 * np.abs(a).max())
    # a box that cuts about half of the unbounded steps: the steps stay in it, clamped ones get no feedback
    limit = float(np.median(np.abs(u + out[0][0])))
    u_in = np.clip(u, -limit, limit)
    kff, K, e = np.empty((n, 1)), np.empty((n, 1, nz)), np.empty(2)
    assert kernels.riccati_sweep_boxed(A, B, problem._Z, u_in, problem.dt, problem.QT, problem.Qz, problem.Qu, 1e-9,
                                       np.full((n, 1), -limit), np.full((n, 1), limit), kff, K, e)
    new = u_in + kff
    assert np.all(np.abs(new) <= limit * (1 + 1e-15))
    at_bound = np.abs(np.abs(new[:, 0]) - limit) <= 1e-12 * limit
    assert 0 < at_bound.sum() < n
    assert np.all(K[at_bound] == 0.0) and np.all(np.any(K[~at_bound] != 0.0, axis=-1))
    assert e[0] < 0  # the step lowers the model


def test_a_callback_that_runs_the_problem_does_not_disturb_it():
    problem = config_with(horizon=Horizon(T=0.5)).problem()
    plain = problem.solve("gn")
    busy = problem.solve("gn", callback=lambda info: problem.cost(None) and False)
    assert busy.success and busy.iterations == plain.iterations and busy.cost == plain.cost


def test_force_limit_with_output_terms_goes_to_lbfgs_until_their_sweep_takes_it():
    """The augmented-state sweep of output objectives has no box-QP yet: gn is refused there, lbfgs the default."""
    config = load_config(EXAMPLES / "comfort_iso_c.toml")
    problem = config.replace(horizon=Horizon(T=0.3)).problem()
    assert problem.u_max is not None and problem.output_cost is not None
    assert problem.solve(max_iter=5).method == "lbfgs"
    with pytest.raises(ValueError, match="gn does not handle the force limit .* with output terms"):
        problem.solve("gn")
    with pytest.raises(ValueError, match="controllers.method"):
        Config.from_dict({**config.to_dict(), "controllers": {"method": "gn"}})
    assert config.replace(horizon=Horizon(T=0.3)).problem(u_max=None).solve(max_iter=2).method == "gn"
