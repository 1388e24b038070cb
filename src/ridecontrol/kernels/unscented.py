"""Compiled loops over the sigma points of the unscented Kalman filter
(:class:`ridecontrol.estimation.ekf.UnscentedKalmanFilter`): one call per prediction and per update, not one per point.

Each point's step is :func:`ridecontrol.kernels.rk4.rk4_sweep` on one step, the step of the plant,
of the planners and of the extended filter's prediction; each point's signals are ``C z + D f(z, u, w)``
with the model's ``rhs``, as :class:`ridecontrol.estimation.sensors.Sensors` reads them.
"""

from __future__ import annotations

import numpy as np

from .jit import njit
from .outputs import measured_signals
from .rk4 import no_box, rk4_sweep

__all__ = ["sigma_steps", "sigma_signals"]


@njit(nogil=True)
def sigma_steps(rhs, X, U1, W3, p, dt, out):
    """One RK4 step from each row of ``X`` (m, nz) with the force ``U1`` (1, nu) held; ``W3`` (m or 1, 3, nw):
    each point's (or every point's) road inputs at the step's stages; ``out`` (m, nz). Returns -1, or the
    first point whose step failed."""
    m, nz = X.shape
    nu = U1.shape[1]
    no_gain, no_ref, box = np.empty((0, nu, nz)), np.empty((0, nz)), no_box(nu)
    Z2, no_stages, no_rates = np.empty((2, nz)), np.empty((0, 3, nz)), np.empty((0, nz))
    z = np.empty(nz)
    shared = W3.shape[0] == 1
    for i in range(m):
        for c in range(nz):
            z[c] = X[i, c]
        if rk4_sweep(rhs, z, U1, no_gain, no_ref, box, W3[0] if shared else W3[i], p, dt, 1, Z2, U1, no_stages,
                     no_rates) >= 0:
            return i
        for c in range(nz):
            out[i, c] = Z2[1, c]
    return -1


@njit(nogil=True)
def sigma_signals(rhs, X, u, W, p, C, D, rates, out):
    """``C z + D f(z, u, w)`` at each row ``z`` of ``X`` (m, nz) (:func:`~ridecontrol.kernels.outputs.measured_signals`);
    ``W`` (m or 1, nw) the road inputs; ``rates`` False: ``D`` is zero and ``f`` is not evaluated. ``out`` (m, ny)."""
    m, nz = X.shape
    z, w, f = np.empty(nz), np.empty(W.shape[1]), np.empty(nz)
    for i in range(m):
        for c in range(nz):
            z[c] = X[i, c]
        for c in range(W.shape[1]):
            w[c] = W[0 if W.shape[0] == 1 else i, c]
        measured_signals(rhs, p, z, u, w, C, D, rates, f, out[i])
