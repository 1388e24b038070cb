"""The full car: heave, pitch and roll on four corners, through the same kernels, adjoint, optimisers and CLI."""

import csv
import json
import subprocess
import sys
import tomllib
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from ridecontrol.analysis import modes
from ridecontrol.analysis.modal import mode_shapes
from ridecontrol.config import Config, load_config
from ridecontrol.elements import SuspensionParams
from ridecontrol.gradcheck import check_gradient
from ridecontrol.models import CAPABILITIES, MODELS, FullCar, FullCarParams, HalfCar, HalfCarParams
from ridecontrol.params import BoucWenParams, Horizon
from ridecontrol.problem import OptimalControlProblem
from ridecontrol.roads import BumpRoad, HarmonicRoad

from .conftest import assert_vjp_and_dfdp_exact

EXAMPLE = Path(__file__).parents[1] / "examples" / "fullcar.toml"

#: Front and rear deliberately different; the bars, tracks and Ixx unequal too.
CAR = FullCarParams(m2=1480.0, Iyy=2150.0, Ixx=520.0, a=1.15, b=1.45, track_f=1.58, track_r=1.52, V=17.0,
                    m1f=42.0, m1r=37.0, k1f=210000.0, k1r=190000.0, r1f=90.0, r1r=120.0, k2f=19000.0,
                    k2r=23500.0, r2f=1400.0, r2r=1700.0, k_arb_f=30000.0, k_arb_r=8000.0)


def half_of(v: FullCarParams) -> HalfCarParams:
    """The half-car that is one side of the symmetric full car ``v``: half its body."""
    shared = {k: val for k, val in asdict(v).items() if k in HalfCarParams.__dataclass_fields__}
    return HalfCarParams(**shared | {"m2": v.m2 / 2, "Iyy": v.Iyy / 2})


def full_problem(vehicle=None, horizon=Horizon(T=0.3, dt=0.001), road=None, **kwargs):
    model = FullCar(vehicle)
    return OptimalControlProblem(model, road or HarmonicRoad(amplitudes=(0.03, 0.004)),
                                 np.array(model.default_state()), horizon, **kwargs)


# --- the interface ----------------------------------------------------------------------

def test_registered_configurable_and_declaring_every_capability():
    assert MODELS["full_car"] is FullCar
    config = Config.from_dict({"model": {"kind": "full_car"}, "vehicle": {"Ixx": 450.0, "k_arb_r": 0.0},
                               "initial_state": {"phi": 0.01}})
    model = config.model()
    assert (model.vehicle.Ixx, model.vehicle.k_arb_r) == (450.0, 0.0)
    assert config.initial_state[model.state_index("phi")] == 0.01
    assert config.problem().control_shape == (5000, 4)
    assert Config.from_dict(tomllib.loads(config.to_toml())).to_dict() == config.to_dict()
    assert model.missing(CAPABILITIES) == []
    assert model.n_states == 18 and model.hysteresis_states == (14, 15, 16, 17)
    A, B, T = model.reduced_linearisation()
    assert A.shape == (14, 14) and B.shape == (14, 4) and T.shape == (18, 14)


def test_each_wheel_meets_its_track_the_right_one_offset_and_the_rear_one_wheelbase_later():
    v = FullCarParams(a=1.1, b=1.5, V=13.0, right_track_gain=-0.5, right_track_offset=0.65)
    model = FullCar(v)
    road = HarmonicRoad()
    t = np.linspace(0.0, 1.0, 1001)
    w = model.road_inputs(road, t)
    for c, (gain, delay) in enumerate(((1.0, 0.0), (-0.5, 0.05), (1.0, 0.2), (-0.5, 0.25))):
        after = t >= delay
        np.testing.assert_allclose(w[after, 2 * c], gain * road.h(t[after] - delay), rtol=0, atol=1e-15)
        np.testing.assert_allclose(w[after, 2 * c + 1], gain * road.hdot(t[after] - delay), rtol=0, atol=1e-13)
        # until it reaches the track's start the wheel rolls on flat road at the start's height
        assert np.all(w[~after, 2 * c] == gain * road.h(0.0)) and np.all(w[~after, 2 * c + 1] == 0.0)
    # the frequency domain says the same: a harmonic road's inputs are Re(g(i w) H e^(i w t)) once every wheel is on it
    one = HarmonicRoad(amplitudes=(0.02,), frequencies=(3.0,), phases=(0.0,))
    later = t >= 0.25
    g = model.road_input_transfer(np.array([2j * np.pi * 3.0]))[:, 0]
    expected = np.imag(0.02 * g[:, None] * np.exp(2j * np.pi * 3.0 * t[later])).T  # sin: the imaginary part
    np.testing.assert_allclose(model.road_inputs(one, t)[later], expected, rtol=0, atol=1e-12)


