"""Dynamical models: each file one system, all behind the :class:`Model` interface.

:data:`MODELS` maps a configuration ``[model] kind`` to its class; :func:`register_model`
adds one (a model defined anywhere, e.g. in a user's own module).
"""

from .base import (CAPABILITIES, JAC_SIGNATURE, RHS_SIGNATURE, VJP_SIGNATURE, Mode, Model, Perturbation,
                   UnsupportedModel, require)
from ..elements import BoucWen
from .bouc_wen_benchmark import BoucWenBenchmark, BoucWenBenchmarkParams
from .full_car import FullCar, FullCarParams
from .half_car import HalfCar, HalfCarParams
from .mr_damper_rig import MRDamperRig
from .quarter_car import QuarterCar
from ..registry import Registry

__all__ = ["Model", "Mode", "Perturbation", "BoucWen", "BoucWenBenchmark", "BoucWenBenchmarkParams", "QuarterCar", "HalfCar", "HalfCarParams", "FullCar",
           "FullCarParams", "MRDamperRig", "MODELS",
           "register_model", "CAPABILITIES", "UnsupportedModel", "require", "RHS_SIGNATURE", "JAC_SIGNATURE", "VJP_SIGNATURE"]

class _Models(Registry):
    def register(self, cls):
        """Make ``cls`` the model of ``[model] kind = cls.name`` (usable as a class decorator)."""
        for attribute in ("state_names", "state_units", "input_names", "road_input_names", "default_initial_state"):
            if not hasattr(cls, attribute):
                raise TypeError(f"model {getattr(cls, '__name__', cls)} does not set {attribute!r}")
        if getattr(cls, "rhs", None) is None or getattr(cls, "jac", None) is None:
            raise TypeError(f"model {getattr(cls, '__name__', cls)} needs compiled rhs and jac")
        return super().register(cls)


#: Configuration ``[model] kind`` -> model class.
MODELS = _Models("model", Model)
register_model = MODELS.register


for _cls in (QuarterCar, HalfCar, BoucWenBenchmark, FullCar, MRDamperRig):
    register_model(_cls)
