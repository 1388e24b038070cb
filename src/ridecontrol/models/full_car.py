"""Full car (7 degrees of freedom): body heave, pitch and roll on four hysteretic corners, with anti-roll bars.

The body is rigid, with heave ``zb`` at its centre of mass, pitch ``theta`` and roll ``phi``;
each of the four corners (front left, front right, rear left, rear right) carries an
unsprung mass on a tyre, joined to the body by the suspension of the half-car
(:mod:`ridecontrol.models.half_car`: Bouc-Wen spring, linear damper, actuator in parallel, or
the elements ``[suspension]`` names). Displacements are measured upward from static
equilibrium, so gravity drops out.

Sign convention (ISO 8855 vehicle axes: x forward, y left, z up). Pitch ``theta`` is the
rotation about y (``theta > 0`` pitches the nose **down**, as in the half-car), roll ``phi``
the rotation about x (``phi > 0`` lifts the left side). With small angles the body point
above corner ``c`` moves by

    x_bc = zb + l_c*theta + y_c*phi     l_c = -a front, +b rear;  y_c = +t/2 left, -t/2 right

(``t`` the track width of the corner's axle). Per corner ``d_c = x_bc - x1c``,
``dd_c = vb + l_c*omega_theta + y_c*omega_phi - v1c``, and ``F_c`` the suspension's force in
tension (``Phi_c + r2c*dd_c`` for the paper's):

    m1c * dv1c/dt = -k1c*(x1c - h_c) - r1c*(v1c - hdot_c) + F_c + B_c - u_c
    m2  * dvb/dt  = sum_c (u_c - F_c)
    Iyy * domega_theta/dt = sum_c l_c*(u_c - F_c)
    Ixx * domega_phi/dt   = sum_c y_c*(u_c - F_c) - t_f*B_fl - t_r*B_rl

The anti-roll bar of an axle, of roll stiffness ``K`` [N m/rad], resists the twist between
the body's roll and the axle's: its force on the left wheel is
``B_l = K/t**2 * (d_l - d_r)`` (up), on the right wheel ``B_r = -B_l``, and their reactions on
the body make the roll moment ``-t*B_l`` (no heave or pitch). With the wheels held it adds
``K`` to the body's roll stiffness.

The road: a two-track road (ISO 8608 two-track, measured two-track, a one-sided bump:
:attr:`ridecontrol.roads.RoadProfile.right_track`) gives both tracks. On a single-track road
the left track is the road profile ``h``; the right track is ``right_track_gain``
times the same profile, ``right_track_offset`` metres further along (1 and 0 by default: the
same road under both sides; -1 a road that only rolls the car, 0 a flat right side). The rear
wheels meet their track one wheelbase after the front wheels, ``(a + b)/V`` later, flat at the
track's starting height until they reach it, as in the half-car.

With identical tracks (the default) the symmetric car never rolls, and each side is the
half-car that carries half the body: ``m2/2`` and ``Iyy/2`` (the tests use this).

State ``z = (x1fl, x1fr, x1rl, x1rr, zb, theta, phi, v1fl, v1fr, v1rl, v1rr, vb, omega_theta,
omega_phi, sfl, sfr, srl, srr)``; inputs ``u = (u_front_left, u_front_right, u_rear_left,
u_rear_right)`` [N]; road inputs ``w = (hfl, hfldot, hfr, hfrdot, hrl, hrldot, hrr, hrrdot)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import model_validator
from pydantic.dataclasses import dataclass

from ..elements import SuspensionParams
from ..elements.corner import add_corner_dfdp, add_corner_jac, add_corner_vjp, corner_weight  # noqa: F401  (the templates')
from ..params import STRICT, BoucWenParams, ConfigError, NonNegative, Positive, Real
from .base import Perturbation
from .car import Car
from .half_car import _tyre, later_track  # noqa: F401  (_tyre: a template helper, compiled with this file's constants)
from .quarter_car import STANDARD_GRAVITY

__all__ = ["FullCar", "FullCarParams", "STATE_NAMES"]

CORNERS = ("fl", "fr", "rl", "rr")
_WORDS = {"fl": "front left", "fr": "front right", "rl": "rear left", "rr": "rear right"}
_WHERE = {c: words.replace(" ", "_") for c, words in _WORDS.items()}  # in signal names
STATE_NAMES = (*(f"x1{c}" for c in CORNERS), "zb", "theta", "phi", *(f"v1{c}" for c in CORNERS), "vb",
               "omega_theta", "omega_phi", *(f"s{c}" for c in CORNERS))
STATE_UNITS = ("m",) * 5 + ("rad", "rad") + ("m/s",) * 5 + ("rad/s", "rad/s") + ("m",) * 4


@dataclass(frozen=True, config=STRICT)
class FullCarParams:
    """Body, corners, anti-roll bars and speed of the full car: a mid-size passenger car.

    Defaults: the half-car's (:class:`ridecontrol.models.HalfCarParams`) for both sides, so the
    body is twice the half-car's, ``m2 = 1500 kg`` and ``Iyy = 2200 kg m**2``, and each corner
    is the half-car's corner of its axle. Roll: ``Ixx = 500 kg m**2`` (a roll dynamic index
    ``Ixx/(m2 (t/2)**2) = 0.55``: the body's mass lies mostly inboard of the wheels), track widths 1.55 m, and
    anti-roll bars of 25 and 10 kN m/rad front and rear: with the springs' roll stiffness
    (``k2 t**2/2``, 24 and 26.4 kN m/rad) the front axle takes 57 % of the 85 kN m/rad
    (the front bias of most cars), a roll gradient of 5 deg/g with a 0.5 m roll arm.
    """

    m2: Positive = 1500.0
    """Sprung mass, the whole body [kg]."""
    Iyy: Positive = 2200.0
    """Pitch moment of inertia of the sprung mass about its centre of mass [kg m**2]."""
    Ixx: Positive = 500.0
    """Roll moment of inertia of the sprung mass about its centre of mass [kg m**2]."""
    a: Positive = 1.2
    """Distance from the centre of mass forward to the front axle [m]."""
    b: Positive = 1.4
    """Distance from the centre of mass back to the rear axle [m]."""
    track_f: Positive = 1.55
    """Front track width, between the front wheels' centres; the centre of mass lies midway [m]."""
    track_r: Positive = 1.55
    """Rear track width [m]."""
    V: Positive = 20.0
    """Vehicle speed; the rear wheels meet the front wheels' road (a + b)/V later [m/s]."""
    m1f: Positive = 40.0
    """Unsprung mass of each front corner [kg]."""
    m1r: Positive = 40.0
    """Unsprung mass of each rear corner [kg]."""
    k1f: Positive = 200000.0
    """Front tyre stiffness [N/m]."""
    k1r: Positive = 200000.0
    """Rear tyre stiffness [N/m]."""
    r1f: NonNegative = 100.0
    """Front tyre damping [N s/m]."""
    r1r: NonNegative = 100.0
    """Rear tyre damping [N s/m]."""
    k2f: Positive = 20000.0
    """Front suspension (Bouc-Wen) stiffness, each corner [N/m]."""
    k2r: Positive = 22000.0
    """Rear suspension (Bouc-Wen) stiffness, each corner [N/m]."""
    r2f: NonNegative = 1500.0
    """Front suspension damping, each corner [N s/m]."""
    r2r: NonNegative = 1500.0
    """Rear suspension damping, each corner [N s/m]."""
    k_arb_f: NonNegative = 25000.0
    """Roll stiffness of the front anti-roll bar (its moment per radian of twist between body and axle) [N m/rad]; 0: none."""
    k_arb_r: NonNegative = 10000.0
    """Roll stiffness of the rear anti-roll bar [N m/rad]; 0: none."""
    right_track_gain: Real = 1.0
    """On a single-track road (a two-track road gives its own), the right track is this times the road profile (the left track): 1 the same road, -1 its mirror image (a road that only rolls the car), 0 a flat right side [-]."""
    right_track_offset: NonNegative = 0.0
    """The right track is the profile this far further along the road (reached offset/V later), flat at its start before [m]."""
    tyre: Literal["linear", "unilateral"] = "linear"
    """Tyre model: "linear" (it pulls on the road when unloaded) or "unilateral" (the total tyre force, static load included, cannot pull)."""
    bump_stop_travel: Positive | None = None
    """Suspension travel beyond which the bump stops act, at every corner [m]; no bump stops when omitted."""
    bump_stop_stiffness: Positive = 200000.0
    """Stiffness of the bump stops beyond their travel [N/m]."""
    seat_x: Real = 0.0
    """Position of the driver's seat ahead of the centre of mass [m], between the axles: the ISO 2631-1 ride metrics (a_w) are taken at the body point below it; 0, the default, is the centre of mass."""
    seat_y: Real = 0.0
    """Position of the driver's seat left of the centre of mass [m] (negative: right of it), within the track."""

    @model_validator(mode="after")
    def _seat_on_the_body(self):
        if not -self.b <= self.seat_x <= self.a:
            raise ValueError(f"seat_x: must lie between the axles, -b = {-self.b:g} m to a = {self.a:g} m, "
                             f"got {self.seat_x:g}")
        half = min(self.track_f, self.track_r) / 2
        if not -half <= self.seat_y <= half:
            raise ValueError(f"seat_y: must lie within the track, -{half:g} m to {half:g} m, got {self.seat_y:g}")
        return self

    @property
    def wheelbase(self) -> float:
        """``a + b`` [m]."""
        return self.a + self.b

    @property
    def delay(self) -> float:
        """Time for the rear wheels to reach the front wheels' road points, ``(a + b)/V`` [s]."""
        return (self.a + self.b) / self.V

    @property
    def right_delay(self) -> float:
        """Time for the right track to reach the left track's profile, ``right_track_offset/V`` [s]."""
        return self.right_track_offset / self.V

    def corner_geometry(self) -> tuple[tuple[float, float], ...]:
        """``(l_c, y_c)`` per corner fl, fr, rl, rr: the levers of pitch and roll at its body point [m]."""
        return ((-self.a, self.track_f / 2), (-self.a, -self.track_f / 2),
                (self.b, self.track_r / 2), (self.b, -self.track_r / 2))


