"""Result objects: a simulated trajectory and the outcome of an optimisation."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["Trajectory", "OptimizationResult", "SimulationDiverged"]


class SimulationDiverged(ArithmeticError):
    """The state left the finite numbers; ``t`` is the end of the step where it did."""

    def __init__(self, t: float):
        self.t = t
        super().__init__(
            f"simulation diverged at t = {t:.6g} s: the state is no longer finite; "
            "reduce dt or check the parameters"
        )


@dataclass(eq=False)
class Trajectory:
    """States, controls and road inputs on the time grid.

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

    @property
    def u_grid(self) -> np.ndarray:
        """Control on the grid, shape (N+1, nu): the last value held to ``t_N``."""
        return np.vstack([self.u, self.u[-1:]]) if len(self.u) else np.zeros((1, self.model.n_inputs))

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

    def peak(self, name: str, t_from: float = 0.0) -> float:
        """``max |signal|`` over ``t >= t_from``."""
        return float(np.max(np.abs(self[name][self.t >= t_from - 1e-12])))


@dataclass(eq=False)
class OptimizationResult:
    """Outcome of :meth:`OptimalControlProblem.solve`.

    Attributes
    ----------
    success : bool
        The stopping test was met.
    status : int
        0 converged, 1 iteration limit, 2 line search failed, 3 interrupted
        (Ctrl-C or callback). A diverging initial control raises :class:`SimulationDiverged`.
    message : str
        What happened, and what to try next if it did not converge.
    method : str
    u : shape (N, nu), the best control found
    trajectory : Trajectory, the state under ``u``
    cost : float, ``J(u)``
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
    n_forward: int = 0
    n_adjoint: int = 0
    n_linesearch_trials: int = 0
    solve_time_s: float = 0.0

    @property
    def iterations(self) -> int:
        return len(self.cost_history) - 1

    def __repr__(self):
        return (f"OptimizationResult(method={self.method!r}, success={self.success}, status={self.status}, "
                f"cost={self.cost:.10g}, iterations={self.iterations}, message={self.message!r})")
