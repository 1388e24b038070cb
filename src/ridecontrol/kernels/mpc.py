"""Compiled receding-horizon (MPC) loop: one Gauss-Newton real-time iteration per sample.

The controller plans on its own grid, one interval per sample of ``Ts``, the control held
over each interval (as the plant receives it), with the RK4 step of docs/method.md over
``Ts`` and the previewed road inputs ``Wc`` on the half-sample grid. Each sample
(``mpc_sample``, compiled for the model's sizes by :func:`sized_mpc`):

1. shifts the previous plan by one sample (feedforward ``u``, gains ``K``, reference ``z``;
   the new last interval follows the tail gain, ``u = -K_tail z``) and rolls it out from the
   measured state with its feedback, ``u_j = u_plan_j - K_j (z_j - z_plan_j)`` (iLQR's
   forward pass, from the new state), which gives a feasible trajectory and its stages;
2. linearises the RK4 map along it and solves the window's linear-quadratic problem by one
   backward Riccati sweep, with the force limit a box-constrained QP at each stage
   (:func:`ridecontrol.kernels.riccati_sweep_boxed`, control-limited DDP); a rate-limited
   actuator's command window around its force (:func:`ridecontrol.kernels.boxqp.window_box`)
   narrows each stage's box, so the plan never commands beyond what the actuator follows;
3. applies ``u_0 + kff_0`` and keeps ``(u + kff, K, z)`` as the plan of the next sample.

With ``n_iter > 1`` steps 2-3 repeat within the sample, each new step taken by a rollout
with the step halved until the window's cost falls enough. This is the Gauss-Newton of
:mod:`ridecontrol.optimizers.gauss_newton`, compiled: the same sweeps, the same regularisation
and acceptance rules (:mod:`ridecontrol.kernels.types`, compiled here from the same source);
for real time, a step that no halving accepts ends the sample's iterations instead of being
retried more regularised. The rollouts clip the force to the limit too
(a clamped control gets no feedback from the sweep). The window's terminal weight is ``P``
(e.g. the LQR value function), or ``QT`` when the window reaches the end of the road.

``mpc_closed_loop`` runs a range of samples against a plant (its own model
parameters and road) and times each sample's solve, in wall and in thread CPU time; it is
plain compiled code, so the per-sample cost is the sweeps' alone.
"""

from __future__ import annotations

import functools

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .jit import njit
from .boxqp import window_box
from .riccati import sized_riccati_sweep_boxed, sized_step_jacobians
from .rk4 import quadratic_cost, rk4_sweep
from .types import (
    JAC_TYPE, MIN_STEP, MU_MAX, RHS_TYPE, raised_regularisation, sufficient_decrease, F8 as _f8, I8 as _i8,
    VEC as _vec, IVEC as _ivec, MAT as _mat, CUBE as _cube,
)

__all__ = ["sized_mpc", "monotonic_ns", "thread_cpu_ns", "ROLLOUT_DIVERGED", "RICCATI_FAILED"]


# the optimiser's step rules, compiled from their one definition
_raised_regularisation = njit(inline="always")(raised_regularisation)
_sufficient_decrease = njit(inline="always")(sufficient_decrease)

#: Status of ``mpc_sample`` (otherwise the number of Gauss-Newton iterations done).
ROLLOUT_DIVERGED = -1
RICCATI_FAILED = -2


def _clock(clock_id: int, what: str):
    """An intrinsic reading the clock ``clock_id`` of libc ``clock_gettime`` in nanoseconds, from
    compiled code (no Python object involved, so the functions calling it stay in numba's disk cache)."""

    @intrinsic
    def read(typingctx):
        def codegen(context, builder, signature, args):
            i64, i32 = ir.IntType(64), ir.IntType(32)
            timespec = ir.LiteralStructType([i64, i64])
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i32, [i32, timespec.as_pointer()]),
                                                "clock_gettime")
            ts = cgutils.alloca_once(builder, timespec)
            builder.call(fn, [ir.Constant(i32, clock_id), ts])
            zero = ir.Constant(i32, 0)
            sec = builder.load(builder.gep(ts, [zero, zero]))
            nsec = builder.load(builder.gep(ts, [zero, ir.Constant(i32, 1)]))
            return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

        return types.int64(), codegen

    read.__doc__ = f"{what} [ns], from compiled code."
    return read


