"""Gradient methods on the adjoint gradient: steepest descent (the paper) and nonlinear CG.

Both take a projected line search with guaranteed sufficient decrease (Armijo), refined
by one quadratic-interpolation step so that it comes close to exact on this nearly
quadratic cost. Bounds ``|u| <= u_max`` are kept by projecting each trial point.
"""

from __future__ import annotations

import numpy as np

from .objective import Objective

__all__ = ["steepest_descent", "conjugate_gradient", "line_search"]

ARMIJO_C1 = 1e-4
MAX_TRIALS = 30


def line_search(obj: Objective, x, f, g, d, alpha):
    """Find ``a`` with ``J(P(x + a d)) <= J(x) + c1 g'(P(x + a d) - x)``.

    Returns ``(x_new, f_new, g_new, alpha)``, or ``None`` if no such step was found.
    The first trial is ``alpha``; when it is accepted and the fitted parabola's minimum
    lies farther out, that point is tried too and kept if lower.
    """
    best = None
    for _ in range(MAX_TRIALS):
        x_new = obj.project(x + alpha * d)
        f_new, g_new = obj(x_new)
        slope = float(g @ (x_new - x))  # = alpha * g'd when no bound is active
        if np.isfinite(f_new) and slope < 0 and f_new <= f + ARMIJO_C1 * slope:
            best = (x_new, f_new, g_new, alpha)
            break
        # Minimiser of the parabola through f, slope and f_new; stay within [0.1, 0.5] alpha.
        curvature = f_new - f - slope
        shrink = -0.5 * slope / curvature if np.isfinite(f_new) and curvature > 0 else 0.5
        alpha *= min(max(shrink, 0.1), 0.5)
    if best is None:
        return None
    x_new, f_new, g_new, alpha = best
    curvature = f_new - f - slope
    if curvature > 0:
        grow = -0.5 * slope / curvature
        if grow > 1.05:
            alpha_q = alpha * min(grow, 10.0)
            x_q = obj.project(x + alpha_q * d)
            f_q, g_q = obj(x_q)
            if np.isfinite(f_q) and f_q < f_new:
                return x_q, f_q, g_q, alpha_q
    return best


def _descend(obj: Objective, x, max_iter, tol, gtol, conjugate: bool):
    """Shared loop; ``conjugate`` selects Polak-Ribiere+ directions over steepest descent."""
    f, g = obj(x)
    if not np.isfinite(f):
        return 4, "the initial control makes the simulation diverge; start from another control"
    gnorm0 = obj.projected_gradient_norm(x, g)
    obj.record(x, f, gnorm0, 0.0)
    d = -g
    alpha = 1.0 / max(np.linalg.norm(g), 1e-300)
    for it in range(1, max_iter + 1):
        found = line_search(obj, x, f, g, d, alpha)
        if found is None:
            return 2, ("the line search found no decrease; the gradient may be inaccurate at this "
                       "precision. The result is the best control found")
        x_new, f_new, g_new, step = found
        gnorm = obj.projected_gradient_norm(x_new, g_new)
        obj.record(x_new, f_new, gnorm, float(np.linalg.norm(x_new - x)))
        decrease = (f - f_new) / max(abs(f), abs(f_new), 1.0)
        d_new = -g_new
        if conjugate and it % x.size != 0:
            d_new = d_new + max(0.0, float(g_new @ (g_new - g)) / float(g @ g)) * d
        if obj.lower is not None:  # no motion into an active bound
            d_new[((x_new <= obj.lower) & (d_new < 0)) | ((x_new >= obj.upper) & (d_new > 0))] = 0.0
        if g_new @ d_new >= 0:  # not a descent direction: restart
            d_new = -g_new
        # Next first trial: the step that keeps the first-order decrease (Nocedal and Wright 3.60).
        alpha = step * float(g @ d) / float(g_new @ d_new) if g_new @ d_new < 0 else step
        d = d_new
        x, f, g = x_new, f_new, g_new
        if decrease <= tol:
            return 0, f"converged: relative decrease of J {decrease:.2e} <= tol {tol:.1e}"
        if gnorm <= gtol * gnorm0:
            return 0, f"converged: gradient norm reduced by {gnorm / gnorm0:.2e} <= gtol {gtol:.1e}"
    return 1, f"iteration limit {max_iter} reached; raise max_iter or warm-start from this result"


def steepest_descent(obj, x0, max_iter, tol, gtol):
    """The paper's iterative method: ``u <- u - a grad J`` with a sufficient-decrease line search."""
    return _descend(obj, x0, max_iter, tol, gtol, conjugate=False)


def conjugate_gradient(obj, x0, max_iter, tol, gtol):
    """Nonlinear conjugate gradient, Polak-Ribiere+ with restarts."""
    return _descend(obj, x0, max_iter, tol, gtol, conjugate=True)
