"""The shared core: re-planning from any state, runtime policies, declared model capabilities,
open registries, one solver contract, results that speak scipy's names.

The third model here is defined and registered from this file alone: no file of the kernels,
optimisers, studies or CLI knows it.
"""

import json

import numpy as np
import pytest
import scipy.linalg
from numba import njit
from pydantic.dataclasses import dataclass

from ridecontrol import register_controller, register_model
from ridecontrol.cli import main
from ridecontrol.comparison import compare
from ridecontrol.config import Config, load_config
from ridecontrol.controllers import (CONTROLLERS, LQR, AffinePolicy, Controller, ControllerParams, SampledPolicy,
                                     Skyhook, build_controllers)
from ridecontrol.kernels import forward, rk4_sweep
from ridecontrol.elements import BoucWen, BoucWenSpringParams
from ridecontrol.models import MODELS, Model, UnsupportedModel
from ridecontrol.models.base import JAC_SIGNATURE, RHS_SIGNATURE
from ridecontrol.elements.bouc_wen import hysteresis_partials, hysteresis_rate
from ridecontrol.optimizers import METHODS, LBFGS, GaussNewton, SolverOptions, Status
from ridecontrol.params import STRICT, BoucWenParams, ConfigError, Horizon, Positive
from ridecontrol.problem import OptimalControlProblem
from ridecontrol.roads import DelayedRoad

from .test_half_car import EXAMPLE


# --- a third model: one mass on a Bouc-Wen spring and a damper over the road ------------------


@dataclass(frozen=True, config=STRICT)
class OscillatorParams:
    """A mass on a hysteretic spring and a damper, both standing on the road."""

    m: Positive = 100.0
    """Mass [kg]."""
    k: Positive = 10000.0
    """Spring (Bouc-Wen) stiffness [N/m]."""
    c: Positive = 300.0
    """Damping [N s/m]."""


# p = (1/m, alpha k, (1 - alpha) k, c, a, beta, gamma, exponent)
@njit(RHS_SIGNATURE)
def oscillator_rhs(z, u, w, p, out):
    d, dd = z[0] - w[0], z[1] - w[1]
    out[0] = z[1]
    out[1] = (u[0] - p[1] * d - p[2] * z[2] - p[3] * dd) * p[0]
    out[2] = hysteresis_rate(z[2], dd, p[4], p[5], p[6], p[7])


@njit(JAC_SIGNATURE)
def oscillator_jac(z, u, w, p, dfdz, dfdu):
    dd = z[1] - w[1]
    dfdz[:, :] = 0.0
    dfdz[0, 1] = 1.0
    dfdz[1, 0] = -p[1] * p[0]
    dfdz[1, 1] = -p[3] * p[0]
    dfdz[1, 2] = -p[2] * p[0]
    dpsi_ddd, dpsi_ds = hysteresis_partials(z[2], dd, p[4], p[5], p[6], p[7])
    dfdz[2, 1] = dpsi_ddd
    dfdz[2, 2] = dpsi_ds
    dfdu[:, 0] = 0.0
    dfdu[1, 0] = p[0]


class Oscillator(Model):
    """A single-mass Bouc-Wen oscillator; it declares corners and a linearisation, no tyres or perturbations."""

    name = "oscillator"
    state_names = ("x", "v", "s")
    state_units = ("m", "m/s", "m")
    input_names = ("u",)
    road_input_names = ("h", "hdot")
    signal_units = {"u": "N", "h": "m", "hdot": "m/s"}
    sections = {"oscillator": OscillatorParams, "bouc_wen": BoucWenParams}
    default_initial_state = (0.01, 0.0, 0.0)
    hysteresis_states = (2,)
    plot_signals = ("h", "x")
    response_panels = (("x", "h"),)
    rhs = staticmethod(oscillator_rhs)
    jac = staticmethod(oscillator_jac)

    def __init__(self, oscillator=None, bouc_wen=None):
        self.params = oscillator or OscillatorParams()
        self.bouc_wen = bouc_wen or BoucWenParams()
        o, b = self.params, self.bouc_wen
        self.hysteresis = BoucWen(BoucWenSpringParams(k=o.k, alpha=b.alpha, a=b.a, beta=b.beta, gamma=b.gamma, p=b.p))
        self._p = np.array([1 / o.m, b.alpha * o.k, (1 - b.alpha) * o.k, o.c, b.a, b.beta, b.gamma, b.p])

    @property
    def p(self):
        return self._p

    def road_inputs(self, road, t):
        return np.column_stack([road.h(t), road.hdot(t)])

    def deflection_matrix(self):
        return np.array([[1.0, 0.0, 0.0]])

    def body_velocity_matrix(self):
        return np.array([[0.0, 1.0, 0.0]])

    def outputs(self, z, u, w):
        o, b = self.params, self.hysteresis.params
        d, dd = z[:, 0] - w[:, 0], z[:, 1] - w[:, 1]
        restoring = b.alpha * o.k * d + (1 - b.alpha) * o.k * z[:, 2]
        return {"deflection": d, "deflection_rate": dd, "restoring_force": restoring,
                "body_acceleration": (u[:, 0] - restoring - o.c * dd) / o.m}


