"""Physical validity: warnings about a case or a run that is numerically fine but physically doubtful.

Warnings are never fatal. Each names the configuration key it concerns and the number that
triggered it, so that a user can tell a typo (newtons typed as kilonewtons) from a road too
rough for the car.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .modal import modes

__all__ = ["ValidityWarning", "case_warnings", "run_warnings", "STEPS_PER_PERIOD", "CONTACT_LOSS_LIMIT",
           "DEFAULT_TRAVEL_LIMIT", "INITIAL_LOAD_FRACTION", "dividing_dt", "ROAD_ELEVATION_LIMIT", "ROAD_FREQUENCY_LIMIT"]

#: Fewest time steps per period of the fastest road content or mode before the step is too coarse.
STEPS_PER_PERIOD = 20
#: Largest fraction of the time without tyre contact that a linear tyre model represents faithfully.
CONTACT_LOSS_LIMIT = 0.01
#: Suspension travel beyond which a passenger car meets its bump stops [m] (``[analysis] travel_limit``).
DEFAULT_TRAVEL_LIMIT = 0.1
#: A force limit below this fraction of the smallest static tyre load is probably a unit slip.
FORCE_LIMIT_FRACTION = 0.01
#: Road elevations beyond this are no road a vehicle drives on [m].
ROAD_ELEVATION_LIMIT = 0.5
#: Road content beyond this frequency is no road a vehicle drives on [Hz]: ISO 8608's shortest
#: wavelength (1/2.83 m = 0.35 m, about two contact patches, which the tyre envelops) met at
#: 50 m/s (180 km/h) is 141 Hz; faster content is a unit slip (rad/s for Hz, a wrong speed).
ROAD_FREQUENCY_LIMIT = 150.0
#: A dynamic tyre load at t0 beyond this fraction of the static load: the car does not start at rest on its road.
INITIAL_LOAD_FRACTION = 0.1
#: Share of the road's rate variance below the frequency taken as its highest content.
_CONTENT_SHARE = 0.999


@dataclass(frozen=True)
class ValidityWarning:
    """One warning: the configuration key it concerns, the number, and the message."""

    key: str
    value: float
    message: str

    def __str__(self) -> str:
        return f"warning: {self.key}: {self.message}"

    def as_dict(self) -> dict:
        return asdict(self)


def road_content_frequency(problem) -> float:
    """The frequency [Hz] below which 99.9 % of the variance of the road rate ``hdot`` lies,
    from the road inputs on the problem's half-step grid (any road: harmonic, random, measured).

    A Hann window keeps the leakage of a record that holds no whole number of periods out of
    the estimate; its resolution, about ``2 / T``, is the accuracy.
    """
    if problem.W.shape[1] == 0:  # a model without a road
        return 0.0
    h = problem.W[:, 0]
    if not np.any(h != h[0]):
        return 0.0
    rate = np.diff(h) / (0.5 * problem.dt)
    power = np.abs(np.fft.rfft((rate - rate.mean()) * np.hanning(len(rate)))) ** 2
    freq = np.fft.rfftfreq(len(rate), 0.5 * problem.dt)
    share = np.cumsum(power) / power.sum()
    return float(freq[min(np.searchsorted(share, _CONTENT_SHARE), len(freq) - 1)])


def dividing_dt(T: float, dt_max: float) -> float:
    """A time step ``<= dt_max`` that divides ``T`` into a whole number of steps (what
    ``[horizon]`` accepts): the largest of at most 3 significant digits down to a tenth of
    ``dt_max``, else ``T`` over the fewest steps."""
    exponent = int(np.floor(np.log10(dt_max))) - 2
    for mantissa in range(int(dt_max / 10.0**exponent * (1 + 1e-12)), 99, -1):
        dt = float(f"{mantissa}e{exponent}")
        ratio = T / dt
        if dt <= dt_max and abs(ratio - round(ratio)) <= 1e-9 * max(ratio, 1.0):
            return dt
    return T / max(1, int(np.ceil(T / dt_max * (1 - 1e-12))))


def case_warnings(problem) -> list[ValidityWarning]:
    """Warnings about a case before it runs: the time step, the force limit, the road's height and content."""
    found = []
    dt, model = problem.dt, problem.model
    highest_mode = max((m.frequency_hz for m in modes(model)), default=0.0)
    road = road_content_frequency(problem)
    for what, f in (("the road's content", road), ("the highest mode", highest_mode)):
        if f > 0 and 1.0 / (f * dt) < STEPS_PER_PERIOD:
            found.append(ValidityWarning(
                "horizon.dt", dt, f"dt = {dt:g} s gives {1.0 / (f * dt):.1f} steps per period of {what} at "
                                  f"{f:.3g} Hz (fewer than {STEPS_PER_PERIOD}); reduce dt to "
                                  f"{dividing_dt(problem.n_steps * dt, 1 / (STEPS_PER_PERIOD * f)):.12g} s (it divides T)"))
    loads = model.static_tyre_loads
    if loads is not None and problem.W.shape[1]:
        from .equilibrium import initial_tyre_load, rest_road_inputs

        load = initial_tyre_load(model, problem.z0, rest_road_inputs(model, problem.road, problem.t0))
        worst = int(np.argmax(np.abs(load) / np.asarray(loads)))
        if load is not None and abs(load[worst]) > INITIAL_LOAD_FRACTION * loads[worst]:
            corner = model.corners[worst] if len(model.corners) == len(loads) else ""
            found.append(ValidityWarning(
                "initial_state", float(load[worst]),
                f"the car does not start at rest on its road: the initial state puts a tyre load of "
                f"{load[worst]:.4g} N{' at corner ' + corner.lstrip('_') if corner else ''} on it at t = "
                f"{problem.t0:g} s, {100 * abs(load[worst]) / loads[worst]:.0f} % of the static load "
                f"(the road is at {rest_road_inputs(model, problem.road, problem.t0)[0]:.4g} m); "
                f"[initial_state] at_rest = true starts it in static equilibrium"))
    if problem.u_max is not None and loads is not None and model.unit(model.input_names[0]) == "N":
        smallest = min(loads)
        if np.min(problem.u_max) < FORCE_LIMIT_FRACTION * smallest:
            found.append(ValidityWarning(
                "actuator.u_max", float(np.min(problem.u_max)),
                f"{np.min(problem.u_max):g} N is less than {100 * FORCE_LIMIT_FRACTION:g} % of the static tyre load "
                f"({smallest:.4g} N): the limit is in newtons, not kilonewtons"))
    peak = float(np.max(np.abs(problem.W[:, 0]))) if problem.W.shape[1] else 0.0
    if peak > ROAD_ELEVATION_LIMIT:
        found.append(ValidityWarning("road", peak, f"the road reaches {peak:.3g} m, beyond any road a vehicle "
                                                   f"drives on ({ROAD_ELEVATION_LIMIT:g} m)"))
    if road > ROAD_FREQUENCY_LIMIT:
        found.append(ValidityWarning("road", road, f"the road's content reaches {road:.3g} Hz, beyond any road a "
                                                   f"vehicle drives on ({ROAD_FREQUENCY_LIMIT:g} Hz: ISO 8608's "
                                                   "shortest wavelength at 50 m/s); are the frequencies in Hz?"))
    return found


def run_warnings(metrics: dict, travel_limit: float = DEFAULT_TRAVEL_LIMIT, label: str = "",
                 linear_tyre: bool = True) -> list[ValidityWarning]:
    """Warnings about a run, from its :func:`ridecontrol.analysis.ride_metrics`.

    ``label`` (e.g. the controller) starts each message. Contact loss is a warning only for a
    linear tyre, which pulls on the road where a real one would leave it.
    """
    found = []
    who = f"{label}: " if label else ""
    contact = metrics.get("contact_loss_fraction")
    if linear_tyre and contact is not None and np.isfinite(contact) and contact > CONTACT_LOSS_LIMIT:
        found.append(ValidityWarning(
            "road", contact, f"{who}the tyre pulls on the road {100 * contact:.1f} % of the time: the linear "
                             "tyre model is not valid there (the wheel would leave the road; try "
                             "[vehicle] tyre = \"unilateral\")"))
    travel = metrics.get("max_suspension_travel")
    if travel is not None and np.isfinite(travel) and travel > travel_limit:
        found.append(ValidityWarning(
            "analysis.travel_limit", travel, f"{who}the suspension travels {travel:.3g} m, beyond the limit of "
                                             f"{travel_limit:g} m"))
    return found
