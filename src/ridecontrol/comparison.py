"""Run controllers on one problem and tabulate cost and ride metrics."""

from __future__ import annotations

from dataclasses import dataclass

from .analysis.ride import METRICS, metric_columns, ride_metrics, rotation_columns
from .controllers import Controller, Policy, design_all
from .models.base import require

__all__ = ["Evaluation", "evaluate", "compare", "with_state", "COLUMNS", "columns"]

#: Model capabilities a comparison needs (the ride metrics are per corner).
REQUIRES = ("corners",)

#: Table columns: the cost, then the ride metrics.
COLUMNS: dict[str, tuple[str, str]] = {"J": ("-", "cost J: the paper's (weights of [weights]) plus the terms of [objective]"), **METRICS}


def columns(model) -> dict[str, tuple[str, str]]:
    """:data:`COLUMNS` with the effort metrics in the unit of ``model``'s input (V for an MR damper's command),
    and the ISO 2631-1 rotation metrics of a car that pitches or rolls (:func:`rotation_columns`) after the
    RMS roll acceleration. The quarter-car's columns are :data:`COLUMNS`.
    """
    table = {"J": COLUMNS["J"], **metric_columns(model.unit(model.input_names[0]))}
    rotations = rotation_columns(model)
    if not rotations:
        return table
    keys = list(table)
    at = keys.index("rms_roll_acceleration") + 1
    return {k: table[k] for k in keys[:at]} | rotations | {k: table[k] for k in keys[at:]}


@dataclass(eq=False)
class Evaluation:
    """One controller on one plant.

    Attributes
    ----------
    name, label : str, the controller
    policy : Policy, as designed (possibly on another plant)
    trajectory : Trajectory, on this plant, with the applied force
    cost : float, ``J`` of the trajectory
    metrics : dict, :func:`ridecontrol.analysis.ride.ride_metrics`
    """

    name: str
    label: str
    policy: Policy
    trajectory: object
    cost: float
    metrics: dict

    def row(self) -> dict[str, float]:
        """``J`` and the metrics, in :data:`COLUMNS` order."""
        return {"J": self.cost, **self.metrics}


def evaluate(problem, policy: Policy, label: str | None = None, t_from: float = 0.0) -> Evaluation:
    """Run ``policy`` on ``problem`` (the plant) and measure it, the ride metrics over ``t >= t_from``
    (``J`` is the cost of the whole horizon)."""
    trajectory = policy.run(problem)
    return Evaluation(policy.name, label or policy.name, policy, trajectory, problem.trajectory_cost(trajectory),
                      ride_metrics(trajectory, problem.u_max, t_from))


def with_state(policies, problem, controllers, sensors=None, estimator=None) -> list[Policy]:
    """The policies as ``[controllers] state`` of the controllers asks: unchanged for ``"true"``;
    for ``"estimated"`` each policy that reads the state runs from the estimate of the extended
    Kalman filter of ``estimator`` on ``problem``'s model (:mod:`ridecontrol.estimation.feedback`)."""
    if not controllers or getattr(controllers[0].params, "state", "true") != "estimated":
        return policies
    from .estimation.feedback import output_feedback
    from .estimation.params import EstimatorParams, SensorParams

    return output_feedback(policies, problem, sensors or SensorParams(), estimator or EstimatorParams())


def compare(problem, controllers: list[Controller], progress=None, t_from: float = 0.0, sensors=None,
            estimator=None) -> list[Evaluation]:
    """Design each controller on ``problem`` and run it there; ``progress(controller)`` before each design.
    Ride metrics over ``t >= t_from``. ``sensors``, ``estimator``: of ``[controllers] state = "estimated"``."""
    require(problem.model, REQUIRES, "a comparison")
    policies = with_state(design_all(controllers, problem, progress), problem, controllers, sensors, estimator)
    return [evaluate(problem, policy, c.label, t_from) for c, policy in zip(controllers, policies)]
