"""Scenario studies: one configuration varied along axes, each case run on Dask.

A sweep file (TOML) says what to vary and what to compute for every case::

    base = "car.toml"              # optional: a configuration file, relative to this file

    [config.horizon]               # optional: configuration sections, merged over ``base``
    T = 0.5

    [work]                         # what each case computes: "simulate" (default), "optimize", "compare"
    kind = "optimize"
    method = "gn"

    [axes]                         # configuration keys by dotted name, in this order
    "vehicle.m2" = [250.0, 300.0, 350.0]                            # a list of values
    "vehicle.k2" = { start = 8e3, stop = 16e3, num = 5 }            # a range (log = true: geometric)
    "road.amplitudes.0" = { random = "uniform", low = 0.05, high = 0.15, num = 4, seed = 1 }

    [plot]                         # optional: the metric of the summary figure (default: the work's main one)
    metric = "reduction_x2_percent"

and, at the top, ``combine = "grid"`` (every combination, the default) or ``combine = "zip"``
(the i-th value of every axis together: Monte Carlo samples).

A key ``section.name.I`` sets entry ``I`` of a list-valued key (``road.amplitudes.0`` is H1).
Each case is the base configuration with one value per axis; its id is a hash of those
values (:func:`case_id`), so the same case keeps its id when axes are extended; its record
is bound to the rest (base configuration, work, results format) by the sweep's fingerprint
(:attr:`Sweep.fingerprint_hash`). A case whose
configuration is invalid, whose simulation diverges or whose optimisation does not converge
is a failed case with a message, never a crash of the sweep.

Work types live in the registry :data:`WORKS`; a new one is a :class:`Work` passed to
:func:`register_work` when its module is imported (import that module at the end of this
one so that sweep files can name it). Its ``run`` function is module-level (Dask ships it
by reference) and either returns the case's metrics or raises :class:`CaseFailed`.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..guards import read_toml
from ..config import (COMMON_SECTIONS, FILE_KEYS, Config, _table, absolute_path, file_values,
                      resolve_paths)
from ..models import MODELS
from ..optimizers.base import SolverOptions, resolve_method
from ..params import ConfigError, validated
from ..guards import key_text
from .works import Work, WORKS


#: Version of the case records and ``sweep.json``: records of another version are not resumed.
RESULTS_FORMAT = 3

#: Largest number of cases of a sweep (besides the memory budget).
MAX_CASES = 1_000_000
#: Memory a sweep keeps per case on the client (the case, its record, its table row) [bytes], an estimate.
BYTES_PER_CASE = 4096


def case_id(overrides: dict) -> str:
    """A stable id of a case: 12 hex digits of the SHA-256 of its canonical JSON."""
    text = json.dumps(overrides, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@dataclass(frozen=True)
class Case:
    """One case: its position in the sweep, id, and the value of every axis."""

    index: int
    id: str
    overrides: dict


@dataclass(frozen=True)
class Sweep:
    """A validated sweep description; build it with :func:`load_sweep` or :func:`parse_sweep`.

    Attributes
    ----------
    base : dict
        The base configuration as given (partial tables), before the axes are applied.
    config : Config
        The validated base configuration.
    work : Work
    options : object
        Validated ``[work]`` options of ``work``.
    axes : dict
        Dotted key -> list of values, in the order of the file.
    combine : {"grid", "zip"}
    plot_metric : str
    """

    base: dict
    config: Config
    work: Work
    options: Any
    axes: dict
    combine: str = "grid"
    plot_metric: str = ""
    folder: str = "."
    """The sweep file's folder: relative file paths in the axes are relative to it."""

    @cached_property
    def metrics(self) -> tuple[str, ...]:
        """Table columns of the work for this sweep's model."""
        return self.work.columns(MODELS[self.config.model_kind])

    @cached_property
    def units(self) -> dict:
        return self.work.units_for(self.config.model())  # the configured car: its input's unit

    @cached_property
    def cases(self) -> list[Case]:
        keys = list(self.axes)
        rows = (itertools.product(*self.axes.values()) if self.combine == "grid"
                else zip(*self.axes.values()))
        cases = []
        for index, values in enumerate(rows):
            overrides = dict(zip(keys, values))
            cases.append(Case(index, case_id(overrides), overrides))
        return cases

    def case_config(self, case: Case) -> dict:
        """The configuration of ``case`` as a dict for :meth:`Config.from_dict` (not validated); its file
        paths absolute (an axis value relative to the sweep file's folder)."""
        return resolve_paths(apply_overrides(self.base, self._full, case.overrides), self.folder)

    @cached_property
    def _full(self) -> dict:
        return self.config.to_dict()

    def case_files(self, case: Case) -> dict[str, str]:
        """Dotted key -> absolute path of every file that ``case`` reads (:data:`ridecontrol.config.FILE_KEYS`)."""
        return file_values(self.case_config(case))

    @cached_property
    def contents(self) -> dict[str, bytes]:
        """Absolute path -> content of every file a case reads, each read once when the sweep is loaded.

        The cases get these bytes, not the paths (:func:`ridecontrol.sweeps.task.run_case`): a worker
        on another machine needs no shared file system, and every case reads what was hashed.
        """
        from ..budget import check_memory
        from ..guards import read_input_bytes

        found = {}
        for dotted, path in file_values(self.config.to_dict()).items():  # the base's: validated already
            if dotted not in self.axes:
                found[path] = read_input_bytes(path, dotted)
        for dotted, values in self.axes.items():
            if dotted not in _FILE_KEYS:
                continue
            for i, value in enumerate(values):
                if isinstance(value, str) and value:
                    path = absolute_path(value, self.folder)
                    if path not in found:
                        found[path] = read_input_bytes(path, f"axes.{key_text(dotted)}.values[{i}]")
                        check_memory(sum(map(len, found.values())), f"axes.{key_text(dotted)}",
                                     f"the {len(found)} files of the sweep")
        return found

    @cached_property
    def _hashes(self) -> dict[str, str]:
        return {path: hashlib.sha256(data).hexdigest() for path, data in self.contents.items()}

    def case_file_hashes(self, case: Case) -> dict[str, str]:
        """Dotted key -> SHA-256 of the content of each file ``case`` reads (stored in its record)."""
        return {dotted: self._hashes[path] for dotted, path in self.case_files(case).items() if path in self._hashes}

    def fingerprint(self) -> dict:
        """What fixes the result of a case beyond its overrides: the base, the work, the results format.

        Files enter by content, never by path: a file key of the base configuration is replaced by
        the SHA-256 of the file under ``files`` (an edited profile is another sweep, one moved or
        reached from another working folder is the same). Files named by an axis are hashed per
        case, into each record (:meth:`case_file_hashes`).
        """
        config = self.config.to_dict()
        files = {}
        for dotted, path in file_values(config).items():
            section, key = dotted.split(".")
            config[section] = {**config[section], key: f"<content: files.{dotted}>"}
            if dotted not in self.axes:
                files[dotted] = self._hashes[path]
        return {"config": config, "work": {"kind": self.work.name, **_options_dict(self.options)},
                "format": RESULTS_FORMAT, "files": files}

    @cached_property
    def fingerprint_hash(self) -> str:
        """SHA-256 (hex) of :meth:`fingerprint`: stored in ``sweep.json`` and in every case record."""
        text = json.dumps(self.fingerprint(), sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode()).hexdigest()


