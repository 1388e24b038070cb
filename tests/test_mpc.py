"""The receding-horizon controller mpc: against the open-loop optimum, against finite-horizon
LQR with preview computed independently, bounds, the preview sensor, every model and study."""

import json

import numpy as np
import pytest

from ridecontrol.cli import main
from ridecontrol.comparison import compare
from ridecontrol.config import Config, load_config
from ridecontrol.controllers import ControllerParams, SampledPolicy, build_controllers
from ridecontrol.controllers.mpc import MPC, MPCPolicy, ObjectiveMPCPolicy, lqr_terminal
from ridecontrol.params import Actuator, BoucWenParams, ConfigError, Horizon
from ridecontrol.robustness import RobustnessParams, robustness_study
from ridecontrol.roads import DelayedRoad, ISO8608Road
from ridecontrol.sweeps.grammar import parse_sweep
from ridecontrol.sweeps.task import run_case

from .test_objectives import EXAMPLES

#: Bouc-Wen data that make the quarter-car linear: a linear spring, ds/dt = a dd.
LINEAR = BoucWenParams(alpha=1.0, a=1.0, beta=0.0, gamma=0.0, p=2.0)


def mpc(problem, **settings) -> MPCPolicy:
    return MPC(ControllerParams(names=("mpc",), settings={"mpc": settings})).design(problem)


def short(T=0.5, **sections):
    return Config().replace(horizon=Horizon(T=T, dt=0.001), **sections)


def test_a_horizon_over_the_whole_road_with_converged_iterations_is_the_open_loop_optimum():
    problem = short().problem()
    optimum = problem.solve()
    policy = mpc(problem, horizon=0.5, iterations=30)
    trajectory = policy.run(problem)
    assert problem.trajectory_cost(trajectory) == pytest.approx(optimum.cost, rel=1e-9)
    assert np.abs(trajectory.u - optimum.u).max() < 1e-5 * np.abs(optimum.u).max()
    # the first sample converges from the LQR guess; the later ones start at the optimum's tail
    assert policy.gn_iterations[0] > 2 and np.median(policy.gn_iterations) == 1


def test_with_a_force_limit_it_reproduces_the_control_limited_optimum():
    """The box-constrained QP per stage: the bounded optimum's J to 1e-6 (the sign() kinks leave
    each solver at a stationary point of its own, here in the last windows: 2.6e-7 relative)."""
    problem = short(actuator=Actuator(u_max=3000.0)).problem()
    optimum = problem.solve()
    assert np.abs(optimum.u).max() == 3000.0  # the limit binds
    trajectory = mpc(problem, horizon=0.5, iterations=30).run(problem)
    assert problem.trajectory_cost(trajectory) == pytest.approx(optimum.cost, rel=1e-6)
    assert np.abs(trajectory.u[:450] - optimum.u[:450]).max() < 1e-3 * 3000.0
    assert np.abs(trajectory.u).max() <= 3000.0



def comfort(T):
    """examples/comfort_iso_c.toml (Wk-weighted comfort, soft travel limit, tyre load, 3 kN) over ``T``."""
    return load_config(EXAMPLES / "comfort_iso_c.toml").replace(horizon=Horizon(T=T, dt=0.001)).problem()


def test_with_output_terms_a_window_over_the_whole_road_is_the_open_loop_optimum_of_the_objective():
    """Every sample re-plans on the whole objective (Wk filters carried from the closed loop so far):
    from the first sample's converged plan on, the closed loop is the open-loop optimum."""
    problem = comfort(0.3)
    optimum = problem.solve()
    policy = mpc(problem, horizon=0.3, iterations=50, sample_time=0.01)
    assert isinstance(policy, ObjectiveMPCPolicy) and policy.info["plan_cost"] == "[weights] + [objective]"
    trajectory = policy.run(problem)
    assert problem.trajectory_cost(trajectory) == pytest.approx(optimum.cost, rel=1e-9)
    assert np.abs(trajectory.u - optimum.u).max() < 1e-5 * np.abs(optimum.u).max()
    assert policy.gn_iterations[0] > 2 and policy.info["solve_time"]["samples"] == 30


