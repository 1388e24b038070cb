"""Output objectives: exact gradients of every term, the Wk filter as a state-space system,
the Gauss-Newton model against the adjoint, and the same optimum from every method."""

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from ridecontrol.analysis.iso2631 import wk_sos
from ridecontrol.config import Config, load_config
from ridecontrol.costs import wk_state_space
from ridecontrol.gradcheck import check_gradient
from ridecontrol.kernels import step_jacobians
from ridecontrol.optimizers import solve
from ridecontrol.params import ConfigError, Horizon, ObjectiveParams, Weights

from .test_half_car import EXAMPLE

EXAMPLES = Path(__file__).parent.parent / "examples"

TERMS = {
    "body_acceleration": ObjectiveParams(body_acceleration=1.0),
    "wk_body_acceleration": ObjectiveParams(wk_body_acceleration=10.0),
    "travel": ObjectiveParams(travel=1e4),
    "travel_excess": ObjectiveParams(travel_max=0.01, travel_excess=1e7),
    "tyre_load": ObjectiveParams(tyre_load=1e-4),
    "force": ObjectiveParams(force=1e-5),
    "power": ObjectiveParams(power=1e-6),
}
CARS = {"quarter_car": Config(), "half_car": load_config(EXAMPLE)}


def comfort_problem(base, objective, T=0.4, u_max=None):
    return base.replace(horizon=Horizon(T=T, dt=0.001)).problem(objective=objective, u_max=u_max,
                                                                weights=Weights(QT=0.0, Qz=0.0, Qu=1e-8))


@pytest.mark.parametrize("car", CARS)
@pytest.mark.parametrize("term", TERMS)
def test_every_term_has_the_exact_gradient(car, term):
    problem = comfort_problem(CARS[car], TERMS[term])
    assert problem.output_cost.names[0].startswith(term)
    u = np.random.default_rng(5).normal(0, 300, problem.control_shape)
    if term == "travel_excess":  # the soft limit must be active somewhere, else the check is empty
        d = problem.simulate(u)[f"deflection{problem.model.corners[0]}"]
        assert np.mean(np.abs(d) > 0.01) > 0.05
    J_paper = problem.window().__class__(problem.model, problem.road, problem.z0, problem.horizon,
                                         Weights(QT=0.0, Qz=0.0, Qu=1e-8)).cost(u)
    assert problem.cost(u) > J_paper  # the term adds to the cost
    check = check_gradient(problem, u)
    assert check.relative_error < 1e-6
    assert check.order == pytest.approx(2.0, abs=0.3)


def test_the_wk_state_space_is_the_metric_filter():
    dt = 0.001
    Ad, Bd, Cd, Dd = wk_state_space(dt)
    a = np.random.default_rng(0).normal(size=3000)
    x, out = np.zeros(len(Ad)), np.empty_like(a)
    for k, ak in enumerate(a):
        out[k] = Cd @ x + Dd * ak
        x = Ad @ x + Bd * ak
    np.testing.assert_allclose(out, signal.sosfilt(wk_sos(1 / dt), a), rtol=0, atol=1e-12 * np.abs(out).max())


@pytest.mark.parametrize("car", CARS)
def test_the_gauss_newton_model_has_the_adjoint_gradient(car):
    """The first-order terms of the LQ model, propagated back through its augmented dynamics,
    are the exact gradient: the filter states carry the weighting exactly."""
    objective = ObjectiveParams(wk_body_acceleration=10.0, travel_max=0.01, tyre_load=1e-4, power=1e-6)
    problem = comfort_problem(CARS[car], objective)
    u = np.random.default_rng(6).normal(0, 300, problem.control_shape)
    _, gradient = problem.cost_and_gradient(u)
    rollout = problem.last_rollout
    n, nz, nu = problem.n_steps, problem.model.n_states, problem.model.n_inputs
    A, B = np.empty((n, nz, nz)), np.empty((n, nz, nu))
    step_jacobians(problem.model.jac, rollout.z.copy(), rollout.stages.copy(), u.reshape(n, nu), problem.W,
                   problem.model.p, problem.dt, A, B)
    Ax, Bx, lx, lu, *_, lxN, _ = problem.output_cost.lq_model(problem.model, rollout.z.copy(), u.reshape(n, nu),
                                                               problem.W, A, B, problem.QT, problem.Qz,
                                                               problem.Qu, problem.dt)
    assert Ax.shape[1] == nz + 8 * problem.model.n_inputs  # one Wk filter (8 states) per corner
    lam, g = lxN, np.empty((n, nu))
    for k in range(n - 1, -1, -1):
        g[k] = lu[k] + Bx[k].T @ lam
        lam = lx[k] + Ax[k].T @ lam
    np.testing.assert_allclose(g, gradient, rtol=1e-9, atol=1e-9 * np.abs(gradient).max())


