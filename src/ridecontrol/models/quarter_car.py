"""Quarter-car with a Bouc-Wen hysteretic suspension and an active actuator (docs/method.md, section 1).

State ``z = (x1, x2, v1, v2, s)``: wheel and body displacements [m], their velocities
[m/s], and the hysteretic displacement [m]. One input, the actuator force ``u`` [N]
(positive pushes the body up and the wheel down). Road inputs ``w = (h, hdot)``.
"""

from __future__ import annotations

import numpy as np

from ..params import BoucWenParams, QuarterCarParams
from ..kernels.jit import njit
from ..kernels.types import DFDP_SIGNATURE, JAC_SIGNATURE, RHS_SIGNATURE, VJP_SIGNATURE
from .base import Model, Perturbation
from .bouc_wen import BoucWen, abs_pow, hysteresis_partials, hysteresis_rate, sign

__all__ = ["QuarterCar", "STATE_NAMES"]

STANDARD_GRAVITY = 9.80665
"""[m/s**2]"""

STATE_NAMES = ("x1", "x2", "v1", "v2", "s")
STATE_UNITS = ("m", "m", "m/s", "m/s", "m")

# Order of the packed parameter vector p: the physical data, then coefficients derived from
# them once in ``QuarterCar.__init__`` so that the compiled functions multiply instead of
# divide (a division costs several multiplications, and rhs/jac run 20000 times a sweep).
_M1, _M2, _K1, _K2, _R1, _R2, _ALPHA, _A, _BETA, _GAMMA, _P = range(11)
(_INV_M1, _INV_M2, _KA, _KS,
 _J20, _J21, _J22, _J23, _J24, _J30, _J31, _J32, _J33, _J34) = range(11, 25)
# the limits: the static tyre load, row 2 of df/dz with the wheel off the road, whether the tyre
# is unilateral, the bump stops' travel (inf: none) and stiffness
_STATIC, _J20_AIR, _J22_AIR, _UNILATERAL, _STOP_TRAVEL, _STOP_K = range(25, 31)


def _pack(v: QuarterCarParams, b: BoucWenParams) -> np.ndarray:
    ka, ks = b.alpha * v.k2, (1.0 - b.alpha) * v.k2
    return np.array([
        v.m1, v.m2, v.k1, v.k2, v.r1, v.r2, b.alpha, b.a, b.beta, b.gamma, b.p,
        1.0 / v.m1, 1.0 / v.m2, ka, ks,
        # rows 2 and 3 of df/dz (the linear part of the dynamics)
        (-v.k1 - ka) / v.m1, ka / v.m1, (-v.r1 - v.r2) / v.m1, v.r2 / v.m1, ks / v.m1,
        ka / v.m2, -ka / v.m2, v.r2 / v.m2, -v.r2 / v.m2, -ks / v.m2,
        (v.m1 + v.m2) * STANDARD_GRAVITY, -ka / v.m1, -v.r2 / v.m1, float(v.tyre == "unilateral"),
        np.inf if v.bump_stop_travel is None else v.bump_stop_travel, v.bump_stop_stiffness,
    ])


@njit(RHS_SIGNATURE, error_model="numpy")
def quarter_car_rhs(z, u, w, p, out):
    x1, x2, v1, v2, s = z[0], z[1], z[2], z[3], z[4]
    h, hdot = w[0], w[1]
    d = x2 - x1
    dd = v2 - v1
    phi = p[_KA] * d + p[_KS] * s
    q1 = -p[_K1] * (x1 - h) - p[_R1] * (v1 - hdot) + phi + p[_R2] * dd
    q2 = -phi - p[_R2] * dd
    out[0] = v1
    out[1] = v2
    out[2] = (q1 - u[0]) * p[_INV_M1]
    out[3] = (q2 + u[0]) * p[_INV_M2]
    out[4] = hysteresis_rate(s, dd, p[_A], p[_BETA], p[_GAMMA], p[_P])


@njit(JAC_SIGNATURE, error_model="numpy")
def quarter_car_jac(z, u, w, p, dfdz, dfdu):
    s = z[4]
    dd = z[3] - z[2]
    dfdz[:, :] = 0.0
    dfdz[0, 2] = 1.0
    dfdz[1, 3] = 1.0
    dfdz[2, 0] = p[_J20]
    dfdz[2, 1] = p[_J21]
    dfdz[2, 2] = p[_J22]
    dfdz[2, 3] = p[_J23]
    dfdz[2, 4] = p[_J24]
    dfdz[3, 0] = p[_J30]
    dfdz[3, 1] = p[_J31]
    dfdz[3, 2] = p[_J32]
    dfdz[3, 3] = p[_J33]
    dfdz[3, 4] = p[_J34]
    dpsi_ddd, dpsi_ds = hysteresis_partials(s, dd, p[_A], p[_BETA], p[_GAMMA], p[_P])
    dfdz[4, 2] = -dpsi_ddd
    dfdz[4, 3] = dpsi_ddd
    dfdz[4, 4] = dpsi_ds
    dfdu[:, 0] = 0.0
    dfdu[2, 0] = -p[_INV_M1]
    dfdu[3, 0] = p[_INV_M2]