def test_with_a_short_preview_the_comfort_mpc_lowers_the_weighted_acceleration_below_passive():
    from ridecontrol.analysis.ride import ride_metrics

    problem = comfort(1.0)
    passive, = compare(problem, build_controllers(ControllerParams(names=("passive",))))
    policy = mpc(problem, horizon=0.2, sample_time=0.01)
    trajectory = policy.run(problem)
    metrics = ride_metrics(trajectory, problem.u_max)
    wk = "wk_rms_body_acceleration"
    assert metrics[wk] < 0.6 * passive.metrics[wk]
    assert np.abs(trajectory.u).max() <= 3000.0
    assert policy.info["solve_time"]["samples"] == 100 and policy.info["solve_time"]["median_s"] > 0
    # the paper's cost alone keeps the compiled loop
    assert type(mpc(short().problem(), horizon=0.1)) is MPCPolicy


@pytest.mark.parametrize("example, iterations", [("comfort_iso_c.toml", 1), ("comfort_iso_c.toml", 3),
                                                 ("comfort_halfcar_iso_c.toml", 2)])
def test_the_compiled_comfort_plan_is_the_python_plan_on_the_same_iterations(example, iterations):
    """The compiled planner against the problem's own Gauss-Newton in Python, sample by sample
    (the half-car: two inputs and a Wk filter above each axle)."""
    from ridecontrol.controllers.mpc import MPCSettings, PythonObjectiveMPCPolicy

    from .test_objectives import EXAMPLES

    problem = load_config(EXAMPLES / example).replace(horizon=Horizon(T=0.3, dt=0.001)).problem()
    settings = dict(horizon=0.1, sample_time=0.01, iterations=iterations)
    compiled = mpc(problem, **settings)
    python = PythonObjectiveMPCPolicy(problem, MPCSettings(**settings), dict(compiled.info))
    u, u_python = compiled.run(problem).u, python.run(problem).u
    assert np.array_equal(compiled.gn_iterations, python.gn_iterations)
    assert iterations == 1 or compiled.gn_iterations.max() > 1
    assert np.abs(u - u_python).max() <= 1e-9 * np.abs(u_python).max()
    assert np.abs(u).max() <= 3000.0
    # the per-step path (SampledPolicy.run, as with an estimated state) is the same compiled code
    assert np.array_equal(SampledPolicy.run(mpc(problem, **settings), problem).u, u)


def test_a_coarser_plan_re_planned_every_millisecond_keeps_the_limit_and_lowers_the_weighted_acceleration():
    from ridecontrol.analysis.ride import ride_metrics

    problem = comfort(0.5)
    passive, = compare(problem, build_controllers(ControllerParams(names=("passive",))))
    policy = mpc(problem, horizon=0.2, sample_time=0.001, plan_step=0.005)
    assert policy.info["plan_step_s"] == 0.005 and policy.plan_length == 40
    trajectory = policy.run(problem)
    assert policy.info["solve_time"]["samples"] == 500
    assert np.abs(trajectory.u).max() <= 3000.0
    wk = "wk_rms_body_acceleration"
    assert ride_metrics(trajectory, problem.u_max)[wk] < 0.7 * passive.metrics[wk]


@pytest.mark.parametrize("settings, rule", [
    (dict(plan_step=0.0015), "whole number of steps"),
    (dict(plan_step=0.01, sample_time=0.01), "Wk filter needs a sampling rate"),
    (dict(horizon=0.2, plan_step=0.003), "whole number of plan steps"),
    (dict(plan_step=0.005, sample_time=0.002), "must divide sample_time"),
])
def test_a_plan_step_that_does_not_fit_is_refused_naming_the_field(settings, rule):
    with pytest.raises(ConfigError, match=rule) as error:
        mpc(comfort(0.3), **settings)
    assert error.value.key == "controllers.mpc.plan_step" or "plan steps" in rule