def test_outputs_are_consistent_with_the_state_derivative():
    problem = full_problem(FullCarParams(right_track_offset=0.8, seat_x=0.4, seat_y=0.35))
    rng = np.random.default_rng(2)
    traj = problem.simulate(1000.0 * rng.standard_normal(problem.control_shape))
    model, v = problem.model, problem.model.vehicle
    for k in (57, 123, 299):
        f = model.f(traj.z[k], traj.u[k], traj.w[k])
        heave, pitch, roll = (f[model.state_index(n)] for n in ("vb", "omega_theta", "omega_phi"))
        assert traj["body_acceleration"][k] == pytest.approx(heave, rel=1e-12)
        assert traj["pitch_acceleration"][k] == pytest.approx(pitch, rel=1e-12)
        assert traj["roll_acceleration"][k] == pytest.approx(roll, rel=1e-12)
        assert traj["seat_acceleration"][k] == pytest.approx(heave - 0.4 * pitch + 0.35 * roll, rel=1e-12)
        assert traj["body_acceleration_rear_right"][k] == pytest.approx(
            heave + v.b * pitch - v.track_r / 2 * roll, rel=1e-12)
        for c, where in enumerate(model.corners):
            wheel = f[model.state_index(f"v1{('fl', 'fr', 'rl', 'rr')[c]}")]
            assert traj[f"wheel_acceleration{where}"][k] == pytest.approx(wheel, rel=1e-12, abs=1e-9)
    assert np.max(np.abs(traj["roll_acceleration"])) > 0.1  # the offset right track rolls the car


# --- the symmetric full car on identical tracks is two half-cars side by side ---------------------

@pytest.mark.parametrize("tyre, road", [("linear", HarmonicRoad(amplitudes=(0.05, 0.01), frequencies=(1.3, 8.0),
                                                                phases=(0.2, -1.0))),
                                        ("unilateral", BumpRoad(height=0.12, length=0.6, speed=17.0, start=1.7))])
def test_symmetric_full_car_on_identical_tracks_is_the_half_car(tyre, road):
    v = FullCarParams(**asdict(CAR) | {"tyre": tyre})
    horizon = Horizon(T=1.0, dt=0.001)
    rng = np.random.default_rng(11)
    u_half = 800.0 * rng.standard_normal((horizon.n_steps, 2))
    z0_half = 1e-3 * np.array([1.0, -2.0, 3.0, 0.5, 20.0, -10.0, 40.0, 5.0, 1.0, -0.5])
    half = OptimalControlProblem(HalfCar(half_of(v)), road, z0_half, horizon).simulate(u_half)
    full_model = FullCar(v)
    # each half-car state on both sides; roll and its rate zero
    pick = {"x1fl": "x1f", "x1fr": "x1f", "x1rl": "x1r", "x1rr": "x1r", "zb": "zb", "theta": "theta",
            "v1fl": "v1f", "v1fr": "v1f", "v1rl": "v1r", "v1rr": "v1r", "vb": "vb", "omega_theta": "omega",
            "sfl": "sf", "sfr": "sf", "srl": "sr", "srr": "sr"}
    columns = [HalfCar.state_names.index(pick[n]) for n in full_model.state_names if n in pick]
    z0 = np.zeros(full_model.n_states)
    same = [full_model.state_index(n) for n in full_model.state_names if n in pick]
    z0[same] = z0_half[columns]
    full = OptimalControlProblem(full_model, road, z0, horizon).simulate(u_half[:, [0, 0, 1, 1]])
    expected = half.z[:, columns]
    error = np.max(np.abs(full.z[:, same] - expected) / np.abs(expected).max(axis=0))
    print(f"full car against the half-car ({tyre} tyre): max relative error {error:.2e}")
    assert error <= 1e-12
    assert np.all(full.z[:, [full_model.state_index("phi"), full_model.state_index("omega_phi")]] == 0.0)
    if tyre == "unilateral":  # the bump lifts the wheels: the tyre's branch without contact is compared too
        assert np.min(half["tyre_load_front"]) == pytest.approx(-half.model.static_tyre_loads[0])


