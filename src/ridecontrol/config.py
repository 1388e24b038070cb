"""Configuration files (TOML) <-> validated parameter objects.

A configuration is a set of sections, each validated by one frozen dataclass. Which
sections exist depends on the model (``[model] kind``) and the road (``[road] kind``);
the rest are common. Loading is strict: an unknown section or key, a wrong type, a
non-finite number or a value that breaks a physical rule raises :class:`ConfigError`
naming the key.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .controllers import ControllerParams
from .estimation.params import EstimatorParams, SensorParams
from .models import MODELS
from .optimizers.base import resolve_method
from .budget import check_memory
from .guards import key_text, read_toml
from .params import Actuator, Analysis, ConfigError, Horizon, ObjectiveParams, Weights, input_box, validated
from .roads import ROADS, iso_block
from .robustness import RobustnessParams

__all__ = ["Config", "load_config", "run_memory", "check_run_memory", "resolve_paths", "file_values", "FILE_KEYS", "COMMON_SECTIONS"]

#: Sections every configuration has: name -> dataclass.
COMMON_SECTIONS: dict[str, type] = {
    "horizon": Horizon,
    "weights": Weights,
    "objective": ObjectiveParams,
    "analysis": Analysis,
    "actuator": Actuator,
    "controllers": ControllerParams,
    "robustness": RobustnessParams,
    "sensors": SensorParams,
    "estimator": EstimatorParams,
}


@dataclass(frozen=True)
class Config:
    """A complete, validated configuration. ``Config()`` is the paper's case."""

    model_kind: str = "quarter_car"
    model_params: dict = field(default_factory=dict)
    """Section name -> parameter object of the model (e.g. ``vehicle``, ``bouc_wen``)."""
    road: object = None
    initial_state: tuple[float, ...] | None = None
    sections: dict = field(default_factory=dict)
    """Common section name -> parameter object."""
    at_rest: bool = False
    """Start at rest on the road (``[initial_state] at_rest = true``): ``initial_state`` is the
    static equilibrium on the road's height at t = 0 (:func:`ridecontrol.analysis.equilibrium.rest_state`)."""

    def __post_init__(self):
        model_cls = MODELS[self.model_kind]
        params = {name: cls() for name, cls in model_cls.sections.items()} | self.model_params
        object.__setattr__(self, "model_params", params)
        if self.road is None:
            object.__setattr__(self, "road", ROADS["harmonic"]())
        if self.at_rest:
            from .analysis.equilibrium import rest_state

            if self.initial_state is not None:
                raise ConfigError("initial_state.at_rest", "fixes every state (at rest on the road); "
                                                           "give no state values with it")
            try:
                z0 = rest_state(MODELS[self.model_kind](**params), self.road)
            except ValueError as error:
                raise ConfigError("initial_state.at_rest", str(error)) from None
            object.__setattr__(self, "initial_state", tuple(float(x) for x in z0))
        elif self.initial_state is None:
            object.__setattr__(self, "initial_state", self.model().default_state())
        common = {name: cls() for name, cls in COMMON_SECTIONS.items()} | self.sections
        object.__setattr__(self, "sections", common)
        if self.t_ss >= self.horizon.T:
            raise ConfigError("analysis.t_ss", f"must be < T = {self.horizon.T} s, got {self.t_ss}")
        last = self.horizon.T - self.horizon.dt  # the window must hold a step
        if self.metrics_from > last + 1e-9 * self.horizon.dt:
            raise ConfigError("analysis.metrics_from", f"must be < T = {self.horizon.T} s (at most T - dt = "
                                                       f"{last:g} s: the window holds a step), got {self.metrics_from}")
        # weights are checked against the model's sizes here, at load time
        model = self.model()
        resolve_method(self.sections["controllers"].method, self.bounded, key="controllers.method")
        self.weights.matrices(model.n_states, model.n_inputs)
        self.sections["objective"].check_corners(len(model_cls.corners))
        if self.sections["sensors"] != SensorParams() or self.sections["controllers"].state == "estimated":
            from .estimation.sensors import Sensors  # the signals named exist on this model, the sample times fit dt

            Sensors(self.model(), self.sections["sensors"], self.horizon.dt)
        if self.sections["objective"].terms:
            from .costs import OutputCost

            OutputCost(self.model(), self.sections["objective"], self.horizon.dt)

    @property
    def horizon(self) -> Horizon:
        return self.sections["horizon"]

    @property
    def weights(self) -> Weights:
        return self.sections["weights"]

    @property
    def t_ss(self) -> float:
        """Start of the steady state [s] (``T/2`` unless configured)."""
        t_ss = self.sections["analysis"].t_ss
        return 0.5 * self.horizon.T if t_ss is None else t_ss

    @property
    def metrics_from(self) -> float:
        """Start of the window of the ride metrics and figures [s]."""
        return self.sections["analysis"].metrics_from

    @property
    def u_max(self) -> float | None:
        return self.sections["actuator"].u_max

    @property
    def bounded(self) -> bool:
        """Whether the inputs have a box: the actuator's limit, or the car's input range (an MR damper's)."""
        return input_box(self.model(), self.u_max)[1] is not None

    def model(self):
        """The configured model."""
        return MODELS[self.model_kind](**self.model_params)

    def problem(self, **overrides):
        """The configured :class:`OptimalControlProblem` (keyword arguments override)."""
        from .problem import OptimalControlProblem

        args = dict(model=self.model(), road=self.road, z0=np.array(self.initial_state),
                    horizon=self.horizon, weights=self.weights, u_max=self.u_max,
                    objective=self.sections["objective"])
        return OptimalControlProblem(**(args | overrides))

    def replace(self, **sections) -> "Config":
        """A copy with whole sections replaced by parameter objects, e.g. ``horizon=Horizon(T=1)``."""
        data = self.to_dict()
        for name, value in sections.items():
            data[name] = _section_dict(value)
        return Config.from_dict(data)

    def with_values(self, values: dict) -> "Config":
        """A copy with single keys set by dotted name, e.g. ``{"vehicle.m2": 360.0}`` (validated)."""
        data = self.to_dict()
        states = dict(zip(self.model().state_names, self.initial_state))
        for key, value in values.items():
            section, name, *sub = key.split(".")
            if sub:  # a sub-table's key, e.g. controllers.mpc.horizon
                table = data.get(section, {}).get(name)
                if not isinstance(table, dict) or len(sub) != 1 or sub[0] not in table:
                    raise ConfigError(key, "unknown key")
                data[section] = {**data[section], name: {**table, sub[0]: value}}
                continue
            if section == "initial_state":  # a state set on a start at rest: the rest state, that state changed
                if name == "at_rest":
                    data[section] = {"at_rest": value} if value is True else states
                    continue
                if "at_rest" in data[section]:
                    data[section] = dict(states)
            if section not in data or name not in data[section]:
                raise ConfigError(key, "unknown key")
            data[section] = {**data[section], name: value}
        return Config.from_dict(data)

    # --- dictionaries and TOML -------------------------------------------------------

    @classmethod
    def from_dict(cls, data: dict, folder: str | Path | None = None) -> "Config":
        """Validate a parsed TOML document; relative file paths in it are relative to ``folder``."""
        if not isinstance(data, dict):
            raise ConfigError("", "a configuration must be a table of sections")
        data = resolve_paths(data, folder) if folder is not None else dict(data)
        model = dict(_table(data.pop("model", {}), "model"))
        kind = _kind(model, "model", MODELS, "quarter_car")
        if model:
            raise ConfigError(f"model.{key_text(next(iter(model)))}", 'unknown key; [model] has "kind"')
        model_cls = MODELS[kind]
        model_params = {name: validated(section_cls, name, **_table(data.pop(name, {}), name))
                        for name, section_cls in model_cls.sections.items()}
        road = dict(_table(data.pop("road", {}), "road"))
        road = validated(ROADS[_kind(road, "road", ROADS, "harmonic")], "road", **road)
        z0, at_rest = _initial_state(_table(data.pop("initial_state", {}), "initial_state"),
                                     model_cls(**model_params))
        sections = {name: _section(section_cls, name, _table(data.pop(name, {}), name))
                    for name, section_cls in COMMON_SECTIONS.items()}
        if data:
            raise ConfigError(key_text(next(iter(data))), f"unknown section; sections are "
                                                f"{['model', *model_cls.sections, 'road', 'initial_state', *COMMON_SECTIONS]}")
        return cls(model_kind=kind, model_params=model_params, road=road, initial_state=z0, sections=sections,
                   at_rest=at_rest)

    def to_dict(self) -> dict:
        model_cls = MODELS[self.model_kind]
        data = {"model": {"kind": self.model_kind}}
        data |= {name: _section_dict(obj) for name, obj in self.model_params.items()}
        data["road"] = {"kind": self.road.kind, **_section_dict(self.road)}
        data["initial_state"] = {"at_rest": True} if self.at_rest else dict(zip(self.model().state_names,
                                                                                 self.initial_state))
        data |= {name: _section_dict(obj) for name, obj in self.sections.items()}
        return data

    def to_toml(self) -> str:
        """The configuration as commented TOML, accepted back by :func:`load_config`."""
        model = self.model()
        units = dict(zip(model.state_names, model.state_units))
        docs = {"initial_state": {name: f"initial {name} [{units[name]}]" for name in model.state_names}
                                 | {"at_rest": AT_REST_DOC}}
        objects = {**self.model_params, "road": self.road, **self.sections}
        lines = ["# ridecontrol configuration; every key is optional and defaults to the value shown.", ""]
        # file paths absolute: the file loads from any working folder, wherever it is written
        for section, values in resolve_paths(self.to_dict(), ".").items():
            owner = objects.get(section)
            subtables = owner.subtables() if hasattr(owner, "subtables") else {}
            _toml_table(lines, section, {k: v for k, v in values.items() if k not in subtables}, owner,
                        docs.get(section, {}))
            for name, settings in subtables.items():
                _toml_table(lines, f"{section}.{name}", values[name], settings, {})
        return "\n".join(lines)


