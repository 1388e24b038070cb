"""Analysis of models and trajectories."""

from .amplitude import amplitude_keys, amplitude_reduction, amplitudes
from .modal import mode_shapes, modes
from .ride import METRICS, metric_columns, ride_metrics

__all__ = ["modes", "mode_shapes", "amplitude_reduction", "amplitude_keys", "amplitudes", "ride_metrics", "METRICS",
           "metric_columns"]
