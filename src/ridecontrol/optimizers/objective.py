"""The problem seen by an optimiser: a flat vector, its cost and gradient, and bookkeeping.

Optimisers work in ``x = sqrt(dt) * u`` (flattened), where the Euclidean inner product is
the discrete L2 inner product of controls; the problem's conditioning then no longer
depends on the step size.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from .. import interrupts
from ..errors import Stop
from ..results import OptimizationResult, SimulationDiverged, Trajectory

__all__ = ["Objective", "IterationInfo", "Stop", "deferred_interrupt"]


@dataclass(frozen=True)
class IterationInfo:
    """What a ``callback`` receives after each iteration (iteration 0: the initial control)."""

    iteration: int
    cost: float
    grad_norm: float
    step: float
    u: np.ndarray


#: Turn the first Ctrl-C into a flag that the optimiser reads between evaluations (the command's
#: handler and flag, :func:`ridecontrol.interrupts.deferred`): an interrupt never lands inside a
#: compiled sweep, and a solve nested in a study sees one that arrived before it started.
deferred_interrupt = interrupts.deferred


class Objective:
    """Flat-vector view of an :class:`OptimalControlProblem`, with history and counters."""

    def __init__(self, problem, callback=None, interrupted: threading.Event | None = None):
        self.problem = problem
        self.interrupted = interrupted or threading.Event()
        self.scale = np.sqrt(problem.dt)
        self.callback = callback
        self.n_evaluations = 0
        self.extra_trials = 0  # line-search trials that are not evaluations (Gauss-Newton rollouts)
        self.costs: list[float] = []
        self.grad_norms: list[float] = []
        self.steps: list[float] = []
        self.best_x = None
        self.last = None  # (x, J, g) of the latest evaluation
        self._last_sweeps = (-1, None)  # (problem.n_forward, dJ/du) right after it
        self._exact = None  # (x, u) of the latest rollout evaluated: x / scale may round away from u
        self.best_cost = np.inf
        self._start = (problem.n_forward, problem.n_adjoint)
        self._t0 = time.perf_counter()
        if problem.u_max is not None:
            self.lower, self.upper = (np.broadcast_to(b * self.scale, problem.control_shape).ravel().copy()
                                      for b in (problem.u_min, problem.u_max))
        else:
            self.lower = self.upper = None

    def to_x(self, u) -> np.ndarray:
        return self.project(self.problem.as_control(u).ravel() * self.scale)

    def to_u(self, x) -> np.ndarray:
        if self._exact is not None and np.array_equal(x, self._exact[0]):
            return self._exact[1].copy()
        u = (x / self.scale).reshape(self.problem.control_shape)
        # x / scale can land one rounding outside the box: the control itself stays within it
        return u if self.lower is None else np.clip(u, self.problem.u_min, self.problem.u_max)

    def project(self, x) -> np.ndarray:
        return x if self.lower is None else np.clip(x, self.lower, self.upper)

    def __call__(self, x) -> tuple[float, np.ndarray]:
        """Cost and gradient with respect to ``x``; ``(inf, nan)`` if the simulation diverges."""
        return self._evaluate(x, lambda: self.problem.cost_and_gradient(self.to_u(x)))

    def of_rollout(self, U, Z, Y) -> tuple[np.ndarray, float, np.ndarray]:
        """``(x, J, g)`` at the control ``U`` of a rollout ``Z, Y`` the optimiser ran
        (:meth:`~ridecontrol.problem.OptimalControlProblem.cost_and_gradient_of_rollout`): no
        forward sweep. ``to_u(x)`` is then ``U`` itself, the control that rollout applied."""
        x = self.to_x(U)
        J, g = self._evaluate(x, lambda: self.problem.cost_and_gradient_of_rollout(Z, Y, U))
        self._exact = (x.copy(), U.copy())
        return x, J, g

    def _evaluate(self, x, cost_and_gradient) -> tuple[float, np.ndarray]:
        if self.interrupted.is_set() and self.best_x is not None:
            raise Stop("interrupted")
        self.n_evaluations += 1
        try:
            J, G = cost_and_gradient()
            g = G.ravel() / self.scale
            self._last_sweeps = (self.problem.n_forward, G)
        except SimulationDiverged:
            J, g = np.inf, np.full_like(x, np.nan)
        self.last = (np.array(x, copy=True), J, g)
        return J, g

    def projected_gradient_norm(self, x, g) -> float:
        """Norm of the gradient restricted to the free variables (the plain norm if unbounded)."""
        if self.lower is None:
            return float(np.linalg.norm(g))
        step = self.project(x - g) - x
        return float(np.linalg.norm(step))

    def record(self, x, cost, grad_norm, step) -> None:
        """Log one iteration, keep the best point, and ask the callback whether to stop."""
        self.costs.append(float(cost))
        self.grad_norms.append(float(grad_norm))
        self.steps.append(float(step))
        if cost <= self.best_cost:
            self.best_cost, self.best_x = float(cost), np.array(x, copy=True)
        if self.callback is not None:
            info = IterationInfo(len(self.costs) - 1, float(cost), float(grad_norm), float(step), self.to_u(x))
            if self.callback(info):
                raise Stop("stopped by the callback")
        if self.interrupted.is_set():
            raise Stop("interrupted")

    def result(self, method: str, status, message: str) -> OptimizationResult:
        p = self.problem
        u = self.to_u(self.best_x)
        elapsed = time.perf_counter() - self._t0
        counts = (p.n_forward - self._start[0], p.n_adjoint - self._start[1])
        # after the counts: bookkeeping, not optimiser work; the sweeps of the best point are reused
        # if they were the problem's latest (as they are after a Gauss-Newton iteration)
        n_forward, gradient = self._last_sweeps
        if n_forward == p.n_forward and np.array_equal(self.last[0], self.best_x):
            trajectory = Trajectory(p.model, p.t, p.last_rollout.z, u, p.W[::2])
        else:
            gradient = p.gradient(u)
            trajectory = p.simulate(u)
        return OptimizationResult(
            success=status == 0, status=status, message=message, method=method, u=u,
            trajectory=trajectory, cost=self.best_cost, gradient=gradient,
            cost_history=np.array(self.costs), grad_norm_history=np.array(self.grad_norms),
            step_history=np.array(self.steps), n_forward=counts[0], n_adjoint=counts[1],
            n_linesearch_trials=max(self.n_evaluations - len(self.costs), 0) + self.extra_trials,
            solve_time_s=elapsed,
        )
