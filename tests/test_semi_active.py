"""The rule-based semi-active laws (ridecontrol.controllers.semi_active): each against a case computed
by hand, the driver's range along closed-loop runs, the damper's energy balance on every step of
those runs, the half-car, and a short `ridecontrol compare` on the example."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ridecontrol.cli import main
from ridecontrol.config import Config
from ridecontrol.controllers import CONTROLLERS, LQR, SEMI_ACTIVE, ControllerParams
from ridecontrol.errors import ConfigError
from tests.test_mr_damper import _energy_terms

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "semi_active_iso_c.toml"
NAMES = [c.name for c in SEMI_ACTIVE]
V_MAX = 2.25


def _example(T=0.3, **changes):
    data = tomllib.loads(EXAMPLE.read_text())
    data["horizon"]["T"] = T
    for section, values in changes.items():
        data[section] = {**data.get(section, {}), **values}
    return data


def _problem(T=0.3, **changes):
    config = Config.from_dict(_example(T, **changes))
    return config, config.problem()


def _policy(name, config, problem, **settings):
    params = config.sections["controllers"]
    if settings:
        params = params.with_settings(name, **settings)
    policy = CONTROLLERS[name](params).design(problem)
    policy.reset(problem)
    return policy


# --- by hand --------------------------------------------------------------------------------------

def _spencer_force(problem, d, dd, y, z, u):
    """The Spencer force written out from the paper's law and the scaling (not the element's code)."""
    mr = problem.model.suspensions[0].elements[1].params
    s = mr.force_scale / mr.stroke_scale
    c0, c1 = s * (mr.c0a + mr.c0b * u), s * (mr.c1a + mr.c1b * u)
    alpha, k0, k1 = s * (mr.alpha_a + mr.alpha_b * u), s * mr.k0, s * mr.k1
    ydot = (alpha * z + c0 * dd + k0 * (d - y)) / (c0 + c1)
    return c1 * ydot + k1 * (d - mr.stroke_scale * mr.x0)


def _state(x1, x2, v1, v2, y, z, u):
    return np.array([x1, x2, v1, v2, y, z, u], dtype=float)


@pytest.fixture(scope="module")
def quarter():
    return _problem(T=0.01)


def test_passive_and_fixed_voltages(quarter):
    config, problem = quarter
    z = _state(0.0, 0.01, -0.1, 0.2, 0.0, 0.001, 1.0)
    assert _policy("semi_soft", config, problem).act(0, 0.0, z) == pytest.approx([0.0])
    assert _policy("semi_hard", config, problem).act(0, 0.0, z) == pytest.approx([V_MAX])
    assert _policy("semi_fixed", config, problem, voltage=1.2).act(0, 0.0, z) == pytest.approx([1.2])
    with pytest.raises(ConfigError, match="controllers.semi_fixed.voltage"):
        _policy("semi_fixed", config, problem, voltage=3.0)


@pytest.mark.parametrize("v1, v2, expected", [(-0.1, 0.2, V_MAX),    # vb dd = 0.2 * 0.3 > 0: on
                                              (-0.1, -0.05, 0.0),    # vb dd = -0.05 * 0.05 < 0: off
                                              (0.3, 0.1, 0.0),       # vb dd = 0.1 * -0.2 < 0: off
                                              (0.1, -0.2, V_MAX)])   # vb dd = -0.2 * -0.3 > 0: on
def test_on_off_skyhook_by_hand(quarter, v1, v2, expected):
    config, problem = quarter
    v = _policy("semi_skyhook_on_off", config, problem).act(0, 0.0, _state(0.0, 0.005, v1, v2, 0.0, 0.0, 0.5))
    assert v == pytest.approx([expected])


def test_continuous_skyhook_inverts_the_secant_of_the_force_in_the_voltage(quarter):
    config, problem = quarter
    # extending at 0.1 m/s with the body rising at 0.08 m/s: skyhook's force is achievable
    d, y, zz, u = 0.004, 0.0035, 0.02, 0.6  # z near its saturation (0.0237 m here)
    x1, x2, v1, v2 = 0.0, d, -0.02, 0.08
    dd = v2 - v1
    F0 = _spencer_force(problem, d, dd, y, zz, 0.0)
    F1 = _spencer_force(problem, d, dd, y, zz, V_MAX)
    for gain in (6000.0, 20000.0, 500.0):
        wanted = gain * v2
        expected = min(max(V_MAX * (wanted - F0) / (F1 - F0), 0.0), V_MAX)
        v = _policy("semi_skyhook", config, problem, gain=gain).act(0, 0.0, _state(x1, x2, v1, v2, y, zz, u))
        assert v == pytest.approx([expected], rel=1e-12, abs=1e-12)
    # the three gains cover the three cases: inside the range, clipped at v_max, clipped at 0
    inside = [V_MAX * (g * v2 - F0) / (F1 - F0) for g in (6000.0, 20000.0, 500.0)]
    assert 0.0 < inside[0] < V_MAX and inside[1] > V_MAX and inside[2] < 0.0
    # where the body falls while the damper extends, the force would have to push: 0 V
    v = _policy("semi_skyhook", config, problem, gain=6000.0).act(0, 0.0, _state(x1, x2, -0.2, -0.08, y, zz, u))
    assert v == pytest.approx([0.0])


@pytest.mark.parametrize("v1, v2, expected", [(0.2, -0.1, V_MAX),    # vw dd = 0.2 * -0.3 < 0: on
                                              (0.2, 0.3, 0.0),       # vw dd = 0.2 * 0.1 > 0: off
                                              (-0.2, -0.3, 0.0),     # vw dd = -0.2 * -0.1 > 0: off
                                              (-0.2, 0.1, V_MAX)])   # vw dd = -0.2 * 0.3 < 0: on
def test_groundhook_by_hand(quarter, v1, v2, expected):
    """The wheel force -c vw is the tension -c vw: achievable when vw dd < 0."""
    config, problem = quarter
    v = _policy("semi_groundhook", config, problem).act(0, 0.0, _state(0.0, 0.0, v1, v2, 0.0, 0.0, 0.0))
    assert v == pytest.approx([expected])


def test_skyhook_add_switches_between_its_two_conditions_by_hand(quarter):
    config, problem = quarter
    k, m2 = 12000.0, problem.model.vehicle.m2
    alpha = 2 * np.pi * 2.0
    cases = []
    for d, v1, v2 in [(0.0, -0.1, 0.2),       # small acceleration, vb dd > 0: skyhook's condition, on
                      (0.0, 0.1, -0.2),       # small acceleration, vb dd > 0 again (both negative): on
                      (0.05, 0.1, -0.01),     # large acceleration downwards (spring pulls), dd < 0: ADD, on
                      (-0.05, 0.1, -0.01)]:   # large acceleration upwards, dd < 0: ADD, off
        z = _state(0.0, d, v1, v2, d, 0.0, 0.0)   # y = d, z = 0: the damper's force is its k1 term alone
        dd = v2 - v1
        F = _spencer_force(problem, d, dd, d, 0.0, 0.0)
        ab = -(k * d + F) / m2
        if ab ** 2 - alpha ** 2 * v2 ** 2 <= 0:
            expected = V_MAX if v2 * dd > 0 else 0.0
        else:
            expected = V_MAX if ab * dd > 0 else 0.0
        cases.append((ab ** 2 > alpha ** 2 * v2 ** 2, expected))
        assert _policy("semi_sh_add", config, problem).act(0, 0.0, z) == pytest.approx([expected])
    # the cases exercise both branches and both outcomes of ADD's, where skyhook's would differ
    assert cases == [(False, V_MAX), (False, V_MAX), (True, V_MAX), (True, 0.0)]


def test_clipped_optimal_by_hand_and_its_gain_is_the_lqr_of_the_actuated_car(quarter):
    config, problem = quarter
    policy = _policy("semi_clipped_optimal", config, problem)
    K = np.array(policy.info["gain"]).reshape(1, -1)
    # the design model: the same car with an ideal actuator in place of the damper, the LQR of
    # `lqr` with the same weights (Q on v2 alone is what the default body-velocity weight gives)
    data = _example(T=0.01)
    data["suspension"] = {"elements": ["linear_spring", "actuator"],
                          "parameters": {"linear_spring": data["suspension"]["parameters"]["linear_spring"]}}
    active = Config.from_dict(data).problem()
    lqr = LQR(ControllerParams().with_settings("lqr", Q=[0.0, 0.0, 0.0, 1e4], R=1e-4)).gain(active)
    assert np.allclose(K[0, :4], lqr[0], rtol=1e-10) and np.all(K[0, 4:] == 0.0)
    for x1, x2, v1, v2, y, zz, u in [(0.0, 0.004, -0.05, 0.1, 0.003, 0.0004, 1.0),
                                     (0.0, 0.004, -0.05, 0.1, 0.003, 0.0004, 0.0),
                                     (0.001, -0.003, 0.2, -0.1, -0.002, -0.0006, 2.0),
                                     (0.0, 0.004, 0.3, 0.1, 0.003, 0.0004, 1.0)]:
        z = _state(x1, x2, v1, v2, y, zz, u)
        F = _spencer_force(problem, x2 - x1, v2 - v1, y, zz, u)
        wanted = float(K[0] @ z)
        expected = V_MAX if (wanted - F) * F > 0 else 0.0
        assert policy.act(0, 0.0, z) == pytest.approx([expected])


def test_a_car_without_an_mr_damper_is_refused_naming_the_field():
    data = _example(T=0.01)
    data["suspension"] = {"elements": ["linear_spring", "linear_damper", "actuator"]}
    data["actuator"] = {"u_max": 3000.0}
    config = Config.from_dict(data)
    problem = config.problem()
    for name in NAMES:
        with pytest.raises(ConfigError, match="suspension.elements: .*mr_damper"):
            CONTROLLERS[name](config.sections["controllers"]).design(problem)


# --- closed loop ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def runs():
    config, problem = _problem(T=0.4)
    return problem, {name: CONTROLLERS[name](config.sections["controllers"]).design(problem).run(problem)
                     for name in NAMES}


def _assert_in_the_drivers_range(problem, trajectories):
    iu = problem.model.state_index("mr_u")
    for name, trajectory in trajectories.items():
        u, mr_u = np.array(trajectory.u), np.array(trajectory.z)[:, iu]
        assert u.min() >= 0.0 and u.max() <= V_MAX, name
        assert mr_u.min() >= -1e-12 and mr_u.max() <= V_MAX + 1e-12, name


def test_commands_and_the_filtered_voltage_stay_in_the_drivers_range(runs):
    problem, trajectories = runs
    _assert_in_the_drivers_range(problem, trajectories)
    # the laws switch: each rule-based law but the fixed ones uses both ends or the inside of the range
    for name in ("semi_skyhook_on_off", "semi_skyhook", "semi_groundhook", "semi_sh_add", "semi_clipped_optimal"):
        u = np.array(trajectories[name].u)
        assert u.max() == V_MAX and u.min() == 0.0, name


#: the comfort cost of examples/semi_active_comfort_iso_c.toml
COMFORT = {"wk_body_acceleration": 1000.0, "body_acceleration": 1.0, "travel_max": 0.0298, "travel_excess": 1e10,
           "tyre_load": 2.7e-4}


@pytest.fixture(scope="module")
def optimised():
    """The open-loop optimum and the receding horizon on the voltage, on the comfort cost, on the soft
    damper of examples/semi_active_soft_iso_c.toml (whose 0 V alone lets the travel exceed its limit)."""
    soft = {"linear_spring": {"k": 12000.0}, "mr_damper": {"force_scale": 0.802, "stroke_scale": 5.226}}
    config, problem = _problem(T=0.3, objective=COMFORT, weights={"Qu": 1e-4}, suspension={"parameters": soft},
                               controllers={"names": ["optimal", "mpc"], "max_iter": 100})
    params = config.sections["controllers"].with_settings("mpc", horizon=0.1, sample_time=0.005)
    return problem, {name: CONTROLLERS[name](params).design(problem).run(problem) for name in ("optimal", "mpc")}


def test_the_box_of_a_semi_active_car_is_the_drivers_range():
    from ridecontrol.problem import input_box

    config, problem = _problem(T=0.01)
    assert problem.u_min.tolist() == [0.0] and problem.u_max.tolist() == [V_MAX]
    assert problem.u_box.tolist() == [[0.0], [V_MAX]]
    data = _example(T=0.01)
    del data["actuator"]  # no actuator limit: the driver's range alone bounds the input
    free = Config.from_dict(data).problem()
    assert (free.u_min.tolist(), free.u_max.tolist()) == ([0.0], [V_MAX])
    assert [b.tolist() for b in input_box(problem.model, 1.0)] == [[0.0], [1.0]]  # a lower limit
    paper = Config.from_dict({"actuator": {"u_max": 3000.0}}).problem()
    assert (paper.u_min.tolist(), paper.u_max.tolist()) == ([-3000.0], [3000.0])  # a force: symmetric
    assert Config.from_dict({}).problem().u_max is None and not Config.from_dict({}).bounded
    assert Config.from_dict(data).bounded


def test_the_optimised_voltages_stay_in_the_box_and_meet_its_optimality_conditions(optimised):
    """gn on the voltage keeps 0 <= v <= v_max, uses both ends, and ends at a first-order point of the
    bounded problem: the exact gradient pushes out of the box where v sits on a bound (dJ/dv >= 0 at 0 V,
    <= 0 at v_max) and is small inside; its cost is below the receding horizon's, below the soft damper's (0 V)."""
    problem, trajectories = optimised
    _assert_in_the_drivers_range(problem, trajectories)
    for name, trajectory in trajectories.items():
        u = np.array(trajectory.u)
        assert u.min() == 0.0 and u.max() > 0.5 * V_MAX, name  # it uses the range, not a corner of it
    u = np.array(trajectories["optimal"].u).reshape(-1, 1)
    cost, g = problem.cost_and_gradient(u)
    soft = problem.cost(problem.zero_control())
    mpc = problem.trajectory_cost(trajectories["mpc"])
    print(f"J: 0 V {soft:.4g}, mpc {mpc:.4g}, optimum {cost:.4g}")
    assert cost < mpc < soft
    scale = np.abs(g).max()
    low, high = u[:, 0] == 0.0, u[:, 0] == V_MAX
    inside = ~low & ~high
    assert low.any() and high.any() and inside.any()
    assert g[low].min() >= -1e-6 * scale and g[high].max() <= 1e-6 * scale
    assert np.abs(g[inside]).max() <= 1e-2 * scale


@pytest.mark.parametrize("runs_of", ["runs", "optimised"])
def test_the_damper_never_gives_the_car_energy_it_did_not_store_on_any_semi_active_run(runs_of, request):
    """Per step k of every run, at the grid state: the damper's force in tension F_k, with its
    power taken from the car F_k dd_k, splits exactly as F dd = D + dS/dt - P (S the energy stored
    in its springs k0, k1 and its hysteresis alpha z**2/(2A), P the power of the field as the
    filtered voltage changes alpha; tests/test_mr_damper.py), and

    1. D_k >= 0: every step dissipates;
    2. -F_k dd_k <= -dS/dt + P: the power it gives the car is at most what its storage and its field give up;
    3. the mechanical work beyond the accumulator spring, W_k = sum_{j<=k} dt (F_j - k1 (d_j - x0)) dd_j,
       is >= 0 at every k: from rest, no run ever got net energy out of the damper's valve.
    The steps whose instantaneous (F - k1 (d - x0)) dd is negative (the hysteresis releasing what it
    stored, near reversals) are counted and printed, not forbidden: the model has them. The runs are
    the rule-based laws' and the optimised voltages' (gn and mpc on the comfort cost)."""
    problem, trajectories = request.getfixturevalue(runs_of)
    model = problem.model
    element = model.suspensions[0].elements[1]
    p = np.array(element.pack())
    names = model.state_names
    iq = names.index("mr_y")
    k1, x0 = p[25], p[26]
    for name, trajectory in trajectories.items():
        Z, U = np.array(trajectory.z), np.array(trajectory.u_grid)
        d = Z[:, names.index("x2")] - Z[:, names.index("x1")]
        dd = Z[:, names.index("v2")] - Z[:, names.index("v1")]
        beyond = np.empty(len(d))
        for k in range(len(d)):
            q = Z[k, iq:iq + 3]
            D, dS, P = _energy_terms(element, p, d[k], dd[k], U[k, 0], q)
            f = element.force(d[k], dd[k], U[k, 0], q, 0, p, 0)
            scale = abs(f * dd[k]) + 1.0
            assert D >= 0.0, (name, k)
            assert f * dd[k] == pytest.approx(D + dS - P, rel=1e-9, abs=1e-9 * scale), (name, k)
            assert -f * dd[k] <= -dS + P + 1e-9 * scale, (name, k)
            beyond[k] = (f - k1 * (d[k] - x0)) * dd[k]
        work = np.cumsum(beyond) * problem.dt
        assert work.min() >= 0.0, name
        print(f"{name}: {np.mean(beyond < 0):.1%} of steps with (F - k1 (d - x0)) dd < 0, the most negative "
              f"{beyond.min():.1f} W; dissipated beyond the accumulator {work[-1]:.1f} J in {problem.horizon.T} s")


# --- the half car ---------------------------------------------------------------------------------

def test_every_law_runs_per_corner_on_the_half_car():
    from ridecontrol.elements.mr_damper import corner_scaling

    data = {"model": {"kind": "half_car"}, "horizon": {"T": 0.1, "dt": 1e-4},
            "road": {"kind": "iso8608", "road_class": "C", "speed": 20.0, "seed": 1},
            "initial_state": {"at_rest": True}, "actuator": {"u_max": V_MAX},
            "suspension": {"elements": ["linear_spring", "mr_damper"],
                           "parameters": {"linear_spring": {"k": 20000.0},
                                          "mr_damper": corner_scaling(yield_force=1500.0, soft_damping=800.0)}}}
    config = Config.from_dict(data)
    problem = config.problem()
    model = problem.model
    V, C = model.body_velocity_matrix(), model.deflection_matrix()
    iu = [model.state_index(f"mr_u{s}") for s in model.corner_state_suffixes]
    for name in NAMES:
        policy = CONTROLLERS[name](config.sections["controllers"]).design(problem)
        trajectory = policy.run(problem)
        u = np.array(trajectory.u)
        assert u.shape[1] == 2 and u.min() >= 0.0 and u.max() <= V_MAX, name
        assert np.array(trajectory.z)[:, iu].max() <= V_MAX + 1e-12, name
    # on-off skyhook by hand, per corner: the body velocity above each corner and that corner's deflection rate
    policy = CONTROLLERS["semi_skyhook_on_off"](config.sections["controllers"]).design(problem)
    policy.reset(problem)
    rng = np.random.default_rng(5)
    for _ in range(8):
        z = np.zeros(model.n_states)
        z[:len(model.mechanical_state_names)] = rng.normal(size=len(model.mechanical_state_names)) * 0.05
        f = model.f(z, np.zeros(2), problem.W[0])
        expected = np.where((V @ z) * (C @ f) > 0, V_MAX, 0.0)
        assert policy.act(0, 0.0, z) == pytest.approx(expected)


# --- the command ----------------------------------------------------------------------------------

def test_compare_runs_the_semi_active_ladder_on_the_example(tmp_path, capsys):
    path = tmp_path / "semi.toml"
    path.write_text(EXAMPLE.read_text().replace("T = 5.0", "T = 0.2"))
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "semi_clipped_optimal" in printed
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["controllers"]
    assert list(rows) == NAMES[:2] + NAMES[3:]  # the example's names: all but semi_fixed
    for name in rows:
        assert np.isfinite(rows[name]["wk_rms_body_acceleration"]), name
    assert (out / "comparison.png").stat().st_size > 10000


def test_the_laws_support_only_cars_with_an_mr_damper(quarter):
    config, problem = quarter
    paper = Config.from_dict({}).problem().model
    for cls in SEMI_ACTIVE:
        assert cls.supports(problem.model) and not cls.supports(paper), cls.name


def test_compare_on_the_semi_active_car_gives_its_input_in_volts(tmp_path, capsys):
    """The input is the voltage command: the table, the files and the figure say V, not N or W."""
    from ridecontrol.comparison import COLUMNS, columns
    from ridecontrol.plotting import comparison_figure

    path = tmp_path / "semi.toml"
    path.write_text(EXAMPLE.read_text().replace("T = 5.0", "T = 0.02"))
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(path), "--out", str(out), "--controllers", "semi_soft,semi_hard"]) == 0
    printed = capsys.readouterr().out
    units_line = next(line for line in printed.splitlines() if "[m/s^2]" in line)
    assert "[N]" not in units_line and "[W]" not in units_line, units_line
    assert units_line.count("[V]") == 2 and "[V m/s]" in units_line, units_line   # u_rms, u_peak; P_mean
    assert "newtons" not in printed
    units = json.loads((out / "comparison.units.json").read_text())["columns"]
    assert (units["rms_force"], units["peak_force"], units["mean_power"]) == ("V", "V", "V m/s")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["columns"]["rms_force"]["unit"] == "V" and not summary["warnings"]
    assert json.loads((out / "trajectory_semi_soft.units.json").read_text())["columns"]["u"] == "V"

    config, problem = _problem(T=0.02)
    assert columns(Config.from_dict({}).problem().model) == COLUMNS   # a force actuator's table as before
    rows = {name: CONTROLLERS[name](config.sections["controllers"]).design(problem).run(problem)
            for name in ("semi_soft",)}
    figure = comparison_figure(rows, "", {n: {k: 1.0 for k in COLUMNS} for n in rows}, columns(problem.model))
    texts = [t for ax in figure.axes for t in (ax.get_ylabel(), ax.get_title())]
    assert "input $u$ [V]" in texts, texts
    assert not [t for t in texts if "[N]" in t or "[W]" in t or "force" in t], texts


def test_a_sweep_of_semi_active_cars_gives_its_input_in_volts(tmp_path):
    """results.units.json of every work kind: the effort columns in V on a semi-active car, in N on the paper's."""
    from ridecontrol.sweeps import load_sweep
    from ridecontrol.sweeps.outputs import column_units

    (tmp_path / "semi.toml").write_text(EXAMPLE.read_text())
    for kind, column in (("simulate", "rms_force"), ("optimize", "u_max_abs"), ("compare", "semi_skyhook.rms_force")):
        text = f'[work]\nkind = "{kind}"\n[axes]\n"vehicle.m2" = [250.0, 300.0]\n'
        semi = column_units(load_sweep(_write(tmp_path, f'base = "semi.toml"\n{text}', f"{kind}.toml")))
        paper = column_units(load_sweep(_write(tmp_path, text, f"{kind}_paper.toml")))
        assert (semi[column], paper[column]) == ("V", "N"), kind
        if kind == "simulate":
            assert (semi["mean_power"], paper["mean_power"]) == ("V m/s", "W")