def test_on_the_papers_cost_a_plan_step_plans_with_the_objective_planner():
    """With a plan_step the paper's cost is planned as output terms are (no terms): over the whole road with
    converged iterations it is the open-loop optimum, the compiled plan is the Python one, and a coarser plan
    re-planned every millisecond keeps nearly all of the 1 ms plan's benefit (on the paper's 10 Hz road a 5 ms plan)."""
    from ridecontrol.controllers.mpc import MPCSettings, PythonObjectiveMPCPolicy

    problem = short(actuator=Actuator(u_max=3000.0)).problem()
    optimum = problem.solve()
    whole = mpc(problem, horizon=0.5, iterations=30, plan_step=0.001)
    assert isinstance(whole, ObjectiveMPCPolicy) and whole.info["plan_cost"] == "[weights]"
    assert whole.info["planner"] == "ObjectiveMPCPolicy" and mpc(problem, horizon=0.1).info["planner"] == "MPCPolicy"
    trajectory = whole.run(problem)
    assert problem.trajectory_cost(trajectory) == pytest.approx(optimum.cost, rel=1e-6)
    assert np.abs(trajectory.u).max() <= 3000.0

    settings = dict(horizon=0.1, sample_time=0.01, iterations=2, plan_step=0.001)
    compiled = mpc(problem, **settings)
    python = PythonObjectiveMPCPolicy(problem, MPCSettings(**settings), dict(compiled.info))
    u, u_python = compiled.run(problem).u, python.run(problem).u
    assert np.array_equal(compiled.gn_iterations, python.gn_iterations) and compiled.gn_iterations.max() > 1
    assert np.abs(u - u_python).max() <= 1e-9 * np.abs(u_python).max()

    passive = problem.trajectory_cost(problem.simulate())
    fine = problem.trajectory_cost(mpc(problem, horizon=0.2).run(problem))
    coarse_policy = mpc(problem, horizon=0.2, sample_time=0.001, plan_step=0.005)
    assert coarse_policy.plan_length == 40 and coarse_policy.info["plan_step_s"] == 0.005
    coarse = coarse_policy.run(problem)
    assert np.abs(coarse.u).max() <= 3000.0 and coarse_policy.info["solve_time"]["samples"] == 500
    assert passive - problem.trajectory_cost(coarse) > 0.95 * (passive - fine)  # 97.2 % measured


def test_a_plan_step_longer_than_the_road_is_refused_naming_the_field():
    """A window of no plan step would leave the force at zero, a passive car reported as mpc."""
    with pytest.raises(ConfigError, match="at most T = 0.02 s") as error:
        mpc(short(T=0.02).problem(), horizon=0.1, plan_step=0.05)
    assert error.value.key == "controllers.mpc.plan_step"


def test_a_plan_step_on_a_model_without_corners_is_refused_naming_the_field():
    problem = Config(model_kind="mr_damper_rig").replace(horizon=Horizon(T=0.5, dt=0.001)).problem()
    with pytest.raises(ConfigError, match="corners") as error:
        mpc(problem, horizon=0.1, plan_step=0.002)
    assert error.value.key == "controllers.mpc.plan_step"


