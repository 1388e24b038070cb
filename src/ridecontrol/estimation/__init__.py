"""Sensors, a state estimator and output feedback: from the simulation to the car.

* :mod:`~ridecontrol.estimation.params`: the settings, ``[sensors]`` and ``[estimator]``;
* :mod:`~ridecontrol.estimation.sensors`: measured signals of a model, with seeded noise;
* :mod:`~ridecontrol.estimation.ekf`: the extended Kalman filter on the model's RK4 step, the
  unscented one on the same step (``filter = "ukf"``), and :func:`estimate`, the filter run on a
  simulated run or a measured record;
* :mod:`~ridecontrol.estimation.feedback`: a designed policy run from the estimate.

Importing this package loads nothing heavy; each name loads its module on first use.
"""

from ..lazy import lazy_exports

_EXPORTS = {
    "SensorParams": "params", "EstimatorParams": "params",
    "Sensors": "sensors",
    "ExtendedKalmanFilter": "ekf", "UnscentedKalmanFilter": "ekf", "EstimationResult": "ekf", "estimate": "ekf", "nees_bounds": "ekf",
    "EstimatedStatePolicy": "feedback", "output_feedback": "feedback",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
