"""Compiled Gauss-Newton pieces: RK4 step Jacobians and the backward Riccati sweep.

For ``z_{k+1} = F(z_k, u_k)`` (one RK4 step, docs/method.md, section 4) the step Jacobians
``A_k = dF/dz`` and ``B_k = dF/du`` follow from the stage Jacobians by the chain rule
through the four stages. The backward sweep then solves the linear-quadratic
approximation of the problem around the current trajectory exactly (the Gauss-Newton
step, as in iterative LQR): second derivatives of the dynamics are left out, those of
the quadratic cost are exact.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import types

from .boxqp import box_qp_gains
from .jit import njit
from .types import JAC_TYPE, F8 as _f8, VEC as _vec, MAT as _mat, CUBE as _cube

__all__ = ["step_jacobians", "lq_sweep", "riccati_sweep", "riccati_sweep_boxed", "sized_step_jacobians", "sized_lq_sweep",
           "sized_riccati_sweep_boxed"]


_STEP_JACOBIANS = types.void(JAC_TYPE, _mat, _cube, _mat, _mat, _vec, _f8, _cube, _cube)


def _step_jacobians_for(NZ, NU, NW):
    """:func:`step_jacobians` with the state, input and road sizes fixed (0: read from the arrays)."""

    def step_jacobians(jac, Z, Y, U, W, p, dt, A, B):
        """RK4 step Jacobians along a trajectory.

        Parameters
        ----------
        jac : compiled model Jacobian
        Z, Y : states (N+1, nz) and stage states (N, 3, nz) from ``rk4.forward``
        U, W, p, dt : as for ``rk4.forward``
        A : shape (N, nz, nz), output: ``dz_{k+1}/dz_k``
        B : shape (N, nz, nu), output: ``dz_{k+1}/du_k``
        """
        n = U.shape[0]
        nu = NU if NU else U.shape[1]
        nz = NZ if NZ else Z.shape[1]
        nw = NW if NW else W.shape[1]
        if nu != U.shape[1] or nz != Z.shape[1] or nw != W.shape[1]:
            raise ValueError("step_jacobians: the arrays' sizes differ from the kernel's")
        m = nz + nu
        J = np.empty((nz, nz))
        G = np.empty((nz, nu))
        dk = np.empty((nz, m))
        dy = np.empty((nz, m))
        acc = np.empty((nz, m))
        # the model is called through scratch buffers, not row views (see rk4.forward)
        y = np.empty(nz)
        u = np.empty(nu)
        w = np.empty(nw)
        sixth = dt / 6.0
        for k in range(n):
            for j in range(nu):
                u[j] = U[k, j]
            # stage 1: dk1 = [J1, G1]
            for i in range(nz):
                y[i] = Z[k, i]
            for j in range(nw):
                w[j] = W[2 * k, j]
            jac(y, u, w, p, J, G)
            for i in range(nz):
                for c in range(nz):
                    dk[i, c] = J[i, c]
                for c in range(nu):
                    dk[i, nz + c] = G[i, c]
                for c in range(m):
                    acc[i, c] = sixth * dk[i, c]
            for s in range(3):
                # stage s + 2 at y = z + c dt k_{s+1}: dy = [I, 0] + c dt dk ; dk = J dy + [0, G]
                c_dt = dt if s == 2 else 0.5 * dt
                for i in range(nz):
                    for c in range(m):
                        dy[i, c] = c_dt * dk[i, c]
                    dy[i, i] += 1.0
                    y[i] = Y[k, s, i]
                for j in range(nw):
                    w[j] = W[2 * k + 1 + s // 2, j]
                jac(y, u, w, p, J, G)
                # dk = J dy + [0, G], skipping the zeros of J (most of a mechanical model's)
                for i in range(nz):
                    for c in range(m):
                        dk[i, c] = 0.0
                    for c in range(nu):
                        dk[i, nz + c] = G[i, c]
                    for j in range(nz):
                        a = J[i, j]
                        if a != 0.0:
                            for c in range(m):
                                dk[i, c] += a * dy[j, c]
                b_dt = sixth if s == 2 else 2.0 * sixth
                for i in range(nz):
                    for c in range(m):
                        acc[i, c] += b_dt * dk[i, c]
            for i in range(nz):
                for c in range(nz):
                    A[k, i, c] = acc[i, c]
                A[k, i, i] += 1.0
                for c in range(nu):
                    B[k, i, c] = acc[i, nz + c]

    return step_jacobians


step_jacobians = njit(_STEP_JACOBIANS, nogil=True, error_model="numpy")(_step_jacobians_for(0, 0, 0))


@njit(nogil=True)
def _cholesky_solve(M, rhs, out, nu, ncol, L):
    """Solve ``M out = rhs`` for SPD ``M`` (nu, nu), ``rhs`` (nu, ncol). Returns False if not SPD."""
    for i in range(nu):
        for j in range(i + 1):
            acc = M[i, j]
            for q in range(j):
                acc -= L[i, q] * L[j, q]
            if i == j:
                if acc <= 0.0:
                    return False
                L[i, i] = np.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    for c in range(ncol):
        for i in range(nu):  # forward substitution
            acc = rhs[i, c]
            for q in range(i):
                acc -= L[i, q] * out[q, c]
            out[i, c] = acc / L[i, i]
        for i in range(nu - 1, -1, -1):  # back substitution
            acc = out[i, c]
            for q in range(i + 1, nu):
                acc -= L[q, i] * out[q, c]
            out[i, c] = acc / L[i, i]
    return True


_LQ_SWEEP = types.boolean(_cube, _cube, _mat, _mat, _cube, _cube, _cube, _vec, _mat, _f8, _mat, _mat, _mat, _mat,
                          _cube, _vec, types.int64)


def _lq_sweep_for(NX, NU):
    """:func:`lq_sweep` with the state and input sizes fixed (0: read from the arrays)."""

    def lq_sweep(A, B, lx, lu, Lxx, Lux, Luu, lxN, LxxN, mu, lower, upper, U, kff, K, expected, n_lead):
        """Backward Riccati sweep of ``min sum_k l_k(dx_k, du_k) + l_N(dx_N)`` over ``du_k = kff_k + K_k dx_k``.

        With ``dx_{k+1} = A_k dx_k + B_k du_k``, ``l_k = lx_k' dx + lu_k' du + 1/2 dx' Lxx_k dx +
        du' Lux_k dx + 1/2 du' Luu_k du`` and ``l_N = lxN' dx + 1/2 dx' LxxN dx``.

        Parameters
        ----------
        A (N, nx, nx), B (N, nx, nu) : the linear dynamics
        lx (N, nx), lu (N, nu), Lxx (N, nx, nx), Lux (N, nu, nx), Luu (N, nu, nu) : stage costs;
            the Hessians ``Lxx, Lux, Luu`` of shape (1, ...) for the same at every stage
        lxN (nx,), LxxN (nx, nx) : final cost
        mu : added to the diagonal of ``Q_uu`` (Levenberg-Marquardt), >= 0
        lower, upper : shape (N, nu) or (1, nu), bounds on the step ``du_k`` (each stage then solves
            its box-constrained QP, :func:`ridecontrol.kernels.boxqp.box_qp_gains`, and clamped
            controls get no feedback); shape (0, nu): unbounded
        U : shape (N, nu): the bounds are on the control ``U_k + du_k`` instead (the step of
            :func:`riccati_sweep_boxed`); shape (0, nu): on the step
        kff (N, nu), K (N, nu, nx), expected (2,) : outputs, as for :func:`riccati_sweep`
        n_lead : ``nx``, or the leading states of a structured ``A = [[A11, 0], [A21, A22]]`` whose
            ``A22`` is block-diagonal in 2x2 blocks (the Wk filters' states in modal form behind the
            car's, :mod:`ridecontrol.kernels.objective_mpc`): the products skip its zeros, with the
            same sums as the dense ones

        Returns
        -------
        bool
            False if some ``Q_uu`` was not positive definite.
        """
        n = lu.shape[0]
        nu = NU if NU else lu.shape[1]
        nx = NX if NX else lx.shape[1]
        if nu != lu.shape[1] or nx != lx.shape[1]:
            raise ValueError("lq_sweep: the arrays' sizes differ from the kernel's")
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
        varying = Lxx.shape[0] > 1
        shifted = U.shape[0] > 0
        bounded = lower.shape[0] > 0
        per_step = lower.shape[0] > 1
        lo = np.empty(nu)
        hi = np.empty(nu)
        free = np.empty(nu, dtype=np.bool_)
        work = np.empty((5, nu))
        # the stage's step, copied to kff[k], K[k] at the end of the stage: views of those rows, or a
        # helper taking the stage's arrays, cost reference-count updates that took as long as the algebra
        kk = np.empty(nu)
        Kk = np.empty((nu, nx))
        for i in range(nx):
            Vx[i] = lxN[i]
            for j in range(nx):
                Vxx[i, j] = LxxN[i, j]
        expected[0] = 0.0
        expected[1] = 0.0
        for k in range(n - 1, -1, -1):
            # the stage's quadratic model from the value function after it: Q_x = lx + A' V_x,
            # Q_xx = Lxx + A' V_xx A, Q_u = lu + B' V_x, Q_uu = Luu + B' V_xx B + mu I, Q_ux = Lux + B' V_xx A
            Ak = A[k]
            Bk = B[k]
            h = k if varying else 0
            if n_lead == nx:  # apart: on a dense A the structured loops take 1.06-1.09 times as long
                for i in range(nx):
                    for j in range(nx):
                        VA[i, j] = 0.0
                    for j in range(nu):
                        VB[i, j] = 0.0
                    for q in range(nx):
                        v = Vxx[i, q]
                        for j in range(nx):
                            VA[i, j] += v * Ak[q, j]
                        for j in range(nu):
                            VB[i, j] += v * Bk[q, j]
                for i in range(nx):
                    acc = lx[k, i]
                    for q in range(nx):
                        acc += Ak[q, i] * Vx[q]
                    Qx[i] = acc
                    for j in range(nx):
                        Qxx[i, j] = Lxx[h, i, j]
                    for q in range(nx):
                        a = Ak[q, i]
                        for j in range(nx):
                            Qxx[i, j] += a * VA[q, j]
            else:  # the same sums without the zeros of the structured A
                for i in range(nx):
                    for j in range(nx):
                        VA[i, j] = 0.0
                    for j in range(nu):
                        VB[i, j] = 0.0
                    for q in range(nx):
                        v = Vxx[i, q]
                        for j in range(n_lead):
                            VA[i, j] += v * Ak[q, j]
                        for j in range(nu):
                            VB[i, j] += v * Bk[q, j]
                    for q in range(n_lead, nx, 2):  # the 2x2 blocks of A22
                        v0, v1 = Vxx[i, q], Vxx[i, q + 1]
                        VA[i, q] = v0 * Ak[q, q] + v1 * Ak[q + 1, q]
                        VA[i, q + 1] = v0 * Ak[q, q + 1] + v1 * Ak[q + 1, q + 1]
                for i in range(nx):
                    first, last = (0, nx) if i < n_lead else (i - (i - n_lead) % 2, i - (i - n_lead) % 2 + 2)
                    acc = lx[k, i]
                    for q in range(first, last):
                        acc += Ak[q, i] * Vx[q]
                    Qx[i] = acc
                    for j in range(nx):
                        Qxx[i, j] = Lxx[h, i, j]
                    for q in range(first, last):
                        a = Ak[q, i]
                        for j in range(nx):
                            Qxx[i, j] += a * VA[q, j]
            for i in range(nu):
                acc = lu[k, i]
                for q in range(nx):
                    acc += Bk[q, i] * Vx[q]
                Qu[i] = acc
                for j in range(nu):
                    acc = Luu[h, i, j]
                    for q in range(nx):
                        acc += Bk[q, i] * VB[q, j]
                    Quu[i, j] = acc
                Quu[i, i] += mu
                for j in range(nx):
                    acc = Lux[h, i, j]
                    for q in range(nx):
                        acc += Bk[q, i] * VA[q, j]
                    Qux[i, j] = acc
            if bounded:
                b = k if per_step else 0
                for i in range(nu):
                    lo[i] = lower[b, i] - U[k, i] if shifted else lower[b, i]
                    hi[i] = upper[b, i] - U[k, i] if shifted else upper[b, i]
            # the step du = kk + Kk dx: the box-QP, or the Cholesky solve of Q_uu [kk Kk] = -[Q_u Q_ux]
            if nu == 1:  # one input: the one-variable cases of both, their arithmetic written here (the
                # calls, with their arrays' reference counts, cost more than the algebra)
                quu = Quu[0, 0]
                if bounded:  # box_qp's projected Newton point; box_qp_gains' gain on a free input
                    if not quu > 0.0:
                        return False
                    root = np.sqrt(quu)
                    newton = -Qu[0] / quu
                    kk[0] = min(max(newton, lo[0]), hi[0])
                    free_input = lo[0] <= newton <= hi[0]
                    for j in range(nx):
                        Kk[0, j] = -Qux[0, j] / root / root if free_input else 0.0
                else:  # _cholesky_solve's
                    if quu <= 0.0:
                        return False
                    root = np.sqrt(quu)
                    kk[0] = -Qu[0] / root / root
                    for j in range(nx):
                        Kk[0, j] = -Qux[0, j] / root / root
            elif bounded:
                for i in range(nu):
                    kk[i] = 0.0
                if not box_qp_gains(Quu, Qu, Qux, lo, hi, kk, Kk, free, L, work):
                    return False
            else:
                for i in range(nu):
                    rhs[i, 0] = -Qu[i]
                    for j in range(nx):
                        rhs[i, j + 1] = -Qux[i, j]
                if not _cholesky_solve(Quu, rhs, sol, nu, nx + 1, L):
                    return False
                for i in range(nu):
                    kk[i] = sol[i, 0]
                    for j in range(nx):
                        Kk[i, j] = sol[i, j + 1]
            for i in range(nu):
                Quu[i, i] -= mu  # the value function uses the model's own Q_uu
            # V_x = Q_x + K' (Q_uu kff + Q_u) + Q_ux' kff ; V_xx = Q_xx + K' (Q_uu K + Q_ux) + Q_ux' K
            for q in range(nu):
                acc = 0.0
                for r in range(nu):
                    acc += Quu[q, r] * kk[r]
                m[q] = acc + Qu[q]
                for j in range(nx):
                    acc = 0.0
                    for r in range(nu):
                        acc += Quu[q, r] * Kk[r, j]
                    M[q, j] = acc + Qux[q, j]
            for i in range(nx):
                acc = Qx[i]
                for q in range(nu):
                    acc += Kk[q, i] * m[q] + Qux[q, i] * kk[q]
                Vx[i] = acc
                for j in range(nx):
                    Vxx[i, j] = Qxx[i, j]
                for q in range(nu):
                    a = Kk[q, i]
                    c = Qux[q, i]
                    for j in range(nx):
                        Vxx[i, j] += a * M[q, j] + c * Kk[q, j]
            for i in range(nx):  # keep V_xx symmetric against round-off
                for j in range(i):
                    v = 0.5 * (Vxx[i, j] + Vxx[j, i])
                    Vxx[i, j] = v
                    Vxx[j, i] = v
            for i in range(nu):
                expected[0] += kk[i] * Qu[i]
                for j in range(nu):
                    expected[1] += kk[i] * Quu[i, j] * kk[j]
                kff[k, i] = kk[i]
                for j in range(nx):
                    K[k, i, j] = Kk[i, j]
        return True

    return lq_sweep


lq_sweep = njit(_LQ_SWEEP, nogil=True, error_model="numpy")(_lq_sweep_for(0, 0))


# The same kernels with their sizes fixed at compile time: the same source and arithmetic (bit for
# bit), with the loops' trip counts known to the compiler, which unrolls them (about twice as fast
# on the quarter-car). The open-loop Gauss-Newton and the receding-horizon loops run on them; each
# size compiles once, into the disk cache.


@functools.lru_cache(maxsize=None)
def sized_step_jacobians(nz: int, nu: int, nw: int):
    """:func:`step_jacobians` compiled for ``nz`` states, ``nu`` inputs and ``nw`` road inputs."""
    return njit(_STEP_JACOBIANS, nogil=True, error_model="numpy")(_step_jacobians_for(int(nz), int(nu), int(nw)))


@functools.lru_cache(maxsize=None)
def sized_lq_sweep(nx: int, nu: int):
    """:func:`lq_sweep` compiled for ``nx`` states and ``nu`` inputs."""
    return njit(_LQ_SWEEP, nogil=True, error_model="numpy")(_lq_sweep_for(int(nx), int(nu)))


@njit(nogil=True)
def _weighted_rows(M, X, scale, out):
    """``out_k = scale M x_k`` for the rows ``x_k`` of ``X``."""
    n, m = X.shape
    for k in range(n):
        for i in range(M.shape[0]):
            acc = 0.0
            for q in range(m):
                acc += M[i, q] * X[k, q]
            out[k, i] = acc * scale


_RICCATI_SWEEP_BOXED = types.boolean(_cube, _cube, _mat, _mat, _f8, _mat, _mat, _mat, _f8, _mat, _mat, _mat, _cube,
                                     _vec)


def _riccati_sweep_boxed_for(lq_sweep):
    """:func:`riccati_sweep_boxed` on the compiled ``lq_sweep`` (the generic one, or one of a model's sizes)."""

    def riccati_sweep_boxed(A, B, Z, U, dt, QT, Qz, Qu, mu, lower, upper, kff, K, expected):
        """:func:`riccati_sweep` with the controls kept in ``lower_k <= U_k + du_k <= upper_k``.

        Each stage solves the box-constrained QP of its step with
        :func:`ridecontrol.kernels.boxqp.box_qp_gains` (control-limited DDP): ``kff_k`` is the
        constrained minimiser, found from ``du = 0``, and the rows of ``K_k`` of the clamped
        controls are zero. The value function is propagated with these ``kff_k, K_k`` as in the
        unbounded sweep.

        Parameters
        ----------
        lower, upper : shape (N, nu), or (1, nu) for the same bounds at every step: bounds on the
            control ``U_k + du_k`` (``-inf``/``inf``: none; a ``U_k`` outside them is brought back
            by the step); shape (0, nu): unbounded, the Cholesky solve of :func:`riccati_sweep`
        other parameters, outputs and the return value : as for :func:`riccati_sweep`; ``expected``
            is the model's change for the step ``a kff``, which stays in the box for ``0 <= a <= 1``
        """
        n, nu = U.shape
        nz = Z.shape[1]
        # the cost dt (1/2 z' Qz z + 1/2 u' Qu u) + 1/2 z_N' QT z_N as lq_sweep's stage rows: the
        # gradients at (z_k, u_k), and the Hessians, one for every stage
        lx = np.empty((n, nz))
        lu = np.empty((n, nu))
        lxN = np.empty((1, nz))
        _weighted_rows(Qz, Z[:n], dt, lx)
        _weighted_rows(Qu, U, dt, lu)
        _weighted_rows(QT, Z[n:], 1.0, lxN)
        Lxx = (dt * Qz).reshape((1, nz, nz))
        Luu = (dt * Qu).reshape((1, nu, nu))
        return lq_sweep(A, B, lx, lu, Lxx, np.zeros((1, nu, nz)), Luu, lxN[0], QT, mu, lower, upper, U, kff, K, expected,
                        nz)

    return riccati_sweep_boxed


riccati_sweep_boxed = njit(_RICCATI_SWEEP_BOXED, nogil=True, error_model="numpy")(_riccati_sweep_boxed_for(lq_sweep))


@functools.lru_cache(maxsize=None)
def sized_riccati_sweep_boxed(nz: int, nu: int):
    """:func:`riccati_sweep_boxed` compiled for ``nz`` states and ``nu`` inputs."""
    return njit(_RICCATI_SWEEP_BOXED, nogil=True, error_model="numpy")(_riccati_sweep_boxed_for(sized_lq_sweep(nz, nu)))


@njit(
    types.boolean(_cube, _cube, _mat, _mat, _f8, _mat, _mat, _mat, _f8, _mat, _cube, _vec),
    nogil=True, error_model="numpy",
)
def riccati_sweep(A, B, Z, U, dt, QT, Qz, Qu, mu, kff, K, expected):
    """Backward sweep of the Gauss-Newton (iterative LQR) step.

    Minimises the quadratic model of ``J`` around ``(Z, U)`` over ``du_k = kff_k +
    K_k dz_k``; ``mu`` is added to the diagonal of ``Q_uu`` (Levenberg-Marquardt).

    Parameters
    ----------
    A, B : step Jacobians from :func:`step_jacobians`
    Z, U : the current trajectory, (N+1, nz) and (N, nu)
    dt, QT, Qz, Qu : the cost
    mu : regularisation, >= 0
    kff : shape (N, nu), output: feedforward step
    K : shape (N, nu, nz), output: feedback gain
    expected : shape (2,), output: ``(sum kff' Q_u, sum kff' Q_uu kff)``, so the model
        predicts the change ``a*e0 + a**2/2*e1`` of ``J`` for the step ``a kff``

    Returns
    -------
    bool
        False if some ``Q_uu`` was not positive definite (raise ``mu`` and retry).
    """
    unbounded = np.empty((0, U.shape[1]))
    return riccati_sweep_boxed(A, B, Z, U, dt, QT, Qz, Qu, mu, unbounded, unbounded, kff, K, expected)
