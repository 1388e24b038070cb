"""Controllers to compare with the paper's open-loop optimum.

A :class:`Controller` designs a :class:`Policy` on a problem (the nominal model and road);
a policy runs a plant (``policy.run(plant) -> Trajectory``), possibly another problem on the
same grid (a perturbed plant). Two kinds of policy:

* :class:`AffinePolicy`, the affine saturated state feedback

      u_k = sat_{u_max}( u_ff_k - K_k (z_k - z_ref_k) )

  held over each step and run by one compiled kernel (:func:`ridecontrol.kernels.closed_loop`);
* :class:`SampledPolicy`, any policy that computes as it goes: every ``sample_steps`` steps
  it reads the plant's state and returns the force held until the next sample.

=========  ==========================================================================
passive    ``u = 0``
skyhook    ``u_c = -c_sky v_body,c``: a damper to the inertial sky above each corner
lqr        full-state feedback, infinite-horizon LQR of the model's linearisation
optimal    the paper: the adjoint-optimised open-loop force, ``K = 0``
tracking   the optimum as feedforward plus LQR feedback on the deviation from the
           optimal trajectory
mpc        receding-horizon control with road preview, re-planned every sample
           (:mod:`ridecontrol.controllers.mpc`)
=========  ==========================================================================

The LQR design model: linearised about equilibrium, each hysteresis state has an
uncontrollable eigenvalue at zero (``s - a d`` is conserved; docs/method.md, section 5), so no
Riccati solution exists for the full model. The design uses the stabilisable realisation of
:meth:`ridecontrol.models.Model.reduced_linearisation` (for the quarter-car the 4-state model on
``(x1, x2, v1, v2)`` with ``s = a d``: the Bouc-Wen spring becomes a linear spring of
stiffness ``k2 (alpha + (1 - alpha) a)``), and the gain on the hysteresis states is zero.
Its default weights are the cost's: ``R = Qu`` and ``Q = T' Qz T``, the state weight ``Qz``
seen on that subspace. The gain solves the continuous-time Riccati equation; the design
checks that the loop with the force held over each step ``dt`` is stable.

Register a new controller with :func:`register_controller`; it declares the model
capabilities it needs in ``requires`` (see :meth:`Controller.supports`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass as plain_dataclass, field
from typing import Annotated, ClassVar, Literal

import numpy as np
from typing import Any

from pydantic import Field, Strict, field_validator, model_validator
from pydantic.dataclasses import dataclass
from pydantic_core import ArgsKwargs

from ..errors import SimulationDiverged
from ..interrupts import raise_if_interrupted
from ..models.base import UnsupportedModel, require
from ..optimizers.base import DEFAULT_MAX_ITER, MaxIter, Method, SolverOptions, Tol, known_method
from ..params import STRICT, ConfigError, NonNegative, Positive, Seed
from ..registry import Registry
from ..results import Trajectory

__all__ = ["Policy", "AffinePolicy", "SampledPolicy", "Controller", "ControllerParams", "CONTROLLERS",
           "register_controller", "build_controllers", "design_all", "lqr_gain", "Passive", "Skyhook", "LQR",
           "OpenLoopOptimal", "Tracking", "UnsupportedModel", "SkyhookSettings", "LQRSettings", "MOVED_KEYS"]

#: Most Gauss-Newton iterations mpc may make per sample.
MAX_MPC_ITERATIONS = 1000

#: The controllers ``ridecontrol compare`` runs unless told otherwise.
DEFAULT_NAMES = ("passive", "skyhook", "lqr", "optimal", "tracking")


@dataclass(frozen=True, config=STRICT)
class SkyhookSettings:
    """``[controllers.skyhook]``."""

    gain: Positive = 2500.0
    """Skyhook damping c_sky of u_c = -c_sky times the body velocity above corner c (v2 for the quarter-car) [N s/m]."""


@dataclass(frozen=True, config=STRICT)
class LQRSettings:
    """``[controllers.lqr]``: the LQR design, also tracking's feedback."""

    Q: NonNegative | tuple[NonNegative, ...] | None = None
    """LQR state weight on the mechanical states (x1, x2, v1, v2 for the quarter-car): a scalar or the diagonal, each in 1/((its state's SI unit)**2 s) like Qz; when omitted, the cost's Qz seen on s = a d."""
    R: Positive | None = None
    """LQR input weight [1/(N**2 s)], like Qu; the cost's Qu when omitted."""