@pytest.fixture
def oscillator():
    register_model(Oscillator)
    yield Oscillator
    MODELS.pop(Oscillator.name)


OSCILLATOR_TOML = """
[model]
kind = "oscillator"

[oscillator]
m = 120.0

[horizon]
T = 1.0
dt = 0.001
"""


def test_a_model_registered_from_outside_runs_optimize_and_compare(oscillator, tmp_path, capsys):
    config_file = tmp_path / "oscillator.toml"
    config_file.write_text(OSCILLATOR_TOML)
    config = load_config(config_file)
    assert config.model().params.m == 120.0

    # library: every optimiser reaches one optimum, the gradient is exact
    problem = config.problem()
    results = {m: problem.solve(m, max_iter=3000) for m in ("gn", "lbfgs", "cg")}
    assert all(r.success for r in results.values())
    best = min(r.cost for r in results.values())
    assert all(abs(r.cost - best) <= 1e-6 * best for r in results.values())
    assert best < 0.5 * problem.cost(None)

    # CLI: optimize and compare write their tables, figures and summaries
    assert main(["optimize", "--config", str(config_file), "--out", str(tmp_path / "opt"), "--quiet"]) == 0
    for name in ("control.csv", "summary.json", "cost_history.png", "displacements.png", "hysteresis.png"):
        assert (tmp_path / "opt" / name).stat().st_size > 0
    assert main(["compare", "--config", str(config_file), "--out", str(tmp_path / "cmp")]) == 0
    summary = json.loads((tmp_path / "cmp" / "summary.json").read_text())
    rows = summary["controllers"]
    assert set(rows) == {"passive", "skyhook", "lqr", "optimal", "tracking"}
    assert rows["optimal"]["J"] == pytest.approx(best, rel=1e-6)
    assert rows["skyhook"]["rms_body_acceleration"] < rows["passive"]["rms_body_acceleration"]
    assert rows["passive"]["rms_tyre_load_ratio"] is None  # no tyres declared: no road-holding metric


def test_a_study_the_model_cannot_support_is_refused_before_anything_is_written(oscillator, tmp_path, capsys):
    config_file = tmp_path / "oscillator.toml"
    config_file.write_text(OSCILLATOR_TOML)
    assert main(["robustness", "--config", str(config_file), "--out", str(tmp_path / "rob")]) == 2
    err = capsys.readouterr().err
    assert "perturbations" in err and "oscillator" in err
    assert not (tmp_path / "rob").exists()

    class Bare(Oscillator):  # declares nothing beyond the kernel contract
        name = "bare"
        hysteresis_states = ()

        def deflection_matrix(self):
            return None

    assert not Skyhook.supports(Bare()) and not LQR.supports(Bare())
    with pytest.raises(UnsupportedModel, match="corners"):
        build_controllers(names=["skyhook"], model=Bare())


def test_a_controller_registered_from_outside_runs_in_compare(tmp_path):
    class Proportional(Controller):
        """u = -gain x2: a spring to the ground on the body."""

        name, label = "proportional", "proportional"
        requires = ("corners",)

        def design(self, problem, cache=None):
            K = np.zeros((1, problem.model.n_states))
            K[0, problem.model.state_index("x2")] = 5000.0
            return AffinePolicy(self.name, np.zeros(problem.control_shape), K[None], np.zeros((problem.n_steps, 5)))

    register_controller(Proportional)
    try:
        config = Config().replace(horizon=Horizon(T=0.5))
        params = ControllerParams(names=("passive", "proportional"))  # validated against the registry
        evaluations = compare(config.problem(), build_controllers(params))
        assert [e.name for e in evaluations] == ["passive", "proportional"]
        traj = evaluations[1].trajectory
        assert np.allclose(traj.u[:, 0], -5000.0 * traj["x2"][:-1], rtol=1e-13)
    finally:
        CONTROLLERS.pop("proportional")