# The car's packed parameters: body, one block of _NC values per corner (the half-car's block layout, which its
# _tyre reads, and the lateral lever), the bars' roll stiffnesses; each corner's packed suspension follows.
_M2, _IYY, _IXX, _CORNER0, _NC = 0, 1, 2, 3, 6
_LEVER, _M1, _K1, _R1, _STATIC, _LAT = range(_NC)  # offsets within a corner block
_BAR = _CORNER0 + 4 * _NC                           # front, rear
_SUSPENSION = _BAR + 2
# State indices: corner c has x1 at c, v1 at _V1 + c, its suspension's states from _IQ0 + c NQ on.
_ZB, _TH, _PH, _V1, _VB, _OM, _OP, _IQ0 = 4, 5, 6, 7, 11, 12, 13, 14

# Templates compiled per suspension (ridecontrol.elements.compile), which supplies the suspension's
# functions, NQ, NPACK, NP, PARAM_COLS, UNILATERAL (whether a tyre cannot pull) and N_PARAMETERS.


def _corner(c, z, p):
    """Corner ``c``: its parameter block, levers, deflection and rate, and where its suspension's
    states and packed parameters start."""
    q = _CORNER0 + _NC * c
    lever, lat = p[q + _LEVER], p[q + _LAT]
    d = z[_ZB] + lever * z[_TH] + lat * z[_PH] - z[c]
    dd = z[_VB] + lever * z[_OM] + lat * z[_OP] - z[_V1 + c]
    return q, lever, lat, d, dd, _IQ0 + c * NQ, _SUSPENSION + c * NPACK  # noqa: F821


