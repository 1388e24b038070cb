"""Identification: parameter sensitivities of the RK4 scheme, the benchmark system, fits and records."""

import json

import numpy as np
import pytest

from ridecontrol.cli import main
from ridecontrol.config import Config, load_config
from ridecontrol.identification import (Record, benchmark_config, benchmark_record, generate_record, identify,
                                        read_record, write_record)
from ridecontrol.identification.fit import Z_95
from ridecontrol.identification.simulator import RecordSimulator
from ridecontrol.models import MODELS, BoucWenBenchmark
from ridecontrol.params import ConfigError, Horizon

from .conftest import SMOOTH_BOUC_WEN

QUARTER_SIGNALS = ["x1", "s", "deflection", "deflection_rate", "wheel_acceleration", "body_acceleration"]


def _quarter_record(config, T=1.0, fs=500.0):
    """Inputs of a quarter-car record: the configured road and a sine of force; signals zero."""
    t = np.arange(0, T + 1e-12, 1 / fs)
    w = config.model().road_inputs(config.road, t)
    return Record(t=t, u=(300 * np.sin(7 * t))[:, None], road={"h": w[:, 0], "hdot": w[:, 1]},
                  signals={n: np.zeros_like(t) for n in QUARTER_SIGNALS})


def _benchmark_record(T=0.4):
    t = np.arange(0, T, 1 / 750)
    u = 50 * np.sin(2 * np.pi * 20 * t) + 30 * np.sin(2 * np.pi * 53 * t)
    return Record(t=t, u=u[:, None], signals={n: np.zeros_like(t) for n in ("y", "z", "body_acceleration")})


CASES = {
    "quarter_car": (lambda: Config(), _quarter_record, 0.001, (0.001, 0.002, 0.03, 0.04, 0.001)),
    "quarter_car_limits": (lambda: Config().with_values({"vehicle.tyre": "unilateral", "vehicle.bump_stop_travel": 0.05}),
                           _quarter_record, 0.001, (0.001, 0.002, 0.03, 0.04, 0.001)),
    "benchmark": (lambda: benchmark_config(**{"benchmark.nu": 1.5}), lambda c: _benchmark_record(), 1 / 3000,
                  (1e-4, 0.01, 2.0)),
}


def _half_car_record(config, T=0.6, fs=500.0):
    t = np.arange(0, T + 1e-12, 1 / fs)
    model = config.model()
    w = model.road_inputs(config.road, t)
    names = list(model.measurable())
    return Record(t=t, u=np.column_stack([300 * np.sin(7 * t), -200 * np.cos(5 * t)]),
                  road={n: w[:, j] for j, n in enumerate(model.road_input_names)},
                  signals={n: np.zeros_like(t) for n in names})


CASES["half_car"] = (lambda: Config(model_kind="half_car"), _half_car_record, 0.001,
                     (0.001, 0.001, 0.002, 0.001, 0.03, 0.03, 0.04, 0.01, 0.001, 0.001))
CASES["half_car_limits"] = (lambda: Config(model_kind="half_car").with_values(
    {"vehicle.tyre": "unilateral", "vehicle.bump_stop_travel": 0.05}), _half_car_record, 0.001,
    (0.001, 0.001, 0.002, 0.001, 0.03, 0.03, 0.04, 0.01, 0.001, 0.001))


def _runner(config, record, dt, z0, keys):
    model = config.model()
    sim = RecordSimulator(model, record, dt, keys)
    model_keys = [k for k in keys if not k.startswith("initial_state.")]

    def run(theta, sensitivities=False):
        values = dict(zip(keys, theta))
        z = np.array(z0, dtype=float)
        for k in keys:
            if k.startswith("initial_state."):
                z[model.state_index(k.split(".")[1])] = values[k]
        return sim.run(model.with_parameters({k: values[k] for k in model_keys}), z, sensitivities)

    theta0 = np.array([model.parameter_values()[k] if k in model_keys else z0[model.state_index(k.split(".")[1])]
                       for k in keys])
    return run, theta0


@pytest.mark.parametrize("case", sorted(CASES))
def test_sensitivities_match_central_differences_for_every_parameter(case):
    """Every declared parameter and every initial state: the sensitivity against a central difference."""
    make, make_record, dt, z0 = CASES[case]
    config = make()
    model = config.model()
    keys = list(model.parameters) + [f"initial_state.{n}" for n in model.state_names]
    run, theta0 = _runner(config, make_record(config), dt, z0, keys)
    assert_sensitivities_match_central_differences(run, theta0, keys)