@pytest.mark.parametrize("car", CARS)
def test_gauss_newton_and_lbfgs_reach_the_same_comfort_optimum(car):
    objective = ObjectiveParams(wk_body_acceleration=1e3, travel=1e3, tyre_load=3e-4)
    problem = comfort_problem(CARS[car], objective, T=0.5)
    gn = solve(problem, method="gn", maxiter=100)
    lbfgs = solve(problem, method="lbfgs", maxiter=5000, tol=1e-14)
    assert gn.success and gn.nit < 60 < lbfgs.nit
    assert gn.fun == pytest.approx(lbfgs.fun, rel=1e-7)
    assert gn.fun < 0.7 * problem.cost(None)  # it does lower the cost


def test_the_default_objective_is_the_papers_cost():
    problem = Config().problem()
    assert problem.output_cost is None
    assert Config().replace(objective=ObjectiveParams(travel_max=0.05, travel_excess=0.0)).problem().output_cost \
        is None


@pytest.mark.parametrize("values, key", [
    ({"travel": [1.0, 2.0, 3.0]}, "objective.travel"),
    ({"power": -1.0}, "objective.power"),
    ({"travel_max": 0.0}, "objective.travel_max"),
    ({"comfort": 1.0}, "objective.comfort"),
])
def test_bad_objectives_name_the_key(values, key):
    with pytest.raises(ConfigError) as error:
        Config.from_dict({"model": {"kind": "half_car"}, "objective": values})
    assert error.value.key == key


def test_the_comfort_optimum_is_more_comfortable_than_passive_and_skyhook():
    """examples/comfort_iso_c.toml on its first second: the optimum within the force limit lowers the
    Wk-weighted acceleration below passive's and skyhook's (the paper's cost raises it, README)."""
    from ridecontrol.analysis.ride import ride_metrics
    from ridecontrol.comparison import compare
    from ridecontrol.controllers import build_controllers

    config = load_config(EXAMPLES / "comfort_iso_c.toml").replace(horizon=Horizon(T=1.0))
    problem = config.problem()
    passive, skyhook = compare(problem, build_controllers(config.sections["controllers"], ["passive", "skyhook"]))
    optimum = problem.solve()
    assert optimum.success and optimum.method == "gn"
    metrics = ride_metrics(optimum.trajectory, problem.u_max)
    wk = "wk_rms_body_acceleration"
    assert metrics[wk] < 0.7 * passive.metrics[wk] and metrics[wk] < 0.7 * skyhook.metrics[wk]
    assert np.abs(optimum.u).max() <= problem.u_max[0]
    assert metrics["max_suspension_travel"] <= config.sections["objective"].travel_max * 1.01


def test_a_window_whose_filters_start_from_the_past_continues_the_whole_record():
    """OutputCost.starting_from: the Wk residuals of a window from the filter state after the
    first part are the whole record's (the window's cost adds up to the whole cost), and its
    gradient stays exact (the state is a constant of the window)."""
    objective = ObjectiveParams(wk_body_acceleration=10.0)
    problem = comfort_problem(CARS["quarter_car"], objective)
    u = np.random.default_rng(7).normal(0, 300, problem.control_shape)
    whole = problem.simulate(u)
    cost, k = problem.output_cost, 150
    Y = cost.outputs(problem.model, np.array(whole.z), problem.as_control(u), problem.W)[0]
    head = problem.window(n_steps=k)
    tail = problem.window(problem.t[k], problem.n_steps - k, whole.z[k])
    tail.output_cost = cost.starting_from(cost.filter_state_after(Y[:k]))
    assert head.cost(u[:k]) + tail.cost(u[k:]) == pytest.approx(problem.cost(u), rel=1e-12)
    from_rest = problem.window(problem.t[k], problem.n_steps - k, whole.z[k])
    assert abs(from_rest.cost(u[k:]) - tail.cost(u[k:])) > 1e-3 * tail.cost(u[k:])  # the memory matters
    check = check_gradient(tail, u[k:])
    assert check.relative_error < 1e-6
    assert check.order == pytest.approx(2.0, abs=0.3)
