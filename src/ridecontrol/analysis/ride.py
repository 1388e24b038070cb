"""Ride metrics of a trajectory: comfort, suspension travel, road holding, actuator effort.

All averages are over the grid samples with ``t >= t_from`` (the whole horizon by
default); forces use the control held on each step (:attr:`Trajectory.u_grid`). The
fraction of time at the force bound and the mean power count the steps that start in the
window (each holds one value of ``u``): the power is the work the held force does over each
step, ``u_k (d_{k+1} - d_k)``, exact for a force held on ``[t_k, t_k+1)``, divided by the time.
"""

from __future__ import annotations

import numpy as np

from .iso2631 import K_ROTATION, WE, WK, weighting_filter, wk_filter

__all__ = ["ride_metrics", "METRICS", "ROTATION_METRICS", "metric_columns", "rotation_columns", "at_bound_fraction"]

#: name -> (unit, description), in the order tables list them.
METRICS: dict[str, tuple[str, str]] = {
    "rms_body_acceleration": ("m/s^2", "RMS body acceleration"),
    "peak_body_acceleration": ("m/s^2", "peak |body acceleration|"),
    "wk_rms_body_acceleration": ("m/s^2", "ISO 2631-1 Wk-weighted RMS body acceleration a_w at the seat (half-car: "
                                          "below [vehicle] seat_x, the centre of mass by default; NaN when dt > 5 ms: "
                                          "the filter needs 200 samples per second)"),
    "rms_roll_acceleration": ("rad/s^2", "RMS body roll acceleration (full car; 0 for a model without roll)"),
    "rms_suspension_travel": ("m", "RMS suspension deflection (x2 - x1 for the quarter-car; worst corner)"),
    "max_suspension_travel": ("m", "max |suspension deflection| (worst corner)"),
    "rms_tyre_load_ratio": ("-", "RMS dynamic tyre load / static tyre load ((m1 + m2) g for the quarter-car)"),
    "contact_loss_fraction": ("-", "fraction of time with total tyre load <= 0"),
    "rms_force": ("N", "RMS actuator force"),
    "peak_force": ("N", "peak |actuator force|"),
    "mean_power": ("W", "mean actuator power: work of the held force u_k (d_k+1 - d_k) per time, d the "
                        "suspension deflection (x2 - x1); > 0 the actuator supplies energy"),
    "at_bound_fraction": ("-", "fraction of time with |u| at the force bound u_max"),
}


#: The ISO 2631-1 comfort metrics of the body's rotations, only for a model that outputs them
#: (pitch: half and full car; roll: full car), in :data:`METRICS`' form. NaN when dt > 5 ms.
ROTATION_METRICS: dict[str, tuple[str, str]] = {
    "we_rms_pitch_acceleration": ("rad/s^2", "ISO 2631-1 We-weighted RMS body pitch acceleration (rotation ry)"),
    "we_rms_roll_acceleration": ("rad/s^2", "ISO 2631-1 We-weighted RMS body roll acceleration (rotation rx)"),
    "vibration_total_value": ("m/s^2", "ISO 2631-1 point vibration total value at the seat over the axes the model has: "
                                       "sqrt(a_w(Wk)^2 + (0.40 m/rad a_w,pitch)^2 + (0.63 m/rad a_w,roll)^2) "
                                       "(no fore-aft, lateral or yaw motion in the model)"),
}


#: The rotation each of :data:`ROTATION_METRICS` weighs (the vibration total value: any).
_ROTATION_OF = {"we_rms_pitch_acceleration": "pitch", "we_rms_roll_acceleration": "roll"}


def rotation_columns(model) -> dict[str, tuple[str, str]]:
    """The :data:`ROTATION_METRICS` of ``model`` (a model or its class), in their order: We-weighted
    pitch and roll for the rotations it outputs (:attr:`~ridecontrol.models.base.Model.body_rotations`),
    and the vibration total value; none for a model without rotations (the quarter-car)."""
    rotations = getattr(model, "body_rotations", ())
    if not rotations:
        return {}
    return {k: v for k, v in ROTATION_METRICS.items() if k not in _ROTATION_OF or _ROTATION_OF[k] in rotations}


def metric_columns(input_unit: str = "N") -> dict[str, tuple[str, str]]:
    """:data:`METRICS` for a car whose input is in ``input_unit``: :data:`METRICS` itself for a force [N];
    for another input (an MR damper's voltage command [V]) the effort metrics in its unit, and u times
    the deflection rate, which is then no power."""
    if input_unit == "N":
        return METRICS
    return METRICS | {
        "rms_force": (input_unit, "RMS input u"),
        "peak_force": (input_unit, "peak |input u|"),
        "mean_power": (f"{input_unit} m/s", "mean of the held input u_k times (d_k+1 - d_k) per time, d the "
                                            "suspension deflection: not a power, the input is not a force"),
        "at_bound_fraction": ("-", "fraction of time with |u| at the input bound u_max"),
    }


