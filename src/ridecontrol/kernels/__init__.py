"""Compiled loops (numba): plain arrays in, arrays out."""

from .closed_loop import closed_loop
from .boxqp import box_qp, box_qp_gains
from .riccati import riccati_sweep, riccati_sweep_boxed, step_jacobians
from .rk4 import adjoint, adjoint_vjp, forward, quadratic_cost, rk4_sweep

__all__ = ["rk4_sweep", "forward", "adjoint", "adjoint_vjp", "quadratic_cost", "closed_loop", "step_jacobians",
           "riccati_sweep", "riccati_sweep_boxed", "box_qp", "box_qp_gains"]
