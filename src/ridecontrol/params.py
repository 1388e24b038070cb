"""Validated, frozen parameter objects.

Every physical number the library uses lives in one of these dataclasses. They are
validated when constructed (pydantic): a wrong type, a non-finite number or a value that
breaks a physical rule raises :class:`ConfigError` naming the field and the rule.
Defaults are the data of Guida and Pappalardo (2013), Table 1.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import ConfigDict, Field, Strict, ValidationError, model_validator
from pydantic.dataclasses import dataclass

from .errors import ConfigError

__all__ = [
    "ConfigError",
    "Seed",
    "Iterations",
    "STRICT",
    "Real",
    "Positive",
    "NonNegative",
    "QuarterCarParams",
    "BoucWenParams",
    "Horizon",
    "Weights",
    "ObjectiveParams",
    "Analysis",
    "Actuator",
    "input_box",
    "unbounded_box",
    "validated",
]

#: A finite real number given as a number (never a string or a bool).
Real = Annotated[float, Strict()]
Positive = Annotated[Real, Field(gt=0)]
NonNegative = Annotated[Real, Field(ge=0)]

#: Bounds of the integer settings: every integer a user sets has a lower and an upper bound, so that
#: no value overflows a compiled kernel's 64-bit integers or asks for an endless loop.
from .guards import MAX_SEED  # noqa: E402  (light, for the command line's checks)
MAX_ITERATIONS = 10**6

#: A seed of a random generator, 0 to :data:`MAX_SEED`.
Seed = Annotated[int, Strict(), Field(ge=0, le=MAX_SEED)]
#: An iteration limit, 1 to :data:`MAX_ITERATIONS`.
Iterations = Annotated[int, Strict(), Field(ge=1, le=MAX_ITERATIONS)]

#: Largest number of time steps of a horizon (the adjoint stores ~30 floats per step).
MAX_STEPS = 10**8

STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, use_attribute_docstrings=True)




def _explain(error: ValidationError, prefix: str = "", cls=None) -> ConfigError:
    from .guards import key_text

    first = error.errors()[0]
    # keep field names and list indices; drop pydantic's union-member tags
    loc = ".".join(str(part) for part in first["loc"] if isinstance(part, int) or part.isidentifier())
    key = ".".join(part for part in (prefix, loc) if part)
    msg = first["msg"].removeprefix("Value error, ")
    if first["type"] == "unexpected_keyword_argument":
        # the key as written (it need not be an identifier), and the keys there are
        key = ".".join(part for part in (prefix, key_text(first["loc"][-1]) if first["loc"] else "") if part)
        known = list(getattr(cls, "__dataclass_fields__", {}))
        msg = f"unknown key; the keys are {known}" if known else "unknown key; this table takes no keys"
    elif not loc and ": " in msg and msg.split(": ", 1)[0].isidentifier():
        # a cross-field rule names its field as "field: rule"
        field_name, msg = msg.split(": ", 1)
        key = ".".join(part for part in (prefix, field_name) if part)
    if msg[1:2].islower():  # "Input should be ..." -> "input should be ...", "T/dt ..." stays
        msg = msg[0].lower() + msg[1:]
    return ConfigError(key, msg)


def validated(cls, prefix: str = "", /, **values):
    """Construct ``cls(**values)``, turning a validation failure into :class:`ConfigError`.

    ``prefix`` is prepended to the field name in the error (the TOML section).
    """
    try:
        return cls(**values)
    except ValidationError as error:
        raise _explain(error, prefix, cls) from None
    except TypeError as error:  # a positional or missing argument
        raise ConfigError(prefix, str(error)) from None


@dataclass(frozen=True, config=STRICT)
class QuarterCarParams:
    """Masses, tyre and suspension of the quarter-car (docs/method.md, section 1)."""

    m1: Positive = 40.0
    """Unsprung mass (wheel, axle) [kg]."""
    m2: Positive = 300.0
    """Sprung mass, a quarter of the body [kg]."""
    k1: Positive = 140000.0
    """Tyre stiffness [N/m]."""
    k2: Positive = 12000.0
    """Suspension (Bouc-Wen) stiffness [N/m]."""
    r1: NonNegative = 80.0
    """Tyre damping [N s/m]."""
    r2: NonNegative = 800.0
    """Suspension damping [N s/m]."""
    tyre: Literal["linear", "unilateral"] = "linear"
    """Tyre model: "linear" (the paper's: it pulls on the road when unloaded) or "unilateral" (the total tyre force, static load included, cannot pull: the wheel leaves the road and lands again)."""
    bump_stop_travel: Positive | None = None
    """Suspension travel |x2 - x1| beyond which the bump stops act [m]; no bump stops when omitted."""
    bump_stop_stiffness: Positive = 200000.0
    """Stiffness of the bump stops beyond their travel [N/m]."""


@dataclass(frozen=True, config=STRICT)
class BoucWenParams:
    """Bouc-Wen hysteretic spring: ``ds/dt = (a - (beta*sign(s*dd) + gamma)*|s|**p) * dd``."""

    alpha: Annotated[Real, Field(ge=0, le=1)] = 0.5
    """Post-yield to pre-yield stiffness ratio [-]; 1 makes the spring linear."""
    a: Real = 1.0
    """Bouc-Wen parameter A [-]."""
    beta: Real = 500.0
    """Bouc-Wen parameter beta [1/m**p]."""
    gamma: Real = 100.0
    """Bouc-Wen parameter gamma [1/m**p]."""
    p: Annotated[Real, Field(ge=1)] = 2.5
    """Bouc-Wen exponent [-], >= 1 (below 1 the hysteresis law is not Lipschitz at s = 0)."""


@dataclass(frozen=True, config=STRICT)
class Horizon:
    """Time grid ``t_k = k*dt``, ``k = 0..N``, ``N = T/dt`` (a whole number)."""

    T: Positive = 5.0
    """Time span [s]."""
    dt: Positive = 0.001
    """Time step [s]."""

    @model_validator(mode="after")
    def _whole_number_of_steps(self):
        ratio = self.T / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * max(ratio, 1.0) or round(ratio) < 1:
            raise ValueError(f"dt: T/dt = {ratio:g} must be a whole number >= 1 (T = {self.T}, dt = {self.dt})")
        if ratio > MAX_STEPS:
            raise ValueError(f"dt: T/dt = {ratio:g} steps is more than the {MAX_STEPS:.0e} this library allows")
        return self

    @property
    def n_steps(self) -> int:
        """Number of steps ``N``."""
        return int(round(self.T / self.dt))

    @property
    def t(self) -> np.ndarray:
        """Grid times, shape (N+1,) [s]."""
        return self.dt * np.arange(self.n_steps + 1)


def _as_weight(value, n: int, name: str) -> np.ndarray:
    """A weight given as a scalar (times the identity) or its diagonal, as an (n, n) matrix."""
    diagonal = np.broadcast_to(np.asarray(value, dtype=float), (n,)) if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float)
    if diagonal.shape != (n,):
        raise ConfigError(f"weights.{name}", f"must be a scalar or {n} diagonal entries, got {diagonal.size}")
    if np.any(diagonal < 0):
        raise ConfigError(f"weights.{name}", "must be positive semi-definite (no negative entry)")
    return np.diag(diagonal)


