"""Compiled receding horizon on a cost with ``[objective]`` output terms: the comfort plan of mpc.

Each window is solved by the Gauss-Newton of :mod:`ridecontrol.optimizers.gauss_newton` on an
output objective (:meth:`ridecontrol.costs.OutputCost.lq_model`), compiled: the same
linear-quadratic model on the state augmented by the Wk filters' states, the same Riccati
sweep (:func:`ridecontrol.kernels.riccati.lq_sweep`), step (:func:`lq_direction`), projection
onto the force limit, regularisation and acceptance rules (:mod:`ridecontrol.kernels.types`),
and the same stopping tests (relative decrease, projected gradient). The gradient of the
stopping test is the linear-quadratic model's (its first derivatives are exact), so no
adjoint sweep is run. A step predicted to lower the cost by less than ``tol`` of it is not
taken: the warm start is converged to rounding.

The Wk filters are a state-space cascade (:func:`ridecontrol.costs.wk_state_space`). The
plan's grid has step ``h = ps dt``: each window starts at the sample, its forces are held over
``h`` and its filters run at ``h``. The filters' state at the window's start is that of a
filter at step ``h`` driven by the closed loop's outputs at ``t_k - h, t_k - 2h, ...``: one
filter per phase of the plant's step within ``h`` (``objective_mpc_step``).
"""

from __future__ import annotations

import functools

import numpy as np
from numba import types

from .jit import njit
from .mpc import RICCATI_FAILED, ROLLOUT_DIVERGED, monotonic_ns, thread_cpu_ns
from .boxqp import window_box
from .outputs import lq_direction, output_signals
from .riccati import sized_lq_sweep, sized_step_jacobians
from .rk4 import forward, quadratic_cost
from .types import (
    JAC_TYPE, MIN_STEP, MU_MAX, MU_START, RHS_TYPE, raised_regularisation, sufficient_decrease, F8 as _f8,
    I8 as _i8, VEC as _vec, IVEC as _ivec, MAT as _mat, CUBE as _cube,
)

__all__ = ["sized_objective_mpc", "ROWS", "FILTER", "WORK_MATRICES", "WORK_CUBES"]

_raised_regularisation = njit(inline="always")(raised_regularisation)
_sufficient_decrease = njit(inline="always")(sufficient_decrease)

# residual kinds, as ridecontrol.costs numbers them
_FILTERED, _EXCESS, _POWER = 1, 2, 3

#: The output rows (``OutputCost``): Cz, Cu, Cf, Cw, q, kind, filter slot (-1: none), input of a power, travel limit.
ROWS = types.Tuple((_mat, _mat, _mat, _mat, _vec, _ivec, _ivec, _ivec, _f8))
#: The Wk filter at the plan's step: Ad, Bd, Cd, Dd, and 1 if Ad is block-diagonal in 2x2 blocks (a modal
#: form, whose zeros the Riccati sweep skips), else 0.
FILTER = types.Tuple((_mat, _vec, _vec, _f8, _i8))
#: Work matrices of a window: Z, Zt (N+1, nz); Y, R, S (N, m); lx (N, nx); lu, kff, dU, Ut (N, nu); lam (N+1, nx); LxxN (nx, nx);
#: the per-stage box of the command windows, stage_lower, stage_upper (N, nu).
WORK_MATRICES = 14
#: Work cubes: stages, stages_t (N, 3, nz); A (N, nz, nz); B (N, nz, nu); Yz (N, m, nz); Yu (N, m, nu);
#: Ax (N, nx, nx); Bx (N, nx, nu); Lxx (N, nx, nx); Lux (N, nu, nx); Luu (N, nu, nu); K (N, nu, nx).
WORK_CUBES = 12


