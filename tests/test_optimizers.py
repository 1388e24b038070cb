"""All optimisers reach the same optimum; results are complete; warm starts and callbacks work."""

import numpy as np
import pytest

from ridecontrol.analysis import amplitude_reduction
from ridecontrol.params import Horizon

from .conftest import config_with


@pytest.fixture(scope="module")
def problem():
    return config_with(horizon=Horizon(T=1.0, dt=0.001)).problem()


@pytest.fixture(scope="module")
def optima(problem):
    return {m: problem.solve(m, max_iter=3000) for m in ("lbfgs", "cg", "steepest")}


def test_cg_and_lbfgs_agree(optima):
    a, b = optima["lbfgs"].cost, optima["cg"].cost
    assert optima["lbfgs"].success and optima["cg"].success
    assert abs(a - b) / abs(a) <= 1e-7


def test_steepest_descent_reaches_the_optimum(optima):
    best = min(optima["lbfgs"].cost, optima["cg"].cost)
    assert optima["steepest"].success  # converged inside its 3000-iteration limit
    assert abs(optima["steepest"].cost - best) / best <= 1e-4


def test_optimal_control_lowers_cost_and_steady_state_amplitudes(problem, optima):
    uncontrolled = problem.simulate()
    J0 = problem.cost(None)
    for result in optima.values():
        assert result.cost < 0.2 * J0
        for name in ("x1", "x2"):
            _, _, reduction = amplitude_reduction(uncontrolled, result.trajectory, name, 0.5)
            assert reduction > 0, (result.method, name)


def test_result_is_complete(problem, optima):
    r = optima["cg"]
    n = r.iterations + 1
    assert r.cost_history.shape == r.grad_norm_history.shape == r.step_history.shape == (n,)
    assert np.all(np.diff(r.cost_history) <= 0)  # line search guarantees decrease
    assert r.u.shape == problem.control_shape
    assert r.cost == pytest.approx(problem.cost(r.u), rel=1e-14)
    np.testing.assert_allclose(r.trajectory.z, problem.simulate(r.u).z)
    assert r.n_forward >= r.n_adjoint >= n
    assert r.n_linesearch_trials == r.n_forward - n  # every evaluation not kept as an iterate was a trial
    assert r.solve_time_s > 0 and "converged" in r.message


def test_warm_start_from_optimum_stops_at_once(problem, optima):
    again = problem.solve("lbfgs", u0=optima["lbfgs"].u)
    assert again.iterations <= 3
    assert again.cost <= optima["lbfgs"].cost * (1 + 1e-12)


def test_callback_sees_every_iteration_and_can_stop(problem):
    seen = []
    result = problem.solve("cg", callback=lambda info: seen.append(info.iteration) or info.iteration == 4)
    assert seen == [0, 1, 2, 3, 4]
    assert result.status == 3 and not result.success
    assert "not converged" in result.message


def test_bounds_are_respected(problem, optima):
    u_max = 0.5 * float(np.abs(optima["lbfgs"].u).max())
    bounded = config_with(horizon=Horizon(T=1.0, dt=0.001)).problem(u_max=u_max)
    for method in ("gn", "lbfgs", "cg", "steepest"):
        r = bounded.solve(method, max_iter=300)
        assert np.abs(r.u).max() <= u_max * (1 + 1e-12)
        assert r.cost >= optima["lbfgs"].cost


def test_unknown_method_is_refused(problem):
    with pytest.raises(ValueError, match="method: must be one of"):
        problem.solve("newton")


@pytest.mark.parametrize("method", ["gn", "lbfgs", "cg", "steepest"])
def test_a_diverging_initial_control_names_the_time(method):
    from ridecontrol.results import SimulationDiverged

    problem = config_with(horizon=Horizon(T=0.2)).problem()
    with pytest.raises(SimulationDiverged, match="diverged at t ="):
        problem.solve(method, u0=np.full(problem.control_shape, 1e200))
