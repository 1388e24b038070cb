"""An actuator with a bandwidth: the force follows the command ``u`` [N] through a first-order lag,
its rate saturated to a force-rate limit ``R`` [N/s] when one is set.

    dF/dt = sat_R((u - F) / tau),    f = -F,    sat_R(x) = min(max(x, -R), R)

(``F`` pushes the body up and the wheel down, as the ideal actuator's ``u``). The default ``tau``
gives a 15 Hz bandwidth, ``tau = 1/(2 pi 15 Hz)``; no rate limit by default (``R = inf``, which
leaves every number of the plain lag unchanged). Its state is a state of the car, so every
controller that plans on the model (``gn``, ``mpc``, LQR) plans with the lag and the limit. RK4
with step ``dt`` is stable for ``dt/tau`` below 2.78: ``tau`` must not be much smaller than ``dt``.

Each RK4 stage rate lies in ``[-R, R]``, so the step's increment ``dt/6 (k1 + 2 k2 + 2 k3 + k4)``
does too: ``|F_k+1 - F_k| <= R dt`` on the grid, exactly (up to rounding).

Through a saturated rate the derivatives with respect to the state and the input are zero (and
``+-1`` with respect to ``R``); on the kink itself, ``|u - F| / tau = R``, they are the lag's: one
side, as the project takes every kink.
"""

from __future__ import annotations

import math

from pydantic.dataclasses import dataclass

from ..kernels.jit import njit
from ..params import STRICT, Positive
from .base import Element, register_element

__all__ = ["LaggedActuator", "LaggedActuatorParams"]


@dataclass(frozen=True, config=STRICT)
class LaggedActuatorParams:
    tau: Positive = 1.0 / (2.0 * math.pi * 15.0)
    """Time constant of the force's first-order lag [s] (1/(2 pi bandwidth)); 15 Hz by default."""
    rate_limit: Positive | None = None
    """Largest rate of change of the actuator's force [N/s]; none when omitted."""


@njit
def _force(d, dd, u, z, iq, p, ip):
    return -z[iq]


@njit
def _rates(d, dd, u, z, iq, p, ip):
    rate, limit = (u - z[iq]) / p[ip], p[ip + 1]
    if rate > limit:
        return (limit,)
    if rate < -limit:
        return (-limit,)
    return (rate,)


@njit
def _force_partials(d, dd, u, z, iq, p, ip):
    return (0.0, 0.0, 0.0, -1.0)


@njit
def _rate_partials(d, dd, u, z, iq, p, ip):
    tau = p[ip]
    if abs(u - z[iq]) / tau > p[ip + 1]:  # saturated: the rate does not depend on u or F
        return (0.0, 0.0, 0.0, 0.0)
    return (0.0, 0.0, 1.0 / tau, -1.0 / tau)


@njit
def _param_partials(d, dd, u, z, iq, p, ip, full):
    """``(df/dtau, df/drate_limit, drate/dtau, drate/drate_limit)``."""
    tau, limit = p[ip], p[ip + 1]
    rate = (u - z[iq]) / tau
    if rate > limit:
        return (0.0, 0.0, 0.0, 1.0)
    if rate < -limit:
        return (0.0, 0.0, 0.0, -1.0)
    return (0.0, 0.0, -rate / tau, 0.0)


@register_element
class LaggedActuator(Element):
    name = "lagged_actuator"
    Params = LaggedActuatorParams
    state_names = ("fa",)
    state_units = ("N",)
    input_unit = "N"
    follows_deflection = False
    force_signal = "actuator_force"
    force_label = "actuator force (lagged)"
    force = staticmethod(_force)
    rates = staticmethod(_rates)
    force_partials = staticmethod(_force_partials)
    rate_partials = staticmethod(_rate_partials)
    param_partials = staticmethod(_param_partials)

    def command_window(self):
        """``R tau``: a command within it of ``F`` keeps the rate ``(u - F)/tau`` within ``+-R``, all
        along a step held from there (``F`` moves towards the command)."""
        limit = self.params.rate_limit
        return None if limit is None else float(limit) * float(self.params.tau)

    def pack(self):
        limit = self.params.rate_limit
        return (float(self.params.tau), float("inf") if limit is None else float(limit))
