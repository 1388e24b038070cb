"""The RK4 forward sweep: convergence order, linear limit, divergence reporting."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ridecontrol.params import BoucWenParams, Horizon, QuarterCarParams
from ridecontrol.results import SimulationDiverged

from .conftest import SMOOTH_BOUC_WEN, config_with


def reference_solution(model, road, z0, T):
    """Independent solution with scipy's DOP853 at tight tolerance (u = 0)."""
    sol = solve_ivp(lambda t, z: model.f(z, [0.0], [road.h(t), road.hdot(t)]), (0.0, T), z0,
                    method="DOP853", rtol=1e-13, atol=1e-15, dense_output=True)
    assert sol.success
    return sol


def test_rk4_global_error_is_fourth_order():
    T = 1.0
    base = config_with(bouc_wen=SMOOTH_BOUC_WEN)
    problem = base.problem()
    ref = reference_solution(problem.model, base.road, np.array(base.initial_state), T)
    z_ref = ref.sol(T)
    dts = np.array([0.01, 0.005, 0.0025, 0.00125])
    errors = []
    for dt in dts:
        p = base.replace(horizon=Horizon(T=T, dt=float(dt))).problem()
        errors.append(np.max(np.abs(p.simulate().z[-1] - z_ref)))
    order = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(order - 4.0) <= 0.3, (order, errors)


def linear_quarter_car_ivp(params: QuarterCarParams, road):
    """The alpha = 1 quarter-car written independently as M qdd + C qd + K q = f(t)."""
    v = params
    M = np.diag([v.m1, v.m2])
    C = np.array([[v.r1 + v.r2, -v.r2], [-v.r2, v.r2]])
    K = np.array([[v.k1 + v.k2, -v.k2], [-v.k2, v.k2]])
    Minv = np.linalg.inv(M)

    def rhs(t, y, u):
        q, qd = y[:2], y[2:]
        f = np.array([v.k1 * road.h(t) + v.r1 * road.hdot(t) - u, u])
        return np.concatenate([qd, Minv @ (f - C @ qd - K @ q)])

    return rhs


@pytest.mark.parametrize("u", [0.0, 250.0])
def test_linear_limit_matches_independent_solution(u):
    cfg = config_with(bouc_wen=BoucWenParams(alpha=1.0), horizon=Horizon(T=2.0, dt=0.001))
    problem = cfg.problem()
    traj = problem.simulate(np.full(problem.control_shape, u))
    rhs = linear_quarter_car_ivp(cfg.model_params["vehicle"], cfg.road)
    y0 = np.array(cfg.initial_state[:4])
    sol = solve_ivp(rhs, (0.0, 2.0), y0, args=(u,), method="DOP853", rtol=1e-13, atol=1e-15, t_eval=traj.t)
    for i, name in enumerate(("x1", "x2", "v1", "v2")):
        err = np.max(np.abs(traj[name] - sol.y[i])) / np.max(np.abs(sol.y[i]))
        assert err <= 1e-6, (name, err)


def test_divergence_names_the_time():
    cfg = config_with(vehicle=QuarterCarParams(m1=1e-3), horizon=Horizon(T=1.0, dt=0.01))
    with pytest.raises(SimulationDiverged, match=r"diverged at t = [0-9.]+ s") as info:
        cfg.problem().simulate()
    assert 0 < info.value.t <= 1.0


def test_trajectory_names_and_table(paper):
    traj = config_with(horizon=Horizon(T=0.1, dt=0.001)).problem().simulate()
    header, data = traj.table()
    assert header == ["t", "x1", "x2", "v1", "v2", "s", "u", "h"]
    assert data.shape == (101, 8)
    np.testing.assert_array_equal(traj["x2"], traj.z[:, 1])
    assert traj["x1"][0] == paper.initial_state[0]
    with pytest.raises(KeyError, match="no signal"):
        traj["nope"]