@njit(nogil=True, error_model="numpy")
def _residuals(Y, U, rows, filt, X0, R, S):
    """Residuals ``R`` and their derivatives ``S = dR/dY`` (filtered rows: 1) of the outputs ``Y``
    (as :meth:`OutputCost.residuals`), the filtered rows through the state-space filter from ``X0``."""
    kind, slot, u_index, travel_max = rows[5], rows[6], rows[7], rows[8]
    Ad, Bd, Cd, Dd = filt[0], filt[1], filt[2], filt[3]
    n, m = Y.shape
    ns = Bd.shape[0]
    x = np.empty(ns)
    nxt = np.empty(ns)
    for r in range(m):
        kd = kind[r]
        if kd == _FILTERED:
            for i in range(ns):
                x[i] = X0[slot[r], i]
            for k in range(n):
                y = Y[k, r]
                acc = Dd * y
                for i in range(ns):
                    acc += Cd[i] * x[i]
                R[k, r] = acc
                S[k, r] = 1.0
                for i in range(ns):
                    a = Bd[i] * y
                    for c in range(ns):
                        a += Ad[i, c] * x[c]
                    nxt[i] = a
                for i in range(ns):
                    x[i] = nxt[i]
        elif kd == _EXCESS:
            for k in range(n):
                y = Y[k, r]
                excess = abs(y) - travel_max
                if excess > 0.0:
                    R[k, r] = excess if y > 0.0 else -excess
                    S[k, r] = 1.0
                else:
                    R[k, r] = 0.0
                    S[k, r] = 0.0
        elif kd == _POWER:
            for k in range(n):
                R[k, r] = U[k, u_index[r]] * Y[k, r]
                S[k, r] = U[k, u_index[r]]
        else:
            for k in range(n):
                R[k, r] = Y[k, r]
                S[k, r] = 1.0


@njit(nogil=True, error_model="numpy")
def _cost(rhs, jac, p, z0, U, W, dt, Qz, Qu, QT, rows, filt, X0, Z, stages, Y, R, S, Yz, Yu):
    """The window's whole cost under ``U`` (the rollout into ``Z``, ``stages``); ``inf`` if it diverges."""
    if forward(rhs, z0, U, W, p, dt, Z, stages) >= 0:
        return np.inf
    output_signals(rhs, jac, Z, U, W, p, rows[0], rows[1], rows[2], rows[3], Y, Yz[:0], Yu[:0])
    _residuals(Y, U, rows, filt, X0, R, S)
    q = rows[4]
    acc = 0.0
    for k in range(Y.shape[0]):
        for r in range(Y.shape[1]):
            acc += q[r] * R[k, r] * R[k, r]
    return quadratic_cost(Z, U, QT, Qz, Qu, dt) + 0.5 * dt * acc


@njit(nogil=True, error_model="numpy")
def _lq_model(Z, U, Y, Yz, Yu, R, S, A, B, rows, filt, Qz, Qu, QT, dt, Ax, Bx, lx, lu, Lxx, Lux, Luu, lxN, LxxN):
    """:meth:`OutputCost.lq_model` stage by stage: the Gauss-Newton model on the augmented state."""
    q, kind, slot, u_index = rows[4], rows[5], rows[6], rows[7]
    Ad, Bd, Cd, Dd = filt[0], filt[1], filt[2], filt[3]
    n, nu = U.shape
    nz = Z.shape[1]
    m = Y.shape[1]
    nx = lx.shape[1]
    ns = Bd.shape[0]
    Rx = np.zeros((m, nx))
    Ru = np.zeros((m, nu))
    # the states a residual depends on: the car's, and a filtered row's own filter
    columns = np.empty((m, nx), dtype=np.int64)
    n_columns = np.empty(m, dtype=np.int64)
    for r in range(m):
        n_columns[r] = nz + (ns if kind[r] == _FILTERED else 0)
        for t in range(nz):
            columns[r, t] = t
        for t in range(nz, n_columns[r]):
            columns[r, t] = nz + slot[r] * ns + t - nz
    for k in range(n):
        for i in range(nx):
            for j in range(nx):
                Ax[k, i, j] = 0.0
            for j in range(nu):
                Bx[k, i, j] = 0.0
        for i in range(nz):
            for j in range(nz):
                Ax[k, i, j] = A[k, i, j]
            for j in range(nu):
                Bx[k, i, j] = B[k, i, j]
        for r in range(m):
            s = Dd if kind[r] == _FILTERED else S[k, r]
            for c in range(nz):
                Rx[r, c] = s * Yz[k, r, c]
            for c in range(nz, nx):
                Rx[r, c] = 0.0
            for c in range(nu):
                Ru[r, c] = s * Yu[k, r, c]
            if kind[r] == _FILTERED:
                b = nz + slot[r] * ns
                for i in range(ns):
                    Rx[r, b + i] = Cd[i]
                    for c in range(ns):
                        Ax[k, b + i, b + c] = Ad[i, c]
                    for c in range(nz):
                        Ax[k, b + i, c] = Bd[i] * Yz[k, r, c]
                    for c in range(nu):
                        Bx[k, b + i, c] = Bd[i] * Yu[k, r, c]
            elif kind[r] == _POWER:
                Ru[r, u_index[r]] += Y[k, r]
        # the residuals' sums, each row only over the states it depends on (its columns)
        for i in range(nx):
            lx[k, i] = 0.0
            for j in range(nx):
                Lxx[k, i, j] = 0.0
        for i in range(nu):
            lu[k, i] = 0.0
            for j in range(nx):
                Lux[k, i, j] = 0.0
            for j in range(nu):
                Luu[k, i, j] = dt * Qu[i, j]
        for r in range(m):
            w = dt * q[r]
            wr = w * R[k, r]
            for t in range(n_columns[r]):
                i = columns[r, t]
                a = w * Rx[r, i]
                lx[k, i] += wr * Rx[r, i]
                for c in range(n_columns[r]):
                    Lxx[k, i, columns[r, c]] += a * Rx[r, columns[r, c]]
            for i in range(nu):
                a = w * Ru[r, i]
                lu[k, i] += wr * Ru[r, i]
                for c in range(n_columns[r]):
                    Lux[k, i, columns[r, c]] += a * Rx[r, columns[r, c]]
                for j in range(nu):
                    Luu[k, i, j] += a * Ru[r, j]
        for i in range(nz):
            acc = 0.0
            for j in range(nz):
                acc += Qz[i, j] * Z[k, j]
                Lxx[k, i, j] += dt * Qz[i, j]
            lx[k, i] += dt * acc
        for i in range(nu):
            acc = 0.0
            for j in range(nu):
                acc += Qu[i, j] * U[k, j]
            lu[k, i] += dt * acc
    for i in range(nx):
        lxN[i] = 0.0
        for j in range(nx):
            LxxN[i, j] = 0.0
    for i in range(nz):
        acc = 0.0
        for j in range(nz):
            acc += QT[i, j] * Z[n, j]
            LxxN[i, j] = QT[i, j]
        lxN[i] = acc


