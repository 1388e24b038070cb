"""Robustness: controllers designed on the nominal model, run on perturbed plants.

The benefit of a controller on a plant is what it saves relative to the passive
suspension on that same plant, for the cost ``J`` and for the Wk-weighted RMS body
acceleration ``a_w``; the retained fraction is ``benefit(perturbed) / benefit(nominal)``
(1: as good as designed; 0: no better than passive; < 0: worse than passive). It is
undefined (``nan``) when the nominal benefit is not positive.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, Strict
from pydantic.dataclasses import dataclass as pydantic_dataclass

from .comparison import evaluate, with_state
from .comparison import REQUIRES as COMPARISON_REQUIRES
from .controllers import Passive, design_all
from .models.base import require
from .params import STRICT, ConfigError, NonNegative, Positive, Seed
from .roads import DelayedRoad, ISO8608Road, SumRoad

__all__ = ["RobustnessParams", "Plant", "perturbed_plants", "robustness_study", "RobustnessRow"]

Fraction = Annotated[float, Strict(), Field(gt=0, lt=1)]


@pydantic_dataclass(frozen=True, config=STRICT)
class RobustnessParams:
    """Plant perturbations of ``ridecontrol robustness`` (configuration section ``[robustness]``)."""

    mass_change: Fraction = 0.2
    """Relative change of the sprung mass (m2; with Iyy for the half-car), applied up and down [-]."""
    tyre_change: Fraction = 0.2
    """Relative change of the tyre stiffness (k1; k1f and k1r for the half-car), applied up and down [-]."""
    hysteresis_change: Fraction = 0.5
    """Relative change of the Bouc-Wen beta and gamma together, up and down [-]."""
    road_delay: NonNegative = 0.02
    """Time shift of the road, as if met that much later [s]."""
    roughness_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = "B"
    """ISO 8608 class of the roughness added to the nominal road."""
    roughness_speed: Positive = 20.0
    """Speed for the added roughness when the road has no speed of its own [m/s]."""
    roughness_seed: Seed = 8608
    """Seed of the added roughness; must differ from an ISO 8608 road's own seed."""


@dataclass(frozen=True)
class Plant:
    """A labelled plant: the problem that a policy is run on."""

    name: str
    label: str
    problem: object


#: Model capabilities a robustness study needs.
REQUIRES = (*COMPARISON_REQUIRES, "perturbations")


def check_supported(model) -> None:
    """Raise :class:`ridecontrol.models.UnsupportedModel` unless the model offers :data:`REQUIRES`."""
    require(model, REQUIRES, "a robustness study")


def perturbed_plants(config, params: RobustnessParams | None = None) -> list[Plant]:
    """The nominal plant, then each perturbation of it (same grid, weights and actuator).

    The parameter perturbations are those the model declares
    (:attr:`ridecontrol.models.Model.perturbations`), each scaled by ``1 +- change`` with the
    change its ``setting`` of ``params``; then the late and the roughened road.
    """
    params = params or RobustnessParams()
    model = config.model()
    check_supported(model)
    plants = [Plant("nominal", "nominal", config.problem())]
    values = config.to_dict()
    for perturbation in model.perturbations:
        change = getattr(params, perturbation.setting)
        for sign in (+1, -1):
            c = 1 + sign * change
            scaled = {}
            for key in perturbation.keys:
                section, name = key.split(".")
                scaled[key] = values[section][name] * c
            plants.append(Plant(f"{perturbation.name}{sign * change:+.0%}", f"{perturbation.label} x {c:g}",
                                config.with_values(scaled).problem()))
    road = config.road
    plants.append(Plant(f"road_delay_{params.road_delay:g}s", f"road {params.road_delay * 1e3:g} ms late",
                        config.problem(road=DelayedRoad(road, params.road_delay))))
    if getattr(road, "seed", None) == params.roughness_seed:
        raise ConfigError("robustness.roughness_seed", f"must differ from road.seed = {road.seed}: the same "
                                                       "phases would only scale the road, not roughen it")
    rough = ISO8608Road(road_class=params.roughness_class, speed=getattr(road, "speed", None) or params.roughness_speed,
                        seed=params.roughness_seed)
    plants.append(Plant(f"roughness_{params.roughness_class}", f"road + ISO class {params.roughness_class} roughness",
                        config.problem(road=SumRoad(road, rough))))
    return plants