# --- re-planning from any state -----------------------------------------------------------


def test_a_solve_from_mid_horizon_equals_a_fresh_problem_for_that_window():
    config = Config().replace(horizon=Horizon(T=1.0, dt=0.001))
    problem = config.problem()
    optimum = problem.solve()
    k0 = 400
    t0, z0 = float(problem.t[k0]), optimum.trajectory.z[k0]
    signatures = {f: len(f.signatures) for f in (forward, rk4_sweep)}

    replanned = problem.solve(z0=z0, t0=t0)
    # the same problem built from scratch: the road shifted by t0, the state z0, 600 steps
    fresh = OptimalControlProblem(problem.model, DelayedRoad(config.road, -t0), z0, Horizon(T=0.6, dt=0.001),
                                  config.weights).solve()
    assert replanned.success and fresh.success
    assert replanned.u.shape == (600, 1)
    assert replanned.cost == pytest.approx(fresh.cost, rel=1e-12)
    assert np.allclose(replanned.u, fresh.u, rtol=0, atol=1e-8 * np.abs(fresh.u).max())
    assert replanned.trajectory.t[0] == pytest.approx(t0) and replanned.trajectory.t[-1] == pytest.approx(1.0)
    assert {f: len(f.signatures) for f in (forward, rk4_sweep)} == signatures  # nothing compiled

    # the window on the grid shares the road inputs (a view, not a copy)
    window = problem.window(t0)
    assert np.shares_memory(window.W, problem.W) and window.n_steps == 600
    # and simulating from the optimum's own state continues the optimum exactly
    rest = problem.simulate(optimum.u[k0:], z0=z0, t0=t0)
    assert np.allclose(rest.z, optimum.trajectory.z[k0:], rtol=0, atol=1e-12)


def test_a_window_off_the_grid_and_bad_windows():
    problem = Config().replace(horizon=Horizon(T=0.5)).problem()
    off = problem.window(0.0105, 100)
    assert not np.shares_memory(off.W, problem.W)
    assert np.allclose(off.W[:, 0], problem.road.h(0.0105 + 0.0005 * np.arange(201)))
    with pytest.raises(ConfigError, match="n_steps"):
        problem.window(0.5)  # nothing left of the horizon
    with pytest.raises(ConfigError, match="z0"):
        problem.window(0.1, z0=[0.0, 1.0])


# --- runtime policies ---------------------------------------------------------------------


class PythonSkyhook(SampledPolicy):
    """Skyhook computed in Python at every sample, to check the sampled runner."""

    def __init__(self, gain, sample_steps=1):
        super().__init__("python_skyhook", sample_steps)
        self.gain, self.calls = gain, 0

    def act(self, k, t, z):
        self.calls += 1
        return np.array([-self.gain * z[3]])


def test_a_sampled_policy_runs_the_plant_like_the_compiled_kernel():
    problem = Config().replace(horizon=Horizon(T=0.5)).problem(u_max=150.0)
    compiled = Skyhook(ControllerParams(settings={"skyhook": {"gain": 2500.0}})).design(problem).run(problem)
    policy = PythonSkyhook(2500.0)
    sampled = policy.run(problem)
    assert policy.calls == problem.n_steps
    assert np.abs(sampled.u).max() == 150.0  # saturated by the plant's limit
    assert np.allclose(sampled.z, compiled.z, rtol=0, atol=1e-12 * np.abs(compiled.z).max())
    assert np.allclose(sampled.u, compiled.u, rtol=1e-12, atol=1e-9)
    # held over 10 steps the force changes only every tenth step
    slow = PythonSkyhook(2500.0, sample_steps=10)
    held = slow.run(problem)
    assert slow.calls == 50 and np.all(held.u[1:10] == held.u[0])


# --- every study on the half-car ----------------------------------------------------------


