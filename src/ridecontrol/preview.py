"""The value of preview: mpc's closed-loop cost and comfort against how far ahead it sees the road.

For each preview length (``[controllers.mpc] horizon``, the other mpc settings as
configured) the receding-horizon controller runs the configured plant; passive, LQR (no
preview; on a semi-active car, whose input is a voltage, continuous skyhook) and the
open-loop optimum (the whole road, the bound no causal controller beats) are the references. Every run is scored on the problem's cost ``J`` (the whole horizon) and
the ISO 2631-1 Wk-weighted RMS body acceleration (over ``t >= [analysis] metrics_from``); a car that
rolls (the full car) also on its RMS roll acceleration, plain and ISO 2631-1 We-weighted
(:data:`ROLL_METRICS`).

A measured road interpolated by the global cubic spline is studied with PCHIP instead
(:func:`causal_road`): the spline makes the road at ``t`` depend on samples far ahead, so a
study of how far ahead the controller sees would not be exactly causal.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from .comparison import compare, evaluate, with_state
from .controllers import build_controllers
from .controllers.mpc import MPC
from .roads import ISO8608Road, MeasuredRoad

__all__ = ["PreviewPoint", "ROLL_METRICS", "roll_metrics", "REFERENCES", "SEMI_ACTIVE_REFERENCES", "reference_names", "iso_variant", "references", "value_of_preview", "causal_road"]

#: The reference controllers of the curves; :func:`reference_names` of a semi-active car.
REFERENCES = ("passive", "lqr", "optimal")
SEMI_ACTIVE_REFERENCES = ("passive", "semi_skyhook", "optimal")


def reference_names(model) -> tuple[str, ...]:
    """The references on ``model``: without preview the LQR, or on a car of MR dampers (whose voltage
    the LQR's linearisation hardly sees) continuous skyhook."""
    from .controllers import CONTROLLERS

    return SEMI_ACTIVE_REFERENCES if CONTROLLERS["semi_skyhook"].supports(model) else REFERENCES


#: The ride metrics of the body's roll a study of a car that rolls reports beside a_w (none for the
#: quarter-car and the half-car), in the order of the tables.
ROLL_METRICS = ("rms_roll_acceleration", "we_rms_roll_acceleration")


def roll_metrics(metrics: dict) -> dict[str, float]:
    """The :data:`ROLL_METRICS` of ``metrics`` (:func:`ridecontrol.analysis.ride.ride_metrics`) of a car
    that rolls, the one that outputs ``roll_acceleration`` (its We-weighted roll is a metric); else none."""
    if "we_rms_roll_acceleration" not in metrics:
        return {}
    return {k: metrics[k] for k in ROLL_METRICS}


@dataclass(frozen=True)
class PreviewPoint:
    """mpc with one preview length on one road; ``roll``: its :func:`roll_metrics` (empty without roll)."""

    preview_s: float
    cost: float
    wk: float
    solve_time: dict
    roll: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"preview_s": self.preview_s, "J": self.cost, "wk_rms_body_acceleration": self.wk, **self.roll,
                **{f"solve_{k}": v for k, v in self.solve_time.items() if k != "samples"}}


def iso_variant(config, road_class: str = "C", speed: float = 20.0, seed: int = 1):
    """``config`` on an ISO 8608 road of ``road_class`` at ``speed`` (everything else kept)."""
    road = ISO8608Road(road_class=road_class, speed=speed, seed=seed)
    # a start at rest is at rest on the new road
    return dataclasses.replace(config, road=road, initial_state=None if config.at_rest else config.initial_state)


def causal_road(config):
    """``config`` with a measured road's global cubic spline replaced by the local PCHIP
    interpolant (the same samples; a road of another kind or interpolation is kept)."""
    road = config.road
    if not isinstance(road, MeasuredRoad) or road.interpolation in MeasuredRoad.LOCAL:
        return config
    local = dataclasses.replace(road, interpolation="pchip")
    return dataclasses.replace(config, road=local, initial_state=None if config.at_rest else config.initial_state)


def references(config, progress=None) -> dict:
    """Name -> :class:`ridecontrol.comparison.Evaluation` of :func:`reference_names` on ``config``."""
    problem = config.problem()
    controllers = build_controllers(config.sections["controllers"], reference_names(problem.model))
    return {e.name: e for e in compare(problem, controllers, progress, config.metrics_from,
                                       config.sections["sensors"], config.sections["estimator"])}


def check_preview(config, lengths) -> None:
    """Refuse, before anything runs, a preview length whose mpc would not work: each as the mpc's
    horizon (:meth:`MPC.check`: whole samples and plan steps, the memory of its window)."""
    problem = config.problem()
    params = config.sections["controllers"]
    for length in lengths:
        MPC(params.with_settings("mpc", horizon=float(length))).check(problem)


def value_of_preview(config, lengths):
    """Yield a :class:`PreviewPoint` per preview length [s] (a generator: stop it any time)."""
    problem = config.problem()
    params = config.sections["controllers"]
    for length in lengths:
        controller = MPC(params.with_settings("mpc", horizon=float(length)))
        policy = controller.design(problem)
        # [controllers] state = "estimated": the plan starts from the estimator's state
        run = with_state([policy], problem, [controller], config.sections["sensors"], config.sections["estimator"])[0]
        e = evaluate(problem, run, t_from=config.metrics_from)
        yield PreviewPoint(float(length), e.cost, e.metrics["wk_rms_body_acceleration"], policy.info["solve_time"],
                           roll_metrics(e.metrics))
