"""Road profiles ``h(t)`` seen by a wheel, and their exact time derivatives ``hdot(t)``.

Every profile is a function of time (a vehicle speed turns a spatial profile into one),
vectorised over ``t``. Profiles are frozen, validated dataclasses; :data:`ROADS` maps the
``kind`` used in configuration files to the class.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator
from pydantic.dataclasses import dataclass

from .params import STRICT, Positive, Real

__all__ = ["RoadProfile", "HarmonicRoad", "FlatRoad", "ROADS"]


class RoadProfile:
    """A road elevation ``h(t)`` [m] and its rate ``hdot(t)`` [m/s]."""

    kind: ClassVar[str]

    def h(self, t):
        raise NotImplementedError

    def hdot(self, t):
        raise NotImplementedError

    def describe(self) -> dict:
        """The profile's defining data, JSON-serialisable (stored with results)."""
        return {"kind": self.kind, **{k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}}


@dataclass(frozen=True, config=STRICT)
class FlatRoad(RoadProfile):
    """``h = 0``."""

    kind: ClassVar[str] = "flat"

    def h(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))

    def hdot(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))


@dataclass(frozen=True, config=STRICT)
class HarmonicRoad(RoadProfile):
    """Sum of sines, ``h(t) = sum_i H_i sin(2 pi f_i t + phase_i)``: the paper's worst case."""

    kind: ClassVar[str] = "harmonic"

    amplitudes: tuple[Real, ...] = (0.12, 0.03)
    """Amplitudes H_i [m]."""
    frequencies: tuple[Positive, ...] = (1.0, 10.0)
    """Frequencies f_i [Hz]."""
    phases: tuple[Real, ...] | None = Field(default=None)
    """Phases [rad]; zero when omitted."""

    @model_validator(mode="after")
    def _same_lengths(self):
        n = len(self.amplitudes)
        if len(self.frequencies) != n or (self.phases is not None and len(self.phases) != n):
            raise ValueError("amplitudes, frequencies and phases must have the same length")
        return self

    def _arg(self, t):
        phases = np.zeros(len(self.amplitudes)) if self.phases is None else np.asarray(self.phases)
        return 2 * np.pi * np.asarray(self.frequencies) * np.asarray(t, dtype=float)[..., None] + phases

    def h(self, t):
        return np.sin(self._arg(t)) @ np.asarray(self.amplitudes)

    def hdot(self, t):
        return np.cos(self._arg(t)) @ (2 * np.pi * np.asarray(self.frequencies) * np.asarray(self.amplitudes))


#: Configuration ``[road] kind`` -> profile class.
ROADS: dict[str, type[RoadProfile]] = {cls.kind: cls for cls in (HarmonicRoad, FlatRoad)}
