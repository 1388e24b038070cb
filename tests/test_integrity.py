"""Results bound to what made them: interrupts that stop the study, sweeps bound to every file
they read, locks on the folder itself, --force that never deletes an input, fits that are
published, files written for reuse that load from anywhere.

Each class of defect is tested on several instances (commands, keys, spellings).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

from ridecontrol import interrupts
from ridecontrol.cli import main

from .conftest import hidden, write

# the tests send signals: their dispositions are the defaults, also under nohup (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("signal_dispositions")

SHORT = "[horizon]\nT = 0.3\ndt = 0.001\n"
STEEPEST = SHORT + "[controllers]\nmethod = \"steepest\"\nmax_iter = 100000\ntol = 0.0\n"
OBJECTIVE = SHORT + ("[weights]\nQT = 0.0\nQz = 0.0\nQu = 1e-8\n"
                     "[objective]\nwk_body_acceleration = 1000.0\n"
                     "[controllers.mpc]\nhorizon = 0.05\n")


# =========================================================================================
# 1. An interrupt stops the command, wherever the optimiser that sees it is nested
# =========================================================================================


@pytest.fixture
def signal_at_record(monkeypatch):
    """``arm(sig, n)``: the process sends itself ``sig`` at the n-th iteration any optimiser records."""
    from ridecontrol.optimizers.objective import Objective

    original = Objective.record
    calls = {"n": 0, "at": None, "sig": None}

    def record(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == calls["at"]:
            os.kill(os.getpid(), calls["sig"])
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Objective, "record", record)

    def arm(sig, n):
        calls.update(n=0, at=n, sig=sig)
        return calls

    return arm


@pytest.mark.parametrize("command, extra, config, sig", [
    ("compare", ["--controllers", "passive,optimal"], STEEPEST, signal.SIGINT),
    ("compare", ["--controllers", "passive,tracking"], STEEPEST, signal.SIGTERM),
    ("robustness", ["--controllers", "passive,optimal"], STEEPEST, signal.SIGINT),
])
def test_an_interrupt_inside_a_nested_optimiser_stops_the_command(command, extra, config, sig, tmp_path, capsys,
                                                                    signal_at_record):
    """Exit 130 and nothing published: never a finished study, never a design that 'did not converge'."""
    path = write(tmp_path, config, "c.toml")
    out = tmp_path / "out"
    calls = signal_at_record(sig, 3)
    assert main([command, "--config", str(path), "--out", str(out), *extra]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1].endswith("interrupted") and "Traceback" not in err
    assert calls["n"] == 3  # no optimiser recorded anything after the interrupt: the study stopped there
    assert not out.exists() and hidden(tmp_path) == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the command's handler is gone


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupt_between_the_compiled_comfort_plans_stops_the_command(sig, tmp_path, capsys, monkeypatch):
    """mpc on [objective] terms plans in compiled chunks of samples: the interrupt ends the run at the
    chunk it arrives in; exit 130 and nothing published."""
    from ridecontrol.kernels import objective_mpc

    sized, chunks = objective_mpc.sized_objective_mpc, []

    def kernels(*sizes):
        step, original = sized(*sizes)

        def loop(*args):
            chunks.append(args[3])  # the chunk's first step
            if len(chunks) == 1:
                os.kill(os.getpid(), sig)
            return original(*args)

        return step, loop

    monkeypatch.setattr(objective_mpc, "sized_objective_mpc", kernels)
    path = write(tmp_path, OBJECTIVE, "c.toml")  # 300 steps: two chunks of samples
    out = tmp_path / "out"
    assert main(["compare", "--config", str(path), "--controllers", "passive,mpc", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1].endswith("interrupted") and "Traceback" not in err
    assert chunks == [0]
    assert not out.exists() and hidden(tmp_path) == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_interrupt_during_preview_marks_the_results_incomplete(tmp_path, capsys, signal_at_record):
    path = write(tmp_path, STEEPEST, "c.toml")
    out = tmp_path / "out"
    signal_at_record(signal.SIGINT, 3)
    assert main(["preview", "--config", str(path), "--lengths", "0.1", "--out", str(out)]) == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False
    assert summary["references"] == [] and summary["rows"] == []  # the interrupted reference is not listed


def test_the_interrupt_flag_lasts_for_the_command_and_solves_install_no_handler(monkeypatch):
    """Inside a command: an interrupted solve returns its best control (optimize publishes it, marked),
    but the next solve of the same command does not start; no solve installs a handler of its own."""
    from ridecontrol.config import Config
    from ridecontrol.optimizers import Status
    from ridecontrol.params import Horizon

    assert interrupts._INTERRUPTED == Status.INTERRUPTED
    problem = Config().replace(horizon=Horizon(T=0.2, dt=0.001)).problem()
    seen = []

    def callback(info):
        seen.append(signal.getsignal(signal.SIGINT))
        if info.iteration == 2:
            os.kill(os.getpid(), signal.SIGINT)

    with interrupts.handling():
        handler = signal.getsignal(signal.SIGINT)
        result = problem.solve("steepest", max_iter=1000, tol=0.0, callback=callback)
        assert result.status == Status.INTERRUPTED and interrupts.interrupted()
        assert set(seen) == {handler}
        with pytest.raises(interrupts.Interrupted):
            problem.solve("gn")
        with pytest.raises(interrupts.Interrupted):
            interrupts.raise_if_interrupted(result, "a study step")
    assert not interrupts.interrupted()
    # library use, outside a command: each solve handles its own interrupt, and the next one runs
    result = problem.solve("steepest", max_iter=1000, tol=0.0, callback=callback)
    assert result.status == Status.INTERRUPTED
    seen.clear()
    assert problem.solve("gn").success
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# =========================================================================================
# 3. The lock belongs to the folder, whatever the spelling of --out
# =========================================================================================


def spellings(tmp_path: Path) -> tuple[Path, list[Path]]:
    """A folder and other names of it: a symlink, a path with '..', a path through a linked parent."""
    folder = tmp_path / "s"
    folder.mkdir()
    (tmp_path / "link").symlink_to(folder)
    (tmp_path / "sub").mkdir()
    (tmp_path / "parent").symlink_to(tmp_path)
    return folder, [tmp_path / "link", tmp_path / "sub" / ".." / "s", tmp_path / "parent" / "s"]


def test_the_output_lock_is_keyed_on_the_folder_not_its_spelling(tmp_path, capsys):
    from ridecontrol.io import OutputLock
    from ridecontrol.params import ConfigError

    folder, others = spellings(tmp_path)
    sweep = write(tmp_path, "[config.horizon]\nT = 0.2\n[axes]\n\"vehicle.m2\" = [250.0, 300.0]\n", "w.toml")
    config = write(tmp_path, SHORT, "c.toml")
    for held, other in [(folder, o) for o in others] + [(o, folder) for o in others]:
        with OutputLock(held):
            with pytest.raises(ConfigError, match="in use by another ridecontrol run"):
                OutputLock(other).acquire()
            # a sweep and a command into the other spelling both fail at once, before any cluster starts
            assert main(["sweep", str(sweep), "--out", str(other), "--scheduler", "tcp://127.0.0.1:1"]) == 2
            assert "in use by another ridecontrol run" in capsys.readouterr().err
            assert main(["simulate", "--config", str(config), "--out", str(other)]) == 2
            assert "in use by another ridecontrol run" in capsys.readouterr().err
    assert list(folder.iterdir()) == []


# =========================================================================================
# 4. --force replaces only a folder that ridecontrol wrote, and never one holding an input
# =========================================================================================


def quarter_record(folder: Path, name: str = "rec.csv", T: float = 1.0) -> Path:
    from ridecontrol.config import Config
    from ridecontrol.identification import generate_record, write_record
    from ridecontrol.params import Horizon

    base = Config().replace(horizon=Horizon(T=0.5, dt=0.001))
    noisy, _ = generate_record(base, np.arange(0, T + 1e-9, 0.002), ["body_acceleration", "deflection"],
                               relative_noise=0.01, seed=7)
    return write_record(Path(folder) / name, base.model(), noisy)


def snapshot(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in Path(folder).iterdir()}


def test_force_never_deletes_an_input_of_the_run(tmp_path, capsys):
    """Each kind of input (record, --validate, --config, a measured road, --warm-start) inside --out: exit 2,
    every file kept, whether or not the folder is a result folder."""
    data = tmp_path / "data"
    data.mkdir()
    record = quarter_record(data)
    quarter_record(data, "val.csv", T=0.6)
    (data / "notes.txt").write_text("my notes\n")
    profile = data / "prof.csv"
    profile.write_text("t,h\n" + "".join(f"{i * 0.01:.2f},{0.01 * np.sin(i / 5):.6f}\n" for i in range(60)))
    (data / "road.toml").write_text(SHORT + '[road]\nkind = "measured"\nfile = "prof.csv"\n')
    (data / "c.toml").write_text(SHORT)
    road_config = write(tmp_path, SHORT + f'[road]\nkind = "measured"\nfile = "{profile}"\n', "road.toml")
    before = snapshot(data)
    fit = ["--fit", "vehicle.k2=5000:30000"]
    runs = [
        (["identify", str(record), *fit], "RECORD.csv"),
        (["identify", str(tmp_path / "elsewhere.csv"), "--validate", str(data / "val.csv"), *fit], "--validate"),
        (["simulate", "--config", str(data / "c.toml")], "--config"),
        (["simulate", "--config", str(road_config)], "measured road"),
        (["compare", "--config", str(data / "road.toml"), "--controllers", "passive"], "--config"),
    ]
    quarter_record(tmp_path, "elsewhere.csv")
    for args, named in runs:
        assert main([*args, "--out", str(data), "--force"]) == 2, args
        err = capsys.readouterr().err
        assert "an input of this run" in err and named in err and "Traceback" not in err, err
        assert snapshot(data) == before and hidden(tmp_path) == []
    # a result folder that ridecontrol wrote, whose control is the warm start of the next run
    out = tmp_path / "opt"
    assert main(["optimize", "--config", str(data / "c.toml"), "--out", str(out), "--quiet"]) == 0
    mine = snapshot(out)
    assert main(["optimize", "--config", str(data / "c.toml"), "--warm-start", str(out / "control.csv"),
                 "--out", str(out), "--force", "--quiet"]) == 2
    assert "an input of this run (--warm-start)" in capsys.readouterr().err
    assert snapshot(out) == mine


def test_force_replaces_only_a_folder_that_ridecontrol_wrote(tmp_path, capsys):
    config = write(tmp_path, SHORT, "c.toml")
    out = tmp_path / "out"
    assert main(["simulate", "--config", str(config), "--out", str(out)]) == 0
    manifest = json.loads((out / ".ridecontrol.json").read_text())
    assert manifest["written_by"] == "ridecontrol" and manifest["command"] == "simulate"
    assert set(manifest["entries"]) == {p.name for p in out.iterdir()} - {".ridecontrol.json"}
    assert main(["simulate", "--config", str(config), "--out", str(out), "--force"]) == 0  # its own folder: replaced
    # a file put into a result folder afterwards is not the run's to delete
    (out / "notes.txt").write_text("mine\n")
    assert main(["compare", "--config", str(config), "--controllers", "passive", "--out", str(out), "--force"]) == 2
    assert "notes.txt" in capsys.readouterr().err and (out / "notes.txt").read_text() == "mine\n"
    # result files without the manifest (copied, or from a version before it): refused, saying why
    for folder, entries in ((tmp_path / "copy", [p.name for p in out.iterdir() if p.name != "notes.txt"]),
                            (tmp_path / "fake", ["summary.json"])):
        folder.mkdir()
        for name in entries:
            if name != ".ridecontrol.json":
                shutil.copy(out / name, folder / name)
        if folder.name == "fake":
            (folder / ".ridecontrol.json").write_text('{"written_by": "me", "entries": []}')
        before = snapshot(folder)
        assert main(["simulate", "--config", str(config), "--out", str(folder), "--force"]) == 2
        err = capsys.readouterr().err
        assert "has no .ridecontrol.json" in err and "replaces only folders that ridecontrol wrote" in err
        assert snapshot(folder) == before
    # the same rule for a sweep's folder
    sweep = write(tmp_path, "[config.horizon]\nT = 0.2\n[axes]\n\"vehicle.m2\" = [250.0, 300.0]\n", "w.toml")
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / "results.csv").write_text("mine\n")
    assert main(["sweep", str(sweep), "--out", str(plain), "--force", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "has no .ridecontrol.json" in capsys.readouterr().err
    assert (plain / "results.csv").read_text() == "mine\n"


# =========================================================================================
# 5. A fit that finished is published, however far off its start was
# =========================================================================================


# (a start inside wide bounds, k2 = 1e9 in 5000:2e9, is refused before the fit: its 847 Hz mode is
# beyond what the record's 2 ms samples resolve; tests/test_input_rules.py)
@pytest.mark.parametrize("bounds, starts", [("5000:30000", 1),  # the start is clipped into the bounds
                                            ("5000:30000", 6)])  # and further starts drawn around it
def test_a_fit_from_a_diverging_start_is_published(bounds, starts, tmp_path, capsys):
    from ridecontrol.config import Config, load_config
    from ridecontrol.params import Horizon

    record = quarter_record(tmp_path)
    start = write(tmp_path, Config().replace(horizon=Horizon(T=0.5, dt=0.001)).with_values(
        {"vehicle.k2": 1e9}).to_toml(), "start.toml")
    out = tmp_path / "fit"
    assert main(["identify", str(record), "--config", str(start), "--fit", f"vehicle.k2={bounds}",
                 "--starts", str(starts), "--spread", "0.99999", "--out", str(out)]) == 0
    assert "Traceback" not in capsys.readouterr().err
    assert {"fitted.toml", "summary.json", "fit.csv", "fit.png", "hysteresis.png"} <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["starts"][0]["start"]["vehicle.k2"] <= float(bounds.split(":")[1])
    assert 5000 <= load_config(out / "fitted.toml").model_params["vehicle"].k2 <= float(bounds.split(":")[1])


# =========================================================================================
# 6. Every file written for reuse loads from any working folder
# =========================================================================================


def test_written_configurations_load_from_any_working_folder(tmp_path, monkeypatch, capsys):
    """fitted.toml with a measured road (given relative to its configuration, and relative to the working
    folder in the library), loaded and run from other working folders."""
    from ridecontrol.config import Config, load_config

    data = tmp_path / "data"
    data.mkdir()
    (data / "prof.csv").write_text("t,h\n" + "".join(f"{i * 0.01:.2f},{0.01 * np.sin(i / 5):.6f}\n"
                                                      for i in range(60)))
    (data / "road.toml").write_text(SHORT + '[road]\nkind = "measured"\nfile = "prof.csv"\n')
    quarter_record(data)
    monkeypatch.chdir(tmp_path)
    assert main(["identify", "data/rec.csv", "--config", "data/road.toml", "--fit", "vehicle.k2=5000:30000",
                 "--out", "results/fit"]) == 0
    library = Config.from_dict({"road": {"kind": "measured", "file": "data/prof.csv"}, "horizon": {"T": 0.3}})
    (tmp_path / "results" / "lib.toml").write_text(library.to_toml())
    elsewhere = tmp_path / "a" / "b"
    elsewhere.mkdir(parents=True)
    for cwd in (elsewhere, data, Path("/")):
        monkeypatch.chdir(cwd)
        for written in (tmp_path / "results" / "fit" / "fitted.toml", tmp_path / "results" / "lib.toml"):
            config = load_config(os.path.relpath(written, cwd))
            assert Path(config.road.file) == data / "prof.csv"
            np.testing.assert_array_equal(config.road.h([0.1, 0.2]), library.road.h([0.1, 0.2]))
        monkeypatch.chdir(elsewhere)
    assert main(["simulate", "--config", "../../results/fit/fitted.toml", "--out", "sim"]) == 0
    capsys.readouterr()


# =========================================================================================
# 2. A sweep is bound to the content of every file its cases read, and ships that content
# =========================================================================================


def profile(path: Path, amplitude: float) -> Path:
    path.write_text("t,h\n" + "".join(f"{i * 0.01:.2f},{amplitude * np.sin(i / 5):.6f}\n" for i in range(60)))
    return path


def table(out: Path) -> dict:
    import csv

    with open(out / "results.csv", newline="") as f:
        return {r["road.file"]: (r["status"], r["cost"]) for r in csv.DictReader(f)}


ROAD_SWEEP = """
[config.horizon]
T = 0.2
[config.road]
kind = "measured"
file = "{base}"
[axes]
"road.file" = ["{absolute}", "other.csv"]
"""


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("dask.distributed")
    from ridecontrol.sweeps import dask_client

    with dask_client(1) as client:
        yield client


def test_a_resumed_sweep_reruns_the_cases_whose_files_changed(cluster, tmp_path, monkeypatch, capsys):
    address = cluster.scheduler.address
    folder = tmp_path / "study"
    folder.mkdir()
    prof = profile(tmp_path / "prof.csv", 0.01)
    profile(folder / "other.csv", 0.02)  # relative to the sweep file, wherever the sweep runs from
    profile(folder / "base.csv", 0.03)
    sweep = write(folder, ROAD_SWEEP.format(base="base.csv", absolute=prof), "s.toml")
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "study/s.toml", "--out", "out", "--scheduler", address, "--quiet"]) == 0
    first = table(tmp_path / "out")
    record = json.loads(next((tmp_path / "out" / "cases").glob("*.json")).read_text())
    assert set(record["files"]) == {"road.file"} and len(record["files"]["road.file"]) == 64
    stored = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert str(tmp_path) not in json.dumps({k: stored[k] for k in ("config", "files", "fingerprint")})
    # resumed from another working folder, through other spellings of the same files: all kept
    monkeypatch.chdir(folder)
    capsys.readouterr()
    assert main(["sweep", "s.toml", "--out", "../out", "--scheduler", address, "--quiet", "--resume"]) == 0
    assert "all 2 simulate cases are done" in capsys.readouterr().err
    assert table(tmp_path / "out") == first
    # an axis file edited: its case runs again, with the new content; the other is kept
    profile(prof, 0.05)
    assert main(["sweep", "s.toml", "--out", "../out", "--scheduler", address, "--quiet", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "another content of road.file" in err and "1 of 2 simulate cases to run" in err
    resumed = table(tmp_path / "out")
    assert main(["sweep", "s.toml", "--out", "../fresh", "--scheduler", address, "--quiet"]) == 0
    assert resumed == table(tmp_path / "fresh") and resumed[str(prof)] != first[str(prof)]
    assert resumed["other.csv"] == first["other.csv"]
    # the base's file edited (no axis sets it): another sweep, refused with the reason
    base_sweep = write(folder, "[config.horizon]\nT = 0.2\n[config.road]\nkind = \"measured\"\nfile = \"base.csv\"\n"
                               "[axes]\n\"vehicle.m2\" = [250.0, 300.0]\n", "b.toml")
    assert main(["sweep", str(base_sweep), "--out", "../b", "--scheduler", address, "--quiet"]) == 0
    profile(folder / "base.csv", 0.04)
    assert main(["sweep", str(base_sweep), "--out", "../b", "--scheduler", address, "--quiet", "--resume"]) == 2
    assert "another content of a file it reads" in capsys.readouterr().err
    # a file of the sweep inside --out is never deleted by --force
    inside = profile(tmp_path / "out" / "cases" / "mine.csv", 0.01)
    write(folder, ROAD_SWEEP.format(base="base.csv", absolute=inside), "in.toml")
    assert main(["sweep", "in.toml", "--out", "../out", "--scheduler", address, "--quiet", "--force"]) == 2
    assert "an input of this run" in capsys.readouterr().err and inside.exists()


def test_cases_read_the_content_the_client_hashed_not_the_workers_files(cluster, tmp_path):
    """The files change (or vanish) on disk after the sweep is loaded: the cases still compute with, and
    record the hash of, the content that was loaded (as a worker without the client's files would)."""
    from ridecontrol.sweeps import load_sweep, run_sweep

    prof = profile(tmp_path / "prof.csv", 0.01)
    profile(tmp_path / "other.csv", 0.02)
    profile(tmp_path / "base.csv", 0.03)
    path = write(tmp_path, ROAD_SWEEP.format(base="base.csv", absolute=prof), "s.toml")
    reference = run_sweep(load_sweep(path), tmp_path / "reference", cluster)
    sweep = load_sweep(path)
    profile(prof, 0.5)
    (tmp_path / "other.csv").unlink()
    (tmp_path / "base.csv").unlink()
    run = run_sweep(sweep, tmp_path / "shipped", cluster)
    assert [r["status"] for r in run.records] == ["ok", "ok"]
    assert [r["metrics"] for r in run.records] == [r["metrics"] for r in reference.records]
    assert [r["files"] for r in run.records] == [r["files"] for r in reference.records]
