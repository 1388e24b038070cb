"""Running a sweep on Dask: the cluster, one result file per case, the table and the figure.

Output folder of a sweep::

    sweep.json        the sweep: base configuration, work, axes, every case's id and values
    cases/<id>.json   one record per finished case, written atomically as soon as it finishes
    results.csv       every case in case order: index, case_id, the axes, status, error, metrics
    results.parquet   the same table, when pyarrow is installed
    summary.json      counts, failed cases with their messages, timing
    summary.png       the plotted metric against the first one or two axes

Case records are written by the client, not by the workers, so a remote cluster needs no
shared file system, and a worker that dies mid-case leaves no file: Dask runs that case
again on another worker.

``sweep.json`` and every record carry the sweep's fingerprint (:attr:`Sweep.fingerprint_hash`:
base configuration, work, results format); ``--resume`` uses only records with this
sweep's fingerprint and names the others. The folder is locked while a sweep runs, nothing
is written before the cluster has a working worker, and every wait on the cluster is
bounded (:data:`CONNECT_TIMEOUT`, :data:`WORKER_TIMEOUT`, :data:`WARM_UP_TIMEOUT`,
:data:`HEARTBEAT_S`).
"""

from __future__ import annotations

import csv
import io as _stringio
import json
import logging
import math
import os
import stat
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import metadata
from importlib.util import find_spec
from pathlib import Path
from typing import Callable

from .io import save_figure, write_bytes, write_json, write_summary, write_text
from .params import ConfigError
from .sweep import Case, Sweep, run_case

__all__ = ["dask_client", "default_workers", "run_sweep", "check_output_folder", "resumed_records",
           "probe_scheduler", "SweepRun", "table_columns", "timing_columns"]

RECORD_FILE = "{}.json"


def default_workers() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


#: Seconds to connect to a scheduler and get its first answer.
CONNECT_TIMEOUT = 10.0
#: Seconds to wait for the first worker of a cluster.
WORKER_TIMEOUT = 60.0
#: Seconds the workers may take to load (or, the first time, compile) the kernels.
WARM_UP_TIMEOUT = 300.0
#: Seconds between checks that the scheduler still answers while cases run, and for each check.
HEARTBEAT_S = 30.0


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Check that a Dask scheduler answers at ``tcp://HOST:PORT`` within ``timeout`` seconds.

    A Dask scheduler greets every new connection with a handshake; a server that accepts
    the connection but stays silent (or says something else) would otherwise hang the
    client, whose own timeout covers only the TCP connect.
    """
    import socket

    from .safeio import excerpt

    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    protocol, _, rest = address.rpartition("://")
    if protocol not in ("", "tcp"):
        return  # tls:// and others: left to Dask's own connect timeout
    host, _, port_text = rest.rpartition(":")
    host = host.strip("[]")
    try:
        port = int(port_text)
        if not host or not 0 < port < 65536:
            raise ValueError
    except ValueError:
        raise ConfigError("--scheduler", f"{excerpt(address, 80)} is not an address like tcp://HOST:PORT") from None
    deadline = time.monotonic() + timeout
    data = b""
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            # Dask's first message starts with a small little-endian 64-bit frame count
            while b"compression" not in data and len(data) < 4096 and not (
                    len(data) >= 8 and data[4:8] != bytes(4)):
                left = deadline - time.monotonic()
                if left <= 0:
                    raise socket.timeout
                sock.settimeout(left)
                chunk = sock.recv(4096)
                if not chunk:
                    break
                data += chunk
    except socket.timeout:
        if not data:
            raise ConfigError("--scheduler", f"{address} accepted the connection but did not answer within "
                                             f"{timeout:g} s; is a Dask scheduler listening there?") from None
    except OSError as error:
        raise ConfigError("--scheduler", f"cannot connect to {address}: {error.strerror or error}") from None
    if b"compression" not in data:
        raise ConfigError("--scheduler", f"{address} answered, but not as a Dask scheduler "
                                         f"(it sent {len(data)} bytes: {excerpt(data)})")


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, timeout: float | None = None):
    """A Dask client: of an existing cluster at ``scheduler``, or of a new local one.

    The local cluster has ``workers`` processes (default: :func:`default_workers`) with one
    thread each (the kernels are single-threaded; processes sidestep the GIL of the Python
    parts) on the loopback interface, and is shut down on exit. Connecting to ``scheduler``
    takes at most about ``timeout`` seconds, or fails with :class:`ConfigError`.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("dask", "sweeps run on Dask: pip install 'ridecontrol[dask]'") from None
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    if scheduler is not None:
        if workers is not None:
            raise ConfigError("--workers", "the cluster at --scheduler has its own workers; drop --workers")
        probe_scheduler(scheduler, timeout)
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as error:
            raise ConfigError("--scheduler", f"cannot connect to {scheduler}: {error}") from None
        except Exception as error:  # e.g. a server that speaks another protocol
            raise ConfigError("--scheduler", f"cannot connect to {scheduler}: {type(error).__name__}: "
                                             f"{str(error)[:200]}") from None
        try:
            yield client
        finally:
            client.close(timeout=timeout)
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ConfigError("--workers", f"must be >= 1, got {n}")
    # no dashboard; the scheduler's small HTTP server (health, metrics) on loopback only; the
    # workers log only critical errors (a case that fails is in its record; an interrupted
    # shutdown would print tracebacks of closed connections)
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               worker_dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
    except BaseException:  # e.g. Ctrl-C while the workers start: stop what started, quietly
        _close_unfinished_clusters()
        raise
    with cluster, Client(cluster, timeout=timeout) as client:
        yield client


