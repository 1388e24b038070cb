"""Measured records: a CSV of time, known inputs and measured signals, read strictly.

A record is a CSV file with a header line naming its columns, SI units throughout:

``t`` [s]
    sample times, strictly increasing and uniformly spaced (to 1e-6 of a step);
the model's inputs (``u`` [N] for the quarter-car and the benchmark; ``u_front``, ``u_rear``)
    the known actuator or applied force, held from one sample to the next (the control
    convention of docs/method.md, section 4); a missing input column means zero force;
the model's road inputs (``h`` [m], ``hdot`` [m/s]; half-car ``hf``, ``hfdot``, ``hr``, ``hrdot``)
    the road under each wheel; a rate column may be left out, it is then the derivative of a
    cubic spline through its elevation; between samples the road is the cubic Hermite
    interpolant of elevation and rate;
measured signals
    any state of the model (``x1``, ``x2``, ``v1``, ``v2``, ``s`` ...; units of
    ``ridecontrol config``'s ``[initial_state]``) or declared output (quarter-car:
    ``deflection`` [m], ``deflection_rate`` [m/s], ``body_acceleration``,
    ``wheel_acceleration`` [m/s^2]; benchmark: ``body_acceleration``, the mass's [m/s^2]).

Anything else is an error naming the column; so is a non-finite value (naming its line), a
value beyond :data:`MAX_VALUE` in magnitude (no measurement in SI units is that large: other
units, or a corrupt sample), time that does not increase, and a record with fewer samples than
:data:`MIN_SAMPLES`.

Units: a sidecar ``<name>.units.json`` beside the record (``{"columns": {"t": "ms", "x1": "mm"}}``,
the file ridecontrol writes beside every CSV) is honoured: a column in a multiple of its SI unit
(:data:`UNIT_SCALES`: mm, cm, ms, kN, g, ...) is converted, any other unit is refused by name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io import read_csv, write_csv
from ..errors import ConfigError

__all__ = ["Record", "read_record", "write_record", "MIN_SAMPLES", "simulation_inputs"]

#: Fewest samples a record may have.
MIN_SAMPLES = 10

#: Largest magnitude of a record's value (SI units), time included.
MAX_VALUE = 1e12

#: Units a record's sidecar may give: unit -> (its SI unit, the factor to it).
UNIT_SCALES = {
    "s": ("s", 1.0), "ms": ("s", 1e-3), "us": ("s", 1e-6),
    "m": ("m", 1.0), "mm": ("m", 1e-3), "cm": ("m", 1e-2), "um": ("m", 1e-6), "km": ("m", 1e3),
    "m/s": ("m/s", 1.0), "mm/s": ("m/s", 1e-3), "cm/s": ("m/s", 1e-2), "km/h": ("m/s", 1 / 3.6),
    "m/s^2": ("m/s^2", 1.0), "m/s**2": ("m/s^2", 1.0), "mm/s^2": ("m/s^2", 1e-3), "mm/s**2": ("m/s^2", 1e-3),
    "g": ("m/s^2", 9.80665),
    "N": ("N", 1.0), "kN": ("N", 1e3), "mN": ("N", 1e-3),
    "-": ("-", 1.0),
}

_UNIFORM_RTOL = 1e-6


@dataclass(frozen=True, eq=False)
class Record:
    """A record: sample times, known inputs and measured signals.

    Attributes
    ----------
    t : shape (n,), sample times [s], uniformly spaced
    u : shape (n, nu), the model's inputs at the samples (held to the next sample)
    road : name -> shape (n,), the road inputs given (a rate may be missing)
    signals : name -> shape (n,), measured states or outputs
    """

    t: np.ndarray
    u: np.ndarray
    road: dict = field(default_factory=dict)
    signals: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.t)

    @property
    def dt(self) -> float:
        """Sample interval [s]."""
        return float((self.t[-1] - self.t[0]) / (self.n - 1))

    def columns(self, model) -> tuple[list[str], np.ndarray]:
        """Header and rows (n, columns) for a CSV file."""
        names = ["t", *model.input_names, *self.road, *self.signals]
        data = np.column_stack([self.t, self.u, *self.road.values(), *self.signals.values()])
        return names, data


def check_record(model, columns: dict[str, np.ndarray], source: str = "record") -> Record:
    """A :class:`Record` of ``model`` from named columns; :class:`ConfigError` naming column and row."""
    from ..guards import quote_content

    if "t" not in columns:
        raise ConfigError("record", f"{source} has no column t (time [s]); its columns are "
                                    f"{quote_content(','.join(columns))}")
    measurable = model.record_signals()
    known = {"t", *model.input_names, *model.road_input_names, *measurable}
    for name in columns:
        if name not in known:
            raise ConfigError("record", f"column {quote_content(name)} of {source} is not a signal of {model.name}: the "
                                        f"columns may be t, inputs {list(model.input_names)}, road inputs "
                                        f"{list(model.road_input_names)} and measured signals {list(measurable)}")
    for name, values in columns.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ConfigError("record", f"column {name!r} of {source}, line {bad[0] + 2} (sample {bad[0]}): "
                                        f"{values[bad[0]]} is not a finite number")
        bad = np.flatnonzero(np.abs(values) > MAX_VALUE)
        if bad.size:
            raise ConfigError("record", f"column {name!r} of {source}, line {bad[0] + 2} (sample {bad[0]}): "
                                        f"{values[bad[0]]:g} is beyond {MAX_VALUE:g} in magnitude, which no "
                                        f"measurement in SI units reaches; check the sample and the units")
    t = np.asarray(columns["t"], dtype=float)
    if t.size < MIN_SAMPLES:
        raise ConfigError("record", f"{source} has {t.size} samples; at least {MIN_SAMPLES} are needed")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        what = "repeats" if steps[bad[0]] == 0 else "goes back to"
        raise ConfigError("record", f"column 't' of {source}, line {bad[0] + 3} (sample {bad[0] + 1}): time {what} "
                                    f"{t[bad[0] + 1]!r} after {t[bad[0]]!r}; t must increase strictly")
    dt = (t[-1] - t[0]) / (t.size - 1)
    bad = np.flatnonzero(np.abs(steps - dt) > _UNIFORM_RTOL * dt)
    if bad.size:
        raise ConfigError("record", f"column 't' of {source}, line {bad[0] + 3} (sample {bad[0] + 1}): the step "
                                    f"{steps[bad[0]]!r} s differs from the mean step {dt!r} s; samples must be "
                                    "uniformly spaced")
    road_names = model.road_input_names
    for name in road_names:
        if name not in columns and not _derived_rate(name, road_names, columns):
            raise ConfigError("record", f"{source} has no column {name!r}: {model.name} needs the road inputs "
                                        f"{list(road_names)} (a rate column may be left out with its elevation given)")
    signals = {n: np.asarray(v, dtype=float) for n, v in columns.items() if n in measurable}
    if not signals:
        raise ConfigError("record", f"{source} has no measured signal; give at least one of {list(measurable)}")
    u = np.column_stack([np.asarray(columns.get(n, np.zeros(t.size)), dtype=float) for n in model.input_names]) \
        if model.input_names else np.zeros((t.size, 0))
    road = {n: np.asarray(columns[n], dtype=float) for n in road_names if n in columns}
    return Record(t=t, u=u, road=road, signals=signals)


def _derived_rate(name: str, road_names, columns) -> bool:
    """Whether ``name`` is a rate (``<elevation>dot``) whose elevation column is given."""
    return name.endswith("dot") and name[:-3] in road_names and name[:-3] in columns


def read_record(path, model, key: str = "record", columns: dict | None = None) -> Record:
    """Read and check a record CSV for ``model`` (guarded reading: :func:`ridecontrol.io.read_csv`),
    in SI units (a sidecar ``<name>.units.json`` converts, see the module docstring).
    ``columns``: the file already read by :func:`read_record_columns`."""
    if columns is None:
        columns = read_record_columns(path, key)
    try:
        columns = to_si(model, columns, record_units(path, key), str(path))
        return check_record(model, columns, source=str(path))
    except ConfigError as error:
        raise ConfigError(key, error.rule) from None


def read_record_columns(path, key: str = "record") -> dict:
    """The columns of a record file and the check of its sidecar's syntax (light: no model needed)."""
    columns = read_csv(path, key=key)
    record_units(path, key)
    return columns