@dataclass(frozen=True, config=STRICT)
class Weights:
    """Cost weights of ``J = 1/2 z(T)' QT z(T) + 1/2 int (z' Qz z + u' Qu u) dt``.

    Each weight is a scalar (meaning that multiple of the identity) or a list of
    diagonal entries. Use :meth:`matrices` for the full arrays of a given model.
    """

    QT: Real | tuple[NonNegative, ...] = 1e4
    """Final-state weight: a scalar (times the identity) or the diagonal, each in 1/(its state's SI unit)**2 (1/m**2, 1/(m/s)**2)."""
    Qz: Real | tuple[NonNegative, ...] = 1e4
    """State weight: a scalar (times the identity) or the diagonal, each in 1/((its state's SI unit)**2 s), per second of horizon."""
    Qu: Annotated[Real, Field(gt=0)] | tuple[Positive, ...] = 1e-4
    """Input weight [1/(N**2 s)], > 0 so that the problem is well posed."""

    def matrices(self, n_states: int, n_inputs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(QT, Qz, Qu)`` as arrays of shapes (nz, nz), (nz, nz), (nu, nu)."""
        QT = _as_weight(self.QT, n_states, "QT")
        Qz = _as_weight(self.Qz, n_states, "Qz")
        Qu = _as_weight(self.Qu, n_inputs, "Qu")
        if np.any(np.diag(Qu) <= 0):
            raise ConfigError("weights.Qu", "must be positive definite (every entry > 0)")
        return QT, Qz, Qu


#: A weight of the objective: one value for every corner, or one per corner.
CornerWeight = NonNegative | tuple[NonNegative, ...]


@dataclass(frozen=True, config=STRICT)
class ObjectiveParams:
    """Output terms added to the cost of ``[weights]``: ``1/2 int sum_c q (y_c)**2 dt`` each.

    Every weight is per second of horizon, in ``1/(unit**2 s)`` of its output (SI units): one
    number for every corner, or a list with one per corner (half-car: front, rear). All zero (the default) leaves the
    paper's cost. For a comfort objective, set ``[weights] Qz = 0`` and ``QT = 0`` and weight
    ``wk_body_acceleration``, ``travel_excess`` and ``tyre_load`` here.
    """

    body_acceleration: CornerWeight = 0.0
    """Weight of the body's vertical acceleration above each corner [1/((m/s**2)**2 s)]; a number or one per corner."""
    wk_body_acceleration: CornerWeight = 0.0
    """Weight of that acceleration weighted by ISO 2631-1 Wk, the filter of the ride metrics [1/((m/s**2)**2 s)]."""
    travel: CornerWeight = 0.0
    """Weight of the suspension travel (deflection) [1/(m**2 s)]."""
    travel_max: Positive | None = None
    """Soft travel limit [m]: the term ``travel_excess`` weights the travel beyond it; none when omitted."""
    travel_excess: CornerWeight = 1e8
    """Weight of the travel beyond ``travel_max``, ``(|d| - travel_max)**2`` where ``|d| > travel_max`` [1/(m**2 s)]."""
    tyre_load: CornerWeight = 0.0
    """Weight of the dynamic tyre load, the linear tyre's force beyond the static load (the linear tyre's expression also with a unilateral tyre, where it keeps falling in flight) [1/(N**2 s)]; a number or one per corner."""
    force: CornerWeight = 0.0
    """Weight of the actuator force, added to ``[weights] Qu`` [1/(N**2 s)]."""
    power: CornerWeight = 0.0
    """Weight of the actuator power, force times deflection rate [1/(W**2 s)]."""
    other_terms: dict[str, CornerWeight] | None = None
    """Weights of output terms registered with ridecontrol.costs.register_objective_term, by term name ([objective.other_terms]); none when omitted."""

    #: The per-corner weights (a number, or a list of one per corner); ``travel_excess`` acts with ``travel_max``.
    CORNER_WEIGHTS: ClassVar[tuple[str, ...]] = ("body_acceleration", "wk_body_acceleration", "travel",
                                                 "travel_excess", "tyre_load", "force", "power")

    @property
    def terms(self) -> dict[str, float | tuple[float, ...]]:
        """The output terms that are on: name -> weight (``travel_excess`` only with ``travel_max``)."""
        weights = self.weights()
        return {name: w for name, w in weights.items() if np.any(np.asarray(w) > 0)
                and (name != "travel_excess" or self.travel_max is not None)}

    def weights(self) -> dict[str, float | tuple[float, ...]]:
        """Every term's weight, on or off, by name: the built-in ones (``travel_excess`` last), then
        :attr:`other_terms`."""
        names = sorted(self.CORNER_WEIGHTS, key=lambda name: name == "travel_excess")
        return {name: getattr(self, name) for name in names} | (self.other_terms or {})

    def check_corners(self, n_corners: int) -> None:
        """Refuse a per-corner list of any weight, on or off, that has not one entry per corner."""
        for name, weight in self.weights().items():
            if isinstance(weight, tuple):
                self.corner_weights(name, n_corners)

    def corner_weights(self, name: str, n_corners: int) -> np.ndarray:
        """The weight ``name`` for each of ``n_corners`` corners, shape (n_corners,)."""
        value = np.asarray(self.weights()[name], dtype=float)
        if value.ndim == 0:
            return np.full(n_corners, float(value))
        if value.shape != (n_corners,):
            key = name if name in self.CORNER_WEIGHTS else f"other_terms.{name}"
            raise ConfigError(f"objective.{key}", f"must be a number or a list of {n_corners} "
                                                   f"(one per corner), got a list of {value.size}"
                                                   + ("" if n_corners == 1 else " (half-car: front, rear)"))
        return value


@dataclass(frozen=True, config=STRICT)
class Analysis:
    """Post-processing settings."""

    t_ss: NonNegative | None = None
    """Start of the steady state for amplitudes [s]; T/2 when omitted."""
    travel_limit: Positive = 0.1
    """Suspension travel beyond which a run is warned about (a passenger car's bump stops) [m]."""
    metrics_from: NonNegative = 0.0
    """Ride metrics and figures are taken over t >= metrics_from, to leave start-up transients out (CLI --from) [s]; < T."""


@dataclass(frozen=True, config=STRICT)
class Actuator:
    """Actuator limits."""

    u_max: Positive | None = None
    """Force limit |u| <= u_max [N]; unbounded when omitted."""


def input_box(model, u_max=None) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(u_min, u_max)``: the actuator's limit ``|u| <= u_max`` within ``model.input_range``;
    ``(None, None)`` where neither bounds the inputs."""
    lower, upper = model.input_range
    if u_max is not None:
        u_max = np.broadcast_to(np.asarray(u_max, dtype=float), (model.n_inputs,))
        if not np.all(np.isfinite(u_max) & (u_max > 0)):
            raise ConfigError("actuator.u_max", "must be finite and > 0")
        lower, upper = np.maximum(lower, -u_max), np.minimum(upper, u_max)
    finite = np.isfinite(lower) & np.isfinite(upper)
    if not finite.any():
        return None, None
    if not finite.all():
        raise ConfigError("actuator.u_max", f"must bound every input: {model.input_names} range over "
                                            f"[{lower.tolist()}, {upper.tolist()}]")
    return lower, upper


def unbounded_box(nu: int) -> np.ndarray:
    """The kernels' ``u_box`` of ``nu`` unbounded inputs."""
    return np.stack([np.full(nu, -np.inf), np.full(nu, np.inf)])