def _close_unfinished_clusters() -> None:
    """Shut down local clusters whose start was interrupted, so that nothing is left running and
    Dask's exit handler finds nothing to close (it would print a traceback for them)."""
    from distributed.core import Status
    from distributed.deploy.spec import SpecCluster

    for cluster in list(SpecCluster._instances):
        if getattr(cluster, "status", Status.closed) == Status.closed:
            continue
        try:
            cluster.close(timeout=10)
        except BaseException:
            for worker in list(getattr(cluster, "workers", {}).values()):
                process = getattr(getattr(worker, "process", None), "process", None)
                try:
                    if process is not None and process.is_alive():
                        process.terminate()
                except BaseException:
                    pass
        cluster.status = Status.closed


def timing_columns(sweep: Sweep) -> tuple[str, ...]:
    """Columns that measure time: they differ between runs of the same sweep."""
    return (*sweep.work.timing, "wall_time_s")


def table_columns(sweep: Sweep) -> list[str]:
    return ["index", "case_id", *sweep.axes, "status", "error", *sweep.metrics, "wall_time_s"]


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

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r["status"] != "ok"]

    @property
    def cases_per_second(self) -> float:
        return self.computed / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def run_sweep(sweep: Sweep, out, client, *, resume: bool = False, log: Callable[[str], None] | None = None,
              done: dict | None = None) -> SweepRun:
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

    Returns
    -------
    SweepRun
        Interrupting (Ctrl-C) writes the table of what finished, then re-raises.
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
        for case in todo:
            task = client.submit(run_case, case, sweep.case_config(case), sweep.work.run, sweep.options,
                                 pure=False)
            futures[task] = case
        for task in _completed(client, list(futures)):
            case = futures.pop(task)
            try:
                record = task.result(timeout=HEARTBEAT_S)
            except Exception as error:  # the task never ran to its end (e.g. KilledWorker)
                record = {"index": case.index, "id": case.id, "overrides": case.overrides, "status": "lost",
                          "error": f"{type(error).__name__}: {error}; no result file, --resume runs it again",
                          "metrics": {}, "wall_time_s": None}
                lost.append(record)
            else:
                record["fingerprint"] = fingerprint
                write_json(cases_dir / RECORD_FILE.format(case.id), record)
            records[case.id] = record
            n += 1
            log(_progress_line(sweep, record, n, len(cases), n - len(done), time.perf_counter() - started))
    finally:
        elapsed = time.perf_counter() - started
        pending = len(futures)
        gone = isinstance(sys.exc_info()[1], ConfigError)  # the scheduler stopped answering: cancel would wait
        if futures and not gone:
            try:
                client.cancel(list(futures))
            except Exception:  # the cluster is gone: nothing left to cancel
                pass
        run = SweepRun(sweep=sweep, out=out, records=sorted(records.values(), key=lambda r: r["index"]),
                       computed=n - len(done), skipped=len(done), elapsed_s=elapsed, workers=workers,
                       lost=lost, pending=pending)
        write_outputs(run)
    return run


