"""Work types: what a sweep computes for every case (``[work] kind``), in the registry :data:`WORKS`.

A new work type is a :class:`Work` passed to :func:`register_work` when its module is imported.
Its ``run`` function is module-level (Dask ships it by reference) and either returns the
case's metrics or raises :class:`CaseFailed`; its columns may depend on the model (one
amplitude per response signal of the model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from pydantic.dataclasses import dataclass as pydantic_dataclass

from ..config import Config
from ..errors import CaseFailed
from ..interrupts import raise_if_interrupted
from ..optimizers.base import SolverOptions
from ..params import STRICT
from ..registry import Registry




@dataclass(frozen=True)
class Work:
    """A kind of work done for every case of a sweep.

    Attributes
    ----------
    name : str
        ``[work] kind`` in sweep files.
    options : type
        Frozen (pydantic) dataclass of the other ``[work]`` keys, validated strictly.
    run : callable
        ``run(config: Config, options) -> dict`` of metrics (numbers or bools); raises
        :class:`CaseFailed`, :class:`ConfigError` or :class:`SimulationDiverged` for a failed
        case. Must be a module-level function so that Dask workers can import it.
    metrics : tuple of str, or callable
        Table columns, in order; or ``metrics(model_cls) -> tuple`` where they depend on the
        model (e.g. one amplitude per response signal).
    main_metric : str, or callable
        Plotted in the summary figure unless ``[plot] metric`` says otherwise (or
        ``main_metric(model_cls)``).
    timing : tuple of str
        Metrics that measure time: they vary between runs, so determinism checks skip them.
    units : dict, or callable
        Metric -> unit, for axis labels and ``results.units.json``; or ``units(model) -> dict``,
        ``model`` the case's configured model (whose input may be a voltage, not a force).
    """

    name: str
    options: type
    run: Callable[[Config, Any], dict]
    metrics: tuple[str, ...] | Callable[[type], tuple[str, ...]]
    main_metric: str | Callable[[type], str]
    timing: tuple[str, ...] = ()
    units: dict | Callable[[Any], dict] = field(default_factory=dict)

    def columns(self, model_cls) -> tuple[str, ...]:
        """The table columns for cases of ``model_cls``."""
        return self.metrics(model_cls) if callable(self.metrics) else self.metrics

    def main_for(self, model_cls) -> str:
        return self.main_metric(model_cls) if callable(self.main_metric) else self.main_metric

    def units_for(self, model) -> dict:
        return self.units(model) if callable(self.units) else self.units


#: ``[work] kind`` -> :class:`Work`.
#: ``[work] kind`` -> work type.
WORKS = Registry("work type", Work, instances=True)


def register_work(work: Work) -> Work:
    """Make ``work`` the work type of ``[work] kind = work.name`` (replacing one of that name)."""
    if not callable(work.metrics) and (callable(work.main_metric) or work.main_metric not in work.metrics
                                       or not set(work.timing) <= set(work.metrics)):
        raise ValueError(f"work {work.name!r}: main_metric and timing must be among its metrics")
    return WORKS.register(work)


@pydantic_dataclass(frozen=True, config=STRICT)
class SimulateOptions:
    """``[work] kind = "simulate"``: the uncontrolled response; no options."""


def _amplitude_names(model_cls) -> tuple[str, ...]:
    """The signals whose steady-state amplitudes a case reports: the model's response signals."""
    return tuple(name for name, _ in model_cls.response_panels)


def simulate_case(config: Config, options: SimulateOptions) -> dict:
    """Steady-state amplitude (``t >= t_ss``) of each response signal (``X1``, ``X2`` for the
    quarter-car), the cost ``J(0)`` and the ride metrics of ``ridecontrol simulate`` (over
    ``t >= [analysis] metrics_from``)."""
    from ..analysis import ride_metrics
    from ..errors import finite_cost

    problem = config.problem()
    trajectory = problem.simulate()
    amplitudes = {name.upper(): trajectory.peak(name, config.t_ss) for name in _amplitude_names(type(problem.model))}
    return {**amplitudes, "cost": finite_cost(problem.trajectory_cost(trajectory)),
            **ride_metrics(trajectory, config.u_max, config.metrics_from)}


def _simulate_columns(model_cls) -> dict:
    """Column -> unit of a simulate case: the amplitudes, the cost and the ride metrics."""
    units = dict(zip(model_cls.state_names, model_cls.state_units))
    return ({name.upper(): units.get(name, "-") for name in _amplitude_names(model_cls)} | {"cost": "-"}
            | _metric_units(model_cls))


OptimizeOptions = SolverOptions
"""``[work] kind = "optimize"``: the optimal open-loop control of each case, with :class:`SolverOptions`."""