def test_compare_refuses_a_bad_mpc_setting_before_it_designs_any_controller(tmp_path, monkeypatch, capsys):
    """The lqr and optimal designs come first in the list: a plan step that does not divide the sample
    time is refused before either runs, naming the field, with nothing written."""
    import ridecontrol.controllers.core as core

    designed = []
    monkeypatch.setattr(core.LQR, "design", lambda self, problem, cache=None: designed.append(self.name))
    path = tmp_path / "c.toml"
    path.write_text((EXAMPLES / "comfort_iso_c.toml").read_text().replace("T = 5.0", "T = 0.5")
                    + '\n[controllers.mpc]\nhorizon = 0.1\nplan_step = 0.005\nsample_time = 0.002\n')
    status = main(["compare", "--config", str(path), "--out", str(tmp_path / "out"),
                   "--controllers", "lqr,optimal,mpc"])
    assert status == 2 and designed == []
    assert "controllers.mpc.plan_step: must divide sample_time" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def _affine_rk4_step(model, Ts):
    """``z+ = Ad z + Bd u + E0 w0 + E1 w1 + E2 w2``: the RK4 step of a linear model, from numpy."""
    A, B = model.linearise()
    nz, nu, nw = A.shape[0], B.shape[1], len(model.road_input_names)
    E = np.column_stack([model.f(np.zeros(nz), np.zeros(nu), np.eye(nw)[j]) for j in range(nw)])

    def step(z, u, w0, w1, w2):
        k1 = A @ z + B @ u + E @ w0
        k2 = A @ (z + Ts / 2 * k1) + B @ u + E @ w1
        k3 = A @ (z + Ts / 2 * k2) + B @ u + E @ w1
        k4 = A @ (z + Ts * k3) + B @ u + E @ w2
        return z + Ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    zero_z, zero_u, zero_w = np.zeros(nz), np.zeros(nu), np.zeros(nw)
    Ad = np.column_stack([step(e, zero_u, zero_w, zero_w, zero_w) for e in np.eye(nz)])
    Bd = np.column_stack([step(zero_z, e, zero_w, zero_w, zero_w) for e in np.eye(nu)])
    Es = [np.column_stack([step(zero_z, zero_u, *(e if i == j else zero_w for j in range(3))) for e in np.eye(nw)])
          for i in range(3)]
    return Ad, Bd, Es


class DenseLQPreview(SampledPolicy):
    """Finite-horizon LQR with preview, by a dense least-squares solve of each window's LQ problem."""

    def __init__(self, problem, design: MPCPolicy):
        super().__init__("dense")
        self.Ad, self.Bd, self.E = _affine_rk4_step(problem.model, design.Ts)
        self.W, self.N, self.n_samples = design.Wc, design.horizon_samples, design.n_samples
        self.Qz, self.Qu, self.QT, self.P, self.Ts = problem.Qz, problem.Qu, problem.QT, design.P, design.Ts

    def act(self, k, t, z):
        n = min(self.N, self.n_samples - k)
        terminal = self.QT if k + n == self.n_samples else self.P
        nz, nu = self.Bd.shape
        # z_j = Phi_j z + sum_i G_ji u_i + c_j, j = 0..n
        Phi, G, c = [np.eye(nz)], [np.zeros((nz, n * nu))], [np.zeros(nz)]
        for j in range(n):
            w = [self.W[2 * (k + j) + i] for i in range(3)]
            Gj = self.Ad @ G[-1]
            Gj[:, j * nu:(j + 1) * nu] += self.Bd
            Phi.append(self.Ad @ Phi[-1])
            G.append(Gj)
            c.append(self.Ad @ c[-1] + sum(Ei @ wi for Ei, wi in zip(self.E, w)))
        # 1/2 sum_j<n Ts (z_j' Qz z_j + u_j' Qu u_j) + 1/2 z_n' terminal z_n, as a least-squares problem
        rows, rhs = [], []
        for j in range(n + 1):
            L = np.linalg.cholesky((self.Ts * self.Qz if j < n else terminal) + 1e-300 * np.eye(nz)).T
            rows.append(L @ G[j])
            rhs.append(-L @ (Phi[j] @ z + c[j]))
        rows.append(np.sqrt(self.Ts) * np.kron(np.eye(n), np.linalg.cholesky(self.Qu).T))
        rhs.append(np.zeros(n * nu))
        u = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
        return u[:nu]