@njit(VJP_SIGNATURE, error_model="numpy")
def quarter_car_vjp(z, u, w, p, lam, zbar, ubar):
    """``zbar = (df/dz)' lam``, ``ubar = (df/du)' lam``: :func:`quarter_car_jac` transposed, sparsity used."""
    s = z[4]
    dd = z[3] - z[2]
    dpsi_ddd, dpsi_ds = hysteresis_partials(s, dd, p[_A], p[_BETA], p[_GAMMA], p[_P])
    l2, l3, l4 = lam[2], lam[3], lam[4]
    zbar[0] = p[_J20] * l2 + p[_J30] * l3
    zbar[1] = p[_J21] * l2 + p[_J31] * l3
    zbar[2] = lam[0] + p[_J22] * l2 + p[_J32] * l3 - dpsi_ddd * l4
    zbar[3] = lam[1] + p[_J23] * l2 + p[_J33] * l3 + dpsi_ddd * l4
    zbar[4] = p[_J24] * l2 + p[_J34] * l3 + dpsi_ds * l4
    ubar[0] = p[_INV_M2] * l3 - p[_INV_M1] * l2


@njit(DFDP_SIGNATURE, error_model="numpy")
def quarter_car_dfdp(z, u, w, p, out):
    """``df/dtheta`` for ``theta`` = :attr:`QuarterCar.parameters` (the packed ``p[0:11]``; without the
    last, the exponent ``p``, when ``out`` has a column fewer).

    The derived coefficients (``1/m1``, ``alpha k2``, ...) are differentiated through; the
    derivative of ``sign()`` is taken as zero, as in the Jacobian.
    """
    x1, x2, v1, v2, s = z[0], z[1], z[2], z[3], z[4]
    h, hdot = w[0], w[1]
    d = x2 - x1
    dd = v2 - v1
    k2, alpha = p[_K2], p[_ALPHA]
    spring = alpha * d + (1.0 - alpha) * s  # Phi / k2
    phi = k2 * spring
    q1 = -p[_K1] * (x1 - h) - p[_R1] * (v1 - hdot) + phi + p[_R2] * dd
    q2 = -phi - p[_R2] * dd
    inv_m1, inv_m2 = p[_INV_M1], p[_INV_M2]
    out[:, :] = 0.0
    out[2, _M1] = -(q1 - u[0]) * inv_m1 * inv_m1
    out[3, _M2] = -(q2 + u[0]) * inv_m2 * inv_m2
    out[2, _K1] = -(x1 - h) * inv_m1
    out[2, _R1] = -(v1 - hdot) * inv_m1
    out[2, _K2] = spring * inv_m1
    out[3, _K2] = -spring * inv_m2
    out[2, _R2] = dd * inv_m1
    out[3, _R2] = -dd * inv_m2
    out[2, _ALPHA] = k2 * (d - s) * inv_m1
    out[3, _ALPHA] = -k2 * (d - s) * inv_m2
    sg = sign(s) * sign(dd)
    s_pow = abs_pow(s, p[_P])
    out[4, _A] = dd
    out[4, _BETA] = -sg * s_pow * dd
    out[4, _GAMMA] = -s_pow * dd
    if out.shape[1] > _P:  # the exponent's column, last: its log costs as much as the rest
        out[4, _P] = -(p[_BETA] * sg + p[_GAMMA]) * s_pow * np.log(abs(s)) * dd if s != 0.0 else 0.0


# The physical limits: a unilateral tyre (``tyre = "unilateral"``), whose total force, static
# load included, cannot pull, and bump stops (a stiff spring beyond ``bump_stop_travel``).
# Their functions are the paper's, corrected where a limit acts (kept apart so that the paper's
# car runs the functions above, unchanged and as fast). Their kinks take one-sided derivatives.


@njit(error_model="numpy")
def _pull(z, w, p):
    """How far a unilateral tyre's total force would go below zero [N]: > 0 with the wheel off the road."""
    if p[_UNILATERAL] == 0.0:
        return 0.0
    return -p[_STATIC] + p[_K1] * (z[0] - w[0]) + p[_R1] * (z[2] - w[1])


@njit(error_model="numpy")
def _stop(z, p):
    """The bump stops' force on the suspension (as the spring's, compression positive on the wheel) [N]."""
    d, travel = z[1] - z[0], p[_STOP_TRAVEL]
    if d > travel:
        return p[_STOP_K] * (d - travel)
    if d < -travel:
        return p[_STOP_K] * (d + travel)
    return 0.0


