"""Gauss-Newton (iterative LQR): step Jacobians, exactness on a linear-quadratic problem, same optimum."""

from pathlib import Path

import numpy as np
import pytest

from ridecontrol import kernels
from ridecontrol.config import Config, load_config
from ridecontrol.params import Actuator, BoucWenParams, Horizon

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


def test_force_limit_with_output_terms():
    """The augmented-state sweep takes the force limit too: the comfort optimum within the limit,
    gn the default, and L-BFGS-B started from it finds little lower (the step of the linear model
    is projected onto the box, so near the active set gn crawls rather than converging fast)."""
    config = load_config(EXAMPLES / "comfort_iso_c.toml").replace(horizon=Horizon(T=0.5), actuator=Actuator(u_max=300.0))
    problem = config.problem()
    assert problem.u_max is not None and problem.output_cost is not None
    gn = problem.solve(max_iter=300)
    assert gn.method == "gn" and np.abs(gn.u).max() <= 300.0
    assert np.mean(np.abs(gn.u) == 300.0) > 0.05  # the limit is active
    polished = problem.solve("lbfgs", u0=gn.u, max_iter=3000, tol=1e-15)
    reference = problem.solve("lbfgs", max_iter=5000, tol=1e-15)
    assert gn.cost == pytest.approx(reference.cost, rel=1e-3)
    assert polished.cost >= gn.cost * (1 - 1e-3)


def _linearised(problem, seed=5):
    """The step Jacobians along a random control, from the generic kernel, with what made them."""
    u = 300.0 * np.random.default_rng(seed).standard_normal(problem.control_shape)
    problem.cost_and_gradient(u)  # fills the state and stage buffers
    n, nz, nu = problem.n_steps, problem.model.n_states, problem.model.n_inputs
    A, B = np.empty((n, nz, nz)), np.empty((n, nz, nu))
    args = (problem.model.jac, problem._Z, problem._Y, u, problem.W, problem.model.p, problem.dt)
    kernels.step_jacobians(*args, A, B)
    return u, args, A, B


@pytest.mark.parametrize("example", [None, "halfcar.toml"], ids=["quarter-car", "half-car"])
def test_the_sized_kernels_are_the_generic_ones_bit_for_bit(example):
    from ridecontrol.kernels.riccati import sized_riccati_sweep_boxed, sized_step_jacobians

    config = Config() if example is None else load_config(EXAMPLES / example)
    problem = config.replace(horizon=Horizon(T=0.2, dt=0.001)).problem()
    u, args, A, B = _linearised(problem)
    n, nz, nu = A.shape[0], A.shape[1], B.shape[2]
    A2, B2 = np.empty_like(A), np.empty_like(B)
    sized_step_jacobians(nz, nu, problem.W.shape[1])(*args, A2, B2)
    assert np.array_equal(A, A2) and np.array_equal(B, B2)

    clamping = 0.5 * np.abs(u).max()  # a box that binds on many stages
    for lower, upper in [(np.empty((0, nu)), np.empty((0, nu))), (-clamping * np.ones((1, nu)), clamping * np.ones((1, nu)))]:
        outputs = []
        for sweep in (kernels.riccati_sweep_boxed, sized_riccati_sweep_boxed(nz, nu)):
            kff, K, expected = np.empty((n, nu)), np.empty((n, nu, nz)), np.empty(2)
            assert sweep(A, B, problem._Z, u, problem.dt, problem.QT, problem.Qz, problem.Qu, 1e-9, lower, upper, kff, K,
                         expected)
            outputs.append((kff, K, expected))
        for generic, sized in zip(*outputs):
            assert np.array_equal(generic, sized)
        if lower.shape[0]:
            assert np.any(np.all(outputs[0][1] == 0.0, axis=2)), "the box never bound"
    with pytest.raises(ValueError, match="sizes"):
        sized_step_jacobians(nz + 1, nu, problem.W.shape[1])(*args, A2, B2)


@pytest.mark.parametrize("nu", [1, 2])
def test_the_sized_sweep_on_a_structured_state_is_the_generic_one_bit_for_bit(nu):
    # the comfort plan's sweep: the car's states, then Wk filter states in 2x2 blocks (n_lead < nx),
    # per-step bounds on the control U + du, time-varying stage Hessians
    from ridecontrol.kernels.riccati import lq_sweep, sized_lq_sweep

    rng = np.random.default_rng(7)
    n, lead, nx = 60, 5, 9
    A = np.eye(nx) + 0.01 * rng.standard_normal((n, nx, nx))
    A[:, :lead, lead:] = 0.0
    for q in range(lead, nx, 2):  # A22 block-diagonal in 2x2 blocks
        A[:, q:q + 2, lead:q] = 0.0
        A[:, q:q + 2, q + 2:] = 0.0
    B = 0.1 * rng.standard_normal((n, nx, nu))
    root = rng.standard_normal((n, nx, nx))
    Lxx = root @ root.transpose(0, 2, 1) + np.eye(nx)
    Luu = np.broadcast_to(np.eye(nu), (n, nu, nu)).copy()
    Lux = 0.1 * rng.standard_normal((n, nu, nx))
    lx, lu, U = rng.standard_normal((n, nx)), rng.standard_normal((n, nu)), 0.5 * rng.standard_normal((n, nu))
    lower, upper = -0.3 - rng.random((n, nu)), 0.3 + rng.random((n, nu))
    outputs = []
    for sweep in (lq_sweep, sized_lq_sweep(nx, nu)):
        kff, K, expected = np.empty((n, nu)), np.empty((n, nu, nx)), np.empty(2)
        assert sweep(A, B, lx, lu, Lxx, Lux, Luu, np.ones(nx), np.eye(nx), 1e-6, lower, upper, U,
                     kff, K, expected, lead)
        outputs.append((kff, K, expected))
    for generic, sized in zip(*outputs):
        assert np.array_equal(generic, sized)
    assert np.any(np.all(outputs[0][1] == 0.0, axis=2)), "the bounds never bound"


