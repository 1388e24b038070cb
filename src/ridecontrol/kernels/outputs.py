"""Compiled pieces of output objectives: the outputs along a trajectory, and the LQ step.

An output is affine in the state, the control, the state derivative and the road inputs,

    y = Cz z + Cu u + Cf f(z, u, w) + Cw w,

which covers body accelerations (rows of ``f``), suspension travel and its rate, dynamic
tyre loads and actuator forces of every model through the model's own ``rhs``/``jac``.
:func:`output_signals` evaluates the outputs and their Jacobians at the grid points, where
the held control ``u_k`` starts. :func:`lq_sweep` is the Riccati sweep of a general
linear-quadratic problem with stage-varying weights (the Gauss-Newton model of an output
objective, whose filter states augment the state), and :func:`lq_direction` rolls its
affine policy through the linear dynamics.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .jit import njit
from .types import JAC_TYPE, RHS_TYPE
from .riccati import stage_policy

__all__ = ["output_signals", "lq_sweep", "lq_direction"]

_f8 = types.float64
_vec = types.float64[::1]
_mat = types.float64[:, ::1]
_cube = types.float64[:, :, ::1]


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


@njit(
    types.boolean(_cube, _cube, _mat, _mat, _cube, _cube, _cube, _vec, _mat, _f8, _mat, _mat, _mat, _cube, _vec),
    nogil=True, error_model="numpy",
)
def lq_sweep(A, B, lx, lu, Lxx, Lux, Luu, lxN, LxxN, mu, lower, upper, kff, K, expected):
    """Backward Riccati sweep of ``min sum_k l_k(dx_k, du_k) + l_N(dx_N)`` over ``du_k = kff_k + K_k dx_k``.

    With ``dx_{k+1} = A_k dx_k + B_k du_k``, ``l_k = lx_k' dx + lu_k' du + 1/2 dx' Lxx_k dx +
    du' Lux_k dx + 1/2 du' Luu_k du`` and ``l_N = lxN' dx + 1/2 dx' LxxN dx``.

    Parameters
    ----------
    A (N, nx, nx), B (N, nx, nu) : the linear dynamics
    lx (N, nx), lu (N, nu), Lxx (N, nx, nx), Lux (N, nu, nx), Luu (N, nu, nu) : stage costs
    lxN (nx,), LxxN (nx, nx) : final cost
    mu : added to the diagonal of ``Q_uu`` (Levenberg-Marquardt), >= 0
    lower, upper : shape (N, nu) or (1, nu), bounds on the step ``du_k`` (each stage then solves
        its box-constrained QP, :func:`ridecontrol.kernels.boxqp.box_qp_gains`, and clamped
        controls get no feedback); shape (0, nu): unbounded
    kff (N, nu), K (N, nu, nx), expected (2,) : outputs, as for
        :func:`ridecontrol.kernels.riccati_sweep`

    Returns
    -------
    bool
        False if some ``Q_uu`` was not positive definite.
    """
    n, nu = lu.shape
    nx = lx.shape[1]
    Vx = np.empty(nx)
    Vxx = np.empty((nx, nx))
    VA = np.empty((nx, nx))
    VB = np.empty((nx, nu))
    Qx = np.empty(nx)
    Qxx = np.empty((nx, nx))
    Qu = np.empty(nu)
    Quu = np.empty((nu, nu))
    Qux = np.empty((nu, nx))
    m = np.empty(nu)
    M = np.empty((nu, nx))
    rhs = np.empty((nu, nx + 1))
    sol = np.empty((nu, nx + 1))
    L = np.zeros((nu, nu))
    bounded = lower.shape[0] > 0
    per_step = lower.shape[0] > 1
    lo = np.empty(nu)
    hi = np.empty(nu)
    free = np.empty(nu, dtype=np.bool_)
    work = np.empty((5, nu))
    for i in range(nx):
        Vx[i] = lxN[i]
        for j in range(nx):
            Vxx[i, j] = LxxN[i, j]
    expected[0] = 0.0
    expected[1] = 0.0
    for k in range(n - 1, -1, -1):
        Ak = A[k]
        Bk = B[k]
        for i in range(nx):
            for j in range(nx):
                acc = 0.0
                for q in range(nx):
                    acc += Vxx[i, q] * Ak[q, j]
                VA[i, j] = acc
            for j in range(nu):
                acc = 0.0
                for q in range(nx):
                    acc += Vxx[i, q] * Bk[q, j]
                VB[i, j] = acc
        for i in range(nx):
            acc = lx[k, i]
            for q in range(nx):
                acc += Ak[q, i] * Vx[q]
            Qx[i] = acc
            for j in range(nx):
                acc = Lxx[k, i, j]
                for q in range(nx):
                    acc += Ak[q, i] * VA[q, j]
                Qxx[i, j] = acc
        for i in range(nu):
            acc = lu[k, i]
            for q in range(nx):
                acc += Bk[q, i] * Vx[q]
            Qu[i] = acc
            for j in range(nu):
                acc = Luu[k, i, j]
                for q in range(nx):
                    acc += Bk[q, i] * VB[q, j]
                Quu[i, j] = acc
            Quu[i, i] += mu
            for j in range(nx):
                acc = Lux[k, i, j]
                for q in range(nx):
                    acc += Bk[q, i] * VA[q, j]
                Qux[i, j] = acc
        if bounded:
            b = k if per_step else 0
            for i in range(nu):
                lo[i] = lower[b, i]
                hi[i] = upper[b, i]
        if not stage_policy(Qx, Qxx, Qu, Quu, Qux, mu, bounded, lo, hi, kff[k], K[k], Vx, Vxx, m, M, rhs, sol, L,
                            free, work, expected):
            return False
    return True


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
