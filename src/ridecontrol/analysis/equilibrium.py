"""Static equilibrium: the state of a model at rest on its road.

A car at rest on a road of height ``h(t0)`` under each wheel has every velocity zero, its
hysteresis states zero (the spring unloaded, ``s = 0``) and its positions where the forces
balance: for the quarter-car and the half-car every wheel and the body above it lifted by the
road's height, tyres and suspensions at their static deflection. The road's rates
(``hdot``) are not part of a static state and are taken as zero.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rest_state", "rest_road_inputs", "initial_tyre_load"]


def rest_road_inputs(model, road, t0: float = 0.0) -> np.ndarray:
    """The model's road inputs at ``t0`` with every rate (a road input named ``*dot``) set to zero."""
    if not model.road_input_names:
        return np.zeros(0)
    w = np.asarray(model.road_inputs(road, np.array([float(t0)])), dtype=float)[0].copy()
    for i, name in enumerate(model.road_input_names):
        if name.endswith("dot"):
            w[i] = 0.0
    return w


def rest_state(model, road, t0: float = 0.0, tol: float = 1e-13, max_iter: int = 50) -> np.ndarray:
    """The static equilibrium of ``model`` on ``road`` at ``t0``, with no actuator force.

    Newton's method on ``f(z, 0, w0) = 0`` over every state but the hysteresis states (held at
    zero), from ``z = 0``; one step for a linear tyre and suspension, a few with bump stops
    or a unilateral tyre. Raises ``ValueError`` if it does not converge.
    """
    w0 = rest_road_inputs(model, road, t0)
    u0 = np.zeros(model.n_inputs)
    z = np.zeros(model.n_states)
    free = [i for i in range(model.n_states) if i not in model.hysteresis_states]
    scale = 1.0
    for _ in range(max_iter):
        r = model.f(z, u0, w0, plain=True)[free]  # plain Python: loading a configuration runs no compiled code
        A, _ = model.jacobians(z, u0, w0, plain=True)
        step = np.linalg.lstsq(A[np.ix_(free, free)], -r, rcond=None)[0]
        z[free] += step
        scale = max(scale, float(np.max(np.abs(z))))
        if np.max(np.abs(step)) <= tol * scale:
            z[np.abs(z) < tol * scale] = 0.0  # rounding noise of the solve, e.g. on the velocities
            return z
    raise ValueError(f"{model.name}: no static equilibrium found on the road at t = {t0:g} s")


def initial_tyre_load(model, z0, w0) -> np.ndarray | None:
    """Dynamic tyre load of each corner at the initial state ``z0`` on road inputs ``w0`` [N]
    (``None`` for a model without tyres): zero at rest on the road."""
    matrices = model.tyre_load_matrices()
    if matrices is None:
        return None
    Cz, Cw = matrices
    return Cz @ np.asarray(z0, dtype=float) + Cw @ np.asarray(w0, dtype=float)
