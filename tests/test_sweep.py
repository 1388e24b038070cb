"""Sweeps: the sweep file, the work registry, and runs on local and separate-process Dask clusters."""

from __future__ import annotations

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from ridecontrol.cli import main
from ridecontrol.params import ConfigError
from ridecontrol.sweeps import (WORKS, CaseFailed, Work, case_id, load_sweep, parse_sweep, register_work,
                               run_case)

# the tests send signals: their dispositions are the defaults, also under nohup (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("signal_dispositions")

pytest.importorskip("dask.distributed")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep.toml"
TIMING = ("solve_time_s", "wall_time_s")

SIMULATE = """
[config.horizon]
T = 0.3
[work]
kind = "simulate"
[axes]
"vehicle.m2" = [250.0, 300.0, 350.0]
"road.amplitudes.0" = [0.06, 0.12]
"""


def write(tmp_path, text, name="sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def table(out) -> list[dict]:
    """``results.csv`` without the timing columns (they differ between runs)."""
    with open(Path(out) / "results.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]


def summary(out) -> dict:
    return json.loads((Path(out) / "summary.json").read_text())


# --- the sweep file ----------------------------------------------------------------------


def test_grid_cases_have_stable_ids_and_resolved_values():
    sweep = parse_sweep({"axes": {"vehicle.m2": [250, 300.0], "road.amplitudes.1": [0.01, 0.02, 0.03]}})
    cases = sweep.cases
    assert len(cases) == 6
    assert [c.index for c in cases] == list(range(6))
    # an int for a float key is the same case as the float
    assert cases[0].overrides == {"vehicle.m2": 250.0, "road.amplitudes.1": 0.01}
    assert cases[0].id == case_id({"road.amplitudes.1": 0.01, "vehicle.m2": 250.0})
    assert len({c.id for c in cases}) == 6
    again = parse_sweep({"axes": {"road.amplitudes.1": [0.03], "vehicle.m2": [300.0]}}).cases[0]
    assert again.id == cases[-1].id  # the id depends on the values, not on the sweep around them
    data = sweep.case_config(cases[-1])
    assert data["vehicle"] == {"m2": 300.0}
    assert data["road"]["amplitudes"] == [0.12, 0.03]


def test_ranges_random_samples_and_zip():
    sweep = parse_sweep({
        "combine": "zip",
        "axes": {
            "vehicle": {"k2": {"start": 8000.0, "stop": 16000.0, "num": 3}},  # unquoted dotted key
            "weights.Qu": {"start": 1e-5, "stop": 1e-3, "num": 3, "log": True},
            "bouc_wen.alpha": {"random": "uniform", "low": 0.2, "high": 0.8, "num": 3, "seed": 7},
        }})
    assert sweep.axes["vehicle.k2"] == [8000.0, 12000.0, 16000.0]
    assert sweep.axes["weights.Qu"] == pytest.approx([1e-5, 1e-4, 1e-3])
    alphas = sweep.axes["bouc_wen.alpha"]
    assert all(0.2 <= a < 0.8 for a in alphas) and len(set(alphas)) == 3
    same = parse_sweep({"axes": {"bouc_wen.alpha": {"random": "uniform", "low": 0.2, "high": 0.8,
                                                    "num": 3, "seed": 7}}})
    assert same.axes["bouc_wen.alpha"] == alphas
    assert len(sweep.cases) == 3
    assert sweep.cases[1].overrides == {"vehicle.k2": 12000.0, "weights.Qu": pytest.approx(1e-4),
                                        "bouc_wen.alpha": alphas[1]}


def test_the_documented_sweep_file_is_valid(tmp_path):
    import textwrap

    import ridecontrol.sweeps.grammar

    doc = ridecontrol.sweeps.grammar.__doc__
    example = textwrap.dedent(doc[doc.index("::") + 2:doc.index("\nand, at the top")])
    write(tmp_path, "", "car.toml")
    sweep = load_sweep(write(tmp_path, example))
    assert list(sweep.axes) == ["vehicle.m2", "vehicle.k2", "road.amplitudes.0"]
    assert len(sweep.cases) == 3 * 5 * 4


def test_base_file_and_inline_config(tmp_path):
    write(tmp_path, "[vehicle]\nm1 = 45.0\n[horizon]\nT = 2.0\n", "car.toml")
    sweep = load_sweep(write(tmp_path, 'base = "car.toml"\n[config.horizon]\nT = 0.5\n'
                                       '[axes]\n"vehicle.m2" = [300.0]\n'))
    assert sweep.config.model_params["vehicle"].m1 == 45.0
    assert sweep.config.horizon.T == 0.5


@pytest.mark.parametrize("data, key", [
    ({"axes": {"vehicle.m2": [1.0]}, "extra": 1}, "extra"),
    ({}, "axes"),
    ({"axes": {"vehicle.mass": [1.0]}}, 'axes."vehicle.mass"'),
    ({"axes": {"chassis.m2": [1.0]}}, 'axes."chassis.m2"'),
    ({"axes": {"vehicle.m2": []}}, 'axes."vehicle.m2".values'),
    ({"axes": {"vehicle.m2": [300.0, 300]}}, 'axes."vehicle.m2".values[1]'),
    ({"axes": {"vehicle.m2": {"start": 1.0, "stop": 2.0, "num": 0}}}, 'axes."vehicle.m2".num'),
    ({"axes": {"vehicle.m2": {"start": 1.0, "stop": 2.0, "num": 2, "step": 1}}}, 'axes."vehicle.m2".step'),
    ({"axes": {"vehicle.m2": {"random": "uniform", "low": 1.0, "high": 2.0, "num": 2}}}, 'axes."vehicle.m2".seed'),
    ({"axes": {"vehicle.m2": {"random": "normal", "low": 1.0, "high": 2.0, "num": 2, "seed": 1}}},
     'axes."vehicle.m2".random'),
    ({"axes": {"road.amplitudes": [0.1, 0.2]}}, 'axes."road.amplitudes".values[0]'),
    ({"axes": {"road.amplitudes.5": [0.1]}}, 'axes."road.amplitudes.5"'),
    ({"axes": {"road.amplitudes": {"start": 0.1, "stop": 0.2, "num": 2}}}, 'axes."road.amplitudes"'),
    ({"axes": {"vehicle.m2": [1.0]}, "work": {"kind": "fly"}}, "work.kind"),
    ({"axes": {"vehicle.m2": [1.0]}, "work": {"kind": "optimize", "method": "newton"}}, "work.method"),
    ({"axes": {"vehicle.m2": [1.0]}, "work": {"kind": "optimize", "max_iter": 0}}, "work.max_iter"),
    ({"axes": {"vehicle.m2": [1.0]}, "work": {"kind": "simulate", "method": "cg"}}, "work.method"),
    ({"axes": {"vehicle.m2": [1.0]}, "plot": {"metric": "speed"}}, "plot.metric"),
    ({"axes": {"vehicle.m2": [1.0], "vehicle.m1": [1.0, 2.0]}, "combine": "zip"}, "combine"),
    ({"axes": {"vehicle.m2": [1.0]}, "config": {"vehicle": {"m1": -40.0}}}, "vehicle.m1"),
    ({"axes": {"vehicle.m2": [1.0]}, "base": "missing.toml"}, "base"),
])
def test_invalid_sweep_file_names_the_key(data, key):
    with pytest.raises(ConfigError) as error:
        parse_sweep(data)
    assert error.value.key == key


def test_invalid_combination_is_a_failed_case_not_an_error():
    sweep = parse_sweep({"config": {"horizon": {"T": 0.2}}, "axes": {"vehicle.m2": [300.0, -1.0]}})
    records = [run_case(c, sweep.case_config(c), sweep.work.run, sweep.options) for c in sweep.cases]
    assert records[0]["status"] == "ok" and records[0]["metrics"]["X2"] > 0
    assert records[1]["status"] == "failed"
    assert "vehicle.m2" in records[1]["error"] and records[1]["metrics"] == {}


def test_compare_work_runs_every_controller_per_case():
    """The skyhook gain swept: skyhook's columns change with it, the other controllers' do not."""
    sweep = parse_sweep({"config": {"horizon": {"T": 0.2}}, "work": {"kind": "compare"},
                         "axes": {"controllers.skyhook.gain": [1000.0, 4000.0]}})
    low, high = (run_case(c, sweep.case_config(c), sweep.work.run, sweep.options)["metrics"] for c in sweep.cases)
    assert set(low) == set(WORKS["compare"].metrics)
    assert low["skyhook.rms_force"] < high["skyhook.rms_force"]
    assert low["passive.J"] == high["passive.J"] and low["passive.rms_force"] == 0.0
    assert low["optimal.J"] == high["optimal.J"] < low["passive.J"]


def peak_road(config, options):
    if options.scale < 0:
        raise CaseFailed("negative scale", {"peak_h": None})
    return {"peak_h": options.scale * float(abs(config.road.h(config.horizon.t)).max())}


def test_a_new_work_type_plugs_into_the_registry():
    from pydantic.dataclasses import dataclass

    from ridecontrol.params import STRICT

    @dataclass(frozen=True, config=STRICT)
    class PeakOptions:
        scale: float = 1.0

    register_work(Work(name="peak_road", options=PeakOptions, run=peak_road, metrics=("peak_h",),
                       main_metric="peak_h", units={"peak_h": "m"}))
    try:
        sweep = parse_sweep({"work": {"kind": "peak_road", "scale": 2.0},
                             "config": {"horizon": {"T": 1.0}},
                             "axes": {"road.amplitudes": [[0.1, 0.0], [0.2, 0.0]]}})
        records = [run_case(c, sweep.case_config(c), sweep.work.run, sweep.options) for c in sweep.cases]
        assert [r["metrics"]["peak_h"] for r in records] == pytest.approx([0.2, 0.4], rel=1e-6)
        with pytest.raises(ConfigError) as error:
            parse_sweep({"work": {"kind": "peak_road", "scale": "big"}, "axes": {"vehicle.m2": [1.0]}})
        assert error.value.key == "work.scale"
    finally:
        del WORKS["peak_road"]


def test_the_example_is_a_valid_sweep_of_40_optimisations():
    sweep = load_sweep(EXAMPLE)
    assert sweep.work.name == "optimize" and len(sweep.cases) == 40


# --- the command on a local cluster ----------------------------------------------------


def test_existing_output_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--out", str(out), "--resume", "--force"]) == 2
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1",
                 "--out", str(tmp_path / "new")]) == 2


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """The SIMULATE sweep on a LocalCluster of 2 worker processes."""
    tmp = tmp_path_factory.mktemp("local")
    out = tmp / "out"
    assert main(["sweep", str(write(tmp, SIMULATE)), "--out", str(out), "--workers", "2"]) == 0
    return out


