"""The solver contract: options, outcomes and the base class every optimiser derives from.

As scipy's ``OdeSolver`` owns ``step()`` and its status while each method implements
``_step_impl``, :class:`Optimizer` owns start-up (the initial evaluation and record),
recording and the stopping tests; a method implements :meth:`Optimizer.iterate`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from enum import IntEnum
from typing import Annotated, ClassVar

import numpy as np
from pydantic import AliasChoices, Field, Strict, field_validator
from pydantic.dataclasses import dataclass

from ..params import STRICT, ConfigError, Iterations, NonNegative
from ..registry import Registry
from .objective import Objective

__all__ = ["Status", "SolverOptions", "Optimizer", "METHODS", "register_method", "resolve_method",
           "DEFAULT_METHOD", "DEFAULT_BOUNDED_METHOD", "DEFAULT_MAX_ITER", "Method", "MaxIter", "Tol", "known_method"]

#: Iteration limit unless one is given (the paper's steepest descent needs ~640 on its case).
DEFAULT_MAX_ITER = 1000
#: The fastest method that reaches the optimum on the paper's problem ...
DEFAULT_METHOD = "gn"
#: ... and the fastest one with the force limit u_max (Gauss-Newton with a box-constrained
#: QP per stage: faster than L-BFGS-B on examples/paper_3kN.toml and the bounded half-car,
#: benchmarks/bench_solver.py)
DEFAULT_BOUNDED_METHOD = "gn"


class Status(IntEnum):
    """How an optimisation ended (``OptimizationResult.status``)."""

    CONVERGED = 0
    """A stopping test was met."""
    MAX_ITER = 1
    """The iteration limit was reached: raise ``max_iter`` or warm-start from the result."""
    NO_DECREASE = 2
    """No step lowered the cost: the result is the best control found."""
    INTERRUPTED = 3
    """Ctrl-C, SIGTERM or the callback stopped it: warm-start from the result to go on."""


#: name -> optimiser class, the registry behind ``solve(method=...)``.
def resolve_method(method, bounded: bool, key: str = "method") -> type["Optimizer"]:
    """The optimiser class for ``method`` (a name, a class or ``None`` for the default).

    The one place of the rule that a method without bounds (``handles_bounds = False``) cannot
    take a force limit, and of the default with and without one. Errors are
    :class:`ConfigError` under ``key``.
    """
    if method is None:
        method = DEFAULT_BOUNDED_METHOD if bounded else DEFAULT_METHOD
    if isinstance(method, type) and issubclass(method, Optimizer):
        cls = method
    elif isinstance(method, str) and method in METHODS:
        cls = METHODS[method]
    else:
        raise ConfigError(key, f"must be one of {sorted(METHODS)} or an Optimizer class, got {method!r}")
    if bounded and not cls.handles_bounds:
        bounded_ones = [name for name, c in METHODS.items() if c.handles_bounds]
        raise ConfigError(key, f"{cls.name} does not handle the force limit [actuator] u_max (nor an MR "
                               f"damper's input range [0, v_max]); "
                               f"use {', '.join(bounded_ones)} ({DEFAULT_BOUNDED_METHOD} is the default then)")
    return cls


#: Field types of the solver settings, for every settings class that holds them.
Method = str | None
MaxIter = Iterations
Tol = NonNegative


@dataclass(frozen=True, config=STRICT)
class SolverOptions:
    """Settings of an optimisation, shared by the library, the controllers, sweeps and the CLI.

    ``maxiter`` is accepted for ``max_iter``, as scipy spells it.
    """

    method: Method = None
    """Optimiser: gn, lbfgs, cg or steepest (the paper's); gn when omitted."""
    max_iter: MaxIter = Field(default=DEFAULT_MAX_ITER, validation_alias=AliasChoices("max_iter", "maxiter"))
    """Iteration limit [-]."""
    tol: Tol = 1e-12
    """Stop when one iteration lowers J by less than this fraction [-]."""
    gtol: NonNegative = 1e-9
    """Stop when the gradient norm falls to this fraction of its initial value [-]."""

    @field_validator("method")
    @classmethod
    def _known(cls, method):
        return known_method(method)


def known_method(method: str | None) -> str | None:
    """``method`` if it is ``None`` or a registered name (a validator of option fields)."""
    if method is not None and method not in METHODS:
        raise ValueError(f"must be one of {sorted(METHODS)}, got {method!r}")
    return method


class Optimizer(ABC):
    """Base class of the optimisers of the open-loop control.

    Subclasses set ``name`` (and ``handles_bounds = False`` if they cannot keep
    ``|u| <= u_max``) and implement :meth:`iterate`; :meth:`run` evaluates the initial control,
    records every iterate, and applies the stopping tests

    * relative decrease ``(J_prev - J) / max(|J_prev|, |J|, 1) <= tol``,
    * projected gradient norm ``<= gtol`` times its initial value,
    * ``max_iter`` iterations.
    """

    name: ClassVar[str]
    handles_bounds: ClassVar[bool] = True

    def __init__(self, objective: Objective, options: SolverOptions):
        self.obj = objective
        self.options = options
        self.gnorm0 = np.nan

    def start(self, x0, f0, g0) -> None:
        """Set up after the initial evaluation, before it is recorded (optional)."""

    @abstractmethod
    def iterate(self, x, f, g):
        """One iteration from ``(x, f, g)``: ``(x_new, f_new, g_new)``, or ``None`` if no step lowers ``J``."""

    #: what :meth:`run` says when :meth:`iterate` finds no decrease
    no_decrease = "the line search found no decrease; the gradient may be inaccurate at this precision"

    def begin(self, x0):
        """Evaluate and record the initial control; ``None`` if its simulation diverges."""
        f, g = self.obj(x0)
        if not np.isfinite(f):
            return None
        self.start(x0, f, g)  # before the record, whose callback may run the problem
        self.gnorm0 = self.obj.projected_gradient_norm(x0, g)
        self.obj.record(x0, f, self.gnorm0, 0.0)
        return f, g

    def accept(self, x, f, x_new, f_new, g_new) -> tuple[Status, str] | None:
        """Record the iterate ``x_new``; the outcome if a stopping test is met."""
        gnorm = self.obj.projected_gradient_norm(x_new, g_new)
        self.obj.record(x_new, f_new, gnorm, float(np.linalg.norm(x_new - x)))
        decrease = (f - f_new) / max(abs(f), abs(f_new), 1.0)
        if decrease <= self.options.tol:
            return Status.CONVERGED, f"converged: relative decrease of J {decrease:.2e} <= tol {self.options.tol:.1e}"
        return self.gradient_test(gnorm)

    def gradient_test(self, gnorm) -> tuple[Status, str] | None:
        if gnorm <= self.options.gtol * self.gnorm0:
            return Status.CONVERGED, (f"converged: gradient norm reduced by {gnorm / self.gnorm0:.2e} "
                                      f"<= gtol {self.options.gtol:.1e}")
        return None

    def iteration_limit(self) -> tuple[Status, str]:
        return Status.MAX_ITER, (f"iteration limit {self.options.max_iter} reached; raise max_iter or "
                                 "warm-start from this result")

    def run(self, x0) -> tuple[Status, str] | None:
        """Minimise from ``x0``; ``None`` if the initial control diverges."""
        begun = self.begin(x0)
        if begun is None:
            return None
        (f, g), x = begun, x0
        for _ in range(self.options.max_iter):
            step = self.iterate(x, f, g)
            if step is None:
                return Status.NO_DECREASE, f"{self.no_decrease}. The result is the best control found"
            x_new, f_new, g_new = step
            outcome = self.accept(x, f, x_new, f_new, g_new)
            if outcome is not None:
                return outcome
            x, f, g = x_new, f_new, g_new
        return self.iteration_limit()


#: name -> optimiser class, the registry behind ``solve(method=...)``.
METHODS = Registry("optimiser", Optimizer)
#: Make an optimiser class available as ``method=cls.name`` (a class decorator).
register_method = METHODS.register