#: The flat keys of earlier versions and where each now lives, for the message that refuses them.
MOVED_KEYS = {"skyhook_gain": ("skyhook", "gain"), "lqr_Q": ("lqr", "Q"), "lqr_R": ("lqr", "R"),
              **{f"mpc_{key}": ("mpc", key) for key in ("horizon", "sample_time", "iterations", "terminal",
                                                         "fixed_horizon", "u_max")},
              **{key: ("mpc", key) for key in ("preview_delay", "preview_noise", "preview_noise_seed")}}


@dataclass(frozen=True, config=STRICT)
class ControllerParams:
    """Settings of the comparison controllers (configuration section ``[controllers]``).

    Each controller's own settings are a table of their own, owned by its class
    (:attr:`Controller.Settings`): ``[controllers.skyhook]``, ``[controllers.lqr]``,
    ``[controllers.mpc]``, and those of a registered controller. :meth:`of` gives them.
    """

    names: tuple[str, ...] = DEFAULT_NAMES
    """Controllers to run, by name: passive, skyhook, lqr, optimal, tracking, mpc."""
    method: Method = None
    """Optimiser of the open-loop optimum (optimal, tracking): gn, lbfgs, cg or steepest; gn when omitted."""
    max_iter: MaxIter = DEFAULT_MAX_ITER
    """Iteration limit of that optimiser."""
    tol: Tol = 1e-12
    """Relative-decrease stopping tolerance of that optimiser [-]."""
    state: Literal["true", "estimated"] = "true"
    """The state the feedback controllers (skyhook, lqr, tracking, mpc) read: "true" (the plant's, exactly) or "estimated" (the extended Kalman filter's of [estimator], from the signals of [sensors])."""
    settings: dict[str, Any] = Field(default_factory=dict, validate_default=True)
    """Controller name -> its settings (a table, or its Settings object); its defaults for one not given."""

    @model_validator(mode="before")
    @classmethod
    def _moved(cls, values):
        given = values.kwargs if isinstance(values, ArgsKwargs) else values
        for key in given or {}:
            if key in MOVED_KEYS:
                owner, name = MOVED_KEYS[key]
                raise ValueError(f"{key}: has moved to [controllers.{owner}] {name} (controllers.{owner}.{name})")
        return values

    @field_validator("settings")
    @classmethod
    def _settings(cls, settings):
        from ..params import validated

        out = {}
        for name, value in settings.items():
            if name not in CONTROLLERS:
                raise ValueError(f"unknown controller {name!r}; choose from {list(CONTROLLERS)}")
            owner = CONTROLLERS[name].Settings
            if owner is None:
                raise ValueError(f"controller {name!r} has no settings")
            out[name] = value if isinstance(value, owner) else validated(owner, f"controllers.{name}", **value)
        # every registered controller's settings, its defaults where none were given (so that equal
        # settings compare equal, written out or not)
        return {name: c.Settings() for name, c in CONTROLLERS.items() if c.Settings is not None} | out

    @classmethod
    def from_table(cls, key: str, table: dict) -> "ControllerParams":
        """From the ``[controllers]`` table: its sub-tables named after a controller are that controller's settings."""
        from ..params import validated

        table = dict(table)
        settings = {name: table.pop(name) for name in list(table) if name in CONTROLLERS and isinstance(table[name], dict)}
        for name, value in settings.items():
            owner = CONTROLLERS[name].Settings
            if owner is None:
                raise ConfigError(f"{key}.{name}", f"controller {name!r} takes no settings")
            settings[name] = validated(owner, f"{key}.{name}", **value)
        return validated(cls, key, **table, settings=settings)

    def subtables(self) -> dict:
        """Controller name -> its settings, for every registered controller that has settings."""
        return {name: self.of(name) for name, controller in CONTROLLERS.items() if controller.Settings is not None}

    def to_table(self) -> dict:
        """The ``[controllers]`` table, with every registered controller's settings as a sub-table."""
        from dataclasses import asdict

        table = {"names": list(self.names), "method": self.method, "max_iter": self.max_iter, "tol": self.tol,
                 "state": self.state}
        for name, settings in self.subtables().items():
            table[name] = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(settings).items()}
        return table

    def of(self, name: str):
        """The settings of controller ``name``: as configured, else its defaults."""
        owner = CONTROLLERS[name].Settings
        return self.settings.get(name) or owner()

    def with_settings(self, name: str, **values) -> "ControllerParams":
        """A copy with settings of controller ``name`` changed, e.g. ``with_settings("mpc", horizon=0.2)``."""
        from dataclasses import asdict, replace

        return replace(self, settings={**self.settings, name: {**asdict(self.of(name)), **values}})

    @property
    def solver(self) -> SolverOptions:
        """The optimiser settings as :class:`SolverOptions`."""
        return SolverOptions(method=self.method, max_iter=self.max_iter, tol=self.tol)

    @field_validator("method")
    @classmethod
    def _known_method(cls, method):
        return known_method(method)

    @field_validator("names")
    @classmethod
    def _known(cls, names):
        for name in names:
            if name not in CONTROLLERS:
                raise ValueError(f"unknown controller {name!r}; choose from {list(CONTROLLERS)}")
        if len(set(names)) != len(names) or not names:
            raise ValueError("must list at least one controller, each once")
        return names