@njit(RHS_SIGNATURE, error_model="numpy")
def quarter_car_rhs_limits(z, u, w, p, out):
    quarter_car_rhs(z, u, w, p, out)
    pull = _pull(z, w, p)
    if pull > 0.0:  # off the road: take back the force the linear tyre pulls with
        out[2] += pull * p[_INV_M1]
    stop = _stop(z, p)
    out[2] += stop * p[_INV_M1]
    out[3] -= stop * p[_INV_M2]


@njit(JAC_SIGNATURE, error_model="numpy")
def quarter_car_jac_limits(z, u, w, p, dfdz, dfdu):
    quarter_car_jac(z, u, w, p, dfdz, dfdu)
    if _pull(z, w, p) > 0.0:  # off the road the tyre's terms drop out of row 2
        dfdz[2, 0] = p[_J20_AIR]
        dfdz[2, 2] = p[_J22_AIR]
    if _stop(z, p) != 0.0:  # the stop's stiffness acts on d = x2 - x1
        k1, k2 = p[_STOP_K] * p[_INV_M1], p[_STOP_K] * p[_INV_M2]
        dfdz[2, 0] -= k1
        dfdz[2, 1] += k1
        dfdz[3, 0] += k2
        dfdz[3, 1] -= k2


@njit(VJP_SIGNATURE, error_model="numpy")
def quarter_car_vjp_limits(z, u, w, p, lam, zbar, ubar):
    quarter_car_vjp(z, u, w, p, lam, zbar, ubar)
    if _pull(z, w, p) > 0.0:
        zbar[0] += (p[_J20_AIR] - p[_J20]) * lam[2]
        zbar[2] += (p[_J22_AIR] - p[_J22]) * lam[2]
    if _stop(z, p) != 0.0:
        r = p[_STOP_K] * (p[_INV_M1] * lam[2] - p[_INV_M2] * lam[3])
        zbar[0] -= r
        zbar[1] += r


@njit(DFDP_SIGNATURE, error_model="numpy")
def quarter_car_dfdp_limits(z, u, w, p, out):
    quarter_car_dfdp(z, u, w, p, out)
    inv_m1, inv_m2 = p[_INV_M1], p[_INV_M2]
    pull = _pull(z, w, p)
    if pull > 0.0:  # out[2] += pull/m1, pull = -(m1 + m2) g + k1 (x1 - h) + r1 (v1 - hdot)
        g = STANDARD_GRAVITY
        out[2, _M1] += -g * inv_m1 - pull * inv_m1 * inv_m1
        out[2, _M2] += -g * inv_m1
        out[2, _K1] += (z[0] - w[0]) * inv_m1
        out[2, _R1] += (z[2] - w[1]) * inv_m1
    stop = _stop(z, p)
    out[2, _M1] -= stop * inv_m1 * inv_m1
    out[3, _M2] += stop * inv_m2 * inv_m2