def test_on_a_linear_model_one_real_time_iteration_is_finite_horizon_lqr_with_preview():
    config = short(T=0.3).with_values({"bouc_wen.alpha": 1.0, "bouc_wen.beta": 0.0, "bouc_wen.gamma": 0.0})
    problem = config.problem()
    policy = mpc(problem, horizon=0.08)
    closed = policy.run(problem)
    reference = DenseLQPreview(problem, policy).run(problem)
    assert np.abs(closed.u - reference.u).max() <= 1e-7 * np.abs(reference.u).max()
    assert np.allclose(closed.z, reference.z, rtol=0, atol=1e-9 * np.abs(reference.z).max())
    assert np.all(policy.gn_iterations == 1)


def test_the_lqr_terminal_weight_is_the_value_function_of_python_controls_discrete_lqr():
    import control

    problem = short().problem()
    model, Ts = problem.model, 0.002
    P, K = lqr_terminal(model, problem.Qz, problem.Qu, Ts)
    A, B, T = model.reduced_linearisation()
    sys_d = control.c2d(control.ss(A, B, np.eye(4), 0), Ts, method="zoh")
    Kd, Pd, _ = control.dlqr(sys_d.A, sys_d.B, Ts * T.T @ problem.Qz @ T, Ts * problem.Qu)
    mech = [model.state_index(n) for n in model.mechanical_states]
    assert np.allclose(P[np.ix_(mech, mech)], Pd, rtol=1e-8)
    assert np.allclose(K[:, mech], Kd, rtol=1e-8)
    assert not P[model.state_index("s")].any() and not K[:, model.state_index("s")].any()


def test_the_compiled_loop_is_the_sampled_policy_loop_on_the_half_car():
    config = Config(model_kind="half_car").replace(horizon=Horizon(T=0.3, dt=0.001))
    problem = config.problem()
    policy = mpc(problem, horizon=0.05, sample_time=0.002, iterations=2)
    compiled = policy.run(problem)
    python = SampledPolicy.run(policy, problem)  # act() per sample, from Python
    assert compiled.u.shape == (300, 2)
    assert np.array_equal(compiled.z, python.z) and np.array_equal(compiled.u, python.u)
    assert np.all(compiled.u[::2] == compiled.u[1::2])  # held over each 2-step sample
    passive = problem.simulate()
    assert problem.trajectory_cost(compiled) < 0.5 * problem.trajectory_cost(passive)
    assert set(policy.info["solve_time"]) >= {"median_s", "p99_s", "max_s", "missed_samples"}
    assert policy.info["solve_time"]["samples"] == 150


def test_bounds_are_never_exceeded_and_bind():
    problem = short(actuator=Actuator(u_max=3000.0)).problem()
    for settings in ({}, {"u_max": 1200.0, "iterations": 3}):
        trajectory = mpc(problem, horizon=0.1, **settings).run(problem)
        bound = settings.get("u_max", 3000.0)
        assert np.abs(trajectory.u).max() <= bound
        assert np.mean(np.abs(trajectory.u) >= bound) > 0.02


def test_a_delayed_and_noisy_preview_is_reproducible_from_its_seed():
    problem = short().problem()
    settings = dict(horizon=0.05, preview_delay=0.02, preview_noise="C", preview_noise_seed=7)
    first, again = mpc(problem, **settings), mpc(problem, **settings)
    other = mpc(problem, **(settings | {"preview_noise_seed": 8}))
    assert np.array_equal(first.run(problem).u, again.run(problem).u)
    assert not np.array_equal(first.Wc, other.Wc)
    # what the sensor reports: the true road 20 ms late plus the class C error of seed 7
    t = 0.5 * first.Ts * np.arange(len(first.Wc))
    error = ISO8608Road(road_class="C", speed=20.0, seed=7)
    expected = problem.model.road_inputs(DelayedRoad(problem.road, 0.02), t) \
        + problem.model.road_inputs(error, t)
    assert np.allclose(first.Wc, expected, rtol=0, atol=1e-15)
    # the plant still meets the true road: a perfect preview does better
    perfect = mpc(problem, horizon=0.05)
    assert problem.trajectory_cost(perfect.run(problem)) < problem.trajectory_cost(first.run(problem))


