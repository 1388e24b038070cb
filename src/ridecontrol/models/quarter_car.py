"""Quarter-car with a Bouc-Wen hysteretic suspension and an active actuator (SPEC section 1).

State ``z = (x1, x2, v1, v2, s)``: wheel and body displacements [m], their velocities
[m/s], and the hysteretic displacement [m]. One input, the actuator force ``u`` [N]
(positive pushes the body up and the wheel down). Road inputs ``w = (h, hdot)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..params import BoucWenParams, QuarterCarParams
from .base import JAC_SIGNATURE, RHS_SIGNATURE, Model

__all__ = ["QuarterCar", "STATE_NAMES"]

STANDARD_GRAVITY = 9.80665
"""[m/s**2]"""

STATE_NAMES = ("x1", "x2", "v1", "v2", "s")
STATE_UNITS = ("m", "m", "m/s", "m/s", "m")

# Order of the packed parameter vector p.
_M1, _M2, _K1, _K2, _R1, _R2, _ALPHA, _A, _BETA, _GAMMA, _P = range(11)


@njit(cache=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(RHS_SIGNATURE, cache=True)
def quarter_car_rhs(z, u, w, p, out):
    x1, x2, v1, v2, s = z[0], z[1], z[2], z[3], z[4]
    h, hdot = w[0], w[1]
    k2 = p[_K2]
    d = x2 - x1
    dd = v2 - v1
    phi = p[_ALPHA] * k2 * d + (1.0 - p[_ALPHA]) * k2 * s
    q1 = -p[_K1] * (x1 - h) - p[_R1] * (v1 - hdot) + phi + p[_R2] * dd
    q2 = -phi - p[_R2] * dd
    out[0] = v1
    out[1] = v2
    out[2] = (q1 - u[0]) / p[_M1]
    out[3] = (q2 + u[0]) / p[_M2]
    out[4] = (p[_A] - (p[_BETA] * _sign(s * dd) + p[_GAMMA]) * abs(s) ** p[_P]) * dd


@njit(JAC_SIGNATURE, cache=True)
def quarter_car_jac(z, u, w, p, dfdz, dfdu):
    x1, x2, v1, v2, s = z[0], z[1], z[2], z[3], z[4]
    m1, m2, k1, k2, r1, r2 = p[_M1], p[_M2], p[_K1], p[_K2], p[_R1], p[_R2]
    alpha, ex = p[_ALPHA], p[_P]
    dd = v2 - v1
    dfdz[:, :] = 0.0
    dfdz[0, 2] = 1.0
    dfdz[1, 3] = 1.0
    ka, ks = alpha * k2, (1.0 - alpha) * k2
    dfdz[2, 0] = (-k1 - ka) / m1
    dfdz[2, 1] = ka / m1
    dfdz[2, 2] = (-r1 - r2) / m1
    dfdz[2, 3] = r2 / m1
    dfdz[2, 4] = ks / m1
    dfdz[3, 0] = ka / m2
    dfdz[3, 1] = -ka / m2
    dfdz[3, 2] = r2 / m2
    dfdz[3, 3] = -r2 / m2
    dfdz[3, 4] = -ks / m2
    # The derivative of sign() is taken as zero (SPEC section 4).
    c = p[_BETA] * _sign(s * dd) + p[_GAMMA]
    abs_s = abs(s)
    dpsi_ddd = p[_A] - c * abs_s ** ex
    dfdz[4, 2] = -dpsi_ddd
    dfdz[4, 3] = dpsi_ddd
    dfdz[4, 4] = -c * ex * abs_s ** (ex - 1.0) * _sign(s) * dd if abs_s > 0.0 else 0.0
    dfdu[:, 0] = 0.0
    dfdu[2, 0] = -1.0 / m1
    dfdu[3, 0] = 1.0 / m2


class QuarterCar(Model):
    """The quarter-car of Guida and Pappalardo (2013).

    Parameters
    ----------
    vehicle : QuarterCarParams
        Masses, tyre and suspension data; defaults to the paper's Table 1.
    bouc_wen : BoucWenParams
        Bouc-Wen data of the suspension spring; defaults to the paper's Table 1.
    """

    name = "quarter_car"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    input_names = ("u",)
    road_input_names = ("h", "hdot")
    #: configuration sections -> parameter class, passed to ``__init__`` by name
    sections = {"vehicle": QuarterCarParams, "bouc_wen": BoucWenParams}
    #: the paper's initial state
    default_initial_state = (0.001, 0.002, 0.03, 0.04, 0.001)
    rhs = staticmethod(quarter_car_rhs)
    jac = staticmethod(quarter_car_jac)

    def __init__(self, vehicle: QuarterCarParams | None = None, bouc_wen: BoucWenParams | None = None):
        self.vehicle = vehicle or QuarterCarParams()
        self.bouc_wen = bouc_wen or BoucWenParams()
        v, b = self.vehicle, self.bouc_wen
        self._p = np.array([v.m1, v.m2, v.k1, v.k2, v.r1, v.r2, b.alpha, b.a, b.beta, b.gamma, b.p])

    def __repr__(self):
        return f"QuarterCar(vehicle={self.vehicle!r}, bouc_wen={self.bouc_wen!r})"

    @property
    def p(self) -> np.ndarray:
        return self._p

    @property
    def linear_suspension_stiffness(self) -> float:
        """Stiffness of the Bouc-Wen spring linearised about equilibrium, ``k2*(alpha + (1-alpha)*a)`` [N/m]."""
        b = self.bouc_wen
        return self.vehicle.k2 * (b.alpha + (1.0 - b.alpha) * b.a)

    @property
    def static_tyre_load(self) -> float:
        """Tyre load at rest, ``(m1 + m2) g`` [N]; the ``tyre_load`` output is the change from it."""
        return (self.vehicle.m1 + self.vehicle.m2) * STANDARD_GRAVITY

    def road_inputs(self, road, t):
        t = np.asarray(t, dtype=float)
        return np.column_stack([road.h(t), road.hdot(t)])

    def outputs(self, z, u, w):
        """Suspension deflection and force, body acceleration, dynamic tyre load along a trajectory.

        ``z`` (n, 5), ``u`` (n, 1), ``w`` (n, 2), all at the same instants.
        """
        v, b = self.vehicle, self.bouc_wen
        x1, x2, v1, v2, s = z.T
        h, hdot = w.T
        d, dd = x2 - x1, v2 - v1
        restoring = b.alpha * v.k2 * d + (1.0 - b.alpha) * v.k2 * s
        suspension = restoring + v.r2 * dd
        # Dynamic tyre load: compression beyond the static load, positive pushing the wheel up.
        tyre_load = -v.k1 * (x1 - h) - v.r1 * (v1 - hdot)
        return {
            "deflection": d,
            "deflection_rate": dd,
            "restoring_force": restoring,
            "suspension_force": suspension,
            "tyre_load": tyre_load,
            "body_acceleration": (-suspension + u[:, 0]) / v.m2,
            "wheel_acceleration": (tyre_load + suspension - u[:, 0]) / v.m1,
        }