def _options_dict(options) -> dict:
    return {name: getattr(options, name) for name in type(options).__dataclass_fields__}


def apply_overrides(base: dict, full: dict, overrides: dict) -> dict:
    """``base`` with every ``section.key[.index]`` (or ``section.table.key``, e.g.
    ``controllers.mpc.horizon``) of ``overrides`` set; ``full`` supplies defaults of lists and tables."""
    data = copy.deepcopy(base)
    for key, value in overrides.items():
        section, name, *index = key.split(".")
        table = data.setdefault(section, {})
        if index and not index[0].isdigit():  # a key of a sub-table
            table[name] = {**full.get(section, {}).get(name, {}), **table.get(name, {}), index[0]: value}
            continue
        if index:
            values = list(table.get(name, full[section][name]))
            values[int(index[0])] = value
            value = values
        table[name] = value
    return data


_SWEEP_KEYS = ("base", "config", "work", "axes", "combine", "plot")
#: A table with one of these keys describes an axis; any other table nests dotted keys.
_SPEC_MARKERS = {"values", "start", "stop", "random"}


def load_sweep(path, config: dict | None = None, data: dict | None = None) -> Sweep:
    """Read and validate a sweep file (``base`` is relative to its folder).

    ``config``: configuration tables merged over the file's ``[config]`` (e.g. the command
    line's ``{"analysis": {"metrics_from": 1.0}}``).
    """
    path = Path(path)
    data = read_toml(path, "SWEEP") if data is None else dict(data)  # data: the file already parsed
    for section, table in (config or {}).items():
        inline = _table(data.get("config", {}), "config")
        data["config"] = {**inline, section: {**_table(inline.get(section, {}), f"config.{section}"), **table}}
    return parse_sweep(data, path.parent)


