"""An unscented Kalman filter on the model's own discrete RK4 step (``[estimator] filter = "ukf"``).

The extended filter (:mod:`ridecontrol.estimation.ekf`) with its prediction and update replaced by
the scaled unscented transform (Julier, "The scaled unscented transformation", American Control
Conference 2002; in the filter of Wan and van der Merwe, "The unscented Kalman filter for nonlinear
estimation", IEEE AS-SPCC 2000, with additive noise). From the estimate ``x`` and its covariance
``P = sum_i lambda_i v_i v_i'`` (principal axes: the covariance may be singular to rounding, where
a Cholesky factor fails) the ``2n + 1`` sigma points are ``x`` and ``x +- sqrt(n + l) sqrt(lambda_i) v_i``,
``l = alpha^2 (n + kappa) - n``, with the mean weights ``l/(n + l)`` and ``1/(2(n + l))`` and the
covariance weights those plus ``1 - alpha^2 + beta`` on the centre (:data:`ALPHA`, :data:`BETA`,
:data:`KAPPA`). Each step ``k``:

* **predict**: each point through the model's RK4 step with the force held
  (:func:`ridecontrol.kernels.unscented.sigma_steps`: :func:`~ridecontrol.kernels.rk4.rk4_sweep` on one
  step, the extended filter's and the plant's step), a road state by its decay; the weighted mean
  and covariance of the images, plus the extended filter's process noise (``process_noise``, and the
  road states' noise through the step at the mean);
* **update**: sigma points drawn again from the prediction, each through the signals ``C z + D f(z,
  u_{k-1}, w_k)`` (:func:`~ridecontrol.kernels.unscented.sigma_signals`); the innovation covariance
  ``S`` and the state-signal cross covariance ``Pxy`` from them, plus the extended filter's
  measurement noise (and the road velocity's, at the mean); ``K = Pxy S^-1``, ``P - K S K'``.

The transform carries the second-order terms of the step and of the signals that the extended
filter's linearisation leaves out (the curvature of the Bouc-Wen rate in ``s``), over the filter's
own covariance; ``linearisation_noise`` is the extended filter's way to them, and is refused here.
On a linear model both filters are exact and agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, SimulationDiverged
from .ekf import ExtendedKalmanFilter, timed

__all__ = ["UnscentedKalmanFilter", "ALPHA", "BETA", "KAPPA"]

#: Spread of the sigma points, the prior's kurtosis term and the secondary scaling of the scaled
#: unscented transform: ``alpha = 1, kappa = 0`` puts the points at ``+- sqrt(n)`` standard deviations
#: with no weight on the centre's mean (every weight positive), ``beta = 2`` is the Gaussian's optimum.
ALPHA, BETA, KAPPA = 1.0, 2.0, 0.0


class UnscentedKalmanFilter(ExtendedKalmanFilter):
    """The filter of the module docstring; the arguments are the extended filter's."""

    def __init__(self, model, sensors, params, dt, road, W, x0, P0):
        if params.linearisation_noise:
            raise ConfigError("estimator.filter", '"ukf" carries the linearisation\'s second-order terms itself; '
                                                  'linearisation_noise is for filter = "ekf"')
        super().__init__(model, sensors, params, dt, road, W, x0, P0)
        n = self.n
        lam = ALPHA ** 2 * (n + KAPPA) - n
        self.spread = math.sqrt(n + lam)
        self.Wm = np.full(2 * n + 1, 0.5 / (n + lam))
        self.Wm[0] = lam / (n + lam)
        self.Wc = self.Wm.copy()
        self.Wc[0] += 1.0 - ALPHA ** 2 + BETA
        self._D = np.zeros_like(sensors.D) if not sensors.uses_rates else np.ascontiguousarray(sensors.D)

    def sigma_points(self) -> np.ndarray:
        """The ``2n + 1`` points of :attr:`x`, :attr:`P`, shape (2n+1, n); negative rounding variances as 0."""
        lam, V = np.linalg.eigh(0.5 * (self.P + self.P.T))
        S = (V * (self.spread * np.sqrt(np.maximum(lam, 0.0)))).T
        return np.concatenate([self.x[None], self.x + S, self.x - S])

    def _moments(self, Y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(mean, deviations, weighted deviations')`` of the images ``Y`` (2n+1, m) of the sigma points:
        the mean taken on the differences from the centre's image (no cancellation of the states' size)."""
        mean = Y[0] + self.Wm[1:] @ (Y[1:] - Y[0])
        D = Y - mean
        return mean, D, D.T * self.Wc

    @timed("predict")
    def predict(self, k: int, u) -> None:
        """From ``t_k`` to ``t_{k+1}`` with the force ``u`` (nu,) held."""
        from ..kernels.unscented import sigma_steps

        nz, X = self.nz, self.sigma_points()
        self._U1[0] = u
        W3 = self.W[None, 2 * k: 2 * k + 3] if self.known_road else np.stack([self._stage_inputs(k, x[nz:]) for x in X])
        Z = np.empty((len(X), nz))
        if sigma_steps(self._rhs, np.ascontiguousarray(X[:, :nz]), self._U1, np.ascontiguousarray(W3), self.model.p,
                       self.dt, Z) >= 0:
            raise SimulationDiverged(float("nan"))
        Y = np.hstack([Z, self.phi * X[:, nz:]])
        mean, D, DW = self._moments(Y)
        Q = self.Q_states.copy()
        if self.wheels:
            self.add_road_noise(Q, k, np.ascontiguousarray(self.x[:nz]), u, self.x[nz:])
        self.x, self.P = mean, DW @ D + Q

    @timed("update")
    def update(self, k: int, y, u_prev) -> None:
        """With the signals ``y`` (ny,) read at ``t_k`` (NaN: not read) and the force held before."""
        from ..kernels.unscented import sigma_signals

        read = np.isfinite(y)
        if not read.any():
            return
        s, nz, X = self.sensors, self.nz, self.sigma_points()
        Wp = self.W[None, 2 * k] if self.known_road else np.stack([self._point_inputs(k, x[nz:]) for x in X])
        Ys = np.empty((len(X), s.n_signals))
        sigma_signals(self._rhs, np.ascontiguousarray(X[:, :nz]), np.array(u_prev, dtype=float),
                      np.ascontiguousarray(Wp), self.model.p, s.C, self._D, s.uses_rates, Ys)
        y_hat, Dy, DyW = self._moments(Ys[:, read])
        R = self.R if not self.wheels else self.R + self.measurement(k, self.x, u_prev)[2]
        S = DyW @ Dy + R[np.ix_(read, read)]
        Pxy = ((X - self.x).T * self.Wc) @ Dy
        try:
            K = np.linalg.solve(S, Pxy.T).T
        except np.linalg.LinAlgError:  # S = 0: nothing to learn
            K = np.zeros_like(Pxy)
        self.x = self.x + K @ (y[read] - y_hat)
        P = self.P - K @ S @ K.T
        self.P = 0.5 * (P + P.T)
