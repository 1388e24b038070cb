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
"""

from __future__ import annotations

import csv
import io as _stringio
import json
import logging
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import metadata
from importlib.util import find_spec
from pathlib import Path
from typing import Callable

from .io import save_figure, write_bytes, write_json, write_text
from .params import ConfigError
from .sweep import Case, Sweep, run_case

__all__ = ["dask_client", "default_workers", "run_sweep", "SweepRun", "table_columns", "timing_columns"]

RECORD_FILE = "{}.json"


def default_workers() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, timeout: float = 10.0):
    """A Dask client: of an existing cluster at ``scheduler``, or of a new local one.

    The local cluster has ``workers`` processes (default: :func:`default_workers`) with one
    thread each (the kernels are single-threaded; processes sidestep the GIL of the Python
    parts) on the loopback interface, and is shut down on exit.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("dask", "sweeps run on Dask: pip install 'ridecontrol[dask]'") from None
    if scheduler is not None:
        if workers is not None:
            raise ConfigError("--workers", "the cluster at --scheduler has its own workers; drop --workers")
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as error:
            raise ConfigError("--scheduler", f"cannot connect to {scheduler}: {error}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ConfigError("--workers", f"must be >= 1, got {n}")
    # no dashboard; the scheduler's small HTTP server (health, metrics) on loopback only
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                      worker_dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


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


def run_sweep(sweep: Sweep, out, client, *, resume: bool = False, log: Callable[[str], None] | None = None) -> SweepRun:
    """Run every case of ``sweep`` on the Dask ``client``, writing results into ``out``.

    Parameters
    ----------
    sweep : Sweep
    out : path
        Output folder (created); prepare it with :func:`ridecontrol.io.prepare_output_dir`.
    client : dask.distributed.Client
    resume : bool
        Keep the cases whose record file exists; run only the others. ``out`` must hold the
        same base configuration and work (axes may have grown).
    log : callable, optional
        Receives one line per finished case and a few notices.

    Returns
    -------
    SweepRun
        Interrupting (Ctrl-C) writes the table of what finished, then re-raises.
    """
    from dask.distributed import as_completed

    log = log or (lambda line: None)
    out = Path(out)
    cases_dir = out / "cases"
    cases_dir.mkdir(parents=True, exist_ok=True)
    cases = sweep.cases
    done = _resumed(sweep, out, cases, log) if resume else {}
    _write_definition(sweep, out, cases)
    todo = [c for c in cases if c.id not in done]
    workers = _check_workers(client, log)
    if done:
        log(f"resuming: {len(done)} of {len(cases)} cases done, {len(todo)} to run")
    records, lost, n = dict(done), [], len(done)
    started = time.perf_counter()
    futures = {}
    try:
        for case in todo:
            task = client.submit(run_case, case, sweep.case_config(case), sweep.work.run, sweep.options,
                                 pure=False)
            futures[task] = case
        for task in as_completed(list(futures)):
            case = futures.pop(task)
            try:
                record = task.result()
            except Exception as error:  # the task never ran to its end (e.g. KilledWorker)
                record = {"index": case.index, "id": case.id, "overrides": case.overrides, "status": "lost",
                          "error": f"{type(error).__name__}: {error}; no result file, --resume runs it again",
                          "metrics": {}, "wall_time_s": None}
                lost.append(record)
            else:
                write_json(cases_dir / RECORD_FILE.format(case.id), record)
            records[case.id] = record
            n += 1
            log(_progress_line(sweep, record, n, len(cases), n - len(done), time.perf_counter() - started))
    finally:
        elapsed = time.perf_counter() - started
        pending = len(futures)
        if futures:
            try:
                client.cancel(list(futures))
            except Exception:  # the cluster is gone: nothing left to cancel
                pass
        run = SweepRun(sweep=sweep, out=out, records=sorted(records.values(), key=lambda r: r["index"]),
                       computed=n - len(done), skipped=len(done), elapsed_s=elapsed, workers=workers,
                       lost=lost, pending=pending)
        write_outputs(run)
    return run


def _check_workers(client, log, timeout: float = 60.0) -> int:
    """Wait for a worker, warm the workers up; warn when they run another ridecontrol than this client."""
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        raise ConfigError("--scheduler", f"no worker joined the cluster within {timeout:g} s") from None
    mine = _version()
    versions = client.run(_warm_up)
    other = {addr: v for addr, v in versions.items() if v != mine}
    if other:
        log(f"warning: workers run other ridecontrol versions than {mine}: {other}")
    return sum(client.nthreads().values())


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
        **sweep.fingerprint(),
        "axes": sweep.axes,
        "combine": sweep.combine,
        "cases": [{"index": c.index, "id": c.id, "overrides": c.overrides} for c in cases],
    })


def _resumed(sweep: Sweep, out: Path, cases: list[Case], log) -> dict:
    """The records of ``out`` that belong to ``sweep``: case id -> record."""
    definition = out / "sweep.json"
    if definition.exists():
        try:
            stored = json.loads(definition.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise ConfigError("--resume", f"cannot read {definition}: {error}") from None
        mine = json.loads(json.dumps(sweep.fingerprint()))
        for part in ("config", "work"):
            if stored.get(part) != mine[part]:
                raise ConfigError("--resume", f"{out} holds a sweep with another {part}; its results do not "
                                              "apply. Use another --out, or --force to start afresh")
    done = {}
    for case in cases:
        path = out / "cases" / RECORD_FILE.format(case.id)
        if not path.exists():
            continue
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            log(f"warning: {path} is unreadable; running case {case.index} again")
            continue
        if record.get("id") != case.id or record.get("overrides") != case.overrides:
            log(f"warning: {path} belongs to another case; running case {case.index} again")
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
    write_text(run.out / "results.csv", text.getvalue())
    if find_spec("pyarrow") is not None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(rows) if rows else pa.table({c: pa.array([], pa.null()) for c in columns})
        for i, column in enumerate(table.schema):
            if pa.types.is_null(column.type):  # no case gave a value: still a typed column
                kind = pa.string() if column.name in ("case_id", "status", "error") else pa.float64()
                table = table.set_column(i, column.name, table.column(i).cast(kind))
        buffer = pa.BufferOutputStream()
        pq.write_table(table, buffer)
        write_bytes(run.out / "results.parquet", buffer.getvalue().to_pybytes())
    write_json(run.out / "summary.json", summary(run))
    figure = summary_figure(run)
    if figure is not None:
        save_figure(figure, run.out / "summary.png")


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
