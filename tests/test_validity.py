"""Physical-validity warnings: each triggered, with its key and number, and silent on a sound case."""

import pytest

from ridecontrol.analysis import ride_metrics
from ridecontrol.analysis.validity import case_warnings, road_content_frequency, run_warnings
from ridecontrol.config import Config
from ridecontrol.params import Horizon
from ridecontrol.roads import HarmonicRoad, ISO8608Road


def keys(warnings):
    return [w.key for w in warnings]


def test_the_road_content_is_its_highest_frequency():
    problem = Config(road=HarmonicRoad(amplitudes=(0.01, 0.002), frequencies=(1.0, 7.0))).problem()
    assert road_content_frequency(problem) == pytest.approx(7.0, abs=0.3)
    iso = Config(road=ISO8608Road(road_class="B", speed=10.0)).problem()
    assert road_content_frequency(iso) == pytest.approx(10.0 * 2.83, rel=0.05)


@pytest.mark.parametrize("dt, expected", [(0.001, []), (0.004, ["horizon.dt"]), (0.01, ["horizon.dt", "horizon.dt"])])
def test_a_step_too_coarse_for_the_road_or_the_modes(dt, expected):
    road = HarmonicRoad(amplitudes=(0.01, 0.002), frequencies=(1.0, 12.0))
    warnings = case_warnings(Config(road=road).replace(horizon=Horizon(T=1.0, dt=dt)).problem())
    assert keys(warnings) == expected
    assert all(f"dt = {dt:g} s" in w.message and w.value == dt for w in warnings)


@pytest.mark.parametrize("u_max, warned", [(10.0, True), (30.0, True), (40.0, False), (3000.0, False)])
def test_a_force_limit_implausibly_small_for_the_vehicle(u_max, warned):
    """1 % of the static tyre load (40 + 300 kg) g = 3334 N is 33 N."""
    warnings = case_warnings(Config().replace(horizon=Horizon(T=0.5)).problem(u_max=u_max))
    assert ("actuator.u_max" in keys(warnings)) == warned
    if warned:
        assert "kilonewtons" in warnings[0].message and warnings[0].value == u_max


@pytest.mark.parametrize("amplitude, warned", [(0.6, True), (2.0, True), (0.1, False)])
def test_a_road_beyond_any_physical_road(amplitude, warned):
    road = HarmonicRoad(amplitudes=(amplitude,), frequencies=(1.0,))
    assert ("road" in keys(case_warnings(Config(road=road).problem()))) == warned


def test_run_warnings_on_contact_and_travel():
    problem = Config().problem()  # the paper's road: 15 cm of road, the tyre leaves it 40 % of the time
    metrics = ride_metrics(problem.simulate())
    warnings = run_warnings(metrics, travel_limit=0.1, label="passive")
    assert keys(warnings) == ["road", "analysis.travel_limit"]
    assert warnings[0].value == metrics["contact_loss_fraction"] > 0.3
    assert warnings[1].value == metrics["max_suspension_travel"] and "passive: " in warnings[1].message
    assert keys(run_warnings(metrics, travel_limit=1.0)) == ["road"]
    assert run_warnings(metrics, travel_limit=1.0, linear_tyre=False) == []  # a unilateral tyre may lift
    gentle = Config(road=HarmonicRoad(amplitudes=(0.01,), frequencies=(1.0,))).problem()
    assert run_warnings(ride_metrics(gentle.simulate())) == []


@pytest.mark.parametrize("toml, key, words", [
    ("[horizon]\nT = 0.5\ndt = 0.01\n", "horizon.dt", "steps per period"),
    ("[horizon]\nT = 0.5\n[actuator]\nu_max = 3.0\n", "actuator.u_max", "not kilonewtons"),
    ("[horizon]\nT = 0.5\n[road]\namplitudes = [0.8]\nfrequencies = [1.0]\n", "road", "beyond any road"),
    ("[horizon]\nT = 1.0\n", "road", "pulls on the road"),
    ("[horizon]\nT = 1.0\n[analysis]\ntravel_limit = 0.05\n", "analysis.travel_limit", "beyond the limit of 0.05 m"),
])
def test_each_warning_from_the_command_line(tmp_path, capsys, toml, key, words):
    from ridecontrol.cli import main
    import json

    path = tmp_path / "case.toml"
    path.write_text(toml)
    assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "out")]) == 0  # never fatal
    err = capsys.readouterr().err
    assert f"warning: {key}: " in err and words in err
    stored = json.loads((tmp_path / "out" / "summary.json").read_text())["warnings"]
    assert any(w["key"] == key and words in w["message"] and isinstance(w["value"], float) for w in stored)


def test_a_sound_case_warns_about_nothing(tmp_path, capsys):
    from ridecontrol.cli import main

    path = tmp_path / "case.toml"
    path.write_text("[horizon]\nT = 1.0\n[road]\namplitudes = [0.01, 0.002]\nfrequencies = [1.0, 10.0]\n")
    assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "out")]) == 0
    assert "warning" not in capsys.readouterr().err
    path.write_text("[horizon]\nT = 1.0\n[vehicle]\ntyre = \"unilateral\"\n[analysis]\ntravel_limit = 1.0\n")
    assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "out2")]) == 0
    assert "warning" not in capsys.readouterr().err  # a unilateral tyre may leave the road
