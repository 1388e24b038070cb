"""Ride metrics of a trajectory."""

from pathlib import Path

import numpy as np
import pytest

from ridecontrol.analysis import METRICS, ride_metrics
from ridecontrol.analysis.iso2631 import weighted_rms
from ridecontrol.config import Config
from ridecontrol.params import Horizon


@pytest.fixture(scope="module")
def passive():
    problem = Config().replace(horizon=Horizon(T=0.5, dt=0.001)).problem()
    return problem.simulate()


def test_metrics_of_the_passive_response(passive):
    m = ride_metrics(passive)
    assert list(m) == list(METRICS)
    acc = passive["body_acceleration"]
    assert m["rms_body_acceleration"] == pytest.approx(np.sqrt(np.mean(acc ** 2)))
    assert m["wk_rms_body_acceleration"] == pytest.approx(weighted_rms(acc, 0.001))
    assert m["max_suspension_travel"] == pytest.approx(np.abs(passive["x2"] - passive["x1"]).max())
    assert m["rms_force"] == m["peak_force"] == m["mean_power"] == m["at_bound_fraction"] == 0.0
    static = (40 + 300) * 9.80665
    assert passive.model.static_tyre_loads == pytest.approx((static,))
    tyre = passive["tyre_load"]
    assert m["rms_tyre_load_ratio"] == pytest.approx(np.sqrt(np.mean(tyre ** 2)) / static)
    assert m["contact_loss_fraction"] == pytest.approx(np.mean(tyre <= -static))
    assert 0 < m["contact_loss_fraction"] < 1  # the paper's 10 Hz, 3 cm harmonic lifts the wheel


def test_power_and_bound(passive):
    problem = Config().replace(horizon=Horizon(T=0.5, dt=0.001)).problem()
    u = np.full(problem.control_shape, 100.0)
    u[::2] = 250.0
    traj = problem.simulate(u)
    m = ride_metrics(traj, u_max=250.0)
    assert m["peak_force"] == 250.0
    # counted over the N steps (250 of 500 at the bound), not the N + 1 grid samples
    assert m["at_bound_fraction"] == 0.5 == np.mean(traj.u[:, 0] == 250.0)


def work_rate_on_a_fine_grid(config, u, substeps: int) -> float:
    """Mean of ``u(t) * ddot(t)`` over the horizon: the held force ``u`` simulated with ``substeps``
    RK4 steps per step and integrated by the trapezoidal rule on that grid (an independent quadrature)."""
    horizon = config.horizon
    fine = config.replace(horizon=Horizon(T=horizon.T, dt=horizon.dt / substeps)).problem()
    trajectory = fine.simulate(np.repeat(u, substeps, axis=0))
    rate = trajectory["deflection_rate"]
    held = trajectory.u[:, 0]  # constant over each fine step, so the trapezoid applies to ddot only
    return float(np.sum(held * 0.5 * (rate[:-1] + rate[1:])) * fine.dt / horizon.T)


def test_mean_power_is_the_work_of_the_held_force_per_time():
    """On the paper's optimum, against a quadrature on a grid 20 times finer; the sample mean of
    ``u_k * ddot(t_k)`` (the rate at the start of each hold) is several percent off."""
    config = Config()
    problem = config.problem()
    result = problem.solve()
    power = ride_metrics(result.trajectory)["mean_power"]
    reference = work_rate_on_a_fine_grid(config, result.u, 20)
    assert power == pytest.approx(reference, rel=1e-5)
    start_of_hold = np.mean(result.u[:, 0] * result.trajectory["deflection_rate"][:-1])
    assert abs(start_of_hold / reference - 1) > 0.03
    # over a window: the work of the steps from t = 2.5 s on, per their time
    late = ride_metrics(result.trajectory, t_from=2.5)["mean_power"]
    k = 2500
    d = result.trajectory["deflection"]
    assert late == pytest.approx(np.dot(result.u[k:, 0], d[k + 1:] - d[k:-1]) / 2.5, rel=1e-12)


def test_metrics_of_a_two_corner_model():
    """The half-car: worst-corner travel, total weight carried by the two tyres."""
    from ridecontrol.config import load_config
    from ridecontrol.models.quarter_car import STANDARD_GRAVITY

    config = load_config(Path(__file__).parents[1] / "examples" / "halfcar.toml")
    model = config.model()
    v = model.vehicle
    assert sum(model.static_tyre_loads) == pytest.approx((v.m2 + v.m1f + v.m1r) * STANDARD_GRAVITY)
    trajectory = config.problem().simulate()
    metrics = ride_metrics(trajectory)
    worst = max(np.max(np.abs(trajectory[f"deflection{c}"])) for c in model.corners)
    assert metrics["max_suspension_travel"] == worst
    assert all(np.isfinite(list(metrics.values())))