@njit(nogil=True, error_model="numpy")
def _projected_gradient_norm(Ax, Bx, lx, lu, lxN, U, lower, upper, dt, lam):
    """The norm :meth:`Objective.projected_gradient_norm` takes, of ``dJ/du`` from the model's adjoint
    ``lam_k = lx_k + Ax_k' lam_{k+1}``, ``dJ/du_k = lu_k + Bx_k' lam_{k+1}``, in ``x = sqrt(dt) u``."""
    n, nu = U.shape
    nx = lx.shape[1]
    scale = np.sqrt(dt)
    bounded = lower.shape[0] > 0
    per_step = lower.shape[0] > 1
    for i in range(nx):
        lam[n, i] = lxN[i]
    acc2 = 0.0
    for k in range(n - 1, -1, -1):
        for j in range(nu):
            g = lu[k, j]
            for i in range(nx):
                g += Bx[k, i, j] * lam[k + 1, i]
            g /= scale
            if bounded:
                x = U[k, j] * scale
                b = k if per_step else 0
                g = min(max(x - g, lower[b, j] * scale), upper[b, j] * scale) - x
            acc2 += g * g
        for i in range(nx):
            acc = lx[k, i]
            for c in range(nx):
                acc += Ax[k, c, i] * lam[k + 1, c]
            lam[k, i] = acc
    return np.sqrt(acc2)


_GN = _i8(RHS_TYPE, JAC_TYPE, _vec, _vec, _mat, _f8, _mat, _mat, _mat, _mat, _mat, _ivec, _vec, _i8, _f8, _f8, _f8, ROWS,
          FILTER,
          _mat, _mat, types.UniTuple(_mat, WORK_MATRICES), types.UniTuple(_cube, WORK_CUBES), _vec, _vec)


