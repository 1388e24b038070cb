"""Compiled loops (numba): plain arrays in, arrays out."""

from .closed_loop import closed_loop
from .rk4 import adjoint, forward, quadratic_cost

__all__ = ["forward", "adjoint", "quadratic_cost", "closed_loop"]
