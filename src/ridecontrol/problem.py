"""The optimal control problem of docs/method.md, sections 3-4, discretised on the RK4 grid."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .kernels.closed_loop import closed_loop
from .kernels.rk4 import adjoint, adjoint_dense, forward, quadratic_cost, rk4_sweep
from .params import ConfigError, Horizon, ObjectiveParams, Weights, input_box, unbounded_box
from .results import SimulationDiverged, Trajectory

__all__ = ["OptimalControlProblem", "Rollout"]

_GRID_RTOL = 1e-9  # a start time within this many steps of a grid point is that grid point


def _kernel_array(a) -> np.ndarray:
    """``a`` as the kernels take it: C-contiguous, writeable float64 (read-only results are copied)."""
    a = np.ascontiguousarray(a, dtype=float)
    return a if a.flags.writeable else a.copy()


class Rollout(NamedTuple):
    """The latest forward sweep of a problem (read-only views, overwritten by the next sweep).

    ``z`` (N+1, nz): states on the grid; ``stages`` (N, 3, nz): the RK4 stage states of
    stages 2-4 when the sweep stored them (:meth:`OptimalControlProblem.cost_and_gradient`).
    """

    z: np.ndarray
    stages: np.ndarray


class OptimalControlProblem:
    """Minimise ``J(u) = 1/2 z_N' QT z_N + dt sum_k 1/2 (z_k' Qz z_k + u_k' Qu u_k)`` plus output terms.

    Subject to the RK4-discretised dynamics of ``model`` driven by ``road``, from ``z0`` at ``t0``.

    Parameters
    ----------
    model : Model
    road : RoadProfile
    z0 : array_like, shape (nz,)
        Initial state, in ``model.state_names`` order.
    horizon : Horizon
        Length ``T`` and step ``dt`` of the window.
    weights : Weights
    u_max : float or array_like of shape (nu,), optional
        Actuator limit, ``|u| <= u_max`` (a force [N]). ``None``: none.
    t0 : float
        Start time of the window on the road [s] (0 by default).
    objective : ObjectiveParams, optional
        Output terms added to the cost (comfort, travel, tyre load, force, power; see
        :mod:`ridecontrol.costs`). ``None`` or all weights zero: the paper's cost alone.

    Attributes
    ----------
    u_min, u_max : ndarray of shape (nu,), or None
        The box ``u_min <= u_k <= u_max`` the optimisers keep: the actuator's limit within the
        model's input range (:attr:`Model.input_range`; an MR damper's voltage: ``[0, v_max]``),
        ``None`` where neither bounds the input.

    Notes
    -----
    Controls are arrays of shape (N, nu); for one input a shape (N,) array is accepted.
    :meth:`gradient` is the exact gradient ``dJ/du_k`` of the discrete cost, from the
    discrete adjoint of the RK4 scheme (:func:`ridecontrol.kernels.adjoint`).

    The problem can be re-planned from any state over any window of the road:
    :meth:`window` gives a problem from ``(t0, z0)`` over ``n_steps`` that shares the
    compiled kernels (and, on the grid, the road inputs); :meth:`solve` and :meth:`simulate`
    take ``z0``, ``t0`` and ``n_steps`` for the same. Nothing is rebuilt or recompiled.

    References
    ----------
    D. Guida, C. M. Pappalardo, "A New Control Algorithm for Active Suspension Systems
    Featuring Hysteresis", FME Transactions 41 (2013) 285-290.
    """

    def __init__(self, model, road, z0, horizon: Horizon | None = None, weights: Weights | None = None,
                 u_max=None, t0: float = 0.0, objective: ObjectiveParams | None = None):
        self.model = model
        self.road = road
        self.horizon = horizon or Horizon()
        self.weights = weights or Weights()
        self.QT, self.Qz, self.Qu = self.weights.matrices(model.n_states, model.n_inputs)
        self.u_min, self.u_max = input_box(model, u_max)
        self.objective = objective or ObjectiveParams()
        #: the output terms of the cost, ``None`` for the paper's cost alone
        self.output_cost = None
        if self.objective.terms:  # imported here: the paper's cost loads no output kernel
            from .costs import OutputCost

            self.output_cost = OutputCost(model, self.objective, self.horizon.dt)
        self._setup(z0, float(t0), None)

    def _setup(self, z0, t0: float, W) -> None:
        """State, time grid, road inputs and buffers of this window."""
        model = self.model
        self.z0 = self._initial_state(z0)
        if not np.isfinite(t0):
            raise ConfigError("t0", f"must be finite, got {t0}")
        n, dt = self.horizon.n_steps, self.horizon.dt
        self.t0 = t0
        self.t = t0 + self.horizon.t
        if W is None:
            W = np.ascontiguousarray(model.road_inputs(self.road, t0 + 0.5 * dt * np.arange(2 * n + 1)), dtype=float)
        self.W = W
        self._Z = np.empty((n + 1, model.n_states))
        self._Y = np.empty((n, 3, model.n_states))
        self._no_stages = np.empty((0, 3, model.n_states))
        self._no_rates = np.empty((0, model.n_states))
        self._G = np.empty((n, model.n_inputs))
        self._no_stage_gradients = (np.empty((0, model.n_states)), np.empty((0, model.n_inputs)))
        self._stored_stages = False
        self.n_forward = 0
        self.n_adjoint = 0

    def _initial_state(self, z0) -> np.ndarray:
        z0 = np.array(z0, dtype=float)
        if z0.shape != (self.model.n_states,):
            raise ConfigError("z0", f"must have {self.model.n_states} entries {self.model.state_names}, "
                                    f"got shape {z0.shape}")
        if not np.all(np.isfinite(z0)):
            raise ConfigError("z0", "must be finite")
        return z0

    def __repr__(self):
        bound = "unbounded" if self.u_max is None else f"u_min={self.u_min.tolist()}, u_max={self.u_max.tolist()}"
        return (f"OptimalControlProblem(model={self.model.name!r}, road={self.road.kind!r}, t0={self.t0:g}, "
                f"n_steps={self.n_steps}, dt={self.dt:g}, {bound})")

    @property
    def n_steps(self) -> int:
        return self.horizon.n_steps

    @property
    def dt(self) -> float:
        return self.horizon.dt

    @property
    def u_box(self) -> np.ndarray:
        """``[u_min, u_max]`` as shape (2, nu), the kernels' form of the box (``-inf, inf`` without one)."""
        return unbounded_box(self.model.n_inputs) if self.u_max is None else np.stack([self.u_min, self.u_max])

    @property
    def control_shape(self) -> tuple[int, int]:
        return (self.n_steps, self.model.n_inputs)

    # --- re-planning ---------------------------------------------------------------------

    def window(self, t0: float | None = None, n_steps: int | None = None, z0=None) -> "OptimalControlProblem":
        """The same problem from state ``z0`` at time ``t0`` over ``n_steps`` steps of ``dt``.

        Parameters
        ----------
        t0 : float, optional
            Start time [s]; this problem's ``t0`` by default.
        n_steps : int, optional
            Length of the window; by default up to the end of this problem's horizon.
        z0 : array_like, shape (nz,), optional
            State at ``t0``; this problem's ``z0`` by default.

        Notes
        -----
        Model, weights, force limit and the compiled kernels are shared. A window that
        starts on this problem's grid and ends within it shares the road inputs too (a
        view); elsewhere they are evaluated for the window.
        """
        t0 = self.t0 if t0 is None else float(t0)
        dt = self.dt
        offset = (t0 - self.t0) / dt
        k0 = int(round(offset))
        if n_steps is None:
            n_steps = self.n_steps - k0
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise ConfigError("n_steps", f"must be an integer >= 1, got {n_steps!r} "
                                         f"(t0 = {t0:g} s may be at or beyond the end of the horizon)")
        n_steps = int(n_steps)
        on_grid = abs(offset - k0) <= _GRID_RTOL * max(1.0, abs(offset)) and 0 <= k0 and k0 + n_steps <= self.n_steps
        W = self.W[2 * k0: 2 * (k0 + n_steps) + 1] if on_grid else None
        view = object.__new__(type(self))
        view.__dict__.update({k: v for k, v in self.__dict__.items() if k in ("model", "road", "weights", "QT",
                                                                              "Qz", "Qu", "u_min", "u_max", "objective",
                                                                              "output_cost")})
        view.horizon = Horizon(T=n_steps * dt, dt=dt) if n_steps != self.n_steps else self.horizon
        view._setup(self.z0 if z0 is None else z0, self.t0 + k0 * dt if on_grid else t0, W)
        return view

    def _windowed(self, z0, t0, n_steps) -> "OptimalControlProblem":
        return self if z0 is None and t0 is None and n_steps is None else self.window(t0, n_steps, z0)

    # --- controls ------------------------------------------------------------------------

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
        return _kernel_array(u)

    # --- sweeps --------------------------------------------------------------------------

    def _forward(self, U, stages: bool) -> np.ndarray:
        self.n_forward += 1
        self._stored_stages = stages
        failed = forward(self.model.rhs, self.z0, U, self.W, self.model.p, self.dt, self._Z,
                                 self._Y if stages else self._no_stages)
        if failed >= 0:
            raise SimulationDiverged(float(self.t[failed + 1]))
        return self._Z

    @property
    def last_rollout(self) -> Rollout:
        """The states (and stage states, if stored) of the latest open-loop forward sweep."""
        z = self._Z.view()
        z.flags.writeable = False
        stages = (self._Y if self._stored_stages else self._no_stages).view()
        stages.flags.writeable = False
        return Rollout(z, stages)

    def rollout_feedback(self, Uff, K, Zref, Z, U, bounded: bool = True, Y=None) -> int:
        """Run ``u_k = sat(u_ff_k - K_k (z_k - z_ref_k))`` into ``Z`` (N+1, nz) and ``U`` (N, nu).

        The low-level closed-loop sweep (no checks, no copies) for optimisers and policies;
        ``bounded=False`` ignores the force limit; the stage states go into ``Y`` (N, 3, nz) if
        given, for :meth:`cost_and_gradient_of_rollout`. Returns -1, or the first step ``k``
        whose result ``z_{k+1}`` is not finite.
        """
        self.n_forward += 1
        box = self.u_box if bounded else unbounded_box(self.model.n_inputs)
        if Y is None:
            return closed_loop(self.model.rhs, self.z0, Uff, K, Zref, box, self.W, self.model.p, self.dt, Z, U)
        return rk4_sweep(self.model.rhs, self.z0, Uff, K, Zref, box, self.W, self.model.p, self.dt, 1, Z, U, Y,
                         self._no_rates)

    def simulate(self, u=None, *, z0=None, t0=None) -> Trajectory:
        """The trajectory under the open-loop control ``u`` (zero if omitted).

        With ``z0`` and/or ``t0`` the simulation starts there and runs ``len(u)`` steps
        (the rest of the horizon if ``u`` is omitted); see :meth:`window`.
        """
        if z0 is not None or t0 is not None:
            n = None if u is None else len(np.asarray(u))
            return self.window(t0, n, z0).simulate(u)
        U = self.as_control(u)
        Z = self._forward(U, stages=False)
        return Trajectory(self.model, self.t, Z, U, self.W[::2])

    def simulate_policy(self, policy) -> Trajectory:
        """The trajectory under ``policy`` on this plant: ``policy.run(self)``.

        Parameters
        ----------
        policy : Policy
            E.g. from :meth:`ridecontrol.controllers.Controller.design`, possibly on another
            problem (a controller designed on the nominal model, run on this plant).
        """
        return policy.run(self)

    def run_affine(self, u_ff, K, z_ref) -> Trajectory:
        """The trajectory under ``u_k = sat(u_ff_k - K_k (z_k - z_ref_k))`` held over each step.

        Parameters
        ----------
        u_ff : shape (N, nu), feedforward [N]
        K : shape (1, nu, nz) or (N, nu, nz), feedback gain
        z_ref : shape (N, nz), reference state

        Notes
        -----
        Saturation uses this problem's actuator limit ``u_max``; ``trajectory.u`` is the
        force actually applied. See :func:`ridecontrol.kernels.closed_loop`.
        """
        n, nu, nz = self.n_steps, self.model.n_inputs, self.model.n_states
        Uff = self.as_control(u_ff)
        K = _kernel_array(K)
        Zref = _kernel_array(z_ref)
        if K.ndim != 3 or K.shape[0] not in (1, n) or K.shape[1:] != (nu, nz):
            raise ValueError(f"K must have shape (1, {nu}, {nz}) or ({n}, {nu}, {nz}), got {K.shape}")
        if Zref.shape != (n, nz):
            raise ValueError(f"z_ref must have shape ({n}, {nz}), got {Zref.shape}")
        U = np.empty((n, nu))
        failed = self.rollout_feedback(Uff, K, Zref, self._Z, U)
        if failed >= 0:
            raise SimulationDiverged(float(self.t[failed + 1]))
        return Trajectory(self.model, self.t, self._Z, U, self.W[::2])

    # --- cost and gradient ---------------------------------------------------------------

    def trajectory_cost(self, trajectory) -> float:
        """``J`` of a trajectory on this grid (its states and applied control)."""
        return self._cost_of(_kernel_array(trajectory.z), _kernel_array(trajectory.u))

    def _cost_of(self, Z, U) -> float:
        J = quadratic_cost(Z, U, self.QT, self.Qz, self.Qu, self.dt)
        if self.output_cost is not None:
            J += self.output_cost.cost(self.model, Z, U, self.W)
        return J

    def cost(self, u) -> float:
        """``J(u)``."""
        U = self.as_control(u)
        return self._cost_of(self._forward(U, stages=False), U)

    def cost_and_gradient(self, u) -> tuple[float, np.ndarray]:
        """``J(u)`` and ``dJ/du``, shape (N, nu): one forward and one adjoint sweep."""
        U = self.as_control(u)
        return self._cost_and_gradient_along(self._forward(U, stages=True), U)

    def cost_and_gradient_of_rollout(self, Z, Y, U) -> tuple[float, np.ndarray]:
        """:meth:`cost_and_gradient` at ``U`` from its rollout ``Z, Y`` (states, stage states) that
        :meth:`rollout_feedback` ran: the adjoint sweep alone. The rollout becomes :attr:`last_rollout`."""
        self._Z[:], self._Y[:] = Z, Y
        self._stored_stages = True
        return self._cost_and_gradient_along(self._Z, U)

    def _cost_and_gradient_along(self, Z, U) -> tuple[float, np.ndarray]:
        self.n_adjoint += 1
        model = self.model
        J = quadratic_cost(Z, U, self.QT, self.Qz, self.Qu, self.dt)
        if self.output_cost is None:
            Lz, Lu = self._no_stage_gradients
        else:
            J_out, Lz, Lu = self.output_cost.cost_and_stage_gradients(model, Z, U, self.W)
            J += J_out
        sweep, products = (adjoint_dense, model.jac) if model.vjp is None else (adjoint, model.vjp)
        sweep(products, Z, self._Y, U, self.W, model.p, self.dt, self.QT, self.Qz, self.Qu, Lz, Lu, self._G)
        return J, self._G.copy()

    def gradient(self, u) -> np.ndarray:
        """``dJ/du``, shape (N, nu)."""
        return self.cost_and_gradient(u)[1]

    def solve(self, method=None, u0=None, *, z0=None, t0=None, n_steps=None, **options):
        """Minimise ``J``, from ``(t0, z0)`` over ``n_steps`` if given (see :meth:`window`).

        See :func:`ridecontrol.optimizers.solve` for ``method`` and the options.
        """
        from .optimizers import solve

        return solve(self._windowed(z0, t0, n_steps), method=method, u0=u0, **options)
