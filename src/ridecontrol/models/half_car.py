"""Half-car (pitch plane) with two Bouc-Wen hysteretic suspensions and two actuators.

The body is a rigid beam with heave ``zb`` at its centre of mass and pitch ``theta``; a
front and a rear corner each carry an unsprung mass on a tyre, joined to the body by the
suspension of docs/method.md, section 1 (Bouc-Wen spring, linear damper, actuator in parallel). All
displacements are measured upward from static equilibrium, so gravity drops out.

Sign convention (ISO 8855 vehicle axes: x forward, y left, z up; pitch is the rotation
about y, so ``theta > 0`` pitches the nose **down**). With small angles the body points
above the axles move by

    x_bf = zb - a*theta        (front axle, a ahead of the centre of mass)
    x_br = zb + b*theta        (rear axle, b behind it)

written ``x_bc = zb + l_c*theta`` with lever ``l_f = -a``, ``l_r = +b``. Per corner
``c``, the suspension deflection and its rate are ``d_c = x_bc - x1c``,
``dd_c = vb + l_c*omega - v1c``, and with ``F_c = Phi_c + r2c*dd_c``,
``Phi_c = alpha*k2c*d_c + (1 - alpha)*k2c*s_c``:

    m1c * dv1c/dt = -k1c*(x1c - h_c) - r1c*(v1c - hdot_c) + F_c - u_c
    m2  * dvb/dt  = sum_c (u_c - F_c)
    Iyy * domega/dt = sum_c l_c*(u_c - F_c)
    ds_c/dt = (A - (beta*sign(s_c*dd_c) + gamma)*|s_c|**p) * dd_c

``u_c > 0`` pushes the body up and the wheel down, as in the quarter-car. The rear wheel
runs over the front wheel's road one wheelbase later: ``h_r(t) = h(t - (a + b)/V)``.

With ``Iyy = m2*a*b`` the body's mass splits into ``m2*b/(a+b)`` over the front corner
and ``m2*a/(a+b)`` over the rear with no inertial coupling, and each corner is exactly a
quarter-car (the tests use this).

State ``z = (x1f, x1r, zb, theta, v1f, v1r, vb, omega, sf, sr)``; inputs
``u = (u_front, u_rear)`` [N]; road inputs ``w = (hf, hfdot, hr, hrdot)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import model_validator
from pydantic.dataclasses import dataclass

from ..elements import SuspensionParams
from ..elements.corner import add_corner_dfdp, add_corner_jac, add_corner_vjp, corner_weight  # noqa: F401  (the templates')
from ..params import STRICT, BoucWenParams, NonNegative, Positive, Real
from .base import Perturbation
from .car import Car
from .quarter_car import STANDARD_GRAVITY

__all__ = ["HalfCar", "HalfCarParams", "STATE_NAMES"]

STATE_NAMES = ("x1f", "x1r", "zb", "theta", "v1f", "v1r", "vb", "omega", "sf", "sr")
STATE_UNITS = ("m", "m", "m", "rad", "m/s", "m/s", "m/s", "rad/s", "m", "m")


@dataclass(frozen=True, config=STRICT)
class HalfCarParams:
    """Body, corners and speed of the half-car: half a mid-size passenger car (one side).

    Defaults: half of a 1500 kg sprung mass; pitch inertia giving a dynamic index
    ``Iyy/(m2*a*b) = 0.87`` (passenger cars lie near 1); axle loads 54/46 front/rear;
    ride frequencies about 1.1 Hz front and 1.2 Hz rear (rear stiffer, the flat-ride
    rule); wheel hop near 12 Hz.
    """

    m2: Positive = 750.0
    """Sprung mass, half the body [kg]."""
    Iyy: Positive = 1100.0
    """Pitch moment of inertia of the sprung mass about its centre of mass [kg m**2]."""
    a: Positive = 1.2
    """Distance from the centre of mass forward to the front axle [m]."""
    b: Positive = 1.4
    """Distance from the centre of mass back to the rear axle [m]."""
    V: Positive = 20.0
    """Vehicle speed; the rear road is the front road delayed by (a + b)/V [m/s]."""
    m1f: Positive = 40.0
    """Front unsprung mass (wheel, hub, brake, part of the axle) [kg]."""
    m1r: Positive = 40.0
    """Rear unsprung mass [kg]."""
    k1f: Positive = 200000.0
    """Front tyre stiffness [N/m]."""
    k1r: Positive = 200000.0
    """Rear tyre stiffness [N/m]."""
    r1f: NonNegative = 100.0
    """Front tyre damping [N s/m]."""
    r1r: NonNegative = 100.0
    """Rear tyre damping [N s/m]."""
    k2f: Positive = 20000.0
    """Front suspension (Bouc-Wen) stiffness [N/m]."""
    k2r: Positive = 22000.0
    """Rear suspension (Bouc-Wen) stiffness [N/m]."""
    r2f: NonNegative = 1500.0
    """Front suspension damping [N s/m]."""
    r2r: NonNegative = 1500.0
    """Rear suspension damping [N s/m]."""
    tyre: Literal["linear", "unilateral"] = "linear"
    """Tyre model: "linear" (it pulls on the road when unloaded) or "unilateral" (the total tyre force, static load included, cannot pull)."""
    bump_stop_travel: Positive | None = None
    """Suspension travel beyond which the bump stops act, at both corners [m]; no bump stops when omitted."""
    bump_stop_stiffness: Positive = 200000.0
    """Stiffness of the bump stops beyond their travel [N/m]."""
    seat_x: Real = 0.0
    """Position of the driver's seat ahead of the centre of mass [m] (negative: behind it), between the axles: the ISO 2631-1 ride metrics (a_w) are taken at the body point below it; 0, the default, is the centre of mass."""

    @model_validator(mode="after")
    def _seat_on_the_body(self):
        if not -self.b <= self.seat_x <= self.a:
            raise ValueError(f"seat_x: must lie between the axles, -b = {-self.b:g} m to a = {self.a:g} m, "
                             f"got {self.seat_x:g}")
        return self

    @property
    def wheelbase(self) -> float:
        """``a + b`` [m]."""
        return self.a + self.b

    @property
    def delay(self) -> float:
        """Time for the rear wheel to reach the front wheel's road point, ``(a + b)/V`` [s]."""
        return (self.a + self.b) / self.V


