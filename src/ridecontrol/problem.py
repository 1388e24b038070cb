"""The optimal control problem of docs/method.md, sections 3-4, discretised on the RK4 grid."""

from __future__ import annotations

import numpy as np

from . import kernels
from .params import ConfigError, Horizon, Weights
from .results import SimulationDiverged, Trajectory

__all__ = ["OptimalControlProblem"]


class OptimalControlProblem:
    """Minimise ``J(u) = 1/2 z_N' QT z_N + dt sum_k 1/2 (z_k' Qz z_k + u_k' Qu u_k)``.

    Subject to the RK4-discretised dynamics of ``model`` driven by ``road``, from ``z0``.

    Parameters
    ----------
    model : Model
    road : RoadProfile
    z0 : array_like, shape (nz,)
        Initial state, in ``model.state_names`` order.
    horizon : Horizon
    weights : Weights
    u_max : float or array_like of shape (nu,), optional
        Actuator force limit, ``|u| <= u_max`` [N]. ``None``: unbounded.

    Notes
    -----
    Controls are arrays of shape (N, nu); for one input a shape (N,) array is accepted.
    :meth:`gradient` is the exact gradient ``dJ/du_k`` of the discrete cost, from the
    discrete adjoint of the RK4 scheme (:func:`ridecontrol.kernels.adjoint`).

    References
    ----------
    D. Guida, C. M. Pappalardo, "A New Control Algorithm for Active Suspension Systems
    Featuring Hysteresis", FME Transactions 41 (2013) 285-290.
    """

    def __init__(self, model, road, z0, horizon: Horizon | None = None, weights: Weights | None = None,
                 u_max=None):
        self.model = model
        self.road = road
        self.horizon = horizon or Horizon()
        self.weights = weights or Weights()
        self.z0 = np.ascontiguousarray(z0, dtype=float)
        if self.z0.shape != (model.n_states,):
            raise ConfigError("initial_state", f"must have {model.n_states} entries {model.state_names}, "
                                               f"got shape {self.z0.shape}")
        if not np.all(np.isfinite(self.z0)):
            raise ConfigError("initial_state", "must be finite")
        self.QT, self.Qz, self.Qu = self.weights.matrices(model.n_states, model.n_inputs)
        if u_max is not None:
            u_max = np.broadcast_to(np.asarray(u_max, dtype=float), (model.n_inputs,)).copy()
            if not np.all(np.isfinite(u_max) & (u_max > 0)):
                raise ConfigError("actuator.u_max", "must be finite and > 0")
        self.u_max = u_max
        n, dt = self.horizon.n_steps, self.horizon.dt
        self.t = self.horizon.t
        self.W = np.ascontiguousarray(model.road_inputs(road, 0.5 * dt * np.arange(2 * n + 1)), dtype=float)
        self._Z = np.empty((n + 1, model.n_states))
        self._Y = np.empty((n, 3, model.n_states))
        self._no_stages = np.empty((0, 3, model.n_states))
        self._G = np.empty((n, model.n_inputs))
        self.n_forward = 0
        self.n_adjoint = 0

    @property
    def n_steps(self) -> int:
        return self.horizon.n_steps

    @property
    def dt(self) -> float:
        return self.horizon.dt

    @property
    def control_shape(self) -> tuple[int, int]:
        return (self.n_steps, self.model.n_inputs)

    def zero_control(self) -> np.ndarray:
        return np.zeros(self.control_shape)

    def as_control(self, u) -> np.ndarray:
        """``u`` as a C-contiguous float array of shape (N, nu); ``None`` means zero."""
        if u is None:
            return self.zero_control()
        u = np.asarray(u, dtype=float)
        if u.ndim == 1 and self.model.n_inputs == 1:
            u = u[:, None]
        if u.shape != self.control_shape:
            raise ValueError(f"u must have shape {self.control_shape} (N steps, inputs), got {u.shape}")
        return np.ascontiguousarray(u)

    def _forward(self, U, stages: bool) -> np.ndarray:
        self.n_forward += 1
        failed = kernels.forward(self.model.rhs, self.z0, U, self.W, self.model.p, self.dt, self._Z,
                                 self._Y if stages else self._no_stages)
        if failed >= 0:
            raise SimulationDiverged(float(self.t[failed + 1]))
        return self._Z

    def simulate(self, u=None) -> Trajectory:
        """The trajectory under the open-loop control ``u`` (zero if omitted)."""
        U = self.as_control(u)
        Z = self._forward(U, stages=False)
        return Trajectory(self.model, self.t.copy(), Z.copy(), U.copy(), self.W[::2].copy())

    def simulate_policy(self, policy) -> Trajectory:
        """The trajectory under a feedback policy ``u_k = sat(u_ff_k - K_k (z_k - z_ref_k))``.

        Parameters
        ----------
        policy : Policy
            With arrays ``u_ff`` (N, nu), ``K`` (N or 1, nu, nz), ``z_ref`` (N, nz), e.g.
            from :meth:`ridecontrol.controllers.Controller.design` (possibly on another
            problem: a controller designed on the nominal model, run on this plant).

        Notes
        -----
        Saturation uses this problem's actuator limit ``u_max``; ``trajectory.u`` is the
        force actually applied. See :func:`ridecontrol.kernels.closed_loop`.
        """
        n, nu, nz = self.n_steps, self.model.n_inputs, self.model.n_states
        Uff = self.as_control(policy.u_ff)
        K = np.ascontiguousarray(policy.K, dtype=float)
        Zref = np.ascontiguousarray(policy.z_ref, dtype=float)
        if K.ndim != 3 or K.shape[0] not in (1, n) or K.shape[1:] != (nu, nz):
            raise ValueError(f"K must have shape (1, {nu}, {nz}) or ({n}, {nu}, {nz}), got {K.shape}")
        if Zref.shape != (n, nz):
            raise ValueError(f"z_ref must have shape ({n}, {nz}), got {Zref.shape}")
        u_max = np.full(nu, np.inf) if self.u_max is None else self.u_max
        U = np.empty((n, nu))
        self.n_forward += 1
        failed = kernels.closed_loop(self.model.rhs, self.z0, Uff, K, Zref, u_max, self.W, self.model.p,
                                     self.dt, self._Z, U)
        if failed >= 0:
            raise SimulationDiverged(float(self.t[failed + 1]))
        return Trajectory(self.model, self.t.copy(), self._Z.copy(), U, self.W[::2].copy())

    def trajectory_cost(self, trajectory) -> float:
        """``J`` of a trajectory on this grid (its states and applied control)."""
        return self._cost_of(np.ascontiguousarray(trajectory.z), np.ascontiguousarray(trajectory.u))

    def _cost_of(self, Z, U) -> float:
        return kernels.quadratic_cost(Z, U, self.QT, self.Qz, self.Qu, self.dt)

    def cost(self, u) -> float:
        """``J(u)``."""
        U = self.as_control(u)
        return self._cost_of(self._forward(U, stages=False), U)

    def cost_and_gradient(self, u) -> tuple[float, np.ndarray]:
        """``J(u)`` and ``dJ/du``, shape (N, nu): one forward and one adjoint sweep."""
        U = self.as_control(u)
        Z = self._forward(U, stages=True)
        self.n_adjoint += 1
        model = self.model
        if model.vjp is not None:
            kernels.adjoint_vjp(model.vjp, Z, self._Y, U, self.W, model.p, self.dt, self.QT, self.Qz, self.Qu,
                                self._G)
        else:
            kernels.adjoint(model.jac, Z, self._Y, U, self.W, model.p, self.dt, self.QT, self.Qz, self.Qu,
                            self._G)
        return self._cost_of(Z, U), self._G.copy()

    def gradient(self, u) -> np.ndarray:
        """``dJ/du``, shape (N, nu)."""
        return self.cost_and_gradient(u)[1]

    def solve(self, method: str | None = None, u0=None, **options):
        """Minimise ``J``; see :func:`ridecontrol.optimizers.solve` for the options."""
        from .optimizers import solve

        return solve(self, method=method, u0=u0, **options)