def bump_stop_force(d, travel, stiffness) -> np.ndarray:
    """Force of bump stops of ``stiffness`` beyond ``travel`` (None: none) on deflections ``d`` [N]."""
    d = np.asarray(d, dtype=float)
    if travel is None:
        return np.zeros_like(d)
    return stiffness * (np.maximum(d - travel, 0.0) + np.minimum(d + travel, 0.0))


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
    corners = ("",)
    hysteresis_states = (4,)
    plot_signals = ("h", "x1", "x2")
    response_panels = (("x1", "h"), ("x2", "h"))
    identification_loop = ("deflection", "restoring_force")
    signal_units = {"u": "N", "h": "m", "hdot": "m/s"}
    signal_labels = {"x1": "wheel displacement $x_1$", "x2": "body displacement $x_2$", "h": "road $h$",
                     "u": "actuator force $u$", "s": "hysteretic $s$",
                     "deflection": "suspension deflection $x_2 - x_1$", "restoring_force": r"restoring force $\Phi$",
                     "body_acceleration": "body acceleration"}
    perturbations = (
        Perturbation("mass_change", "m2", "sprung mass m2", ("vehicle.m2",)),
        Perturbation("tyre_change", "k1", "tyre stiffness k1", ("vehicle.k1",)),
        Perturbation("hysteresis_change", "hysteresis", "Bouc-Wen beta, gamma", ("bouc_wen.beta", "bouc_wen.gamma")),
    )
    parameters = ("vehicle.m1", "vehicle.m2", "vehicle.k1", "vehicle.k2", "vehicle.r1", "vehicle.r2",
                  "bouc_wen.alpha", "bouc_wen.a", "bouc_wen.beta", "bouc_wen.gamma", "bouc_wen.p")
    #: accelerations are rows of dz/dt, deflections rows of z
    measurable_outputs = {"deflection": ((-1.0, 1.0, 0.0, 0.0, 0.0), (0.0,) * 5),
                          "deflection_rate": ((0.0, 0.0, -1.0, 1.0, 0.0), (0.0,) * 5),
                          "wheel_acceleration": ((0.0,) * 5, (0.0, 0.0, 1.0, 0.0, 0.0)),
                          "body_acceleration": ((0.0,) * 5, (0.0, 0.0, 0.0, 1.0, 0.0))}
    rhs = staticmethod(quarter_car_rhs)
    jac = staticmethod(quarter_car_jac)
    vjp = staticmethod(quarter_car_vjp)
    dfdp = staticmethod(quarter_car_dfdp)

    def __init__(self, vehicle: QuarterCarParams | None = None, bouc_wen: BoucWenParams | None = None):
        self.vehicle = vehicle or QuarterCarParams()
        self.bouc_wen = bouc_wen or BoucWenParams()
        self.hysteresis = BoucWen(self.bouc_wen)
        self._p = _pack(self.vehicle, self.bouc_wen)
        if self.vehicle.tyre == "unilateral" or self.vehicle.bump_stop_travel is not None:
            self.rhs, self.jac, self.vjp = quarter_car_rhs_limits, quarter_car_jac_limits, quarter_car_vjp_limits
            self.dfdp = quarter_car_dfdp_limits

    def __repr__(self):
        return f"QuarterCar(vehicle={self.vehicle!r}, bouc_wen={self.bouc_wen!r})"

    @property
    def p(self) -> np.ndarray:
        return self._p

    @property
    def linear_suspension_stiffness(self) -> float:
        """Stiffness of the Bouc-Wen spring linearised about equilibrium, ``k2*(alpha + (1-alpha)*a)`` [N/m]."""
        return self.hysteresis.linear_stiffness(self.vehicle.k2)

    @property
    def static_tyre_loads(self) -> tuple[float]:
        """Tyre load at rest, ``(m1 + m2) g`` [N]; the ``tyre_load`` output is the change from it."""
        return ((self.vehicle.m1 + self.vehicle.m2) * STANDARD_GRAVITY,)

    def measured_loop(self, signals, u, simulated, fitted=()):
        """The spring's force from the body's force balance on the measured acceleration, less this
        model's damper, ``u - m2 a_body - r2 dd``, against the measured deflection."""
        if not {"deflection", "body_acceleration"} <= set(signals):
            return None
        v = self.vehicle
        force = u[:, 0] - v.m2 * signals["body_acceleration"] - v.r2 * simulated("deflection_rate")
        said = {True: [], False: []}  # which of m2 and r2 were fitted, which are the configuration's
        for key, tex in (("vehicle.m2", "$m_2$"), ("vehicle.r2", "$r_2$")):
            said[key in fitted].append(tex)
        where = "; ".join(part for part in (f"fitted {', '.join(said[True])}" if said[True] else "",
                                            f"{', '.join(said[False])} as configured" if said[False] else "") if part)
        return signals["deflection"], force, r"from the measurements: $u - m_2 \ddot x_2 - r_2 \dot d$" + f" ({where})"

    def deflection_matrix(self):
        """``d = x2 - x1``."""
        return np.array([[-1.0, 1.0, 0.0, 0.0, 0.0]])

    def body_velocity_matrix(self):
        """``v2``."""
        return np.array([[0.0, 0.0, 0.0, 1.0, 0.0]])

    def tyre_load_matrices(self):
        """``-k1 (x1 - h) - r1 (v1 - hdot)``."""
        v = self.vehicle
        return np.array([[-v.k1, 0.0, -v.r1, 0.0, 0.0]]), np.array([[v.k1, v.r1]])

    def road_input_transfer(self, s):
        """``(h, hdot) = (1, s) H(s)``."""
        s = np.asarray(s)
        return np.vstack([np.ones_like(s), s])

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
        stop = bump_stop_force(d, v.bump_stop_travel, v.bump_stop_stiffness)
        suspension = restoring + v.r2 * dd + stop
        # Dynamic tyre load: compression beyond the static load, positive pushing the wheel up;
        # a unilateral tyre never pulls (the total, static load included, stays >= 0).
        tyre_load = -v.k1 * (x1 - h) - v.r1 * (v1 - hdot)
        if v.tyre == "unilateral":
            tyre_load = np.maximum(tyre_load, -self.static_tyre_loads[0])
        return {
            "deflection": d,
            "deflection_rate": dd,
            "restoring_force": restoring,
            "suspension_force": suspension,
            "bump_stop_force": stop,
            "tyre_load": tyre_load,
            "body_acceleration": (-suspension + u[:, 0]) / v.m2,
            "wheel_acceleration": (tyre_load + suspension - u[:, 0]) / v.m1,
        }