def _geometry(c, lever, lat, m1, p):
    """The corner's deflection and rate as rows of z, and the rows its force enters with their factors."""
    return ((c, _ZB, _TH, _PH), (-1.0, 1.0, lever, lat), (_V1 + c, _VB, _OM, _OP), (-1.0, 1.0, lever, lat),
            (_V1 + c, _VB, _OM, _OP), (1.0 / m1, -1.0 / p[_M2], -lever / p[_IYY], -lat / p[_IXX]))


def _bar(axle, z, p):
    """The axle's anti-roll bar: its force on the left wheel (up; the right wheel's is opposite), its rate
    ``K/t**2`` and ``d/dK`` of the force, the twist ``d_l - d_r`` as rows of z, the rows the force enters
    with their factors. It is a linear spring between the corners' deflections: the corner helpers take it
    as a force without states or input, of partials ``(rate, 0, 0)``."""
    left = 2 * axle
    ql, qr = _CORNER0 + _NC * left, _CORNER0 + _NC * (left + 1)
    width = p[ql + _LAT] - p[qr + _LAT]
    twist = width * z[_PH] - z[left] + z[left + 1]
    rate = p[_BAR + axle] / (width * width)
    return (rate * twist, rate, twist / (width * width), (left, left + 1, _PH), (-1.0, 1.0, width),
            (_V1 + left, _V1 + left + 1, _OP), (1.0 / p[ql + _M1], -1.0 / p[qr + _M1], -width / p[_IXX]))


