"""Settings of the sensors (``[sensors]``) and of the state estimator (``[estimator]``).

Light: pydantic dataclasses only, so that the configuration loads without the estimator.
Which signal names exist depends on the model; :func:`ridecontrol.estimation.sensors.Sensors`
checks them against the model's ``measurable()`` signals when a configuration is built.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, Strict, field_validator
from pydantic.dataclasses import dataclass

from ..params import STRICT, NonNegative, Positive, Real, Seed

__all__ = ["SensorParams", "EstimatorParams", "DEFAULT_SIGNALS", "DEFAULT_NOISE", "DEFAULT_INITIAL_STD"]

#: The default sensor set, by name without the corner suffix: on every corner where the model
#: declares the signal with the corner's suffix, else once (the half-car's heave acceleration).
DEFAULT_SIGNALS = ("body_acceleration", "wheel_acceleration", "deflection")

#: Default white-noise RMS of a signal, by its SI unit: accelerometers 0.05 m/s^2, deflection
#: 0.2 mm, deflection rate 2 mm/s, a gyroscope 1 mrad/s (0.06 deg/s), angles 1 mrad.
DEFAULT_NOISE = {"m/s^2": 0.05, "rad/s^2": 0.05, "m": 2e-4, "m/s": 2e-3, "rad": 1e-3, "rad/s": 1e-3}

#: Default standard deviation of the estimator's initial error, by the state's SI unit.
DEFAULT_INITIAL_STD = {"m": 2e-3, "m/s": 2e-2, "rad": 2e-3, "rad/s": 2e-2}

ROAD_CLASSES = Literal["A", "B", "C", "D", "E", "F", "G", "H"]


def _names(values: dict, what: str) -> dict:
    for name in values:
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(f"{what}: keys must be signal names, got {name!r}")
    return values


@dataclass(frozen=True, config=STRICT)
class SensorParams:
    """Measured signals (configuration section ``[sensors]``).

    A signal is named as the model declares it (``ridecontrol estimate`` lists them): a name
    without a corner suffix (``deflection``) means the signal on every corner that has it.
    A measurement is ``c @ z + d @ f(z, u, w)`` of the model (its ``measurable()``), taken at
    ``t_k`` with the force held up to ``t_k``, plus seeded white noise and a constant bias.
    """

    signals: tuple[str, ...] = DEFAULT_SIGNALS
    """Measured signals by the model's output names (per corner: body_acceleration, wheel_acceleration, deflection, deflection_rate; the half-car's pitch rate is its state omega)."""
    noise: dict[str, NonNegative] = Field(default_factory=dict)
    """White-noise RMS per signal name, in the signal's SI unit; by default 0.05 m/s^2 for accelerations, 0.0002 m for deflections, 0.002 m/s for deflection rates, 0.001 rad/s for angular rates."""
    bias: dict[str, Real] = Field(default_factory=dict)
    """Constant bias per signal name, in its SI unit (the estimator does not know it); 0 by default."""
    sample_time: dict[str, Positive] = Field(default_factory=dict)
    """Sample time per signal name [s], a multiple of dt; dt by default."""
    seed: Seed = 19
    """Seed of the sensor noise (and of the estimator's initial error): the same seed gives the same noise."""

    @field_validator("signals")
    @classmethod
    def _signals(cls, signals):
        if not signals or len(set(signals)) != len(signals):
            raise ValueError("must list at least one signal, each once")
        return signals

    @field_validator("noise", "bias", "sample_time")
    @classmethod
    def _keys(cls, values, info):
        return _names(values, info.field_name)


@dataclass(frozen=True, config=STRICT)
class EstimatorParams:
    """The state estimator (configuration section ``[estimator]``): an extended or an unscented Kalman filter.

    It runs on the model's own RK4 step and its exact step Jacobians. The road under each
    wheel is either known to it (``road = "known"``: the road the plant meets, as a preview
    sensor reports it) or estimated as states of a shaped random process: ``"integrated"``,
    ``dh/dt = xi``, or ``"iso8608"``, ``dh/dt = -2 pi n_min V h + xi``, with white noise ``xi``
    of intensity ``q = 2 pi^2 Gd(n0) n0^2 V`` [m^2/s], the ISO 8608 class's: the road velocity
    of a class with waviness 2 is white with that intensity.
    """

    filter: Literal["ekf", "ukf"] = "ekf"
    """The filter: "ekf", the extended Kalman filter on the step's exact Jacobians, or "ukf", the unscented one (sigma points through the same RK4 step and signals; not with linearisation_noise)."""
    road: Literal["known", "integrated", "iso8608"] = "known"
    """The road under each wheel: "known" (given to the estimator), or estimated as "integrated" white noise or the ISO 8608 first-order shaping filter."""
    road_class: ROAD_CLASSES | None = None
    """ISO 8608 class whose Gd(n0) sets the road's process noise; the road's own class, else C."""
    road_speed: Positive | None = None
    """Speed that turns the class into a temporal process [m/s]; the road's speed, else 20."""
    road_noise: Positive | None = None
    """Intensity q of the white noise driving the road height [m^2/s]; by default 2 pi^2 Gd(n0) n0^2 V of the class."""
    road_cutoff: Positive = 0.011
    """Lowest spatial frequency n_min of the "iso8608" shaping filter [cycles/m] (ISO 8608's 0.011)."""
    process_noise: dict[str, NonNegative] = Field(default_factory=dict)
    """Intensity of white noise on the rate of each state named [(state unit)^2/s]: model error; 0 by default."""
    initial_std: dict[str, NonNegative] = Field(default_factory=dict)
    """Standard deviation of the initial estimate per state name (a road state by its road input, e.g. "h", "hf", "hr"); by default 2 mm, 0.02 m/s, 2 mrad, 0.02 rad/s by unit, the road 1 cm."""
    linearisation_noise: Annotated[bool, Strict()] = False
    """Add to each prediction the covariance of what the step's linearisation leaves out, from second differences of the RK4 step along the covariance's principal axes (2 n more steps per prediction); makes the NEES consistent. Off by default (every number as before)."""
    initial_error: Annotated[bool, Strict()] = True
    """Start from the initial state plus a seeded draw from that distribution (false: from the initial state itself)."""

    @field_validator("process_noise", "initial_std")
    @classmethod
    def _keys(cls, values, info):
        return _names(values, info.field_name)
