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

The step itself is :func:`ridecontrol.kernels.rk4.rk4_step`, the step of every sweep; the
tangent follows it through the stage states the step keeps.

Speed (docs/identification.md, section 6): the helpers are inlined by numba (a compiled call
with array arguments costs a pair of atomic reference-count updates per array, which made
the stage products cost more than the model), the zero entries of ``f_z`` are skipped, and
``dfdp`` is not asked for its last column, the Bouc-Wen exponent's (a ``log``), unless it is
fitted.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .jit import njit
from .rk4 import rk4_step
from .types import DFDP_TYPE, JAC_TYPE, RHS_TYPE

__all__ = ["sensitivity_sweep", "sampled_sweep", "no_dfdp"]

_f8 = types.float64
_i8 = types.int64
_vec = types.float64[::1]
_mat = types.float64[:, ::1]
_cube = types.float64[:, :, ::1]
_ivec = types.int64[::1]


@njit(inline="always")
def _signals(C, D, z, f, r, Z, Y):
    """The kept point ``r``: its states ``z`` and its signals ``C z + D f``."""
    nz, nsig = z.shape[0], C.shape[0]
    for i in range(nz):
        Z[r, i] = z[i]
    for q in range(nsig):
        cz, df = 0.0, 0.0
        for i in range(nz):
            cz += C[q, i] * z[i]
            df += D[q, i] * f[i]
        Y[r, q] = cz + df


@njit(
    _i8(RHS_TYPE, JAC_TYPE, DFDP_TYPE, _vec, _mat, _mat, _mat, _vec, _f8, _ivec, _i8, _i8, _mat, _mat, _mat, _mat,
        _cube),
    nogil=True, error_model="numpy",
)
def sensitivity_sweep(rhs, jac, dfdp, z0, S0, U, W, p, dt, cols, n_dfdp, every, C, D, Z, Y, dY):
    """RK4 sweep with forward sensitivities; states, signals and their derivatives at every ``every``-th point.

    Parameters
    ----------
    rhs, jac, dfdp : the model's compiled functions
    z0 : shape (nz,); S0 : shape (nz, ntheta), ``dz0/dtheta``
    U : shape (N+1, nu), the control held on each step (row N: at the last instant, for ``f``)
    W : shape (2N+1, nw), road inputs on the half-step grid
    p : packed parameters; dt : step [s]
    cols : shape (ntheta,), column of ``dfdp`` for each ``theta``, -1 for an initial state
    n_dfdp : columns ``dfdp`` writes (all, or all but the last: :attr:`Model.dfdp`); 0 when no ``cols >= 0``
    every : keep grid points ``0, every, 2 every, ...``; ``N`` must be a multiple of it
    C, D : shape (nsig, nz), the signals ``y = C z + D f(z, u, w)``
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
    z = z0.copy()
    z_next = np.empty(nz)
    y = np.empty(nz)
    u = np.empty(nu)
    w0 = np.empty(nw)
    w1 = np.empty(nw)
    w2 = np.empty(nw)
    w = np.empty(nw)
    k1 = np.empty(nz)
    k2 = np.empty(nz)
    k3 = np.empty(nz)
    k4 = np.empty(nz)
    stages = np.empty((1, 3, nz))  # the stage states of stages 2-4 (from rk4_step)
    A = np.empty((nz, nz))
    B = np.empty((nz, nu))
    P = np.zeros((nz, n_dfdp))
    Sk = S0.copy()
    dy = np.empty((nz, nt))  # the stage state's derivative dy_i
    dK = np.empty((4, nz, nt))  # the stages' derivatives dk_1 .. dk_4
    c_dt = (0.0, 0.5 * dt, 0.5 * dt, dt)  # stage i is at z + c_i dt k_{i-1}
    sixth = dt / 6.0
    finite = True
    for step in range(n_steps + 1):
        last = step == n_steps
        for j in range(nu):
            u[j] = U[step, j]
        for j in range(nw):
            w0[j] = W[2 * step, j]
        if last:  # the last point: its f for the signals, no step
            rhs(z, u, w0, p, k1)
        else:
            for j in range(nw):
                w1[j] = W[2 * step + 1, j]
                w2[j] = W[2 * step + 2, j]
            finite = rk4_step(rhs, z, u, w0, w1, w2, p, dt, k1, k2, k3, k4, y, stages, 0, z_next)
        # the tangent of each stage, dk_i = f_z(y_i) dy_i + f_theta(y_i), at the stage states
        for s in range(0 if nt == 0 else 1 if last else 4):
            for i in range(nz):
                y[i] = stages[0, s - 1, i] if s > 0 else z[i]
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
        if step % every == 0:
            r = step // every
            _signals(C, D, z, k1, r, Z, Y)
            for q in range(nsig):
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
            z[i] = z_next[i]
            for j in range(nt):
                Sk[i, j] += sixth * (dK[0, i, j] + 2.0 * dK[1, i, j] + 2.0 * dK[2, i, j] + dK[3, i, j])
        if not finite:
            return step
    return -1


@njit(_i8(RHS_TYPE, _vec, _mat, _mat, _vec, _f8, _i8, _mat, _mat, _mat, _mat), nogil=True,
      error_model="numpy")
def sampled_sweep(rhs, z0, U, W, p, dt, every, C, D, Z, Y):
    """The plain RK4 sweep (the step :func:`ridecontrol.kernels.rk4.rk4_step`, as every sweep's) keeping
    only every ``every``-th point: states ``Z`` and signals ``Y``.

    Arguments and return value as :func:`sensitivity_sweep`'s (without the sensitivities). Writing the
    whole grid, as ``rk4_sweep`` does, made the benchmark record's sweep 3 % slower, and this is the
    sweep of every finite difference.
    """
    n_steps, nu = U.shape[0] - 1, U.shape[1]
    nz, nw = z0.shape[0], W.shape[1]
    z = z0.copy()
    y = np.empty(nz)
    u = np.empty(nu)
    w0 = np.empty(nw)
    w1 = np.empty(nw)
    w2 = np.empty(nw)
    k1 = np.empty(nz)
    k2 = np.empty(nz)
    k3 = np.empty(nz)
    k4 = np.empty(nz)
    z_next = np.empty(nz)
    no_stages = np.empty((0, 3, nz))
    finite = True
    for k in range(n_steps + 1):
        last = k == n_steps
        for j in range(nu):
            u[j] = U[k, j]
        for j in range(nw):
            w0[j] = W[2 * k, j]
        if last:  # the last point: its f for the signals, no step
            rhs(z, u, w0, p, k1)
        else:
            for j in range(nw):
                w1[j] = W[2 * k + 1, j]
                w2[j] = W[2 * k + 2, j]
            finite = rk4_step(rhs, z, u, w0, w1, w2, p, dt, k1, k2, k3, k4, y, no_stages, 0, z_next)
        if k % every == 0:
            _signals(C, D, z, k1, k // every, Z, Y)
        if last:
            break
        for i in range(nz):
            z[i] = z_next[i]
        if not finite:
            return k
    return -1


@njit(types.void(_vec, _vec, _vec, _vec, _mat))
def no_dfdp(z, u, w, p, out):
    """The ``dfdp`` of a model that declares no parameters (only initial states are then fitted)."""