def test_local_cluster_writes_every_case_the_table_and_the_figure(local_run):
    sweep = json.loads((local_run / "sweep.json").read_text())
    ids = [c["id"] for c in sweep["cases"]]
    assert sorted(p.stem for p in (local_run / "cases").glob("*.json")) == sorted(ids)
    rows = table(local_run)
    assert [r["case_id"] for r in rows] == ids  # case order, whatever order they finished in
    assert [float(r["vehicle.m2"]) for r in rows] == [250.0, 250.0, 300.0, 300.0, 350.0, 350.0]
    assert all(r["status"] == "ok" and float(r["X2"]) > 0 and float(r["cost"]) > 0 for r in rows)
    # a bigger road amplitude shakes the body more
    assert all(float(rows[i + 1]["X1"]) > float(rows[i]["X1"]) for i in (0, 2, 4))
    record = json.loads((local_run / "cases" / f"{ids[3]}.json").read_text())
    assert float(rows[3]["X2"]) == record["metrics"]["X2"]
    assert summary(local_run)["workers"] == 2 and summary(local_run)["ok"] == 6
    assert (local_run / "summary.png").stat().st_size > 10_000


def test_parquet_table_matches_the_csv(local_run):
    pq = pytest.importorskip("pyarrow.parquet")
    data = pq.read_table(local_run / "results.parquet").to_pylist()
    rows = table(local_run)
    assert [d["case_id"] for d in data] == [r["case_id"] for r in rows]
    assert [d["road.amplitudes.0"] for d in data] == [float(r["road.amplitudes.0"]) for r in rows]
    assert [d["X2"] for d in data] == [float(r["X2"]) for r in rows]
    assert all(d["error"] is None for d in data)


