"""A model simulated along a record, with the sensitivities of the measured signals."""

from __future__ import annotations

import numpy as np

from ..kernels.sensitivity import no_dfdp, sensitivity_sweep
from ..params import ConfigError
from ..results import SimulationDiverged
from .record import Record, simulation_inputs

__all__ = ["RecordSimulator", "split_keys"]


def split_keys(model, keys) -> tuple[list[str], list[str]]:
    """``keys`` as (model parameters, initial states); :class:`ConfigError` for any other key."""
    params, states = [], []
    for key in keys:
        section, _, name = key.partition(".")
        if section == "initial_state" and name in model.state_names:
            states.append(name)
        elif key in model.parameters:
            params.append(key)
        else:
            raise ConfigError("identify.parameters", f"{key!r} cannot be fitted on {model.name}; the parameters are "
                                                      f"{list(model.parameters)} and initial_state.<state> for the "
                                                      f"states {list(model.state_names)}")
    if params and model.dfdp is None:
        raise ConfigError("identify.parameters", f"{model.name} has no compiled dfdp: only initial states can be fitted")
    return params, states


class RecordSimulator:
    """Simulate models of one kind along ``record`` with RK4 steps of ``dt`` (a whole fraction of its interval).

    Parameters
    ----------
    model : Model
        Fixes the kind (the functions and the signals); :meth:`run` takes the parameters.
    record : Record
    dt : float
        RK4 step [s]; ``record.dt / dt`` must be a whole number (the sub-steps per sample).
    keys : sequence of str
        The ``theta`` of the sensitivities: model parameters and ``initial_state.<state>``.
    signals : sequence of str
        Measured signals simulated (states or :attr:`Model.measurable_outputs`).
    """

    def __init__(self, model, record: Record, dt: float, keys=(), signals=None):
        ratio = record.dt / dt
        self.substeps = int(round(ratio))
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-6 * ratio:
            raise ConfigError("horizon.dt", f"the record's sample interval {record.dt:.9g} s must be a whole multiple "
                                            f"of the step dt = {dt:.9g} s")
        self.dt = record.dt / self.substeps
        self.record = record
        self.keys = tuple(keys)
        params, states = split_keys(model, self.keys)
        self.cols = np.array([model.parameters.index(k) for k in params] + [-1] * len(states), dtype=np.int64)
        self.S0 = np.zeros((model.n_states, len(self.keys)))
        for j, name in enumerate(states):
            self.S0[model.state_index(name), len(params) + j] = 1.0
        self.U, self.W = simulation_inputs(model, record, self.substeps)
        measurable = model.measurable()
        self.signals = tuple(record.signals if signals is None else signals)
        for name in self.signals:
            if name not in measurable:
                raise ConfigError("identify.signals", f"{name!r} is not a signal of {model.name}; "
                                                      f"choose from {list(measurable)}")
        self.C = np.array([measurable[n][0] for n in self.signals]).reshape(len(self.signals), model.n_states)
        self.D = np.array([measurable[n][1] for n in self.signals]).reshape(len(self.signals), model.n_states)
        self.n_runs = 0

    def states(self, model, z0, sensitivities: bool = True):
        """``(Z, S, F, dF)`` at the samples (see :func:`ridecontrol.kernels.sensitivity.sensitivity_sweep`)."""
        n, nz = self.record.n, model.n_states
        nt = len(self.keys) if sensitivities else 0
        Z, F = np.empty((n, nz)), np.empty((n, nz))
        S, dF = np.empty((n, nz, nt)), np.empty((n, nz, nt))
        uses_dfdp = sensitivities and bool(np.any(self.cols >= 0))
        dfdp = model.dfdp if uses_dfdp else no_dfdp
        n_dfdp = len(model.parameters) if uses_dfdp else 0
        self.n_runs += 1
        failed = sensitivity_sweep(model.rhs, model.jac, dfdp, np.ascontiguousarray(z0, dtype=float),
                                   np.ascontiguousarray(self.S0[:, :nt]), self.U, self.W, model.p, self.dt,
                                   self.cols[:nt], n_dfdp, self.substeps, Z, S, F, dF)
        if failed >= 0:
            raise SimulationDiverged(float(self.record.t[0] + (failed + 1) * self.dt))
        return Z, S, F, dF

    def run(self, model, z0, sensitivities: bool = True):
        """Simulated signals ``y`` (n, nsignals) and, with ``sensitivities``, ``dy/dtheta`` (n, nsignals, ntheta)."""
        Z, S, F, dF = self.states(model, z0, sensitivities)
        y = Z @ self.C.T + F @ self.D.T
        if not sensitivities:
            return y, None
        dy = np.einsum("nit,si->nst", S, self.C) + np.einsum("nit,si->nst", dF, self.D)
        return y, dy
