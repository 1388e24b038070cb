"""Compiled loops (numba): plain arrays in, arrays out."""

from .closed_loop import closed_loop
from .riccati import riccati_sweep, step_jacobians
from .rk4 import adjoint, adjoint_vjp, forward, quadratic_cost

__all__ = ["forward", "adjoint", "adjoint_vjp", "quadratic_cost", "closed_loop", "step_jacobians",
           "riccati_sweep"]