def parse_sweep(data: dict, folder: str | Path = ".") -> Sweep:
    """Validate a parsed sweep document; every error names the offending key."""
    data = dict(data)
    for key in data:
        if key not in _SWEEP_KEYS:
                raise ConfigError(key_text(key), f"unknown key; a sweep file has {list(_SWEEP_KEYS)}")
    base = _base(data.get("base"), Path(folder))
    inline = resolve_paths(_table(data.get("config", {}), "config"), folder)  # files relative to the sweep file
    for section, table in inline.items():
        if not isinstance(table, dict):
            raise ConfigError(f"config.{section}", "must be a table of configuration keys")
        base[section] = {**_table(base.get(section, {}), section), **table}
    try:
        config = Config.from_dict(base)
    except ConfigError as error:
        raise ConfigError(error.key, f"{error.rule} (in the base configuration of the sweep)") from None
    from ..config import check_run_memory

    check_run_memory(config)
    work_table = dict(_table(data.get("work", {}), "work"))
    kind = work_table.pop("kind", "simulate")
    if kind not in WORKS:
        raise ConfigError("work.kind", f"must be one of {sorted(WORKS)}, got {kind!r}")
    work = WORKS[kind]
    _known_options(kind, work, work_table)
    options = validated(work.options, "work", **work_table)
    if isinstance(options, SolverOptions):
        resolve_method(options.method, config.bounded, key="work.method")
    combine = data.get("combine", "grid")
    if combine not in ("grid", "zip"):
        raise ConfigError("combine", f'must be "grid" or "zip", got {combine!r}')
    axes = _axes(_table(data.get("axes"), "axes") if "axes" in data else {}, config.to_dict(), combine)
    if not axes:
        raise ConfigError("axes", 'at least one axis is required, e.g. "vehicle.m2" = [250.0, 300.0]')
    if combine == "zip" and len({len(v) for v in axes.values()}) > 1:
        lengths = {k: len(v) for k, v in axes.items()}
        raise ConfigError("combine", f'"zip" needs axes of equal length, got {lengths}')
    _check_size(axes, combine)
    plot = dict(_table(data.get("plot", {}), "plot"))
    model_cls = MODELS[config.model_kind]
    metric = plot.pop("metric", work.main_for(model_cls))
    if plot:
        raise ConfigError(f"plot.{key_text(next(iter(plot)))}", 'unknown key; [plot] has "metric"')
    metrics = work.columns(model_cls)
    if metric not in metrics:
        raise ConfigError("plot.metric", f"must be a metric of {kind!r}: {list(metrics)}, got {metric!r}")
    for i, other in enumerate(axes.get("model.kind", ())):  # one table: every model must fill its columns
        if not isinstance(other, str) or other not in MODELS:
            raise ConfigError(f'axes."model.kind".values[{i}]', f"must be one of {sorted(MODELS)}, got {other!r}")
        if work.columns(MODELS[other]) != metrics:
            raise ConfigError(f'axes."model.kind".values[{i}]',
                              f"{other!r} has other {kind!r} metrics than {config.model_kind!r}; sweep models "
                              'together with kind = "compare", or run one sweep per model')
    sweep = Sweep(base=base, config=config, work=work, options=options, axes=axes, combine=combine,
                  plot_metric=metric, folder=absolute_path(".", folder))
    sweep.contents  # every file a case reads, read now: a bad one is an error before anything runs
    return sweep


#: Dotted configuration keys that name files (:data:`ridecontrol.config.FILE_KEYS`).
_FILE_KEYS = {f"{section}.{key}" for section, key in FILE_KEYS}


def _option_names(work: Work) -> list[str]:
    return list(getattr(work.options, "__dataclass_fields__", {}))


def _known_options(kind: str, work: Work, table: dict) -> None:
    """An unknown ``[work]`` key: name the work types that take it, and the keys this one takes."""
    for key in table:
        mine = _option_names(work)
        if key in mine:
            continue
        takes = f"kind = {kind!r} takes " + (", ".join(mine) if mine else "no other keys")
        others = [name for name, w in WORKS.items() if name != kind and key in _option_names(w)]
        where = (f"; {key} is an option of kind = " + " and ".join(repr(o) for o in others)) if others else ""
        raise ConfigError(f"work.{key_text(key)}", f"unknown key for this work type ({takes}){where}")


