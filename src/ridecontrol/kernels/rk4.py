"""Compiled RK4 sweeps: the forward simulation and its exact discrete adjoint.

The reference discretisation of docs/method.md, section 4: grid ``t_k = k*dt``; control ``u_k`` held
on ``[t_k, t_k+1)``; classical RK4 with the road inputs evaluated at the exact stage times.
Road inputs come precomputed on the half-step grid: ``W[j]`` is ``w(j*dt/2)``, so step
``k`` reads ``W[2k]``, ``W[2k+1]`` and ``W[2k+2]``.

The kernels know the stepper, not the car: the model enters through its compiled
``rhs``/``jac`` function pointers (see :mod:`ridecontrol.models.base`), and its optional
``vjp`` (Jacobian-transpose products), with which :func:`adjoint` skips forming the dense
Jacobians (:func:`adjoint_dense` forms them, for a model without ``vjp``). One sweep,
:func:`rk4_sweep`, writes the step. Nothing is allocated inside the time loops; the model is
called with scratch buffers, never with row views (a view costs a reference-count round trip
per call).
"""

from __future__ import annotations

import numpy as np
from numba import types

from .jit import njit
from .types import JAC_TYPE, RHS_TYPE, VJP_TYPE, F8 as _f8, VEC as _vec, MAT as _mat, CUBE as _cube

__all__ = ["rk4_sweep", "no_box", "forward", "adjoint", "adjoint_dense", "quadratic_cost"]


@njit(nogil=True)
def no_box(nu):
    """The ``u_box`` of unbounded inputs."""
    box = np.empty((2, nu))
    box[0] = -np.inf
    box[1] = np.inf
    return box