def later_track(road, t, delay):
    """``(h, hdot)`` at ``t`` of a wheel that meets ``road`` ``delay`` seconds after the front wheel: flat at the
    height ``h(0)`` until it reaches the road's start, at ``t = delay`` (behind the start the road is not known)."""
    late = np.asarray(t, dtype=float) - delay
    before = late < 0.0
    late = np.where(before, 0.0, late)
    return road.h(late), np.where(before, 0.0, road.hdot(late))


# The car's packed parameters: body, then one block of _NC values per corner; each corner's packed
# suspension follows from _SUSPENSION on (the templates' NPACK values each).
_M2, _IYY, _CORNER0, _NC = 0, 1, 2, 5
_LEVER, _M1, _K1, _R1, _STATIC = range(_NC)  # offsets within a corner block
_SUSPENSION = _CORNER0 + 2 * _NC
# State indices: corner c has x1 at c, v1 at _V1 + c, its suspension's states from _IQ0 + c NQ on.
_ZB, _TH, _V1, _VB, _OM, _IQ0 = 2, 3, 4, 6, 7, 8

# Templates compiled per suspension (ridecontrol.elements.compile), which supplies the suspension's
# functions, NQ, NPACK, NP, PARAM_COLS, UNILATERAL (whether a tyre cannot pull) and N_PARAMETERS.


def _corner(c, z, p):
    """Corner ``c``: its parameter block, lever, deflection and rate, and where its suspension's
    states and packed parameters start."""
    q = _CORNER0 + _NC * c
    lever = p[q + _LEVER]
    d = z[_ZB] + lever * z[_TH] - z[c]
    dd = z[_VB] + lever * z[_OM] - z[_V1 + c]
    return q, lever, d, dd, _IQ0 + c * NQ, _SUSPENSION + c * NPACK  # noqa: F821


def _tyre(c, q, z, w, p):
    """Corner ``c``'s dynamic tyre load (up) and whether its wheel touches the road."""
    tyre = -p[q + _K1] * (z[c] - w[2 * c]) - p[q + _R1] * (z[_V1 + c] - w[2 * c + 1])
    if UNILATERAL and tyre < -p[q + _STATIC]:  # noqa: F821  (no contact: the total tyre force is zero)
        return -p[q + _STATIC], False
    return tyre, True