def _write(folder, text, name):
    path = folder / name
    path.write_text(text)
    return path


def test_frequency_and_preview_take_a_semi_active_car(tmp_path, capsys):
    """frequency: the car linearised at rest (the MR force, a product of states, linearised by central
    differences: exact on the linear part, checked on the passive car's linear outputs); preview: skyhook
    is its no-preview reference (the LQR's linearisation hardly sees the voltage)."""
    from ridecontrol.analysis.frequency import linear_outputs
    from ridecontrol.preview import REFERENCES, SEMI_ACTIVE_REFERENCES, reference_names

    config, problem = _problem(T=0.01)
    model = problem.model
    names = ["body_acceleration", "deflection", "tyre_load"]
    C, D, F = linear_outputs(model, names)
    z = np.zeros(model.n_states)
    z[model.state_index("v2")] = 1e-4   # a small body velocity: the output moves by the linear part
    out = model.outputs(z[None], np.zeros((1, 1)), np.zeros((1, len(model.road_input_names))))
    for i, name in enumerate(names):
        assert out[name][0] == pytest.approx(C[i] @ z, rel=1e-6, abs=1e-12), name
    assert reference_names(model) == SEMI_ACTIVE_REFERENCES
    assert reference_names(Config.from_dict({}).problem().model) == REFERENCES
    path = tmp_path / "semi.toml"
    path.write_text(EXAMPLE.read_text().replace("T = 5.0", "T = 0.02"))
    assert main(["frequency", "--config", str(path), "--out", str(tmp_path / "f"), "--controllers", "passive",
                 "--points", "50"]) == 0
    assert "body_acceleration" in capsys.readouterr().out and (tmp_path / "f" / "transmissibility.csv").exists()
