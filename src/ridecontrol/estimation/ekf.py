"""An extended Kalman filter on the model's own discrete RK4 step, and an unscented one
(:class:`UnscentedKalmanFilter`, ``[estimator] filter = "ukf"``) on the same step.

The filter's state is the model's (every state, the hysteresis ``s`` included), and with
``[estimator] road = "integrated"`` or ``"iso8608"`` also the road height under each wheel
(one state per pair of road inputs ``(h, hdot)`` of the model). Each step ``k``:

* **update** with the signals read at ``t_k`` (those whose sample time falls there):
  ``y = C z + D f(z, u_{k-1}, w_k)`` (:class:`~ridecontrol.estimation.sensors.Sensors`), its
  Jacobian ``H = C + D df/dz`` from the model's compiled ``jac``; Joseph form;
* **predict** over ``[t_k, t_{k+1})`` with the force ``u_k`` held: the model's RK4 step
  (:func:`ridecontrol.kernels.forward` on one step) and its exact step Jacobians
  (:func:`ridecontrol.kernels.step_jacobians`, the Gauss-Newton sweep's), so the filter
  propagates exactly what the plant and the planners integrate.

Road states follow ``dh/dt = -a h + xi``, ``a = 2 pi n_min V`` (``"iso8608"``) or 0
(``"integrated"``), with white noise ``xi`` of intensity ``q`` (default ``2 pi^2 Gd(n0) n0^2 V``,
the white road velocity of the ISO 8608 class with waviness 2). Over a step the road inputs
are ``h(tau) = h_k e^{-a tau} + xi_bar tau``, ``hdot = -a h_k e^{-a tau} + xi_bar``; the mean
(``xi_bar = 0``) predicts, and ``xi_bar = Delta/dt`` with ``Var(Delta) = q (1 - e^{-2 a dt})/(2a)``
gives the process noise. The model gives no derivative with respect to its road inputs, so the
step's derivatives with respect to a road state and to ``xi_bar`` are central differences of
the RK4 step (exact for the linear tyre, which is linear in the road).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.stats

from ..errors import ConfigError, SimulationDiverged
from .params import DEFAULT_INITIAL_STD, DEFAULT_NOISE, EstimatorParams, SensorParams
from .sensors import Sensors

__all__ = ["ExtendedKalmanFilter", "UnscentedKalmanFilter", "EstimationResult", "estimate", "nees_bounds", "road_pairs", "road_process",
           "linearisation_residual"]

#: Central-difference steps of the road derivatives: road height [m] and road-velocity noise [m/s].
_EPS_ROAD, _EPS_XI = 1e-7, 1e-5
#: The measurement noise the filter assumes for a signal without noise, relative to its unit's default.
NOISE_FLOOR = 1e-3
#: Smallest eigenvalue of a covariance in the NEES, relative to its largest (see EstimationResult.nees).
NEES_FLOOR = 1e-12
#: Principal variances of the covariance below this share of the largest are left out of the
#: linearisation noise (:meth:`ExtendedKalmanFilter.linearisation_covariance`).
LIN_FLOOR = 1e-8
#: Default initial standard deviation of a road-height state [m].
ROAD_INITIAL_STD = 0.01


def road_pairs(model) -> list[tuple[int, int]]:
    """Column pairs ``(h, hdot)`` of the model's road inputs, one per wheel: a name ``n`` with ``n + "dot"``."""
    names = list(model.road_input_names)
    return [(i, names.index(n + "dot")) for i, n in enumerate(names) if n + "dot" in names]


def road_process(params: EstimatorParams, road) -> tuple[float, float, float, str]:
    """``(a, q, var_hdot, road class)`` of the road states: decay rate [1/s], noise intensity
    [m^2/s], and the variance of the road velocity [m^2/s^2] that a sensor sees at an instant: that
    of the class's profile up to ISO 8608's highest spatial frequency, ``4 pi^2 Gd(n0) n0^2 V^2 n_max``."""
    from ..roads import ISO8608_BAND, ISO8608_GD_N0, ISO8608_N0

    road_class = params.road_class or getattr(road, "road_class", None) or "C"
    speed = params.road_speed or getattr(road, "speed", None) or 20.0
    gd = ISO8608_GD_N0[road_class] * ISO8608_N0 ** 2
    q = params.road_noise or 2.0 * math.pi ** 2 * gd * speed
    var_hdot = 2.0 * q * ISO8608_BAND[1] * speed  # = 4 pi^2 Gd(n0) n0^2 V^2 n_max with the default q
    a = 2.0 * math.pi * params.road_cutoff * speed if params.road == "iso8608" else 0.0
    return a, q, var_hdot, road_class


