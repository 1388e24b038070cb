"""Compiled output-feedback loop: the sensors, the extended Kalman filter and ``mpc``, one plant step at a time.

The loop of :class:`ridecontrol.estimation.feedback.EstimatedStatePolicy` with an
:class:`ridecontrol.controllers.mpc.MPCPolicy` (the paper's quadratic cost) and the filter's
default case (``[estimator] road = "known"``, no ``linearisation_noise``; any ``process_noise``),
in the same order and with the same arithmetic as the Python loop of that class
(:mod:`ridecontrol.estimation.ekf`), so that both give the same run to rounding. Each step ``k``:

1. the sensors read the plant at ``t_k`` with the force held before: ``C z + D f(z, u_{k-1}, w_k)``
   of the plant's model, plus the pre-drawn noise and bias; a signal whose sample time does not
   fall on ``k`` is missing (NaN);
2. the filter updates with the signals read (Joseph form; ``H = C + D df/dz`` from the filter
   model's ``jac``); its gain solves the innovation covariance by Cholesky
   (:func:`ridecontrol.kernels.riccati._cholesky_solve`; the Python filter by LU), and is zero
   where that covariance is not positive definite (the Python filter: where it is singular);
3. at a sample start, ``mpc`` plans from the estimate (``mpc_sample`` of :func:`ridecontrol.kernels.mpc.sized_mpc`);
4. the plant steps with the force clipped to its box (:func:`ridecontrol.kernels.rk4.rk4_sweep`);
5. the filter predicts with its model's RK4 step and exact step Jacobians
   (:func:`~ridecontrol.kernels.rk4.rk4_sweep`, :func:`~ridecontrol.kernels.riccati.step_jacobians`):
   ``P = Phi P Phi' + Q``.

Each step's estimator work (update and prediction) and plan are timed inside the loop with the
clocks of :mod:`ridecontrol.kernels.mpc` (wall and thread CPU); the filter's predicted signals at
its estimate, which only a report needs, are computed outside the timed intervals.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import types

from .jit import njit
from .mpc import monotonic_ns, sized_mpc, thread_cpu_ns
from .outputs import measured_signals
from .riccati import _cholesky_solve, step_jacobians
from .rk4 import rk4_sweep
from .types import (JAC_TYPE, RHS_TYPE, F8 as _f8, I8 as _i8, VEC as _vec, IVEC as _ivec, MAT as _mat,
                    CUBE as _cube)

__all__ = ["sized_output_feedback_loop", "PLAN_FAILED", "PLANT_DIVERGED", "FILTER_DIVERGED"]

#: What stopped ``output_feedback_loop`` (its ``failure[0]``; the step is its return value).
PLAN_FAILED, PLANT_DIVERGED, FILTER_DIVERGED = 1, 2, 3


@njit(nogil=True)
def _signals(rhs, jac, p, z, u, w, C, D, rates, y, H, f, J, G, with_jacobian):
    """``y = C z + D f(z, u, w)`` (:func:`~ridecontrol.kernels.outputs.measured_signals`) and,
    ``with_jacobian``, ``H = C + D df/dz`` (the model's ``jac``)."""
    measured_signals(rhs, p, z, u, w, C, D, rates, f, y)
    if with_jacobian:
        ny, nz = C.shape
        for i in range(ny):
            for c in range(nz):
                H[i, c] = C[i, c]
        if rates:
            jac(z, u, w, p, J, G)
            for i in range(ny):
                for c in range(nz):
                    acc = 0.0
                    for q in range(nz):
                        acc += D[i, q] * J[q, c]
                    H[i, c] += acc


@njit(nogil=True)
def _update(x, P, Y, y_hat, H, R, read, Hr, PHt, S, L, X, e, IKH, T):
    """The Joseph-form update of ``x``, ``P`` with the signals ``read`` of ``Y`` (ekf.update)."""
    n = x.shape[0]
    ny = Y.shape[0]
    m = 0
    for i in range(ny):
        if read[i]:
            for c in range(n):
                Hr[m, c] = H[i, c]
            e[m] = Y[i] - y_hat[i]
            m += 1
    for a in range(n):  # P H'
        for j in range(m):
            acc = 0.0
            for b in range(n):
                acc += P[a, b] * Hr[j, b]
            PHt[a, j] = acc
    ii = 0
    for i in range(ny):  # S = H P H' + R (the rows read)
        if not read[i]:
            continue
        jj = 0
        for j in range(ny):
            if not read[j]:
                continue
            acc = 0.0
            for a in range(n):
                acc += Hr[ii, a] * PHt[a, jj]
            S[ii, jj] = acc + R[i, j]
            jj += 1
        ii += 1
    for j in range(m):  # the right-hand side (P H')' of S X = (P H')', K = X'
        for a in range(n):
            T[j, a] = PHt[a, j]
    if not _cholesky_solve(S, T, X, m, n, L):
        for j in range(m):  # nothing to learn
            for a in range(n):
                X[j, a] = 0.0
    for a in range(n):
        acc = 0.0
        for j in range(m):
            acc += X[j, a] * e[j]
        x[a] += acc
    for a in range(n):  # I - K H
        for b in range(n):
            acc = 0.0
            for j in range(m):
                acc += X[j, a] * Hr[j, b]
            IKH[a, b] = (1.0 if a == b else 0.0) - acc
    for a in range(n):  # T = (I - K H) P
        for b in range(n):
            acc = 0.0
            for c in range(n):
                acc += IKH[a, c] * P[c, b]
            T[a, b] = acc
    ii = 0
    for i in range(ny):  # PHt = K R (n, m)
        if not read[i]:
            continue
        for a in range(n):
            acc = 0.0
            jj = 0
            for j in range(ny):
                if read[j]:
                    acc += X[jj, a] * R[j, i]
                    jj += 1
            PHt[a, ii] = acc
        ii += 1
    for a in range(n):  # P = T (I - K H)' + K R K'
        for b in range(n):
            acc = 0.0
            for c in range(n):
                acc += T[a, c] * IKH[b, c]
            kr = 0.0
            for j in range(m):
                kr += PHt[a, j] * X[j, b]
            P[a, b] = acc + kr


@njit(nogil=True)
def _propagate(A, P, Q, T):
    """``P = A P A' + Q``."""
    n = P.shape[0]
    for a in range(n):
        for b in range(n):
            acc = 0.0
            for c in range(n):
                acc += A[a, c] * P[c, b]
            T[a, b] = acc
    for a in range(n):
        for b in range(n):
            acc = 0.0
            for c in range(n):
                acc += T[a, c] * A[b, c]
            P[a, b] = acc + Q[a, b]


_OFB = _i8(
    # the plant and its sensors
    RHS_TYPE, _vec, _mat, _mat, _f8, _mat, _mat, _i8, _mat, _ivec,
    # the filter
    RHS_TYPE, JAC_TYPE, _vec, _mat, _mat, _mat, _i8, _mat, _mat,
    # the steps to run
    _i8, _i8, _i8,
    # mpc: as mpc_sample's arguments
    RHS_TYPE, JAC_TYPE, _vec, _mat, _f8, _mat, _mat, _mat, _mat, _mat, _mat, _mat, _mat, _ivec, _vec, _i8, _f8, _i8,
    _mat, _cube, _mat, _mat, _cube, _mat, _cube, _cube, _mat, _cube, _vec, _mat, _cube, _mat, _mat, _mat, _mat, _ivec,
    # the loop's state between calls
    _vec, _mat, _vec, _vec,
    # outputs
    _mat, _mat, _mat, _mat, _mat, _cube, _mat, _vec, _vec, _vec, _vec, _vec, _vec, _ivec, _ivec,
)


def _output_feedback_loop_for(mpc_sample):
    """``output_feedback_loop`` around the compiled ``mpc_sample`` of the controller's model's sizes."""

    def output_feedback_loop(plant_rhs, plant_p, plant_W, plant_box, dt, plant_C, plant_D, plant_rates, noise, steps,
                             rhs, jac, p, W, C, D, rates, R, Q,
                             every, k_start, k_stop,
                             mpc_rhs, mpc_jac, mpc_p, Wc, Ts, Qz, Qu, QT, Pt, K_tail, u_box, lower, upper, window_state,
                             window_half, n_iter, tol, n_road, plan_u, plan_K, plan_z, Zw, Yw, Uw, Aw, Bw, kff, Kw,
                             expected, Zt, Yt, Ut, Uff, stage_lower, stage_upper, mpc_state,
                             x, P, u_prev, u,
                             Z, U, Y_true, Y, X, PX, Y_est, t_est, c_est, t_plan, c_plan, solve_s, solve_cpu, iterations,
                             failure):
        """Steps ``k_start`` to ``k_stop - 1`` of the output-feedback loop (module docstring).

        Parameters
        ----------
        plant_rhs, plant_p, plant_W, plant_box, dt : the plant (its model, its road inputs on the
            half-step grid, the bounds of its inputs, the step)
        plant_C, plant_D, plant_rates : shape (ny, nz), (ny, nz), int: its sensors, ``C z + D f`` (``rates``
            0: ``D`` is zero and ``f`` is not evaluated)
        noise : shape (N+1, ny), the sensors' noise plus bias at each step; steps : shape (ny,), each
            signal's sample time in steps
        rhs, jac, p, W, C, D, rates : the filter's model, its road inputs (the known road) on the
            half-step grid and the signals it expects
        R, Q : shape (ny, ny), (nz, nz), the measurement noise covariance and the process noise per step
        every : steps per sample of mpc; k_start, k_stop : the steps to run (``k_stop <= N + 1``)
        mpc_rhs ... mpc_state : mpc's arguments, as for ``mpc_sample`` (:func:`ridecontrol.kernels.mpc.sized_mpc`)
        x, P : shape (nz,), (nz, nz), in and out: the filter's prediction at ``t_{k_start}`` and its covariance
        u_prev, u : shape (nu,), in and out: the force held before ``t_{k_start}``, and mpc's latest force
        Z : shape (N+1, nz), the plant's states (``Z[k_start]`` given; out from ``k_start + 1``)
        U : shape (N, nu), out: the applied force
        Y_true, Y, Y_est : shape (N+1, ny), out: the true signals, the measured ones (NaN where not
            read) and those the updated estimate predicts
        X, PX : shape (N+1, nz), (N+1, nz, nz), out: the estimate after each step's update, and its covariance
        t_est, c_est, t_plan, c_plan : shape (N+1,), out: each step's estimator work (update and
            prediction) and plan, wall and thread CPU [s]
        solve_s, solve_cpu, iterations : shape (n_samples,), out: each sample's plan, as mpc reports it
        failure : shape (1,), out: :data:`PLAN_FAILED` (``iterations`` of the sample says how), :data:`PLANT_DIVERGED`
            or :data:`FILTER_DIVERGED`

        Returns
        -------
        int
            -1, or the step at which the loop stopped (``failure`` says why).
        """
        n_steps = U.shape[0]
        nz, nu = x.shape[0], u.shape[0]
        ny, nw, nwd = C.shape[0], plant_W.shape[1], W.shape[1]
        # scratch buffers: the model is called with contiguous buffers, not row views (see rk4.rk4_sweep)
        z = np.empty(nz)
        f = np.empty(nz)
        J = np.empty((nz, nz))
        G = np.empty((nz, nu))
        wp = np.empty(nw)
        wd = np.empty(nwd)
        y = np.empty(ny)
        y_hat = np.empty(ny)
        yk = np.empty(ny)
        H = np.empty((ny, nz))
        no_H = np.empty((0, 0))
        read = np.empty(ny, dtype=np.bool_)
        Hr = np.empty((ny, nz))
        PHt = np.empty((nz, ny))
        S = np.empty((ny, ny))
        L = np.empty((ny, ny))
        Xk = np.empty((ny, nz))
        e = np.empty(ny)
        IKH = np.empty((nz, nz))
        T = np.empty((max(nz, ny), nz))
        U1 = np.empty((1, nu))
        Z2 = np.empty((2, nz))
        Y1 = np.empty((1, 3, nz))
        A1 = np.empty((1, nz, nz))
        B1 = np.empty((1, nz, nu))
        no_box = np.empty((2, nu))
        for i in range(nu):
            no_box[0, i] = -np.inf
            no_box[1, i] = np.inf
        no_gain = np.empty((0, nu, nz))
        no_ref = np.empty((0, nz))
        no_stages = np.empty((0, 3, nz))
        no_rates = np.empty((0, nz))
        for k in range(k_start, k_stop):
            # 1. the sensors read the plant
            for c in range(nz):
                z[c] = Z[k, c]
            for j in range(nw):
                wp[j] = plant_W[2 * k, j]
            _signals(plant_rhs, jac, plant_p, z, u_prev, wp, plant_C, plant_D, plant_rates, y, no_H, f, J, G, False)
            any_read = False
            for i in range(ny):
                Y_true[k, i] = y[i]
                if k % steps[i] == 0:
                    Y[k, i] = y[i] + noise[k, i]
                else:
                    Y[k, i] = np.nan
                yk[i] = Y[k, i]
                read[i] = np.isfinite(yk[i])
                any_read = any_read or read[i]
            # 2. the filter's update
            start, start_cpu = monotonic_ns(), thread_cpu_ns()
            for j in range(nwd):
                wd[j] = W[2 * k, j]
            if any_read:
                _signals(rhs, jac, p, x, u_prev, wd, C, D, rates, y_hat, H, f, J, G, True)
                _update(x, P, yk, y_hat, H, R, read, Hr, PHt, S, L, Xk, e, IKH, T)
            t_est[k] = 1e-9 * (monotonic_ns() - start)
            c_est[k] = 1e-9 * (thread_cpu_ns() - start_cpu)
            for c in range(nz):
                X[k, c] = x[c]
                for b in range(nz):
                    PX[k, c, b] = P[c, b]
            _signals(rhs, jac, p, x, u_prev, wd, C, D, rates, y, no_H, f, J, G, False)
            for i in range(ny):
                Y_est[k, i] = y[i]
            if k == n_steps:
                break
            # 3. the plan, at a sample's start, from the estimate
            t_plan[k] = 0.0
            c_plan[k] = 0.0
            if k % every == 0:
                s = k // every
                for c in range(nz):
                    z[c] = x[c]  # mpc_sample reads its state from its own buffer
                start, start_cpu = monotonic_ns(), thread_cpu_ns()
                status = mpc_sample(mpc_rhs, mpc_jac, mpc_p, Wc, Ts, Qz, Qu, QT, Pt, K_tail, u_box, lower, upper,
                                    window_state, window_half, n_iter, tol, s, n_road, z, plan_u, plan_K, plan_z, Zw, Yw,
                                    Uw, Aw, Bw, kff, Kw, expected, Zt, Yt, Ut, Uff, stage_lower, stage_upper, mpc_state,
                                    u)
                t_plan[k] = 1e-9 * (monotonic_ns() - start)
                c_plan[k] = 1e-9 * (thread_cpu_ns() - start_cpu)
                solve_s[s], solve_cpu[s], iterations[s] = t_plan[k], c_plan[k], status
                if status < 0:
                    failure[0] = PLAN_FAILED
                    return k
            # 4. the plant's step with the force clipped to its box
            for i in range(nu):
                u[i] = min(max(u[i], plant_box[0, i]), plant_box[1, i])
                U1[0, i] = u[i]
            for c in range(nz):
                z[c] = Z[k, c]
            if rk4_sweep(plant_rhs, z, U1, no_gain, no_ref, plant_box, plant_W[2 * k: 2 * k + 3], plant_p,
                         dt, 1, Z[k:k + 2], U[k:k + 1], no_stages, no_rates) >= 0:
                failure[0] = PLANT_DIVERGED
                return k
            # 5. the filter's prediction
            start, start_cpu = monotonic_ns(), thread_cpu_ns()
            W3 = W[2 * k: 2 * k + 3]
            if rk4_sweep(rhs, x, U1, no_gain, no_ref, no_box, W3, p, dt, 1, Z2, U1, Y1, no_rates) >= 0:
                failure[0] = FILTER_DIVERGED
                return k
            step_jacobians(jac, Z2, Y1, U1, W3, p, dt, A1, B1)
            for c in range(nz):
                x[c] = Z2[1, c]
            _propagate(A1[0], P, Q, T)
            t_est[k] += 1e-9 * (monotonic_ns() - start)
            c_est[k] += 1e-9 * (thread_cpu_ns() - start_cpu)
            for i in range(nu):
                u_prev[i] = u[i]
        return -1

    return output_feedback_loop


@functools.lru_cache(maxsize=None)
def sized_output_feedback_loop(nz: int, nu: int, nw: int):
    """``output_feedback_loop`` (docstring above) compiled around the mpc of a controller's model of
    ``nz`` states, ``nu`` inputs and ``nw`` road inputs (:func:`ridecontrol.kernels.mpc.sized_mpc`)."""
    return njit(_OFB, nogil=True, error_model="numpy")(_output_feedback_loop_for(sized_mpc(nz, nu, nw)[0]))
