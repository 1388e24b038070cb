"""Dynamical models: each file one system, all behind the :class:`Model` interface.

:data:`MODELS` maps a configuration ``[model] kind`` to its class; :func:`register_model`
adds one (a model defined anywhere, e.g. in a user's own module).
"""

from .base import (CAPABILITIES, JAC_SIGNATURE, RHS_SIGNATURE, VJP_SIGNATURE, Mode, Model, Perturbation,
                   UnsupportedModel, require)
from .bouc_wen import BoucWen
from .half_car import HalfCar, HalfCarParams
from .quarter_car import QuarterCar

__all__ = ["Model", "Mode", "Perturbation", "BoucWen", "QuarterCar", "HalfCar", "HalfCarParams", "MODELS",
           "register_model", "CAPABILITIES", "UnsupportedModel", "require", "RHS_SIGNATURE", "JAC_SIGNATURE", "VJP_SIGNATURE"]

#: Configuration ``[model] kind`` -> model class.
MODELS: dict[str, type[Model]] = {}


def register_model(cls: type[Model]) -> type[Model]:
    """Make ``cls`` the model of ``[model] kind = cls.name`` (usable as a class decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, Model)):
        raise TypeError(f"a model must be a subclass of ridecontrol.models.Model, got {cls!r}")
    for attribute in ("name", "state_names", "state_units", "input_names", "road_input_names",
                      "default_initial_state"):
        if not hasattr(cls, attribute):
            raise TypeError(f"model {cls.__name__} does not set {attribute!r}")
    if cls.rhs is None or cls.jac is None:
        raise TypeError(f"model {cls.__name__} needs compiled rhs and jac")
    MODELS[cls.name] = cls
    return cls


for _cls in (QuarterCar, HalfCar):
    register_model(_cls)