def optimize_case(config: Config, options: OptimizeOptions) -> dict:
    """Costs, steady-state amplitudes and their reductions, the ride metrics and work counters of the optimum."""
    from ..analysis import amplitudes, ride_metrics

    problem = config.problem()
    uncontrolled = problem.simulate()
    cost_uncontrolled = problem.trajectory_cost(uncontrolled)
    result = problem.solve(options=options)
    raise_if_interrupted(result, "the case's optimisation")  # no record: --resume runs the case again
    metrics = {"cost_uncontrolled": cost_uncontrolled, "cost_optimal": result.cost}
    if math.isfinite(result.cost):
        metrics |= amplitudes(problem.model, uncontrolled, result.trajectory, config.t_ss)
        metrics |= {"u_max_abs": float(np.abs(result.u).max())} | ride_metrics(result.trajectory, config.u_max,
                                                                                 config.metrics_from)
    metrics |= {"iterations": result.iterations, "converged": bool(result.success),
                "solve_time_s": result.solve_time_s}
    if not result.success:
        raise CaseFailed(result.message, metrics)
    return metrics


def _amplitude_columns(model_cls) -> dict:
    """Per response signal: its uncontrolled and controlled amplitude and the reduction, with units."""
    from ..analysis import amplitude_keys

    units = dict(zip(model_cls.state_names, model_cls.state_units))
    columns = {}
    for name in _amplitude_names(model_cls):
        before, after, reduction = amplitude_keys(name)
        columns |= {before: units.get(name, "-"), after: units.get(name, "-"), reduction: "%"}
    return columns


def _main_amplitude(model_cls) -> str:
    """The plotted metric by default: the last response signal (the quarter-car's body)."""
    return _amplitude_names(model_cls)[-1]


register_work(Work(
    name="simulate", options=SimulateOptions, run=simulate_case,
    metrics=lambda m: tuple(_simulate_columns(m)), main_metric=lambda m: _main_amplitude(m).upper(),
    units=_simulate_columns,
))
def _metric_units(model=None) -> dict:
    """The ride metrics' units; on a ``model`` whose input is not a force (an MR damper's voltage), the
    effort metrics' in the input's unit; on a car that pitches or rolls, its ISO 2631-1 rotation metrics
    last (``model`` a model or its class)."""
    from ..analysis.ride import metric_columns, rotation_columns

    return {name: unit for name, (unit, _) in (metric_columns(_input_unit(model)) | rotation_columns(model)).items()}


def _input_unit(model=None) -> str:
    """The unit of a configured model's input; a force's for a model class (whose columns, not units, are asked)."""
    return "N" if model is None or isinstance(model, type) else model.unit(model.input_names[0])


register_work(Work(
    name="optimize", options=OptimizeOptions, run=optimize_case,
    metrics=lambda m: ("cost_uncontrolled", "cost_optimal", *_amplitude_columns(m), "u_max_abs", *_metric_units(m),
                       "iterations", "converged", "solve_time_s"),
    main_metric=lambda m: _amplitude_columns(m).popitem()[0], timing=("solve_time_s",),
    units=lambda m: {"cost_uncontrolled": "-", "cost_optimal": "-", **_amplitude_columns(m),
                     "u_max_abs": _input_unit(m), **_metric_units(m), "iterations": "-", "solve_time_s": "s"},
))

#: Per controller, the columns of a ``compare`` case (see :data:`ridecontrol.comparison.COLUMNS`).
COMPARE_METRICS = ("J", "wk_rms_body_acceleration", "max_suspension_travel", "rms_tyre_load_ratio", "rms_force")
_COMPARE_UNITS = {"J": "-", "wk_rms_body_acceleration": "m/s^2", "max_suspension_travel": "m",
                  "rms_tyre_load_ratio": "-", "rms_force": "N"}


def _all_controllers():
    from ..controllers import CONTROLLERS

    return tuple(CONTROLLERS)


@pydantic_dataclass(frozen=True, config=STRICT)
class CompareOptions:
    """``[work] kind = "compare"``: every comparison controller on each case (settings: ``[controllers]``)."""


def compare_case(config: Config, options: CompareOptions) -> dict:
    """``<controller>.<metric>`` for every controller and :data:`COMPARE_METRICS` (ride metrics over
    ``t >= [analysis] metrics_from``); NaN for a controller that does not support the case's model
    (e.g. a semi-active law on a car without an MR damper), so that every case has the same columns."""
    from ..comparison import compare
    from ..controllers import CONTROLLERS, build_controllers

    problem = config.problem()
    names = _all_controllers()
    chosen = [name for name in names if CONTROLLERS[name].supports(problem.model)]
    evaluations = compare(problem, build_controllers(config.sections["controllers"], chosen),
                          t_from=config.metrics_from, sensors=config.sections["sensors"],
                          estimator=config.sections["estimator"])
    metrics = {f"{name}.{m}": float("nan") for name in names for m in COMPARE_METRICS}
    return metrics | {f"{e.name}.{m}": e.row()[m] for e in evaluations for m in COMPARE_METRICS}


register_work(Work(
    name="compare", options=CompareOptions, run=compare_case,
    metrics=tuple(f"{c}.{m}" for c in _all_controllers() for m in COMPARE_METRICS),
    main_metric="tracking.wk_rms_body_acceleration",
    units=lambda m: {f"{c}.{name}": _metric_units(m).get(name, unit) for c in _all_controllers()
                     for name, unit in _COMPARE_UNITS.items()},
))