# --- modes against an independent eigen-solution ----------------------------------------

def assembled_modes(v: FullCarParams, bouc_wen: BoucWenParams):
    """Frequencies [Hz], damping ratios and shapes of the linear full car, from M, C, K written from the energies.

    Coordinates ``q = (zb, theta, phi, x1fl, x1fr, x1rl, x1rr)``; the Bouc-Wen spring on its linear
    equivalent ``k2 (alpha + (1 - alpha) a)``. Each suspension's deflection is ``g . q`` with
    ``g = (1, l, y, -e_c)``; an anti-roll bar's twist ``(d_l - d_r)/t`` has stiffness ``K``.
    """
    M = np.diag([v.m2, v.Iyy, v.Ixx, v.m1f, v.m1f, v.m1r, v.m1r])
    K, C = np.zeros((7, 7)), np.zeros((7, 7))
    ratio = bouc_wen.alpha + (1 - bouc_wen.alpha) * bouc_wen.a
    corners = [(-v.a, v.track_f / 2, v.k2f, v.r2f, v.k1f, v.r1f), (-v.a, -v.track_f / 2, v.k2f, v.r2f, v.k1f, v.r1f),
               (v.b, v.track_r / 2, v.k2r, v.r2r, v.k1r, v.r1r), (v.b, -v.track_r / 2, v.k2r, v.r2r, v.k1r, v.r1r)]
    g = []
    for c, (x, y, k2, r2, k1, r1) in enumerate(corners):
        gc = np.zeros(7)
        gc[:3], gc[3 + c] = (1.0, x, y), -1.0
        g.append(gc)
        K += ratio * k2 * np.outer(gc, gc)
        C += r2 * np.outer(gc, gc)
        K[3 + c, 3 + c] += k1
        C[3 + c, 3 + c] += r1
    for left, (k_bar, t) in zip((0, 2), ((v.k_arb_f, v.track_f), (v.k_arb_r, v.track_r))):
        twist = (g[left] - g[left + 1]) / t
        K += k_bar * np.outer(twist, twist)
    # M q'' + C q' + K q = 0 as the pencil (A, B) on x = (q, q')
    A = np.block([[np.zeros((7, 7)), np.eye(7)], [-K, -C]])
    B = np.block([[np.eye(7), np.zeros((7, 7))], [np.zeros((7, 7)), M]])
    lam, vectors = scipy.linalg.eig(A, B)
    keep = np.flatnonzero(lam.imag > 0)
    keep = keep[np.argsort(np.abs(lam[keep]))]
    shapes = vectors[:7, keep].T
    shapes = (shapes / shapes[np.arange(len(keep)), np.argmax(np.abs(shapes), axis=1)][:, None]).real
    return np.abs(lam[keep]) / (2 * np.pi), -lam[keep].real / np.abs(lam[keep]), shapes


@pytest.mark.parametrize("vehicle, bouc_wen", [(FullCarParams(), BoucWenParams()),
                                               (CAR, BoucWenParams(alpha=0.3, a=1.2, beta=300.0, gamma=50.0, p=1.5))])
