"""Gradient methods on the adjoint gradient: steepest descent (the paper) and nonlinear CG.

Both take a projected line search with guaranteed sufficient decrease (Armijo), refined
by one quadratic-interpolation step so that it comes close to exact on this nearly
quadratic cost. Bounds ``u_min <= u <= u_max`` are kept by projecting each trial point.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .base import Optimizer, register_method
from .objective import Objective

__all__ = ["SteepestDescent", "ConjugateGradient", "line_search"]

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


class _Descent(Optimizer):
    """Shared loop of the gradient methods; ``conjugate`` selects Polak-Ribiere+ directions."""

    conjugate: ClassVar[bool] = False

    def start(self, x0, f0, g0):
        self.d = -g0
        self.alpha = 1.0 / max(np.linalg.norm(g0), 1e-300)
        self.n_iter = 0

    def iterate(self, x, f, g):
        obj = self.obj
        found = line_search(obj, x, f, g, self.d, self.alpha)
        if found is None:
            return None
        x_new, f_new, g_new, step = found
        self.n_iter += 1
        d_new = -g_new
        if self.conjugate and self.n_iter % x.size != 0:
            d_new = d_new + max(0.0, float(g_new @ (g_new - g)) / float(g @ g)) * self.d
        if obj.lower is not None:  # no motion into an active bound
            d_new[((x_new <= obj.lower) & (d_new < 0)) | ((x_new >= obj.upper) & (d_new > 0))] = 0.0
        if g_new @ d_new >= 0:  # not a descent direction: restart
            d_new = -g_new
        # Next first trial: the step that keeps the first-order decrease (Nocedal and Wright 3.60).
        self.alpha = step * float(g @ self.d) / float(g_new @ d_new) if g_new @ d_new < 0 else step
        self.d = d_new
        return x_new, f_new, g_new


@register_method
class SteepestDescent(_Descent):
    """The paper's iterative method: ``u <- u - a grad J`` with a sufficient-decrease line search."""

    name = "steepest"


@register_method
class ConjugateGradient(_Descent):
    """Nonlinear conjugate gradient, Polak-Ribiere+ with restarts."""

    name = "cg"
    conjugate = True
