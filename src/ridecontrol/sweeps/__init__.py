"""Scenario studies: one configuration varied along axes, each case run on Dask.

One module per job:

=========  ===============================================================================
grammar    the sweep file: base configuration, axes, combination, plot (:func:`load_sweep`)
works      what each case computes (``[work] kind``): the registry :data:`WORKS`
task       one case as a Dask task (:func:`run_case`), which never raises
cluster    the Dask cluster, local or remote, with every wait bounded (:func:`dask_client`)
runner     submitting the cases, one record file per case, resume (:func:`run_sweep`)
outputs    the table (CSV, Parquet), the summary and the figure
=========  ===============================================================================

Output folder of a sweep::

    sweep.json        the sweep: base configuration, work, axes, every case's id and values
    cases/<id>.json   one record per finished case, written atomically as soon as it finishes
    results.csv       every case in case order: index, case_id, the axes, status, error, metrics
    results.parquet   the same table, when pyarrow is installed
    summary.json      counts, failed cases with their messages, timing
    summary.png       the plotted metric against the first one or two axes
"""

from .cluster import dask_client, default_workers, probe_scheduler
from .grammar import Case, Sweep, apply_overrides, case_id, load_sweep, parse_sweep
from .outputs import summary, table_columns, timing_columns, write_outputs
from .runner import SweepRun, check_output_folder, resumed_records, run_sweep
from .task import run_case
from .works import WORKS, CaseFailed, Work, register_work

__all__ = ["load_sweep", "parse_sweep", "Sweep", "Case", "case_id", "apply_overrides", "Work", "WORKS",
           "register_work", "CaseFailed", "run_case", "dask_client", "default_workers", "probe_scheduler",
           "run_sweep", "SweepRun", "check_output_folder", "resumed_records", "write_outputs", "summary",
           "table_columns", "timing_columns"]
