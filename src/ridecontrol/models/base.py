"""The interface every dynamical model offers to the kernels and the analysis.

A model is a Python object holding its parameters, plus two compiled functions that the
numba kernels call through first-class function pointers (so one compiled sweep serves
every model, and numba's on-disk cache keeps it between processes):

``rhs(z, u, w, p, out)``
    writes ``dz/dt`` into ``out``.
``jac(z, u, w, p, dfdz, dfdu)``
    writes the Jacobians ``df/dz`` (nz, nz) and ``df/du`` (nz, nu).
``vjp(z, u, w, p, lam, zbar, ubar)`` (optional, for speed)
    writes the Jacobian-transpose products ``zbar = (df/dz)' lam`` (nz,) and
    ``ubar = (df/du)' lam`` (nu,). A model that supplies it gets the faster reverse
    sweep :func:`ridecontrol.kernels.adjoint_vjp`; it must agree with ``jac``.

``z`` is the state, ``u`` the control, ``w`` the road inputs at that instant (for the
quarter-car ``(h, hdot)``), ``p`` the model's parameters packed into a float array.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numba import types

__all__ = ["Model", "RHS_SIGNATURE", "JAC_SIGNATURE", "VJP_SIGNATURE", "RHS_TYPE", "JAC_TYPE", "VJP_TYPE",
           "Mode"]

_vec = types.float64[::1]
_mat = types.float64[:, ::1]

RHS_SIGNATURE = types.void(_vec, _vec, _vec, _vec, _vec)
JAC_SIGNATURE = types.void(_vec, _vec, _vec, _vec, _mat, _mat)
VJP_SIGNATURE = types.void(_vec, _vec, _vec, _vec, _vec, _vec, _vec)
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
JAC_TYPE = types.FunctionType(JAC_SIGNATURE)
VJP_TYPE = types.FunctionType(VJP_SIGNATURE)


@dataclass(frozen=True)
class Mode:
    """A vibration mode of a linearised model."""

    frequency_hz: float
    """Undamped natural frequency [Hz]."""
    damping_ratio: float
    """Damping ratio [-]."""


class Model(ABC):
    """Base class of the dynamical models.

    Subclasses set the class attributes below and the compiled ``rhs`` and ``jac``
    (decorated with ``numba.njit(RHS_SIGNATURE)`` / ``numba.njit(JAC_SIGNATURE)`` and
    stored with ``staticmethod`` so that ``self.rhs`` is the compiled function itself).
    ``vjp`` (``numba.njit(VJP_SIGNATURE)``) is optional: ``None`` makes the adjoint
    sweep form the dense Jacobians with ``jac``.
    """

    name: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    road_input_names: tuple[str, ...]
    #: configuration section name -> parameter class; ``__init__`` takes them by name
    sections: dict[str, type] = {}
    #: suffixes of the per-corner outputs ``deflection``, ``deflection_rate`` and ``tyre_load``,
    #: one corner per input (the actuator acting across that corner's suspension)
    corners: tuple[str, ...] = ("",)
    default_initial_state: tuple[float, ...]
    #: signals ``response_figure`` draws, one panel each; a tuple of names shares a panel
    plot_signals: tuple = ("h", "x1", "x2")
    #: units of the signals that are not states (inputs, road inputs, outputs), for labels
    signal_units: dict[str, str] = {}
    rhs = None
    jac = None
    vjp = None

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    @abstractmethod
    def p(self) -> np.ndarray:
        """Parameters packed for the compiled functions, float64 array."""

    @abstractmethod
    def road_inputs(self, road, t: np.ndarray) -> np.ndarray:
        """Road inputs ``w`` at times ``t``, shape (len(t), len(road_input_names))."""

    @abstractmethod
    def outputs(self, z: np.ndarray, u: np.ndarray, w: np.ndarray) -> dict[str, np.ndarray]:
        """Derived signals (forces, deflections, accelerations) along a trajectory."""

    @property
    def static_tyre_loads(self) -> tuple[float, ...]:
        """Tyre load of each corner at rest [N] (for ride metrics); models that have tyres say."""
        raise NotImplementedError(f"{self.name} does not define static tyre loads")

    def state_index(self, name: str) -> int:
        try:
            return self.state_names.index(name)
        except ValueError:
            raise KeyError(f"{self.name} has no state {name!r}; states are {self.state_names}") from None

    def unit(self, name: str) -> str:
        """Unit of a state or of a signal listed in ``signal_units``; ``"-"`` if unknown."""
        if name in self.state_names:
            return self.state_units[self.state_names.index(name)]
        return self.signal_units.get(name, "-")

    def f(self, z, u, w) -> np.ndarray:
        """``dz/dt`` at one point (Python convenience around the compiled ``rhs``)."""
        out = np.empty(self.n_states)
        self.rhs(*(np.ascontiguousarray(x, dtype=float) for x in (z, u, w)), self.p, out)
        return out

    def jacobians(self, z, u, w) -> tuple[np.ndarray, np.ndarray]:
        """``(df/dz, df/du)`` at one point."""
        A = np.empty((self.n_states, self.n_states))
        B = np.empty((self.n_states, self.n_inputs))
        self.jac(*(np.ascontiguousarray(x, dtype=float) for x in (z, u, w)), self.p, A, B)
        return A, B

    def linearise(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of the model linearised about the equilibrium ``z = 0, u = 0, w = 0``."""
        return self.jacobians(np.zeros(self.n_states), np.zeros(self.n_inputs),
                              np.zeros(len(self.road_input_names)))