def _objective_gn_for(step_jacobians, lq_sweep):
    """``objective_gn`` on the compiled linearisation and sweep of the plan's sizes."""

    def objective_gn(rhs, jac, p, z0, W, dt, Qz, Qu, QT, lower, upper, window_state, window_half, n_iter, tol, gtol,
                     small, rows, filt, X0, U, mats, cubes, lxN, expected):
        """At most ``n_iter`` Gauss-Newton iterations on one window, from the warm start ``U``.

        Parameters
        ----------
        rhs, jac, p : the plan's model
        z0 : shape (nz,), the window's first state; W : shape (2n+1, nw), its road inputs on half steps
        dt : the plan's step [s]; Qz, Qu, QT : the quadratic cost, QT the window's terminal weight
        lower, upper : shape (1, nu), the force limit; shape (0, nu): none
        window_state, window_half : the inputs' command windows (``mpc_sample`` of :func:`ridecontrol.kernels.mpc.sized_mpc`),
            kept per stage around the iterate's states; shape (0,): none
        n_iter, tol, gtol : iteration limit, relative-decrease and gradient tests (the optimiser's)
        small : a step predicted to lower the cost by less than this share of it is not taken
        rows, filt : the output terms (:data:`ROWS`, :data:`FILTER`); X0 : shape (filtered rows, ns),
            the filters' state at the window's start
        U : shape (n, nu), in: the warm start (it is projected onto the limit); out: the plan
        mats, cubes, lxN (nx,), expected (2,) : work arrays (:data:`WORK_MATRICES`, :data:`WORK_CUBES`)
            of at least the window's length

        Returns
        -------
        int
            The iterations done, or ``ROLLOUT_DIVERGED`` / ``RICCATI_FAILED``.
        """
        n, nu = U.shape
        Z, Zt, Y, R, S, lx, lu, kff, dU, Ut, lam, LxxN, stage_lower, stage_upper = mats
        stages, stages_t, A, B, Yz, Yu, Ax, Bx, Lxx, Lux, Luu, K = cubes
        Z, Zt, Y, R, S, lx, lu, kff, dU, Ut, lam = (Z[:n + 1], Zt[:n + 1], Y[:n], R[:n], S[:n], lx[:n], lu[:n], kff[:n],
                                                    dU[:n], Ut[:n], lam[:n + 1])
        stages, stages_t, A, B, Yz, Yu = stages[:n], stages_t[:n], A[:n], B[:n], Yz[:n], Yu[:n]
        Ax, Bx, Lxx, Lux, Luu, K = Ax[:n], Bx[:n], Lxx[:n], Lux[:n], Luu[:n], K[:n]
        bounded = lower.shape[0] > 0
        windowed = window_state.shape[0] > 0
        lo, hi = (stage_lower[:n], stage_upper[:n]) if windowed else (lower, upper)
        n_lead = Z.shape[1] if filt[4] else lx.shape[1]
        if bounded:
            for k in range(n):
                for j in range(nu):
                    U[k, j] = min(max(U[k, j], lower[0, j]), upper[0, j])
        f = _cost(rhs, jac, p, z0, U, W, dt, Qz, Qu, QT, rows, filt, X0, Z, stages, Y, R, S, Yz, Yu)
        if windowed and np.isfinite(f):  # the warm start within its windows (a converged one is not moved)
            window_box(Z, lower, upper, window_state, window_half, lo, hi)
            for k in range(n):
                for j in range(nu):
                    U[k, j] = min(max(U[k, j], lo[k, j]), hi[k, j])
            f = _cost(rhs, jac, p, z0, U, W, dt, Qz, Qu, QT, rows, filt, X0, Z, stages, Y, R, S, Yz, Yu)
        if not np.isfinite(f):
            return ROLLOUT_DIVERGED
        mu_scale = 0.0
        for i in range(nu):
            mu_scale = max(mu_scale, abs(Qu[i, i]))
        mu_scale *= dt
        mu = 0.0
        gnorm0 = 0.0
        for iteration in range(n_iter):
            step_jacobians(jac, Z, stages, U, W, p, dt, A, B)
            output_signals(rhs, jac, Z, U, W, p, rows[0], rows[1], rows[2], rows[3], Y, Yz, Yu)
            _lq_model(Z, U, Y, Yz, Yu, R, S, A, B, rows, filt, Qz, Qu, QT, dt, Ax, Bx, lx, lu, Lxx, Lux, Luu, lxN, LxxN)
            if windowed:
                window_box(Z, lower, upper, window_state, window_half, lo, hi)
            if n_iter > 1:  # the optimiser's gradient test of the previous iterate
                gnorm = _projected_gradient_norm(Ax, Bx, lx, lu, lxN, U, lo, hi, dt, lam)
                if iteration == 0:
                    gnorm0 = gnorm
                elif gnorm <= gtol * gnorm0:
                    return iteration
            while True:  # a new step for the same linearisation, more regularised each time
                while not lq_sweep(Ax, Bx, lx, lu, Lxx, Lux, Luu, lxN, LxxN, mu, lo, hi, U, kff, K, expected, n_lead):
                    mu = _raised_regularisation(mu, mu_scale)
                    if mu > MU_MAX * mu_scale:
                        return RICCATI_FAILED
                if -expected[0] <= small * abs(f):
                    return iteration
                lq_direction(Ax, Bx, kff, K, dU)
                alpha, f_try = 1.0, np.inf
                while alpha >= MIN_STEP:
                    for k in range(n):
                        for j in range(nu):
                            v = U[k, j] + alpha * dU[k, j]
                            b = k if windowed else 0
                            Ut[k, j] = min(max(v, lo[b, j]), hi[b, j]) if bounded or windowed else v
                    f_try = _cost(rhs, jac, p, z0, Ut, W, dt, Qz, Qu, QT, rows, filt, X0, Zt, stages_t, Y, R, S, Yz, Yu)
                    if _sufficient_decrease(f, f_try, alpha, expected[0], expected[1]):
                        break
                    alpha *= 0.5
                if alpha >= MIN_STEP:
                    break
                if mu >= MU_MAX * mu_scale:
                    return iteration
                mu = max(100.0 * mu, MU_START * mu_scale)  # lean towards gradient descent
            if alpha == 1.0:
                mu /= 10.0
            decrease = (f - f_try) / max(abs(f), abs(f_try), 1.0)
            f = f_try
            for k in range(n):
                for j in range(nu):
                    U[k, j] = Ut[k, j]
            Z, Zt = Zt, Z
            stages, stages_t = stages_t, stages
            if decrease <= tol:  # (R, S are the accepted rollout's: the line search's last)
                return iteration + 1
        return n_iter

    return objective_gn


