"""Result objects: a simulated trajectory and the outcome of an optimisation."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import SimulationDiverged

__all__ = ["Trajectory", "OptimizationResult", "SimulationDiverged"]




def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False, repr=False)
class Trajectory:
    """States, controls and road inputs on the time grid (immutable: its arrays are read-only).

    Attributes
    ----------
    model : Model
    t : shape (N+1,), grid times [s]
    z : shape (N+1, nz), states in ``model.state_names`` order
    u : shape (N, nu), control held on ``[t_k, t_k+1)``
    w : shape (N+1, nw), road inputs at the grid times
    """

    model: object
    t: np.ndarray
    z: np.ndarray
    u: np.ndarray
    w: np.ndarray

    def __post_init__(self):
        for name in ("t", "z", "u", "w"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def __repr__(self):
        return (f"Trajectory(model={self.model.name!r}, t=[{self.t[0]:g}, {self.t[-1]:g}] s, "
                f"n_steps={len(self.u)}, states={self.model.state_names})")

    @cached_property
    def u_grid(self) -> np.ndarray:
        """Control on the grid, shape (N+1, nu): the last value held to ``t_N``."""
        u = np.vstack([self.u, self.u[-1:]]) if len(self.u) else np.zeros((1, self.model.n_inputs))
        u.flags.writeable = False
        return u

    @cached_property
    def outputs(self) -> dict[str, np.ndarray]:
        """Derived signals of the model (forces, deflections, accelerations) on the grid."""
        return self.model.outputs(self.z, self.u_grid, self.w)

    def __getitem__(self, name: str) -> np.ndarray:
        """A state, input, road input or derived output by name, on the grid."""
        m = self.model
        if name in m.state_names:
            return self.z[:, m.state_names.index(name)]
        if name in m.input_names:
            return self.u_grid[:, m.input_names.index(name)]
        if name in m.road_input_names:
            return self.w[:, m.road_input_names.index(name)]
        if name in self.outputs:
            return self.outputs[name]
        raise KeyError(f"no signal {name!r}; try one of {self.signal_names}")

    @property
    def signal_names(self) -> tuple[str, ...]:
        m = self.model
        return (*m.state_names, *m.input_names, *m.road_input_names, *self.outputs)

    def table(self) -> tuple[list[str], np.ndarray]:
        """Columns ``t, <states>, <inputs>, <road elevations>`` and their values."""
        m = self.model
        road_cols = [i for i, name in enumerate(m.road_input_names) if not name.endswith("dot")]
        names = ["t", *m.state_names, *m.input_names, *(m.road_input_names[i] for i in road_cols)]
        return names, np.column_stack([self.t, self.z, self.u_grid, self.w[:, road_cols]])

    def units(self) -> dict[str, str]:
        """Signal name -> unit, for every signal of :attr:`signal_names`."""
        return {"t": "s", **{name: self.model.unit(name) for name in self.signal_names}}

    def to_dataframe(self):
        """Every signal (states, inputs, road inputs, derived outputs) as a pandas DataFrame.

        Indexed by time ``t`` [s]; ``df.attrs["units"]`` maps each column to its unit.
        Needs pandas.
        """
        import pandas as pd

        df = pd.DataFrame({name: np.asarray(self[name]) for name in self.signal_names},
                          index=pd.Index(self.t, name="t"))
        df.attrs["units"] = self.units()
        df.attrs["model"] = self.model.name
        return df

    def to_xarray(self):
        """Every signal as an xarray ``Dataset`` over ``t``, each variable with a ``units`` attribute.

        Needs xarray.
        """
        import xarray as xr

        units = self.units()
        return xr.Dataset({name: ("t", np.asarray(self[name]), {"units": units[name]}) for name in self.signal_names},
                          coords={"t": ("t", self.t, {"units": "s"})}, attrs={"model": self.model.name})

    def peak(self, name: str, t_from: float = 0.0) -> float:
        """``max |signal|`` over ``t >= t_from``."""
        return float(np.max(np.abs(self[name][self.t >= t_from - 1e-12])))


@dataclass(frozen=True, eq=False, repr=False)
class OptimizationResult:
    """Outcome of :meth:`OptimalControlProblem.solve`, immutable.

    Besides its own names it answers to those of ``scipy.optimize.OptimizeResult``:
    ``x`` (= ``u``), ``fun`` (= ``cost``), ``jac`` (= ``gradient``), ``nit``
    (= ``iterations``), ``nfev`` (forward sweeps), ``njev`` (adjoint sweeps).

    Attributes
    ----------
    success : bool
        A stopping test was met.
    status : Status
        ``CONVERGED``, ``MAX_ITER``, ``NO_DECREASE`` or ``INTERRUPTED`` (Ctrl-C, SIGTERM or
        the callback); see :class:`ridecontrol.optimizers.Status`. A diverging initial control
        raises :class:`SimulationDiverged`.
    message : str
        What happened, and what to try next if it did not converge.
    method : str
    u : shape (N, nu), the best control found
    trajectory : Trajectory, the state under ``u``
    cost : float, ``J(u)``
    gradient : shape (N, nu), ``dJ/du`` at ``u``
    cost_history, grad_norm_history, step_history : shape (iterations + 1,)
        Per iteration, starting with the initial control (step 0 there).
    n_forward, n_adjoint, n_linesearch_trials : int, work counters
    solve_time_s : float, wall time [s]
    """

    success: bool
    status: int
    message: str
    method: str
    u: np.ndarray
    trajectory: Trajectory
    cost: float
    cost_history: np.ndarray
    grad_norm_history: np.ndarray
    step_history: np.ndarray
    gradient: np.ndarray | None = None
    n_forward: int = 0
    n_adjoint: int = 0
    n_linesearch_trials: int = 0
    solve_time_s: float = 0.0

    def __post_init__(self):
        for name in ("u", "cost_history", "grad_norm_history", "step_history", "gradient"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen(getattr(self, name)))

    @property
    def iterations(self) -> int:
        return len(self.cost_history) - 1

    # scipy.optimize.OptimizeResult's names
    x = property(lambda self: self.u, doc="The best control, as scipy names it (= ``u``).")
    fun = property(lambda self: self.cost, doc="``J(x)`` (= ``cost``).")
    jac = property(lambda self: self.gradient, doc="``dJ/du`` at ``x`` (= ``gradient``).")
    nit = property(lambda self: self.iterations, doc="Iterations (= ``iterations``).")
    nfev = property(lambda self: self.n_forward, doc="Forward sweeps (cost evaluations).")
    njev = property(lambda self: self.n_adjoint, doc="Adjoint sweeps (gradient evaluations).")

    def __repr__(self):
        status = getattr(self.status, "name", self.status)
        return (f"OptimizationResult(method={self.method!r}, success={self.success}, status={status}, "
                f"cost={self.cost:.10g}, iterations={self.iterations}, message={self.message!r})")