# --- a cluster of separate processes -----------------------------------------------------


@contextmanager
def dask_cluster(folder: Path, n_workers: int, nanny: bool = True):
    """``dask scheduler`` and ``n_workers`` ``dask worker`` processes on 127.0.0.1."""
    from dask.distributed import Client

    info = folder / "scheduler.json"
    log = open(folder / "cluster.log", "w")
    procs = []
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(info)],
            stdout=log, stderr=log))
        deadline = time.monotonic() + 60
        address = None
        while address is None:
            assert time.monotonic() < deadline, "the scheduler did not start"
            assert procs[0].poll() is None, "the scheduler exited"
            try:
                address = json.loads(info.read_text())["address"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.1)
        assert address.startswith("tcp://127.0.0.1:")
        workers = [subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", address, "--nworkers", "1", "--nthreads", "1",
             "--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
             "--nanny" if nanny else "--no-nanny"],
            stdout=log, stderr=log) for _ in range(n_workers)]
        procs += workers
        with Client(address, timeout=30) as client:
            client.wait_for_workers(n_workers, timeout=60)
        yield address, workers
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.close()


def test_a_finished_sweep_draws_its_figure_in_the_format_asked(local_run, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(local_run, out)
    # every case is done: no cluster starts, the table and the figure are written again
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--out", str(out), "--resume", "--format", "svg"]) == 0
    assert (out / "summary.svg").read_bytes()[:5] == b"<?xml" and not (out / "summary.png").exists()
    assert table(out) == table(local_run)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """The address of a separate-process cluster: one scheduler, one worker (1 thread)."""
    with dask_cluster(tmp_path_factory.mktemp("cluster"), 1) as (address, _):
        yield address


def test_existing_cluster_gives_the_same_table_as_a_local_one(scheduler, local_run, tmp_path):
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--out", str(out), "--scheduler", scheduler]) == 0
    assert summary(out)["workers"] == 1
    assert table(out) == table(local_run)  # 1 worker there, 2 here: the same numbers


def test_resumed_run_gives_the_same_table_as_a_fresh_one(scheduler, local_run, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(local_run, out)
    cases = sorted((out / "cases").glob("*.json"))
    for path in cases[:2]:
        path.unlink()
    (out / "results.csv").unlink()
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--out", str(out), "--scheduler", scheduler,
                 "--resume"]) == 0
    assert summary(out)["computed"] == 2 and summary(out)["resumed"] == 4
    assert table(out) == table(local_run)
    # another base configuration cannot resume these results
    other = SIMULATE.replace("T = 0.3", "T = 0.4")
    assert main(["sweep", str(write(tmp_path, other)), "--out", str(out), "--scheduler", scheduler,
                 "--resume"]) == 2


