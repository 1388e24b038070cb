"""Compiled loops (numba): plain arrays in, arrays out."""

from .rk4 import adjoint, adjoint_vjp, forward, quadratic_cost

__all__ = ["forward", "adjoint", "adjoint_vjp", "quadratic_cost"]
