"""Analysis of models and trajectories."""

from .amplitude import amplitude_reduction
from .modal import modes
from .ride import METRICS, ride_metrics

__all__ = ["modes", "amplitude_reduction", "ride_metrics", "METRICS"]
