"""One case as a Dask task: build its configuration, run its work, return its record (never raise)."""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np

from ..config import Config
from ..params import ConfigError
from ..results import SimulationDiverged
from .grammar import Case
from .works import CaseFailed


def run_case(case: Case, config: dict, run: Callable, options, files: dict | None = None) -> dict:
    """Run one case; the record that :mod:`ridecontrol.commands.sweep` writes as JSON.

    Module-level so that a worker imports it once: the compiled kernels load from numba's
    on-disk cache on first use in each worker process and stay loaded for every later case.
    Never raises for a failed case: the error is in the record. ``files`` (absolute path ->
    bytes) holds the content of every file the case reads (:attr:`Sweep.contents`): they are
    read from there, never from the worker's file system.
    """
    record = {"index": case.index, "id": case.id, "overrides": case.overrides, "status": "ok", "error": None,
              "metrics": {}}
    started = time.perf_counter()
    try:
        from ..config import check_run_memory
        from ..guards import provided_files

        with provided_files(files):
            case_config = Config.from_dict(config)
            check_run_memory(case_config)
            record["metrics"] = run(case_config, options)
    except CaseFailed as error:
        record |= {"status": "failed", "error": str(error), "metrics": error.metrics}
    except ConfigError as error:  # its rule, with the quotes of file content still marked (left out below)
        record |= {"status": "failed", "error": f"{error.key}: {error.rule}" if error.key else error.rule}
    except SimulationDiverged as error:
        record |= {"status": "failed", "error": str(error)}
    except Exception as error:  # a bug or an unforeseen failure: still only this case fails
        record |= {"status": "failed", "error": f"{type(error).__name__}: {error}"}
    if record["error"] is not None:  # a case record is a result file: no quote of an input file's content
        from ..guards import for_file

        record["error"] = for_file(record["error"])
    record["metrics"] = {k: _finite_or_none(v) for k, v in record["metrics"].items()}
    record["wall_time_s"] = time.perf_counter() - started
    return record


def _finite_or_none(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    v = float(v)
    return v if math.isfinite(v) else None
