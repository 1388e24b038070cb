"""Forward parameter sensitivities of the RK4 scheme: the exact derivative of the discrete states.

The step of :func:`ridecontrol.kernels.rk4_sweep` (docs/method.md, section 4),

    k1 = f(z_k, t_k),  k2 = f(z_k + dt/2 k1),  k3 = f(z_k + dt/2 k2),  k4 = f(z_k + dt k3)
    z_{k+1} = z_k + dt/6 (k1 + 2 k2 + 2 k3 + k4),

differentiated with respect to parameters ``theta``: with ``S_k = dz_k/dtheta`` (nz, ntheta),
each stage's derivative is ``dk_i = f_z(y_i) dy_i + f_theta(y_i)`` with ``dy_1 = S_k``,
``dy_2 = S_k + dt/2 dk_1``, ``dy_3 = S_k + dt/2 dk_2``, ``dy_4 = S_k + dt dk_3``, and
``S_{k+1} = S_k + dt/6 (dk_1 + 2 dk_2 + 2 dk_3 + dk_4)``. This is the derivative of the
discrete scheme itself (the derivative of ``sign()`` taken as zero, as in the adjoint), so a
least-squares fit gets the exact Jacobian of its residuals. A column of ``theta`` is either
a physical parameter (column ``cols[j]`` of the model's ``dfdp``) or, with ``cols[j] = -1``,
a component of the initial state (no forcing term; ``S_0`` carries its unit column).

The kernel keeps only every ``every``-th grid point (the record's samples) and there also
``f`` and its derivative ``dk_1`` (which the first stage computes anyway), so that signals
``c @ z + d @ f`` and their sensitivities follow without another call.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from ..models.base import DFDP_TYPE, JAC_TYPE, RHS_TYPE

__all__ = ["sensitivity_sweep", "no_dfdp"]

_f8 = types.float64
_i8 = types.int64
_vec = types.float64[::1]
_mat = types.float64[:, ::1]
_cube = types.float64[:, :, ::1]
_ivec = types.int64[::1]


@njit(cache=True, nogil=True, inline="always")
def _stage(jac, dfdp, y, u, w, p, cols, dY, A, B, P, dK):
    """``dK = f_z(y) dY + f_theta(y)[:, cols]`` (columns with ``cols < 0`` get no forcing term).

    The Jacobians of mechanical models are mostly zeros: their zero entries are skipped.
    """
    nz, nt = dY.shape
    jac(y, u, w, p, A, B)
    if P.shape[1] > 0:
        dfdp(y, u, w, p, P)
    for i in range(nz):
        for j in range(nt):
            dK[i, j] = P[i, cols[j]] if cols[j] >= 0 else 0.0
        for m in range(nz):
            a = A[i, m]
            if a != 0.0:
                for j in range(nt):
                    dK[i, j] += a * dY[m, j]


@njit(
    _i8(RHS_TYPE, JAC_TYPE, DFDP_TYPE, _vec, _mat, _mat, _mat, _vec, _f8, _ivec, _i8, _i8, _mat, _cube, _mat, _cube),
    cache=True, nogil=True, error_model="numpy",
)
def sensitivity_sweep(rhs, jac, dfdp, z0, S0, U, W, p, dt, cols, n_dfdp, every, Z, S, F, dF):
    """RK4 sweep with forward sensitivities, kept at every ``every``-th grid point.

    Parameters
    ----------
    rhs, jac, dfdp : the model's compiled functions
    z0 : shape (nz,); S0 : shape (nz, ntheta), ``dz0/dtheta``
    U : shape (N+1, nu), the control held on each step (row N: at the last instant, for ``F``)
    W : shape (2N+1, nw), road inputs on the half-step grid
    p : packed parameters; dt : step [s]
    cols : shape (ntheta,), column of ``dfdp`` for each ``theta``, -1 for an initial state
    n_dfdp : columns ``dfdp`` writes (``len(model.parameters)``); 0 when no ``cols >= 0``
    every : keep grid points ``0, every, 2 every, ...``; ``N`` must be a multiple of it
    Z : shape (n, nz), F : shape (n, nz), outputs: states and ``f`` at the kept points
    S, dF : shape (n, nz, ntheta), outputs: their derivatives (``ntheta = 0``: plain sweep)

    Returns
    -------
    int
        ``-1`` on success, else the first step whose result is not finite.
    """
    n_steps, nu = U.shape[0] - 1, U.shape[1]
    nz, nw, nt = z0.shape[0], W.shape[1], S0.shape[1]
    sens = nt > 0
    z = z0.copy()
    Sk = S0.copy()
    y = np.empty(nz)
    u = np.empty(nu)
    w0 = np.empty(nw)
    w1 = np.empty(nw)
    w2 = np.empty(nw)
    k1 = np.empty(nz)
    k2 = np.empty(nz)
    k3 = np.empty(nz)
    k4 = np.empty(nz)
    A = np.empty((nz, nz))
    B = np.empty((nz, nu))
    P = np.empty((nz, n_dfdp))
    dY = np.empty((nz, nt))
    d1 = np.empty((nz, nt))
    d2 = np.empty((nz, nt))
    d3 = np.empty((nz, nt))
    d4 = np.empty((nz, nt))
    half = 0.5 * dt
    sixth = dt / 6.0
    for k in range(n_steps + 1):
        for j in range(nu):
            u[j] = U[k, j]
        for j in range(nw):
            w0[j] = W[2 * k, j]
        rhs(z, u, w0, p, k1)
        if sens:
            _stage(jac, dfdp, z, u, w0, p, cols, Sk, A, B, P, d1)
        if k % every == 0:
            r = k // every
            for i in range(nz):
                Z[r, i] = z[i]
                F[r, i] = k1[i]
                for j in range(nt):
                    S[r, i, j] = Sk[i, j]
                    dF[r, i, j] = d1[i, j]
        if k == n_steps:
            break
        for j in range(nw):
            w1[j] = W[2 * k + 1, j]
            w2[j] = W[2 * k + 2, j]
        for i in range(nz):
            y[i] = z[i] + half * k1[i]
        rhs(y, u, w1, p, k2)
        if sens:
            for i in range(nz):
                for j in range(nt):
                    dY[i, j] = Sk[i, j] + half * d1[i, j]
            _stage(jac, dfdp, y, u, w1, p, cols, dY, A, B, P, d2)
        for i in range(nz):
            y[i] = z[i] + half * k2[i]
        rhs(y, u, w1, p, k3)
        if sens:
            for i in range(nz):
                for j in range(nt):
                    dY[i, j] = Sk[i, j] + half * d2[i, j]
            _stage(jac, dfdp, y, u, w1, p, cols, dY, A, B, P, d3)
        for i in range(nz):
            y[i] = z[i] + dt * k3[i]
        rhs(y, u, w2, p, k4)
        if sens:
            for i in range(nz):
                for j in range(nt):
                    dY[i, j] = Sk[i, j] + dt * d3[i, j]
            _stage(jac, dfdp, y, u, w2, p, cols, dY, A, B, P, d4)
        finite = True
        for i in range(nz):
            zi = z[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            z[i] = zi
            if not (abs(zi) < 1e300):
                finite = False
            for j in range(nt):
                Sk[i, j] += sixth * (d1[i, j] + 2.0 * d2[i, j] + 2.0 * d3[i, j] + d4[i, j])
        if not finite:
            return k
    return -1


@njit(types.void(_vec, _vec, _vec, _vec, _mat), cache=True)
def no_dfdp(z, u, w, p, out):
    """The ``dfdp`` of a model that declares no parameters (only initial states are then fitted)."""
