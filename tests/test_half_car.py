"""The half-car: a second model through the same kernels, adjoint, optimisers and CLI."""

import json
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ridecontrol.analysis import modes
from ridecontrol.cli import main
from ridecontrol.config import Config, load_config
from ridecontrol.models import MODELS, HalfCar, HalfCarParams, QuarterCar
from ridecontrol.params import BoucWenParams, Horizon, QuarterCarParams
from ridecontrol.plotting import response_figure
from ridecontrol.problem import OptimalControlProblem
from ridecontrol.roads import DelayedRoad, HarmonicRoad

from .conftest import SMOOTH_BOUC_WEN

EXAMPLE = Path(__file__).parents[1] / "examples" / "halfcar.toml"
SHORT = Horizon(T=0.5, dt=0.001)

#: Front and rear deliberately different, pitch inertia m2*a*b: the corners decouple.
DECOUPLED = HalfCarParams(m2=760.0, Iyy=760.0 * 1.15 * 1.45, a=1.15, b=1.45, V=17.0,
                          m1f=42.0, m1r=37.0, k1f=210000.0, k1r=190000.0, r1f=90.0, r1r=120.0,
                          k2f=19000.0, k2r=23500.0, r2f=1400.0, r2r=1700.0)


def half_car_problem(vehicle=None, bouc_wen=None, horizon=SHORT, road=None, **kwargs):
    model = HalfCar(vehicle, bouc_wen)
    return OptimalControlProblem(model, road or HarmonicRoad(), np.array(model.default_initial_state),
                                 horizon, **kwargs)


def quarter_cars(v: HalfCarParams, bouc_wen=None):
    """The front and rear quarter-cars the decoupled half-car splits into."""
    m_front, m_rear = v.m2 * v.b / v.wheelbase, v.m2 * v.a / v.wheelbase
    front = QuarterCarParams(m1=v.m1f, m2=m_front, k1=v.k1f, k2=v.k2f, r1=v.r1f, r2=v.r2f)
    rear = QuarterCarParams(m1=v.m1r, m2=m_rear, k1=v.k1r, k2=v.k2r, r1=v.r1r, r2=v.r2r)
    return QuarterCar(front, bouc_wen), QuarterCar(rear, bouc_wen)


def central_difference(problem, u, d, h):
    return (problem.cost(u + h * d) - problem.cost(u - h * d)) / (2 * h)


# --- the interface ----------------------------------------------------------------------

def test_registered_and_configurable_from_toml():
    assert MODELS["half_car"] is HalfCar
    config = Config.from_dict({"model": {"kind": "half_car"}, "vehicle": {"V": 25.0, "Iyy": 1200.0},
                               "initial_state": {"theta": 0.01}})
    model = config.model()
    assert isinstance(model, HalfCar)
    assert (model.vehicle.V, model.vehicle.Iyy) == (25.0, 1200.0)
    assert config.initial_state[HalfCar.state_names.index("theta")] == 0.01
    assert config.problem().control_shape == (5000, 2)
    again = Config.from_dict(tomllib.loads(config.to_toml()))
    assert again.to_dict() == config.to_dict()


def test_example_configuration_loads():
    config = load_config(EXAMPLE)
    assert config.model_kind == "half_car"
    assert config.horizon.T <= 2.0


def test_unknown_vehicle_key_names_the_key():
    from ridecontrol.params import ConfigError

    with pytest.raises(ConfigError) as error:
        Config.from_dict({"model": {"kind": "half_car"}, "vehicle": {"m1": 40.0}})
    assert error.value.key == "vehicle.m1"
    with pytest.raises(ConfigError) as error:
        Config.from_dict({"model": {"kind": "half_car"}, "vehicle": {"V": 0.0}})
    assert error.value.key == "vehicle.V"


def test_rear_road_is_the_front_road_one_wheelbase_later():
    model = HalfCar(HalfCarParams(a=1.1, b=1.5, V=13.0))
    road = HarmonicRoad()
    t = np.linspace(0.0, 1.0, 101)
    w = model.road_inputs(road, t)
    tau = 2.6 / 13.0
    np.testing.assert_array_equal(w[:, 0], road.h(t))
    np.testing.assert_array_equal(w[:, 1], road.hdot(t))
    after = t >= tau
    np.testing.assert_allclose(w[after, 2], road.h(t[after] - tau), rtol=0, atol=1e-15)
    np.testing.assert_allclose(w[after, 3], road.hdot(t[after] - tau), rtol=0, atol=1e-13)
    # before the rear wheel reaches the road's start it rolls on flat road at the start's height
    assert np.all(w[~after, 2] == road.h(0.0)) and np.all(w[~after, 3] == 0.0) and (~after).sum() == 20