def record_units(path, key: str = "record") -> dict:
    """Column -> unit from the sidecar ``<name>.units.json`` beside ``path`` (``{}`` when there is none)."""
    import json

    from ..io import units_path
    from ..guards import read_input_text, shown

    sidecar = units_path(path)
    if not (sidecar.exists() or sidecar.is_symlink()):
        return {}
    text = read_input_text(sidecar, key, limit=1 << 20)
    try:
        data = json.loads(text)
    except ValueError as error:
        raise ConfigError(key, f"{sidecar} is not valid JSON ({error.msg}, line {error.lineno})") from None
    units = data.get("columns") if isinstance(data, dict) else None
    if not isinstance(units, dict) or not all(isinstance(u, str) for u in units.values()):
        raise ConfigError(key, f'{sidecar} must be {{"columns": {{"<column>": "<unit>", ...}}}}')
    return {str(k): u.strip() for k, u in units.items()}


def to_si(model, columns: dict, units: dict, source: str) -> dict:
    """``columns`` converted to SI from ``units`` (column -> unit); a unit of another quantity is refused."""
    from ..guards import shown

    out = dict(columns)
    for name, unit in units.items():
        if name not in columns:
            continue
        expected = "s" if name == "t" else model.unit(name)
        if unit in ("", "unknown", expected):  # not stated, or SI already
            continue
        if unit not in UNIT_SCALES:
            raise ConfigError("record", f"the units sidecar of {source} gives column {shown(name, 40)} in "
                                        f"{shown(unit, 20)}, which ridecontrol does not convert; give it in "
                                        f"{expected} or one of {', '.join(UNIT_SCALES)}")
        si, factor = UNIT_SCALES[unit]
        if si == expected:
            if factor != 1.0:
                out[name] = np.asarray(columns[name], dtype=float) * factor
            continue
        raise ConfigError("record", f"the units sidecar of {source} gives column {shown(name, 40)} in "
                                    f"{shown(unit, 20)}; it is measured in {expected} (or a multiple of it)")
    return out


