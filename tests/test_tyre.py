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