@dataclass(frozen=True)
class RobustnessRow:
    """One controller (designed on the nominal plant) on one plant.

    The attributes hold the cost ``J`` (``cost``) and the Wk-weighted RMS body acceleration
    ``a_w`` (``wk``); on a car that pitches or rolls also the ISO 2631-1 vibration total value
    (``vtv``, None on the quarter-car: no column). :meth:`as_dict` and the files name them as
    ``compare`` does (:data:`ridecontrol.comparison.COLUMNS`): ``J``, ``wk_rms_body_acceleration``,
    ``vibration_total_value``, and the same with ``_passive`` (passive on this plant) or
    ``retained_`` (retained fraction).
    """

    plant: str
    controller: str
    cost: float
    cost_passive: float
    wk: float
    wk_passive: float
    at_bound_fraction: float
    retained_cost: float
    retained_wk: float
    vtv: float | None = None
    vtv_passive: float | None = None
    retained_vtv: float | None = None

    #: Column name of each attribute (as in ``compare``'s table).
    COLUMN_NAMES: ClassVar[dict] = {"plant": "plant", "controller": "controller", "cost": "J",
                                    "cost_passive": "J_passive", "wk": "wk_rms_body_acceleration",
                                    "wk_passive": "wk_rms_body_acceleration_passive",
                                    "at_bound_fraction": "at_bound_fraction", "retained_cost": "retained_J",
                                    "retained_wk": "retained_wk_rms_body_acceleration",
                                    "vtv": "vibration_total_value", "vtv_passive": "vibration_total_value_passive",
                                    "retained_vtv": "retained_vibration_total_value"}

    #: Units of the columns [SI]; ``-`` dimensionless, ``name`` a name.
    UNITS: ClassVar[dict] = {"plant": "name", "controller": "name", "J": "-", "J_passive": "-",
                             "wk_rms_body_acceleration": "m/s^2", "wk_rms_body_acceleration_passive": "m/s^2",
                             "at_bound_fraction": "-", "retained_J": "-", "retained_wk_rms_body_acceleration": "-",
                             "vibration_total_value": "m/s^2", "vibration_total_value_passive": "m/s^2",
                             "retained_vibration_total_value": "-"}

    #: The attributes of a car that pitches or rolls only.
    ROTATING: ClassVar[tuple[str, ...]] = ("vtv", "vtv_passive", "retained_vtv")

    @classmethod
    def columns(cls, rotating: bool = False) -> list[str]:
        """The column names, in file order (``rotating``: with the vibration total value's)."""
        return [cls.COLUMN_NAMES[f.name] for f in dataclasses.fields(cls) if rotating or f.name not in cls.ROTATING]

    def as_dict(self) -> dict:
        """The row under its column names (the vibration total value's only on a car that pitches or rolls)."""
        return {self.COLUMN_NAMES[k]: v for k, v in dataclasses.asdict(self).items()
                if self.vtv is not None or k not in self.ROTATING}


def _retained(benefit, nominal) -> float:
    return benefit / nominal if nominal > 0 else float("nan")


def robustness_study(config, controllers, params: RobustnessParams | None = None, progress=None):
    """Design ``controllers`` on the nominal plant of ``config``, run them on every plant
    (the Wk-weighted acceleration over ``t >= [analysis] metrics_from``).

    Returns
    -------
    rows : list of RobustnessRow
        One per plant and controller (passive left out: its benefit is zero by definition).
    plants : list of Plant
    """
    plants = perturbed_plants(config, params)
    nominal = plants[0].problem
    t_from = config.metrics_from
    # with [controllers] state = "estimated" the estimator keeps the nominal model and road, as the designs do
    policies = with_state(design_all(controllers, nominal, progress), nominal, controllers,
                          config.sections.get("sensors"), config.sections.get("estimator"))
    passive = Passive().design(nominal)
    rows, benefit0 = [], {}
    vtv = "vibration_total_value"
    for plant in plants:
        base = evaluate(plant.problem, passive, t_from=t_from)
        j0, wk0, vtv0 = base.cost, base.metrics["wk_rms_body_acceleration"], base.metrics.get(vtv)
        for policy in policies:
            if policy.name == "passive":
                continue
            e = evaluate(plant.problem, policy, t_from=t_from)
            wk = e.metrics["wk_rms_body_acceleration"]
            benefit = (j0 - e.cost, wk0 - wk) + (() if vtv0 is None else (vtv0 - e.metrics[vtv],))
            benefit0.setdefault(policy.name, benefit)  # the nominal plant comes first
            b0 = benefit0[policy.name]
            rotating = () if vtv0 is None else (e.metrics[vtv], vtv0, _retained(benefit[2], b0[2]))
            rows.append(RobustnessRow(plant.name, policy.name, e.cost, j0, wk, wk0,
                                      e.metrics["at_bound_fraction"],
                                      _retained(benefit[0], b0[0]), _retained(benefit[1], b0[1]), *rotating))
    return rows, plants


def retained_matrix(rows, key: str):
    """``(plants, controllers, values)``: ``values[i, j]`` the ``key`` of controller j on plant i."""
    plants = list(dict.fromkeys(r.plant for r in rows))
    names = list(dict.fromkeys(r.controller for r in rows))
    values = np.full((len(plants), len(names)), np.nan)
    for r in rows:
        values[plants.index(r.plant), names.index(r.controller)] = getattr(r, key)
    return plants, names, values