def _field_doc(cls, key: str) -> str | None:
    """The docstring of field ``key``, from the class that declares it (pydantic reads attribute
    docstrings from a class's own source, so a subclass's inherited fields have none)."""
    for base in cls.__mro__:
        field = getattr(base, "__pydantic_fields__", {}).get(key)
        if field is not None and field.description:
            return field.description
    return None


def _toml_table(lines: list, header: str, values: dict, owner, docs: dict) -> None:
    """Append ``[header]`` and its keys, each with the docstring of ``owner``'s field as its comment."""
    lines.append(f"[{header}]")
    cls_fields = {f.name for f in fields(owner)} if owner is not None else set()
    for key, value in values.items():
        doc = _field_doc(type(owner), key) if key in cls_fields else docs.get(key)
        if value is None:  # optional and unset: say so, in a line that is no assignment
            lines.append(f"# {key}: {doc}" if doc else f"# {key}: not set")
            continue
        lines.append(f"{key} = {_toml_value(value)}" + (f"  # {doc}" if doc else ""))
    lines.append("")


def _section(section_cls, name: str, table: dict):
    """A section's object from its table (``from_table`` where the class has sub-tables of its own)."""
    if hasattr(section_cls, "from_table"):
        return section_cls.from_table(name, table)
    return validated(section_cls, name, **table)