def test_seven_modes_match_an_eigen_solution_of_the_assembled_matrices(vehicle, bouc_wen):
    model = FullCar(vehicle, bouc_wen)
    found = modes(model)
    frequencies, damping, shapes = assembled_modes(vehicle, bouc_wen)
    print("modes [Hz]:", ", ".join(f"{m.frequency_hz:.4f} (zeta {m.damping_ratio:.3f})" for m in found))
    assert len(found) == len(frequencies) == 7
    np.testing.assert_allclose([m.frequency_hz for m in found], frequencies, rtol=1e-9)
    np.testing.assert_allclose([m.damping_ratio for m in found], damping, rtol=1e-9)
    names = ("zb", "theta", "phi", "x1fl", "x1fr", "x1rl", "x1rr")
    got = np.array([[shape[n] for n in names] for shape in mode_shapes(model)])
    # an antisymmetric mode has two largest entries, +-1: its sign is a tie the rounding breaks
    signs = np.sign(np.sum(got * shapes, axis=1))
    np.testing.assert_allclose(got, signs[:, None] * shapes, rtol=0, atol=1e-9)


def test_the_anti_roll_bars_stiffen_roll_alone():
    """Without bars the roll mode is slower; heave and pitch, which do not twist the bars, keep their modes."""
    with_bars = modes(FullCar(CAR))
    without = modes(FullCar(FullCarParams(**asdict(CAR) | {"k_arb_f": 0.0, "k_arb_r": 0.0})))
    assert [m.frequency_hz for m in without[:2]] == pytest.approx([m.frequency_hz for m in with_bars[:2]], rel=1e-12)
    assert without[2].frequency_hz < 0.8 * with_bars[2].frequency_hz


# --- exact derivatives ------------------------------------------------------------------

LAGGED = SuspensionParams(elements=("bouc_wen", "linear_damper", "bump_stop", "lagged_actuator"))


@pytest.mark.parametrize("tyre, suspension", [("linear", None), ("unilateral", None), ("linear", LAGGED)])
def test_jacobians_vjp_and_dfdp_match_finite_differences(tyre, suspension):
    # with LAGGED each corner has two states (s, the actuator's force) and bump stops 2 cm away
    model = FullCar(FullCarParams(**asdict(CAR) | {"tyre": tyre, "bump_stop_travel": 0.02}), None, suspension)
    rng = np.random.default_rng(0)
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    per_corner = {"s": 0.01, "fa": 500.0}
    scale = np.array([0.05] * 4 + [0.05, 0.02, 0.02] + [0.5] * 5 + [0.2, 0.2]
                     + [per_corner[n[:-2]] for n in model.state_names[14:]])
    for _ in range(3):
        z, u, w = rng.standard_normal(nz) * scale, rng.standard_normal(nu) * 2000.0, rng.standard_normal(nw) * 0.01
        if tyre == "unilateral":  # the front left wheel 8 cm above its road: no contact
            z[0], w[0] = 0.08, 0.0
            assert (model.tyre_load_matrices()[0] @ z + model.tyre_load_matrices()[1] @ w)[0] < -model.static_tyre_loads[0]
        A, B = model.jacobians(z, u, w)
        # steps far smaller than |s| and |s dd|: no sign() kink is crossed
        h = 1e-7 * np.maximum(np.abs(z), 1e-3)
        numeric = np.column_stack([(model.f(z + e, u, w) - model.f(z - e, u, w)) / (2 * e[j])
                                   for j, e in enumerate(np.diag(h))])
        np.testing.assert_allclose(A, numeric, rtol=1e-6, atol=1e-6 * np.abs(numeric).max())
        numeric = np.column_stack([(model.f(z, u + e, w) - model.f(z, u - e, w)) / 2.0 for e in np.eye(nu)])
        np.testing.assert_allclose(B, numeric, rtol=1e-9, atol=1e-15)
        assert_vjp_and_dfdp_exact(model, z, u, w, A, B, rng)