def test_an_invalid_case_fails_alone(scheduler, tmp_path, capsys):
    text = SIMULATE.replace('"vehicle.m2" = [250.0, 300.0, 350.0]', '"vehicle.m2" = [250.0, -300.0, 350.0]')
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path, text)), "--out", str(out), "--scheduler", scheduler]) == 1
    rows = table(out)
    assert [r["status"] for r in rows] == ["ok", "ok", "failed", "failed", "ok", "ok"]
    assert all("vehicle.m2" in r["error"] and "greater than 0" in r["error"] for r in rows[2:4])
    assert rows[2]["X2"] == ""
    failed = summary(out)["failed"]
    assert [f["index"] for f in failed] == [2, 3]
    assert "2 failed" in capsys.readouterr().out


def test_optimize_sweep_reports_metrics_and_non_convergence(scheduler, tmp_path):
    text = """
[config.horizon]
T = 0.3
[work]
kind = "optimize"
max_iter = {max_iter}
[axes]
"vehicle.r2" = [600.0, 1200.0]
"""
    out = tmp_path / "ok"
    assert main(["sweep", str(write(tmp_path, text.format(max_iter=500))), "--out", str(out),
                 "--scheduler", scheduler]) == 0
    rows = table(out)
    for row in rows:
        assert row["converged"] == "True" and int(row["iterations"]) > 3
        assert float(row["cost_optimal"]) < float(row["cost_uncontrolled"])
        assert 0 < float(row["reduction_x2_percent"]) < 100
    out = tmp_path / "short"
    assert main(["sweep", str(write(tmp_path, text.format(max_iter=2))), "--out", str(out),
                 "--scheduler", scheduler]) == 1
    for row in table(out):
        assert row["status"] == "failed" and "iteration" in row["error"]
        assert row["converged"] == "False" and row["iterations"] == "2"


