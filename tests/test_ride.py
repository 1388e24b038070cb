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
    assert m["mean_power"] == pytest.approx(np.mean(traj.u_grid[:, 0] * (traj["v2"] - traj["v1"])))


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
