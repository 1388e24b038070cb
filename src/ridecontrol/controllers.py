"""Controllers to compare with the paper's open-loop optimum, all run by one kernel.

Every controller designs a :class:`Policy`, the affine saturated state feedback

    u_k = sat_{u_max}( u_ff_k - K_k (z_k - z_ref_k) )

held over each step, and :meth:`OptimalControlProblem.simulate_policy` runs it through
:func:`ridecontrol.kernels.closed_loop`. A policy designed on one problem (the nominal
model) can be run on another (a perturbed plant) with the same grid.

=========  ==========================================================================
passive    ``u = 0``
skyhook    ``u = -c_sky v2``: a damper to the inertial sky on the body
lqr        full-state feedback, infinite-horizon LQR of the linearised model
optimal    the paper: the adjoint-optimised open-loop force, ``K = 0``
tracking   the optimum as feedforward plus LQR feedback on the deviation from the
           optimal trajectory
=========  ==========================================================================

The LQR design model: the quarter-car linearised about equilibrium has an uncontrollable
eigenvalue at zero (``s - a d`` is conserved; docs/method.md, section 5), so no Riccati solution
exists for the 5-state model. The design uses the stabilisable 4-state realisation on
``(x1, x2, v1, v2)`` obtained by putting ``s = a d`` (the Bouc-Wen spring becomes a linear
spring of stiffness ``k2 (alpha + (1 - alpha) a)``), and the gain on ``s`` is zero. Its
default weights are the paper's: ``R = Qu`` and ``Q = T' Qz T``, the state weight ``Qz``
seen on that subspace (see :func:`mechanical_realisation`). The gain solves the
continuous-time Riccati equation; the design checks that the loop with the force held
over each step ``dt`` is stable.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass as plain_dataclass, field
from typing import Annotated, ClassVar, Literal

import numpy as np
import scipy.linalg
from pydantic import Field, Strict, field_validator
from pydantic.dataclasses import dataclass

from .params import STRICT, ConfigError, NonNegative, Positive

__all__ = ["Policy", "Controller", "ControllerParams", "CONTROLLERS", "build_controllers", "design_all",
           "mechanical_realisation", "lqr_gain", "Passive", "Skyhook", "LQR", "OpenLoopOptimal", "Tracking"]

#: The controllers ``ridecontrol compare`` runs unless told otherwise.
DEFAULT_NAMES = ("passive", "skyhook", "lqr", "optimal", "tracking")


@dataclass(frozen=True, config=STRICT)
class ControllerParams:
    """Settings of the comparison controllers (configuration section ``[controllers]``)."""

    names: tuple[str, ...] = DEFAULT_NAMES
    """Controllers to run, by name: passive, skyhook, lqr, optimal, tracking."""
    skyhook_gain: Positive = 2500.0
    """Skyhook damping c_sky of u = -c_sky v2 [N s/m]."""
    lqr_Q: NonNegative | tuple[NonNegative, ...] | None = None
    """LQR state weight on (x1, x2, v1, v2): a scalar or the diagonal; when omitted, the cost's Qz seen on s = a d."""
    lqr_R: Positive | None = None
    """LQR input weight [1/(N**2 s)], like Qu; the cost's Qu when omitted."""
    method: Literal["gn", "lbfgs", "cg", "steepest"] | None = None
    """Optimiser of the open-loop optimum (optimal, tracking); when omitted, the default (gn, or lbfgs with u_max)."""
    max_iter: Annotated[int, Strict(), Field(ge=1)] = 1000
    """Iteration limit of that optimiser."""
    tol: NonNegative = 1e-12
    """Relative-decrease stopping tolerance of that optimiser."""

    @field_validator("names")
    @classmethod
    def _known(cls, names):
        for name in names:
            if name not in CONTROLLERS:
                raise ValueError(f"unknown controller {name!r}; choose from {list(CONTROLLERS)}")
        if len(set(names)) != len(names) or not names:
            raise ValueError("must list at least one controller, each once")
        return names


