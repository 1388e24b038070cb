"""Road profiles ``h(t)`` seen by a wheel, and their exact time derivatives ``hdot(t)``.

Every profile is a function of time (a vehicle speed turns a spatial profile into one).
All methods are vectorised over ``t``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .params import ConfigError

__all__ = ["RoadProfile", "HarmonicRoad", "FlatRoad"]


class RoadProfile(ABC):
    """A road elevation ``h(t)`` [m] and its rate ``hdot(t)`` [m/s]."""

    kind: str

    @abstractmethod
    def h(self, t: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def hdot(self, t: np.ndarray) -> np.ndarray: ...

    def describe(self) -> dict:
        """The profile's defining data, JSON-serialisable (stored with results)."""
        return {"kind": self.kind}


class FlatRoad(RoadProfile):
    """``h = 0``."""

    kind = "flat"

    def h(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))

    def hdot(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))


class HarmonicRoad(RoadProfile):
    """Sum of sines, ``h(t) = sum_i H_i sin(2 pi f_i t + phase_i)``: the paper's worst case.

    Parameters
    ----------
    amplitudes : sequence of float
        ``H_i`` [m].
    frequencies : sequence of float
        ``f_i`` [Hz].
    phases : sequence of float, optional
        ``phase_i`` [rad], zero by default.
    """

    kind = "harmonic"

    def __init__(self, amplitudes=(0.12, 0.03), frequencies=(1.0, 10.0), phases=None):
        self.amplitudes = np.asarray(amplitudes, dtype=float).ravel()
        self.frequencies = np.asarray(frequencies, dtype=float).ravel()
        self.phases = np.zeros_like(self.amplitudes) if phases is None else np.asarray(phases, dtype=float).ravel()
        if not (self.amplitudes.shape == self.frequencies.shape == self.phases.shape):
            raise ConfigError("road", "amplitudes, frequencies and phases must have the same length")

    def _arg(self, t):
        return 2 * np.pi * self.frequencies * np.asarray(t, dtype=float)[..., None] + self.phases

    def h(self, t):
        return np.sin(self._arg(t)) @ self.amplitudes

    def hdot(self, t):
        return np.cos(self._arg(t)) @ (2 * np.pi * self.frequencies * self.amplitudes)

    def describe(self):
        return {"kind": self.kind, "amplitudes": self.amplitudes.tolist(),
                "frequencies": self.frequencies.tolist(), "phases": self.phases.tolist()}