def at_bound_fraction(u, u_max, rtol: float = 1e-9) -> float:
    """Fraction of samples of ``u`` (n,) or (n, nu) with some ``|u| >= u_max (1 - rtol)``; 0 without a bound."""
    u = np.asarray(u, dtype=float)
    if u_max is None or u.size == 0:
        return 0.0
    at = np.abs(u) >= np.asarray(u_max) * (1.0 - rtol)
    return float(np.mean(at if at.ndim == 1 else at.any(axis=1)))


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _rotation_metrics(trajectory, dt, keep, vertical: float) -> dict[str, float]:
    """:data:`ROTATION_METRICS` of the rotations its model declares (``body_rotations``; none without
    pitch or roll), with ``vertical`` the seat's a_w (NaN: the filters cannot run at this ``dt``)."""
    axes = getattr(trajectory.model, "body_rotations", ())
    outputs = trajectory.outputs
    missing = [f"{a}_acceleration" for a in axes if f"{a}_acceleration" not in outputs]
    if missing:
        raise ValueError(f"model {trajectory.model.name!r} declares body_rotations {tuple(axes)} but does not "
                         f"output {', '.join(missing)}")
    if not axes:
        return {}
    if np.isnan(vertical):
        return {f"we_rms_{a}_acceleration": float("nan") for a in axes} | {"vibration_total_value": float("nan")}
    aw = {a: _rms(weighting_filter(trajectory[f"{a}_acceleration"], dt, WE, "We")[keep]) for a in axes}
    # Eq. (10): the rotations enter as k a_w [m/s^2], k of the seat surface for comfort (8.2.2)
    total = np.sqrt(vertical ** 2 + sum((K_ROTATION[a] * aw[a]) ** 2 for a in axes))
    return {f"we_rms_{a}_acceleration": aw[a] for a in axes} | {"vibration_total_value": float(total)}


def ride_metrics(trajectory, u_max=None, t_from: float = 0.0) -> dict[str, float]:
    """The :data:`METRICS` of a trajectory.

    Parameters
    ----------
    trajectory : Trajectory
        Of a model whose ``outputs`` give ``body_acceleration`` and, per corner (suffixes
        ``model.corners``, one per input), ``deflection`` and
        ``tyre_load`` (dynamic, [N]), and which has ``static_tyre_loads`` [N].
    u_max : float, optional
        Actuator force limit [N], for ``at_bound_fraction``.
    t_from : float
        Start of the averaging window [s]. The Wk filter runs over the whole record
        (from rest) and is averaged over the window.

    Returns
    -------
    dict
        Metric name -> value, in SI units (see :data:`METRICS`; a model with body pitch or roll
        adds :data:`ROTATION_METRICS`, before them). With several corners,
        travel, tyre load and force metrics are those of the worst corner, contact is
        lost when any tyre leaves the road, and the power is the total.
    """
    keep = trajectory.t >= t_from - 1e-12
    dt = float(trajectory.t[1] - trajectory.t[0])
    model = trajectory.model
    # ISO 2631-1 at the seat, where the model names one (the half-car's seat_x); else the body
    acc = trajectory["seat_acceleration" if "seat_acceleration" in trajectory.outputs else "body_acceleration"]
    u = trajectory.u_grid[keep]
    deflection = [trajectory[f"deflection{c}"] for c in model.corners]
    travel = [d[keep] for d in deflection]
    steps = keep[:-1]  # the steps k whose held force u_k acts in the window
    static = model.static_tyre_loads
    if static is None:  # a model without tyres: no road-holding metrics
        tyre, static = [np.full(keep.sum(), np.nan) for _ in model.corners], [np.nan] * len(model.corners)
    else:
        tyre = [trajectory[f"tyre_load{c}"][keep] for c in model.corners]
    wk_ok = 1.0 / dt >= 2 * WK["f2"]
    # a_w above each corner too (the body points an objective's per-corner terms weight), with corners
    above = {f"wk_rms_body_acceleration{c}": _rms(wk_filter(trajectory[f"body_acceleration{c}"], dt)[keep])
             if wk_ok else float("nan") for c in model.corners if c and len(model.corners) > 1}
    a_w = _rms(wk_filter(acc, dt)[keep]) if wk_ok else float("nan")
    return above | _rotation_metrics(trajectory, dt, keep, a_w) | {
        "rms_body_acceleration": _rms(acc[keep]),
        "peak_body_acceleration": float(np.max(np.abs(acc[keep]))),
        "wk_rms_body_acceleration": a_w,
        # a model without roll (quarter-car, half-car) does not roll: 0
        "rms_roll_acceleration": _rms(trajectory["roll_acceleration"][keep])
        if "roll_acceleration" in trajectory.outputs else 0.0,
        "rms_suspension_travel": max(_rms(d) for d in travel),
        "max_suspension_travel": max(float(np.max(np.abs(d))) for d in travel),
        "rms_tyre_load_ratio": max(_rms(f) / f0 for f, f0 in zip(tyre, static)),
        "contact_loss_fraction": float(np.mean(np.any([f0 + f <= 0.0 for f, f0 in zip(tyre, static)], axis=0)))
        if model.static_tyre_loads is not None else float("nan"),
        "rms_force": max(_rms(ui) for ui in u.T),
        "peak_force": float(np.max(np.abs(u))),
        "mean_power": float(sum(np.sum(ui[steps] * np.diff(d)[steps]) for ui, d in zip(trajectory.u.T, deflection))
                            / (steps.sum() * dt)),
        # over the N steps: u has one value per step (u_grid repeats the last one at t_N)
        "at_bound_fraction": at_bound_fraction(trajectory.u[steps], u_max),
    }