#: Wall time (Linux ``CLOCK_MONOTONIC``) and the calling thread's CPU time (``CLOCK_THREAD_CPUTIME_ID``):
#: the first is what a real-time loop sees, the second leaves out the time the thread was not running.
monotonic_ns = _clock(1, "CLOCK_MONOTONIC")
thread_cpu_ns = _clock(3, "CLOCK_THREAD_CPUTIME_ID")


@njit(nogil=True)
def _shift(plan_u, plan_K, plan_z, K_tail, n, n_prev):
    """Shift the plan by one interval (the first sample, ``n_prev = 0``: all tail)."""
    nu, nz = plan_K.shape[1], plan_K.shape[2]
    for j in range(n):
        if j + 1 < n_prev:
            for i in range(nu):
                plan_u[j, i] = plan_u[j + 1, i]
                for c in range(nz):
                    plan_K[j, i, c] = plan_K[j + 1, i, c]
            for c in range(nz):
                plan_z[j, c] = plan_z[j + 1, c]
        else:
            for i in range(nu):
                plan_u[j, i] = 0.0
                for c in range(nz):
                    plan_K[j, i, c] = K_tail[i, c]
            for c in range(nz):
                plan_z[j, c] = 0.0


_SAMPLE = _i8(RHS_TYPE, JAC_TYPE, _vec, _mat, _f8, _mat, _mat, _mat, _mat, _mat, _mat, _mat, _mat, _ivec, _vec, _i8,
              _f8, _i8, _i8, _vec,
              _mat, _cube, _mat, _mat, _cube, _mat, _cube, _cube, _mat, _cube, _vec, _mat, _cube, _mat, _mat, _mat,
              _mat, _ivec, _vec)