@njit(
    types.int64(RHS_TYPE, _vec, _mat, _cube, _mat, _mat, _mat, _vec, _f8, types.int64, _mat, _mat, _cube, _mat),
    nogil=True, error_model="numpy",
)
def rk4_sweep(rhs, z0, Uff, K, Zref, u_box, W, p, dt, every, Z, U, Y, F):
    """The RK4 sweep under the control ``u_k = sat(u_ff_k - K_k (z_k - z_ref_k))`` held on each step.

    The one definition of the step. :func:`forward` (open loop), :func:`ridecontrol.kernels.closed_loop`
    (feedback) and the identification sweeps (:mod:`ridecontrol.kernels.sensitivity`) are this sweep,
    so they agree bit for bit; the adjoint, the step Jacobians and the sensitivities are passes
    over the stage states it stores. (Its step is written out here, not in a helper: a compiled or
    inlined helper's array arguments cost a pair of reference-count updates each, per call, which
    made the sweep twice as slow.)

    Parameters
    ----------
    rhs : compiled model right-hand side
    z0 : shape (nz,)
    Uff : shape (N, nu), feedforward
    K : shape (N, nu, nz), (1, nu, nz) for one gain, or (0, nu, nz) for open loop
    Zref : shape (N, nz), reference states (any shape (0, nz) when ``K`` is empty)
    u_box : shape (2, nu), the lower and upper bounds of the inputs (``-inf, inf``: none); ``sat``
        clips to them
    W : shape (2N+1, nw), road inputs on the half-step grid
    p : model parameters
    dt : step [s]
    every : keep every ``every``-th grid point in ``Z`` and ``F`` (1: all; a record's sweep keeps its samples)
    Z : shape (N/every + 1, nz), output: states at the grid points ``0, every, 2 every, ...``
    U : shape (N, nu), output: the applied control (may be ``Uff`` itself in open loop)
    Y : shape (N, 3, nz) or (0, 3, nz), output: the stage states ``z_k + c_i dt k_i``
        of stages 2-4, stored for the adjoint when ``Y`` is not empty (then ``every`` must be 1)
    F : shape (ceil(N/every), nz) or (0, nz), output: the first stage ``f(z_k, u_k, w(t_k))`` of
        the steps ``0, every, ...``, stored when ``F`` is not empty

    Returns
    -------
    int
        ``-1`` on success, else the first step ``k`` whose result ``z_{k+1}`` is not finite
        (``Z`` is filled up to the kept points before it).
    """
    n, nu = Uff.shape
    nz, nw = z0.shape[0], W.shape[1]
    store = Y.shape[0] > 0
    rates = F.shape[0] > 0
    feedback = K.shape[0] > 0
    varying = K.shape[0] > 1
    kept = 0  # steps since the last kept point
    row = 0  # of that point in Z
    # The model is called through contiguous scratch buffers rather than row views of
    # Z, U and W: a view costs a reference-count increment and decrement per call,
    # which on this small system is most of the cost of a step.
    k1 = np.empty(nz)
    k2 = np.empty(nz)
    k3 = np.empty(nz)
    k4 = np.empty(nz)
    y = np.empty(nz)
    z = np.empty(nz)
    u = np.empty(nu)
    w0 = np.empty(nw)  # road at t_k, t_k + dt/2, t_k + dt
    w1 = np.empty(nw)
    w2 = np.empty(nw)
    for i in range(nz):
        z[i] = z0[i]
        Z[0, i] = z0[i]
    for j in range(nw):
        w2[j] = W[0, j]
    half = 0.5 * dt
    sixth = dt / 6.0
    for k in range(n):
        g = k if varying else 0
        for j in range(nu):
            acc = Uff[k, j]
            if feedback:
                for i in range(nz):
                    acc -= K[g, j, i] * (z[i] - Zref[k, i])
            u[j] = min(max(acc, u_box[0, j]), u_box[1, j])
            U[k, j] = u[j]
        for j in range(nw):
            w0[j] = w2[j]
            w1[j] = W[2 * k + 1, j]
            w2[j] = W[2 * k + 2, j]
        rhs(z, u, w0, p, k1)
        if rates and kept == 0:
            for i in range(nz):
                F[row, i] = k1[i]
        for i in range(nz):
            y[i] = z[i] + half * k1[i]
        if store:
            for i in range(nz):
                Y[k, 0, i] = y[i]
        rhs(y, u, w1, p, k2)
        for i in range(nz):
            y[i] = z[i] + half * k2[i]
        if store:
            for i in range(nz):
                Y[k, 1, i] = y[i]
        rhs(y, u, w1, p, k3)
        for i in range(nz):
            y[i] = z[i] + dt * k3[i]
        if store:
            for i in range(nz):
                Y[k, 2, i] = y[i]
        rhs(y, u, w2, p, k4)
        finite = True
        for i in range(nz):
            zi = z[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            z[i] = zi
            if not (abs(zi) < 1e300):  # also catches NaN
                finite = False
        kept += 1
        if kept == every:
            kept = 0
            row += 1
            for i in range(nz):
                Z[row, i] = z[i]
        if not finite:
            return k
    return -1


@njit(
    types.int64(RHS_TYPE, _vec, _mat, _mat, _vec, _f8, _mat, _cube),
    nogil=True, error_model="numpy",
)
def forward(rhs, z0, U, W, p, dt, Z, Y):
    """RK4 forward sweep under the open-loop control ``U`` (N, nu), held on each step.

    :func:`rk4_sweep` without feedback or bound; the arguments and the return value are its.
    """
    nu, nz = U.shape[1], z0.shape[0]
    return rk4_sweep(rhs, z0, U, np.empty((0, nu, nz)), np.empty((0, nz)), no_box(nu), W, p, dt, 1, Z, U, Y,
                     np.empty((0, nz)))


@njit(nogil=True)
def _transpose(A, B, lam, ybar, ubar):
    """``ybar = A' lam``, ``ubar = B' lam``."""
    nz, nu = B.shape
    for j in range(nz):
        acc = 0.0
        for i in range(nz):
            acc += A[i, j] * lam[i]
        ybar[j] = acc
    for j in range(nu):
        acc = 0.0
        for i in range(nz):
            acc += B[i, j] * lam[i]
        ubar[j] = acc


@njit(nogil=True, error_model="numpy")
def _adjoint(model, dense, Z, Y, U, W, p, dt, QT, Qz, Qu, Lz, Lu, G):
    """:func:`adjoint` (``model`` the ``vjp``, ``dense`` None) and :func:`adjoint_dense` (``model`` the ``jac``,
    ``dense`` True), one source compiled for each: ``dense`` None prunes the Jacobian's branch before typing."""
    n, nu = U.shape
    nz, nw = Z.shape[1], W.shape[1]
    extra = Lz.shape[0] > 0
    A = np.empty((nz, nz))  # the stages' Jacobians, without vjp
    B = np.empty((nz, nu))
    lam = np.empty(nz)
    kb1 = np.empty(nz)
    kb2 = np.empty(nz)
    kb3 = np.empty(nz)
    kb4 = np.empty(nz)
    zbar = np.empty(nz)
    ybar = np.empty(nz)
    ubar = np.empty(nu)
    ub = np.empty(nu)
    y = np.empty(nz)
    u = np.empty(nu)
    w0 = np.empty(nw)
    w1 = np.empty(nw)
    w2 = np.empty(nw)
    for i in range(nz):
        acc = 0.0
        for j in range(nz):
            acc += QT[i, j] * Z[n, j]
        lam[i] = acc
    for j in range(nw):
        w0[j] = W[2 * n, j]
    for k in range(n - 1, -1, -1):
        for j in range(nu):
            u[j] = U[k, j]
        for j in range(nw):
            w2[j] = w0[j]
            w1[j] = W[2 * k + 1, j]
            w0[j] = W[2 * k, j]
        for i in range(nz):
            kb1[i] = dt / 6.0 * lam[i]
            kb2[i] = dt / 3.0 * lam[i]
            kb3[i] = dt / 3.0 * lam[i]
            kb4[i] = dt / 6.0 * lam[i]
            y[i] = Y[k, 2, i]
        if dense is None:
            model(y, u, w2, p, kb4, ybar, ubar)
        else:
            model(y, u, w2, p, A, B)
            _transpose(A, B, kb4, ybar, ubar)
        for i in range(nz):
            zbar[i] = lam[i] + ybar[i]
            kb3[i] += dt * ybar[i]
            y[i] = Y[k, 1, i]
        if dense is None:
            model(y, u, w1, p, kb3, ybar, ub)
        else:
            model(y, u, w1, p, A, B)
            _transpose(A, B, kb3, ybar, ub)
        for j in range(nu):
            ubar[j] += ub[j]
        for i in range(nz):
            zbar[i] += ybar[i]
            kb2[i] += 0.5 * dt * ybar[i]
            y[i] = Y[k, 0, i]
        if dense is None:
            model(y, u, w1, p, kb2, ybar, ub)
        else:
            model(y, u, w1, p, A, B)
            _transpose(A, B, kb2, ybar, ub)
        for j in range(nu):
            ubar[j] += ub[j]
        for i in range(nz):
            zbar[i] += ybar[i]
            kb1[i] += 0.5 * dt * ybar[i]
            y[i] = Z[k, i]
        if dense is None:
            model(y, u, w0, p, kb1, ybar, ub)
        else:
            model(y, u, w0, p, A, B)
            _transpose(A, B, kb1, ybar, ub)
        for j in range(nu):
            acc = 0.0
            for i in range(nu):
                acc += Qu[j, i] * u[i]
            G[k, j] = ubar[j] + ub[j] + dt * acc
            if extra:
                G[k, j] += Lu[k, j]
        for i in range(nz):
            acc = 0.0
            for j in range(nz):
                acc += Qz[i, j] * y[j]
            lam[i] = zbar[i] + ybar[i] + dt * acc
            if extra:
                lam[i] += Lz[k, i]


_ADJOINT_ARGS = (_mat, _cube, _mat, _mat, _vec, _f8, _mat, _mat, _mat, _mat, _mat, _mat)


# Two entry points to the one sweep, each taking only the model function it calls: a kernel taking
# both (even with one unused) ran the sweep 10 % slower.
@njit(types.void(VJP_TYPE, *_ADJOINT_ARGS), nogil=True, error_model="numpy")
def adjoint(vjp, Z, Y, U, W, p, dt, QT, Qz, Qu, Lz, Lu, G):
    """Reverse sweep through the RK4 stages: the exact gradient of the discrete cost.

    Parameters
    ----------
    vjp : the model's compiled Jacobian-transpose products ``vjp(z, u, w, p, lam, zbar, ubar)``
        (writing ``zbar = f_z' lam`` and ``ubar = f_u' lam``): one call per stage and no dense
        Jacobian, half the reverse sweep of the quarter-car (:func:`adjoint_dense` forms them
        from the model's ``jac`` instead, for a model without ``vjp``)
    Z, Y : states and stage states from :func:`forward` (``Y`` must be stored)
    U, W, p, dt : as for :func:`forward`
    QT, Qz : shape (nz, nz); Qu : shape (nu, nu), the cost weights
    Lz, Lu : shapes (N, nz), (N, nu), or (0, nz), (0, nu) for none: further partial derivatives
        ``dJ/dz_k``, ``dJ/du_k`` of the running cost (the output terms of
        :class:`ridecontrol.costs.OutputCost`), added at each step
    G : shape (N, nu), output: ``dJ/du_k``

    Notes
    -----
    With ``J = 1/2 z_N' QT z_N + dt sum_k 1/2 (z_k' Qz z_k + u_k' Qu u_k)`` and the step
    ``z_{k+1} = z_k + dt/6 (k1 + 2 k2 + 2 k3 + k4)``, the costate ``lam_k = dJ/dz_k``
    obeys ``lam_N = QT z_N`` and, going back, ``lam_k = (dz_{k+1}/dz_k)' lam_{k+1} +
    dt Qz z_k``. The transposed step product is formed stage by stage in reverse:
    ``kbar_i = b_i dt lam_{k+1}``, then for stage 4, 3, 2, 1 the stage-state adjoint
    ``ybar_i = f_z(y_i)' kbar_i`` feeds ``kbar_{i-1} += c_i dt ybar_i`` and
    ``zbar += ybar_i``, and ``ubar += f_u(y_i)' kbar_i``. Then
    ``dJ/du_k = ubar + dt Qu u_k``.
    """
    _adjoint(vjp, None, Z, Y, U, W, p, dt, QT, Qz, Qu, Lz, Lu, G)


@njit(types.void(JAC_TYPE, *_ADJOINT_ARGS), nogil=True, error_model="numpy")
def adjoint_dense(jac, Z, Y, U, W, p, dt, QT, Qz, Qu, Lz, Lu, G):
    """:func:`adjoint` with the stages' products formed from the model's Jacobians ``jac(z, u, w, p,
    dfdz, dfdu)``: for a model without ``vjp``."""
    _adjoint(jac, True, Z, Y, U, W, p, dt, QT, Qz, Qu, Lz, Lu, G)


@njit(_f8(_mat, _mat, _mat, _mat, _mat, _f8), nogil=True)
def quadratic_cost(Z, U, QT, Qz, Qu, dt):
    """``1/2 z_N' QT z_N + dt sum_{k<N} 1/2 (z_k' Qz z_k + u_k' Qu u_k)``."""
    n, nu = U.shape
    nz = Z.shape[1]
    running = 0.0
    for k in range(n):
        for i in range(nz):
            for j in range(nz):
                running += Z[k, i] * Qz[i, j] * Z[k, j]
        for i in range(nu):
            for j in range(nu):
                running += U[k, i] * Qu[i, j] * U[k, j]
    final = 0.0
    for i in range(nz):
        for j in range(nz):
            final += Z[n, i] * QT[i, j] * Z[n, j]
    return 0.5 * final + 0.5 * dt * running