def test_adjoint_gradient_of_the_optimal_control_cost_passes_the_taylor_test():
    problem = full_problem(FullCarParams(right_track_offset=0.8))
    u = 300.0 * np.random.default_rng(4).standard_normal(problem.control_shape)
    check = check_gradient(problem, u, seed=1)
    print(f"gradient check: relative error {check.relative_error:.2e}, Taylor order {check.order:.3f}")
    assert check.relative_error < 1e-6 and check.order > 1.8


# --- the CLI on examples/fullcar.toml ---------------------------------------------------

def ridecontrol(*args, cwd):
    done = subprocess.run([sys.executable, "-m", "ridecontrol.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=900)
    assert done.returncode == 0, done.stderr
    return done


def test_cli_modal_simulate_optimize_on_the_example(tmp_path):
    config = load_config(EXAMPLE)
    assert config.model_kind == "full_car" and config.model().vehicle.right_track_offset > 0
    modal = json.loads(ridecontrol("modal", "--config", str(EXAMPLE), "--json", cwd=tmp_path).stdout)
    assert [m["frequency_hz"] for m in modal["modes"]] == pytest.approx([m.frequency_hz for m in modes(config.model())],
                                                                        rel=1e-12)
    done = ridecontrol("simulate", "--config", str(EXAMPLE), "--out", "sim", cwd=tmp_path)
    assert "phi: peak" in done.stdout and "warning" not in done.stdout + done.stderr  # the tyres stay on the road
    assert (tmp_path / "sim" / "response.png").stat().st_size > 0
    ridecontrol("optimize", "--config", str(EXAMPLE), "--method", "gn", "--out", "opt", "--quiet", cwd=tmp_path)
    header = (tmp_path / "opt" / "control.csv").read_text().splitlines()[0]
    assert header == "t,u_front_left,u_front_right,u_rear_left,u_rear_right"
    summary = json.loads((tmp_path / "opt" / "summary.json").read_text())
    print(f"optimize gn: J {summary['cost_uncontrolled']:.6g} -> {summary['cost_optimal']:.6g}")
    assert summary["converged"] and summary["cost_optimal"] < 0.5 * summary["cost_uncontrolled"]
    for figure in ("cost_history", "control", "displacements", "hysteresis"):
        assert (tmp_path / "opt" / f"{figure}.png").stat().st_size > 0


def test_cli_compare_runs_every_controller_on_the_example(tmp_path):
    short = tmp_path / "fullcar.toml"
    short.write_text(load_config(EXAMPLE).replace(horizon=Horizon(T=0.5, dt=0.001)).to_toml())
    names = ["passive", "skyhook", "lqr", "optimal", "mpc"]
    done = ridecontrol("compare", "--config", str(short), "--controllers", ",".join(names), "--out", "cmp", cwd=tmp_path)
    rows = json.loads((tmp_path / "cmp" / "summary.json").read_text())["controllers"]
    assert list(rows) == names
    cost = {name: rows[name]["J"] for name in names}
    comfort = {name: rows[name]["rms_body_acceleration"] for name in names}
    print("compare J:", ", ".join(f"{name} {J:.5g}" for name, J in cost.items()))
    print("compare RMS body acceleration [m/s^2]:", ", ".join(f"{name} {a:.4g}" for name, a in comfort.items()))
    # the open-loop optimum knows the road: no policy does better on J; the designs on J beat passive on it
    assert cost["optimal"] <= min(cost.values()) * (1 + 1e-9)
    assert all(cost[name] < cost["passive"] for name in ("lqr", "mpc"))
    assert comfort["skyhook"] < comfort["passive"]  # skyhook is designed for comfort, not for J
    assert (tmp_path / "cmp" / "comparison.png").stat().st_size > 0
    # ISO 2631-1's rotation metrics are columns of the printed table, the CSV and its units, after roll_acc_rms,
    # with the values of ride_metrics (passive: the car simulated here, unforced)
    from ridecontrol.analysis import ride_metrics
    from ridecontrol.analysis.ride import ROTATION_METRICS
    rotations = list(ROTATION_METRICS)
    assert rotations == ["we_rms_pitch_acceleration", "we_rms_roll_acceleration", "vibration_total_value"]
    header = (tmp_path / "cmp" / "comparison.csv").read_text().splitlines()[0].split(",")
    at = header.index("rms_roll_acceleration")
    assert header[at + 1:at + 4] == rotations
    units = json.loads((tmp_path / "cmp" / "comparison.units.json").read_text())["columns"]
    assert [units[k] for k in rotations] == ["rad/s^2", "rad/s^2", "m/s^2"]
    printed = done.stdout
    heading = next(line for line in printed.splitlines() if line.startswith("controller"))
    assert heading.split()[5:9] == ["roll_acc_rms", "pitch_w(We)", "roll_w(We)", "VTV"]
    with open(tmp_path / "cmp" / "comparison.csv", newline="") as f:
        table = {row["controller"]: row for row in csv.DictReader(f)}
    expected = ride_metrics(load_config(short).problem().simulate())
    for k in rotations:
        assert float(table["passive"][k]) == pytest.approx(expected[k], rel=1e-12) and expected[k] > 0
        assert [float(table[name][k]) for name in names] == pytest.approx([rows[name][k] for name in names], rel=1e-12)
    assert all(rows[name]["vibration_total_value"] > rows[name]["wk_rms_body_acceleration"] for name in names)


def test_cli_preview_reports_the_roll_of_the_full_car(tmp_path, capsys):
    """On a car that rolls the value-of-preview study reports the RMS roll acceleration, plain and We-weighted,
    per preview length and reference, with a row of the figure; the references' values are ride_metrics'."""
    from ridecontrol.analysis import ride_metrics
    from ridecontrol.cli import main

    short = tmp_path / "fullcar.toml"
    config = load_config(EXAMPLE).replace(horizon=Horizon(T=0.3, dt=0.001))
    short.write_text(config.to_toml())
    out = tmp_path / "preview"
    assert main(["preview", "--config", str(short), "--lengths", "0.02,0.05", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.count("roll acc. rms = ") == 4 and "rad/s^2 (We " in printed
    roll = ["rms_roll_acceleration", "we_rms_roll_acceleration"]
    with open(out / "preview.csv", newline="") as f:
        lines = list(csv.DictReader(f))
    header = (out / "preview.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["road", "preview_s", "J", "wk_rms_body_acceleration", *roll]
    units = json.loads((out / "preview.units.json").read_text())["columns"]
    assert [units[k] for k in roll] == ["rad/s^2", "rad/s^2"]
    summary = json.loads((out / "summary.json").read_text())
    for line, row in zip(lines, summary["rows"], strict=True):
        assert [float(line[k]) for k in roll] == pytest.approx([row[k] for k in roll], rel=1e-12)
        assert all(row[k] > 0 for k in roll)
    with open(out / "references.csv", newline="") as f:
        refs = {(r["road"], r["controller"]): r for r in csv.DictReader(f)}
    passive = ride_metrics(config.problem().simulate())
    assert [float(refs[("configured", "passive")][k]) for k in roll] == pytest.approx([passive[k] for k in roll],
                                                                                     rel=1e-12)
    assert {(r["road"], r["controller"]) for r in summary["references"] if all(k in r for k in roll)} == set(refs)
    assert (out / "preview.png").stat().st_size > 10000


def _example_file(tmp_path, name="fullcar.toml", T=0.3, **values):
    path = tmp_path / name
    path.write_text(load_config(EXAMPLE).with_values(values).replace(horizon=Horizon(T=T, dt=0.001)).to_toml())
    return path


def test_frequency_robustness_identify_and_sweep_run_from_the_example(tmp_path, capsys):
    """The studies modal, simulate, optimize, compare and preview leave out (tested above), on the example:
    frequency with in-phase and anti-phase tracks, robustness and sweeps with the rotation metrics, identify."""
    from ridecontrol.cli import main
    from ridecontrol.identification import generate_record, write_record

    # frequency: on identical tracks the symmetric car does not roll (left = right); on opposite tracks it only
    # rolls and warps, so its centre of mass neither heaves nor pitches
    responses = {}
    for phase, gain in (("in", 1.0), ("anti", -1.0)):
        path = _example_file(tmp_path, f"{phase}.toml", **{"vehicle.right_track_gain": gain,
                                                            "vehicle.right_track_offset": 0.0})
        assert main(["frequency", "--config", str(path), "--controllers", "passive", "--points", "50",
                     "--out", str(tmp_path / phase)]) == 0
        with open(tmp_path / phase / "transmissibility.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        responses[phase] = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    body = next(k for k in responses["in"] if k.startswith("passive") and k.endswith(".body_acceleration"))
    left, right = (next(k for k in responses["in"] if k.startswith("passive") and k.endswith(f"deflection_front_{side}"))
                   for side in ("left", "right"))
    for phase in ("in", "anti"):
        np.testing.assert_allclose(responses[phase][left], responses[phase][right], rtol=1e-9)
    assert responses["anti"][body].max() < 1e-9 * responses["in"][body].max()
    assert responses["anti"][left].max() > 0.1 * responses["in"][left].max()

    # robustness and a simulate sweep: the We-weighted rotations and the vibration total value are columns
    path = _example_file(tmp_path)
    assert main(["robustness", "--config", str(path), "--controllers", "skyhook", "--out", str(tmp_path / "rob")]) == 0
    header = (tmp_path / "rob" / "robustness.csv").read_text().splitlines()[0].split(",")
    assert header[-3:] == ["vibration_total_value", "vibration_total_value_passive", "retained_vibration_total_value"]
    rows = json.loads((tmp_path / "rob" / "summary.json").read_text())["rows"]
    nominal = next(r for r in rows if r["plant"] == "nominal")
    benefit = nominal["vibration_total_value_passive"] - nominal["vibration_total_value"]
    assert benefit != 0 and (nominal["retained_vibration_total_value"] == 1.0 if benefit > 0 else
                             np.isnan(nominal["retained_vibration_total_value"]))
    assert "vibration total value" in capsys.readouterr().out
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{path.name}"\n[work]\nkind = "simulate"\n[axes]\n"vehicle.Ixx" = [450.0, 550.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "sw"), "--workers", "1", "--quiet"]) == 0
    with open(tmp_path / "sw" / "results.csv", newline="") as f:
        cases = list(csv.DictReader(f))
    assert [c["status"] for c in cases] == ["ok", "ok"]
    for k in ("we_rms_pitch_acceleration", "we_rms_roll_acceleration", "vibration_total_value"):
        assert all(float(c[k]) > 0 for c in cases)
    # a softer roll inertia rolls more
    assert float(cases[0]["we_rms_roll_acceleration"]) > float(cases[1]["we_rms_roll_acceleration"])

    # identify: the front suspension stiffness from a record of the example with 1 % noise, started 20 % off
    config = load_config(path)
    t = np.arange(0, 1.0 + 1e-9, 0.001)
    signals = ["body_acceleration", "roll_acceleration", "deflection_front_left", "deflection_front_right"]
    noisy, _ = generate_record(config.replace(horizon=Horizon(T=1.0, dt=0.001)), t, signals, relative_noise=0.01,
                               seed=3)
    write_record(tmp_path / "record.csv", config.model(), noisy)
    start = _example_file(tmp_path, "start.toml", T=1.0, **{"vehicle.k2f": 1.2 * config.model().vehicle.k2f})
    assert main(["identify", str(tmp_path / "record.csv"), "--config", str(start), "--fit", "vehicle.k2f",
                 "--out", str(tmp_path / "fit")]) == 0
    estimate = json.loads((tmp_path / "fit" / "summary.json").read_text())["estimates"]["vehicle.k2f"]
    assert estimate == pytest.approx(config.model().vehicle.k2f, rel=0.01)
    assert (tmp_path / "fit" / "hysteresis.png").stat().st_size > 0
