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

Only what a fit needs leaves the kernel: at every ``every``-th grid point (the record's
samples) the states and the measured signals ``y = C z + D f(z)`` with their derivatives
``C S_k + D dk_1`` (``dk_1`` is the first stage's, computed anyway).

The states come from :func:`ridecontrol.kernels.rk4.rk4_sweep`, the one RK4 step, which keeps
their rates and stage states; the tangent is a pass over them, as the adjoint is a pass back.
With no ``theta`` the sweep is the plain one of the residuals and of every finite difference.

Speed (docs/identification.md, section 6): the pass calls no helper taking arrays (a compiled
call with array arguments costs a pair of atomic reference-count updates per array, which
made the stage products cost more than the model), the zero entries of ``f_z`` are skipped,
and ``dfdp`` is not asked for its last column, the Bouc-Wen exponent's (a ``log``), unless it
is fitted.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .jit import njit
from .rk4 import no_box, rk4_sweep
from .types import (
    DFDP_TYPE, JAC_TYPE, RHS_TYPE, F8 as _f8, I8 as _i8, VEC as _vec, IVEC as _ivec, MAT as _mat, CUBE as _cube,
)

__all__ = ["sensitivity_sweep", "no_dfdp"]


@njit(
    _i8(RHS_TYPE, JAC_TYPE, DFDP_TYPE, _vec, _mat, _mat, _mat, _vec, _f8, _ivec, _i8, _i8, _mat, _mat, _mat, _mat,
        _cube, _mat, _mat, _cube),
    nogil=True, error_model="numpy",
)
def sensitivity_sweep(rhs, jac, dfdp, z0, S0, U, W, p, dt, cols, n_dfdp, every, C, D, Zg, F, Yg, Z, Y, dY):
    """RK4 sweep with forward sensitivities; states, signals and their derivatives at every ``every``-th point.

    Parameters
    ----------
    rhs, jac, dfdp : the model's compiled functions
    z0 : shape (nz,); S0 : shape (nz, ntheta), ``dz0/dtheta``; ``ntheta = 0`` for the plain sweep
    U : shape (N+1, nu), the control held on each step (row N: at the last instant, for ``f``)
    W : shape (2N+1, nw), road inputs on the half-step grid
    p : packed parameters; dt : step [s]
    cols : shape (ntheta,), column of ``dfdp`` for each ``theta``, -1 for an initial state
    n_dfdp : columns ``dfdp`` writes (all, or all but the last: :attr:`Model.dfdp`); 0 when no ``cols >= 0``
    every : keep grid points ``0, every, 2 every, ...``; ``N`` must be a multiple of it
    C, D : shape (nsig, nz), the signals ``y = C z + D f(z, u, w)``
    Zg, F : shape (N+1, nz), work: the states and their rates on the grid (with ``ntheta = 0``, Zg is
        not used and F holds the rates at the kept points only)
    Yg : shape (N, 3, nz), work: the stage states (shape (0, 3, nz) when ``ntheta = 0``)
    Z : shape (n, nz), output: the states at the kept points
    Y : shape (n, nsig), output: the signals there
    dY : shape (nsig, n, ntheta), output: their derivatives, signal by signal

    Returns
    -------
    int
        ``-1`` on success, else the first step whose result is not finite.
    """
    n_steps, nu = U.shape[0] - 1, U.shape[1]
    nz, nw, nt, nsig = z0.shape[0], W.shape[1], S0.shape[1], C.shape[0]
    forced = n_dfdp > 0
    if Zg.shape[0] != n_steps + 1 or F.shape[0] != n_steps + 1 or (nt > 0 and Yg.shape[0] != n_steps):
        raise ValueError("sensitivity_sweep: Zg and F need N + 1 rows, Yg N rows with sensitivities")
    # The plain sweep keeps only the samples (their states straight into Z, their rates in F's first
    # rows): writing the whole grid made it 12 % slower. The tangent needs every stage.
    plain = nt == 0
    stride = every if plain else 1
    end = n_steps // stride  # the row of the last point in the kept grid
    grid = Z if plain else Zg
    failed = rk4_sweep(rhs, z0, U[:n_steps], np.empty((0, nu, nz)), np.empty((0, nz)), no_box(nu), W, p, dt,
                       stride, grid, U[:n_steps], Yg, F[:end])
    if failed >= 0:
        return failed
    y = np.empty(nz)
    u = np.empty(nu)
    w = np.empty(nw)
    f = np.empty(nz)
    for i in range(nz):  # the last point's rate, for its signals
        y[i] = grid[end, i]
    for j in range(nu):
        u[j] = U[n_steps, j]
    for j in range(nw):
        w[j] = W[2 * n_steps, j]
    rhs(y, u, w, p, f)
    for i in range(nz):
        F[end, i] = f[i]
    A = np.empty((nz, nz))
    B = np.empty((nz, nu))
    P = np.zeros((nz, n_dfdp))
    Sk = S0.copy()
    dy = np.empty((nz, nt))  # the stage state's derivative dy_i
    dK = np.empty((4, nz, nt))  # the stages' derivatives dk_1 .. dk_4
    c_dt = (0.0, 0.5 * dt, 0.5 * dt, dt)  # stage i is at z + c_i dt k_{i-1}
    sixth = dt / 6.0
    for step in range(0, n_steps + 1, stride):
        last = step == n_steps
        for j in range(nu):
            u[j] = U[step, j]
        # the tangent of each stage, dk_i = f_z(y_i) dy_i + f_theta(y_i), at the sweep's stage states
        for s in range(0 if nt == 0 else 1 if last else 4):
            for i in range(nz):
                y[i] = Yg[step, s - 1, i] if s > 0 else Zg[step, i]
            for j in range(nw):
                w[j] = W[2 * step + (s + 1) // 2, j]
            jac(y, u, w, p, A, B)
            if forced:
                dfdp(y, u, w, p, P)
            c = c_dt[s]
            for i in range(nz):
                for j in range(nt):
                    dy[i, j] = Sk[i, j] + c * dK[s - 1, i, j] if s > 0 else Sk[i, j]
            for i in range(nz):
                for j in range(nt):
                    col = cols[j]
                    dK[s, i, j] = P[i, col] if col >= 0 else 0.0
                for m in range(nz):
                    a = A[i, m]
                    if a != 0.0:  # most of a mechanical model's f_z
                        for j in range(nt):
                            dK[s, i, j] += a * dy[m, j]
        g = step // stride  # the point's row in the kept grid
        if step % every == 0:
            r = step // every
            if not plain:
                for i in range(nz):
                    Z[r, i] = Zg[step, i]
            for q in range(nsig):
                cz, df = 0.0, 0.0
                for i in range(nz):
                    cz += C[q, i] * grid[g, i]
                    df += D[q, i] * F[g, i]
                Y[r, q] = cz + df
                for j in range(nt):
                    dY[q, r, j] = 0.0
                for i in range(nz):  # C and D are mostly zeros (a state, a difference, a rate)
                    c_qi, d_qi = C[q, i], D[q, i]
                    if c_qi != 0.0:
                        for j in range(nt):
                            dY[q, r, j] += c_qi * Sk[i, j]
                    if d_qi != 0.0:
                        for j in range(nt):
                            dY[q, r, j] += d_qi * dK[0, i, j]
        if last:
            break
        for i in range(nz):
            for j in range(nt):
                Sk[i, j] += sixth * (dK[0, i, j] + 2.0 * dK[1, i, j] + 2.0 * dK[2, i, j] + dK[3, i, j])
    return -1


@njit(types.void(_vec, _vec, _vec, _vec, _mat))
def no_dfdp(z, u, w, p, out):
    """The ``dfdp`` of a model that declares no parameters (only initial states are then fitted)."""
