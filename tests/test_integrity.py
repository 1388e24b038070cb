"""Results bound to what made them: interrupts that stop the study, sweeps bound to every file
they read, locks on the folder itself, --force that never deletes an input, fits that are
published, files written for reuse that load from anywhere.

Each class of defect is tested on several instances (commands, keys, spellings).
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from ridecontrol import interrupts
from ridecontrol.cli import main

SHORT = "[horizon]\nT = 0.3\ndt = 0.001\n"
STEEPEST = SHORT + "[controllers]\nmethod = \"steepest\"\nmax_iter = 100000\ntol = 0.0\n"
OBJECTIVE = SHORT + ("[weights]\nQT = 0.0\nQz = 0.0\nQu = 1e-8\n"
                     "[objective]\nwk_body_acceleration = 1000.0\n"
                     "[controllers]\nmpc_horizon = 0.05\n")


def write(folder: Path, text: str, name: str) -> Path:
    path = Path(folder) / name
    path.write_text(text)
    return path


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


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
    ("compare", ["--controllers", "passive,mpc"], OBJECTIVE, signal.SIGTERM),  # each window solves
    ("compare", ["--controllers", "passive,mpc"], OBJECTIVE, signal.SIGINT),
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
