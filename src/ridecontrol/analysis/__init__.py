"""Analysis of models and trajectories."""

from .amplitude import amplitude_reduction
from .modal import modes

__all__ = ["modes", "amplitude_reduction"]