def _table(value, name) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(name, "must be a table (a [section] of keys)")
    return value


def _kind(table: dict, section: str, registry: dict, default: str) -> str:
    """Pop ``kind`` from a section's table and check it names an entry of ``registry``."""
    kind = table.pop("kind", default)
    if not isinstance(kind, str) or kind not in registry:
        raise ConfigError(f"{section}.kind", f"must be one of {sorted(registry)}, got {kind!r}")
    return kind


#: What ``[initial_state] at_rest`` means, for the commented TOML.
AT_REST_DOC = ("start at rest on the road: every state the static equilibrium on the road's height at t = 0 "
               "(wheels and body lifted by h(0), velocities and hysteresis zero); no state values with it")


def _initial_state(values: dict, model) -> tuple[tuple[float, ...] | None, bool]:
    """The initial state of ``[initial_state]`` and whether it is ``at_rest`` (then the state is ``None``)."""
    names = model.state_names
    values = dict(values)
    at_rest = values.pop("at_rest", False)
    if not isinstance(at_rest, bool):
        raise ConfigError("initial_state.at_rest", f"must be true or false, got {at_rest!r}")
    if at_rest and values:
        raise ConfigError("initial_state.at_rest", f"fixes every state (at rest on the road); give no state "
                                                   f"values with it, got {[key_text(k) for k in values]}")
    for key, value in values.items():
        if key not in names:
            raise ConfigError(f"initial_state.{key_text(key)}", f"unknown key; states are {list(names)} "
                                                                 f"(or at_rest = true)")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"initial_state.{key}", "must be a finite number")
    if at_rest:
        return None, True
    return tuple(float(values.get(n, d)) for n, d in zip(names, model.default_state())), False


