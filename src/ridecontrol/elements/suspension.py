"""A corner's suspension: force elements in parallel between the body and a wheel, and its settings."""

from __future__ import annotations

import numpy as np
from pydantic import field_validator, model_validator
from pydantic.dataclasses import dataclass

from ..errors import ConfigError
from ..params import STRICT
from .base import ELEMENTS, Element

__all__ = ["Suspension", "SuspensionParams"]


@dataclass(frozen=True, config=STRICT)
class SuspensionParams:
    """Which force elements make each corner's suspension (``[suspension]``)."""

    elements: tuple[str, ...] | None = None
    """Force elements in parallel between body and wheel, by name (ridecontrol.elements: bouc_wen, linear_spring, linear_damper, bump_stop, actuator, lagged_actuator, or one a user registered); the car's default, the paper's (bouc_wen, linear_damper, bump_stop, actuator), when omitted."""
    parameters: dict[str, dict[str, float | None]] | None = None
    """Parameters of elements the car does not set from its own sections, by element name ([suspension.parameters.<element>]); the element's defaults when omitted."""

    @field_validator("elements")
    @classmethod
    def _known(cls, names):
        if names is not None:
            unknown = [n for n in names if n not in ELEMENTS]
            if unknown:
                raise ValueError(f"unknown element {unknown[0]!r}; the elements are {sorted(ELEMENTS)}")
            if len(set(names)) != len(names):
                raise ValueError(f"names an element twice: {list(names)}")
        return names

    @model_validator(mode="after")
    def _parameters_of_named_elements(self):
        for name in self.parameters or {}:
            if self.elements is None or name not in self.elements:
                raise ValueError(f"parameters: {name!r} is not among the suspension's elements {self.elements}")
        return self


class Suspension:
    """The elements of one corner (those that act), with their states and packed parameters in order."""

    def __init__(self, elements: list[Element]):
        self.elements = tuple(e for e in elements if e.active())
        takers = [e.name for e in self.elements if e.input_unit is not None]
        if len(takers) != 1:
            raise ConfigError("suspension.elements", f"must hold exactly one element that takes the corner's "
                                                     f"input (an actuator), got {takers or 'none'}")
        names = [s for e in self.elements for s in e.state_names]
        if len(set(names)) != len(names):
            raise ConfigError("suspension.elements", f"two elements have a state of the same name: {names}")

    def __repr__(self):
        return f"Suspension({list(self.elements)!r})"

    @property
    def kinds(self) -> tuple[type, ...]:
        return tuple(type(e) for e in self.elements)

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s for e in self.elements for s in e.state_names)

    @property
    def state_units(self) -> tuple[str, ...]:
        return tuple(s for e in self.elements for s in e.state_units)

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def input_unit(self) -> str:
        return next(e.input_unit for e in self.elements if e.input_unit is not None)

    def input_range(self) -> tuple[float, float]:
        return next(e.input_range() for e in self.elements if e.input_unit is not None)

    def pack(self) -> np.ndarray:
        return np.array([v for e in self.elements for v in e.pack()], dtype=float)

    def command_window(self) -> tuple[int, float] | None:
        """``(index in the suspension's states, h)`` of the element with a command window
        (:meth:`Element.command_window`), or None."""
        at = 0
        for e in self.elements:
            h = e.command_window()
            if h is not None:
                return at, h
            at += e.n_states
        return None

    def following_states(self) -> tuple[int, ...]:
        """Indices in the suspension's states of those that follow the deflection near rest (hysteresis)."""
        at, out = 0, []
        for e in self.elements:
            if e.follows_deflection:
                out += range(at, at + e.n_states)
            at += e.n_states
        return tuple(out)

    def state_gains(self) -> dict[int, float]:
        """Index in the suspension's states -> gain on the deflection near rest, for the states that
        follow it (:meth:`Element.state_gains`)."""
        gains, at = {}, 0
        for e in self.elements:
            if e.follows_deflection:
                gains |= {at + j: g for j, g in enumerate(e.state_gains())}
            at += e.n_states
        return gains

    def linear_equivalent(self) -> tuple[float, float]:
        """``(stiffness, damping)`` of the whole suspension linearised at rest."""
        parts = [e.linear_equivalent() for e in self.elements if e.follows_deflection]
        return sum(k for k, _ in parts), sum(c for _, c in parts)

    def signals(self) -> tuple[tuple[str, str], ...]:
        """``(output name, words)`` of the element forces a car reports."""
        return tuple((e.force_signal, e.force_label) for e in self.elements if e.force_signal)