@plain_dataclass(eq=False)
class Policy:
    """``u_k = sat(u_ff_k - K_k (z_k - z_ref_k))``.

    Attributes
    ----------
    name : str, the controller that designed it
    u_ff : shape (N, nu), feedforward [N]
    K : shape (1, nu, nz) or (N, nu, nz), feedback gain [N per state unit]
    z_ref : shape (N, nz), reference state
    info : dict, design details (e.g. the optimiser's iterations), JSON-serialisable
    """

    name: str
    u_ff: np.ndarray
    K: np.ndarray
    z_ref: np.ndarray
    info: dict = field(default_factory=dict)


def _policy(problem, name, u_ff=None, K=None, z_ref=None, **info) -> Policy:
    n, nu, nz = problem.n_steps, problem.model.n_inputs, problem.model.n_states
    return Policy(
        name=name,
        u_ff=np.zeros((n, nu)) if u_ff is None else np.ascontiguousarray(u_ff, dtype=float),
        K=np.zeros((1, nu, nz)) if K is None else np.ascontiguousarray(K, dtype=float).reshape(-1, nu, nz),
        z_ref=np.zeros((n, nz)) if z_ref is None else np.ascontiguousarray(z_ref, dtype=float),
        info=info,
    )


class Controller(ABC):
    """A controller design: ``design(problem) -> Policy``.

    ``cache`` (a dict shared by the controllers of one comparison) lets a design reuse
    another's work, e.g. tracking the optimum computed once.
    """

    name: ClassVar[str]
    label: ClassVar[str]

    def __init__(self, params: ControllerParams | None = None):
        self.params = params or ControllerParams()

    @abstractmethod
    def design(self, problem, cache: dict | None = None) -> Policy:
        """The policy for ``problem`` (its model, road, horizon and weights)."""


class Passive(Controller):
    name, label = "passive", "passive (u = 0)"

    def design(self, problem, cache=None):
        return _policy(problem, self.name)


class Skyhook(Controller):
    name, label = "skyhook", "skyhook"

    def design(self, problem, cache=None):
        model = problem.model
        K = np.zeros((model.n_inputs, model.n_states))
        K[0, model.state_index("v2")] = self.params.skyhook_gain
        return _policy(problem, self.name, K=K, skyhook_gain=self.params.skyhook_gain)