def _completed(client, futures, poll_s: float = 0.02):
    """The futures as they finish; every wait is bounded: a scheduler that stops answering is an error.

    Cases may take long, so there is no limit on a case; after :data:`HEARTBEAT_S` seconds
    without a result the scheduler must answer a request within that time. Polls Dask's
    ``as_completed`` without blocking (linear in the number of cases).
    """
    from dask.distributed import as_completed

    finished = as_completed(futures)
    quiet_since = time.monotonic()
    while not finished.is_empty():
        batch = finished.next_batch(block=False)
        if batch:
            quiet_since = time.monotonic()
            yield from batch
            continue
        if time.monotonic() - quiet_since > HEARTBEAT_S:
            _ping(client)
            quiet_since = time.monotonic()
        time.sleep(poll_s)


def _ping(client, timeout: float | None = None) -> None:
    timeout = HEARTBEAT_S if timeout is None else timeout
    try:
        client.nthreads(callback_timeout=timeout)
    except Exception as error:
        raise ConfigError("--scheduler", f"the scheduler did not answer within {timeout:g} s "
                                         f"({type(error).__name__}); the cluster is gone or stuck") from None


def _check_workers(client, log, timeout: float | None = None, warm_up_timeout: float | None = None) -> int:
    """Wait for a worker, warm the workers up; warn when they run another ridecontrol than this client.

    Every step has a time limit (:data:`WORKER_TIMEOUT`, :data:`WARM_UP_TIMEOUT` unless
    given); a cluster that does not get there is a :class:`ConfigError`.
    """
    from dask.distributed import wait

    timeout = WORKER_TIMEOUT if timeout is None else timeout
    warm_up_timeout = WARM_UP_TIMEOUT if warm_up_timeout is None else warm_up_timeout

    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError):
        raise ConfigError("--scheduler", f"no worker joined the cluster within {timeout:g} s") from None
    try:
        addresses = list(client.nthreads(callback_timeout=timeout))
    except Exception as error:
        raise ConfigError("--scheduler", f"the scheduler did not list its workers within {timeout:g} s "
                                         f"({type(error).__name__})") from None
    tasks = {client.submit(_warm_up, workers=[a], allow_other_workers=False, pure=False): a for a in addresses}
    try:
        wait(list(tasks), timeout=warm_up_timeout)
        versions = {a: t.result(timeout=1) for t, a in tasks.items()}
    except TimeoutError:
        client.cancel(list(tasks))
        raise ConfigError("--scheduler", f"the workers did not load the kernels within {warm_up_timeout:g} s") \
            from None
    mine = _version()
    other = {addr: v for addr, v in versions.items() if v != mine}
    if other:
        log(f"warning: workers run other ridecontrol versions than {mine}: {other}")
    try:
        return sum(client.nthreads(callback_timeout=timeout).values())
    except Exception as error:
        raise ConfigError("--scheduler", f"the scheduler stopped answering ({type(error).__name__})") from None


def _warm_up() -> str:
    """Load the compiled kernels (from numba's disk cache) and the optimisers in a worker before its first case."""
    from .config import Config
    from .params import Horizon

    problem = Config().replace(horizon=Horizon(T=0.002, dt=0.001)).problem()
    problem.solve("lbfgs", max_iter=1)  # also imports the optimisers (scipy.optimize)
    return _version()


def _version() -> str:
    try:
        return metadata.version("ridecontrol")
    except metadata.PackageNotFoundError:
        return "unknown"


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
               "summary.png")


def check_output_folder(out, *, resume: bool = False, force: bool = False) -> Path:
    """Check ``--out`` of a sweep before anything starts; create nothing.

    A non-empty folder needs ``resume`` or ``force``; ``force`` empties only a folder that
    holds nothing but what a sweep writes. A ``cases`` entry that is a symlink or not a
    folder is refused: nothing is written through a link ridecontrol did not create.
    """
    from .io import check_names, prepare_output_dir
    from .safeio import excerpt

    out = Path(out)
    check_names(out)
    if out.is_dir() and any(out.iterdir()) and not (resume or force):
        raise ConfigError("--out", f"{out} is not empty; pass --resume to keep its finished cases and run the "
                                   "others, or --force to start afresh (its old results are removed)")
    out = prepare_output_dir(out, force=True)
    if out.is_dir():
        cases = out / "cases"
        if cases.is_symlink() or (cases.exists() and not cases.is_dir()):
            raise ConfigError("--out", f"{cases} is {'a symlink' if cases.is_symlink() else 'not a folder'}; "
                                       "ridecontrol writes case records only into a folder it created. Remove it")
        if force:
            strange = [p.name for p in out.iterdir() if p.name not in SWEEP_FILES and not p.name.startswith(".")]
            if strange:
                raise ConfigError("--out", f"{out} holds {excerpt(strange[0])}, which a sweep does not write; "
                                           "--force empties only a sweep's folder. Choose another --out")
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
    cases = out / "cases"
    try:
        cases.mkdir()
    except FileExistsError:
        pass
    info = os.lstat(cases)
    if not stat.S_ISDIR(info.st_mode):
        raise ConfigError("--out", f"{cases} is not a folder ridecontrol created (a symlink?); remove it")
    for path in cases.glob(".*.tmp"):  # temporary files of a killed run
        path.unlink(missing_ok=True)
    return cases