@pytest.mark.parametrize("bounded", [False, True], ids=["unbounded", "box"])
def test_the_one_input_stage_is_the_box_qp_and_the_cholesky_solve(bounded):
    # lq_sweep solves a one-input stage in closed form in its loop; on one stage its step must be
    # box_qp_gains' (free and clamped) and the plain Newton step's, from the same stage model.
    from ridecontrol.kernels import box_qp_gains
    from ridecontrol.kernels.riccati import lq_sweep

    rng = np.random.default_rng(11)
    nx = 5
    for trial in range(20):
        A, B = rng.standard_normal((1, nx, nx)), rng.standard_normal((1, nx, 1))
        lx, lu = rng.standard_normal((1, nx)), rng.standard_normal((1, 1))
        root = rng.standard_normal((nx, nx))
        Lxx, Luu, Lux = (root @ root.T)[None], np.array([[[0.5 + rng.random()]]]), rng.standard_normal((1, 1, nx))
        lxN, LxxN = rng.standard_normal(nx), np.eye(nx) * (1.0 + rng.random())
        Qu = lu[0] + B[0].T @ lxN
        Quu = Luu[0] + B[0].T @ LxxN @ B[0]
        Qux = Lux[0] + B[0].T @ LxxN @ A[0]
        newton = -Qu[0] / Quu[0, 0]
        half = abs(newton) * (0.5 if trial % 2 else 2.0)  # clamped on odd trials, free on even ones
        lower, upper = (-half * np.ones((1, 1)), half * np.ones((1, 1))) if bounded else (np.empty((0, 1)),) * 2
        kff, K, expected = np.empty((1, 1)), np.empty((1, 1, nx)), np.empty(2)
        assert lq_sweep(A, B, lx, lu, Lxx, Lux, Luu, lxN, LxxN, 0.0, lower, upper, np.empty((0, 1)), kff, K, expected, nx)
        if bounded:
            k_ref, K_ref = np.zeros(1), np.empty((1, nx))
            assert box_qp_gains(Quu, Qu, Qux, lower[0], upper[0], k_ref, K_ref, np.empty(1, dtype=bool), np.empty((1, 1)),
                                np.empty((5, 1)))
            assert (np.all(K_ref == 0.0)) == bool(trial % 2)
        else:
            k_ref, K_ref = -Qu / Quu[0, 0], -Qux / Quu[0, 0]
        np.testing.assert_allclose(kff[0], k_ref, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(K[0], K_ref, rtol=1e-12, atol=1e-15)


def test_the_gradient_of_a_feedback_rollout_is_the_open_loop_gradient_bit_for_bit():
    """gn evaluates each accepted iterate from its line-search rollout (no second forward sweep):
    the states, cost and gradient are those of the open-loop sweep of the control it applied."""
    problem = load_config(EXAMPLES / "paper_3kN.toml").replace(horizon=Horizon(T=0.5, dt=0.001)).problem()
    n, nz, nu = problem.n_steps, problem.model.n_states, problem.model.n_inputs
    rng = np.random.default_rng(7)
    Uff = 4000.0 * rng.standard_normal((n, nu))  # beyond the 3 kN limit: the rollout saturates
    K = 1e3 * rng.standard_normal((n, nu, nz))
    Z, Y, U = np.empty((n + 1, nz)), np.empty((n, 3, nz)), np.empty((n, nu))
    assert problem.rollout_feedback(Uff, K, np.zeros((n, nz)), Z, U, Y=Y) < 0
    assert np.abs(U).max() == 3000.0
    J, G = problem.cost_and_gradient_of_rollout(Z, Y, U)
    assert np.array_equal(problem.last_rollout.z, Z) and np.array_equal(problem.last_rollout.stages, Y)
    J_open, G_open = problem.cost_and_gradient(U)
    assert J == J_open and np.array_equal(G, G_open)
    assert np.array_equal(problem.last_rollout.z, Z) and np.array_equal(problem.last_rollout.stages, Y)


def test_gn_reports_the_control_its_trajectory_applied():
    """The reported control maps back from the optimiser's scaled variable to the very control whose
    rollout gave the reported trajectory, cost and gradient (no rounding of x / sqrt(dt) between them)."""
    problem = load_config(EXAMPLES / "paper_3kN.toml").replace(horizon=Horizon(T=1.0, dt=0.001)).problem()
    result = problem.solve(method="gn")
    assert result.iterations > 2
    again = problem.simulate(result.u)
    assert np.array_equal(again.z, result.trajectory.z)
    J, G = problem.cost_and_gradient(result.u)
    assert J == result.cost and np.array_equal(G, result.gradient)
    # one forward sweep per rollout: the first control's, then each line-search trial (the accepted ones are the iterates)
    assert result.n_forward == len(result.cost_history) + result.n_linesearch_trials