def test_a_preview_error_with_the_roads_own_seed_is_refused():
    config = short().replace()
    problem = config.problem(road=ISO8608Road(seed=3))
    with pytest.raises(ConfigError, match="controllers.mpc.preview_noise_seed"):
        mpc(problem, preview_noise="B", preview_noise_seed=3)


@pytest.mark.parametrize("settings, key", [
    ({"sample_time": 0.0015}, "controllers.mpc.sample_time"),
    ({"sample_time": 0.003}, "controllers.mpc.sample_time"),  # does not divide T = 0.5 s
    ({"horizon": 0.0105, "sample_time": 0.005}, "controllers.mpc.horizon"),
])
def test_sample_time_and_horizon_must_be_whole_numbers_of_steps(settings, key):
    with pytest.raises(ConfigError) as error:
        mpc(short().problem(), **settings)
    assert error.value.key == key


def test_the_settings_are_validated_and_documented():
    with pytest.raises(ConfigError, match="controllers.mpc.terminal"):
        Config.from_dict({"controllers": {"mpc": {"terminal": "zero"}}})
    with pytest.raises(ConfigError, match="controllers.mpc.iterations"):
        Config.from_dict({"controllers": {"mpc": {"iterations": 0}}})
    text = Config().to_toml()
    mpc = text[text.index("[controllers.mpc]"):]
    for key in ("horizon", "sample_time", "iterations", "terminal", "u_max",
                "fixed_horizon", "preview_delay", "preview_noise", "preview_noise_seed"):
        assert f"\n{key} = " in mpc or f"\n# {key}: " in mpc, key


def test_the_terminal_weight_settings():
    problem = short(T=0.3).problem()
    lqr, qt = mpc(problem, horizon=0.1), mpc(problem, horizon=0.1, terminal="QT")
    assert np.array_equal(qt.P, problem.QT) and not np.array_equal(lqr.P, problem.QT)
    fixed = mpc(problem, horizon=0.1, fixed_horizon=True)
    assert fixed.n_road == fixed.n_samples + 100 and len(fixed.Wc) == 2 * fixed.n_road + 1
    costs = [problem.trajectory_cost(p.run(problem)) for p in (lqr, qt, fixed)]
    assert len(set(costs)) == 3 and all(np.isfinite(costs))


def test_compare_robustness_and_sweep_run_mpc(tmp_path, capsys):
    config = tmp_path / "short.toml"
    config.write_text("[horizon]\nT = 0.3\n\n[controllers.mpc]\nhorizon = 0.05\n")
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(config), "--controllers", "passive,lqr,mpc", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())["controllers"]
    assert summary["mpc"]["J"] < summary["passive"]["J"]
    timing = summary["mpc"]["design"]["solve_time"]
    assert timing["samples"] == 300 and 0 < timing["median_s"] <= timing["p99_s"] <= timing["max_s"]
    assert (out / "trajectory_mpc.csv").exists()
    assert main(["robustness", "--config", str(config), "--controllers", "mpc", "--out", str(tmp_path / "rob")]) == 0
    assert "mpc" in capsys.readouterr().out
    sweep = parse_sweep({"config": {"horizon": {"T": 0.2}, "controllers": {"mpc": {"iterations": 1}}},
                         "work": {"kind": "compare"}, "axes": {"controllers.mpc.horizon": [0.05, 0.1]}})
    short_, long_ = (run_case(c, sweep.case_config(c), sweep.work.run, sweep.options)["metrics"] for c in sweep.cases)
    assert long_["mpc.J"] < short_["mpc.J"] < short_["passive.J"] and short_["lqr.J"] == long_["lqr.J"]