def assert_sensitivities_match_central_differences(run, theta0, keys, rtol=1e-5):
    """``run(theta, sensitivities) -> (y, dy/dtheta)``: each column of ``dy`` against central differences."""
    _, dy = run(theta0, True)
    for j, key in enumerate(keys):
        h = 1e-6 * max(abs(theta0[j]), 1e-3)
        plus, minus = theta0.copy(), theta0.copy()
        plus[j] += h
        minus[j] -= h
        fd = (run(plus)[0] - run(minus)[0]) / (2 * h)
        scale = np.abs(fd).max()
        assert scale > 0, key
        assert np.abs(fd - dy[:, :, j]).max() <= rtol * scale, key


def test_sensitivity_taylor_remainder_is_second_order():
    """Smooth Bouc-Wen (no sign() kinks): |y(theta + h d) - y(theta) - h J d| falls as h**2."""
    config = Config().replace(bouc_wen=SMOOTH_BOUC_WEN)
    model = config.model()
    keys = list(model.parameters) + ["initial_state.x1", "initial_state.s"]
    run, theta0 = _runner(config, _quarter_record(config, T=0.5), 0.001, (0.001, 0.002, 0.03, 0.04, 0.001), keys)
    y0, dy = run(theta0, True)
    direction = np.random.default_rng(3).uniform(-1, 1, len(keys)) * np.maximum(np.abs(theta0), 1e-3)
    direction[keys.index("bouc_wen.beta")] = 0.0  # beta = 0: any change brings the sign() term back
    remainders = []
    for h in (1e-2, 5e-3, 2.5e-3):
        remainders.append(np.abs(run(theta0 + h * direction)[0] - y0 - h * dy @ direction).max())
    ratios = np.array(remainders[:-1]) / np.array(remainders[1:])
    assert np.all((ratios > 3.6) & (ratios < 4.4)), ratios


