"""Optimisers of the open-loop control, chosen by name or class (as ``scipy.integrate.solve_ivp``).

:data:`METHODS` is the registry; :func:`register_method` adds an :class:`Optimizer` subclass.
"""

from __future__ import annotations

import numpy as np

from ..params import ConfigError, validated
from .base import (DEFAULT_BOUNDED_METHOD, DEFAULT_MAX_ITER, DEFAULT_METHOD, METHODS,
                   Optimizer, SolverOptions, Status, register_method, resolve_method)
from .descent import ConjugateGradient, SteepestDescent
from .gauss_newton import GaussNewton
from .lbfgs import LBFGS
from .objective import IterationInfo, Objective, Stop, deferred_interrupt

__all__ = ["METHODS", "DEFAULT_METHOD", "DEFAULT_BOUNDED_METHOD", "DEFAULT_MAX_ITER", "solve", "IterationInfo",
           "Optimizer", "SolverOptions", "Status", "register_method", "resolve_method",
           "GaussNewton", "LBFGS", "ConjugateGradient", "SteepestDescent"]


def solve(problem, method=None, u0=None, *, options: SolverOptions | None = None, callback=None, **settings):
    """Minimise the cost of ``problem`` over the open-loop control.

    Parameters
    ----------
    problem : OptimalControlProblem
    method : str or Optimizer subclass, optional
        ``"steepest"`` is the paper's iterative method; ``"cg"`` nonlinear conjugate gradient
        (Polak-Ribiere+); ``"lbfgs"`` scipy's L-BFGS-B, all on the adjoint gradient;
        ``"gn"`` Gauss-Newton (iterative LQR) with Riccati sweeps, a force limit by a
        box-constrained QP per stage (control-limited DDP). Default: ``gn``.
    u0 : array_like, shape (N, nu), optional
        Warm start; zero control by default.
    options : SolverOptions, optional
        ``max_iter`` (alias ``maxiter``), ``tol`` and ``gtol``; or give them as keywords:
    max_iter : int
        Iteration limit (default 1000).
    tol : float
        Stop when the relative decrease ``(J_prev - J) / max(|J_prev|, |J|, 1)`` of one
        iteration falls to ``tol`` (default 1e-12).
    gtol : float
        Stop when the (projected) gradient norm falls to ``gtol`` times its initial value
        (default 1e-9).
    callback : callable, optional
        ``callback(info: IterationInfo)`` after every iteration; return True to stop.

    Returns
    -------
    OptimizationResult
        Interrupting (Ctrl-C) returns the best control found so far with
        ``status = Status.INTERRUPTED``. A study that solves as one of its steps passes that on
        (:func:`ridecontrol.interrupts.raise_if_interrupted`); inside a command that was
        interrupted, a further solve raises :class:`ridecontrol.Interrupted` at once.

    Raises
    ------
    ConfigError
        For an unknown method or option, or a method that cannot take the problem's force limit.
    SimulationDiverged
        If the simulation under the initial control is not finite.
    """
    if options is None:
        options = validated(SolverOptions, "", **settings)
    elif settings:
        raise ConfigError(next(iter(settings)), "give the solver settings either in options or as keywords")
    method = options.method if method is None else method
    cls = resolve_method(method, problem.u_max is not None)
    with deferred_interrupt() as interrupted:
        obj = Objective(problem, callback, interrupted)
        x0 = obj.to_x(u0)
        try:
            outcome = cls(obj, options).run(x0)
        except (KeyboardInterrupt, Stop) as stop:
            if obj.best_x is None:
                raise
            why = "interrupted" if isinstance(stop, KeyboardInterrupt) else str(stop)
            outcome = Status.INTERRUPTED, (f"{why} after {len(obj.costs) - 1} iterations: not converged; "
                                           "warm-start from this control to go on")
    if outcome is None or obj.best_x is None or not np.isfinite(obj.best_cost):
        problem.simulate(obj.to_u(x0))  # the initial control diverges: raises SimulationDiverged, naming the time
        from ..errors import cost_not_finite

        raise cost_not_finite(obj.best_cost)  # a finite simulation whose cost overflows: the weights
    return obj.result(cls.name, *outcome)