def test_jacobian_matches_finite_differences_of_rhs():
    model = HalfCar()
    rng = np.random.default_rng(5)
    for _ in range(5):
        z = rng.standard_normal(10) * np.array([0.05, 0.05, 0.05, 0.02, 0.5, 0.5, 0.5, 0.2, 0.01, 0.01])
        u, w = 2000.0 * rng.standard_normal(2), 0.05 * rng.standard_normal(4)
        A, B = model.jacobians(z, u, w)
        # steps far smaller than |s| and |s*dd|: no sign() kink is crossed
        for j in range(10):
            e = 1e-7 * max(abs(z[j]), 1e-3)
            dz = np.zeros(10)
            dz[j] = e
            fd = (model.f(z + dz, u, w) - model.f(z - dz, u, w)) / (2 * e)
            np.testing.assert_allclose(A[:, j], fd, rtol=1e-6, atol=1e-6 * np.abs(A).max())
        for j in range(2):
            du = np.zeros(2)
            du[j] = 1.0
            fd = (model.f(z, u + du, w) - model.f(z, u - du, w)) / 2.0
            np.testing.assert_allclose(B[:, j], fd, rtol=1e-9, atol=1e-15)


def test_outputs_are_consistent_with_the_state_derivative():
    """body_acceleration and pitch_acceleration are dvb/dt and domega/dt of rhs."""
    problem = half_car_problem()
    rng = np.random.default_rng(2)
    traj = problem.simulate(1000.0 * rng.standard_normal(problem.control_shape))
    k = 123
    f = problem.model.f(traj.z[k], traj.u[k], traj.w[k])
    assert traj["body_acceleration"][k] == pytest.approx(f[6], rel=1e-12)
    assert traj["pitch_acceleration"][k] == pytest.approx(f[7], rel=1e-12)
    v = problem.model.vehicle
    assert traj["body_acceleration_front"][k] == pytest.approx(f[6] - v.a * f[7], rel=1e-12)
    assert traj["wheel_acceleration_rear"][k] == pytest.approx(f[5], rel=1e-12)


# --- the adjoint ------------------------------------------------------------------------

@pytest.mark.parametrize("bouc_wen, seed", [(SMOOTH_BOUC_WEN, 0), (None, 1), (None, 2)])
def test_adjoint_gradient_matches_central_differences(bouc_wen, seed):
    problem = half_car_problem(bouc_wen=bouc_wen)
    rng = np.random.default_rng(seed)
    u = 300.0 * rng.standard_normal(problem.control_shape)
    d = rng.standard_normal(problem.control_shape)
    g = problem.gradient(u)
    assert g.shape == (problem.n_steps, 2)
    # J ~ 1e5 against dJ/du.d ~ 0.1: a 0.1 N step keeps round-off (~eps J / h) well below 1e-6,
    # and is still small enough not to step over a sign() kink of the hysteresis
    fd = central_difference(problem, u, d, 0.1)
    assert abs(fd - np.sum(g * d)) / abs(np.sum(g * d)) <= 1e-6


# --- the decoupled half-car is two quarter-cars -----------------------------------------

def corner_states(z, lever, c):
    """Half-car states, shape (n, 10), seen as the quarter-car states (x1, x2, v1, v2, s) of corner c."""
    return np.column_stack([z[:, c], z[:, 2] + lever * z[:, 3], z[:, 4 + c], z[:, 6] + lever * z[:, 7], z[:, 8 + c]])


class RearRoad(DelayedRoad):
    """The front road ``delay`` later, flat at its starting height before the rear wheel reaches the start."""

    def h(self, t):
        t = np.asarray(t, dtype=float) - self.delay
        return self.road.h(np.maximum(t, 0.0))

    def hdot(self, t):
        t = np.asarray(t, dtype=float) - self.delay
        return np.where(t < 0.0, 0.0, self.road.hdot(np.maximum(t, 0.0)))


@pytest.mark.parametrize("bouc_wen", [None, BoucWenParams(alpha=0.3, a=1.2, beta=300.0, gamma=50.0, p=1.5)])
def test_decoupled_half_car_is_two_quarter_cars(bouc_wen):
    v = DECOUPLED
    road = HarmonicRoad(amplitudes=(0.05, 0.01), frequencies=(1.3, 8.0), phases=(0.2, -1.0))
    rear_road = RearRoad(road, v.delay)
    horizon = Horizon(T=1.0, dt=0.001)
    rng = np.random.default_rng(11)
    u = 800.0 * rng.standard_normal((horizon.n_steps, 2))
    half = half_car_problem(v, bouc_wen, horizon, road)
    z0 = 1e-3 * np.array([1.0, -2.0, 3.0, 0.5, 20.0, -10.0, 40.0, 5.0, 1.0, -0.5])
    half.z0[:] = z0
    traj = half.simulate(u)
    for c, (qc, qroad, lever) in enumerate(zip(quarter_cars(v, bouc_wen), (road, rear_road), (-v.a, v.b))):
        z0_quarter = corner_states(z0[None, :], lever, c)[0]
        quarter = OptimalControlProblem(qc, qroad, z0_quarter, horizon).simulate(u[:, c])
        expected = quarter.z
        got = corner_states(traj.z, lever, c)
        assert np.max(np.abs(got - expected) / np.abs(expected).max(axis=0)) <= 1e-9
        where = ("front", "rear")[c]
        for name in ("deflection", "restoring_force", "tyre_load"):
            np.testing.assert_allclose(traj[f"{name}_{where}"], quarter[name], rtol=0,
                                       atol=1e-9 * np.abs(quarter[name]).max())
        np.testing.assert_allclose(traj[f"body_acceleration_{where}"], quarter["body_acceleration"],
                                   rtol=0, atol=1e-9 * np.abs(quarter["body_acceleration"]).max())