@pytest.mark.parametrize("example, n", [(EXAMPLE, 40), (EXAMPLE.with_name("sweep_montecarlo.toml"), 60)])
def test_the_examples_run_as_written(scheduler, tmp_path, example, n):
    out = tmp_path / "out"
    assert main(["sweep", str(example), "--out", str(out), "--scheduler", scheduler, "--quiet"]) == 0
    rows = table(out)
    assert len(rows) == n and all(r["status"] == "ok" for r in rows)


def test_a_worker_killed_mid_sweep_loses_no_case(tmp_path):
    # cases long enough (~0.3 s) that the kill lands in the middle of one
    text = """
[config.horizon]
T = 1.5
[work]
kind = "optimize"
[axes]
"vehicle.m2" = { start = 250.0, stop = 350.0, num = 4 }
"vehicle.r2" = [600.0, 900.0, 1200.0]
"""
    out = tmp_path / "out"
    with dask_cluster(tmp_path, 2, nanny=False) as (address, workers):
        sweep = subprocess.Popen([sys.executable, "-m", "ridecontrol.cli", "sweep", str(write(tmp_path, text)),
                                  "--out", str(out), "--scheduler", address],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 120
            while not list((out / "cases").glob("*.json")):
                assert sweep.poll() is None, sweep.communicate()
                assert time.monotonic() < deadline
                time.sleep(0.02)
            workers[0].send_signal(signal.SIGKILL)
            stdout, stderr = sweep.communicate(timeout=180)
        finally:
            if sweep.poll() is None:
                sweep.kill()
        assert workers[0].wait(timeout=10) == -signal.SIGKILL
    assert sweep.returncode == 0, stderr
    assert "12 cases: 12 ok, 0 failed" in stdout
    records = [json.loads(p.read_text()) for p in (out / "cases").glob("*.json")]
    assert len(records) == 12 and all(r["status"] == "ok" for r in records)
    assert not list((out / "cases").glob(".*"))  # no temporary file left behind
    rows = table(out)
    assert [int(r["index"]) for r in rows] == list(range(12))


def test_an_interrupted_sweep_keeps_what_finished_and_resumes(scheduler, tmp_path):
    text = """
[config.horizon]
T = 1.5
[work]
kind = "optimize"
[axes]
"vehicle.m2" = { start = 250.0, stop = 350.0, num = 80 }
"""
    path, out = write(tmp_path, text), tmp_path / "out"
    sweep = subprocess.Popen([sys.executable, "-m", "ridecontrol.cli", "sweep", str(path), "--out", str(out),
                              "--scheduler", scheduler], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "cases").glob("*.json")):
            assert sweep.poll() is None, sweep.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        sweep.send_signal(signal.SIGINT)
        _, stderr = sweep.communicate(timeout=60)
    finally:
        if sweep.poll() is None:
            sweep.kill()
    assert sweep.returncode == 130, stderr
    assert "--resume" in stderr
    saved = {p.stem: json.loads(p.read_text()) for p in (out / "cases").glob("*.json")}
    assert 1 <= len(saved) < 80  # enough cases that the interrupt comes before the last
    assert {r["case_id"] for r in table(out)} == set(saved)  # the table of what finished
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", scheduler, "--resume", "--quiet"]) == 0
    assert summary(out)["resumed"] == len(saved) and summary(out)["computed"] == 80 - len(saved)
    assert len(table(out)) == 80