def _mpc_sample_for(step_jacobians, riccati_sweep_boxed):
    """``mpc_sample`` on the compiled linearisation and sweep of a model's sizes."""

    def mpc_sample(rhs, jac, p, Wc, Ts, Qz, Qu, QT, P, K_tail, u_box, lower, upper, window_state, window_half, n_iter,
                   tol, s, n_road, z, plan_u, plan_K, plan_z, Z, Y, U, A, B, kff, K, expected, Zt, Yt, Ut, Uff,
                   stage_lower, stage_upper, state, u_out):
        """One sample of the receding-horizon controller (see the module docstring).

        Parameters
        ----------
        rhs, jac, p : the controller's model (compiled functions and parameters)
        Wc : shape (2 n_road + 1, nw), previewed road inputs on the half-sample grid
        Ts : sample time, the plan's step [s]
        Qz, Qu, QT : the cost; P : terminal weight of a window that ends before the road
        K_tail : shape (nu, nz), feedback of a plan's new last interval
        u_box : shape (2, nu), the lower and upper bounds of the inputs the plan keeps (``-inf, inf``: none)
        lower, upper : its rows as shape (1, nu), for the box-constrained QP of each stage; shape
            (0, nu) without bounds (see :func:`ridecontrol.kernels.riccati_sweep_boxed`)
        window_state, window_half : shape (nu,), the inputs' command windows (a rate-limited actuator:
            :func:`ridecontrol.kernels.boxqp.window_box`), kept per stage around the plan's states by
            the QPs (``window_state[i] = -1``: none); shape (0,): no input has one
        n_iter : Gauss-Newton iterations, >= 1; tol : stop earlier when the predicted decrease
            is below ``tol`` times the window's cost
        s, n_road : this sample and the samples of previewed road; a window ends at the road's
            end, and with ``QT`` there (past the plant's end: every window ends with ``P``)
        z : shape (nz,), the measured state
        plan_u, plan_K, plan_z : shapes (N, nu), (N, nu, nz), (N, nz): the plan, kept between
            samples; ``N`` is the horizon in samples
        Z, Y, U, A, B, kff, K, expected, Zt, Yt, Ut, Uff, stage_lower, stage_upper : work arrays of the
            window sizes
        state : shape (1,) int64: the previous window's length (0 before the first sample)
        u_out : shape (nu,), output: the force to hold over this sample

        Returns
        -------
        int
            The iterations done, or ``ROLLOUT_DIVERGED`` / ``RICCATI_FAILED``.
        """
        N, nu = plan_u.shape
        nz = z.shape[0]
        n = min(N, n_road - s)
        terminal = QT if s + n == n_road else P
        W = Wc[2 * s: 2 * (s + n) + 1]
        no_rates = np.empty((0, nz))
        _shift(plan_u, plan_K, plan_z, K_tail, n, state[0])
        state[0] = n
        if rk4_sweep(rhs, z, plan_u[:n], plan_K[:n], plan_z[:n], u_box, W, p, Ts, 1, Z[:n + 1], U[:n], Y[:n], no_rates) >= 0:
            return ROLLOUT_DIVERGED
        f = quadratic_cost(Z[:n + 1], U[:n], terminal, Qz, Qu, Ts) if n_iter > 1 else 0.0
        mu_scale = 0.0
        for i in range(nu):
            mu_scale = max(mu_scale, Ts * Qu[i, i])
        windowed = window_state.shape[0] > 0
        lo, hi = (stage_lower[:n], stage_upper[:n]) if windowed else (lower, upper)
        iterations = 0
        while True:
            step_jacobians(jac, Z[:n + 1], Y[:n], U[:n], W, p, Ts, A[:n], B[:n])
            if windowed:
                window_box(Z, u_box[:1], u_box[1:], window_state, window_half, lo, hi)
            mu = 0.0
            while not riccati_sweep_boxed(A[:n], B[:n], Z[:n + 1], U[:n], Ts, terminal, Qz, Qu, mu, lo, hi, kff[:n],
                                          K[:n], expected):
                mu = _raised_regularisation(mu, mu_scale)
                if mu > MU_MAX * mu_scale:
                    return RICCATI_FAILED
            for j in range(n):  # the rollouts' sign: u = u_ff - K (z - z_ref)
                for i in range(nu):
                    for c in range(nz):
                        K[j, i, c] = -K[j, i, c]
            iterations += 1
            if iterations >= n_iter or -expected[0] <= tol * f:
                break
            alpha, f_try = 1.0, f
            while alpha >= MIN_STEP:
                for j in range(n):
                    for i in range(nu):
                        Uff[j, i] = U[j, i] + alpha * kff[j, i]
                if rk4_sweep(rhs, z, Uff[:n], K[:n], Z[:n], u_box, W, p, Ts, 1, Zt[:n + 1], Ut[:n], Yt[:n], no_rates) < 0:
                    f_try = quadratic_cost(Zt[:n + 1], Ut[:n], terminal, Qz, Qu, Ts)
                    if _sufficient_decrease(f, f_try, alpha, expected[0], expected[1]):
                        break
                alpha *= 0.5
            if alpha < MIN_STEP:  # no decrease along this step: keep it as the plan, stop here
                break
            f = f_try
            Z, Zt = Zt, Z
            Y, Yt = Yt, Y
            U, Ut = Ut, U
        for j in range(n):
            for i in range(nu):
                plan_u[j, i] = U[j, i] + kff[j, i]
                for c in range(nz):
                    plan_K[j, i, c] = K[j, i, c]
            for c in range(nz):
                plan_z[j, c] = Z[j, c]
        for i in range(nu):
            u_out[i] = min(max(plan_u[0, i], u_box[0, i]), u_box[1, i])
        return iterations

    return mpc_sample


_LOOP = _i8(RHS_TYPE, _vec, _mat, _mat, _f8, _i8, _i8, _i8,
            RHS_TYPE, JAC_TYPE, _vec, _mat, _f8, _mat, _mat, _mat, _mat, _mat, _mat, _mat, _mat, _ivec, _vec, _i8,
            _f8, _i8,
            _mat, _cube, _mat, _mat, _cube, _mat, _cube, _cube, _mat, _cube, _vec, _mat, _cube, _mat, _mat, _mat,
            _mat, _ivec,
            _mat, _mat, _vec, _vec, _ivec)