def _spec_length(spec) -> int | None:
    """The number of values an axis spec gives, read without building them (``None``: malformed)."""
    if isinstance(spec, list):
        return len(spec)
    if isinstance(spec, dict):
        values = spec.get("values", spec.get("num"))
        if isinstance(values, list):
            return len(values)
        if isinstance(values, int) and not isinstance(values, bool):
            return values
    return None


def _check_size(axes: dict, combine: str) -> None:
    """Refuse at once a sweep whose cases do not fit (before any case or axis value is built);
    ``axes``: key -> its values, or their number."""
    from ..budget import check_memory

    lengths = [v if isinstance(v, int) else len(v) for v in axes.values()]
    if combine == "zip" and len(set(lengths)) > 1:
        raise ConfigError("combine", f'"zip" needs axes of equal length, got {dict(zip(axes, lengths))}')
    n = math.prod(lengths) if combine == "grid" else (lengths[0] if lengths else 0)
    if n > MAX_CASES:
        raise ConfigError("axes", f"{n:.4g} cases ({' x '.join(map(str, lengths))}) is more than the "
                                  f"{MAX_CASES:.0e} a sweep may have")
    values = 64 * sum(lengths)  # the axis values themselves, as Python objects
    shape = " x ".join(map(str, lengths)) if combine == "grid" else f"{len(lengths)} zipped axes of {n} values"
    check_memory(n * BYTES_PER_CASE + values, "axes", f"a sweep of {n} cases ({shape})")


def _base(path, folder: Path) -> dict:
    if path is None:
        return {}
    if not isinstance(path, str):
        raise ConfigError("base", "must be the path of a configuration file (a string)")
    file = folder / path
    return resolve_paths(read_toml(file, "base"), file.parent)  # its files relative to itself


def _flatten(table: dict, prefix: str = "") -> dict:
    """Axis specs by dotted key; ``vehicle.m2 = [...]`` unquoted arrives as nested tables."""
    flat = {}
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict) and not (_SPEC_MARKERS & set(value)):
            flat |= _flatten(value, name)
        else:
            flat[name] = value
    return flat


def _axes(table: dict, full: dict, combine: str = "grid") -> dict:
    swept_kinds = {key.split(".")[0] for key in _flatten(table) if key in ("model.kind", "road.kind")}
    lengths = {key: _spec_length(spec) for key, spec in _flatten(table).items()}
    if lengths and all(isinstance(n, int) and 1 <= n <= MAX_CASES for n in lengths.values()):  # else: by axis
        _check_size(lengths, combine)  # the size of the sweep, before any value is built or checked
    axes = {}
    for key, spec in _flatten(table).items():
        where = f"axes.{key_text(key)}"
        base_value = _check_key(key, full, where, swept_kinds)
        values = _axis_values(spec, where, base_value)
        values = [_resolve(v, base_value, f"{where}.values[{i}]") for i, v in enumerate(values)]
        seen = set()
        for i, v in enumerate(values):
            text = json.dumps(v, sort_keys=True)
            if text in seen:
                raise ConfigError(f"{where}.values[{i}]", f"repeats the value {v!r}: every case must be distinct")
            seen.add(text)
        axes[key] = values
    return axes


_MISSING = object()


def _check_key(key: str, full: dict, where: str, swept_kinds: set) -> object:
    """The base value of ``key``; errors for a key that no configuration has."""
    parts = key.split(".")
    if len(parts) not in (2, 3) or not all(parts):
        raise ConfigError(where, 'must be "section.key", "section.key.INDEX" or "section.table.key", e.g. "vehicle.m2"')
    section, name = parts[0], parts[1]
    if section not in full:
        raise ConfigError(where, f"unknown section {section!r}; sections are {list(full)}")
    if name not in full[section]:
        free = section == "road" and "road" in swept_kinds or (
            "model" in swept_kinds and section not in ("road", "model", *COMMON_SECTIONS))
        if free and len(parts) == 2:
            return _MISSING  # checked per case: the key depends on the swept kind
        raise ConfigError(where, f"unknown key {name!r} of [{section}]; keys are {list(full[section])}")
    value = full[section][name]
    if len(parts) == 3 and isinstance(value, dict):  # a key of a sub-table: controllers.mpc.horizon
        if parts[2] not in value:
            raise ConfigError(where, f"unknown key {parts[2]!r} of [{section}.{name}]; keys are {list(value)}")
        return value[parts[2]]
    if len(parts) == 3:
        if not isinstance(value, list):
            raise ConfigError(where, f"{section}.{name} is not a list; sweep it as \"{section}.{name}\"")
        if not parts[2].isdigit() or int(parts[2]) >= len(value):
            raise ConfigError(where, f"index must be 0..{len(value) - 1} ({section}.{name} = {value})")
        value = value[int(parts[2])]
    return value


