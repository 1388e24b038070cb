"""Transmissibility of the linearised models against an independent solution."""

import json
from dataclasses import replace

import numpy as np
import pytest

from ridecontrol.analysis import modes
from ridecontrol.analysis.frequency import transmissibility
from ridecontrol.analysis.iso2631 import wk_analog
from ridecontrol.cli import main
from ridecontrol.models import HalfCar, QuarterCar
from ridecontrol.params import QuarterCarParams

from .test_half_car import EXAMPLE

F = np.geomspace(0.1, 50.0, 800)


def two_dof_response(model, f, c_sky=0.0):
    """The quarter-car as (-w^2 M + j w C + K) X = (k1 + j w r1, 0) H, solved directly, with an
    optional skyhook damper c_sky on the body (u = -c_sky v2)."""
    v, kl = model.vehicle, model.linear_suspension_stiffness
    out = {"body_acceleration": [], "deflection": [], "tyre_load": []}
    for w in 2 * np.pi * f:
        M = np.diag([v.m1, v.m2])
        C = np.array([[v.r1 + v.r2, -v.r2 - c_sky], [-v.r2, v.r2 + c_sky]])
        K = np.array([[v.k1 + kl, -kl], [-kl, kl]])
        x1, x2 = np.linalg.solve(-w**2 * M + 1j * w * C + K, [v.k1 + 1j * w * v.r1, 0.0])
        out["body_acceleration"].append(-w**2 * x2)
        out["deflection"].append(x2 - x1)
        out["tyre_load"].append(-(v.k1 + 1j * w * v.r1) * (x1 - 1.0))
    return {k: np.array(a) for k, a in out.items()}


@pytest.mark.parametrize("c_sky", [0.0, 2500.0])
def test_quarter_car_transmissibility_is_the_two_dof_solution(c_sky):
    model = QuarterCar()
    K = np.zeros((1, 5))
    K[0, 3] = c_sky
    result = transmissibility(model, F, K)
    reference = two_dof_response(model, F, c_sky)
    for name, H in reference.items():
        assert np.allclose(result.responses[name], H, rtol=1e-7, atol=0), name
    assert np.allclose(result.responses["wk_body_acceleration"], reference["body_acceleration"] * wk_analog(F))


def test_peaks_sit_at_the_modes():
    model = QuarterCar()
    body, wheel = (m.frequency_hz for m in modes(model))
    result = transmissibility(model, F)
    low = F < 3.0
    # body bounce: the travel and tyre load resonate near the body mode, the tyre load near wheel hop
    assert result.frequency_hz[low][np.argmax(result.magnitude("deflection")[low])] == pytest.approx(body, rel=0.1)
    assert result.peak_frequency("tyre_load") == pytest.approx(wheel, rel=0.1)
    assert result.peak_frequency("body_acceleration") == pytest.approx(wheel, rel=0.1)
    # at low frequency the car follows the road: no travel, body acceleration -w^2
    assert abs(result.responses["deflection"][0]) < 0.02
    assert result.responses["body_acceleration"][0] == pytest.approx(-(2 * np.pi * F[0]) ** 2, rel=0.02)


def test_half_car_with_decoupled_corners_is_two_quarter_cars():
    """With Iyy = m2 a b the corners decouple; each is a quarter-car on its own road, the rear
    one delayed by the wheelbase: its tyre load is the front one's times exp(-j w tau)."""
    v = HalfCar().vehicle
    model = HalfCar(replace(v, Iyy=v.m2 * v.a * v.b, k1r=v.k1f, k2r=v.k2f, r1r=v.r1f, r2r=v.r2f, m1r=v.m1f))
    result = transmissibility(model, F)
    tau = model.vehicle.delay
    # the corners differ only in their share of the sprung mass, b/(a+b) and a/(a+b)
    for corner, share, delay in (("front", v.b, 0.0), ("rear", v.a, tau)):
        quarter = QuarterCar(QuarterCarParams(m1=v.m1f, m2=v.m2 * share / (v.a + v.b), k1=v.k1f, k2=v.k2f,
                                              r1=v.r1f, r2=v.r2f), model.bouc_wen)
        reference = two_dof_response(quarter, F)["tyre_load"] * np.exp(-2j * np.pi * F * delay)
        assert np.allclose(result.responses[f"tyre_load_{corner}"], reference, rtol=1e-7), corner


def test_frequency_command(tmp_path, capsys):
    assert main(["frequency", "--out", str(tmp_path / "f"), "--points", "200"]) == 0
    out = capsys.readouterr().out
    assert "mode" in out and "tyre_load" in out
    summary = json.loads((tmp_path / "f" / "summary.json").read_text())
    assert set(summary["peaks"]) == {"passive", "skyhook", "lqr"}
    header = (tmp_path / "f" / "transmissibility.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "frequency_hz" and "lqr.tyre_load" in header
    assert (tmp_path / "f" / "transmissibility.png").stat().st_size > 0
    assert main(["frequency", "--config", str(EXAMPLE), "--out", str(tmp_path / "h"), "--points", "50"]) == 0
    capsys.readouterr()
    # a policy that is no constant feedback, and bad frequencies, are refused before anything is written
    for argv, key in ((["--controllers", "optimal"], "--controllers"), (["--fmin", "0"], "--fmin"),
                      (["--fmax", "0.01"], "--fmax"), (["--points", "1"], "--points")):
        assert main(["frequency", "--out", str(tmp_path / "bad"), *argv]) == 2
        assert key in capsys.readouterr().err
        assert not (tmp_path / "bad").exists()