def timed(kind: str):
    """Decorate a filter's ``predict`` or ``update``: its wall and thread CPU time in ``<kind>_time``, ``<kind>_cpu_time``."""
    def decorate(method):
        @functools.wraps(method)
        def run(self, *args):
            start, start_cpu = time.perf_counter(), time.thread_time()
            method(self, *args)
            setattr(self, f"{kind}_time", time.perf_counter() - start)
            setattr(self, f"{kind}_cpu_time", time.thread_time() - start_cpu)
        return run
    return decorate


def nees_bounds(n_states: int, runs: int = 1, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided ``probability`` interval of the NEES averaged over ``runs`` independent runs:
    ``chi2(runs n)/runs`` (Bar-Shalom, Li, Kirubarajan 2001, section 5.4)."""
    dof = n_states * runs
    tail = 0.5 * (1.0 - probability)
    return (float(scipy.stats.chi2.ppf(tail, dof) / runs), float(scipy.stats.chi2.ppf(1.0 - tail, dof) / runs))


class ExtendedKalmanFilter:
    """The filter of the module docstring for ``model`` read by ``sensors``.

    Parameters
    ----------
    model : Model, the estimator's (nominal) model
    sensors : Sensors, what is measured (their noise RMS is the filter's measurement noise)
    params : EstimatorParams
    dt : float, step [s]
    road : RoadProfile, the road the process noise of the road states is derived from (its class, speed)
    W : shape (2N+1, nw), road inputs on the half-step grid: the road that ``road = "known"`` gives
    x0, P0 : shape (n,), (n, n), the initial estimate and its covariance
    """

    def __init__(self, model, sensors: Sensors, params: EstimatorParams, dt: float, road, W, x0, P0):
        from ..kernels import forward, step_jacobians  # noqa: F401  (loaded once here)
        from ..kernels.types import JAC_SIGNATURE, RHS_SIGNATURE, addressed

        self._rhs, self._jac = addressed(model.rhs, RHS_SIGNATURE), addressed(model.jac, JAC_SIGNATURE)

        self.model, self.sensors, self.params, self.dt = model, sensors, params, float(dt)
        self.W = np.ascontiguousarray(W, dtype=float)
        nz, nu = model.n_states, model.n_inputs
        self.nz, self.nu = nz, nu
        self.known_road = params.road == "known"
        self.wheels = [] if self.known_road else road_pairs(model)
        if not self.known_road and not self.wheels:
            raise ConfigError("estimator.road", f"the {model.name} model has no road inputs (h, hdot) to estimate; "
                                                f'use road = "known"')
        self.decay, self.q, self.var_hdot, self.road_class = road_process(params, road)
        names = list(model.state_names) + [model.road_input_names[ih] for ih, _ in self.wheels]
        self.state_names = tuple(names)
        self.n = len(names)
        self.x = np.array(x0, dtype=float)
        self.P = np.array(P0, dtype=float)
        # a signal without noise is trusted to NOISE_FLOOR of its unit's default noise, not exactly:
        # an exact measurement makes the innovation covariance singular once the filter has converged
        floor = np.array([NOISE_FLOOR * DEFAULT_NOISE.get(u, 1.0) for u in sensors.units])
        self.R = np.diag(np.maximum(sensors.noise, floor) ** 2)
        Qd = np.zeros((self.n, self.n))
        for name, q in params.process_noise.items():
            if name not in names:
                raise ConfigError(f"estimator.process_noise.{name}", f"is no state of the estimator; its states are {names}")
            i = names.index(name)
            Qd[i, i] = q * dt
        self.Q_states = Qd
        a = self.decay
        self.phi = math.exp(-a * dt)
        self.var_road = self.q * (dt if a == 0.0 else -math.expm1(-2.0 * a * dt) / (2.0 * a))
        tau = np.array([0.0, 0.5 * dt, dt])
        self._e_tau = np.exp(-a * tau)
        self._tau = tau
        # one-step buffers of the compiled RK4 step
        self._U1 = np.zeros((1, nu))
        self._Z2 = np.empty((2, nz))
        self._Y1 = np.empty((1, 3, nz))
        self._Yn = np.empty((0, 3, nz))
        self._A = np.empty((1, nz, nz))
        self._B = np.empty((1, nz, nu))
        self.update_time = self.predict_time = self.update_cpu_time = self.predict_cpu_time = 0.0

    # --- the road inputs the filter's model meets --------------------------------------------

    def _stage_inputs(self, k: int, r, xi=None) -> np.ndarray:
        """Road inputs at ``t_k``, ``t_k + dt/2``, ``t_k + dt``, shape (3, nw)."""
        if self.known_road:
            return self.W[2 * k: 2 * k + 3]
        W3 = np.zeros((3, len(self.model.road_input_names)))
        for c, (ih, ihd) in enumerate(self.wheels):
            h = r[c] * self._e_tau
            W3[:, ih] = h
            W3[:, ihd] = -self.decay * h
            if xi is not None:
                W3[:, ih] += xi[c] * self._tau
                W3[:, ihd] += xi[c]
        return W3

    def _point_inputs(self, k: int, r) -> np.ndarray:
        if self.known_road:
            return self.W[2 * k]
        w = np.zeros(len(self.model.road_input_names))
        for c, (ih, ihd) in enumerate(self.wheels):
            w[ih], w[ihd] = r[c], -self.decay * r[c]
        return w

    def _step(self, z, u, W3) -> np.ndarray:
        """One RK4 step of the model from ``z`` with ``u`` held and the stage road inputs ``W3``."""
        from ..kernels import forward

        m = self.model
        self._U1[0] = u
        failed = forward(self._rhs, z, self._U1, np.ascontiguousarray(W3), m.p, self.dt, self._Z2, self._Yn)
        if failed >= 0:
            from ..errors import SimulationDiverged

            raise SimulationDiverged(float("nan"))
        return self._Z2[1].copy()

    # --- the filter ----------------------------------------------------------------------------

    def transition(self, k: int, x, u) -> np.ndarray:
        """The mean of the state at ``t_{k+1}`` from ``x`` at ``t_k`` with the force ``u`` held (no noise)."""
        nz = self.nz
        self._U1[0] = u
        out = np.empty(self.n)
        out[:nz] = self._step(np.ascontiguousarray(x[:nz]), u, self._stage_inputs(k, x[nz:]))
        out[nz:] = self.phi * x[nz:]
        return out

    @timed("predict")
    def predict(self, k: int, u) -> None:
        """From ``t_k`` to ``t_{k+1}`` with the force ``u`` (nu,) held; :attr:`Phi` is the step's Jacobian."""
        from ..kernels import forward, step_jacobians

        m, nz = self.model, self.nz
        self._U1[0] = u
        z = np.ascontiguousarray(self.x[:nz])
        r = self.x[nz:]
        W3 = np.ascontiguousarray(self._stage_inputs(k, r))
        failed = forward(self._rhs, z, self._U1, W3, m.p, self.dt, self._Z2, self._Y1)
        if failed >= 0:
            from ..errors import SimulationDiverged

            raise SimulationDiverged(float("nan"))
        step_jacobians(self._jac, self._Z2, self._Y1, self._U1, W3, m.p, self.dt, self._A, self._B)
        x_new = np.empty(self.n)
        x_new[:nz] = self._Z2[1]
        Phi = np.zeros((self.n, self.n))
        Phi[:nz, :nz] = self._A[0]
        Q = self.Q_states.copy()
        if self.wheels:
            x_new[nz:] = self.phi * r
            for c in range(len(self.wheels)):
                d = np.zeros(len(self.wheels))
                d[c] = _EPS_ROAD
                Phi[:nz, nz + c] = (self._step(z, u, self._stage_inputs(k, r + d))
                                    - self._step(z, u, self._stage_inputs(k, r - d))) / (2 * _EPS_ROAD)
                Phi[nz + c, nz + c] = self.phi
            self.add_road_noise(Q, k, z, u, r)
        if self.params.linearisation_noise:
            bias, Q_lin = self.second_order(k, u, x_new)
            x_new += bias
            Q += Q_lin
        self.x, self.Phi = x_new, Phi
        self.P = Phi @ self.P @ Phi.T + Q

    def add_road_noise(self, Q, k: int, z, u, r) -> None:
        """Add to ``Q`` the covariance ``var_road G G'`` of each road state's noise over the step from
        ``(z, r)``, ``G`` its effect on the step (a central difference in the road-velocity noise)."""
        nz, zero = self.nz, np.zeros(len(self.wheels))
        for c in range(len(self.wheels)):
            d = np.zeros(len(self.wheels))
            d[c] = _EPS_XI
            G = np.zeros(self.n)
            G[:nz] = (self._step(z, u, self._stage_inputs(k, r, zero + d))
                      - self._step(z, u, self._stage_inputs(k, r, zero - d))) / (2 * _EPS_XI * self.dt)
            G[nz + c] = 1.0
            Q += self.var_road * np.outer(G, G)

    def second_order(self, k: int, u, x_mean) -> tuple[np.ndarray, np.ndarray]:
        """``(bias, Q)``: mean and covariance of the prediction's second-order remainder, which ``Phi``
        leaves out (the second-order filter's terms).

        Without them the filter has no process noise, and its covariance contracts along the
        strongly damped directions down to rounding, while the true error cannot fall below what the
        linearisation misses at each step (the Bouc-Wen rate's curvature in ``s``): the NEES grows with
        time. With ``e = sum_m xi_m sigma_m v_m`` (``P = sum_m sigma_m^2 v_m v_m'``, ``xi`` standard
        normal) the remainder is ``1/2 sum_m xi_m^2 delta_m`` plus cross terms, ``delta_m = F(x +
        sigma_m v_m) + F(x - sigma_m v_m) - 2 F(x)``: of mean ``1/2 sum_m delta_m`` and covariance
        ``1/2 sum_m delta_m delta_m'`` (cross terms left out: they changed the NEES by 5 %). Axes below
        ``LIN_FLOOR`` of the largest variance are left out. A difference across a kink takes its
        secant, which the one-sided Jacobian does not see.
        """
        lam, V = np.linalg.eigh(0.5 * (self.P + self.P.T))
        bias, Q = np.zeros(self.n), np.zeros((self.n, self.n))
        for m in range(self.n):
            if lam[m] > LIN_FLOOR * lam[-1] > 0.0:
                a = math.sqrt(lam[m]) * V[:, m]
                delta = self.transition(k, self.x + a, u) + self.transition(k, self.x - a, u) - 2.0 * x_mean
                bias += 0.5 * delta
                Q += 0.5 * np.outer(delta, delta)
        return bias, Q

    def measurement(self, k: int, x, u_prev) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y_hat, H, R_road)``: the signals the estimate ``x`` predicts at ``t_k``, their Jacobian (ny, n),
        and the covariance the road velocity adds to them (its white part, which no state holds)."""
        s, m, nz = self.sensors, self.model, self.nz
        z = np.ascontiguousarray(x[:nz])
        w = np.array(self._point_inputs(k, x[nz:]), dtype=float)
        u_prev = np.asarray(u_prev, dtype=float)
        H = np.zeros((s.n_signals, self.n))
        H[:, :nz] = s.C
        R_road = np.zeros((s.n_signals, s.n_signals))
        y = s.C @ z
        if s.uses_rates:
            y = y + s.D @ m.f(z, u_prev, w)
            H[:, :nz] += s.D @ m.jacobians(z, u_prev, w)[0]
            for c, (ih, ihd) in enumerate(self.wheels):
                dw = np.zeros_like(w)
                dw[ih], dw[ihd] = _EPS_ROAD, -self.decay * _EPS_ROAD
                H[:, nz + c] = s.D @ (m.f(z, u_prev, w + dw) - m.f(z, u_prev, w - dw)) / (2 * _EPS_ROAD)
                dw[:] = 0.0
                dw[ihd] = _EPS_XI
                g = s.D @ (m.f(z, u_prev, w + dw) - m.f(z, u_prev, w - dw)) / (2 * _EPS_XI)
                R_road += self.var_hdot * np.outer(g, g)
        return y, H, R_road

    @timed("update")
    def update(self, k: int, y, u_prev) -> None:
        """With the signals ``y`` (ny,) read at ``t_k`` (NaN: not read) and the force held before."""
        read = np.isfinite(y)
        if read.any():
            y_hat, H, R_road = self.measurement(k, self.x, u_prev)
            H = H[read]
            R = (self.R + R_road)[np.ix_(read, read)]
            PHt = self.P @ H.T
            S = H @ PHt + R
            try:
                K = np.linalg.solve(S, PHt.T).T
            except np.linalg.LinAlgError:  # S = 0: nothing to learn (P = 0)
                K = np.zeros_like(PHt)
            self.x = self.x + K @ (y[read] - y_hat[read])
            IKH = np.eye(self.n) - K @ H
            self.P = IKH @ self.P @ IKH.T + K @ R @ K.T

    @property
    def z(self) -> np.ndarray:
        """The estimate of the model's state."""
        return self.x[:self.nz]


#: Spread of the sigma points, the prior's kurtosis term and the secondary scaling of the scaled
#: unscented transform: ``alpha = 1, kappa = 0`` puts the points at ``+- sqrt(n)`` standard deviations
#: with no weight on the centre's mean (every weight positive), ``beta = 2`` is the Gaussian's optimum.
ALPHA, BETA, KAPPA = 1.0, 2.0, 0.0


class UnscentedKalmanFilter(ExtendedKalmanFilter):
    """An unscented Kalman filter on the model's own discrete RK4 step (``[estimator] filter = "ukf"``).

    The extended filter (:class:`ExtendedKalmanFilter`) with its prediction and update replaced by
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

    The arguments are the extended filter's.
    """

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


def initial_estimate(model, params: EstimatorParams, sensors: Sensors, z0, road0, names) -> tuple[np.ndarray, np.ndarray]:
    """``(x0, P0)``: the initial state (and road heights ``road0``) with the configured spread,
    plus a seeded draw from it when ``initial_error``."""
    std = []
    for i, name in enumerate(names):
        if name in params.initial_std:
            std.append(params.initial_std[name])
        elif i < model.n_states:
            unit = model.state_units[i]
            std.append(DEFAULT_INITIAL_STD.get(unit, 0.0))
        else:
            std.append(ROAD_INITIAL_STD)
    unknown = set(params.initial_std) - set(names)
    if unknown:
        raise ConfigError(f"estimator.initial_std.{sorted(unknown)[0]}", f"is no state of the estimator; its states are {list(names)}")
    std = np.array(std)
    x0 = np.concatenate([np.asarray(z0, dtype=float), np.asarray(road0, dtype=float)])
    if params.initial_error:
        x0 = x0 + std * np.random.default_rng([sensors.params.seed, 1]).standard_normal(len(std))
    return x0, np.diag(std ** 2)


def make_filter(model, sensors, params, dt, road, W, z0) -> ExtendedKalmanFilter:
    """The filter of ``params`` (its ``filter``: :class:`ExtendedKalmanFilter`, or
    :class:`UnscentedKalmanFilter`) started from ``z0`` (and the road
    heights of ``W`` at its start)."""
    cls = UnscentedKalmanFilter if params.filter == "ukf" else ExtendedKalmanFilter
    wheels = [] if params.road == "known" else road_pairs(model)
    names = list(model.state_names) + [model.road_input_names[ih] for ih, _ in wheels]
    road0 = [W[0, ih] for ih, _ in wheels]
    x0, P0 = initial_estimate(model, params, sensors, z0, road0, names)
    return cls(model, sensors, params, dt, road, W, x0, P0)


@dataclass(eq=False)
class EstimationResult:
    """The filter along a run.

    Attributes
    ----------
    t : shape (N+1,)
    state_names : the filter's states (the model's, then the road heights it estimates)
    x_hat : shape (N+1, n), the estimate at each ``t_k`` after that step's measurements
    P : shape (N+1, n, n), its covariance
    x_true : shape (N+1, n) or None, the truth (a simulated run)
    signal_names, signal_units : the measured signals
    y_true, y_measured, y_estimated : shape (N+1, ny); measured is NaN where not sampled
    update_times, predict_times : shape (N+1,), wall time of each step's update and prediction [s]
    """

    t: np.ndarray
    state_names: tuple
    state_units: tuple
    x_hat: np.ndarray
    P: np.ndarray
    x_true: np.ndarray | None
    signal_names: list
    signal_units: list
    y_true: np.ndarray | None
    y_measured: np.ndarray
    y_estimated: np.ndarray
    update_times: np.ndarray
    predict_times: np.ndarray

    @property
    def errors(self) -> np.ndarray:
        return self.x_hat - self.x_true

    def nees(self) -> np.ndarray:
        """Normalised estimation error squared ``e' P^-1 e`` at each step (shape (N+1,)).

        Computed in the eigenbasis of ``P``, each eigenvalue at least :data:`NEES_FLOOR` times the
        largest: a filter with no process noise can drive its covariance along contracting directions
        to where float64 no longer resolves the error, and ``P^-1`` there is rounding."""
        e = self.errors
        out = np.empty(len(e))
        for k in range(len(e)):
            lam, V = np.linalg.eigh(0.5 * (self.P[k] + self.P[k].T))
            lam = np.maximum(lam, NEES_FLOOR * max(lam[-1], 1e-300))
            c = V.T @ e[k]
            out[k] = float(np.sum(c * c / lam))
        return out

    def summary(self, t_from: float = 0.0) -> dict:
        """RMS error per state (and relative to the state's RMS), NEES and its bounds over ``t >= t_from``."""
        keep = self.t >= t_from - 1e-12
        out = {"states": list(self.state_names)}
        if self.x_true is not None:
            e, x = self.errors[keep], self.x_true[keep]
            rms_e = np.sqrt(np.mean(e ** 2, axis=0))
            rms_x = np.sqrt(np.mean(x ** 2, axis=0))
            mean_x = np.mean(x, axis=0)
            sd_x = np.std(x, axis=0)
            out["rms_error"] = {n: {"value": float(v), "unit": u, "rms_of_state": float(r),
                                    "relative_to_rms": float(v / r) if r > 0 else None,
                                    "relative_to_std": float(v / s) if s > 0 else None}
                                for n, u, v, r, s in zip(self.state_names, self.state_units, rms_e, rms_x, sd_x)}
            nees = self.nees()[keep]
            lo, hi = nees_bounds(len(self.state_names))
            out["nees"] = {"time_average": float(nees.mean()), "n_states": len(self.state_names),
                           "bounds_95_one_sample": [lo, hi],
                           "fraction_inside_95": float(np.mean((nees >= lo) & (nees <= hi))),
                           "bounds_95_time_average": list(_time_average_bounds(len(self.state_names), int(keep.sum())))}
            del mean_x
        times = self.update_times + self.predict_times
        out["time_per_step"] = {"median_s": float(np.median(times)), "p99_s": float(np.percentile(times, 99)),
                                "max_s": float(times.max())}
        return out

    def table(self) -> tuple[list[str], np.ndarray, dict]:
        """Columns for a CSV: t; true, estimated and 3-sigma of every state; true, measured and
        estimated signals; with units."""
        names, cols, units = ["t"], [self.t], {"t": "s"}
        sd = np.sqrt(np.maximum(np.einsum("kii->ki", self.P), 0.0))
        for i, (n, u) in enumerate(zip(self.state_names, self.state_units)):
            if self.x_true is not None:
                names.append(f"{n}_true")
                cols.append(self.x_true[:, i])
            names += [f"{n}_est", f"{n}_3sigma"]
            cols += [self.x_hat[:, i], 3 * sd[:, i]]
        for j, (n, u) in enumerate(zip(self.signal_names, self.signal_units)):
            if self.y_true is not None:
                names.append(f"{n}_true")
                cols.append(self.y_true[:, j])
            names += [f"{n}_measured", f"{n}_est"]
            cols += [self.y_measured[:, j], self.y_estimated[:, j]]
        state_units = dict(zip(self.state_names, self.state_units))
        signal_units = dict(zip(self.signal_names, self.signal_units))
        for n in names[1:]:
            base = n.rsplit("_", 1)[0]
            units[n] = state_units.get(base) or signal_units.get(base, "-")
        return names, np.column_stack(cols), units


def _time_average_bounds(n_states: int, n_samples: int) -> tuple[float, float]:
    """The 95 % interval of a time average of ``n_samples`` independent NEES values: ``chi2(n K)/K``."""
    return nees_bounds(n_states, n_samples)


def run_filter(ekf: ExtendedKalmanFilter, U, Y, x_true=None, t=None, y_true=None) -> EstimationResult:
    """The filter over the measurements ``Y`` (N+1, ny) of a run whose applied forces are ``U`` (N, nu)."""
    n = len(Y)
    nu = ekf.nu
    x_hat = np.empty((n, ekf.n))
    P = np.empty((n, ekf.n, ekf.n))
    y_est = np.empty_like(Y)
    t_up, t_pr = np.zeros(n), np.zeros(n)
    u_prev = np.zeros(nu)
    for k in range(n):
        ekf.update(k, Y[k], u_prev)
        x_hat[k], P[k] = ekf.x, ekf.P
        y_est[k] = ekf.measurement(k, ekf.x, u_prev)[0]
        t_up[k] = ekf.update_time
        if k < n - 1:
            ekf.predict(k, U[k])
            t_pr[k] = ekf.predict_time
            u_prev = U[k]
    return EstimationResult(t, ekf.state_names, _units(ekf), x_hat, P, x_true, ekf.sensors.names, ekf.sensors.units,
                            y_true, Y, y_est, t_up, t_pr)


def _units(ekf) -> tuple:
    return tuple(ekf.model.state_units) + tuple(ekf.model.unit(ekf.model.road_input_names[ih]) for ih, _ in ekf.wheels)


def true_states(ekf, trajectory) -> np.ndarray:
    """The truth of the filter's states along a simulated ``trajectory``: its states and road heights."""
    cols = [trajectory.z] + [trajectory.w[:, [ih]] for ih, _ in ekf.wheels]
    return np.hstack(cols)


def estimate(problem, sensors: SensorParams | None = None, estimator: EstimatorParams | None = None,
             trajectory=None) -> EstimationResult:
    """Run the estimator on a simulated run of ``problem`` (the passive one unless ``trajectory`` is given).

    The sensors read the run's plant (with their seeded noise); the filter uses ``problem``'s
    model, its road (``road = "known"``) and starts from its initial state.
    """
    sensors, estimator = sensors or SensorParams(), estimator or EstimatorParams()
    if trajectory is None:
        trajectory = problem.simulate()
    s = Sensors(problem.model, sensors, problem.dt)
    y_true, Y = s.along(trajectory)
    ekf = make_filter(problem.model, s, estimator, problem.dt, problem.road, problem.W, problem.z0)
    return run_filter(ekf, trajectory.u, Y, true_states(ekf, trajectory), trajectory.t, y_true)


def linearisation_residual(runs, estimator: EstimatorParams | None = None, t_from: float = 1.0) -> dict[str, float]:
    """Process-noise intensities [(state unit)^2/s] that stand for what the filter's linearisation misses.

    For each simulated development run ``(problem, sensors)`` in ``runs`` the filter runs as
    configured; at each step after ``t_from`` the remainder of its prediction against the truth,
    ``r_k = F(xhat_k) - F(x_k) - Phi_k (xhat_k - x_k)`` (``F`` the RK4 step, ``Phi_k`` its Jacobian
    at the estimate), is taken, and its mean square over the runs, divided by ``dt``, is each
    state's white-noise intensity: the ``[estimator] process_noise`` under which these remainders
    are the noise the filter assumes. Without process noise the filter's covariance contracts to
    rounding along the damped directions while the true error keeps these remainders, and the NEES
    grows with time. The model states only (a road state's prediction is linear). Use runs of the
    nominal model (road seeds and sensor seeds not used for evaluation).
    """
    estimator = estimator or EstimatorParams()
    total, count, names = None, 0, None
    for problem, sensor_params in runs:
        trajectory = problem.simulate()
        s = Sensors(problem.model, sensor_params, problem.dt)
        result = estimate(problem, sensor_params, estimator, trajectory=trajectory)
        ekf = make_filter(problem.model, s, dataclasses.replace(estimator, filter="ekf"), problem.dt, problem.road,
                          problem.W, problem.z0)  # the step's linearisation, along the configured filter's estimates
        nz, U = problem.model.n_states, np.asarray(trajectory.u)
        sq = np.zeros(nz)
        first = int(round(t_from / problem.dt))
        for k in range(first, problem.n_steps):
            ekf.x, ekf.P = result.x_hat[k].copy(), np.zeros((ekf.n, ekf.n))  # P = 0: the plain step and Phi
            ekf.predict(k, U[k])
            r = ekf.x - result.x_true[k + 1] - ekf.Phi @ (result.x_hat[k] - result.x_true[k])
            sq += r[:nz] ** 2
        total = sq if total is None else total + sq
        count += problem.n_steps - first
        names = problem.model.state_names
        dt = problem.dt
    if not count:
        raise ValueError("linearisation_residual needs at least one run longer than t_from")
    return {n: float(v / count / dt) for n, v in zip(names, total)}