class Policy(ABC):
    """What a controller designs: it runs a plant.

    Attributes
    ----------
    name : str, the controller that designed it
    info : dict, design details (e.g. the optimiser's iterations), JSON-serialisable
    """

    name: str
    info: dict

    @abstractmethod
    def run(self, plant) -> Trajectory:
        """The trajectory of ``plant`` (an :class:`OptimalControlProblem`) under this policy,
        with the force actually applied (saturated at the plant's ``u_max``)."""


@plain_dataclass(eq=False)
class AffinePolicy(Policy):
    """``u_k = sat(u_ff_k - K_k (z_k - z_ref_k))``, run by the compiled closed-loop kernel.

    Attributes
    ----------
    u_ff : shape (N, nu), feedforward [N]
    K : shape (1, nu, nz) or (N, nu, nz), feedback gain [N per state unit]
    z_ref : shape (N, nz), reference state
    """

    name: str
    u_ff: np.ndarray
    K: np.ndarray
    z_ref: np.ndarray
    info: dict = field(default_factory=dict)

    def run(self, plant) -> Trajectory:
        return plant.run_affine(self.u_ff, self.K, self.z_ref)


class SampledPolicy(Policy):
    """A policy that computes as it goes: every ``sample_steps`` steps it reads the state.

    Subclasses implement :meth:`act`; :meth:`run` integrates the plant sample by sample on
    its own grid (the same RK4 step as every other policy) with the force held in between.
    """

    sample_steps: int = 1

    def __init__(self, name: str, sample_steps: int = 1, info: dict | None = None):
        if isinstance(sample_steps, bool) or not isinstance(sample_steps, (int, np.integer)) or sample_steps < 1:
            raise ConfigError("sample_steps", f"must be an integer >= 1, got {sample_steps!r}")
        self.name, self.sample_steps, self.info = name, int(sample_steps), dict(info or {})

    def reset(self, plant) -> None:
        """Called once before a run (clear the state of an earlier run)."""

    @abstractmethod
    def act(self, k: int, t: float, z: np.ndarray) -> np.ndarray:
        """The force (nu,) to hold from step ``k`` (time ``t``, state ``z``) to the next sample."""

    def run(self, plant) -> Trajectory:
        from ..kernels.rk4 import forward
        from ..kernels.types import RHS_SIGNATURE, addressed

        n, nu, nz = plant.n_steps, plant.model.n_inputs, plant.model.n_states
        u_min, u_max = plant.u_box
        Z = np.empty((n + 1, nz))
        U = np.empty((n, nu))
        Z[0] = plant.z0
        piece, no_stages = np.empty((self.sample_steps + 1, nz)), np.empty((0, 3, nz))  # one sample's states
        rhs, p, W = addressed(plant.model.rhs, RHS_SIGNATURE), plant.model.p, plant.W
        self.reset(plant)
        for k in range(0, n, self.sample_steps):
            m = min(self.sample_steps, n - k)
            u = np.clip(np.broadcast_to(np.asarray(self.act(k, float(plant.t[k]), Z[k].copy()), dtype=float),
                                        (nu,)), u_min, u_max)
            U[k:k + m] = u
            # the plant's own RK4 steps over the sample, called directly: a window problem per
            # sample cost more than the steps
            failed = forward(rhs, Z[k].copy(), U[k:k + m], W[2 * k:2 * (k + m) + 1], p, plant.dt, piece[:m + 1],
                             no_stages)
            if failed >= 0:
                raise SimulationDiverged(float(plant.t[k + failed + 1]))
            Z[k + 1:k + m + 1] = piece[1:m + 1]
        return Trajectory(plant.model, plant.t, Z, U, plant.W[::2])