def test_robustness_designs_on_the_nominal_model():
    config = short(T=0.3).replace(controllers=ControllerParams(settings={"mpc": {"horizon": 0.05}}))
    rows, plants = robustness_study(config, build_controllers(config.sections["controllers"], ["mpc"]),
                                    RobustnessParams())
    by_plant = {r.plant: r for r in rows}
    assert by_plant["nominal"].retained_cost == pytest.approx(1.0)
    assert 0.0 < by_plant["m2+20%"].retained_cost < 1.5
    assert by_plant["m2+20%"].cost != by_plant["m2-20%"].cost


def test_a_model_without_a_linearisation_needs_the_QT_terminal():
    from ridecontrol.problem import OptimalControlProblem
    from tests.test_core import Oscillator

    class Cornerless(Oscillator):
        corners = ()  # so no corners, no linearisation

    model = Cornerless()
    assert not model.offers("linearisation")
    problem = OptimalControlProblem(model, short().road, np.array([0.01, 0.0, 0.0]), Horizon(T=0.2))
    with pytest.raises(ConfigError, match="terminal"):
        mpc(problem, horizon=0.05)
    trajectory = mpc(problem, horizon=0.05, terminal="QT").run(problem)
    assert problem.trajectory_cost(trajectory) < problem.cost(np.zeros(problem.control_shape))


def test_compare_with_mpc_on_the_half_car_uses_both_actuators():
    config = Config(model_kind="half_car").replace(horizon=Horizon(T=0.3, dt=0.001),
                                                   controllers=ControllerParams(settings={"mpc": {"horizon": 0.05}}))
    problem = config.problem()
    evaluations = compare(problem, build_controllers(config.sections["controllers"], ["passive", "mpc"]))
    assert evaluations[1].cost < evaluations[0].cost
    assert np.all(np.abs(evaluations[1].trajectory.u).max(axis=0) > 100.0)


def test_the_preview_command_writes_the_curves_and_references(tmp_path, capsys):
    config = tmp_path / "short.toml"
    config.write_text("[horizon]\nT = 0.3\n")
    out = tmp_path / "preview"
    assert main(["preview", "--config", str(config), "--lengths", "0.05,0.01", "--out", str(out)]) == 0
    lines = (out / "preview.csv").read_text().splitlines()
    assert lines[0].startswith("road,preview_s,J,wk_rms_body_acceleration,solve_median_s")
    # the quarter-car does not roll: no roll columns, none in the printed rows
    assert (out / "references.csv").read_text().splitlines()[0] == "road,controller,J,wk_rms_body_acceleration"
    assert "roll" not in capsys.readouterr().out
    assert [tuple(line.split(",")[:2]) for line in lines[1:]] == [
        ("configured", "0.01"), ("configured", "0.05"), ("iso8608", "0.01"), ("iso8608", "0.05")]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["roads"]["iso8608"]["road_class"] == "C"
    refs = {(r["road"], r["controller"]): r["J"] for r in summary["references"]}
    for row in summary["rows"]:
        assert refs[(row["road"], "optimal")] < row["J"]  # no causal controller beats the optimum
    assert (out / "preview.png").stat().st_size > 10000
    assert main(["preview", "--config", str(config), "--lengths", "0.0015", "--out", str(tmp_path / "x")]) == 2
    assert "--lengths" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_the_mpc_module_imports_first_in_a_fresh_process():
    import subprocess
    import sys

    code = "import ridecontrol.controllers.mpc; from ridecontrol.controllers import CONTROLLERS; print(list(CONTROLLERS))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == str(["passive", "skyhook", "lqr", "optimal", "tracking", "mpc", "semi_soft", "semi_hard",
                               "semi_fixed", "semi_skyhook_on_off", "semi_skyhook", "semi_groundhook", "semi_sh_add",
                               "semi_clipped_optimal"])