def test_skyhook_and_lqr_on_the_half_car():
    control = pytest.importorskip("control")
    config = load_config(EXAMPLE).replace(horizon=Horizon(T=0.5))
    problem = config.problem()
    model = problem.model
    sky = Skyhook(ControllerParams(settings={"skyhook": {"gain": 2000.0}})).design(problem).run(problem)
    a, b = model.vehicle.a, model.vehicle.b
    assert np.allclose(sky["u_front"][:-1], -2000.0 * (sky["vb"] - a * sky["omega"])[:-1], rtol=1e-13)
    assert np.allclose(sky["u_rear"][:-1], -2000.0 * (sky["vb"] + b * sky["omega"])[:-1], rtol=1e-13)

    K = LQR().gain(problem)
    A, B, T = model.reduced_linearisation()
    Q = T.T @ problem.Qz @ T
    Kq, _, _ = control.lqr(A, B, 0.5 * (Q + Q.T), problem.Qu)
    assert np.allclose(K @ T, Kq, rtol=1e-8)
    P = scipy.linalg.solve_continuous_are(A, B, Q, problem.Qu)
    assert np.allclose(K @ T, np.linalg.solve(problem.Qu, B.T @ P), rtol=1e-8)
    assert np.all(K[:, list(model.hysteresis_states)] == 0)
    assert np.linalg.eigvals(A - B @ Kq).real.max() < 0
    # the reduced model is the half-car with linear springs k2c (alpha + (1 - alpha) a) and is controllable
    assert np.linalg.matrix_rank(control.ctrb(A, B)) == A.shape[0]
    ss = model.state_space(reduced=True)
    assert ss.nstates == 8 and ss.ninputs == 2


def test_half_car_studies_from_the_command_line(tmp_path, capsys):
    short = load_config(EXAMPLE).replace(horizon=Horizon(T=0.5))
    config_file = tmp_path / "halfcar.toml"
    config_file.write_text(short.to_toml())
    assert main(["compare", "--config", str(config_file), "--out", str(tmp_path / "cmp")]) == 0
    rows = json.loads((tmp_path / "cmp" / "summary.json").read_text())["controllers"]
    assert rows["optimal"]["J"] < rows["passive"]["J"]
    assert rows["tracking"]["J"] == pytest.approx(rows["optimal"]["J"], rel=1e-6)
    assert (tmp_path / "cmp" / "comparison.png").stat().st_size > 0
    assert main(["robustness", "--config", str(config_file), "--out", str(tmp_path / "rob"),
                 "--controllers", "skyhook,optimal"]) == 0
    summary = json.loads((tmp_path / "rob" / "summary.json").read_text())
    assert [p["name"] for p in summary["plants"]] == ["nominal", "m2+20%", "m2-20%", "k1+20%", "k1-20%",
                                                      "hysteresis+50%", "hysteresis-50%", "road_delay_0.02s",
                                                      "roughness_B"]
    nominal = [r for r in summary["rows"] if r["plant"] == "nominal"]
    assert all(r["retained_J"] == 1.0 for r in nominal if r["controller"] == "optimal")


