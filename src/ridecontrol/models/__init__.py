"""Dynamical models: each file one system, all behind the :class:`Model` interface."""

from .base import JAC_SIGNATURE, RHS_SIGNATURE, Mode, Model
from .half_car import HalfCar, HalfCarParams
from .quarter_car import QuarterCar

__all__ = ["Model", "Mode", "QuarterCar", "HalfCar", "HalfCarParams", "MODELS", "RHS_SIGNATURE", "JAC_SIGNATURE"]

#: Configuration ``[model] kind`` -> model class.
MODELS: dict[str, type[Model]] = {cls.name: cls for cls in (QuarterCar, HalfCar)}
