"""The unilateral tyre: the wheel leaves the road and lands again, the tyre never pulls, the
gradient stays exact for the discrete scheme away from the kinks, and the linear tyre is unchanged."""

import dataclasses

import numpy as np
import pytest

from ridecontrol.config import Config, load_config
from ridecontrol.gradcheck import check_gradient
from ridecontrol.params import Horizon, QuarterCarParams

from .test_half_car import EXAMPLE


def unilateral(config):
    vehicle = dataclasses.replace(config.model_params["vehicle"], tyre="unilateral")
    return config.replace(vehicle=vehicle)


def corners_total_tyre_force(trajectory):
    model = trajectory.model
    return [trajectory[f"tyre_load{c}"] + f0 for c, f0 in zip(model.corners, model.static_tyre_loads)]


@pytest.mark.parametrize("base", [Config(), load_config(EXAMPLE)], ids=["quarter_car", "half_car"])
def test_the_wheel_leaves_the_road_and_the_tyre_never_pulls(base):
    linear, lifted = base.problem().simulate(), unilateral(base).problem().simulate()
    model = lifted.model
    for c, total, total_linear in zip(model.corners, corners_total_tyre_force(lifted), corners_total_tyre_force(linear)):
        assert total.min() == 0.0  # never negative: exactly zero while airborne
        assert np.mean(total <= 0) > 0.2 and total_linear.min() < -1000.0  # the linear tyre pulls hard
    # in flight the wheel rises clear of the road: higher than the tyre's static deflection
    wheel, road = (("x1", "h") if model.n_inputs == 1 else ("x1f", "hf"))
    static_deflection = model.static_tyre_loads[0] / (model.vehicle.k1 if model.n_inputs == 1 else model.vehicle.k1f)
    airborne = corners_total_tyre_force(lifted)[0] == 0.0
    assert (lifted[wheel] - lifted[road])[airborne].max() > 2 * static_deflection
    # and it lands again: contact resumes after each flight
    assert np.count_nonzero(np.diff(airborne.astype(int)) == -1) >= 3


def test_the_linear_tyre_is_unchanged_to_the_digit():
    default = Config().problem()
    explicit = Config().replace(vehicle=QuarterCarParams(tyre="linear")).problem()
    u = np.random.default_rng(1).normal(0, 500, default.control_shape)
    assert np.array_equal(default.simulate(u).z, explicit.simulate(u).z)
    assert np.array_equal(default.gradient(u), explicit.gradient(u))


@pytest.mark.parametrize("base", [Config(), load_config(EXAMPLE)], ids=["quarter_car", "half_car"])
def test_the_gradient_is_exact_with_the_wheel_leaving_the_road(base):
    problem = unilateral(base).replace(horizon=Horizon(T=0.4, dt=0.001)).problem()
    u = np.random.default_rng(2).normal(0, 300, problem.control_shape)
    assert np.mean(corners_total_tyre_force(problem.simulate(u))[0] <= 0) > 0.1  # kinks are crossed
    check = check_gradient(problem, u)
    assert check.relative_error < 1e-6
    assert check.order == pytest.approx(2.0, abs=0.3)


def test_the_unilateral_optimum_is_reached_by_every_method():
    problem = unilateral(Config()).replace(horizon=Horizon(T=1.0)).problem()
    results = {m: problem.solve(m, max_iter=3000) for m in ("gn", "lbfgs")}
    assert all(r.success for r in results.values())
    assert results["gn"].cost == pytest.approx(results["lbfgs"].cost, rel=1e-6)


def with_bump_stops(config, travel):
    vehicle = dataclasses.replace(config.model_params["vehicle"], bump_stop_travel=travel)
    return config.replace(vehicle=vehicle)


@pytest.mark.parametrize("base, travel", [(Config(), 0.1), (load_config(EXAMPLE), 0.1)], ids=["quarter_car", "half_car"])
def test_bump_stops_limit_the_travel(base, travel):
    free = base.problem().simulate()
    stopped = with_bump_stops(base, travel).problem().simulate()
    for c in free.model.corners:
        d_free, d_stop = np.abs(free[f"deflection{c}"]), np.abs(stopped[f"deflection{c}"])
        assert d_free.max() > 1.5 * travel  # the free suspension runs well past the stops
        assert travel < d_stop.max() < d_free.max()
        on_stop = d_stop > travel
        assert np.all(stopped[f"bump_stop_force{c}"][~on_stop] == 0) and np.any(on_stop)
        # the stop pushes back: its force has the sign of the deflection beyond the travel
        assert np.all(np.sign(stopped[f"bump_stop_force{c}"][on_stop]) == np.sign(stopped[f"deflection{c}"][on_stop]))


@pytest.mark.parametrize("base", [Config(), load_config(EXAMPLE)], ids=["quarter_car", "half_car"])
def test_the_gradient_is_exact_on_the_bump_stops_and_off_the_road(base):
    problem = unilateral(with_bump_stops(base, 0.1)).replace(horizon=Horizon(T=0.6, dt=0.001)).problem()
    u = np.random.default_rng(3).normal(0, 300, problem.control_shape)
    traj = problem.simulate(u)
    assert any(np.any(traj[f"bump_stop_force{c}"] != 0) for c in traj.model.corners)  # the stops act
    check = check_gradient(problem, u)
    assert check.relative_error < 1e-6
    assert check.order == pytest.approx(2.0, abs=0.3)


def test_no_bump_stops_is_the_paper_car():
    u = np.random.default_rng(4).normal(0, 500, Config().problem().control_shape)
    far = with_bump_stops(Config(), 10.0).problem()  # stops that are never reached
    assert np.array_equal(far.simulate(u).z, Config().problem().simulate(u).z)
    assert np.allclose(far.gradient(u), Config().problem().gradient(u), rtol=1e-14, atol=0)