def test_sensitivity_sweep_is_the_rk4_forward_sweep():
    """With and without sensitivities the states and signals are the problem's simulation at the samples,
    bit for bit."""
    config = Config().replace(horizon=Horizon(T=1.0, dt=0.001))
    problem = config.problem()
    trajectory = problem.simulate()
    t = trajectory.t[::2]
    w = problem.model.road_inputs(config.road, t)
    signals = ["x1", "deflection", "body_acceleration"]
    record = Record(t=t, u=np.zeros((t.size, 1)), road={"h": w[:, 0], "hdot": w[:, 1]},
                    signals={n: t for n in signals})
    sim = RecordSimulator(problem.model, record, 0.001, ("vehicle.k2", "initial_state.s"))
    sim.W[:] = problem.W  # the same road inputs: the comparison is of the steps alone
    Z, y, _ = sim.states(problem.model, problem.z0, False)
    Z_sens, y_sens, _ = sim.states(problem.model, problem.z0, True)
    np.testing.assert_array_equal(Z, trajectory.z[::2])
    np.testing.assert_array_equal(Z_sens, Z)
    np.testing.assert_array_equal(y_sens, y)
    outputs = trajectory.outputs
    np.testing.assert_allclose(y[:, 1], trajectory.z[::2, 1] - trajectory.z[::2, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(y[:, 2], outputs["body_acceleration"][::2], rtol=1e-12, atol=1e-12)


def test_every_model_that_declares_parameters_has_their_derivative():
    for cls in MODELS.values():
        model = cls()
        if model.parameters:
            assert model.offers("parameters")
            out = np.empty((model.n_states, len(model.parameters)))
            model.dfdp(np.full(model.n_states, 0.01), np.ones(model.n_inputs), np.zeros(len(model.road_input_names)),
                       model.p, out)
            assert np.all(np.isfinite(out))
            assert set(model.parameter_values()) == set(model.parameters)
            # a fit that leaves the last parameter (the costly exponent) alone asks for a column fewer
            fewer = np.full((model.n_states, len(model.parameters) - 1), np.nan)
            model.dfdp(np.full(model.n_states, 0.01), np.ones(model.n_inputs), np.zeros(len(model.road_input_names)),
                       model.p, fewer)
            np.testing.assert_array_equal(fewer, out[:, :-1])


# --- the benchmark system -------------------------------------------------------------


def test_benchmark_system_is_registered_and_follows_its_equations():
    model = MODELS["bouc_wen_benchmark"]()
    z, u = np.array([1e-3, 0.2, 30.0]), np.array([12.0])
    b = model.benchmark
    f = model.f(z, u, ())
    zdot = b.alpha * z[1] - b.beta * (b.gamma * abs(z[1]) * abs(z[2]) ** (b.nu - 1) * z[2]
                                       + b.delta * z[1] * abs(z[2]) ** b.nu)
    np.testing.assert_allclose(f, [z[1], (u[0] - b.kL * z[0] - b.cL * z[1] - z[2]) / b.mL, zdot], rtol=1e-14)


def test_benchmark_multisine_has_the_benchmark_band_and_level():
    noisy, clean = benchmark_record(n=8192, seed=1)
    u = noisy.u[:, 0]
    assert u.size == 8192 and noisy.dt == pytest.approx(1 / 750)
    assert np.std(u) == pytest.approx(50.0, rel=1e-12)
    spectrum = np.abs(np.fft.rfft(u))
    f = np.fft.rfftfreq(u.size, 1 / 750)
    excited = f[spectrum > 1e-6 * spectrum.max()]
    assert excited.min() == pytest.approx(5.0, abs=750 / 8192) and excited.max() == pytest.approx(150, abs=750 / 8192)
    noise = noisy.signals["y"] - clean.signals["y"]
    assert np.std(noise) == pytest.approx(8e-6, rel=0.05)


@pytest.fixture(scope="module")
def benchmark_start():
    truth = BoucWenBenchmark().parameter_values()
    off = {"benchmark.mL": 1.5, "benchmark.cL": 0.5, "benchmark.kL": 1.4, "benchmark.alpha": 0.6,
           "benchmark.gamma": 1.5, "benchmark.delta": 0.5}
    return truth, benchmark_config(**{k: truth[k] * f for k, f in off.items()}), \
        {k: (-10.0, 10.0) if k == "benchmark.delta" else None for k in off}


def test_benchmark_recovered_from_starts_50_percent_off(benchmark_start):
    truth, start, parameters = benchmark_start
    noisy, clean = benchmark_record(n=2000, seed=3)
    result = identify(start, clean, parameters)
    for key, value in result.estimates.items():
        assert value == pytest.approx(truth[key], rel=1e-6), key
    result = identify(start, noisy, parameters)
    for key, value in result.estimates.items():
        assert abs(value - truth[key]) < 5 * result.std_errors[key], key
        assert value == pytest.approx(truth[key], rel=0.02), key
    assert result.fit["y"]["rmse"] == pytest.approx(8e-6, rel=0.1)  # at the noise floor
    assert not result.warnings


def test_beta_gamma_delta_of_the_benchmark_are_not_separately_identifiable():
    _, clean = benchmark_record(n=600, seed=2)
    keys = {"benchmark.beta": None, "benchmark.gamma": None, "benchmark.delta": (-5.0, 5.0)}
    result = identify(benchmark_config(), clean, keys)
    assert any("singular" in w for w in result.warnings)
    assert all(np.isinf(se) for se in result.std_errors.values())


def test_standard_errors_cover_the_truth_at_95_percent():
    """Seeded Monte Carlo, 24 short noisy records: the 95 % intervals hold the true value about 95 % of the time."""
    truth = BoucWenBenchmark().parameter_values()
    keys = ["benchmark.kL", "benchmark.alpha", "benchmark.gamma", "benchmark.delta"]
    config = benchmark_config().replace(horizon=Horizon(T=1 / 750, dt=1 / 3000))
    parameters = {k: (-10.0, 10.0) if k == "benchmark.delta" else None for k in keys}
    inside, total = 0, 0
    for seed in range(24):
        noisy, _ = benchmark_record(n=600, seed=100 + seed, config=config, noise=2e-5)
        result = identify(config, noisy, parameters)
        for k in keys:
            inside += abs(result.estimates[k] - truth[k]) <= Z_95 * result.std_errors[k]
            total += 1
    # 96 intervals at 95 %: the binomial's 99.9 % range is 84..96
    assert 84 <= inside <= total, f"{inside} of {total}"


# --- the quarter-car ------------------------------------------------------------------


def test_quarter_car_bouc_wen_parameters_recovered_from_a_noisy_record():
    base = Config().replace(horizon=Horizon(T=4.0, dt=0.001))
    t = np.arange(0, 4.0 + 1e-9, 0.002)
    signals = ["wheel_acceleration", "body_acceleration", "deflection"]
    noisy, clean = generate_record(base, t, signals, relative_noise=0.01, seed=5)
    truth = base.model().parameter_values()
    start = base.with_values({"vehicle.k2": 15600.0, "vehicle.r2": 560.0, "bouc_wen.alpha": 0.35,
                              "bouc_wen.beta": 700.0, "bouc_wen.gamma": 60.0})
    parameters = {"vehicle.k2": None, "vehicle.r2": None, "bouc_wen.alpha": (0.01, 1.0), "bouc_wen.beta": None,
                  "bouc_wen.gamma": None}
    result = identify(start, clean, parameters)
    for key, value in result.estimates.items():
        assert value == pytest.approx(truth[key], rel=1e-6), key
    result = identify(start, noisy, parameters, n_starts=2, seed=1)
    for key, value in result.estimates.items():
        assert abs(value - truth[key]) < 4 * result.std_errors[key], key
    assert result.estimates["vehicle.k2"] == pytest.approx(12000, rel=0.01)
    assert result.estimates["bouc_wen.beta"] == pytest.approx(500, rel=0.05)


# --- records --------------------------------------------------------------------------


def _write(path, text):
    path.write_text(text)
    return path


def _rows(n, step=0.01):
    return "".join(f"{i * step!r},0.0,0.0,0.0,{0.001 * i}\n" for i in range(n))


@pytest.mark.parametrize("text, words", [
    ("t,u,h,hdot,x1\n" + _rows(5), "5 samples; at least 10"),
    ("t,u,h,hdot,x1\n" + _rows(12).replace("0.05,", "0.04,", 1), "column 't'"),
    ("t,u,h,hdot,x1\n" + _rows(12).replace("0.07,", "0.06,", 1), "repeats"),
    ("t,u,h,hdot,x1\n" + _rows(12).replace("0.005", "nan", 1), "column 'x1'"),
    ("t,u,h,hdot,x1,tyre_pressure\n" + "".join(f"{i / 100},0,0,0,0,1\n" for i in range(12)), "tyre_pressure"),
    ("t,u,hdot,x1\n" + "".join(f"{i / 100},0,0,0\n" for i in range(12)), "no column 'h'"),
    ("t,u,h,hdot\n" + "".join(f"{i / 100},0,0,0\n" for i in range(12)), "no measured signal"),
    ("t,u,h,hdot,x1\n" + "".join(f"{(i + (0.3 if i == 4 else 0)) / 100},0,0,0,0\n" for i in range(12)), "uniformly"),
])
def test_bad_records_name_the_column_and_row(tmp_path, text, words):
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(ConfigError, match="record") as caught:
        read_record(path, Config().model())
    assert words in caught.value.rule


def test_nan_error_names_the_line(tmp_path):
    path = _write(tmp_path / "bad.csv", "t,u,h,hdot,x1\n" + _rows(12).replace("0.005", "nan", 1))
    with pytest.raises(ConfigError, match="line 7 \\(sample 5\\)"):
        read_record(path, Config().model())


def test_record_round_trip_and_rate_from_the_elevation(tmp_path):
    config = Config()
    t = np.arange(0, 1.0 + 1e-12, 0.001)
    noisy, _ = generate_record(config.replace(horizon=Horizon(T=1.0, dt=0.001)), t, ["x1", "deflection"])
    path = write_record(tmp_path / "rec.csv", config.model(), noisy)
    back = read_record(path, config.model())
    np.testing.assert_allclose(back.signals["x1"], noisy.signals["x1"], rtol=1e-9, atol=1e-15)
    assert json.loads((tmp_path / "rec.units.json").read_text())["columns"]["deflection"] == "m"
    without_rate = Record(t=back.t, u=back.u, road={"h": back.road["h"]}, signals=back.signals)
    from ridecontrol.identification.record import simulation_inputs
    _, W = simulation_inputs(config.model(), without_rate, 2)
    _, W_exact = simulation_inputs(config.model(), back, 2)
    assert np.abs(W[:, 1] - W_exact[:, 1]).max() < 1e-3 * np.abs(W_exact[:, 1]).max()


def test_unknown_parameter_and_weight_are_refused():
    _, clean = benchmark_record(n=300)
    with pytest.raises(ConfigError, match="identify.parameters"):
        identify(benchmark_config(), clean, {"vehicle.k2": None})
    with pytest.raises(ConfigError, match="identify.weights"):
        identify(benchmark_config(), clean, {"benchmark.kL": None}, weights={"x2": 2.0})


# --- the command ----------------------------------------------------------------------


def test_identify_command_writes_a_configuration_that_reproduce_runs(tmp_path, capsys):
    base = Config().replace(horizon=Horizon(T=0.5, dt=0.001))
    t = np.arange(0, 2.0 + 1e-9, 0.002)
    noisy, _ = generate_record(base, t, ["wheel_acceleration", "body_acceleration", "deflection"],
                               relative_noise=0.01, seed=7)
    write_record(tmp_path / "record.csv", base.model(), noisy)
    start = tmp_path / "start.toml"
    start.write_text(base.with_values({"vehicle.k2": 15000.0, "bouc_wen.beta": 300.0}).to_toml())
    out = tmp_path / "fit"
    status = main(["identify", str(tmp_path / "record.csv"), "--config", str(start), "--fit",
                   "vehicle.k2,bouc_wen.beta=10:5000", "--out", str(out)])
    assert status == 0
    assert {p.name for p in out.iterdir()} >= {"fitted.toml", "summary.json", "fit.csv", "fit.png", "hysteresis.png"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["estimates"]["vehicle.k2"] == pytest.approx(12000, rel=0.01)
    fitted = load_config(out / "fitted.toml")
    assert fitted.model_params["vehicle"].k2 == pytest.approx(summary["estimates"]["vehicle.k2"])
    assert main(["reproduce", "--config", str(out / "fitted.toml"), "--out", str(tmp_path / "rep"), "--quiet"]) == 0
    # a bad record: exit 2, naming the column, nothing written
    (tmp_path / "bad.csv").write_text("t,u,h,hdot,speed\n" + "".join(f"{i / 100},0,0,0,1\n" for i in range(12)))
    capsys.readouterr()
    assert main(["identify", str(tmp_path / "bad.csv"), "--fit", "vehicle.k2", "--out", str(tmp_path / "no")]) == 2
    assert "speed" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_measurable_outputs_are_the_model_outputs():
    """Each declared output, c z + d f, equals the model's own ``outputs`` along a trajectory."""
    for config in (Config(), Config(model_kind="half_car"), benchmark_config()):
        problem = config.replace(horizon=Horizon(T=0.2, dt=0.001)).problem()
        trajectory = problem.simulate(np.full(problem.control_shape, 50.0))
        model = problem.model
        z, u, w = trajectory.z[:-1], trajectory.u, trajectory.w[:-1]
        f = np.array([model.f(zk, uk, wk) for zk, uk, wk in zip(z, u, w)])
        outputs = model.outputs(z, u, w)
        for name, (c, d) in model.measurable_outputs.items():
            np.testing.assert_allclose(z @ c + f @ d, outputs[name], rtol=1e-9, atol=1e-9, err_msg=name)


def test_benchmark_model_runs_simulate_optimize_and_reproduce(tmp_path):
    """No road (nw = 0): the kernels, the validity checks and the reports take it."""
    path = tmp_path / "bw.toml"
    path.write_text(Config(model_kind="bouc_wen_benchmark").replace(horizon=Horizon(T=0.5, dt=0.001)).to_toml())
    for command in ("simulate", "optimize", "reproduce"):
        assert main([command, "--config", str(path), "--out", str(tmp_path / command), "--quiet"][
                    : 5 if command == "simulate" else 6]) == 0, command
    summary = json.loads((tmp_path / "reproduce" / "summary.json").read_text())
    assert summary["cost_optimal"] < summary["cost_uncontrolled"]


def test_an_interrupt_keeps_the_starts_that_finished(monkeypatch):
    import scipy.optimize

    real, calls = scipy.optimize.least_squares, []

    def interrupted_after_one(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(scipy.optimize, "least_squares", interrupted_after_one)
    _, clean = benchmark_record(n=300, config=benchmark_config().replace(horizon=Horizon(T=1 / 750, dt=1 / 1500)))
    config = benchmark_config().replace(horizon=Horizon(T=1 / 750, dt=1 / 1500))
    result = identify(config, clean, {"benchmark.kL": None}, n_starts=3)
    assert result.interrupted and len(result.starts) == 1
    assert result.estimates["benchmark.kL"] == pytest.approx(5e4, rel=1e-6)
    with pytest.raises(KeyboardInterrupt):  # nothing finished: nothing to keep
        identify(config, clean, {"benchmark.kL": None}, n_starts=3)
