"""Gauss-Newton on the control (iterative LQR): the fastest method here on the paper's problem.

Each iteration linearises the RK4 map along the current trajectory, solves the resulting
linear-quadratic problem exactly by a backward Riccati sweep (:mod:`ridecontrol.kernels.riccati`),
and applies its step ``du_k = a kff_k + K_k (z_new_k - z_k)`` by a closed-loop rollout,
with the step ``a`` halved until the cost falls by a fair share of the predicted decrease.
Where the dynamics are close to linear, as here, it needs a handful of iterations where
the gradient methods need tens to hundreds. Every iterate is logged with the exact
adjoint gradient, like the other methods.

A force limit ``|u| <= u_max`` is kept as in control-limited DDP (Tassa, Mansard, Todorov,
ICRA 2014): each stage of the sweep solves a box-constrained QP for its step
(:func:`ridecontrol.kernels.riccati_sweep_boxed`), a clamped control gets no feedback, and
the rollout saturates at the limit; the stopping test takes the projected gradient.

With output terms in the cost (:mod:`ridecontrol.costs`) the linear-quadratic model lives
on the state augmented by the Wk filter's states, which the closed-loop rollout cannot
see; the step is then the model's own affine policy rolled through the linearised
dynamics, ``U + a dU`` (:func:`ridecontrol.kernels.outputs.lq_direction`), projected onto
the force limit, with the same acceptance test.
"""

from __future__ import annotations

import numpy as np

from ..kernels.types import MIN_STEP, MU_MAX, MU_START, raised_regularisation, sufficient_decrease
from ..results import SimulationDiverged
from .base import Optimizer, register_method

__all__ = ["GaussNewton"]

