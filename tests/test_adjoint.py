"""The discrete adjoint gives the exact gradient of the discrete cost."""

import numpy as np
import pytest

from ridecontrol.gradcheck import check_gradient
from ridecontrol.models import QuarterCar
from ridecontrol.params import Horizon

from .conftest import SMOOTH_BOUC_WEN, config_with


def central_difference(problem, u, d, h):
    return (problem.cost(u + h * d) - problem.cost(u - h * d)) / (2 * h)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_matches_central_differences_smooth_case(seed):
    """Without the sign() term the cost is smooth everywhere: no kink to step over."""
    problem = config_with(bouc_wen=SMOOTH_BOUC_WEN, horizon=Horizon(T=0.5, dt=0.001)).problem()
    rng = np.random.default_rng(seed)
    u = 500.0 * rng.standard_normal(problem.control_shape)
    d = 500.0 * rng.standard_normal(problem.control_shape)
    g = problem.gradient(u)
    fd = central_difference(problem, u, d, 1e-3)
    assert abs(fd - np.sum(g * d)) / abs(np.sum(g * d)) <= 1e-6


@pytest.mark.parametrize("seed", [3, 4])
def test_gradient_matches_central_differences_paper_model(seed, short_problem):
    """The paper's hysteresis with sign(); perturbations small enough to cross no kink."""
    rng = np.random.default_rng(seed)
    u = 300.0 * rng.standard_normal(short_problem.control_shape)
    d = rng.standard_normal(short_problem.control_shape)
    g = short_problem.gradient(u)
    fd = central_difference(short_problem, u, d, 1e-4)
    assert abs(fd - np.sum(g * d)) / abs(np.sum(g * d)) <= 1e-6


def test_taylor_remainder_is_second_order(short_problem, rng):
    u = 200.0 * rng.standard_normal(short_problem.control_shape)
    check = check_gradient(short_problem, u, seed=7)
    assert abs(check.order - 2.0) <= 0.2, check
    assert check.relative_error <= 1e-6


def test_taylor_test_detects_a_wrong_gradient(short_problem):
    """Sanity of the check itself: a gradient off by 1 % gives first order."""

    class Wrong:
        def __getattr__(self, name):
            return getattr(short_problem, name)

        def cost_and_gradient(self, u):
            J, g = short_problem.cost_and_gradient(u)
            return J, 1.01 * g

    check = check_gradient(Wrong(), seed=1)
    assert check.order < 1.5  # tends to 1 as the step shrinks
    assert check.relative_error > 1e-3


def test_gradient_is_exact_for_the_discrete_cost_at_zero_control(paper):
    problem = paper.replace(horizon=Horizon(T=1.0, dt=0.001)).problem()
    check = check_gradient(problem, None, seed=11)
    assert check.relative_error <= 1e-6
    assert abs(check.order - 2.0) <= 0.2


def test_work_counters(short_problem):
    short_problem.cost_and_gradient(None)
    short_problem.cost(None)
    assert (short_problem.n_forward, short_problem.n_adjoint) == (2, 1)


def test_initial_state_shape_is_checked():
    from ridecontrol.params import ConfigError
    from ridecontrol.problem import OptimalControlProblem
    from ridecontrol.roads import HarmonicRoad

    with pytest.raises(ConfigError, match="z0"):
        OptimalControlProblem(QuarterCar(), HarmonicRoad(), [0.0, 0.0])