def _mpc_closed_loop_for(mpc_sample):
    """``mpc_closed_loop`` around the compiled ``mpc_sample`` of a model's sizes."""

    def mpc_closed_loop(plant_rhs, plant_p, plant_W, plant_box, dt, m, s_start, s_stop,
                        rhs, jac, p, Wc, Ts, Qz, Qu, QT, P, K_tail, u_box, lower, upper, window_state, window_half,
                        n_iter, tol, n_road, plan_u, plan_K, plan_z, Z, Y, U, A, B, kff, K, expected, Zt, Yt, Ut, Uff,
                        stage_lower, stage_upper, state, Zp, Up, seconds, cpu_seconds, iterations):
        """Samples ``s_start`` to ``s_stop - 1`` of the closed loop: controller and plant.

        Parameters
        ----------
        plant_rhs, plant_p, plant_W, plant_box, dt : the plant (its model, road inputs on its
            half-step grid, the bounds of its inputs as ``u_box`` and its step)
        m : plant steps per sample (``Ts = m dt``)
        s_start, s_stop : the samples to run; the plant's state at step ``m s_start`` is ``Zp[m s_start]``
        rhs ... state : as for ``mpc_sample``
        Zp : shape (N+1, nz), the plant's states (output from row ``m s_start + 1``)
        Up : shape (N, nu), output: the applied, saturated force
        seconds, cpu_seconds : shape (n_samples,), output: each sample's solve time [s], wall and CPU
        iterations : shape (n_samples,), output: each sample's status (see ``mpc_sample``)

        Returns
        -------
        int
            -1, or the first sample whose solve failed or after which the plant's state is not
            finite (see ``iterations`` for which).
        """
        nu, nz = Up.shape[1], Zp.shape[1]
        z = np.empty(nz)
        u = np.empty(nu)
        held = np.empty((m, nu))
        no_gain = np.empty((0, nu, nz))
        no_ref = np.empty((0, nz))
        no_stages = np.empty((0, 3, nz))
        no_rates = np.empty((0, nz))
        for s in range(s_start, s_stop):
            k = m * s
            for i in range(nz):
                z[i] = Zp[k, i]
            start, start_cpu = monotonic_ns(), thread_cpu_ns()
            status = mpc_sample(rhs, jac, p, Wc, Ts, Qz, Qu, QT, P, K_tail, u_box, lower, upper, window_state,
                                window_half, n_iter, tol, s, n_road, z, plan_u, plan_K, plan_z, Z, Y, U, A, B, kff, K,
                                expected, Zt, Yt, Ut, Uff, stage_lower, stage_upper, state, u)
            seconds[s] = 1e-9 * (monotonic_ns() - start)
            cpu_seconds[s] = 1e-9 * (thread_cpu_ns() - start_cpu)
            iterations[s] = status
            if status < 0:
                return s
            for j in range(m):
                for i in range(nu):
                    held[j, i] = u[i]
            if rk4_sweep(plant_rhs, z, held, no_gain, no_ref, plant_box, plant_W[2 * k: 2 * (k + m) + 1], plant_p, dt, 1,
                         Zp[k:k + m + 1], Up[k:k + m], no_stages, no_rates) >= 0:
                return s
        return -1

    return mpc_closed_loop


@functools.lru_cache(maxsize=None)
def sized_mpc(nz: int, nu: int, nw: int):
    """``(mpc_sample, mpc_closed_loop)`` compiled for a controller's model of ``nz`` states, ``nu``
    inputs and ``nw`` road inputs, on the linearisation and sweep of those sizes
    (:func:`ridecontrol.kernels.riccati.sized_step_jacobians`); their docstrings are above."""
    options = dict(nogil=True, error_model="numpy")
    sample = njit(_SAMPLE, **options)(_mpc_sample_for(sized_step_jacobians(nz, nu, nw),
                                                      sized_riccati_sweep_boxed(nz, nu)))
    return sample, njit(_LOOP, **options)(_mpc_closed_loop_for(sample))