#: Largest case record or ``sweep.json`` read back [bytes].
MAX_RECORD_BYTES = 64 * 1024 * 1024
_STATUSES = ("ok", "failed")


def _read_json(path: Path, limit: int = MAX_RECORD_BYTES):
    """Parsed JSON of a regular file (not a symlink); :class:`ConfigError` naming the file otherwise."""
    from .safeio import read_input_text

    if path.is_symlink():
        raise ConfigError("--resume", f"{path} is a symlink; ridecontrol reads back only files it wrote")
    text = read_input_text(path, "--resume", limit)
    try:
        return json.loads(text)
    except RecursionError:
        raise ConfigError("--resume", f"{path} nests too deeply to be a ridecontrol file") from None
    except ValueError as error:
        raise ConfigError("--resume", f"{path} is not valid JSON ({error.msg}, line {error.lineno})") from None


def _record_problem(record, case: Case, fingerprint: str, metrics: tuple) -> str | None:
    """Why ``record`` cannot stand for ``case`` of this sweep, or None if it can."""
    if not isinstance(record, dict):
        return "is not a case record (a JSON object)"
    if record.get("fingerprint") != fingerprint:
        return ("belongs to another sweep (another base configuration, work or results format)"
                if "fingerprint" in record else "has no fingerprint (an older ridecontrol wrote it)")
    if record.get("id") != case.id or record.get("overrides") != case.overrides:
        return "belongs to another case"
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
            raise ConfigError("--resume", f"{definition} is not a sweep definition (a JSON object)")
        if stored.get("fingerprint") != sweep.fingerprint_hash:
            mine = json.loads(json.dumps(sweep.fingerprint()))
            parts = [part for part in ("config", "work", "format", "road_file_sha256")
                     if stored.get(part) != mine.get(part)]
            what = ("another " + " and ".join({"config": "base configuration", "work": "work",
                                               "format": "results format", "road_file_sha256": "road file"}[p]
                                              for p in parts)) if parts else "another fingerprint"
            raise ConfigError("--resume", f"{out} holds a sweep with {what}; its results do not apply. "
                                          "Use another --out, or --force to start afresh")
    elif (out / "cases").is_dir() and any((out / "cases").glob("*.json")):
        raise ConfigError("--resume", f"{out} has case records but no sweep.json, so they cannot be checked; "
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
        problem = _record_problem(record, case, fingerprint, sweep.metrics)
        if problem:
            log(f"warning: {path} {problem}; running case {case.index} again")
            continue
        done[case.id] = record | {"index": case.index}
    return done


# --- the table, the summary, the figure ------------------------------------------------


def table_rows(run: SweepRun) -> list[dict]:
    """One dict per case with a result, keys :func:`table_columns`."""
    sweep = run.sweep
    rows = []
    for r in run.records:
        row = {"index": r["index"], "case_id": r["id"], **{k: r["overrides"].get(k) for k in sweep.axes},
               "status": r["status"], "error": r["error"]}
        row |= {m: r["metrics"].get(m) for m in sweep.metrics}
        row["wall_time_s"] = r.get("wall_time_s")
        rows.append(row)
    return rows


def _csv_cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def write_outputs(run: SweepRun) -> None:
    """``results.csv`` (and ``.parquet``), ``summary.json``, ``summary.png``."""
    columns = table_columns(run.sweep)
    rows = table_rows(run)
    text = _stringio.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([_csv_cell(row[c]) for c in columns] for row in rows)
    write_text(run.out / "results.csv", text.getvalue(), units=column_units(run.sweep))
    if find_spec("pyarrow") is not None:
        write_bytes(run.out / "results.parquet", parquet_bytes(columns, rows))
    write_summary(run.out / "summary.json", summary(run), config=run.sweep.fingerprint())
    try:
        figure = summary_figure(run)
    except (TypeError, ValueError):  # axis values that cannot be plotted (mixed types): no figure
        figure = None
        (run.out / "summary.png").unlink(missing_ok=True)
    if figure is not None:
        save_figure(figure, run.out / "summary.png")


def column_units(sweep: Sweep) -> dict:
    """Unit of every column of ``results.csv`` (the axes' from the configuration, the metrics' from the work)."""
    units = {key: _axis_label(sweep, key).rsplit(" [", 1)[1].rstrip("]") for key in sweep.axes}
    units |= {m: sweep.units.get(m, "-") for m in sweep.metrics}
    return units | {"index": "-", "case_id": "id", "status": "text", "error": "text", "wall_time_s": "s"}


def parquet_bytes(columns: list[str], rows: list[dict]) -> bytes:
    """The table as Parquet. A column whose values do not share one type (an axis of numbers and
    strings, say) is stored as text, as in the CSV; a column without any value as float or text."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = []
    for name in columns:
        values = [row[name] for row in rows]
        try:
            array = pa.array(values)
            if pa.types.is_struct(array.type) or pa.types.is_union(array.type):
                raise pa.ArrowInvalid("nested")
        except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError, OverflowError):
            array = pa.array([None if v is None else _csv_cell(v) for v in values], pa.string())
        if pa.types.is_null(array.type):  # no case gave a value: still a typed column
            array = array.cast(pa.string() if name in ("case_id", "status", "error") else pa.float64())
        arrays.append(array)
    buffer = pa.BufferOutputStream()
    pq.write_table(pa.table(arrays, names=columns), buffer)
    return buffer.getvalue().to_pybytes()


def summary(run: SweepRun) -> dict:
    total = len(run.sweep.cases)
    return {
        "work": run.sweep.work.name,
        "cases": total,
        "finished": len(run.records),
        "ok": len(run.records) - len(run.failed),
        "failed": [{k: r[k] for k in ("index", "id", "overrides", "status", "error")} for r in run.failed],
        "not_finished": total - len(run.records),
        "computed": run.computed,
        "resumed": run.skipped,
        "workers": run.workers,
        "elapsed_s": run.elapsed_s,
        "cases_per_second": run.cases_per_second if run.computed else None,
    }


def summary_figure(run: SweepRun):
    """The plotted metric against the first axis, one line per value of the second."""
    from .plotting import plot_sweep

    sweep = run.sweep
    metric = sweep.plot_metric
    ok = [r for r in run.records if r["status"] == "ok" and r["metrics"].get(metric) is not None]
    if not ok:
        return None
    keys = list(sweep.axes)
    x_key, group_key = keys[0], (keys[1] if len(keys) > 1 else None)
    ax = plot_sweep(
        x=[r["overrides"][x_key] for r in ok],
        y=[r["metrics"][metric] for r in ok],
        groups=None if group_key is None else [r["overrides"][group_key] for r in ok],
        x_label=_axis_label(sweep, x_key), y_label=_metric_label(sweep, metric),
        group_label=None if group_key is None else _axis_label(sweep, group_key),
    )
    n_failed = len(run.records) - len(ok)
    note = f"; {n_failed} failed case{'s' if n_failed != 1 else ''} not shown" if n_failed else ""
    ax.set_title(f"{sweep.work.name}: {len(ok)} cases{note}", fontsize=10)
    return ax.figure


def _metric_label(sweep: Sweep, metric: str) -> str:
    return f"{metric} [{sweep.units.get(metric, '-')}]"


def _axis_label(sweep: Sweep, key: str) -> str:
    """``vehicle.m2 [kg]``: the unit from the docstring of the configuration field."""
    from .config import COMMON_SECTIONS
    from .models import MODELS

    section, name, *_ = key.split(".")
    config = sweep.config
    objects = {**config.model_params, "road": config.road,
               **{s: config.sections[s] for s in COMMON_SECTIONS}}
    unit = "-"
    obj = objects.get(section)
    if obj is not None and name in getattr(type(obj), "__pydantic_fields__", {}):
        doc = type(obj).__pydantic_fields__[name].description or ""
        if "[" in doc:
            unit = doc[doc.rindex("[") + 1:doc.rindex("]")]
    elif section == "initial_state":
        units = dict(zip(MODELS[config.model_kind].state_names, MODELS[config.model_kind].state_units))
        unit = units.get(name, "-")
    return f"{key} [{unit}]"