def _policy(problem, name, u_ff=None, K=None, z_ref=None, **info) -> AffinePolicy:
    n, nu, nz = problem.n_steps, problem.model.n_inputs, problem.model.n_states
    return AffinePolicy(
        name=name,
        u_ff=np.zeros((n, nu)) if u_ff is None else np.ascontiguousarray(u_ff, dtype=float),
        K=np.zeros((1, nu, nz)) if K is None else np.ascontiguousarray(K, dtype=float).reshape(-1, nu, nz),
        z_ref=np.zeros((n, nz)) if z_ref is None else np.ascontiguousarray(z_ref, dtype=float),
        info=info,
    )


class Controller(ABC):
    """A controller design: ``design(problem) -> Policy``.

    ``requires`` lists the model capabilities the design needs (see
    :meth:`ridecontrol.models.Model.offers`). ``cache`` (a dict shared by the controllers of
    one comparison) lets a design reuse another's work, e.g. tracking the optimum computed once.
    """

    name: ClassVar[str]
    label: ClassVar[str]
    requires: ClassVar[tuple[str, ...]] = ()
    #: its settings (a validated dataclass, ``[controllers.<name>]``), or None
    Settings: ClassVar[type | None] = None

    def __init__(self, params: ControllerParams | None = None):
        self.params = params or ControllerParams()

    @property
    def settings(self):
        """This controller's settings (:meth:`ControllerParams.of`)."""
        return self.params.of(self.name)

    @classmethod
    def supports(cls, model) -> bool:
        """Whether the model declares what this controller needs."""
        return not model.missing(cls.requires)

    @classmethod
    def check_supported(cls, model) -> None:
        """Raise :class:`UnsupportedModel` unless :meth:`supports`."""
        require(model, cls.requires, f"controller {cls.name!r}")

    def check(self, problem) -> None:
        """Raise :class:`ConfigError` for settings that cannot work on ``problem``, without the work of
        :meth:`design`: a study checks every controller before it designs the first. None by default."""

    @abstractmethod
    def design(self, problem, cache: dict | None = None) -> Policy:
        """The policy for ``problem`` (its model, road, horizon and weights)."""


class Passive(Controller):
    name, label = "passive", "passive (u = 0)"

    def design(self, problem, cache=None):
        return _policy(problem, self.name)


class Skyhook(Controller):
    name, label = "skyhook", "skyhook"
    requires = ("corners",)
    Settings = SkyhookSettings

    def design(self, problem, cache=None):
        self.check_supported(problem.model)
        gain = self.settings.gain
        K = gain * problem.model.body_velocity_matrix()
        return _policy(problem, self.name, K=K, skyhook_gain=gain)


def lqr_gain(A, B, Q, R) -> np.ndarray:
    """``K = R^-1 B' P`` with ``P`` the stabilising solution of the continuous-time ARE."""
    import scipy.linalg  # on first use: it costs most of a command's start-up

    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def sampled_closed_loop(A, B, K, dt) -> np.ndarray:
    """The one-step map ``e^{A dt} - int_0^dt e^{A s} ds B K`` of the loop with the force held over each step."""
    import scipy.linalg

    n, m = B.shape
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
    return M[:n, :n] - M[:n, n:] @ K