def test_half_car_compare_sweep(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{EXAMPLE}"\n[config.horizon]\nT = 0.3\n[work]\nkind = "compare"\n'
                     '[axes]\n"vehicle.m2" = [700.0, 800.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"]) == 0
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert len(rows) == 3 and "tracking.J" in header and "skyhook.wk_rms_body_acceleration" in header
    values = [dict(zip(header, r.split(","))) for r in rows[1:]]
    assert all(v["status"] == "ok" and float(v["optimal.J"]) < float(v["passive.J"]) for v in values)


# --- one solver contract, results that fit the ecosystem ----------------------------------


def test_solve_takes_a_name_or_a_class_and_scipy_spellings():
    problem = Config().replace(horizon=Horizon(T=0.3)).problem()
    by_name = problem.solve("gn")
    by_class = problem.solve(GaussNewton)
    assert by_class.cost == by_name.cost and by_class.method == "gn"
    assert problem.solve(LBFGS, maxiter=2).status == Status.MAX_ITER
    assert SolverOptions(maxiter=7).max_iter == 7
    with pytest.raises(ConfigError, match="max_iter"):
        problem.solve(max_iter=0)
    with pytest.raises(ConfigError, match="tol"):
        problem.solve(tol=float("inf"))
    assert set(METHODS) == {"gn", "lbfgs", "cg", "steepest"}


class _UnboundedOnly(GaussNewton):
    """A method that cannot keep a force limit (every built-in one can)."""

    name = "unbounded_only"
    handles_bounds = False


def test_the_force_limit_rule_is_one_rule_everywhere(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(METHODS, _UnboundedOnly.name, _UnboundedOnly)
    bounded = Config().replace(horizon=Horizon(T=0.3)).problem(u_max=500.0)
    with pytest.raises(ConfigError, match="unbounded_only does not handle the force limit"):
        bounded.solve("unbounded_only")
    assert bounded.solve().method == "gn"  # the default with a force limit
    with pytest.raises(ConfigError, match="controllers.method"):
        Config.from_dict({"actuator": {"u_max": 500.0}, "controllers": {"method": "unbounded_only"}})
    config_file = tmp_path / "bounded.toml"
    config_file.write_text("[actuator]\nu_max = 500.0\n[horizon]\nT = 0.3\n")
    assert main(["optimize", "--config", str(config_file), "--method", "unbounded_only",
                 "--out", str(tmp_path / "o")]) == 2
    assert "--method: unbounded_only does not handle the force limit" in capsys.readouterr().err
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[config.actuator]\nu_max = 500.0\n[work]\nkind = "optimize"\nmethod = "unbounded_only"\n'
                     '[axes]\n"vehicle.m2" = [250.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "s")]) == 2
    assert "work.method: unbounded_only does not handle the force limit" in capsys.readouterr().err
    Config.from_dict({"actuator": {"u_max": 500.0}, "controllers": {"method": "gn"}})  # gn takes it


def test_results_are_immutable_with_scipy_names_and_a_dataframe():
    pd = pytest.importorskip("pandas")
    problem = Config().replace(horizon=Horizon(T=0.3)).problem()
    result = problem.solve()
    assert result.x is result.u and result.fun == result.cost and result.nit == result.iterations
    assert result.nfev == result.n_forward and result.njev == result.n_adjoint
    assert result.status is Status.CONVERGED and "CONVERGED" in repr(result)
    assert np.allclose(result.jac, problem.gradient(result.u))
    with pytest.raises(ValueError):
        result.u[0, 0] = 1.0
    with pytest.raises(AttributeError):
        result.cost = 0.0
    traj = result.trajectory
    with pytest.raises(ValueError):
        traj.z[0, 0] = 1.0
    assert "quarter_car" in repr(traj) and len(repr(traj)) < 200
    df = traj.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == problem.n_steps + 1
    assert {"x1", "u", "h", "body_acceleration", "deflection", "tyre_load"} <= set(df.columns)
    assert df.attrs["units"]["body_acceleration"] == "m/s^2" and df.attrs["units"]["tyre_load"] == "N"
    assert np.array_equal(df["x2"].to_numpy(), traj["x2"])


def test_version_and_help_load_no_kernels():
    import subprocess
    import sys

    code = ("import sys, contextlib, io\n"
            "from ridecontrol.cli import main\n"
            "for argv in (['--version'], ['--help']):\n"
            "    with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
            "        main(argv)\n"
            "print(sorted(m for m in ('numba', 'scipy', 'pydantic', 'matplotlib') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_an_interrupt_that_surfaces_as_another_error_ends_the_command_as_interrupted(monkeypatch, capsys, tmp_path):
    """Ctrl-C during numba's compilation is dropped by llvmlite's ctypes callback, which then fails
    with a RuntimeError ("no compiled object yet"): with the command's interrupt flag up, that is
    the interrupt (exit 130), not a crash, and nothing is published."""
    import ridecontrol.commands.simulate as simulate
    from ridecontrol.interrupts import _State

    def compiling(args):
        _State.flag.set()  # what the SIGINT handler does before it raises
        raise RuntimeError("no compiled object yet for <Library '_step'>")

    monkeypatch.setattr(simulate, "run", compiling)
    out = tmp_path / "sim"
    assert main(["simulate", "--out", str(out)]) == 130
    assert capsys.readouterr().err.strip() == "ridecontrol simulate: interrupted"
    assert not out.exists()

    def failing(args):  # without an interrupt the error is the error
        raise RuntimeError("a bug")

    monkeypatch.setattr(simulate, "run", failing)
    with pytest.raises(RuntimeError, match="a bug"):
        main(["simulate"])


def test_an_interrupted_command_leaves_the_callers_signal_handlers_as_they_were(monkeypatch, capsys):
    """main() may run inside another program (a test runner, a notebook): after an interrupt it
    returns 130 and leaves SIGINT and SIGTERM handled as before."""
    import signal

    import ridecontrol.commands.simulate as simulate

    def interrupted(args):
        raise KeyboardInterrupt

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(simulate, "run", interrupted)
    assert main(["simulate"]) == 130
    assert capsys.readouterr().err.strip() == "ridecontrol simulate: interrupted"
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