def test_four_modes_and_decoupled_modes_are_the_quarter_cars_modes():
    assert len(modes(HalfCar())) == 4
    half = modes(HalfCar(DECOUPLED))
    quarter = sorted(modes(quarter_cars(DECOUPLED)[0]) + modes(quarter_cars(DECOUPLED)[1]),
                     key=lambda m: m.frequency_hz)
    assert len(half) == 4
    for h, q in zip(half, quarter):
        assert h.frequency_hz == pytest.approx(q.frequency_hz, rel=1e-9)
        assert h.damping_ratio == pytest.approx(q.damping_ratio, rel=1e-9)


def test_pitch_inertia_couples_the_corners():
    """Away from Iyy = m2*a*b the modes are no longer the quarter-cars' ones."""
    coupled = replace(DECOUPLED, Iyy=0.7 * DECOUPLED.Iyy)
    half = modes(HalfCar(coupled))
    quarter = sorted(modes(quarter_cars(coupled)[0]) + modes(quarter_cars(coupled)[1]),
                     key=lambda m: m.frequency_hz)
    assert abs(half[1].frequency_hz - quarter[1].frequency_hz) > 0.01


# --- optimisers, plotting, CLI ----------------------------------------------------------

def test_optimisers_reach_the_same_optimum_with_two_inputs():
    problem = half_car_problem(horizon=Horizon(T=0.3, dt=0.001))
    J0 = problem.cost(None)
    results = {m: problem.solve(m, max_iter=3000, tol=1e-13, gtol=1e-7) for m in ("lbfgs", "cg", "steepest")}
    best = results["lbfgs"]
    assert best.success and best.cost < 0.5 * J0
    for method, result in results.items():
        assert result.u.shape == (problem.n_steps, 2)
        assert np.all(np.diff(result.cost_history) <= 0), method
        assert result.cost == pytest.approx(best.cost, rel=1e-5), method


def test_bounds_hold_on_both_actuators():
    problem = half_car_problem(horizon=Horizon(T=0.3, dt=0.001), u_max=(2000.0, 1000.0))
    result = problem.solve("lbfgs", max_iter=200)
    assert np.all(np.abs(result.u[:, 0]) <= 2000.0 + 1e-9)
    assert np.all(np.abs(result.u[:, 1]) <= 1000.0 + 1e-9)
    assert np.abs(result.u[:, 1]).max() == pytest.approx(1000.0)  # the limit is active


def test_response_figure_draws_the_models_signals():
    traj = half_car_problem(horizon=Horizon(T=0.1, dt=0.001)).simulate()
    fig = response_figure(traj)
    axes = fig.axes
    assert len(axes) == len(HalfCar.plot_signals) == 4
    assert [line.get_label() for line in axes[0].get_lines()] == [HalfCar.signal_labels[n] for n in ("hf", "hr")]
    # pitch is drawn in degrees
    assert axes[3].get_ylabel() == f"{HalfCar.signal_labels['theta']} [deg]"
    assert axes[3].get_lines()[0].get_ydata() == pytest.approx(np.degrees(traj["theta"]), rel=1e-12)


def test_cli_modal_simulate_optimize(tmp_path, capsys):
    short = load_config(EXAMPLE).replace(horizon=Horizon(T=0.3, dt=0.001))
    config = tmp_path / "halfcar.toml"
    config.write_text(short.to_toml())
    assert main(["modal", "--config", str(EXAMPLE), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["modes"]) == 4
    assert main(["simulate", "--config", str(config), "--out", str(tmp_path / "sim")]) == 0
    assert "theta: peak" in capsys.readouterr().out
    assert (tmp_path / "sim" / "response.png").stat().st_size > 0
    assert main(["optimize", "--config", str(config), "--out", str(tmp_path / "opt"), "--quiet"]) == 0
    header = (tmp_path / "opt" / "control.csv").read_text().splitlines()[0]
    assert header == "t,u_front,u_rear"
    summary = json.loads((tmp_path / "opt" / "summary.json").read_text())
    assert summary["converged"] and summary["cost_optimal"] < summary["cost_uncontrolled"]
    for figure in ("cost_history", "control", "displacements", "hysteresis"):
        assert (tmp_path / "opt" / f"{figure}.png").stat().st_size > 0
    # reproduce reports the amplitudes of the model's response signals
    assert main(["reproduce", "--config", str(config), "--out", str(tmp_path / "rep"), "--quiet"]) == 0
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert {"ZB_uncontrolled", "ZB_controlled", "reduction_theta_percent", "reduction_x1r_percent"} <= set(summary)