@njit(nogil=True, error_model="numpy")
def _outputs_at(rhs, p, z, u, w, rows, f, y):
    """The output rows at one point (as :func:`output_signals`)."""
    Cz, Cu, Cf, Cw = rows[0], rows[1], rows[2], rows[3]
    rhs(z, u, w, p, f)
    for r in range(Cz.shape[0]):
        acc = 0.0
        for i in range(z.shape[0]):
            acc += Cz[r, i] * z[i] + Cf[r, i] * f[i]
        for j in range(u.shape[0]):
            acc += Cu[r, j] * u[j]
        for j in range(w.shape[0]):
            acc += Cw[r, j] * w[j]
        y[r] = acc


def _step_for(objective_gn):
    """``_step`` around the compiled ``objective_gn`` of the plan's sizes."""

    def _step(rhs, jac, p, Wc, dt, ps, sample_steps, n_road, k, Qz, Qu, QT, P, box, plant_box, window_state, window_half,
              n_iter, tol, gtol, small, rows, filt, z, plan, filters, ring, last, state, mats, cubes, lxN, expected, u_out, seconds,
              cpu_seconds, iterations):
        """Step ``k`` of the closed loop: advance the filters, re-plan on a sample, give the force.

        Parameters
        ----------
        rhs, jac, p : the plan's model; Wc : shape (2 n_road + 1, nw), the previewed road on the
            half steps of ``dt``
        dt, ps, sample_steps : the plant's step, the plan's step in plant steps, the sample in plant steps
        n_road : plant steps of previewed road; k : this step (0, 1, ... in order)
        Qz, Qu, QT : the cost; P : terminal weight of a window that ends before the road
        box : shape (2, nu), the lower and upper bounds of the inputs the plan keeps; shape (0, nu): none
        plant_box : shape (2, nu), the bounds of the input given (``-inf, inf``: none)
        window_state, window_half, n_iter, tol, gtol, small : as for ``objective_gn``
        rows, filt : the output terms at the plan's step (``objective_gn``)
        z : shape (nz,), the measured state
        plan : shape (N, nu), the plan (kept between steps); N is the horizon in plan steps
        filters : shape (ps, filtered rows, ns), the filters' state per phase (zero at first);
            ring : shape (ps, m), the outputs of the last ``ps`` steps; last : shape (2, max(nz, nu)),
            the previous step's state and force
        state : shape (2,) int64, the step of the latest plan and its length (``-1, 0`` before any)
        mats, cubes, lxN, expected : work arrays of ``objective_gn``
        u_out : shape (nu,), output: the force to hold over this step
        seconds, cpu_seconds, iterations : per sample, outputs: the plan's wall and CPU time [s], its status

        Returns
        -------
        int
            The sample's status (iterations, or negative) on a sample, else 0.
        """
        nz, nu = z.shape[0], plan.shape[1]
        m = ring.shape[1]
        slot = rows[6]
        Ad, Bd = filt[0], filt[1]
        ns = Bd.shape[0]
        nw = Wc.shape[1]
        if k > 0:  # the outputs of the previous step, then the filter of this step's phase
            _outputs_at(rhs, p, last[0, :nz], last[1, :nu], Wc[2 * (k - 1)], rows, np.empty(nz), ring[(k - 1) % ps])
        if k >= ps:
            x = filters[k % ps]
            nxt = np.empty(ns)
            for r in range(m):
                if slot[r] >= 0:
                    for i in range(ns):
                        a = Bd[i] * ring[k % ps, r]
                        for c in range(ns):
                            a += Ad[i, c] * x[slot[r], c]
                        nxt[i] = a
                    for i in range(ns):
                        x[slot[r], i] = nxt[i]
        status = 0
        n = min(plan.shape[0], (n_road - k) // ps)
        if k % sample_steps == 0 and n >= 1:
            s = k // sample_steps
            start, start_cpu = monotonic_ns(), thread_cpu_ns()
            # the previous plan on this window's grid, its steps interpolated where the grids differ
            # by part of a step (a sample shorter than the plan's step); zero past its end
            shift, part = divmod(k - state[0], ps) if state[0] >= 0 else (0, 0)
            phi = part / ps
            for j in range(n):
                for i in range(nu):
                    here = plan[j + shift, i] if j + shift < state[1] else 0.0
                    after = plan[j + shift + 1, i] if j + shift + 1 < state[1] else 0.0
                    plan[j, i] = (1.0 - phi) * here + phi * after
            W = np.empty((2 * n + 1, nw))
            for j in range(2 * n + 1):
                for i in range(nw):
                    W[j, i] = Wc[2 * k + j * ps, i]
            status = objective_gn(rhs, jac, p, z, W, ps * dt, Qz, Qu, QT if k + n * ps == n_road else P, box[:1], box[1:],
                                  window_state, window_half, n_iter, tol, gtol, small, rows, filt, filters[k % ps],
                                  plan[:n], mats, cubes, lxN, expected)
            state[0], state[1] = k, n
            seconds[s] = 1e-9 * (monotonic_ns() - start)
            cpu_seconds[s] = 1e-9 * (thread_cpu_ns() - start_cpu)
            iterations[s] = status
        j = min((k - state[0]) // ps, state[1] - 1)
        for i in range(nu):
            u_out[i] = min(max(plan[j, i], plant_box[0, i]), plant_box[1, i]) if j >= 0 else 0.0
            last[1, i] = u_out[i]
        for i in range(nz):
            last[0, i] = z[i]
        return status

    return _step


_STEP = _i8(RHS_TYPE, JAC_TYPE, _vec, _mat, _f8, _i8, _i8, _i8, _i8, _mat, _mat, _mat, _mat, _mat, _mat, _ivec, _vec,
            _i8, _f8, _f8, _f8, *ROWS.types, *FILTER.types, _vec, _mat, _cube, _mat, _mat, _ivec, *(_mat,) * WORK_MATRICES,
            *(_cube,) * WORK_CUBES, _vec, _vec, _vec, _vec, _vec, _ivec)


def _objective_mpc_step_for(_step):
    """``objective_mpc_step`` around the compiled ``_step`` of the plan's sizes."""

    def objective_mpc_step(rhs, jac, p, Wc, dt, ps, sample_steps, n_road, k, Qz, Qu, QT, P, box, plant_box, window_state,
                           window_half, n_iter, tol, gtol, small, Cz, Cu, Cf, Cw, q, kind, slot, u_index, travel_max,
                           Ad, Bd, Cd, Dd, modal, z, plan, filters, ring, last, state, Z, Zt, Y, R, S, lx, lu, kff, dU,
                           Ut, lam, LxxN, stage_lower, stage_upper, stages, stages_t, A, B, Yz, Yu, Ax, Bx, Lxx, Lux, Luu, K, lxN, expected, u_out, seconds,
                           cpu_seconds, iterations):
        """One step from Python (``_step``), with the tuples of the output terms, the filter and the work
        arrays passed flat: a tuple argument costs numba's dispatch from Python hundreds of microseconds."""
        return _step(rhs, jac, p, Wc, dt, ps, sample_steps, n_road, k, Qz, Qu, QT, P, box, plant_box, window_state,
                     window_half, n_iter, tol, gtol, small, (Cz, Cu, Cf, Cw, q, kind, slot, u_index, travel_max),
                     (Ad, Bd, Cd, Dd, modal), z, plan, filters, ring, last, state,
                     (Z, Zt, Y, R, S, lx, lu, kff, dU, Ut, lam, LxxN, stage_lower, stage_upper),
                     (stages, stages_t, A, B, Yz, Yu, Ax, Bx, Lxx, Lux, Luu, K), lxN, expected, u_out, seconds,
                     cpu_seconds, iterations)

    return objective_mpc_step


_LOOP = _i8(RHS_TYPE, _vec, _mat, _i8, _i8, RHS_TYPE, JAC_TYPE, _vec, _mat, _f8, _i8, _i8, _i8, _mat, _mat, _mat, _mat,
            _mat, _mat, _ivec, _vec, _i8, _f8, _f8, _f8, ROWS, FILTER, _mat, _cube, _mat, _mat, _ivec,
            types.UniTuple(_mat, WORK_MATRICES), types.UniTuple(_cube, WORK_CUBES), _vec, _vec, _vec, _vec, _ivec,
            _mat, _mat)


def _objective_mpc_closed_loop_for(_step):
    """``objective_mpc_closed_loop`` around the compiled ``_step`` of the plan's sizes."""

    def objective_mpc_closed_loop(plant_rhs, plant_p, plant_W, k_start, k_stop, rhs, jac, p, Wc, dt, ps, sample_steps,
                                  n_road, Qz, Qu, QT, P, box, plant_box, window_state, window_half, n_iter, tol, gtol,
                                  small, rows, filt, plan,
                                  filters, ring, last, state, mats, cubes, lxN, expected, seconds, cpu_seconds,
                                  iterations, Zp, Up):
        """Steps ``k_start`` to ``k_stop - 1`` of the closed loop: ``objective_mpc_step`` and the plant
        (its model, parameters, road inputs on its half steps; its state at ``k_start`` is ``Zp[k_start]``).

        Returns -1, or the first step whose plan failed (its sample's ``iterations`` is negative) or
        after which the plant's state is not finite. ``Up`` receives the force given.
        """
        nz, nu = Zp.shape[1], Up.shape[1]
        z = np.empty(nz)
        u = np.empty(nu)
        no_stages = np.empty((0, 3, nz))
        for k in range(k_start, k_stop):
            for i in range(nz):
                z[i] = Zp[k, i]
            if _step(rhs, jac, p, Wc, dt, ps, sample_steps, n_road, k, Qz, Qu, QT, P, box, plant_box, window_state,
                     window_half, n_iter, tol, gtol, small, rows, filt, z, plan, filters, ring, last, state, mats, cubes, lxN, expected, u, seconds,
                     cpu_seconds, iterations) < 0:
                return k
            for i in range(nu):
                Up[k, i] = u[i]
            if forward(plant_rhs, z, Up[k:k + 1], plant_W[2 * k:2 * k + 3], plant_p, dt, Zp[k:k + 2], no_stages) >= 0:
                return k
        return -1

    return objective_mpc_closed_loop


@functools.lru_cache(maxsize=None)
def sized_objective_mpc(nz: int, nu: int, nw: int, nx: int):
    """``(objective_mpc_step, objective_mpc_closed_loop)`` (docstrings above) compiled for a plan on a model
    of ``nz`` states, ``nu`` inputs and ``nw`` road inputs, whose state augmented by the Wk filters'
    has ``nx``: on the step Jacobians and the sweep of those sizes
    (:func:`ridecontrol.kernels.riccati.sized_step_jacobians`, :func:`~ridecontrol.kernels.riccati.sized_lq_sweep`)."""
    options = dict(nogil=True, error_model="numpy")
    gn = njit(_GN, **options)(_objective_gn_for(sized_step_jacobians(nz, nu, nw), sized_lq_sweep(nx, nu)))
    step = njit(**options)(_step_for(gn))
    return (njit(_STEP, **options)(_objective_mpc_step_for(step)),
            njit(_LOOP, **options)(_objective_mpc_closed_loop_for(step)))