def test_an_interrupted_sweep_of_a_million_cases_stops_promptly(tmp_path):
    """SIGTERM just after the first case of 1e6 finished: exit 130 within seconds (nothing after the
    interrupt is done per case of the sweep), the finished case kept, the summary marked unfinished."""
    text = """
[config.horizon]
T = 0.01
dt = 0.001
[work]
kind = "simulate"
[axes]
"vehicle.m2" = { start = 200.0, stop = 400.0, num = 1000 }
"vehicle.k2" = { start = 8e3, stop = 16e3, num = 1000 }
"""
    path, out = write(tmp_path, text), tmp_path / "out"
    sweep = subprocess.Popen([sys.executable, "-m", "ridecontrol.cli", "sweep", str(path), "--out", str(out),
                              "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in sweep.stderr:  # the start of a sweep this size takes minutes on a loaded machine
            if line.startswith("[") or line.startswith("ridecontrol sweep: error"):
                break
        assert line.startswith("["), line
        sweep.send_signal(signal.SIGTERM)
        sent = time.monotonic()
        _, stderr = sweep.communicate(timeout=120)
        stopped = time.monotonic() - sent
    finally:
        if sweep.poll() is None:
            sweep.kill()
    assert sweep.returncode == 130, stderr
    assert stopped < 15, f"{stopped:.1f} s to stop"
    assert "Traceback" not in stderr and "--resume" in stderr
    saved = {p.stem for p in (out / "cases").glob("*.json")}
    assert saved and {r["case_id"] for r in table(out)} == saved
    marks = summary(out)
    assert marks["cases"] == 1_000_000 and marks["finished"] == len(saved)
    assert marks["not_finished"] == 1_000_000 - len(saved)


def test_an_interrupt_that_python_ignored_still_stops_the_sweep():
    """A KeyboardInterrupt raised inside a gc callback (Dask's) is printed and dropped by Python; the
    interrupt's flag stays up, and the loop over the cases stops on it."""
    from dask.distributed import Client

    from ridecontrol import interrupts
    from ridecontrol.sweeps.runner import _completed

    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client, \
            interrupts.handling():
        futures = [client.submit(time.sleep, 2.0, pure=False)]
        interrupts._State.flag.set()  # what the handler leaves behind when its exception is dropped
        started = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            next(_completed(client, futures))
        assert time.monotonic() - started < 1.0  # at once, not when the case finishes
        client.cancel(futures)


def kernel_loads():
    """Per compiled kernel of this process: (loads from numba's disk cache, compilations, signatures)."""
    from ridecontrol.kernels import rk4

    return {name: (sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values()), len(f.signatures))
            for name in ("forward", "adjoint", "quadratic_cost") for f in [getattr(rk4, name)]}


def test_workers_load_the_kernels_from_disk_once_not_per_case(tmp_path):
    from ridecontrol.sweeps import dask_client, run_sweep
    from ridecontrol.sweeps.cluster import _warm_up

    _warm_up()  # make sure the on-disk cache exists, as after any earlier run
    sweep = parse_sweep({"config": {"horizon": {"T": 0.3}}, "work": {"kind": "optimize"},
                         "axes": {"vehicle.m2": [250.0, 300.0, 350.0, 400.0]}})
    with dask_client(1) as client:
        run = run_sweep(sweep, tmp_path / "out", client)
        loads = client.run(kernel_loads)
    assert run.computed == 4 and not run.failed
    (per_worker,) = loads.values()
    assert per_worker == {"forward": (1, 0, 1), "adjoint": (1, 0, 1), "quadratic_cost": (1, 0, 1)}


def test_from_takes_every_case_s_metrics_over_the_window(local_run, tmp_path):
    """``--from`` sets [analysis] metrics_from of the base: the metrics change, the summary says the window,
    and a value beyond the horizon is an error that names --from."""
    out = tmp_path / "late"
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--out", str(out), "--workers", "1", "--from", "0.2"]) == 0
    assert summary(out)["metrics_window"] == {"t_from": 0.2, "t_to": 0.3, "unit": "s"}
    assert summary(local_run)["metrics_window"]["t_from"] == 0.0
    whole, late = table(local_run), table(out)
    assert all(float(a["rms_body_acceleration"]) != float(b["rms_body_acceleration"]) for a, b in zip(whole, late))
    assert all(a["X2"] == b["X2"] for a, b in zip(whole, late))  # amplitudes keep their t_ss window
    assert main(["sweep", str(write(tmp_path, SIMULATE)), "--out", str(tmp_path / "bad"), "--from", "9"]) == 2
    assert not (tmp_path / "bad").exists()
