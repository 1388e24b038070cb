"""Gauss-Newton on the control (iterative LQR): the fastest method here on the paper's problem.

Each iteration linearises the RK4 map along the current trajectory, solves the resulting
linear-quadratic problem exactly by a backward Riccati sweep (:mod:`ridecontrol.kernels.riccati`),
and applies its step ``du_k = a kff_k + K_k (z_new_k - z_k)`` by a closed-loop rollout,
with the step ``a`` halved until the cost falls by a fair share of the predicted decrease.
Where the dynamics are close to linear, as here, it needs a handful of iterations where
the gradient methods need tens to hundreds. Every iterate is logged with the exact
adjoint gradient, like the other methods.
"""

from __future__ import annotations

import numpy as np

from ..kernels import closed_loop, quadratic_cost, riccati_sweep, step_jacobians
from ..params import ConfigError
from .objective import Objective

__all__ = ["gauss_newton"]

ACCEPT = 1e-4  # accepted if the actual decrease is at least this fraction of the predicted one
MIN_STEP = 1e-10
MU_START = 1e-8  # Levenberg-Marquardt regularisation, relative to the scale of Q_uu


def gauss_newton(obj: Objective, x0, max_iter, tol, gtol):
    p = obj.problem
    if p.u_max is not None:
        raise ConfigError("method", "gn does not handle the force limit u_max; use lbfgs, cg or steepest")
    model, n, nz, nu = p.model, p.n_steps, p.model.n_states, p.model.n_inputs
    f, g = obj(x0)
    if not np.isfinite(f):
        return 4, "the initial control makes the simulation diverge; start from another control"
    # the trajectory and stage states of the iterate, copied before a callback can run the problem
    Z, Y = p._Z.copy(), p._Y.copy()
    gnorm0 = obj.projected_gradient_norm(x0, g)
    obj.record(x0, f, gnorm0, 0.0)
    U = obj.to_u(x0).copy()
    A = np.empty((n, nz, nz))
    B = np.empty((n, nz, nu))
    kff = np.empty((n, nu))
    K = np.empty((n, nu, nz))
    expected = np.empty(2)
    Z_new = np.empty((n + 1, nz))
    U_new = np.empty((n, nu))
    unbounded = np.full(nu, np.inf)
    mu_scale = p.dt * float(np.abs(np.diag(p.Qu)).max())
    mu = 0.0
    x = x0
    for _ in range(max_iter):
        step_jacobians(model.jac, Z, Y, U, p.W, model.p, p.dt, A, B)
        while True:  # a new step for the same linearisation, more regularised each time
            while not riccati_sweep(A, B, Z, U, p.dt, p.QT, p.Qz, p.Qu, mu, kff, K, expected):
                mu = max(10.0 * mu, MU_START * mu_scale)
            alpha = _line_search(obj, U, Z, f, kff, K, expected, Z_new, U_new, unbounded)
            if alpha is not None:
                break
            if mu >= 1e6 * mu_scale:
                return 2, "the Gauss-Newton step found no decrease; try method 'lbfgs'. The result is the best control found"
            mu = max(100.0 * mu, MU_START * mu_scale)  # lean towards gradient descent
        obj.extra_trials -= 1  # the accepted rollout is the iteration itself, not a trial
        mu = mu / 10.0 if alpha == 1.0 else mu
        U = U_new.copy()
        x_new = obj.to_x(U)
        f_new, g = obj(x_new)
        Z[:], Y[:] = p._Z, p._Y
        gnorm = obj.projected_gradient_norm(x_new, g)
        obj.record(x_new, f_new, gnorm, float(np.linalg.norm(x_new - x)))
        decrease = (f - f_new) / max(abs(f), abs(f_new), 1.0)
        x, f = x_new, f_new
        if decrease <= tol:
            return 0, f"converged: relative decrease of J {decrease:.2e} <= tol {tol:.1e}"
        if gnorm <= gtol * gnorm0:
            return 0, f"converged: gradient norm reduced by {gnorm / gnorm0:.2e} <= gtol {gtol:.1e}"
    return 1, f"iteration limit {max_iter} reached; raise max_iter or warm-start from this result"


def _line_search(obj, U, Z, f, kff, K, expected, Z_new, U_new, unbounded):
    """Halve ``a`` until the rollout of ``u = U + a kff + K (z_new - z)`` lowers J by at least
    ``ACCEPT`` of the predicted decrease; ``Z_new, U_new`` then hold it. None if no ``a`` does."""
    p = obj.problem
    predicted, curvature = expected
    alpha = 1.0
    while alpha >= MIN_STEP:
        p.n_forward += 1
        obj.extra_trials += 1
        diverged = closed_loop(p.model.rhs, p.z0, U + alpha * kff, -K, Z[:-1], unbounded, p.W, p.model.p,
                               p.dt, Z_new, U_new)
        if diverged < 0:
            f_try = quadratic_cost(Z_new, U_new, p.QT, p.Qz, p.Qu, p.dt)
            change = alpha * predicted + 0.5 * alpha**2 * curvature  # < 0
            if f_try < f and f - f_try >= -ACCEPT * change:
                return alpha
        alpha *= 0.5
    return None
