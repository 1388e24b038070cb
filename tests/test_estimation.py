"""Sensors, the extended Kalman filter and output feedback (ridecontrol.estimation)."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from ridecontrol import load_config
from ridecontrol.cli import main
from ridecontrol.comparison import compare
from ridecontrol.config import Config
from ridecontrol.controllers import ControllerParams, build_controllers, design_all
from ridecontrol.errors import ConfigError
from ridecontrol.estimation.ekf import estimate, linearisation_residual, make_filter, nees_bounds
from ridecontrol.estimation.feedback import EstimatedStatePolicy, output_feedback
from ridecontrol.estimation.params import EstimatorParams, SensorParams
from ridecontrol.estimation.sensors import Sensors

from .conftest import write

ISO = """
[road]
kind = "iso8608"
road_class = "{cls}"
speed = 20.0
seed = {seed}
n_waves = 200

[initial_state]
at_rest = true

[horizon]
T = {T}
dt = 0.001
"""


def iso_config(T=1.0, seed=1, cls="C", model=None, extra=""):
    text = ISO.format(T=T, seed=seed, cls=cls) + extra
    if model:
        text = f'[model]\nkind = "{model}"\n' + text
    import tomllib

    return Config.from_dict(tomllib.loads(text))


def no_noise(model):
    return SensorParams(noise={n: 0.0 for n in Sensors(model).names})


def known_start(model, road="known"):
    """The initial state (and road heights) known exactly: zero spread."""
    roads = [] if road == "known" else [model.road_input_names[i] for i in (0, 2)[:len(model.corners)]]
    return {n: 0.0 for n in list(model.state_names) + roads}


@pytest.mark.parametrize("model,road,filter", [("quarter_car", "known", "ekf"), ("half_car", "known", "ekf"),
                                               ("quarter_car", "known", "ukf"), ("half_car", "known", "ukf")])
def test_zero_noise_and_known_start_track_the_true_state_to_rounding(model, road, filter):
    config = iso_config(model=model)
    problem = config.problem()
    params = EstimatorParams(road=road, initial_error=False, initial_std=known_start(problem.model, road), filter=filter)
    result = estimate(problem, no_noise(problem.model), params)
    scale = np.abs(result.x_true).max(axis=0) + 1e-300
    assert np.max(np.abs(result.errors) / scale) < 1e-12


@pytest.mark.parametrize("model", ["quarter_car", "half_car"])
def test_zero_noise_keeps_an_exact_start_exact_while_the_filter_updates(model):
    """The default initial spread (P > 0, gains not zero) but no error and no noise: every innovation is
    rounding, so the estimate stays on the truth."""
    problem = iso_config(model=model).problem()
    result = estimate(problem, no_noise(problem.model), EstimatorParams(initial_error=False))
    scale = np.abs(result.x_true).max(axis=0)
    assert np.max(np.abs(result.errors) / scale) < 1e-9
    assert np.all(np.einsum("kii->ki", result.P)[-1] > 0)


def test_zero_noise_output_feedback_equals_full_state_feedback():
    config = iso_config()
    problem = config.problem()
    policies = design_all(build_controllers(ControllerParams(), ("skyhook", "lqr")), problem)
    for policy in policies:
        true = policy.run(problem)
        params = EstimatorParams(initial_error=False, initial_std=known_start(problem.model))
        est = EstimatedStatePolicy(policy, problem, no_noise(problem.model), params).run(problem)
        np.testing.assert_allclose(est.u, true.u, rtol=0, atol=1e-9 * np.abs(true.u).max())
        np.testing.assert_allclose(est.z, true.z, rtol=0, atol=1e-12)


def _fd_check(f, x, J, eps):
    for j in range(len(x)):
        d = np.zeros_like(x)
        d[j] = eps[j]
        col = (f(x + d) - f(x - d)) / (2 * eps[j])
        np.testing.assert_allclose(J[:, j], col, rtol=2e-5, atol=2e-6 * np.abs(J).max())


@pytest.mark.parametrize("model,road", [("quarter_car", "known"), ("quarter_car", "iso8608"), ("half_car", "iso8608")])
def test_estimator_jacobians_against_finite_differences(model, road):
    config = iso_config(model=model)
    problem = config.problem()
    sensors = Sensors(problem.model, SensorParams(), problem.dt)
    ekf = make_filter(problem.model, sensors, EstimatorParams(road=road), problem.dt, problem.road, problem.W,
                      problem.z0)
    traj = problem.simulate(np.full((problem.n_steps, problem.model.n_inputs), 150.0))
    k = 400
    x = np.concatenate([traj.z[k], traj.w[k, [ih for ih, _ in ekf.wheels]]])
    x[:problem.model.n_states] += 1e-4  # off the trajectory: s and the deflection rate away from zero
    u = np.full(problem.model.n_inputs, 150.0)
    ekf.x = x.copy()
    ekf.predict(k, u)
    eps = np.full(len(x), 1e-7)
    _fd_check(lambda y: ekf.transition(k, y, u), x, ekf.Phi, eps)
    y, H, _ = ekf.measurement(k, x, u)
    _fd_check(lambda y: ekf.measurement(k, y, u)[0], x, H, eps)


def test_sensor_noise_is_reproducible_from_its_seed():
    config = iso_config()
    problem = config.problem()
    traj = problem.simulate()
    a = Sensors(problem.model, SensorParams(seed=5), problem.dt).along(traj)
    b = Sensors(problem.model, SensorParams(seed=5), problem.dt).along(traj)
    c = Sensors(problem.model, SensorParams(seed=6), problem.dt).along(traj)
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.allclose(a[1], c[1])
    s = Sensors(problem.model, SensorParams(seed=5), problem.dt)
    noise = a[1] - a[0]
    np.testing.assert_allclose(noise.std(axis=0), s.noise, rtol=0.1)  # 0.05 m/s^2, 0.05 m/s^2, 0.2 mm
    assert s.names == ["body_acceleration", "wheel_acceleration", "deflection"]
    assert s.noise.tolist() == [0.05, 0.05, 2e-4]


def test_sample_times_and_bias():
    config = iso_config()
    problem = config.problem()
    traj = problem.simulate()
    s = Sensors(problem.model, SensorParams(sample_time={"deflection": 0.005}, bias={"body_acceleration": 0.1},
                                            noise={"body_acceleration": 0.0}), problem.dt)
    true, measured = s.along(traj)
    d = s.names.index("deflection")
    assert np.isfinite(measured[::5, d]).all() and np.isnan(measured[1::5, d]).all()
    a = s.names.index("body_acceleration")
    np.testing.assert_allclose(measured[:, a] - true[:, a], 0.1, rtol=0, atol=1e-12)


def test_state_true_reproduces_the_full_state_results_to_the_digit():
    config = iso_config(T=0.5)
    problem = config.problem()
    names = ("passive", "skyhook", "lqr")
    base = compare(problem, build_controllers(ControllerParams(), names))
    same = compare(problem, build_controllers(ControllerParams(state="true"), names), sensors=SensorParams(),
                   estimator=EstimatorParams())
    for a, b in zip(base, same):
        assert not isinstance(b.policy, EstimatedStatePolicy)
        np.testing.assert_array_equal(a.trajectory.z, b.trajectory.z)
        assert a.cost == b.cost and a.metrics == b.metrics
    # and "estimated" wraps only the controllers that read the state
    est = compare(problem, build_controllers(ControllerParams(state="estimated"), names))
    assert [isinstance(e.policy, EstimatedStatePolicy) for e in est] == [False, True, True]
    assert est[0].cost == base[0].cost


def test_nees_is_consistent_over_seeded_runs():
    """Ten seeded runs (road, sensor noise and initial error): the NEES averaged over the runs at each step,
    then over time, lies inside the 95 % interval of an average over ten runs."""
    runs, nees = 10, []
    for r in range(runs):
        problem = iso_config(T=1.0, seed=300 + r).problem()
        result = estimate(problem, SensorParams(seed=400 + r), EstimatorParams())
        nees.append(result.nees()[1:])
    lo, hi = nees_bounds(5, runs)
    average = np.mean(nees, axis=0)
    assert lo <= average.mean() <= hi


def test_config_errors_name_the_key(tmp_path, capsys):
    for text, key in (('[sensors]\nsignals = ["pitch_acceleration"]\n', "sensors.signals"),
                      ('[sensors]\nnoise = {deflection = -1.0}\n', "sensors.noise.deflection"),
                      ('[sensors]\nsample_time = {deflection = 0.0015}\n', "sensors.sample_time.deflection"),
                      ('[estimator]\nprocess_noise = {q = 1.0}\n', "estimator.process_noise.q"),
                      ('[estimator]\nlinearisation_noise = "yes"\n', "estimator.linearisation_noise"),
                      ('[estimator]\nfilter = "pf"\n', "estimator.filter"),
                      ('[estimator]\nfilter = "ukf"\nlinearisation_noise = true\n', "estimator.filter"),
                      ('[controllers]\nstate = "estimate"\n', "controllers.state")):
        path = write(tmp_path, text, "bad.toml")
        out = tmp_path / "out"
        code = main(["estimate", "--config", str(path), "--out", str(out)])
        assert code == 2, text
        assert key in capsys.readouterr().err
        assert not out.exists()


def test_estimate_command_writes_table_summary_and_figure(tmp_path, capsys):
    path = write(tmp_path, ISO.format(T=0.5, seed=3, cls="C"), "case.toml")
    out = tmp_path / "est"
    assert main(["estimate", "--config", str(path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["estimation"]["rms_error"]) == {"x1", "x2", "v1", "v2", "s"}
    assert summary["estimation"]["nees"]["n_states"] == 5
    for name in ("estimation.csv", "estimation.units.json", "estimation.png", ".ridecontrol.json"):
        assert (out / name).exists()
    units = json.loads((out / "estimation.units.json").read_text())["columns"]
    assert units["s_est"] == "m" and units["body_acceleration_measured"] == "m/s^2"
    assert "NEES" in capsys.readouterr().out


def test_estimate_on_a_measured_record(tmp_path, capsys):
    """A record in the identify format (t, u, h, hdot, the measured signals; here the states too, so that
    the errors can be reported) gives the same estimate as the simulated run it was written from."""
    from ridecontrol.io import write_csv

    config_path = write(tmp_path, ISO.format(T=0.5, seed=3, cls="C"), "case.toml")
    problem = load_config(config_path).problem()
    traj = problem.simulate()
    sensors = Sensors(problem.model, SensorParams(), problem.dt)
    _, measured = sensors.along(traj)
    columns = {"t": traj.t, "u": np.zeros(len(traj.t)), "h": traj.w[:, 0], "hdot": traj.w[:, 1]}
    columns |= {n: measured[:, i] for i, n in enumerate(sensors.names)}
    columns |= {n: traj.z[:, i] for i, n in enumerate(problem.model.state_names)}
    record = write_csv(tmp_path / "record.csv", list(columns), list(columns.values()))
    out = tmp_path / "est"
    assert main(["estimate", "--config", str(config_path), "--record", str(record), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())["estimation"]
    simulated = estimate(problem).summary()
    s_record, s_simulated = summary["rms_error"]["s"]["value"], simulated["rms_error"]["s"]["value"]
    assert s_record < 0.05 * summary["rms_error"]["s"]["rms_of_state"]
    assert s_record == pytest.approx(s_simulated, rel=0.2)  # the record's road is an interpolant of its samples
    assert main(["estimate", "--config", str(config_path), "--record", str(tmp_path / "missing.csv"),
                 "--out", str(tmp_path / "x")]) == 2


def test_compare_with_the_estimated_state_writes_the_estimates(tmp_path, capsys):
    text = ISO.format(T=0.3, seed=3, cls="C") + """
