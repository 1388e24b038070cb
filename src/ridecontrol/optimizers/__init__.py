"""Optimisers of the open-loop control, chosen by name (as ``scipy.integrate.solve_ivp``)."""

from __future__ import annotations

import numpy as np

from .descent import conjugate_gradient, steepest_descent
from .gauss_newton import gauss_newton
from .lbfgs import lbfgs
from .objective import IterationInfo, Objective, Stop, deferred_interrupt

__all__ = ["METHODS", "DEFAULT_METHOD", "DEFAULT_BOUNDED_METHOD", "DEFAULT_MAX_ITER", "solve", "IterationInfo"]

#: name -> optimiser(objective, x0, max_iter, tol, gtol) -> (status, message)
METHODS = {
    "steepest": steepest_descent,
    "cg": conjugate_gradient,
    "lbfgs": lbfgs,
    "gn": gauss_newton,
}

#: Iteration limit unless one is given (the paper's steepest descent needs ~640 on its case).
DEFAULT_MAX_ITER = 1000

#: The fastest method that reaches the optimum on the paper's problem ...
DEFAULT_METHOD = "gn"
#: ... and the fastest one that handles the force limit u_max.
DEFAULT_BOUNDED_METHOD = "lbfgs"


def solve(problem, method: str | None = None, u0=None, *, max_iter: int = DEFAULT_MAX_ITER, tol: float = 1e-12,
          gtol: float = 1e-9, callback=None):
    """Minimise the cost of ``problem`` over the open-loop control.

    Parameters
    ----------
    problem : OptimalControlProblem
    method : {"gn", "lbfgs", "cg", "steepest"}, optional
        ``steepest`` is the paper's iterative method; ``cg`` nonlinear conjugate gradient
        (Polak-Ribiere+); ``lbfgs`` scipy's L-BFGS-B, all on the adjoint gradient;
        ``gn`` Gauss-Newton (iterative LQR) with Riccati sweeps, unbounded problems only.
        Default: ``gn``, or ``lbfgs`` when the problem has a force limit.
    u0 : array_like, shape (N, nu), optional
        Warm start; zero control by default.
    max_iter : int
        Iteration limit.
    tol : float
        Stop when the relative decrease ``(J_prev - J) / max(|J_prev|, |J|, 1)`` of one
        iteration falls to ``tol``.
    gtol : float
        Stop when the (projected) gradient norm falls to ``gtol`` times its initial value.
    callback : callable, optional
        ``callback(info: IterationInfo)`` after every iteration; return True to stop.

    Returns
    -------
    OptimizationResult
        Interrupting (Ctrl-C) returns the best control found so far with ``status = 3``.

    Raises
    ------
    SimulationDiverged
        If the simulation under the initial control is not finite.
    """
    if method is None:
        method = DEFAULT_METHOD if problem.u_max is None else DEFAULT_BOUNDED_METHOD
    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    if not (isinstance(max_iter, int) and max_iter >= 1):
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if not tol >= 0 or not gtol >= 0:
        raise ValueError(f"tol and gtol must be >= 0, got tol={tol!r}, gtol={gtol!r}")
    with deferred_interrupt() as interrupted:
        obj = Objective(problem, callback, interrupted)
        x0 = obj.to_x(u0)
        try:
            status, message = METHODS[method](obj, x0, max_iter, tol, gtol)
        except (KeyboardInterrupt, Stop) as stop:
            if obj.best_x is None:
                raise
            why = "interrupted" if isinstance(stop, KeyboardInterrupt) else str(stop)
            status, message = 3, (f"{why} after {len(obj.costs) - 1} iterations: not converged; "
                                  "warm-start from this control to go on")
    if obj.best_x is None or not np.isfinite(obj.best_cost):
        problem.simulate(obj.to_u(x0))  # the initial control diverges: raises SimulationDiverged, naming the time
        from ..safeio import cost_not_finite

        raise cost_not_finite(obj.best_cost)  # a finite simulation whose cost overflows: the weights
    return obj.result(method, status, message)
