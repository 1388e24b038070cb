"""Running a sweep: cases submitted to the cluster, one record file per case as it finishes, resume.

The output folder is described in :mod:`ridecontrol.sweeps`. Case records are written by the client, not by the workers, so a remote cluster needs no
shared file system, and a worker that dies mid-case leaves no file: Dask runs that case
again on another worker.

``sweep.json`` and every record carry the sweep's fingerprint (:attr:`Sweep.fingerprint_hash`:
base configuration, work, results format, the content of the base's files), and every record
the SHA-256 of each file its case read (``files``); ``--resume`` uses only records with this
sweep's fingerprint and the current content of their files, and names the others. Cases get
the files they read by content, shipped once to the cluster, so a remote worker reads what
the client hashed, without a shared file system. The folder is locked while a sweep runs, nothing
is written before the cluster has a working worker, and every wait on the cluster is
bounded (:mod:`ridecontrol.sweeps.cluster`).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import stat
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .. import interrupts
from ..io import write_json, write_manifest
from ..params import ConfigError

from . import cluster
from .cluster import _check_workers, _ping
from .grammar import Case, Sweep
from .outputs import write_outputs
from .task import run_case


RECORD_FILE = "{}.json"


@dataclass
class SweepRun:
    """What :func:`run_sweep` did.

    ``records`` holds every case with a result, in case order; ``lost`` the cases Dask could
    not finish (workers died repeatedly), which have no file and run again on ``--resume``;
    ``pending`` the cases not finished when the run was interrupted.
    """

    sweep: Sweep
    out: Path
    records: list[dict]
    computed: int
    skipped: int
    elapsed_s: float
    workers: int
    lost: list[dict] = field(default_factory=list)
    pending: int = 0
    figure_format: str = "png"

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r["status"] != "ok"]

    @property
    def cases_per_second(self) -> float:
        return self.computed / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def run_sweep(sweep: Sweep, out, client, *, resume: bool = False, log: Callable[[str], None] | None = None,
              done: dict | None = None, figure_format: str = "png") -> SweepRun:
    """Run every case of ``sweep`` on the Dask ``client``, writing results into ``out``.

    Parameters
    ----------
    sweep : Sweep
    out : path
        Output folder; check it first with :func:`check_output_folder`. Without ``resume`` it
        is emptied (after the cluster proved usable) so that it holds this sweep only.
    client : dask.distributed.Client or None
        ``None`` is allowed when no case is left to run (everything resumed).
    resume : bool
        Keep the cases whose record belongs to this sweep (same fingerprint: base
        configuration, work, results format); run only the others.
    log : callable, optional
        Receives one line per finished case and a few notices.
    done : dict, optional
        The resumed records, as :func:`resumed_records` returned them (read again otherwise).
    figure_format : {"png", "pdf", "svg"}
        File format of the summary figure.

    Returns
    -------
    SweepRun
        Interrupting (Ctrl-C) writes the table of what finished, logs how many cases are saved, then
        re-raises.
    """
    log = log or (lambda line: None)
    out = Path(out)
    cases = sweep.cases
    if done is None:
        done = resumed_records(sweep, out, log) if resume else {}
    todo = [c for c in cases if c.id not in done]
    if todo and client is None:
        raise ValueError("cases are left to run: a client is needed")
    workers = _check_workers(client, log) if todo else 0  # nothing is written before the cluster works
    cases_dir = _prepare_folder(out, fresh=not resume)
    _write_definition(sweep, out, cases)
    if done:
        log(f"resuming: {len(done)} of {len(cases)} cases done, {len(todo)} to run")
    records, lost, n = dict(done), [], len(done)
    started = time.perf_counter()
    futures = {}
    fingerprint = sweep.fingerprint_hash
    try:
        # every file a case reads goes to the cluster once, by content (keys are hashes of the bytes),
        # when the first case that reads it is submitted
        shipped = {}
        waiting = iter(todo)

        def ship(path):
            if path not in shipped:
                shipped[path] = client.scatter(sweep.contents[path], hash=True)
            return shipped[path]

        def submit(count: int) -> list:
            """Up to ``count`` more cases on the cluster: only a window of cases is in flight, so a sweep
            of a million cases starts at once, holds a bounded memory, and an interrupt cancels few."""
            new = []
            for case in itertools.islice(waiting, count):
                files = {path: ship(path) for path in sweep.case_files(case).values()}
                task = client.submit(run_case, case, sweep.case_config(case), sweep.work.run, sweep.options,
                                     files, pure=False)
                futures[task] = case
                new.append(task)
            return new

        first = submit(in_flight(workers))
        for task in _completed(client, first, refill=submit) if first else ():  # Dask needs a client even for none
            case = futures.pop(task)
            try:
                record = task.result(timeout=cluster.HEARTBEAT_S)
            except Exception as error:  # the task never ran to its end (e.g. KilledWorker)
                record = {"index": case.index, "id": case.id, "overrides": case.overrides, "status": "lost",
                          "error": f"{type(error).__name__}: {error}; no result file, --resume runs it again",
                          "metrics": {}, "wall_time_s": None}
                lost.append(record)
            else:
                record["fingerprint"] = fingerprint
                record["files"] = sweep.case_file_hashes(case)  # the content of every file it read
                write_json(cases_dir / RECORD_FILE.format(case.id), record)
            records[case.id] = record
            n += 1
            log(_progress_line(sweep, record, n, len(cases), n - len(done), time.perf_counter() - started))
    finally:
        elapsed = time.perf_counter() - started
        pending = len(todo) - (n - len(done))  # in flight or never submitted
        error = sys.exc_info()[1]
        gone = isinstance(error, ConfigError)  # the scheduler stopped answering: cancel would wait
        if futures and not gone:
            try:
                client.cancel(list(futures))
            except Exception:  # the cluster is gone: nothing left to cancel
                pass
        run = SweepRun(sweep=sweep, out=out, records=sorted(records.values(), key=lambda r: r["index"]),
                       computed=n - len(done), skipped=len(done), elapsed_s=elapsed, workers=workers,
                       lost=lost, pending=pending, figure_format=figure_format)
        write_outputs(run)
        if isinstance(error, KeyboardInterrupt):  # counted here, not by looking for a file per case
            log(f"interrupted: {len(records) - len(lost)} of {len(cases)} cases are saved in {out / 'cases'}; "
                "rerun with --resume to finish the others")
    return run


#: Cases in flight per worker: enough that no worker waits for its next case.
IN_FLIGHT_PER_WORKER = 8


def in_flight(workers: int) -> int:
    """How many cases a sweep keeps submitted at once on ``workers`` workers."""
    return max(16, IN_FLIGHT_PER_WORKER * max(int(workers), 1))


def _completed(client, futures, poll_s: float = 0.02, refill=None):
    """The futures as they finish; every wait is bounded: a scheduler that stops answering is an error.

    Cases may take long, so there is no limit on a case; after :data:`cluster.HEARTBEAT_S` seconds
    without a result the scheduler must answer a request within that time. Polls Dask's
    ``as_completed`` without blocking (linear in the number of cases). ``refill(k)``, when given,
    submits up to ``k`` more cases after ``k`` have finished and returns their futures, which are
    waited for as well.
    """
    from dask.distributed import as_completed

    finished = as_completed(futures)
    quiet_since = time.monotonic()
    while not finished.is_empty():
        if interrupts.interrupted():  # its KeyboardInterrupt was raised where it is ignored (a gc callback of Dask's)
            raise KeyboardInterrupt
        batch = finished.next_batch(block=False)
        if batch:
            quiet_since = time.monotonic()
            for task in batch:
                yield task
                for new in refill(1) if refill is not None else ():
                    finished.add(new)
            continue
        if time.monotonic() - quiet_since > cluster.HEARTBEAT_S:
            _ping(client)
            quiet_since = time.monotonic()
        time.sleep(poll_s)


def _progress_line(sweep, record, n, total, computed, elapsed) -> str:
    width = len(str(total))
    values = "  ".join(f"{k}={_short(v)}" for k, v in record["overrides"].items())
    if record["status"] == "ok":
        metric = sweep.plot_metric
        what = f"{metric}={_short(record['metrics'].get(metric))}"
    else:
        what = f"{record['status'].upper()}: {record['error']}"
    rate = computed / elapsed if elapsed > 0 else 0.0
    eta = f"  ETA {(total - n) / rate:.0f} s" if rate > 0 and n < total else ""
    return f"[{n:>{width}}/{total}] {record['id']}  {values}  {what}  ({rate:.2f} cases/s{eta})"


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ",".join(_short(x) for x in v) + "]"
    return str(v)


def _write_definition(sweep: Sweep, out: Path, cases: list[Case]) -> None:
    write_json(out / "sweep.json", {
        "fingerprint": sweep.fingerprint_hash,
        **sweep.fingerprint(),
        "axes": sweep.axes,
        "combine": sweep.combine,
        "cases": [{"index": c.index, "id": c.id, "overrides": c.overrides} for c in cases],
    })


#: What a sweep writes into its folder (and may remove again with ``--force``).
SWEEP_FILES = ("sweep.json", "cases", "results.csv", "results.units.json", "results.parquet", "summary.json",
               "summary.png", "summary.pdf", "summary.svg")


def check_output_folder(out, *, resume: bool = False, force: bool = False) -> Path:
    """Check ``--out`` of a sweep before anything starts; create nothing.

    A non-empty folder needs ``resume`` or ``force``; ``force`` empties only a folder that
    holds nothing but what a sweep writes. A ``cases`` entry that is a symlink or not a
    folder is refused: nothing is written through a link ridecontrol did not create.
    """
    from ..io import check_names, check_replaceable, prepare_output_dir
    from ..guards import excerpt

    out = Path(out)
    check_names(out)
    if out.is_dir() and any(out.iterdir()) and not (resume or force):
        raise ConfigError("out", f"{out} is not empty; pass --resume to keep its finished cases and run the "
                                   "others, or --force to start afresh (its old results are removed)")
    out = prepare_output_dir(out, force=True)
    if out.is_dir():
        cases = out / "cases"
        if cases.is_symlink() or (cases.exists() and not cases.is_dir()):
            raise ConfigError("out", f"{cases} is {'a symlink' if cases.is_symlink() else 'not a folder'}; "
                                       "ridecontrol writes case records only into a folder it created. Remove it")
        if force and any(out.iterdir()):
            strange = [p.name for p in out.iterdir() if p.name not in SWEEP_FILES and not p.name.startswith(".")]
            if strange:
                raise ConfigError("out", f"{out} holds {excerpt(strange[0])}, which a sweep does not write; "
                                           "--force empties only a sweep's folder. Choose another --out")
            # a sweep's folder that ridecontrol wrote (its manifest), holding no input of this sweep
            check_replaceable(out, allowed=tuple(p.name for p in out.iterdir() if p.name.startswith(".")
                                                 and p.name.endswith(".tmp")))
    return out


def _prepare_folder(out: Path, fresh: bool) -> Path:
    """Create ``out`` and ``out/cases``; ``fresh``: remove what an earlier sweep left there first."""
    import shutil

    out.mkdir(parents=True, exist_ok=True)
    if fresh:
        for name in SWEEP_FILES:
            path = out / name
            if path.is_symlink() or path.is_file():
                path.unlink()
            elif path.is_dir():
                shutil.rmtree(path)
        for path in out.glob(".*.tmp"):
            path.unlink(missing_ok=True)
    write_manifest(out, SWEEP_FILES, "sweep")  # the folder is a sweep's: --force may empty it later
    cases = out / "cases"
    try:
        cases.mkdir()
    except FileExistsError:
        pass
    info = os.lstat(cases)
    if not stat.S_ISDIR(info.st_mode):
        raise ConfigError("out", f"{cases} is not a folder ridecontrol created (a symlink?); remove it")
    for path in cases.glob(".*.tmp"):  # temporary files of a killed run
        path.unlink(missing_ok=True)
    return cases


#: Largest case record or ``sweep.json`` read back [bytes].
MAX_RECORD_BYTES = 64 * 1024 * 1024
_STATUSES = ("ok", "failed")


def _read_json(path: Path, limit: int = MAX_RECORD_BYTES):
    """Parsed JSON of a regular file (not a symlink); :class:`ConfigError` naming the file otherwise."""
    from ..guards import read_input_text

    if path.is_symlink():
        raise ConfigError("resume", f"{path} is a symlink; ridecontrol reads back only files it wrote")
    text = read_input_text(path, "--resume", limit)
    try:
        return json.loads(text)
    except RecursionError:
        raise ConfigError("resume", f"{path} nests too deeply to be a ridecontrol file") from None
    except ValueError as error:
        raise ConfigError("resume", f"{path} is not valid JSON ({error.msg}, line {error.lineno})") from None


def _record_problem(record, case: Case, fingerprint: str, metrics: tuple, files: dict | None = None) -> str | None:
    """Why ``record`` cannot stand for ``case`` of this sweep, or None if it can (``files``: the
    SHA-256 of each file the case reads now)."""
    if not isinstance(record, dict):
        return "is not a case record (a JSON object)"
    if record.get("fingerprint") != fingerprint:
        return ("belongs to another sweep (another base configuration, work or results format)"
                if "fingerprint" in record else "has no fingerprint (an older ridecontrol wrote it)")
    if record.get("id") != case.id or record.get("overrides") != case.overrides:
        return "belongs to another case"
    stored = record.get("files")
    if files is not None and stored != files:
        changed = sorted(k for k in files if not isinstance(stored, dict) or stored.get(k) != files[k])
        return (f"was computed from another content of {', '.join(changed)} (the file changed since)" if changed
                else "lists other files than this case reads")
    if record.get("status") not in _STATUSES:
        return "has no valid status"
    if not (record.get("error") is None or isinstance(record.get("error"), str)):
        return "has an invalid error message"
    values = record.get("metrics")
    if not isinstance(values, dict) or not all(
            v is None or (isinstance(v, (int, float)) and (isinstance(v, bool) or math.isfinite(v)))
            for v in values.values()):
        return "has invalid metrics"
    wall = record.get("wall_time_s")
    if not (wall is None or (isinstance(wall, (int, float)) and not isinstance(wall, bool))):
        return "has an invalid wall_time_s"
    return None


def resumed_records(sweep: Sweep, out, log) -> dict:
    """The records of ``out`` that belong to ``sweep``: case id -> record.

    ``sweep.json`` must be that of this sweep (same fingerprint), else :class:`ConfigError`;
    a record that is unreadable, malformed or of another sweep is named and run again.
    """
    out = Path(out)
    definition = out / "sweep.json"
    if definition.exists() or definition.is_symlink():
        stored = _read_json(definition, MAX_RECORD_BYTES + 1024 * len(sweep.cases))  # it lists every case
        if not isinstance(stored, dict):
            raise ConfigError("resume", f"{definition} is not a sweep definition (a JSON object)")
        if stored.get("fingerprint") != sweep.fingerprint_hash:
            mine = json.loads(json.dumps(sweep.fingerprint()))
            parts = [part for part in ("config", "work", "format", "files")
                     if stored.get(part) != mine.get(part)]
            what = ("another " + " and ".join({"config": "base configuration", "work": "work",
                                               "format": "results format",
                                               "files": "content of a file it reads"}[p]
                                              for p in parts)) if parts else "another fingerprint"
            raise ConfigError("resume", f"{out} holds a sweep with {what}; its results do not apply. "
                                          "Use another --out, or --force to start afresh")
    elif (out / "cases").is_dir() and any((out / "cases").glob("*.json")):
        raise ConfigError("resume", f"{out} has case records but no sweep.json, so they cannot be checked; "
                                      "use --force to start afresh")
    done = {}
    fingerprint = sweep.fingerprint_hash
    for case in sweep.cases:
        path = out / "cases" / RECORD_FILE.format(case.id)
        if not (path.exists() or path.is_symlink()):
            continue
        try:
            record = _read_json(path)
        except ConfigError as error:
            log(f"warning: {error.rule}; running case {case.index} again")
            continue
        problem = _record_problem(record, case, fingerprint, sweep.metrics, sweep.case_file_hashes(case))
        if problem:
            log(f"warning: {path} {problem}; running case {case.index} again")
            continue
        done[case.id] = record | {"index": case.index}
    return done
