"""``ridecontrol sweep``: a scenario study, every case on Dask."""

from __future__ import annotations

import sys

from . import SUMMARIES
from ..errors import ConfigError
from .common import add_format, add_window, check_format


def register(sub) -> None:
    parser = sub.add_parser(
        "sweep", help=SUMMARIES["sweep"],
        description="Run every case of a sweep file: a base configuration varied along axes, each case "
                    "simulated or optimised. By default on a local Dask cluster of --workers processes; "
                    "with --scheduler on an existing cluster. One line per finished case on stderr; each "
                    "result is saved as it finishes (DIR/cases/<id>.json), then collected into "
                    "DIR/results.csv (and .parquet with pyarrow) and DIR/summary.png. Exit 1 when a case "
                    "failed (the others still run).")
    parser.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file")
    parser.add_argument("--out", metavar="DIR", default="out/sweep", help="output folder (default: out/sweep)")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the local cluster, 1 thread each (default: the cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on the existing Dask cluster there, e.g. tcp://127.0.0.1:8786")
    parser.add_argument("--resume", action="store_true",
                        help="keep the cases already in DIR (of this very sweep), run only the others")
    parser.add_argument("--force", action="store_true",
                        help="start afresh in a non-empty DIR: its earlier results are removed")
    parser.add_argument("--quiet", action="store_true", help="no line per finished case")
    add_window(parser)
    add_format(parser)
    parser.set_defaults(run=run)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


#: Most local worker processes a sweep starts.
MAX_WORKERS = 1024


def run(args) -> int:
    from ..guards import integer, read_toml

    check_format(args)
    if args.resume and args.force:
        raise ConfigError("--resume", "cannot be combined with --force (which starts afresh)")
    if args.workers is not None:
        integer(args.workers, "--workers", low=1, high=MAX_WORKERS)
    if args.workers is not None and args.scheduler is not None:
        raise ConfigError("--workers", "the cluster at --scheduler has its own workers; drop --workers")
    data = read_toml(args.sweep, "SWEEP")  # a bad file goes before the numerical code loads
    from ..io import OutputLock
    from ..sweeps import check_output_folder, dask_client, default_workers, load_sweep, resumed_records, run_sweep

    window = {} if args.metrics_from is None else {"analysis": {"metrics_from": args.metrics_from}}
    try:
        sweep = load_sweep(args.sweep, window, data)
    except ConfigError as error:
        if window and error.key == "analysis.metrics_from":
            raise ConfigError("--from", error.rule) from None
        raise
    out = check_output_folder(args.out, resume=args.resume, force=args.force)
    log = (lambda line: None if line.startswith("[") else _stderr(line)) if args.quiet else _stderr
    n = len(sweep.cases)
    with OutputLock(out, create_parents=True):  # a second sweep into this folder fails at once
        done = resumed_records(sweep, out, log) if args.resume and out.is_dir() else {}
        if len(done) == n:  # nothing left to run: no cluster
            _stderr(f"sweep: all {n} {sweep.work.name} cases are done; writing the table")
            result = run_sweep(sweep, out, None, resume=True, log=log, done=done, figure_format=args.figure_format)
        else:
            where = args.scheduler or f"a local cluster of {args.workers or default_workers()} worker processes"
            _stderr(f"sweep: {n - len(done)} of {n} {sweep.work.name} cases to run on {where}")
            with dask_client(args.workers, args.scheduler) as client:  # an interrupt: run_sweep says what is saved
                result = run_sweep(sweep, out, client, resume=args.resume, log=log, done=done,
                                   figure_format=args.figure_format)
    failed = result.failed
    rate = f", {result.cases_per_second:.3g} cases/s" if result.computed else ""
    print(f"{len(result.records)} cases: {len(result.records) - len(failed)} ok, {len(failed)} failed "
          f"({result.computed} run in {result.elapsed_s:.1f} s on {result.workers} workers{rate}; "
          f"{result.skipped} resumed)")
    for record in failed:
        print(f"  case {record['index']} ({record['id']}, {record['overrides']}): {record['error']}")
    files = ["results.csv", *(["results.parquet"] if (out / "results.parquet").exists() else []),
             "summary.json", *([figure] if (out / (figure := f"summary.{args.figure_format}")).exists() else []),
             "cases/"]
    print(f"wrote {args.out}/{', '.join(files)}")
    return 1 if failed else 0
