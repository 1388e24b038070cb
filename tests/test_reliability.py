"""Bad input, interrupts and faults: each class of defect with several instances.

Sweeps bound to what determines them; output folders that hold one run; no file contents in
messages; guarded input files; non-finite costs; sizes; values; interrupts; provenance and
units; smaller usability rules.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from ridecontrol.cli import main
from ridecontrol.config import Config, load_config
from ridecontrol.io import OutputLock, read_csv
from ridecontrol.params import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SHORT = "[horizon]\nT = 0.3\ndt = 0.001\n"
LONG_STEEPEST = ["optimize", "--method", "steepest", "--max-iter", "100000", "--tol", "0"]


def write(folder: Path, text: str, name: str) -> Path:
    path = Path(folder) / name
    path.write_text(text)
    return path


def hidden(folder: Path) -> list[str]:
    """Hidden entries (temporary folders, lock files) in ``folder``."""
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


def cli(*args, timeout=120, env=None):
    """``ridecontrol ARGS`` in a fresh process: (status, stdout, stderr)."""
    proc = subprocess.run([sys.executable, "-m", "ridecontrol.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env)
    return proc.returncode, proc.stdout, proc.stderr


def start(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "ridecontrol.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def wait_for_lines(proc, n: int, timeout: float = 120) -> list[str]:
    """The first ``n`` lines of ``proc``'s stdout (bounded wait)."""
    lines, deadline = [], time.monotonic() + timeout
    while len(lines) < n:
        assert time.monotonic() < deadline, "no progress"
        line = proc.stdout.readline()
        assert line, proc.communicate()
        lines.append(line)
    return lines


def one_line_exit_130(proc, stderr: str) -> None:
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1].endswith("interrupted")


# =========================================================================================
# 1. Sweeps: records bound to what determines them, validated on resume, bounded waits
# =========================================================================================

dask = pytest.importorskip("dask.distributed")

SWEEP = """
[config.horizon]
T = {T}
[work]
kind = "simulate"
[axes]
"vehicle.m2" = [250.0, 300.0, 350.0]
"""


@pytest.fixture(scope="module")
def cluster():
    """The address of a local Dask cluster with one worker, shared by the sweep tests."""
    from ridecontrol.executor import dask_client

    with dask_client(1) as client:
        yield client.scheduler.address