def _axis_values(spec, where: str, base_value) -> list:
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, dict):
        raise ConfigError(where, "must be a list of values, a range {start, stop, num} or "
                                 "random samples {random, low, high, num, seed}")
    spec = dict(spec)
    if "values" in spec:
        values = spec.pop("values")
        _no_more(spec, where)
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.values", "must be a non-empty list")
        return values
    numeric = base_value is _MISSING or base_value is None or _is_number(base_value)
    if not numeric:
        raise ConfigError(where, f"ranges and random samples need a numeric key; the base value is {base_value!r}")
    log = spec.pop("log", False)
    if not isinstance(log, bool):
        raise ConfigError(f"{where}.log", "must be true or false")
    num = spec.pop("num", None)
    if not isinstance(num, int) or isinstance(num, bool) or num < 1:
        raise ConfigError(f"{where}.num", f"must be an integer >= 1, got {num!r}")
    if num > MAX_CASES:
        raise ConfigError(f"{where}.num", f"must be at most {MAX_CASES:.0e} (the cases a sweep may have), got {num}")
    if "random" in spec:
        kind = spec.pop("random")
        if kind not in ("uniform", "loguniform"):
            raise ConfigError(f"{where}.random", f'must be "uniform" or "loguniform", got {kind!r}')
        low, high = (_number(spec.pop(k, None), f"{where}.{k}") for k in ("low", "high"))
        seed = spec.pop("seed", None)
        from ..params import MAX_SEED

        if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= MAX_SEED:
            raise ConfigError(f"{where}.seed", f"must be an integer from 0 to {MAX_SEED} (samples are reproducible), "
                                               f"got {seed if isinstance(seed, int) and abs(seed) < 10**30 else 'another value'}")
        _no_more(spec, where)
        if not low < high:
            raise ConfigError(f"{where}.high", f"must be > low = {low}, got {high}")
        if kind == "loguniform" and low <= 0:
            raise ConfigError(f"{where}.low", f"must be > 0 for loguniform, got {low}")
        rng = np.random.default_rng(seed)
        samples = (np.exp(rng.uniform(np.log(low), np.log(high), num)) if kind == "loguniform"
                   else rng.uniform(low, high, num))
        return [_tidy(v) for v in samples]
    start, stop = (_number(spec.pop(k, None), f"{where}.{k}") for k in ("start", "stop"))
    _no_more(spec, where)
    if log and not (start > 0 and stop > 0):
        raise ConfigError(f"{where}.start", "a log range needs start > 0 and stop > 0")
    if num > 1 and start == stop:
        raise ConfigError(f"{where}.stop", f"must differ from start = {start} when num > 1")
    values = np.geomspace(start, stop, num) if log else np.linspace(start, stop, num)
    return [_tidy(v) for v in values]


def _no_more(spec: dict, where: str) -> None:
    if spec:
        raise ConfigError(f"{where}.{key_text(next(iter(spec)))}",
                          "unknown key; an axis is {values}, {start, stop, num, log} or "
                          "{random, low, high, num, seed}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v, where: str) -> float:
    if not _is_number(v) or not math.isfinite(v):
        raise ConfigError(where, f"must be a finite number, got {v!r}")
    return float(v)


def _tidy(v) -> float:
    """12 significant digits: ``linspace`` noise (0.30000000000000004) out of tables and ids."""
    return float(f"{float(v):.12g}")


def _resolve(value, base_value, where: str):
    """``value`` as the configuration will hold it (ints become floats where the base is a float)."""
    if isinstance(value, dict) or not isinstance(value, (int, float, str, bool, list)):
        raise ConfigError(where, f"must be a number, string, boolean or list, got {type(value).__name__}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(where, "must be finite")
    if isinstance(base_value, list):
        if not isinstance(value, list):
            raise ConfigError(where, f"must be a list like the base value {base_value}; "
                                     f"to sweep one entry use an axis key ending in .INDEX")
        return [_resolve(v, base_value[0] if base_value else None, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, list):
        return [_resolve(v, None, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(base_value, float) and _is_number(value):
        return float(value)
    return value
