"""The contract of a force element: one part of a suspension, acting between the body and a wheel.

An element sees its corner's deflection ``d`` (body minus wheel, extension positive), its rate
``dd`` and the corner's control input ``u``, and has internal states ``q`` of its own (the
Bouc-Wen ``s``; none for a linear spring). It exerts the force ``f`` in tension: ``-f`` on the
body, ``+f`` on the wheel (a compressed spring has ``f < 0``; the ideal actuator ``f = -u``).

Its compiled functions (:func:`ridecontrol.kernels.jit.njit`, scalar arguments, no allocation)
all take ``(d, dd, u, z, iq, p, ip)``: its states are ``z[iq:iq + len(state_names)]`` and its
packed parameters ``p[ip:ip + n_packed]``. They return

``force``
    ``f``;
``rates``
    the tuple of ``dq/dt`` (only with states);
``force_partials``
    ``(df/dd, df/ddd, df/du, df/dq_0, ...)``, the exact partial derivatives;
``rate_partials``
    the same for each state's rate, row after row (only with states);
``param_partials(..., full)``
    ``(df/dtheta, drate_0/dtheta, ...)`` for ``theta`` its parameters (:meth:`Element.parameter_names`), one
    block of ``len(parameters)`` per row (``full`` False: a costly last column may be skipped).

The derivative of ``sign()`` and of a kink is taken one-sided, as everywhere in ridecontrol.
Register a new element with :func:`register_element`; a suspension names it in
``[suspension] elements``, and the cars compile it in (:mod:`ridecontrol.elements.compile`).
"""

from __future__ import annotations

from dataclasses import asdict
from typing import ClassVar

import numpy as np

from ..kernels.jit import plain
from ..params import validated
from ..registry import Registry

__all__ = ["Element", "ELEMENTS", "register_element"]


class Element:
    """Base class of the force elements (see the module docstring).

    Subclasses set :attr:`name`, :attr:`Params` (a validated parameter dataclass whose fields,
    in order, are its parameters, :meth:`parameter_names`) and the compiled functions. ``Element(params)`` holds the
    values; :meth:`pack` gives them to the compiled functions.
    """

    name: ClassVar[str]
    Params: ClassVar[type]
    #: names of the internal states and their units
    state_names: ClassVar[tuple[str, ...]] = ()
    state_units: ClassVar[tuple[str, ...]] = ()
    #: unit of the corner's input when the element takes it (the actuator's force "N"); None: it does not
    input_unit: ClassVar[str | None] = None
    #: whether its states follow the deflection near rest, as a hysteresis does (``q = gain d``: the
    #: reduced linearisation for LQR replaces them); False keeps them as states (an actuator's lag)
    follows_deflection: ClassVar[bool] = True
    #: what the element's force is called among a model's outputs (one signal per corner), or None
    force_signal: ClassVar[str | None] = None
    force_label: ClassVar[str] = ""
    force = rates = force_partials = rate_partials = param_partials = None

    def __init__(self, params=None):
        self.params = params if params is not None else self.Params()

    @classmethod
    def from_values(cls, values: dict, key: str) -> "Element":
        """The element with parameters ``values`` (validated; errors name ``key.<field>``)."""
        return cls(validated(cls.Params, key, **values))

    def __repr__(self):
        return f"{type(self).__name__}({self.params!r})"

    def input_range(self) -> tuple[float, float]:
        """The values the corner's input can take when the element takes it (a force: any)."""
        return -np.inf, np.inf

    def command_window(self) -> float | None:
        """For an element whose first state follows the corner's input at a limited rate: the
        half-width ``h`` of the commands ``F - h <= u <= F + h`` that keep the rate within its limit
        (a plan keeps it as a box on the command around the state, so that it never asks for what
        the element cannot follow); None for the others."""
        return None

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """Its physical parameters, the columns of ``param_partials``: the fields of :attr:`Params`."""
        return tuple(cls.Params.__dataclass_fields__)

    @property
    def values(self) -> dict[str, float]:
        return asdict(self.params)

    def pack(self) -> tuple[float, ...]:
        """Packed parameters: :meth:`parameter_names` in order; an element may append derived coefficients."""
        return tuple(float(v) for v in self.values.values())

    @property
    def n_packed(self) -> int:
        return len(self.pack())

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def active(self) -> bool:
        """Whether the element acts at all (bump stops without a travel do not: they are left out)."""
        return True

    def state_gains(self) -> tuple[float, ...]:
        """Near rest each internal state follows the deflection, ``q_j = gain_j d`` (the linear
        equivalent that LQR designs on): ``drate_j/ddd`` at rest, for states that integrate the
        deflection rate, as a hysteresis does. Plain Python: a linear study runs no compiled code."""
        if not self.n_states:
            return ()
        rows = np.array(plain(self.rate_partials)(0.0, 0.0, 0.0, np.zeros(self.n_states), 0,
                                           np.array(self.pack()), 0)).reshape(self.n_states, -1)
        return tuple(float(g) for g in rows[:, 1])

    def linear_equivalent(self) -> tuple[float, float]:
        """``(stiffness, damping)`` of the element linearised at rest, its states on their gains [N/m, N s/m]."""
        fp = plain(self.force_partials)(0.0, 0.0, 0.0, np.zeros(max(self.n_states, 1)), 0, np.array(self.pack()), 0)
        stiffness = fp[0] + sum(fp[3 + j] * g for j, g in enumerate(self.state_gains()))
        return float(stiffness), float(fp[1])


#: ``[suspension] elements`` name -> element class.
ELEMENTS = Registry("force element", Element)


def register_element(cls):
    """Make ``cls`` a suspension element named ``cls.name`` (usable as a class decorator).

    It must set its ``Params`` and compiled ``force`` and ``force_partials`` and
    ``param_partials``, and ``rates`` and ``rate_partials`` when it has states.
    """
    needed = ["Params", "force", "force_partials", "param_partials"]
    if getattr(cls, "state_names", ()):
        needed += ["rates", "rate_partials"]
    missing = [name for name in needed if getattr(cls, name, None) is None]
    if missing:
        raise TypeError(f"element {getattr(cls, '__name__', cls)!r} does not set {missing}")
    if len(getattr(cls, "state_units", ())) != len(getattr(cls, "state_names", ())):
        raise TypeError(f"element {cls.__name__!r} needs one unit per state")
    return ELEMENTS.register(cls)
