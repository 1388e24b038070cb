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


@pytest.mark.parametrize("road, warned", [
    (HarmonicRoad(amplitudes=(0.001,), frequencies=(300.0,)), True),   # rad/s typed for Hz, say
    (HarmonicRoad(amplitudes=(0.001,), frequencies=(100.0,)), False),
    (ISO8608Road(road_class="C", speed=50.0), False),                   # 2.83 cycles/m at 180 km/h: 141 Hz
])
def test_road_content_beyond_any_physical_road(road, warned):
    warnings = [w for w in case_warnings(Config(road=road).replace(horizon=Horizon(T=0.5, dt=1e-4)).problem())
                if w.key == "road"]
    assert bool(warnings) == warned
    if warned:
        assert warnings[0].value == pytest.approx(300.0, abs=5.0) and "Hz" in warnings[0].message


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


#: One case per warning: a configuration that triggers it (and no other of its key), the key and the words.
CASES = [
    ("[horizon]\nT = 1.0\ndt = 0.002\n[road]\namplitudes = [0.01, 0.001]\nfrequencies = [1.0, 40.0]\n",
     "horizon.dt", "steps per period of the road's content at 4"),
    ("[horizon]\nT = 0.8\ndt = 0.008\n[road]\namplitudes = [0.01]\nfrequencies = [1.0]\n",
     "horizon.dt", "steps per period of the highest mode at 9.76 Hz"),
    ("[horizon]\nT = 0.5\n[actuator]\nu_max = 3.0\n", "actuator.u_max", "not kilonewtons"),
    ("[horizon]\nT = 0.5\n[road]\namplitudes = [0.8]\nfrequencies = [1.0]\n", "road", "reaches 0.8 m, beyond any road"),
    ("[horizon]\nT = 0.2\ndt = 0.0001\n[road]\namplitudes = [0.001]\nfrequencies = [300.0]\n", "road",
     "are the frequencies in Hz?"),
    ("[horizon]\nT = 1.0\n", "road", "passive: the tyre pulls on the road"),
    ("[horizon]\nT = 1.0\n[analysis]\ntravel_limit = 0.05\n", "analysis.travel_limit",
     "passive: the suspension travels 0.2"),
]


@pytest.mark.parametrize("toml, key, words", CASES)
def test_each_warning_from_the_command_line(tmp_path, capsys, toml, key, words):
    from ridecontrol.cli import main
    import json

    path = tmp_path / "case.toml"
    path.write_text(toml)
    assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "out")]) == 0  # never fatal
    err = capsys.readouterr().err
    stored = json.loads((tmp_path / "out" / "summary.json").read_text())["warnings"]
    matching = [w for w in stored if w["key"] == key and words in w["message"]]
    assert len(matching) == 1 and isinstance(matching[0]["value"], float)
    assert f"warning: {key}: {matching[0]['message']}\n" in err  # the same words on stderr


@pytest.mark.parametrize("command", ["optimize", "reproduce", "compare", "robustness", "frequency"])
def test_every_command_stores_its_warnings(tmp_path, capsys, command):
    """A force limit of 3 N (kilonewtons meant) on the paper's road: the case warning and the passive
    car's contact loss reach stderr and every summary.json."""
    from ridecontrol.cli import main
    import json

    path = tmp_path / "case.toml"
    path.write_text("[horizon]\nT = 0.5\ndt = 0.001\n[actuator]\nu_max = 3.0\n")
    extra = ["--quiet"] if command in ("optimize", "reproduce") else []
    assert main([command, "--config", str(path), "--out", str(tmp_path / "out"), *extra]) == 0
    err = capsys.readouterr().err
    stored = json.loads((tmp_path / "out" / "summary.json").read_text())["warnings"]
    limit = [w for w in stored if w["key"] == "actuator.u_max"]
    assert len(limit) == 1 and limit[0]["value"] == 3.0 and f"warning: actuator.u_max: {limit[0]['message']}" in err
    if command in ("optimize", "reproduce", "compare"):  # these run the car: warnings about each run, by name
        assert any(w["key"] == "road" and w["message"].startswith("passive: the tyre pulls") for w in stored)
        assert "warning: road: passive: the tyre pulls" in err


def test_a_sound_case_warns_about_nothing(tmp_path, capsys):
    from ridecontrol.cli import main

    path = tmp_path / "case.toml"
    path.write_text("[horizon]\nT = 1.0\n[road]\namplitudes = [0.01, 0.002]\nfrequencies = [1.0, 10.0]\n")
    assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "out")]) == 0
    assert "warning" not in capsys.readouterr().err
    path.write_text("[horizon]\nT = 1.0\n[vehicle]\ntyre = \"unilateral\"\n[analysis]\ntravel_limit = 1.0\n")
    assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "out2")]) == 0
    assert "warning" not in capsys.readouterr().err  # a unilateral tyre may leave the road
