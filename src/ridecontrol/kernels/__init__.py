"""Compiled loops (numba): plain arrays in, arrays out."""

from .closed_loop import closed_loop
from .riccati import riccati_sweep, step_jacobians
from .rk4 import adjoint, adjoint_vjp, forward, quadratic_cost, rk4_sweep

__all__ = ["rk4_sweep", "forward", "adjoint", "adjoint_vjp", "quadratic_cost", "closed_loop", "step_jacobians",
           "riccati_sweep"]
