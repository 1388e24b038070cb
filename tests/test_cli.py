"""The command line: outputs, exit statuses, no overwrite without --force, Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ridecontrol.cli import main
from ridecontrol.io import read_csv

# the tests send signals: their dispositions are the defaults, also under nohup (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("signal_dispositions")

SHORT = "[horizon]\nT = 0.5\ndt = 0.001\n"


@pytest.fixture
def short_config(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


def snapshot(folder):
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()} if folder.exists() else None


def test_config_prints_loadable_toml(tmp_path, capsys):
    assert main(["config"]) == 0
    path = tmp_path / "c.toml"
    path.write_text(capsys.readouterr().out)
    assert main(["config", "--config", str(path)]) == 0
    assert "m2 = 300.0" in capsys.readouterr().out


def test_modal_json_is_one_object(capsys):
    assert main(["modal", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    freqs = [m["frequency_hz"] for m in data["modes"]]
    assert len(freqs) == 2 and freqs == sorted(freqs)
    assert all(0 < m["damping_ratio"] < 1 for m in data["modes"])


def test_simulate_writes_files(tmp_path, short_config):
    out = tmp_path / "sim"
    assert main(["simulate", "--config", str(short_config), "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {"trajectory.csv", "trajectory.units.json", "summary.json", "response.png",
                                              ".ridecontrol.json"}
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,x1,x2,v1,v2,s,u,h"
    table = read_csv(out / "trajectory.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["peak"]["x2"] == pytest.approx(np.abs(table["x2"]).max(), rel=1e-8)
    assert summary["t_ss"] == 0.25
    # A second run needs --force and leaves the folder as it was without it.
    before = snapshot(out)
    assert main(["simulate", "--config", str(short_config), "--out", str(out)]) == 2
    assert snapshot(out) == before
    assert main(["simulate", "--config", str(short_config), "--out", str(out), "--force"]) == 0


BAD_FILES = {
    "mass <= 0": ("[vehicle]\nm1 = 0.0\n", "vehicle.m1"),
    "dt <= 0": ("[horizon]\ndt = -0.001\n", "horizon.dt"),
    "T/dt not whole": ("[horizon]\nT = 1.0\ndt = 0.0003\n", "horizon.dt"),
    "non-finite": ("[vehicle]\nk2 = inf\n", "vehicle.k2"),
    "unknown key": ("[vehicle]\nm3 = 1.0\n", "vehicle.m3"),
    "wrong type": ("[horizon]\nT = \"five\"\n", "horizon.T"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
@pytest.mark.parametrize("command", ["simulate", "optimize", "modal"])
def test_bad_config_exits_2_naming_the_key(case, command, tmp_path, capsys):
    text, key = BAD_FILES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "keep.txt").write_text("mine")
    args = [command, "--config", str(path)]
    for target in (out, existing):
        extra = [] if command == "modal" else ["--out", str(target), "--force"]
        before = snapshot(target)
        assert main(args + extra) == 2
        assert key in capsys.readouterr().err
        assert snapshot(target) == before


def test_optimize_writes_a_loadable_result(tmp_path, short_config, capsys):
    out = tmp_path / "opt"
    assert main(["optimize", "--config", str(short_config), "--out", str(out), "--method", "cg"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["iter", "cost", "J", "|dJ/du|_L2", "|du|_L2"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] and summary["cost_optimal"] < summary["cost_uncontrolled"]
    history = read_csv(out / "cost_history.csv")
    assert len(history["cost"]) == summary["iterations"] + 1
    assert len(read_csv(out / "control.csv")["u"]) == 500


@pytest.mark.parametrize("args,key", [
    (["--max-iter", "0"], "--max-iter"),
    (["--tol", "nan"], "--tol"),
    (["--warm-start", "missing.csv"], "--warm-start"),
])
@pytest.mark.parametrize("command", ["optimize", "reproduce"])
def test_bad_solver_arguments_write_nothing(command, args, key, tmp_path, capsys):
    assert main([command, *args, "--out", str(tmp_path / "a")]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "a").exists()


def test_out_below_a_file_is_refused(tmp_path, short_config, capsys):
    (tmp_path / "afile").write_text("x")
    assert main(["simulate", "--config", str(short_config), "--out", str(tmp_path / "afile" / "sub")]) == 2
    assert "--out" in capsys.readouterr().err


def test_results_are_ordinary_files(tmp_path, short_config):
    old = os.umask(0o022)
    try:
        assert main(["simulate", "--config", str(short_config), "--out", str(tmp_path / "s")]) == 0
    finally:
        os.umask(old)
    assert {oct(p.stat().st_mode & 0o777) for p in (tmp_path / "s").iterdir()} == {"0o644"}


def test_warm_start_from_a_written_control(tmp_path, short_config, capsys):
    first = tmp_path / "first"
    assert main(["optimize", "--config", str(short_config), "--out", str(first), "--quiet"]) == 0
    again = tmp_path / "again"
    assert main(["optimize", "--config", str(short_config), "--out", str(again), "--quiet",
                 "--warm-start", str(first / "control.csv")]) == 0
    a = json.loads((first / "summary.json").read_text())
    b = json.loads((again / "summary.json").read_text())
    assert b["iterations"] <= 2 and b["cost_optimal"] <= a["cost_optimal"] * (1 + 1e-12)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text("[horizon]\nT = 0.2\n")
    assert main(["optimize", "--config", str(wrong), "--out", str(tmp_path / "w"),
                 "--warm-start", str(first / "control.csv")]) == 2
    assert "rows" in capsys.readouterr().err


def test_ctrl_c_keeps_the_best_control(tmp_path):
    """SIGINT during a long steepest-descent run: a complete result, marked not converged."""
    out = tmp_path / "interrupted"
    cmd = [sys.executable, "-m", "ridecontrol.cli", "optimize", "--method", "steepest", "--max-iter", "100000",
           "--tol", "0", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    deadline = time.monotonic() + 120
    while len(lines) < 6 and time.monotonic() < deadline:  # header + 5 iterations
        lines.append(proc.stdout.readline())
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] is False and summary["status"] == 3
    assert "not converged" in summary["message"]
    control = read_csv(out / "control.csv")
    assert len(control["u"]) == 5000 and np.all(np.isfinite(control["u"]))
    history = read_csv(out / "cost_history.csv")
    assert history["cost"][-1] == pytest.approx(summary["cost_optimal"])
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]


def test_reproduce_writes_everything(tmp_path, short_config, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--config", str(short_config), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "frequency [Hz]" in printed and "reduction x2 [%]" in printed
    expected = {"summary.json", "control.csv", "trajectory_uncontrolled.csv", "trajectory_controlled.csv",
                "cost_history.csv", "cost_history.png", "control.png", "displacements.png", "hysteresis.png"}
    assert expected <= {p.name for p in out.iterdir()}
    s = json.loads((out / "summary.json").read_text())
    keys = {"method", "converged", "iterations", "cost_uncontrolled", "cost_optimal", "t_ss", "X1_uncontrolled",
            "X1_controlled", "X2_uncontrolled", "X2_controlled", "reduction_x1_percent", "reduction_x2_percent",
            "u_max_abs", "modes", "solve_time_s"}
    assert keys <= set(s)
    assert s["method"] == "gn" and s["converged"]
    assert s["reduction_x2_percent"] == pytest.approx(100 * (1 - s["X2_controlled"] / s["X2_uncontrolled"]))
    assert s["cost_optimal"] < s["cost_uncontrolled"]
    for name in ("trajectory_uncontrolled.csv", "trajectory_controlled.csv"):
        assert (out / name).read_text().splitlines()[0] == "t,x1,x2,v1,v2,s,u,h"
    assert (out / "control.csv").read_text().splitlines()[0] == "t,u"
    assert (out / "cost_history.png").read_bytes()[:4] == b"\x89PNG"