def _rhs(z, u, w, p, out):
    force = 0.0   # on the body, upward
    moment = 0.0  # on the body, positive pitching the nose down
    for c in range(2):
        q, lever, d, dd, iq, ip = _corner(c, z, p)
        f = suspension_force(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        tyre, _ = _tyre(c, q, z, w, p)
        force -= f
        moment -= lever * f
        out[c] = z[_V1 + c]
        out[_V1 + c] = (tyre + f) / p[q + _M1]
        suspension_rates(d, dd, u[c], z, iq, p, ip, out)  # noqa: F821
    out[_ZB] = z[_VB]
    out[_TH] = z[_OM]
    out[_VB] = force / p[_M2]
    out[_OM] = moment / p[_IYY]


def _geometry(c, lever, m1, p):
    """The corner's deflection and rate as rows of z, and the rows its force enters with their factors."""
    return ((c, _ZB, _TH), (-1.0, 1.0, lever), (_V1 + c, _VB, _OM), (-1.0, 1.0, lever),
            (_V1 + c, _VB, _OM), (1.0 / m1, -1.0 / p[_M2], -lever / p[_IYY]))


def _jac(z, u, w, p, dfdz, dfdu):
    dfdz[:, :] = 0.0
    dfdu[:, :] = 0.0
    dfdz[_ZB, _VB] = 1.0
    dfdz[_TH, _OM] = 1.0
    for c in range(2):
        q, lever, d, dd, iq, ip = _corner(c, z, p)
        m1, iv = p[q + _M1], _V1 + c
        dfdz[c, iv] = 1.0
        if _tyre(c, q, z, w, p)[1]:
            dfdz[iv, c] -= p[q + _K1] / m1
            dfdz[iv, iv] -= p[q + _R1] / m1
        fp = suspension_force_partials(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        rp = suspension_rate_partials(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        dcols, dcoefs, vcols, vcoefs, frows, fcoefs = _geometry(c, lever, m1, p)
        add_corner_jac(fp, rp, iq, NQ, c, dcols, dcoefs, vcols, vcoefs, frows, fcoefs, dfdz, dfdu)  # noqa: F821


def _vjp(z, u, w, p, lam, zbar, ubar):
    zbar[:] = 0.0
    ubar[:] = 0.0
    zbar[_VB] = lam[_ZB]
    zbar[_OM] = lam[_TH]
    for c in range(2):
        q, lever, d, dd, iq, ip = _corner(c, z, p)
        m1, iv = p[q + _M1], _V1 + c
        zbar[iv] += lam[c]
        if _tyre(c, q, z, w, p)[1]:
            zbar[c] -= p[q + _K1] / m1 * lam[iv]
            zbar[iv] -= p[q + _R1] / m1 * lam[iv]
        dcols, dcoefs, vcols, vcoefs, frows, fcoefs = _geometry(c, lever, m1, p)
        by = suspension_vjp(d, dd, u[c], z, iq, p, ip, corner_weight(lam, frows, fcoefs), lam)  # noqa: F821
        add_corner_vjp(by, iq, NQ, c, dcols, dcoefs, vcols, vcoefs, zbar, ubar)  # noqa: F821


def _dfdp(z, u, w, p, out):
    """``df/dtheta`` for ``theta`` = :attr:`HalfCar.parameters`: the body's and tyres' here, the
    suspensions' through their elements (the derivative of ``sign()`` taken as zero)."""
    m2, iyy = p[_M2], p[_IYY]
    out[:, :] = 0.0
    force = 0.0
    moment = 0.0
    span = abs(p[_CORNER0 + _LEVER]) + abs(p[_CORNER0 + _NC + _LEVER])
    full = out.shape[1] >= N_PARAMETERS  # noqa: F821
    for c in range(2):
        q, lever, d, dd, iq, ip = _corner(c, z, p)
        m1, iv = p[q + _M1], _V1 + c
        f = suspension_force(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        tyre, contact = _tyre(c, q, z, w, p)
        if contact:
            out[iv, _D_K1 + c] = -(z[c] - w[2 * c]) / m1
            out[iv, _D_R1 + c] = -(z[iv] - w[2 * c + 1]) / m1
        else:  # the tyre force is -static = -(m2 share + m1) g
            share = abs(p[_CORNER0 + _NC * (1 - c) + _LEVER]) / span
            out[iv, _D_M1 + c] -= STANDARD_GRAVITY / m1
            out[iv, _D_M2] -= share * STANDARD_GRAVITY / m1
        out[iv, _D_M1 + c] -= (tyre + f) / (m1 * m1)
        force -= f
        moment -= lever * f
        pp = suspension_param_partials(d, dd, u[c], z, iq, p, ip, full)  # noqa: F821
        _, _, _, _, frows, fcoefs = _geometry(c, lever, m1, p)
        add_corner_dfdp(pp, iq, NQ, NP, PARAM_COLS[c], frows, fcoefs, out)  # noqa: F821
    out[_VB, _D_M2] = -force / (m2 * m2)
    out[_OM, _D_IYY] = -moment / (iyy * iyy)


# Columns of dfdp for the car's own parameters, in the order of HalfCar.parameters (per-corner pairs front, rear).
_D_M2, _D_IYY, _D_M1, _D_K1, _D_R1 = 0, 1, 2, 4, 6


class HalfCar(Car):
    """Half-car in the pitch plane with Bouc-Wen suspensions front and rear.

    Parameters
    ----------
    vehicle : HalfCarParams
        Body, corner and speed data; defaults to half a mid-size passenger car.
    bouc_wen : BoucWenParams
        Shape of the hysteresis, the same for both suspensions (the stiffnesses ``k2f``,
        ``k2r`` scale it per axle); defaults to the paper's Table 1.

    Notes
    -----
    The model is the pitch-plane extension of the quarter-car of Guida and Pappalardo
    (2013); see the module docstring for equations and sign conventions.
    """

    name = "half_car"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    mechanical_state_names = STATE_NAMES[:8]
    mechanical_state_units = STATE_UNITS[:8]
    corner_state_suffixes = ("f", "r")
    input_names = ("u_front", "u_rear")
    corners = ("_front", "_rear")
    body_rotations = ("pitch",)
    road_input_names = ("hf", "hfdot", "hr", "hrdot")
    signal_units = {"u_front": "N", "u_rear": "N", "hf": "m", "hr": "m", "hfdot": "m/s", "hrdot": "m/s",
                    "seat_acceleration": "m/s^2"}
    plot_signals = (("hf", "hr"), ("x1f", "x1r"), "zb", "theta")
    response_panels = (("x1f", "hf"), ("x1r", "hr"), ("zb", None), ("theta", None))
    identification_loop = ("deflection_front", "restoring_force_front")
    signal_labels = {"x1f": "front wheel $x_{1f}$", "x1r": "rear wheel $x_{1r}$", "zb": "body heave $z_b$",
                     "theta": r"body pitch $\theta$ (nose down)", "hf": "front road $h_f$", "hr": "rear road $h_r$",
                     "u_front": "front actuator force $u_f$", "u_rear": "rear actuator force $u_r$",
                     "deflection_front": "front suspension deflection", "deflection_rear": "rear suspension deflection",
                     "restoring_force_front": r"front restoring force $\Phi_f$",
                     "restoring_force_rear": r"rear restoring force $\Phi_r$",
                     "body_acceleration": "body heave acceleration"}
    perturbations = (
        Perturbation("mass_change", "m2", "sprung mass m2 and Iyy", ("vehicle.m2", "vehicle.Iyy")),
        Perturbation("tyre_change", "k1", "tyre stiffnesses k1f, k1r", ("vehicle.k1f", "vehicle.k1r")),
        Perturbation("hysteresis_change", "hysteresis", "Bouc-Wen beta, gamma", ("bouc_wen.beta", "bouc_wen.gamma")),
    )
    sections = {"vehicle": HalfCarParams, "bouc_wen": BoucWenParams, "suspension": SuspensionParams}
    #: each corner starts like the paper's quarter-car: wheels 1 mm and 0.03 m/s, body 2 mm and 0.04 m/s
    default_initial_state = (0.001, 0.001, 0.002, 0.0, 0.03, 0.03, 0.04, 0.0, 0.001, 0.001)
    #: the geometry (a, b, V) is not among them: it also sets the rear road's delay
    parameters = ("vehicle.m2", "vehicle.Iyy", "vehicle.m1f", "vehicle.m1r", "vehicle.k1f", "vehicle.k1r",
                  "vehicle.r1f", "vehicle.r1r", "vehicle.k2f", "vehicle.k2r", "vehicle.r2f", "vehicle.r2r",
                  "bouc_wen.alpha", "bouc_wen.a", "bouc_wen.beta", "bouc_wen.gamma", "bouc_wen.p")
    template_helpers = ("_corner", "_tyre", "_geometry")
    element_keys = {
        "bouc_wen": {"k": ("vehicle.k2f", "vehicle.k2r"), "alpha": "bouc_wen.alpha", "a": "bouc_wen.a",
                     "beta": "bouc_wen.beta", "gamma": "bouc_wen.gamma", "p": "bouc_wen.p"},
        "linear_damper": {"r": ("vehicle.r2f", "vehicle.r2r")},
        "bump_stop": {"travel": "vehicle.bump_stop_travel", "stiffness": "vehicle.bump_stop_stiffness"},
    }

    def __init__(self, vehicle: HalfCarParams | None = None, bouc_wen: BoucWenParams | None = None,
                 suspension: SuspensionParams | None = None):
        self.vehicle = vehicle or HalfCarParams()
        self.bouc_wen = bouc_wen or BoucWenParams()
        self._init_suspensions(suspension)

    def __repr__(self):
        return f"HalfCar(vehicle={self.vehicle!r}, bouc_wen={self.bouc_wen!r}, suspension={self.suspension!r})"

    def _car_pack(self) -> np.ndarray:
        v = self.vehicle
        front, rear = self.static_tyre_loads
        return np.array([v.m2, v.Iyy, -v.a, v.m1f, v.k1f, v.r1f, front, +v.b, v.m1r, v.k1r, v.r1r, rear])

    def template_constants(self) -> dict:
        return super().template_constants() | {"UNILATERAL": self.vehicle.tyre == "unilateral",
                                               "N_PARAMETERS": len(self.parameters)}

    @property
    def measurable_outputs(self) -> dict:
        """Deflections and their rates per corner (rows of ``z``); heave, pitch, wheel accelerations (rows of ``dz/dt``)."""
        none = np.zeros(self.n_states)
        rows = {}
        for c, where in enumerate(("front", "rear")):
            rows[f"deflection_{where}"] = (self.deflection_matrix()[c], none)
            rate = np.zeros(self.n_states)
            rate[[_VB, _OM, _V1 + c]] = (1.0, (-self.vehicle.a, self.vehicle.b)[c], -1.0)
            rows[f"deflection_rate_{where}"] = (rate, none)
            rows[f"wheel_acceleration_{where}"] = (none, np.eye(self.n_states)[_V1 + c])
        rows["body_acceleration"] = (none, np.eye(self.n_states)[_VB])
        rows["pitch_acceleration"] = (none, np.eye(self.n_states)[_OM])
        return rows

    def _corner_rows(self, body: tuple[int, int], wheel: int | None) -> np.ndarray:
        """Per corner, the row ``body[0] + lever * body[1] (- wheel state)``."""
        rows = np.zeros((2, self.n_states))
        for c, lever in enumerate((-self.vehicle.a, self.vehicle.b)):
            rows[c, body[0]], rows[c, body[1]] = 1.0, lever
            if wheel is not None:
                rows[c, wheel + c] = -1.0
        return rows

    def deflection_matrix(self):
        """``d_c = zb + l_c theta - x1c``."""
        return self._corner_rows((_ZB, _TH), 0)

    def body_velocity_matrix(self):
        """``vb + l_c omega``: the body's vertical velocity above each axle."""
        return self._corner_rows((_VB, _OM), None)

    def tyre_load_matrices(self):
        """``-k1c (x1c - hc) - r1c (v1c - hcdot)`` per corner."""
        v = self.vehicle
        Cz, Cw = np.zeros((2, self.n_states)), np.zeros((2, len(self.road_input_names)))
        for c, (k1, r1) in enumerate(((v.k1f, v.r1f), (v.k1r, v.r1r))):
            Cz[c, c], Cz[c, _V1 + c] = -k1, -r1
            Cw[c, 2 * c], Cw[c, 2 * c + 1] = k1, r1
        return Cz, Cw

    def road_input_transfer(self, s):
        """``(hf, hfdot, hr, hrdot) = (1, s, e^(-s tau), s e^(-s tau)) H(s)``, ``tau = (a + b)/V``."""
        s = np.asarray(s)
        delay = np.exp(-s * self.vehicle.delay)
        return np.vstack([np.ones_like(s), s, delay, s * delay])

    def road_inputs(self, road, t):
        """``(hf, hfdot, hr, hrdot)`` at ``t``: the rear sees the front road ``(a + b)/V`` later.

        The road starts where the front wheel stands at ``t = 0``: until the rear wheel reaches
        that point, at ``t = (a + b)/V``, it rolls on flat road at the height ``h(0)``, so both
        wheels start on their road (behind the start the road is not known).
        """
        t = np.asarray(t, dtype=float)
        return np.column_stack([road.h(t), road.hdot(t), *later_track(road, t, self.vehicle.delay)])

    @property
    def static_tyre_loads(self) -> tuple[float, float]:
        """Front and rear tyre loads at rest [N]: the body's weight split by the lever rule, plus the wheels'."""
        v = self.vehicle
        front = v.m2 * v.b / (v.a + v.b) + v.m1f
        rear = v.m2 * v.a / (v.a + v.b) + v.m1r
        return (front * STANDARD_GRAVITY, rear * STANDARD_GRAVITY)

    def outputs(self, z, u, w):
        """Per-corner suspension and tyre signals, body heave and pitch accelerations.

        ``z`` (n, 10), ``u`` (n, 2), ``w`` (n, 4), all at the same instants. Corner signals
        carry the suffix ``_front`` / ``_rear``: ``deflection`` ``x_bc - x1c`` [m],
        ``deflection_rate`` [m/s], ``restoring_force`` ``Phi_c`` and ``suspension_force``
        ``Phi_c + r2c dd_c`` [N] (compression positive on the wheel), ``tyre_load`` (dynamic,
        positive pushing the wheel up) [N], ``body_acceleration`` of the body point above
        the axle and ``wheel_acceleration`` [m/s**2]. Body: ``body_acceleration`` (heave at
        the centre of mass) [m/s**2], ``pitch_acceleration`` [rad/s**2] and
        ``seat_acceleration``, the vertical acceleration of the body below the driver's seat
        (``[vehicle] seat_x`` ahead of the centre of mass) [m/s**2].
        """
        v = self.vehicle
        zb, th, vb, om = z[:, _ZB], z[:, _TH], z[:, _VB], z[:, _OM]
        corners = (("front", -v.a, v.m1f, v.k1f, v.r1f), ("rear", v.b, v.m1r, v.k1r, v.r1r))
        out = {}
        force = np.zeros(len(z))
        moment = np.zeros(len(z))
        for c, (where, lever, m1, k1, r1) in enumerate(corners):
            x1, v1 = z[:, c], z[:, _V1 + c]
            d, dd = zb + lever * th - x1, vb + lever * om - v1
            forces = self.element_forces(c, d, dd, u[:, c], z)
            suspension = self.suspension_force(forces)
            total = sum(forces.values())  # every element's, the actuator's (as it acts, lag included) among them
            tyre_load = -k1 * (x1 - w[:, 2 * c]) - r1 * (v1 - w[:, 2 * c + 1])
            if v.tyre == "unilateral":  # the total tyre force, static load included, cannot pull
                tyre_load = np.maximum(tyre_load, -self.static_tyre_loads[c])
            on_body = -total
            force += on_body
            moment += lever * on_body
            out |= {f"deflection_{where}": d, f"deflection_rate_{where}": dd,
                    **{f"{name}_{where}": f for name, f in forces.items() if name != "actuator"},
                    f"suspension_force_{where}": suspension,
                    f"tyre_load_{where}": tyre_load,
                    f"wheel_acceleration_{where}": (tyre_load + total) / m1}
        heave, pitch = force / v.m2, moment / v.Iyy
        out["body_acceleration"] = heave
        out["pitch_acceleration"] = pitch
        out["body_acceleration_front"] = heave - v.a * pitch
        out["body_acceleration_rear"] = heave + v.b * pitch
        out["seat_acceleration"] = heave - v.seat_x * pitch
        return out