def _section_dict(obj) -> dict:
    if hasattr(obj, "to_table"):
        return obj.to_table()
    return {f.name: (list(v) if isinstance(v := getattr(obj, f.name), tuple) else v) for f in fields(obj)}


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):  # an inline table (an element's parameters, other objective terms, [sensors] noise)
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} as TOML")


#: Configuration keys ``(section, key)`` whose value is the path of a file that a run reads.
FILE_KEYS = (("road", "file"),)


def absolute_path(path: str, folder: str | Path = ".") -> str:
    """``path`` (relative to ``folder``) as an absolute, normalised path, symlinks kept."""
    return os.path.abspath(os.path.join(os.fspath(folder), path))


def file_values(data: dict) -> dict[str, str]:
    """Dotted key -> path, for every :data:`FILE_KEYS` entry of configuration dict ``data`` that names a file."""
    found = {}
    for section, key in FILE_KEYS:
        table = data.get(section)
        if isinstance(table, dict) and isinstance(table.get(key), str) and table[key]:
            found[f"{section}.{key}"] = table[key]
    return found


def resolve_paths(data: dict, folder: str | Path) -> dict:
    """``data`` with every file path (:data:`FILE_KEYS`) made absolute, a relative one taken relative
    to ``folder`` (the configuration's own): the configuration then means the same files from
    any working folder, and writes them so (:meth:`Config.to_toml`)."""
    data = dict(data)
    for dotted, path in file_values(data).items():
        section, key = dotted.split(".")
        data[section] = {**data[section], key: absolute_path(path, folder)}
    return data


def load_config(path: str | Path | None = None, data: dict | None = None) -> Config:
    """Read and validate a TOML configuration; ``None`` gives the paper's case. ``data``: the file
    already parsed (:func:`ridecontrol.guards.read_toml`)."""
    if path is None:
        return Config()
    return Config.from_dict(read_toml(path) if data is None else data, Path(path).parent)


def run_memory(config) -> list[tuple[str, float, str]]:
    """Estimated memory of one simulation or optimisation of ``config``: ``[(key, bytes, what)]``.

    Per time step: the states, RK4 stages and adjoint, road inputs at half steps, the
    optimisers' vectors (L-BFGS memory, CG directions) and Gauss-Newton's per-step
    Jacobians and gains, with copies for results; ISO 8608 roads add the block of sinusoids
    evaluated at once.
    """
    model = MODELS[config.model_kind]
    nz, nu, nw = len(model.state_names), len(model.input_names), len(model.road_input_names)
    n = config.horizon.n_steps
    per_step = 8 * (3 * nz * nz + 15 * nz + 4 * nw + 50 * nu)
    horizon = n * per_step
    checks = [("horizon.dt", horizon, f"a horizon of T/dt = {n} steps")]
    road = config.road
    if getattr(road, "kind", None) in ("iso8608", "iso8608_two_track"):
        n_waves = road.n_waves * (2 if road.right_track is not None else 1)  # the right track's are twice as many
        waves = 3 * 8 * iso_block(n_waves) * n_waves
        checks.append(("road.n_waves", horizon + waves, f"an ISO 8608 road of {road.n_waves} waves on {n} steps"))
    return checks


def check_run_memory(config) -> None:
    """:func:`check_memory` for every estimate of :func:`run_memory`."""
    for key, nbytes, what in run_memory(config):
        check_memory(nbytes, key, what)
