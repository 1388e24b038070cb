"""Compiled pieces of output objectives: the outputs along a trajectory, and the LQ step.

An output is affine in the state, the control, the state derivative and the road inputs,

    y = Cz z + Cu u + Cf f(z, u, w) + Cw w,

which covers body accelerations (rows of ``f``), suspension travel and its rate, dynamic
tyre loads and actuator forces of every model through the model's own ``rhs``/``jac``.
:func:`output_signals` evaluates the outputs and their Jacobians at the grid points, where
the held control ``u_k`` starts. :func:`lq_direction` rolls the affine policy of
:func:`ridecontrol.kernels.riccati.lq_sweep` (the Gauss-Newton model of an output objective,
whose filter states augment the state) through the linear dynamics.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .jit import njit
from .types import JAC_TYPE, RHS_TYPE, F8 as _f8, VEC as _vec, MAT as _mat, CUBE as _cube

__all__ = ["output_signals", "measured_signals", "lq_direction"]


@njit(
    types.void(RHS_TYPE, JAC_TYPE, _mat, _mat, _mat, _vec, _mat, _mat, _mat, _mat, _mat, _cube, _cube),
    nogil=True, error_model="numpy",
)
def output_signals(rhs, jac, Z, U, W, p, Cz, Cu, Cf, Cw, Y, Yz, Yu):
    """Outputs ``y_k`` at ``t_k``, ``k < N``, and (if ``Yz`` is not empty) ``dy_k/dz_k``, ``dy_k/du_k``.

    Parameters
    ----------
    rhs, jac : the model's compiled functions
    Z (N+1, nz), U (N, nu), W (2N+1, nw) : the trajectory and the road inputs on the half-step grid
    p : model parameters
    Cz (m, nz), Cu (m, nu), Cf (m, nz), Cw (m, nw) : the output rows
    Y : shape (N, m), output
    Yz : shape (N, m, nz) or (0, m, nz), output; Yu : shape (N, m, nu), output (with ``Yz``)
    """
    n, nu = U.shape
    nz, nw, m = Z.shape[1], W.shape[1], Cz.shape[0]
    jacobians = Yz.shape[0] > 0
    z = np.empty(nz)
    u = np.empty(nu)
    w = np.empty(nw)
    f = np.empty(nz)
    A = np.empty((nz, nz))
    B = np.empty((nz, nu))
    for k in range(n):
        for i in range(nz):
            z[i] = Z[k, i]
        for j in range(nu):
            u[j] = U[k, j]
        for j in range(nw):
            w[j] = W[2 * k, j]
        rhs(z, u, w, p, f)
        if jacobians:
            jac(z, u, w, p, A, B)
        for r in range(m):
            acc = 0.0
            for i in range(nz):
                acc += Cz[r, i] * z[i] + Cf[r, i] * f[i]
            for j in range(nu):
                acc += Cu[r, j] * u[j]
            for j in range(nw):
                acc += Cw[r, j] * w[j]
            Y[k, r] = acc
            if jacobians:
                for c in range(nz):
                    acc = Cz[r, c]
                    for i in range(nz):
                        acc += Cf[r, i] * A[i, c]
                    Yz[k, r, c] = acc
                for c in range(nu):
                    acc = Cu[r, c]
                    for i in range(nz):
                        acc += Cf[r, i] * B[i, c]
                    Yu[k, r, c] = acc


@njit(types.void(_cube, _cube, _mat, _cube, _mat), nogil=True)
def lq_direction(A, B, kff, K, dU):
    """``du_k = kff_k + K_k dx_k`` along ``dx_{k+1} = A_k dx_k + B_k du_k`` from ``dx_0 = 0``, into ``dU``."""
    n, nu = kff.shape
    nx = A.shape[1]
    dx = np.zeros(nx)
    nxt = np.empty(nx)
    for k in range(n):
        for j in range(nu):
            acc = kff[k, j]
            for i in range(nx):
                acc += K[k, j, i] * dx[i]
            dU[k, j] = acc
        for i in range(nx):
            acc = 0.0
            for q in range(nx):
                acc += A[k, i, q] * dx[q]
            for j in range(nu):
                acc += B[k, i, j] * dU[k, j]
            nxt[i] = acc
        for i in range(nx):
            dx[i] = nxt[i]


@njit(nogil=True)
def measured_signals(rhs, p, z, u, w, C, D, rates, f, y):
    """A sensor's signals ``y = C z + D f(z, u, w)`` at one point (``rates`` False: ``D`` is zero and the
    model's ``rhs`` is not called; ``f`` (nz,) scratch), as :class:`ridecontrol.estimation.sensors.Sensors`
    reads them."""
    ny, nz = C.shape
    for i in range(ny):
        acc = 0.0
        for c in range(nz):
            acc += C[i, c] * z[c]
        y[i] = acc
    if rates:
        rhs(z, u, w, p, f)
        for i in range(ny):
            acc = 0.0
            for c in range(nz):
                acc += D[i, c] * f[c]
            y[i] += acc
