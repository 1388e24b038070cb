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


def check_record_memory(model, record: Record, substeps: int, n_theta: int, n_signals: int) -> None:
    """Refuse (:func:`ridecontrol.budget.check_memory`, under ``horizon.dt``) a record whose simulation
    would not fit: the inputs, states, rates and (with sensitivities) stage states on the RK4 grid
    (``substeps`` per sample), and the states, signals, sensitivities and the fit's residual
    Jacobians (a few kept) at the samples."""
    from ..budget import check_memory

    n_steps = (record.n - 1) * substeps
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    grid = 8 * ((n_steps + 1) * (nu + nz * (2 + 3 * (n_theta > 0))) + (2 * n_steps + 1) * (2 * nw + 1))
    samples = 8 * record.n * (nz + nz * n_theta + 12 * n_signals * (1 + n_theta))
    check_memory(grid + samples, "horizon.dt", f"simulating the record of {record.n} samples with {substeps} "
                                               f"RK4 steps of dt per sample ({n_steps:.4g} steps)")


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
        check_record_memory(model, record, self.substeps, len(keys), len(record.signals if signals is None
                                                                       else signals))
        self.record = record
        self.keys = tuple(keys)
        params, states = split_keys(model, self.keys)
        self.cols = np.array([model.parameters.index(k) for k in params] + [-1] * len(states), dtype=np.int64)
        self.S0 = np.zeros((model.n_states, len(self.keys)))
        for j, name in enumerate(states):
            self.S0[model.state_index(name), len(params) + j] = 1.0
        self.U, self.W = simulation_inputs(model, record, self.substeps)
        # the sweep's work on the RK4 grid, kept between runs (fresh pages cost a sweep some 15 %):
        # the states and their rates, and with sensitivities the stage states
        n_steps = self.U.shape[0] - 1
        self._grid = np.empty((2, n_steps + 1, model.n_states))
        self._stages = np.empty((n_steps if self.keys else 0, 3, model.n_states))
        measurable = model.measurable()
        self.signals = tuple(record.signals if signals is None else signals)
        for name in self.signals:
            if name not in measurable and name not in model.nonlinear_outputs:
                raise ConfigError("identify.signals", f"{name!r} is not a signal of {model.name}; "
                                                      f"choose from {list(model.record_signals())}")
        # the kernel forms the linear signals C z + D f; a nonlinear output is formed after it from the
        # states and their sensitivities at the samples, which the kernel then also gives (as signals C = I)
        self.linear = tuple(n for n in self.signals if n in measurable)
        self.nonlinear = tuple(n for n in self.signals if n not in measurable)
        rows = [measurable[n] for n in self.linear]
        if self.nonlinear:
            eye = np.eye(model.n_states)
            rows += [(eye[i], np.zeros(model.n_states)) for i in range(model.n_states)]
        shape = (len(rows), model.n_states)
        self.C = np.array([c for c, _ in rows], dtype=float).reshape(shape)
        self.D = np.array([d for _, d in rows], dtype=float).reshape(shape)
        self.param_cols = np.array([c for c in self.cols if c >= 0], dtype=np.int64)
        self.n_runs = 0
        self.n_sensitivity_runs = 0

    def states(self, model, z0, sensitivities: bool = True):
        """``(Z, y, dy)`` at the samples: states (n, nz), signals (n, nsignals) and, with ``sensitivities``,
        ``dy/dtheta`` (nsignals, n, ntheta) (:func:`ridecontrol.kernels.sensitivity.sensitivity_sweep`, with
        no ``theta`` without sensitivities)."""
        n, nz, nsig = self.record.n, model.n_states, len(self.signals)
        z0 = np.ascontiguousarray(z0, dtype=float)
        Z, y = np.empty((n, nz)), np.empty((n, nsig))
        self.n_runs += 1
        if sensitivities:
            self.n_sensitivity_runs += 1
            S0, cols = self.S0, self.cols
            n_dfdp = 0  # dfdp's columns: none, all, or all but the last (Model.dfdp) when the fit leaves it alone
            if np.any(cols >= 0):
                n_dfdp = len(model.parameters) - (len(model.parameters) - 1 not in cols)
        else:
            S0, cols, n_dfdp = np.zeros((nz, 0)), np.zeros(0, dtype=np.int64), 0
        n_kernel = self.C.shape[0]
        y_kernel, dy_kernel = (y, np.empty((nsig, n, S0.shape[1]))) if not self.nonlinear else \
            (np.empty((n, n_kernel)), np.empty((n_kernel, n, S0.shape[1])))
        grid, stages = self._grid, self._stages if S0.shape[1] else self._stages[:0]
        failed = sensitivity_sweep(model.rhs, model.jac, model.dfdp if n_dfdp else no_dfdp, z0, S0, self.U, self.W,
                                   model.p, self.dt, cols, n_dfdp, self.substeps, self.C, self.D, grid[0], grid[1],
                                   stages, Z, y_kernel, dy_kernel)
        if failed >= 0:
            raise SimulationDiverged(float(self.record.t[0] + (failed + 1) * self.dt))
        if not self.nonlinear:
            return Z, y, dy_kernel if sensitivities else None
        return (Z, *self._with_nonlinear(model, Z, y, y_kernel, dy_kernel, sensitivities))

    def _with_nonlinear(self, model, Z, y, y_kernel, dy_kernel, sensitivities):
        """The signals in :attr:`signals` order, the nonlinear ones ``g(z, u, w; theta)`` with the
        derivatives ``g_z S + g_theta`` (``S``: the kernel's state rows, after the linear signals)."""
        n_linear = len(self.linear)
        S = dy_kernel[n_linear:]  # (nz, n, ntheta)
        dy = np.empty((len(self.signals), self.record.n, S.shape[2])) if sensitivities else None
        U, W = self.U[:: self.substeps], self.W[:: 2 * self.substeps]  # at the samples
        cols = self.param_cols if sensitivities else np.zeros(0, dtype=np.int64)
        for q, name in enumerate(self.signals):
            if name in self.linear:
                k = self.linear.index(name)
                y[:, q] = y_kernel[:, k]
                if sensitivities:
                    dy[q] = dy_kernel[k]
                continue
            value, dz, dtheta = model.nonlinear_output(name, Z, U, W, cols)
            y[:, q] = value
            if sensitivities:
                dy[q] = np.einsum("ni,int->nt", dz, S)
                dy[q, :, : cols.size] += dtheta  # the parameters come first in theta, the initial states after
        return y, dy

    def run(self, model, z0, sensitivities: bool = True):
        """Simulated signals ``y`` (n, nsignals) and, with ``sensitivities``, ``dy/dtheta`` (n, nsignals, ntheta)
        (a view of the kernel's signal-by-signal array)."""
        _, y, dy = self.states(model, z0, sensitivities)
        return y, None if dy is None else dy.transpose(1, 0, 2)