def _rhs(z, u, w, p, out):
    force = 0.0   # on the body, upward
    pitch = 0.0   # on the body, positive pitching the nose down
    roll = 0.0    # on the body, positive lifting the left side
    for c in range(4):
        q, lever, lat, d, dd, iq, ip = _corner(c, z, p)
        f = suspension_force(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        tyre, _ = _tyre(c, q, z, w, p)
        force -= f
        pitch -= lever * f
        roll -= lat * f
        out[c] = z[_V1 + c]
        out[_V1 + c] = (tyre + f) / p[q + _M1]
        suspension_rates(d, dd, u[c], z, iq, p, ip, out)  # noqa: F821
    out[_ZB] = z[_VB]
    out[_TH] = z[_OM]
    out[_PH] = z[_OP]
    out[_VB] = force / p[_M2]
    out[_OM] = pitch / p[_IYY]
    out[_OP] = roll / p[_IXX]
    for axle in range(2):
        bar, _, _, _, _, rows, coefs = _bar(axle, z, p)
        for k in range(3):
            out[rows[k]] += coefs[k] * bar


def _jac(z, u, w, p, dfdz, dfdu):
    dfdz[:, :] = 0.0
    dfdu[:, :] = 0.0
    dfdz[_ZB, _VB] = 1.0
    dfdz[_TH, _OM] = 1.0
    dfdz[_PH, _OP] = 1.0
    for c in range(4):
        q, lever, lat, d, dd, iq, ip = _corner(c, z, p)
        m1, iv = p[q + _M1], _V1 + c
        dfdz[c, iv] = 1.0
        if _tyre(c, q, z, w, p)[1]:
            dfdz[iv, c] -= p[q + _K1] / m1
            dfdz[iv, iv] -= p[q + _R1] / m1
        fp = suspension_force_partials(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        rp = suspension_rate_partials(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        dcols, dcoefs, vcols, vcoefs, frows, fcoefs = _geometry(c, lever, lat, m1, p)
        add_corner_jac(fp, rp, iq, NQ, c, dcols, dcoefs, vcols, vcoefs, frows, fcoefs, dfdz, dfdu)  # noqa: F821
    for axle in range(2):
        _, rate, _, dcols, dcoefs, frows, fcoefs = _bar(axle, z, p)
        add_corner_jac((rate, 0.0, 0.0), (0.0,), 0, 0, 0, dcols, dcoefs, dcols, (0.0, 0.0, 0.0), frows, fcoefs,
                       dfdz, dfdu)


def _vjp(z, u, w, p, lam, zbar, ubar):
    zbar[:] = 0.0
    ubar[:] = 0.0
    zbar[_VB] = lam[_ZB]
    zbar[_OM] = lam[_TH]
    zbar[_OP] = lam[_PH]
    for c in range(4):
        q, lever, lat, d, dd, iq, ip = _corner(c, z, p)
        m1, iv = p[q + _M1], _V1 + c
        zbar[iv] += lam[c]
        if _tyre(c, q, z, w, p)[1]:
            zbar[c] -= p[q + _K1] / m1 * lam[iv]
            zbar[iv] -= p[q + _R1] / m1 * lam[iv]
        dcols, dcoefs, vcols, vcoefs, frows, fcoefs = _geometry(c, lever, lat, m1, p)
        by = suspension_vjp(d, dd, u[c], z, iq, p, ip, corner_weight(lam, frows, fcoefs), lam)  # noqa: F821
        add_corner_vjp(by, iq, NQ, c, dcols, dcoefs, vcols, vcoefs, zbar, ubar)  # noqa: F821
    for axle in range(2):
        _, rate, _, dcols, dcoefs, frows, fcoefs = _bar(axle, z, p)
        add_corner_vjp((corner_weight(lam, frows, fcoefs) * rate, 0.0, 0.0), 0, 0, 0, dcols, dcoefs, dcols,
                       (0.0, 0.0, 0.0), zbar, ubar)


def _dfdp(z, u, w, p, out):
    """``df/dtheta`` for ``theta`` = :attr:`FullCar.parameters`: the body's, tyres' and bars' here, the
    suspensions' through their elements (the derivative of ``sign()`` taken as zero)."""
    out[:, :] = 0.0
    force = 0.0
    pitch = 0.0
    roll = 0.0
    span = abs(p[_CORNER0 + _LEVER]) + abs(p[_CORNER0 + 2 * _NC + _LEVER])
    full = out.shape[1] >= N_PARAMETERS  # noqa: F821
    for c in range(4):
        q, lever, lat, d, dd, iq, ip = _corner(c, z, p)
        m1, iv, axle = p[q + _M1], _V1 + c, c // 2
        f = suspension_force(d, dd, u[c], z, iq, p, ip)  # noqa: F821
        tyre, contact = _tyre(c, q, z, w, p)
        if contact:
            out[iv, _D_K1 + axle] += -(z[c] - w[2 * c]) / m1
            out[iv, _D_R1 + axle] += -(z[iv] - w[2 * c + 1]) / m1
        else:  # the tyre force is -static = -(m2 share + m1) g, the body's share half its axle's
            share = 0.5 * abs(p[_CORNER0 + _NC * 2 * (1 - axle) + _LEVER]) / span
            out[iv, _D_M1 + axle] -= STANDARD_GRAVITY / m1
            out[iv, _D_M2] -= share * STANDARD_GRAVITY / m1
        bar = _bar(axle, z, p)[0] * (1.0 if c % 2 == 0 else -1.0)
        out[iv, _D_M1 + axle] -= (tyre + f + bar) / (m1 * m1)
        force -= f
        pitch -= lever * f
        roll -= lat * f
        pp = suspension_param_partials(d, dd, u[c], z, iq, p, ip, full)  # noqa: F821
        _, _, _, _, frows, fcoefs = _geometry(c, lever, lat, m1, p)
        add_corner_dfdp(pp, iq, NQ, NP, PARAM_COLS[c], frows, fcoefs, out)  # noqa: F821
    for axle in range(2):
        bar, _, by_k, _, _, frows, fcoefs = _bar(axle, z, p)
        roll += fcoefs[2] * p[_IXX] * bar
        add_corner_dfdp((by_k,), 0, 0, 1, (_D_ARB + axle,), frows, fcoefs, out)
    out[_VB, _D_M2] = -force / (p[_M2] * p[_M2])
    out[_OM, _D_IYY] = -pitch / (p[_IYY] * p[_IYY])
    out[_OP, _D_IXX] = -roll / (p[_IXX] * p[_IXX])


# Columns of dfdp for the car's own parameters, in the order of FullCar.parameters (per-axle pairs front, rear).
_D_M2, _D_IYY, _D_IXX, _D_M1, _D_K1, _D_R1, _D_ARB = 0, 1, 2, 3, 5, 7, 13


def _corner_keys(key: str) -> tuple[str, str, str, str]:
    """A per-axle key for each corner fl, fr, rl, rr: ``"vehicle.k2"`` -> ``k2f, k2f, k2r, k2r``."""
    return (f"{key}f",) * 2 + (f"{key}r",) * 2


class FullCar(Car):
    """Full car (heave, pitch, roll, four wheels) with Bouc-Wen suspensions and anti-roll bars.

    Parameters
    ----------
    vehicle : FullCarParams
        Body, corner, bar and speed data; defaults to the half-car's car, both sides.
    bouc_wen : BoucWenParams
        Shape of the hysteresis, the same at every corner (the stiffnesses ``k2f``, ``k2r``
        scale it per axle); defaults to the paper's Table 1.
    suspension : SuspensionParams
        The elements of each corner; the paper's by default.

    Notes
    -----
    The three-dimensional extension of the half-car of Guida and Pappalardo's (2013)
    quarter-car; see the module docstring for equations and sign conventions.
    """

    name = "full_car"
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    mechanical_state_names = STATE_NAMES[:14]
    mechanical_state_units = STATE_UNITS[:14]
    corner_state_suffixes = CORNERS
    input_names = tuple(f"u_{_WHERE[c]}" for c in CORNERS)
    corners = tuple(f"_{_WHERE[c]}" for c in CORNERS)
    body_rotations = ("pitch", "roll")
    road_input_names = tuple(f"h{c}{rate}" for c in CORNERS for rate in ("", "dot"))
    signal_units = {**{f"h{c}": "m" for c in CORNERS}, **{f"h{c}dot": "m/s" for c in CORNERS},
                    "seat_acceleration": "m/s^2", "roll_acceleration": "rad/s^2",
                    "anti_roll_bar_force_front": "N", "anti_roll_bar_force_rear": "N"}
    plot_signals = (("hfl", "hfr"), ("x1fl", "x1fr", "x1rl", "x1rr"), "zb", "theta", "phi")
    response_panels = (*((f"x1{c}", f"h{c}") for c in CORNERS), ("zb", None), ("theta", None), ("phi", None))
    identification_loop = ("deflection_front_left", "restoring_force_front_left")
    signal_labels = {**{f"x1{c}": f"{_WORDS[c]} wheel $x_{{1{c}}}$" for c in CORNERS},
                     **{f"h{c}": f"{_WORDS[c]} road $h_{{{c}}}$" for c in CORNERS},
                     **{f"u_{_WHERE[c]}": f"{_WORDS[c]} actuator force $u_{{{c}}}$" for c in CORNERS},
                     **{f"deflection_{_WHERE[c]}": f"{_WORDS[c]} suspension deflection" for c in CORNERS},
                     **{f"restoring_force_{_WHERE[c]}": rf"{_WORDS[c]} restoring force $\Phi_{{{c}}}$" for c in CORNERS},
                     "zb": "body heave $z_b$", "theta": r"body pitch $\theta$ (nose down)",
                     "phi": r"body roll $\phi$ (left up)", "body_acceleration": "body heave acceleration"}
    perturbations = (
        Perturbation("mass_change", "m2", "sprung mass m2, Iyy and Ixx", ("vehicle.m2", "vehicle.Iyy", "vehicle.Ixx")),
        Perturbation("tyre_change", "k1", "tyre stiffnesses k1f, k1r", ("vehicle.k1f", "vehicle.k1r")),
        Perturbation("hysteresis_change", "hysteresis", "Bouc-Wen beta, gamma", ("bouc_wen.beta", "bouc_wen.gamma")),
    )
    sections = {"vehicle": FullCarParams, "bouc_wen": BoucWenParams, "suspension": SuspensionParams}
    #: each corner starts like the paper's quarter-car: wheels 1 mm and 0.03 m/s, body 2 mm and 0.04 m/s
    default_initial_state = (0.001,) * 4 + (0.002, 0.0, 0.0) + (0.03,) * 4 + (0.04, 0.0, 0.0) + (0.001,) * 4
    #: the geometry (a, b, tracks, V) is not among them: it also sets the roads' delays
    parameters = ("vehicle.m2", "vehicle.Iyy", "vehicle.Ixx", "vehicle.m1f", "vehicle.m1r", "vehicle.k1f",
                  "vehicle.k1r", "vehicle.r1f", "vehicle.r1r", "vehicle.k2f", "vehicle.k2r", "vehicle.r2f",
                  "vehicle.r2r", "vehicle.k_arb_f", "vehicle.k_arb_r",
                  "bouc_wen.alpha", "bouc_wen.a", "bouc_wen.beta", "bouc_wen.gamma", "bouc_wen.p")
    template_helpers = ("_corner", "_tyre", "_geometry", "_bar")
    element_keys = {
        "bouc_wen": {"k": _corner_keys("vehicle.k2"), "alpha": "bouc_wen.alpha", "a": "bouc_wen.a",
                     "beta": "bouc_wen.beta", "gamma": "bouc_wen.gamma", "p": "bouc_wen.p"},
        "linear_damper": {"r": _corner_keys("vehicle.r2")},
        "bump_stop": {"travel": "vehicle.bump_stop_travel", "stiffness": "vehicle.bump_stop_stiffness"},
    }

    def __init__(self, vehicle: FullCarParams | None = None, bouc_wen: BoucWenParams | None = None,
                 suspension: SuspensionParams | None = None):
        self.vehicle = vehicle or FullCarParams()
        self.bouc_wen = bouc_wen or BoucWenParams()
        self._init_suspensions(suspension)

    def __repr__(self):
        return f"FullCar(vehicle={self.vehicle!r}, bouc_wen={self.bouc_wen!r}, suspension={self.suspension!r})"

    def _axle(self, c: int) -> tuple[float, float, float]:
        """``(m1, k1, r1)`` of corner ``c``'s axle."""
        v = self.vehicle
        return ((v.m1f, v.k1f, v.r1f), (v.m1r, v.k1r, v.r1r))[c // 2]

    def _car_pack(self) -> np.ndarray:
        v = self.vehicle
        corners = [[lever, *self._axle(c), static, lat]
                   for c, ((lever, lat), static) in enumerate(zip(v.corner_geometry(), self.static_tyre_loads))]
        return np.array([v.m2, v.Iyy, v.Ixx, *np.ravel(corners), v.k_arb_f, v.k_arb_r])

    def template_constants(self) -> dict:
        return super().template_constants() | {"UNILATERAL": self.vehicle.tyre == "unilateral",
                                               "N_PARAMETERS": len(self.parameters)}

    def _corner_rows(self, body: tuple[int, int, int], wheel: int | None) -> np.ndarray:
        """Per corner, the row ``body[0] + l_c body[1] + y_c body[2] (- wheel state)``."""
        rows = np.zeros((4, self.n_states))
        for c, (lever, lat) in enumerate(self.vehicle.corner_geometry()):
            rows[c, list(body)] = (1.0, lever, lat)
            if wheel is not None:
                rows[c, wheel + c] = -1.0
        return rows

    def deflection_matrix(self):
        """``d_c = zb + l_c theta + y_c phi - x1c``."""
        return self._corner_rows((_ZB, _TH, _PH), 0)

    def body_velocity_matrix(self):
        """``vb + l_c omega_theta + y_c omega_phi``: the body's vertical velocity above each wheel."""
        return self._corner_rows((_VB, _OM, _OP), None)

    def deflection_rate_matrix(self):
        """``dd_c = vb + l_c omega_theta + y_c omega_phi - v1c``."""
        return self._corner_rows((_VB, _OM, _OP), _V1)

    @property
    def measurable_outputs(self) -> dict:
        """Deflections and their rates per corner (rows of ``z``); heave, pitch, roll, wheel accelerations (rows of ``dz/dt``)."""
        none, eye = np.zeros(self.n_states), np.eye(self.n_states)
        rows = {}
        for c, (d, rate) in enumerate(zip(self.deflection_matrix(), self.deflection_rate_matrix())):
            where = self.corners[c]
            rows[f"deflection{where}"] = (d, none)
            rows[f"deflection_rate{where}"] = (rate, none)
            rows[f"wheel_acceleration{where}"] = (none, eye[_V1 + c])
        rows["body_acceleration"] = (none, eye[_VB])
        rows["pitch_acceleration"] = (none, eye[_OM])
        rows["roll_acceleration"] = (none, eye[_OP])
        return rows

    def tyre_load_matrices(self):
        """``-k1c (x1c - hc) - r1c (v1c - hcdot)`` per corner."""
        Cz, Cw = np.zeros((4, self.n_states)), np.zeros((4, len(self.road_input_names)))
        for c in range(4):
            _, k1, r1 = self._axle(c)
            Cz[c, c], Cz[c, _V1 + c] = -k1, -r1
            Cw[c, 2 * c], Cw[c, 2 * c + 1] = k1, r1
        return Cz, Cw

    def _tracks(self) -> tuple[tuple[float, float], ...]:
        """``(gain, delay)`` of each corner's track against the road profile at the front left wheel
        (a single-track road's stand-in for the right track)."""
        v = self.vehicle
        g, tau = v.right_track_gain, v.right_delay
        return (1.0, 0.0), (g, tau), (1.0, v.delay), (g, tau + v.delay)

    def _track_roads(self, road) -> tuple[tuple[object, float, float], ...]:
        """``(track, gain, delay)`` per corner: the road's own tracks when it has two, else the road
        with the right track's gain and offset (:meth:`_tracks`)."""
        right = road.right_track
        if right is None:
            return tuple((road, gain, delay) for gain, delay in self._tracks())
        v = self.vehicle
        if v.right_track_gain != 1.0 or v.right_track_offset != 0.0:
            raise ConfigError("vehicle.right_track_gain", f"the {road.kind} road gives the right track; remove "
                                                          "[vehicle] right_track_gain and right_track_offset")
        return (road, 1.0, 0.0), (right, 1.0, 0.0), (road, 1.0, v.delay), (right, 1.0, v.delay)

    def road_input_transfer(self, s):
        """``(h_c, h_cdot) = g_c (1, s) e^(-s tau_c) H(s)`` per corner: ``g_c`` the right track's gain on the
        right, ``tau_c`` the right track's and the rear wheels' delays."""
        s = np.asarray(s)
        rows = []
        for gain, delay in self._tracks():
            factor = gain * np.exp(-s * delay)
            rows += [factor, s * factor]
        return np.vstack(rows)

    def road_inputs(self, road, t):
        """``w`` at ``t``: each corner's track, the rear wheels on the front wheels' ``(a + b)/V`` later.
        A two-track road (``road.right_track``) gives the right track; a single-track road is the left
        track and, scaled and offset (``right_track_gain``, ``right_track_offset``), the right.

        The left front wheel stands at the road's start at ``t = 0``; a wheel that meets its track
        later rolls on flat road at the track's starting height until then (as the half-car's rear).
        """
        t = np.asarray(t, dtype=float)
        columns = []
        for track, gain, delay in self._track_roads(road):
            h, hdot = (track.h(t), track.hdot(t)) if delay == 0.0 else later_track(track, t, delay)
            columns += [gain * h, gain * hdot]
        return np.column_stack(columns)

    @property
    def static_tyre_loads(self) -> tuple[float, float, float, float]:
        """Tyre load of each corner at rest [N]: half its axle's share of the body's weight (the lever rule), plus the wheel's."""
        v = self.vehicle
        front = 0.5 * v.m2 * v.b / (v.a + v.b) + v.m1f
        rear = 0.5 * v.m2 * v.a / (v.a + v.b) + v.m1r
        return tuple(STANDARD_GRAVITY * m for m in (front, front, rear, rear))

    def anti_roll_bar_forces(self, z) -> tuple[np.ndarray, np.ndarray]:
        """The front and rear bars' forces on their left wheels along ``z`` (n, nz), up [N]; the right wheels' are opposite."""
        v = self.vehicle
        D = self.deflection_matrix()
        return tuple(k / t**2 * (z @ (D[2 * axle] - D[2 * axle + 1]))
                     for axle, (k, t) in enumerate(((v.k_arb_f, v.track_f), (v.k_arb_r, v.track_r))))

    def outputs(self, z, u, w):
        """Per-corner suspension and tyre signals, body heave, pitch and roll accelerations.

        ``z`` (n, nz), ``u`` (n, 4), ``w`` (n, 8), all at the same instants. Corner signals carry
        the suffixes of :attr:`corners` (``_front_left`` ...): ``deflection`` ``x_bc - x1c`` [m],
        ``deflection_rate`` [m/s], each element's force, ``restoring_force`` ``Phi_c`` and
        ``suspension_force`` ``Phi_c + r2c dd_c`` [N] (compression positive on the wheel),
        ``tyre_load`` (dynamic, positive pushing the wheel up) [N], ``body_acceleration`` of the
        body point above the wheel and ``wheel_acceleration`` [m/s**2]. Axles:
        ``anti_roll_bar_force_front``/``_rear``, the bar's force on the left wheel [N]. Body:
        ``body_acceleration`` (heave at the centre of mass) [m/s**2], ``pitch_acceleration`` and
        ``roll_acceleration`` [rad/s**2], and ``seat_acceleration``, the vertical acceleration of
        the body below the driver's seat (``[vehicle] seat_x``, ``seat_y``) [m/s**2].
        """
        v = self.vehicle
        bars = self.anti_roll_bar_forces(z)
        D, V = self.deflection_matrix(), self.deflection_rate_matrix()
        Cz, Cw = self.tyre_load_matrices()
        out = {"anti_roll_bar_force_front": bars[0], "anti_roll_bar_force_rear": bars[1]}
        force, pitch, roll = np.zeros(len(z)), np.zeros(len(z)), np.zeros(len(z))
        for c, ((lever, lat), where) in enumerate(zip(v.corner_geometry(), self.corners)):
            d, dd = z @ D[c], z @ V[c]
            forces = self.element_forces(c, d, dd, u[:, c], z)
            total = sum(forces.values())  # every element's, the actuator's (as it acts, lag included) among them
            tyre_load = z @ Cz[c] + w @ Cw[c]
            if v.tyre == "unilateral":  # the total tyre force, static load included, cannot pull
                tyre_load = np.maximum(tyre_load, -self.static_tyre_loads[c])
            bar = bars[c // 2] * (1.0 if c % 2 == 0 else -1.0)
            force -= total
            pitch -= lever * total
            roll -= lat * (total + bar)
            out |= {f"deflection{where}": d, f"deflection_rate{where}": dd,
                    **{f"{name}{where}": f for name, f in forces.items() if name != "actuator"},
                    f"suspension_force{where}": self.suspension_force(forces),
                    f"tyre_load{where}": tyre_load,
                    f"wheel_acceleration{where}": (tyre_load + total + bar) / self._axle(c)[0]}
        heave, pitch, roll = force / v.m2, pitch / v.Iyy, roll / v.Ixx
        out |= {"body_acceleration": heave, "pitch_acceleration": pitch, "roll_acceleration": roll,
                "seat_acceleration": heave - v.seat_x * pitch + v.seat_y * roll}
        for (lever, lat), where in zip(v.corner_geometry(), self.corners):
            out[f"body_acceleration{where}"] = heave + lever * pitch + lat * roll
        return out