def write_record(path, model, record: Record) -> Path:
    """Write ``record`` as CSV with its units sidecar."""
    header, data = record.columns(model)
    units = {n: model.unit(n) for n in header if model.unit(n) != "-"}
    return write_csv(path, header, data, units | {"t": "s"})


def simulation_inputs(model, record: Record, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """The control ``U`` (N+1, nu) and road inputs ``W`` (2N+1, nw) on the simulation grid.

    The grid has ``substeps`` RK4 steps per sample interval, ``N = (n - 1) substeps``. Each
    input is held over its sample interval; the road is the cubic Hermite interpolant of the
    given elevations and rates (a missing rate from a not-a-knot cubic spline of its
    elevation), evaluated at every half step.
    """
    from scipy.interpolate import CubicHermiteSpline, CubicSpline

    n_steps = (record.n - 1) * substeps
    U = np.ascontiguousarray(np.repeat(record.u, substeps, axis=0)[: n_steps + 1])
    half = record.t[0] + (record.t[-1] - record.t[0]) * np.arange(2 * n_steps + 1) / (2 * n_steps)
    names = model.road_input_names
    W = np.empty((half.size, len(names)))
    for j, name in enumerate(names):
        if name.endswith("dot") and name[:-3] in names:
            continue  # filled with its elevation
        h = record.road[name]
        rate = name + "dot"
        if rate in names and rate in record.road:
            spline = CubicHermiteSpline(record.t, h, record.road[rate])
        else:
            spline = CubicSpline(record.t, h)
        W[:, j] = spline(half)
        if rate in names:
            W[:, names.index(rate)] = spline(half, 1)
    return U, np.ascontiguousarray(W)