def rows(out) -> list[dict]:
    with open(Path(out) / "results.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in csv.DictReader(f)]


def sweep_summary(out) -> dict:
    return json.loads((Path(out) / "summary.json").read_text())


def run_sweep_cli(path, out, cluster, *extra):
    return main(["sweep", str(path), "--out", str(out), "--scheduler", cluster, "--quiet", *extra])


def test_records_of_another_sweep_are_never_resumed(cluster, tmp_path, capsys):
    a, b = write(tmp_path, SWEEP.format(T=0.2), "a.toml"), write(tmp_path, SWEEP.format(T=0.3), "b.toml")
    fresh_b = tmp_path / "fresh_b"
    assert run_sweep_cli(b, fresh_b, cluster) == 0
    out = tmp_path / "out"
    assert run_sweep_cli(a, out, cluster) == 0
    records = {p.name: json.loads(p.read_text()) for p in (out / "cases").glob("*.json")}
    stored = json.loads((out / "sweep.json").read_text())
    assert len(records) == 3 and all(r["fingerprint"] == stored["fingerprint"] for r in records.values())
    # instance 1: --resume with another base configuration is refused
    assert run_sweep_cli(b, out, cluster, "--resume") == 2
    assert "another base configuration" in capsys.readouterr().err
    # instance 2: the old bug's folder, b's sweep.json beside a's records (same case ids): a's are rerun
    shutil.copy(fresh_b / "sweep.json", out / "sweep.json")
    assert run_sweep_cli(b, out, cluster, "--resume") == 0
    err = capsys.readouterr().err
    assert err.count("belongs to another sweep") == 3
    assert sweep_summary(out)["computed"] == 3 and rows(out) == rows(fresh_b)
    # instance 3: a record without a fingerprint (an older results format) is rerun too
    path = next((out / "cases").glob("*.json"))
    record = json.loads(path.read_text())
    del record["fingerprint"]
    path.write_text(json.dumps(record))
    assert run_sweep_cli(b, out, cluster, "--resume") == 0
    assert "no fingerprint" in capsys.readouterr().err and sweep_summary(out)["computed"] == 1
    # instance 4: --force starts from an empty folder: no record of a's sweep is left
    assert run_sweep_cli(a, out, cluster, "--force") == 0
    fingerprint = json.loads((out / "sweep.json").read_text())["fingerprint"]
    assert fingerprint == stored["fingerprint"]
    assert all(json.loads(p.read_text())["fingerprint"] == fingerprint for p in (out / "cases").glob("*.json"))


def test_resume_validates_what_it_reads(cluster, tmp_path, capsys):
    path = write(tmp_path, SWEEP.format(T=0.2), "s.toml")
    good = tmp_path / "good"
    assert run_sweep_cli(path, good, cluster) == 0
    capsys.readouterr()
    bad_records = {
        "not JSON": "{\"index\": 0, ",
        "a JSON list": "[1, 2, 3]",
        "nested thousands deep": "[" * 5000 + "]" * 5000,
        "not UTF-8": b"\xff\xfe\x00{}",
        "metrics of the wrong type": None,  # filled below
    }
    out = tmp_path / "out"
    shutil.copytree(good, out)
    files = sorted((out / "cases").glob("*.json"))
    for i, (what, text) in enumerate(list(bad_records.items())[:3]):
        files[i].write_text(text)
    assert run_sweep_cli(path, out, cluster, "--resume") == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("running case") == 3
    assert rows(out) == rows(good)
    # a record with metrics that are not numbers, one that is not UTF-8
    record = json.loads(files[0].read_text())
    record["metrics"]["X2"] = "0.1; rm -rf /"
    files[0].write_text(json.dumps(record))
    files[1].write_bytes(bad_records["not UTF-8"])
    assert run_sweep_cli(path, out, cluster, "--resume") == 0
    err = capsys.readouterr().err
    assert "invalid metrics" in err and "not UTF-8" in err and rows(out) == rows(good)
    # a malformed sweep.json is named, never a traceback
    for text in ("{\"fingerprint\": ", "[]", "[" * 5000 + "]" * 5000):
        (out / "sweep.json").write_text(text)
        assert run_sweep_cli(path, out, cluster, "--resume") == 2
        err = capsys.readouterr().err
        assert "sweep.json" in err and "Traceback" not in err


def test_mixed_type_axis_values_are_tabled(cluster, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    text = SWEEP.format(T=0.2).replace("[250.0, 300.0, 350.0]", '[300.0, "heavy", true, [1.0, 2.0]]')
    path, out = write(tmp_path, text, "s.toml"), tmp_path / "out"
    assert run_sweep_cli(path, out, cluster) == 1  # the three values that are not masses fail alone
    table = rows(out)
    assert [r["status"] for r in table] == ["ok", "failed", "failed", "failed"]
    data = pq.read_table(out / "results.parquet").to_pylist()
    assert [d["vehicle.m2"] for d in data] == ["300.0", "heavy", "True", "[1.0, 2.0]"]  # stored as text
    assert data[0]["X2"] == float(table[0]["X2"])
    assert run_sweep_cli(path, out, cluster, "--resume") == 1  # and every resume after it works
    assert sweep_summary(out)["resumed"] == 4


def test_nothing_is_written_through_a_symlink_it_did_not_create(cluster, tmp_path, capsys):
    path = write(tmp_path, SWEEP.format(T=0.2), "s.toml")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "precious.json").write_text("mine")
    # instance 1: cases/ links out of --out
    out = tmp_path / "out"
    out.mkdir()
    (out / "cases").symlink_to(outside)
    for extra in (("--resume",), ("--force",)):
        assert run_sweep_cli(path, out, cluster, *extra) == 2
        assert "symlink" in capsys.readouterr().err
    assert sorted(p.name for p in outside.iterdir()) == ["precious.json"]
    # instance 2: a case record and results.csv that are links: resumed as nothing, replaced, target kept
    good = tmp_path / "good"
    assert run_sweep_cli(path, good, cluster) == 0
    record = sorted((good / "cases").glob("*.json"))[0]
    record.unlink()
    record.symlink_to(outside / "precious.json")
    (good / "results.csv").unlink()
    (good / "results.csv").symlink_to(outside / "precious.json")
    assert run_sweep_cli(path, good, cluster, "--resume") == 0
    assert "symlink" in capsys.readouterr().err
    assert (outside / "precious.json").read_text() == "mine"
    assert not record.is_symlink() and not (good / "results.csv").is_symlink()
    assert sweep_summary(good)["computed"] == 1


def test_sweep_usability_rules(cluster, tmp_path, capsys):
    from ridecontrol.sweep import parse_sweep

    path = write(tmp_path, SWEEP.format(T=0.2), "s.toml")
    out = tmp_path / "out"
    assert run_sweep_cli(path, out, cluster) == 0
    capsys.readouterr()
    # a non-empty --out suggests both ways on
    assert run_sweep_cli(path, out, cluster) == 2
    err = capsys.readouterr().err
    assert "--resume" in err and "--force" in err
    # --resume with nothing left to run starts no cluster (the scheduler given does not exist)
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1", "--resume"]) == 0
    assert sweep_summary(out)["resumed"] == 3 and sweep_summary(out)["computed"] == 0
    # an option of another work type says which work types take it
    axes = {"vehicle.m2": [300.0]}
    for kind, key, other in (("compare", "max_iter", "optimize"), ("simulate", "method", "optimize"),
                             ("simulate", "gtol", "optimize")):
        with pytest.raises(ConfigError) as error:
            parse_sweep({"work": {"kind": kind, key: 5}, "axes": axes})
        assert error.value.key == f"work.{key}" and f"kind = '{other}'" in str(error.value)
    # integers in [work] are integers
    for value in ("5", True, 5.0, 2.5):
        with pytest.raises(ConfigError) as error:
            parse_sweep({"work": {"kind": "optimize", "max_iter": value}, "axes": axes})
        assert error.value.key == "work.max_iter"
    text = SWEEP.format(T=0.2).replace('kind = "simulate"', 'kind = "optimize"\nmax_iter = "500"')
    assert main(["sweep", str(write(tmp_path, text, "m.toml")), "--out", str(tmp_path / "m")]) == 2
    assert "work.max_iter" in capsys.readouterr().err and not (tmp_path / "m").exists()


@contextmanager
def fake_scheduler(reply: bytes = b""):
    """A TCP server on 127.0.0.1 that accepts connections and sends ``reply`` (or nothing)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    server.settimeout(0.2)
    stop, connections = threading.Event(), []

    def serve():
        while not stop.is_set():  # bounded by the stop flag and the accept timeout
            try:
                conn, _ = server.accept()
            except (socket.timeout, OSError):
                continue
            connections.append(conn)
            if reply:
                conn.sendall(reply)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(timeout=5)
        for conn in connections:
            conn.close()
        server.close()


@pytest.mark.parametrize("reply, words", [(b"", "did not answer"),
                                          (b"SSH-2.0-OpenSSH_9.6\r\n", "not as a Dask scheduler"),
                                          (b"HTTP/1.1 400 Bad Request\r\n\r\n", "not as a Dask scheduler")])
def test_a_scheduler_that_does_not_answer_fails_in_bounded_time(tmp_path, capsys, monkeypatch, reply, words):
    import ridecontrol.executor as executor

    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", 2.0)
    path, out = write(tmp_path, SWEEP.format(T=0.2), "s.toml"), tmp_path / "out"
    with fake_scheduler(reply) as address:
        assert main(["sweep", str(path), "--out", str(out), "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not out.exists() and hidden(tmp_path) == []  # nothing written, no lock left


def test_the_default_connect_time_is_bounded_without_monkeypatching(tmp_path):
    path, out = write(tmp_path, SWEEP.format(T=0.2), "s.toml"), tmp_path / "out"
    with fake_scheduler() as address:
        started = time.monotonic()
        proc = start("sweep", path, "--out", out, "--scheduler", address)
        _, stderr = proc.communicate(timeout=60)  # the command gives up in about 10 s on its own
        assert time.monotonic() - started < 60
    assert proc.returncode == 2 and "did not answer" in stderr and not out.exists()
    for address in ("tcp://127.0.0.1:notaport", "tcp://:8786"):
        assert main(["sweep", str(path), "--out", str(out), "--scheduler", address]) == 2


def test_a_cluster_without_workers_writes_nothing(tmp_path, capsys, monkeypatch):
    import ridecontrol.executor as executor

    monkeypatch.setattr(executor, "WORKER_TIMEOUT", 1.0)
    path, out = write(tmp_path, SWEEP.format(T=0.2), "s.toml"), tmp_path / "out"
    with dask.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as empty:
        assert main(["sweep", str(path), "--out", str(out), "--scheduler", empty.scheduler_address]) == 2
    assert "no worker joined" in capsys.readouterr().err
    assert not out.exists()


def test_two_sweeps_into_one_folder(tmp_path, capsys):
    path, out = write(tmp_path, SWEEP.format(T=0.2), "s.toml"), tmp_path / "out"
    with OutputLock(out):
        assert main(["sweep", str(path), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "in use by another ridecontrol run" in capsys.readouterr().err
    assert not out.exists()


# =========================================================================================
# 2. Output folders: one run, published whole; SIGTERM as SIGINT; locks; bad --out
# =========================================================================================


@pytest.fixture
def short(tmp_path):
    return write(tmp_path, SHORT, "short.toml")


def summary_of(out) -> dict:
    return json.loads((Path(out) / "summary.json").read_text())


@pytest.mark.parametrize("command", ["simulate", "optimize", "reproduce", "compare", "robustness"])
def test_a_run_that_fails_midway_leaves_the_old_folder_whole(command, tmp_path, short, monkeypatch, capsys):
    """An interrupt (or any error) while the results are written: the earlier run stays, complete."""
    import ridecontrol.io as rio

    out = tmp_path / "out"
    assert main([command, "--config", str(short), "--out", str(out), *(["--quiet"] if command in (
        "optimize", "reproduce") else [])]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    other = write(tmp_path, SHORT.replace("T = 0.3", "T = 0.2"), "other.toml")
    calls = []

    def interrupted(*args, **kwargs):  # the third file written is never finished
        calls.append(args)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    original = rio._atomic
    monkeypatch.setattr(rio, "_atomic", interrupted)
    args = [command, "--config", str(other), "--out", str(out), "--force"]
    assert main(args + (["--quiet"] if command in ("optimize", "reproduce") else [])) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith("interrupted")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert hidden(tmp_path) == []  # no temporary folder, no lock file
    monkeypatch.setattr(rio, "_atomic", original)
    assert main(args + (["--quiet"] if command in ("optimize", "reproduce") else [])) == 0
    assert summary_of(out)["config"]["horizon"]["T"] == 0.2  # the new run replaced the old one whole


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_the_solve_keeps_a_complete_result_marked_not_converged(sig, tmp_path):
    out = tmp_path / "out"
    assert main(["optimize", "--config", str(write(tmp_path, SHORT, "s.toml")), "--out", str(out), "--quiet"]) == 0
    assert summary_of(out)["converged"] is True
    proc = start(*LONG_STEEPEST, "--out", out, "--force")
    wait_for_lines(proc, 6)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    summary = summary_of(out)
    assert summary["converged"] is False and summary["status"] == 3
    assert summary["config"]["horizon"]["T"] == 5.0  # the new run, whole: no file of the old one
    assert len(read_csv(out / "control.csv")["u"]) == 5000
    assert len(read_csv(out / "trajectory_controlled.csv")["t"]) == 5001
    assert hidden(tmp_path) == []


def test_sigterm_outside_the_solve_publishes_nothing(tmp_path):
    """SIGTERM while reproduce writes its figures (after the solve): exit 130, no folder, no temporary files."""
    out = tmp_path / "out"
    code = ("import os, signal, sys\n"
            "import ridecontrol.commands.reproduce as r\n"
            "from ridecontrol.cli import main\n"
            "real = r.figures\n"
            "def figures(*a):\n"
            "    os.kill(os.getpid(), signal.SIGTERM)\n"
            "    real(*a)\n"
            "r.figures = figures\n"
            f"sys.exit(main(['reproduce', '--config', {str(write(tmp_path, SHORT, 's.toml'))!r}, '--out', "
            f"{str(out)!r}, '--quiet']))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    one_line_exit_130(proc, proc.stderr)
    assert not out.exists() and hidden(tmp_path) == []


def test_a_second_run_into_the_same_folder_fails_at_once(tmp_path, capsys):
    out = tmp_path / "out"
    proc = start(*LONG_STEEPEST, "--out", out)
    try:
        wait_for_lines(proc, 2)
        for command in ("optimize", "simulate", "reproduce"):
            assert main([command, "--config", str(write(tmp_path, SHORT, "s.toml")), "--out", str(out)]) == 2
            assert "in use by another ridecontrol run" in capsys.readouterr().err
        with OutputLock(out):
            pass
    except ConfigError:
        pass  # the lock is held: expected
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert summary_of(out)["config"]["horizon"]["T"] == 5.0  # the first run's result only


def test_leftovers_of_a_killed_run_never_block_the_next(tmp_path, short):
    out = tmp_path / "out"
    proc = start(*LONG_STEEPEST, "--out", out)
    wait_for_lines(proc, 3)
    proc.kill()
    proc.wait(timeout=30)
    left = hidden(tmp_path)
    assert any(".partial-" in name for name in left) and any(name.endswith(".lock") for name in left)
    assert not out.exists()
    assert main(["optimize", "--config", str(short), "--out", str(out), "--quiet"]) == 0
    assert hidden(tmp_path) == [] and summary_of(out)["converged"] is True


def test_bad_out_is_refused_before_the_computation(tmp_path, short, capsys):
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "afile").write_text("x")
    cases = {
        "dangling symlink": tmp_path / "dangling",
        "too long a name": tmp_path / ("x" * 300),
        "too long a nested name": tmp_path / "new" / ("y" * 250) / "z",
        "below a file": tmp_path / "afile" / "sub",
    }
    sweep = write(tmp_path, SWEEP.format(T=0.2), "s.toml")
    for command in ("simulate", "optimize", "reproduce", "sweep"):
        for what, out in cases.items():
            args = [command, "--config", str(short)] if command != "sweep" else \
                ["sweep", str(sweep), "--scheduler", "tcp://127.0.0.1:1"]
            assert main([*args, "--out", str(out)]) == 2, what
            assert "--out" in capsys.readouterr().err
    sweep.unlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "dangling", "short.toml"]
    # --force never replaces the working folder or a folder with subfolders
    (tmp_path / "tree" / "sub").mkdir(parents=True)
    assert main(["simulate", "--config", str(short), "--out", str(tmp_path / "tree"), "--force"]) == 2
    assert (tmp_path / "tree" / "sub").is_dir()


def test_out_through_a_symlink_to_a_folder_publishes_there(tmp_path, short):
    target = tmp_path / "target"
    target.mkdir()
    (tmp_path / "link").symlink_to(target)
    assert main(["simulate", "--config", str(short), "--out", str(tmp_path / "link")]) == 0
    assert (tmp_path / "link").is_symlink() and (target / "summary.json").is_file()