def mechanical_realisation(model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stabilisable 4-state linear model of the quarter-car, ``s = a (x2 - x1)``.

    Returns
    -------
    A : shape (4, 4), B : shape (4, 1)
        ``d/dt (x1, x2, v1, v2) = A (x1, x2, v1, v2) + B u``
    T : shape (5, 4)
        Embedding of the mechanical state ``q`` in the full state, ``z = T q`` (so ``A = (A5 T)[:4]``
        for the Jacobian ``A5`` at equilibrium, and ``T' Qz T`` is the cost's state weight seen
        on that subspace).
    """
    names = ("x1", "x2", "v1", "v2")
    idx = [model.state_index(n) for n in names]
    a = model.bouc_wen.a
    A5, B5 = model.linearise()
    T = np.zeros((model.n_states, 4))
    T[idx, range(4)] = 1.0
    s = model.state_index("s")
    T[s, 0], T[s, 1] = -a, a
    return (A5 @ T)[idx], B5[idx], T


def lqr_gain(A, B, Q, R) -> np.ndarray:
    """``K = R^-1 B' P`` with ``P`` the stabilising solution of the continuous-time ARE."""
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def sampled_closed_loop(A, B, K, dt) -> np.ndarray:
    """The one-step map ``e^{A dt} - int_0^dt e^{A s} ds B K`` of the loop with the force held over each step."""
    n, m = B.shape
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
    return M[:n, :n] - M[:n, n:] @ K


class LQR(Controller):
    name, label = "lqr", "LQR"

    def gain(self, problem) -> np.ndarray:
        """The full-state gain, shape (nu, nz), zero on ``s``."""
        A, B, T = mechanical_realisation(problem.model)
        p = self.params
        Q = T.T @ problem.Qz @ T if p.lqr_Q is None else _diag(p.lqr_Q, 4, "controllers.lqr_Q")
        R = problem.Qu if p.lqr_R is None else np.array([[p.lqr_R]])
        try:
            K4 = lqr_gain(A, B, Q, R)
        except (np.linalg.LinAlgError, ValueError) as error:
            raise ConfigError("controllers.lqr_Q", f"the LQR Riccati equation has no stabilising solution "
                                                   f"({error}); make lqr_Q positive on the velocities") from None
        rho = np.abs(np.linalg.eigvals(sampled_closed_loop(A, B, K4, problem.dt))).max()
        if rho >= 1.0:
            raise ConfigError("horizon.dt", f"the LQR loop held over dt = {problem.dt:g} s is unstable "
                                            f"(spectral radius {rho:.4f}); reduce dt or raise lqr_R")
        # the mechanical states are components of z: K5 = [K4 on x1, x2, v1, v2; 0 on s]
        K = np.zeros((problem.model.n_inputs, problem.model.n_states))
        K[:, [problem.model.state_index(n) for n in ("x1", "x2", "v1", "v2")]] = K4
        return K

    def design(self, problem, cache=None):
        K = self.gain(problem)
        return _policy(problem, self.name, K=K, gain=K.ravel().tolist())


def _diag(value, n, key) -> np.ndarray:
    v = np.atleast_1d(np.asarray(value, dtype=float))
    if v.size == 1:
        v = np.full(n, v[0])
    if v.size != n:
        raise ConfigError(key, f"must be a scalar or {n} diagonal entries")
    return np.diag(v)


class OpenLoopOptimal(Controller):
    name, label = "optimal", "optimal open loop (paper)"

    def optimum(self, problem, cache=None):
        """The :class:`OptimizationResult`, computed once per problem and cache."""
        cache = {} if cache is None else cache
        key = ("optimum", id(problem))
        if key not in cache:
            p = self.params
            cache[key] = problem.solve(p.method, max_iter=p.max_iter, tol=p.tol)
        return cache[key]

    def design(self, problem, cache=None):
        result = self.optimum(problem, cache)
        return _policy(problem, self.name, u_ff=result.u, **_solver_info(result))


def _solver_info(result) -> dict:
    return {"method": result.method, "converged": bool(result.success), "iterations": result.iterations,
            "cost_optimal": result.cost, "message": result.message}


class Tracking(Controller):
    name, label = "tracking", "optimal + LQR tracking"

    def design(self, problem, cache=None):
        result = OpenLoopOptimal(self.params).optimum(problem, cache)
        K = LQR(self.params).gain(problem)
        return _policy(problem, self.name, u_ff=result.u, K=K, z_ref=result.trajectory.z[:-1],
                       **_solver_info(result))


#: name -> controller class.
CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (Passive, Skyhook, LQR, OpenLoopOptimal, Tracking)
}


def build_controllers(params: ControllerParams | None = None, names=None) -> list[Controller]:
    """The controllers named (default: ``params.names``), in that order."""
    params = params or ControllerParams()
    names = params.names if names is None else tuple(names)
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        raise ConfigError("--controllers", f"unknown controller {unknown[0]!r}; choose from {list(CONTROLLERS)}")
    return [CONTROLLERS[n](params) for n in names]


def design_all(controllers, problem, progress=None) -> list[Policy]:
    """Design every controller on ``problem``, sharing one cache; ``progress(name)`` before each."""
    cache: dict = {}
    policies = []
    for controller in controllers:
        if progress is not None:
            progress(controller)
        policies.append(controller.design(problem, cache))
    return policies
