"""Compiled closed-loop RK4 sweep: an affine, saturated state-feedback policy.

The policy is evaluated once per step, at the grid state, and held over the step (as
the open-loop control of :func:`ridecontrol.kernels.rk4.forward`):

    u_k = sat( u_ff_k - K_k (z_k - z_ref_k) )

``sat`` clips each input to its box ``[u_min, u_max]``: the actuator's limit, applied here
explicitly and reported by the caller, never hidden in the model. Passive (``u_ff = 0,
K = 0``), skyhook, LQR, the open-loop optimum (``K = 0``) and tracking are all instances.
It is :func:`ridecontrol.kernels.rk4.rk4_sweep`, the sweep of ``rk4.forward`` too, so with
``K = 0`` and no bound the two agree bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .jit import njit
from .rk4 import rk4_sweep
from .types import RHS_TYPE, F8 as _f8, VEC as _vec, MAT as _mat, CUBE as _cube

__all__ = ["closed_loop"]


@njit(
    types.int64(RHS_TYPE, _vec, _mat, _cube, _mat, _mat, _mat, _vec, _f8, _mat, _mat),
    nogil=True, error_model="numpy",
)
def closed_loop(rhs, z0, Uff, K, Zref, u_box, W, p, dt, Z, U):
    """RK4 sweep under ``u_k = sat(u_ff_k - K_k (z_k - z_ref_k))``, stage states not stored.

    The arguments and the return value are those of :func:`ridecontrol.kernels.rk4.rk4_sweep`
    (``K`` of shape (N, nu, nz) or (1, nu, nz); ``U`` receives the applied, saturated control).
    """
    return rk4_sweep(rhs, z0, Uff, K, Zref, u_box, W, p, dt, 1, Z, U, np.empty((0, 3, z0.shape[0])), np.empty((0, z0.shape[0])))