class LQR(Controller):
    name, label = "lqr", "LQR"
    requires = ("linearisation",)
    Settings = LQRSettings

    def gain(self, problem) -> np.ndarray:
        """The full-state gain, shape (nu, nz), zero on the hysteresis states."""
        self.check_supported(problem.model)
        model = problem.model
        A, B, T = model.reduced_linearisation()
        p = self.params.of("lqr")  # tracking's feedback is this LQR too
        Q = T.T @ problem.Qz @ T if p.Q is None else _diag(p.Q, A.shape[0], "controllers.lqr.Q")
        R = problem.Qu if p.R is None else p.R * np.eye(model.n_inputs)
        try:
            Kq = lqr_gain(A, B, Q, R)
        except (np.linalg.LinAlgError, ValueError) as error:
            raise ConfigError("controllers.lqr.Q", f"the LQR Riccati equation has no stabilising solution "
                                                   f"({error}); make Q positive on the velocities") from None
        rho = np.abs(np.linalg.eigvals(sampled_closed_loop(A, B, Kq, problem.dt))).max()
        if rho >= 1.0:
            raise ConfigError("horizon.dt", f"the LQR loop held over dt = {problem.dt:g} s is unstable "
                                            f"(spectral radius {rho:.4f}); reduce dt or raise [controllers.lqr] R")
        # the mechanical states are components of z: K = [Kq on them; 0 on the hysteresis states]
        K = np.zeros((model.n_inputs, model.n_states))
        K[:, [model.state_index(n) for n in model.mechanical_states]] = Kq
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
    name, label = "optimal", "optimal open loop"

    def optimum(self, problem, cache=None):
        """The :class:`OptimizationResult`, computed once per problem and cache."""
        cache = {} if cache is None else cache
        key = ("optimum", id(problem))
        if key not in cache:
            p = self.params
            result = problem.solve(options=p.solver)
            raise_if_interrupted(result, f"designing {self.label}")  # never a design that did not converge
            cache[key] = result
        return cache[key]

    def design(self, problem, cache=None):
        result = self.optimum(problem, cache)
        return _policy(problem, self.name, u_ff=result.u, **_solver_info(result))


def _solver_info(result) -> dict:
    return {"method": result.method, "converged": bool(result.success), "iterations": result.iterations,
            "cost_optimal": result.cost, "message": result.message}


class Tracking(Controller):
    name, label = "tracking", "optimal + LQR tracking"
    requires = LQR.requires

    def design(self, problem, cache=None):
        result = OpenLoopOptimal(self.params).optimum(problem, cache)
        K = LQR(self.params).gain(problem)
        return _policy(problem, self.name, u_ff=result.u, K=K, z_ref=result.trajectory.z[:-1],
                       **_solver_info(result))


#: name -> controller class.
CONTROLLERS = Registry("controller", Controller)
#: Make a controller class available by its ``name`` in ``[controllers] names`` and ``--controllers``.
register_controller = CONTROLLERS.register


for _cls in (Passive, Skyhook, LQR, OpenLoopOptimal, Tracking):
    register_controller(_cls)


def build_controllers(params: ControllerParams | None = None, names=None, model=None) -> list[Controller]:
    """The controllers named (default: ``params.names``), in that order.

    With ``model``, each is checked to support it (:class:`UnsupportedModel` otherwise), so
    that a study fails before it computes anything.
    """
    params = params or ControllerParams()
    names = params.names if names is None else tuple(names)
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        raise ConfigError("controllers.names", f"unknown controller {unknown[0]!r}; choose from {list(CONTROLLERS)}")
    controllers = [CONTROLLERS[n](params) for n in names]
    if model is not None:
        for controller in controllers:
            controller.check_supported(model)
    return controllers


def design_all(controllers, problem, progress=None) -> list[Policy]:
    """Design every controller on ``problem``, sharing one cache; ``progress(name)`` before each. Every
    controller's settings are checked (:meth:`Controller.check`) before the first design."""
    for controller in controllers:
        controller.check(problem)
    cache: dict = {}
    policies = []
    for controller in controllers:
        if progress is not None:
            progress(controller)
        policies.append(controller.design(problem, cache))
    return policies