@register_method
class GaussNewton(Optimizer):
    """Gauss-Newton with Riccati sweeps; a force limit by a box-constrained QP at each stage."""

    name = "gn"
    no_decrease = "the Gauss-Newton step found no decrease; try method 'lbfgs'"

    def start(self, x0, f0, g0):
        p = self.obj.problem
        n, nz, nu = p.n_steps, p.model.n_states, p.model.n_inputs
        # the trajectory and stage states of the iterate, copied before a callback can run the problem
        rollout = p.last_rollout
        self.Z, self.Y = rollout.z.copy(), rollout.stages.copy()
        self.U = self.obj.to_u(x0).copy()
        self.A = np.empty((n, nz, nz))
        self.B = np.empty((n, nz, nu))
        self.kff = np.empty((n, nu))
        # the gain on the state, augmented by the Wk filters' states with output terms (see _lq_step)
        nx = nz if p.output_cost is None else nz + p.output_cost.n_filter_states
        self.K = np.empty((n, nu, nx))
        self.dU = None if p.output_cost is None else np.empty((n, nu))
        self.expected = np.empty(2)
        # bounds on u for the sweep: one row for every step, or none (the unbounded Cholesky step)
        self.upper = np.empty((0, nu)) if p.u_max is None else p.u_max[None, :].copy()
        self.lower = np.empty((0, nu)) if p.u_max is None else p.u_min[None, :].copy()
        self.bounded = p.u_max is not None
        self._no_shift = np.empty((0, nu))  # lq_sweep's bounds are on the step
        self.Z_new = np.empty((n + 1, nz))
        self.Y_new = np.empty((n, 3, nz))
        self.U_new = np.empty((n, nu))
        self.mu_scale = p.dt * float(np.abs(np.diag(p.Qu)).max())
        self.mu = 0.0
        # the kernels compiled for this model's sizes (the generic ones' arithmetic, unrolled)
        from ..kernels.riccati import sized_lq_sweep, sized_riccati_sweep_boxed, sized_step_jacobians

        self._step_jacobians = sized_step_jacobians(nz, nu, p.W.shape[1])
        if p.output_cost is None:
            self._riccati_sweep = sized_riccati_sweep_boxed(nz, nu)
        else:
            self._lq_sweep = sized_lq_sweep(nx, nu)

    def iterate(self, x, f, g):
        obj, p = self.obj, self.obj.problem
        model = p.model
        self._step_jacobians(model.jac, self.Z, self.Y, self.U, p.W, model.p, p.dt, self.A, self.B)
        if p.output_cost is None:
            sweep, search = self._riccati, self._line_search
        else:
            lq = p.output_cost.lq_model(model, self.Z, self.U, p.W, self.A, self.B, p.QT, p.Qz, p.Qu, p.dt)
            sweep, search = (lambda: self._lq_step(lq)), self._lq_line_search
        while True:  # a new step for the same linearisation, more regularised each time
            while not sweep():
                self.mu = raised_regularisation(self.mu, self.mu_scale)
            if self.converged(f):
                return None
            alpha = search(f)
            if alpha is not None:
                break
            if self.mu >= MU_MAX * self.mu_scale:
                return None
            self.mu = max(100.0 * self.mu, MU_START * self.mu_scale)  # lean towards gradient descent
        obj.extra_trials -= 1  # the accepted rollout is the iteration itself, not a trial
        self.mu = self.mu / 10.0 if alpha == 1.0 else self.mu
        self.U = self.U_new.copy()
        if p.output_cost is None:  # the accepted rollout is the new iterate's forward sweep: keep its buffers
            x_new, f_new, g_new = obj.of_rollout(self.U, self.Z_new, self.Y_new)
            self.Z, self.Z_new = self.Z_new, self.Z
            self.Y, self.Y_new = self.Y_new, self.Y
        else:
            x_new = obj.to_x(self.U)
            f_new, g_new = obj(x_new)
            rollout = p.last_rollout
            self.Z[:], self.Y[:] = rollout.z, rollout.stages
        return x_new, f_new, g_new

    def converged(self, f) -> bool:
        """Whether to take no step at all from the sweep's prediction (``expected``); never, here."""
        return False

    def _riccati(self) -> bool:
        p = self.obj.problem
        return self._riccati_sweep(self.A, self.B, self.Z, self.U, p.dt, p.QT, p.Qz, p.Qu, self.mu, self.lower,
                                   self.upper, self.kff, self.K, self.expected)

    def _lq_step(self, lq) -> bool:
        """The Riccati sweep on the augmented state, then the step ``dU`` of its policy."""
        from ..kernels.outputs import lq_direction  # only output objectives load these kernels

        # bounds on the step: the limit less the control
        lower, upper = (self.lower - self.U, self.upper - self.U) if self.bounded else (self.lower, self.upper)
        if not self._lq_sweep(*lq, self.mu, lower, upper, self._no_shift, self.kff, self.K, self.expected,
                              self.K.shape[2]):
            return False
        lq_direction(lq[0], lq[1], self.kff, self.K, self.dU)
        return True

    def _lq_line_search(self, f):
        """:meth:`_line_search` along the open-loop step ``U + a dU``."""
        obj, p = self.obj, self.obj.problem
        predicted, curvature = self.expected
        alpha = 1.0
        while alpha >= MIN_STEP:
            obj.extra_trials += 1
            self.U_new[:] = self.U + alpha * self.dU
            if self.bounded:  # the rollout of the linear model may leave the box: project
                np.clip(self.U_new, self.lower, self.upper, out=self.U_new)
            try:
                f_try = p.cost(self.U_new)
            except SimulationDiverged:
                f_try = np.inf
            if sufficient_decrease(f, f_try, alpha, predicted, curvature):
                return alpha
            alpha *= 0.5
        return None

    def _line_search(self, f):
        """Halve ``a`` until the rollout of ``u = sat(U + a kff + K (z_new - z))`` lowers J by at least
        :data:`~ridecontrol.kernels.types.ACCEPT` of the predicted decrease; ``Z_new, Y_new, U_new`` then hold it. None if no ``a`` does."""
        obj, p = self.obj, self.obj.problem
        predicted, curvature = self.expected
        alpha = 1.0
        while alpha >= MIN_STEP:
            obj.extra_trials += 1
            failed = p.rollout_feedback(self.U + alpha * self.kff, -self.K, self.Z[:-1], self.Z_new, self.U_new,
                                        bounded=True, Y=self.Y_new)
            if failed < 0:
                from ..kernels import quadratic_cost

                f_try = quadratic_cost(self.Z_new, self.U_new, p.QT, p.Qz, p.Qu, p.dt)
                if sufficient_decrease(f, f_try, alpha, predicted, curvature):
                    return alpha
            alpha *= 0.5
        return None
