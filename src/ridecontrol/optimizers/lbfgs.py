"""Limited-memory BFGS with bounds (scipy's L-BFGS-B) on the adjoint cost and gradient."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from ..scipy_messages import lbfgs_message
from .objective import Objective

__all__ = ["lbfgs"]


def lbfgs(obj: Objective, x0, max_iter, tol, gtol, memory: int = 20):
    f0, g0 = obj(x0)
    if not np.isfinite(f0):
        return 4, "the initial control makes the simulation diverge; start from another control"
    gnorm0 = obj.projected_gradient_norm(x0, g0)
    obj.record(x0, f0, gnorm0, 0.0)
    last = {"x": x0}

    def callback(intermediate_result):  # scipy passes an OptimizeResult to this parameter name
        x = intermediate_result.x
        step = float(np.linalg.norm(x - last["x"]))
        last["x"] = x.copy()
        x_last, f, g = obj.last  # L-BFGS-B reports an iterate right after evaluating it
        if not np.array_equal(x_last, x):
            f, g = obj(x)
        gnorm = obj.projected_gradient_norm(x, g)
        obj.record(x, f, gnorm, step)
        if gnorm <= gtol * gnorm0:  # the same gradient test as the other methods
            last["gnorm"] = gnorm
            raise StopIteration

    bounds = None if obj.lower is None else list(zip(obj.lower, obj.upper))
    out = minimize(obj, x0, jac=True, method="L-BFGS-B", bounds=bounds, callback=callback,
                   options={"maxiter": max_iter, "maxfun": 20 * max_iter + 20, "ftol": tol,
                            "gtol": 0.0, "maxcor": memory})
    message = lbfgs_message(out.message)  # scipy's capitals in words
    if "gnorm" in last:
        return 0, f"converged: gradient norm reduced by {last['gnorm'] / gnorm0:.2e} <= gtol {gtol:.1e}"
    if out.status == 0:
        return 0, f"converged: {message}"
    if out.status == 1:
        return 1, f"stopped at a limit ({message}); raise max_iter or warm-start from this control"
    return 2, f"L-BFGS-B stopped: {message}. The result is the best control found"