[controllers]
state = "estimated"
names = ["passive", "skyhook", "mpc"]

[controllers.mpc]
horizon = 0.05
"""
    path = write(tmp_path, text, "case.toml")
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())["controllers"]
    assert "state" not in summary["passive"]["design"]
    for name in ("skyhook", "mpc"):
        design = summary[name]["design"]
        assert design["state"] == "estimated"
        assert design["estimation"]["rms_error"]["s"] < 0.05 * 0.01
        assert design["estimate_and_plan_time"]["samples"] == 300
        assert (out / f"estimation_{name}.csv").exists()
    assert not (out / "estimation_passive.csv").exists()
    assert "solve_time" in summary["mpc"]["design"]


def test_an_interrupted_estimate_publishes_nothing(tmp_path, signal_dispositions):
    import subprocess
    import sys

    path = write(tmp_path, ISO.format(T=60.0, seed=3, cls="C"), "long.toml")
    out = tmp_path / "est"
    proc = subprocess.Popen([sys.executable, "-m", "ridecontrol.cli", "estimate", "--config", str(path), "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()  # the filter starts
    assert "estimating" in line
    import signal
    import time

    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".est")]


def test_the_second_order_terms_are_the_mean_and_spread_of_what_the_linearisation_misses():
    """At a state where the Bouc-Wen rate is curved (|s| and |dd| large) and a wide covariance, the
    prediction's remainder F(x + e) - F(x) - Phi e over e ~ N(0, P) (Monte Carlo) has the mean and
    the variance that ``linearisation_noise`` adds; on a linear car (beta = gamma = 0: ds/dt = a dd) both vanish."""
    problem = iso_config(T=0.5, seed=5).problem()
    Z = problem.simulate().z
    k = int(np.argmax(np.abs(Z[:, 4] * (Z[:, 3] - Z[:, 2]))))
    sensors = Sensors(problem.model, SensorParams(), problem.dt)
    params = EstimatorParams(initial_error=False, linearisation_noise=True)
    ekf = make_filter(problem.model, sensors, params, problem.dt, problem.road, problem.W, Z[k])
    P = np.diag(np.array([2e-3, 2e-3, 5e-2, 5e-2, 4e-3]) ** 2)
    ekf.P, u = P.copy(), np.zeros(1)
    x, mean = ekf.x.copy(), ekf.transition(k, ekf.x, u)
    bias, Q = ekf.second_order(k, u, mean)
    ekf.predict(k, u)
    Phi = ekf.Phi
    e = np.random.default_rng(8).multivariate_normal(np.zeros(5), P, size=4000)
    r = np.array([ekf.transition(k, x + ei, u) - mean - Phi @ ei for ei in e])
    spread = r.std(axis=0) / np.sqrt(len(r))
    assert abs(bias[4]) > 20 * spread[4]                     # a bias well resolved by the sample
    np.testing.assert_allclose(bias[4], r[:, 4].mean(), rtol=0.1)
    assert 0.5 < Q[4, 4] / r[:, 4].var() < 2.0               # cross terms are left out of Q
    linear = iso_config(T=0.5, seed=5, extra="[bouc_wen]\nbeta = 0.0\ngamma = 0.0\n").problem()
    lin = make_filter(linear.model, Sensors(linear.model, SensorParams(), linear.dt), params, linear.dt,
                      linear.road, linear.W, Z[k])
    lin.P = P.copy()
    bias, Q = lin.second_order(k, u, lin.transition(k, lin.x, u))
    assert np.abs(bias).max() < 1e-15 and np.abs(Q).max() < 1e-28


def test_the_linearisation_residual_is_the_hysteresis_curvature_and_vanishes_on_a_linear_car():
    runs = lambda extra: [(iso_config(T=1.5, seed=700 + r, extra=extra).problem(), SensorParams(seed=800 + r))  # noqa: E731
                          for r in range(2)]
    curved = linearisation_residual(runs(""), t_from=0.5)
    linear = linearisation_residual(runs("[bouc_wen]\nbeta = 0.0\ngamma = 0.0\n"), t_from=0.5)
    assert set(curved) == {"x1", "x2", "v1", "v2", "s"}
    assert curved["s"] > 1e-24 and curved["s"] == max(curved.values())   # the Bouc-Wen rate's remainder leads
    assert max(linear.values()) < 1e-6 * curved["s"]                    # the linear car's is rounding


def _mpc_feedback(problem, mpc_settings, sensors, estimator, compiled):
    from ridecontrol.controllers import MPC

    params = ControllerParams(names=("mpc",), settings={"mpc": mpc_settings})
    policy = EstimatedStatePolicy(MPC(params).design(problem), problem, sensors, estimator)
    policy.use_compiled = compiled
    return policy, policy.run(problem)


@pytest.mark.parametrize("model,sample_time,mpc_sample_time", [
    ("quarter_car", {}, 0.001),
    ("quarter_car", {"deflection": 0.002}, 0.001),  # a signal missing every other step
    ("quarter_car", {"body_acceleration": 0.002}, 0.002),  # mpc holding its force over two steps
    ("half_car", {"deflection": 0.002}, 0.001),
])
def test_the_compiled_output_feedback_loop_is_the_python_loop(model, sample_time, mpc_sample_time):
    """kernels/output_feedback.py against EstimatedStatePolicy.run_python: the same run to rounding
    (states, forces, estimates, covariances, signals), 0.3 s with 0.1 s of preview."""
    problem = iso_config(T=0.3, model=model).problem()
    hysteresis = problem.model.state_names[problem.model.hysteresis_states[0]]
    sensors = SensorParams(sample_time=sample_time, bias={"deflection": 1e-4})
    estimator = EstimatorParams(process_noise={hysteresis: 1e-21})
    settings = {"horizon": 0.1, "sample_time": mpc_sample_time}
    fast, a = _mpc_feedback(problem, settings, sensors, estimator, True)
    slow, b = _mpc_feedback(problem, settings, sensors, estimator, False)
    assert fast.compiled() and not slow.compiled()

    def close(x, y):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-10 * np.abs(y).max())

    close(a.z, b.z)
    close(a.u, b.u)
    ea, eb = fast.estimation, slow.estimation
    for x, y in ((ea.x_hat, eb.x_hat), (ea.P, eb.P), (ea.y_true, eb.y_true), (ea.y_estimated, eb.y_estimated)):
        close(x, y)
    missing = np.isnan(eb.y_measured)
    np.testing.assert_array_equal(np.isnan(ea.y_measured), missing)
    close(ea.y_measured[~missing], eb.y_measured[~missing])
    for name, steps in sample_time.items():
        for j, signal in enumerate(eb.signal_names):
            if signal.startswith(name):
                assert missing[1::2, j].all() and not missing[::2, j].any()
    np.testing.assert_array_equal(fast.policy.gn_iterations, slow.policy.gn_iterations)
    # timed inside the loop: every step's estimator work, a plan per sample, reported as the Python loop does
    t = fast.info["estimate_and_plan_time"]
    assert t["samples"] == round(0.3 / mpc_sample_time) and t["sample_time_s"] == mpc_sample_time
    assert np.all(fast.estimate_times > 0) and np.all(fast.plan_times[::int(mpc_sample_time / 0.001)] > 0)
    assert 0 < t["median_s"] <= t["p99_s"] <= t["max_s"] and t["cpu"]["median_s"] > 0
    np.testing.assert_array_equal(fast.policy.solve_times, fast.plan_times[::int(mpc_sample_time / 0.001)])
    assert fast.info["solve_time"]["samples"] == t["samples"]


def test_only_mpc_on_the_papers_cost_with_the_known_road_takes_the_compiled_loop():
    from ridecontrol.controllers import MPC
    from ridecontrol.controllers.mpc import ObjectiveMPCPolicy

    problem = iso_config(T=0.1).problem()
    mpc = MPC(ControllerParams()).design(problem)
    lqr = design_all(build_controllers(ControllerParams(), ("lqr",)), problem)[0]
    wrap = lambda policy, **e: EstimatedStatePolicy(policy, problem, SensorParams(), EstimatorParams(**e))
    assert wrap(mpc).compiled() and wrap(mpc, process_noise={"s": 1e-21}).compiled()
    assert not wrap(mpc, road="iso8608").compiled()
    assert not wrap(mpc, linearisation_noise=True).compiled()
    assert not wrap(lqr).compiled()
    comfort = load_config(Path(__file__).resolve().parents[1] / "examples" / "comfort_iso_c.toml").problem()
    objective = MPC(ControllerParams()).design(comfort)
    assert isinstance(objective, ObjectiveMPCPolicy)
    assert not EstimatedStatePolicy(objective, comfort, SensorParams(), EstimatorParams()).compiled()
    with pytest.raises(ValueError, match="compiled output-feedback loop"):
        wrap(lqr).run_compiled(problem)


LINEAR_CAR = "[bouc_wen]\nbeta = 0.0\ngamma = 0.0\n"  # ds/dt = a dd: the car is linear, s observable


@pytest.mark.parametrize("model,road,tol", [("quarter_car", "known", 1e-9), ("half_car", "known", 1e-9),
                                            ("quarter_car", "iso8608", 1e-6), ("half_car", "iso8608", 1e-6)])
def test_the_unscented_filter_is_the_extended_one_on_a_linear_car(model, road, tol):
    """Both filters are exact for a linear-Gaussian model: the same estimates and covariances to rounding
    (with road states, to the extended filter's central differences in the road)."""
    problem = iso_config(T=0.5, model=model, extra=LINEAR_CAR).problem()
    ekf, ukf = (estimate(problem, SensorParams(), EstimatorParams(road=road, filter=f, process_noise={
        problem.model.state_names[0]: 1e-12})) for f in ("ekf", "ukf"))
    assert np.max(np.abs(ukf.x_hat - ekf.x_hat) / np.abs(ekf.x_true).max(axis=0)) < tol
    assert np.max(np.abs(ukf.P - ekf.P)) < tol * np.abs(ekf.P).max()


def test_the_unscented_filter_carries_the_curvature_the_linearisation_misses():
    """One prediction from a wide covariance where the Bouc-Wen rate is curved: the unscented mean moves
    off ``F(x)`` (the extended filter's mean) by the Monte Carlo mean of the remainder ``F(x + e) - F(x)
    - Phi e``, ``e ~ N(0, P)``, and its variance of s is the Monte Carlo one."""
    problem = iso_config(T=0.5, seed=5).problem()
    Z = problem.simulate().z
    k = int(np.argmax(np.abs(Z[:, 4] * (Z[:, 3] - Z[:, 2]))))
    sensors = Sensors(problem.model, SensorParams(), problem.dt)
    ekf, ukf = (make_filter(problem.model, sensors, EstimatorParams(initial_error=False, filter=f), problem.dt,
                            problem.road, problem.W, Z[k]) for f in ("ekf", "ukf"))
    P = np.diag(np.array([2e-3, 2e-3, 5e-2, 5e-2, 4e-3]) ** 2)
    u, x = np.zeros(1), Z[k].copy()
    for f in (ekf, ukf):
        f.P = P.copy()
        f.predict(k, u)
    mean, Phi = ekf.x, ekf.Phi
    e = np.random.default_rng(8).multivariate_normal(np.zeros(5), P, size=4000)
    Y = np.array([ekf.transition(k, x + ei, u) for ei in e])
    r = Y - mean - e @ Phi.T
    assert abs(r[:, 4].mean()) > 20 * r[:, 4].std() / np.sqrt(len(r))   # the curvature's bias, resolved
    np.testing.assert_allclose(ukf.x[4] - mean[4], r[:, 4].mean(), rtol=0.1)
    np.testing.assert_allclose(ukf.P[4, 4], Y[:, 4].var(), rtol=0.1)


def test_the_unscented_filter_runs_from_python_in_output_feedback_and_the_command(tmp_path, capsys):
    from ridecontrol.controllers import MPC

    problem = iso_config(T=0.1).problem()
    estimator = EstimatorParams(filter="ukf")
    mpc = MPC(ControllerParams(names=("mpc",), settings={"mpc": {"horizon": 0.05}})).design(problem)
    policy = EstimatedStatePolicy(mpc, problem, SensorParams(), estimator)
    assert not policy.compiled()                                         # the compiled loop is the EKF's
    with pytest.raises(ValueError, match="compiled output-feedback loop"):
        policy.run_compiled(problem)
    lqr = design_all(build_controllers(ControllerParams(), ("lqr",)), problem)[0]
    for p in (policy, EstimatedStatePolicy(lqr, problem, SensorParams(), estimator)):
        p.run(problem)
        assert p.info["estimation"]["rms_error"]["s"] < 1e-3
    path = write(tmp_path, ISO.format(T=0.3, seed=3, cls="C") + '[estimator]\nfilter = "ukf"\n', "case.toml")
    assert main(["estimate", "--config", str(path), "--out", str(tmp_path / "est")]) == 0
    assert "unscented Kalman filter" in capsys.readouterr().out
    summary = json.loads((tmp_path / "est" / "summary.json").read_text())
    assert summary["config"]["estimator"]["filter"] == "ukf"
