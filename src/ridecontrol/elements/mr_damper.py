"""The semi-active magnetorheological (MR) damper: the phenomenological model of Spencer, Dyke,
Sain and Carlson, "Phenomenological model of a magnetorheological damper", J. Eng. Mech. 123(3),
230-238, 1997 (their "modified Bouc-Wen" model, eqs. 8-14), as a force element.

With ``x = d`` the damper's extension (the corner's deflection, body minus wheel) and
``u`` the filtered voltage:

    F     = c1(u) ydot + k1 (x - x0)                                   (force, in tension)
    ydot  = (alpha(u) z + c0(u) xdot + k0 (x - y)) / (c0(u) + c1(u))    (internal displacement)
    zdot  = -gamma |xdot - ydot| z |z|**(n-1) - beta (xdot - ydot) |z|**n + A (xdot - ydot)
    udot  = -eta (u - v)                                                (the current driver's filter)
    alpha(u) = alpha_a + alpha_b u,   c1(u) = c1a + c1b u,   c0(u) = c0a + c0b u

``F`` resists extension, so it is the element's tension ``f`` (``-f`` on the body, ``+f`` on the
wheel). The corner's input is the voltage command ``v`` [V]; the driver delivers
``sat(v) = min(max(v, 0), v_max)``, so a command outside ``[0, v_max]`` acts as its bound. That
box is the car's input range (``Model.input_range``), which the optimisers keep.

The defaults are the paper's identified parameters (its table of the parameters of the
generalised model, for the Lord Corporation's prototype damper, about 1.5 kN at 2.25 V), in the
paper's units and here in SI. The stored copy of the paper (the authors' preprint, "To appear in
the ASCE Journal of Engineering Mechanics") gave only its opening pages to this project's search
tool, so the values below are the published table's as recalled and widely reproduced, not
re-read from that copy: check them against the paper before relying on the last digit.

    c0a = 21.0 N s/cm = 2100 N s/m         c0b = 3.50 N s/(cm V) = 350 N s/(m V)
    k0  = 46.9 N/cm   = 4690 N/m
    c1a = 283 N s/cm  = 28300 N s/m        c1b = 2.95 N s/(cm V) = 295 N s/(m V)
    k1  = 5.00 N/cm   = 500 N/m            x0  = 14.3 cm (here 0 by default, see below)
    alpha_a = 140 N/cm = 14000 N/m         alpha_b = 695 N/(cm V) = 69500 N/(m V)
    gamma = beta = 363 cm**-2 = 3.63e6 m**-2,   A = 301,   n = 2,   eta = 190 1/s

``x0`` is the initial displacement of the accumulator spring ``k1``: the constant force
``-k1 x0`` of the accumulator's gas. A car measures ``d`` from its static equilibrium, where that
force is carried with the weight, so the default here is ``x0 = 0``; the paper's loops
(examples/spencer_loops.py) set ``x0 = 0.143 m``. The paper's voltage range is 0 to 2.25 V
(``v_max``).

**Scaling to a passenger-car corner.** ``force_scale`` ``sF`` and ``stroke_scale`` ``sx`` give
the damper whose force at the displacement history ``sx x(t)`` is ``sF`` times the paper's at
``x(t)``, voltage for voltage (exactly; the test checks it): forces are ``sF`` times larger,
displacements and velocities ``sx`` times larger, times unchanged. Physically ``sF`` is a
larger piston and MR valve (the yield force ``c1/(c0 + c1) alpha z_max`` scales with it), and
``sx`` a longer pre-yield travel and a softer viscous law (the post-yield damping
``c0 c1/(c0 + c1)`` scales with ``sF/sx``). In the equations, ``c0, c1, k0, k1, alpha`` are
multiplied by ``sF/sx``, ``x0`` and the states ``y, z`` by ``sx``, and ``gamma, beta`` by
``sx**-n``. :func:`corner_scaling` picks ``(sF, sx)`` from a yield force at ``v_max`` and a
post-yield damping at 0 V.

**Its states** ``(y, z, u)`` [m, m, V] stay states of the car in the LQR design
(``follows_deflection`` False): ``y`` relaxes towards ``x`` at the rate ``k0/(c0 + c1)`` and ``z``
follows the piston's motion relative to ``y`` (``z = A (x - y)`` near rest), neither integrates the
deflection rate alone, and the filtered voltage is a lag. The suspension's linear equivalent
(``Suspension.linear_equivalent``) leaves such elements out.

**Stiffness.** Near ``|z| = z_max`` the hysteresis relaxes at about ``2 (beta + gamma) |z| |xdot -
ydot|`` (some 2e4 1/s for the paper's damper at 24 cm/s): RK4 needs steps of order 1e-4 s.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass
from typing import Annotated

from ..kernels.jit import njit
from ..params import STRICT, NonNegative, Positive, Real
from .base import Element, register_element
from .bouc_wen import abs_pow, sign

__all__ = ["MRDamper", "MRDamperParams", "corner_scaling", "drive", "PAPER_X0"]

PAPER_X0 = 0.143
"""The paper's accumulator displacement ``x0`` [m] (14.3 cm)."""


@dataclass(frozen=True, config=STRICT)
class MRDamperParams:
    """Spencer et al. (1997), Table 1, in SI; and the scaling to a car's corner (module docstring)."""

    c0a: NonNegative = 2100.0
    """Viscous damping at large velocities, at 0 V [N s/m] (21.0 N s/cm)."""
    c0b: Real = 350.0
    """Its growth with the filtered voltage [N s/(m V)] (3.50 N s/(cm V))."""
    k0: NonNegative = 4690.0
    """Stiffness at large velocities [N/m] (46.9 N/cm)."""
    c1a: Positive = 28300.0
    """Viscous damping of the roll-off at low velocities, at 0 V [N s/m] (283 N s/cm)."""
    c1b: Real = 295.0
    """Its growth with the filtered voltage [N s/(m V)] (2.95 N s/(cm V))."""
    k1: NonNegative = 500.0
    """Accumulator stiffness [N/m] (5.00 N/cm)."""
    x0: Real = 0.0
    """Initial displacement of the accumulator spring [m]; the paper's 14.3 cm is PAPER_X0 (module docstring)."""
    alpha_a: NonNegative = 14000.0
    """Evolutionary (Bouc-Wen) stiffness at 0 V [N/m] (140 N/cm)."""
    alpha_b: Real = 69500.0
    """Its growth with the filtered voltage [N/(m V)] (695 N/(cm V))."""
    gamma: Real = 3.63e6
    """Bouc-Wen gamma, the term in |xdot - ydot| [1/m**n] (363 cm**-2)."""
    beta: Real = 3.63e6
    """Bouc-Wen beta, the term in (xdot - ydot) [1/m**n] (363 cm**-2)."""
    A: Real = 301.0
    """Bouc-Wen A [-]."""
    n: Annotated[Real, Field(ge=1)] = 2.0
    """Bouc-Wen exponent [-], >= 1."""
    eta: Positive = 190.0
    """Rate of the first-order filter of the command voltage [1/s]."""
    v_max: Positive = 2.25
    """Highest voltage the driver delivers [V] (the paper's loops go to 2.25 V)."""
    force_scale: Positive = 1.0
    """sF: forces sF times the paper damper's (a larger piston and valve) [-]."""
    stroke_scale: Positive = 1.0
    """sx: displacements and velocities sx times the paper's for the same force/sF [-]."""


_C0A, _C0B, _K0, _C1A, _C1B, _K1, _X0, _ALA, _ALB, _GAM, _BET, _A, _N, _ETA, _VMAX, _SF, _SX = range(17)
_NPHYS = 17
# derived: s = sF/sx; the effective coefficients; g = sx**-n; log(sx)
(_S, _EC0A, _EC0B, _EC1A, _EC1B, _EALA, _EALB, _EK0, _EK1, _EX0, _EGAM, _EBET, _LOGSX) = range(17, 30)


@njit(error_model="numpy")
def _coefficients(u, p, ip):
    """``(c0, c1, alpha)`` at the filtered voltage ``u``, scaled."""
    return (p[ip + _EC0A] + p[ip + _EC0B] * u, p[ip + _EC1A] + p[ip + _EC1B] * u,
            p[ip + _EALA] + p[ip + _EALB] * u)


@njit(error_model="numpy")
def _ydot(d, dd, z, iq, p, ip):
    c0, c1, alpha = _coefficients(z[iq + 2], p, ip)
    return (alpha * z[iq + 1] + c0 * dd + p[ip + _EK0] * (d - z[iq])) / (c0 + c1)


@njit(error_model="numpy")
def _saturated(v, p, ip):
    return min(max(v, 0.0), p[ip + _VMAX])


@njit(error_model="numpy")
def _force(d, dd, u, z, iq, p, ip):
    c0, c1, alpha = _coefficients(z[iq + 2], p, ip)
    return c1 * _ydot(d, dd, z, iq, p, ip) + p[ip + _EK1] * (d - p[ip + _EX0])


@njit(error_model="numpy")
def _zdot(zz, w, p, ip):
    """The Bouc-Wen law in the relative velocity ``w = xdot - ydot``."""
    return (p[ip + _A] - (p[ip + _EGAM] * sign(zz) * sign(w) + p[ip + _EBET]) * abs_pow(zz, p[ip + _N])) * w


@njit(error_model="numpy")
def _rates(d, dd, u, z, iq, p, ip):
    yd = _ydot(d, dd, z, iq, p, ip)
    return (yd, _zdot(z[iq + 1], dd - yd, p, ip), -p[ip + _ETA] * (z[iq + 2] - _saturated(u, p, ip)))


@njit(error_model="numpy")
def _ydot_partials(d, dd, z, iq, p, ip):
    """``ydot`` and its partials in ``(d, dd, y, z, u)``."""
    uf = z[iq + 2]
    c0, c1, alpha = _coefficients(uf, p, ip)
    den = c0 + c1
    k0 = p[ip + _EK0]
    yd = (alpha * z[iq + 1] + c0 * dd + k0 * (d - z[iq])) / den
    du = (p[ip + _EALB] * z[iq + 1] + p[ip + _EC0B] * dd - yd * (p[ip + _EC0B] + p[ip + _EC1B])) / den
    return yd, k0 / den, c0 / den, -k0 / den, alpha / den, du


@njit(error_model="numpy")
def _z_partials(zz, w, p, ip):
    """``(dzdot/dw, dzdot/dz)``, the derivative of ``sign()`` taken as zero."""
    c = p[ip + _EGAM] * sign(zz) * sign(w) + p[ip + _EBET]
    zp = abs_pow(zz, p[ip + _N])
    return p[ip + _A] - c * zp, (-c * p[ip + _N] * (zp / zz) * w if zz != 0.0 else 0.0)


@njit(error_model="numpy")
def _force_partials(d, dd, u, z, iq, p, ip):
    c1 = p[ip + _EC1A] + p[ip + _EC1B] * z[iq + 2]
    yd, yd_d, yd_dd, yd_y, yd_z, yd_u = _ydot_partials(d, dd, z, iq, p, ip)
    return (c1 * yd_d + p[ip + _EK1], c1 * yd_dd, 0.0, c1 * yd_y, c1 * yd_z, c1 * yd_u + p[ip + _EC1B] * yd)


@njit(error_model="numpy")
def _rate_partials(d, dd, u, z, iq, p, ip):
    yd, yd_d, yd_dd, yd_y, yd_z, yd_u = _ydot_partials(d, dd, z, iq, p, ip)
    hw, hz = _z_partials(z[iq + 1], dd - yd, p, ip)
    eta = p[ip + _ETA]
    # the driver's saturation: one-sided, the derivative inside [0, v_max] kept at both bounds
    dv = eta if 0.0 <= u <= p[ip + _VMAX] else 0.0
    return (yd_d, yd_dd, 0.0, yd_y, yd_z, yd_u,
            -hw * yd_d, hw * (1.0 - yd_dd), 0.0, -hw * yd_y, hz - hw * yd_z, -hw * yd_u,
            0.0, 0.0, dv, 0.0, 0.0, -eta)


@njit(error_model="numpy")
def _through_ydot(out, k, dc0, dc1, dal, dk0, y_c0, y_c1, y_al, y_k0, yd, c1, hw):
    """Column ``k`` of a parameter that moves the effective ``(c0, c1, alpha, k0)`` by ``(dc0, dc1, dal, dk0)``."""
    dy = y_c0 * dc0 + y_c1 * dc1 + y_al * dal + y_k0 * dk0
    out[k] = dc1 * yd + c1 * dy
    out[_NPHYS + k] = dy
    out[2 * _NPHYS + k] = -hw * dy


@njit(error_model="numpy")
def _param_partials(d, dd, u, z, iq, p, ip, full):
    """Rows ``f, ydot, zdot, udot``, each over the 17 parameters (``full`` False skips the exponent's log)."""
    y, zz, uf = z[iq], z[iq + 1], z[iq + 2]
    s = p[ip + _S]
    c0, c1, alpha = _coefficients(uf, p, ip)
    den = c0 + c1
    k1 = p[ip + _EK1]
    yd = (alpha * zz + c0 * dd + p[ip + _EK0] * (d - y)) / den
    w = dd - yd
    f = c1 * yd + k1 * (d - p[ip + _EX0])
    hw, _ = _z_partials(zz, w, p, ip)
    zp = abs_pow(zz, p[ip + _N])
    sg = sign(zz) * sign(w)
    h_gam, h_bet = -sg * zp * w, -zp * w          # dzdot / d(effective gamma, beta)
    gam_e, bet_e = p[ip + _EGAM], p[ip + _EBET]
    # ydot's partials in the effective c0, c1, alpha, k0
    y_c0, y_c1, y_al, y_k0 = w / den, -yd / den, zz / den, (d - y) / den
    out = np.zeros(4 * _NPHYS)
    # the parameters that act through ydot: their effective c0, c1, alpha, k0 derivatives
    _through_ydot(out, _C0A, s, 0.0, 0.0, 0.0, y_c0, y_c1, y_al, y_k0, yd, c1, hw)
    _through_ydot(out, _C0B, s * uf, 0.0, 0.0, 0.0, y_c0, y_c1, y_al, y_k0, yd, c1, hw)
    _through_ydot(out, _C1A, 0.0, s, 0.0, 0.0, y_c0, y_c1, y_al, y_k0, yd, c1, hw)
    _through_ydot(out, _C1B, 0.0, s * uf, 0.0, 0.0, y_c0, y_c1, y_al, y_k0, yd, c1, hw)
    _through_ydot(out, _ALA, 0.0, 0.0, s, 0.0, y_c0, y_c1, y_al, y_k0, yd, c1, hw)
    _through_ydot(out, _ALB, 0.0, 0.0, s * uf, 0.0, y_c0, y_c1, y_al, y_k0, yd, c1, hw)
    _through_ydot(out, _K0, 0.0, 0.0, 0.0, s, y_c0, y_c1, y_al, y_k0, yd, c1, hw)
    out[_K1] = s * (d - p[ip + _EX0])
    out[_X0] = -k1 * p[ip + _SX]
    sxn = p[ip + _SX] ** -p[ip + _N]
    out[2 * _NPHYS + _GAM] = h_gam * sxn
    out[2 * _NPHYS + _BET] = h_bet * sxn
    out[2 * _NPHYS + _A] = w
    if full:
        # the exponent: directly in |z|**n, and through g = sx**-n in the effective gamma, beta
        dz_n = 0.0
        if zz != 0.0:
            dz_n = -(gam_e * sg + bet_e) * zp * np.log(abs(zz)) * w
        out[2 * _NPHYS + _N] = dz_n - p[ip + _LOGSX] * (h_gam * gam_e + h_bet * bet_e)
    out[3 * _NPHYS + _ETA] = -(uf - _saturated(u, p, ip))
    out[3 * _NPHYS + _VMAX] = p[ip + _ETA] if u > p[ip + _VMAX] else 0.0
    # the scales: ydot is homogeneous of degree 0 in (c0, c1, alpha, k0), f of degree 1
    out[_SF] = f / p[ip + _SF]
    sx = p[ip + _SX]
    out[_SX] = -f / sx - k1 * p[ip + _X0]
    out[2 * _NPHYS + _SX] = -p[ip + _N] / sx * (h_gam * gam_e + h_bet * bet_e)
    return (out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], out[8], out[9], out[10], out[11],
            out[12], out[13], out[14], out[15], out[16], out[17], out[18], out[19], out[20], out[21], out[22],
            out[23], out[24], out[25], out[26], out[27], out[28], out[29], out[30], out[31], out[32], out[33],
            out[34], out[35], out[36], out[37], out[38], out[39], out[40], out[41], out[42], out[43], out[44],
            out[45], out[46], out[47], out[48], out[49], out[50], out[51], out[52], out[53], out[54], out[55],
            out[56], out[57], out[58], out[59], out[60], out[61], out[62], out[63], out[64], out[65], out[66],
            out[67])


@register_element
class MRDamper(Element):
    """The Spencer MR damper (see the module docstring): input the voltage command [V], states (y, z, u)."""

    name = "mr_damper"
    Params = MRDamperParams
    state_names = ("mr_y", "mr_z", "mr_u")
    state_units = ("m", "m", "V")
    input_unit = "V"
    follows_deflection = False
    force_signal = "mr_damper_force"
    force_label = "MR damper force"
    force = staticmethod(_force)
    rates = staticmethod(_rates)
    force_partials = staticmethod(_force_partials)
    rate_partials = staticmethod(_rate_partials)
    param_partials = staticmethod(_param_partials)

    def pack(self):
        b = self.params
        s = b.force_scale / b.stroke_scale
        g = b.stroke_scale ** -b.n
        return (b.c0a, b.c0b, b.k0, b.c1a, b.c1b, b.k1, b.x0, b.alpha_a, b.alpha_b, b.gamma, b.beta, b.A, b.n,
                b.eta, b.v_max, b.force_scale, b.stroke_scale,
                s, s * b.c0a, s * b.c0b, s * b.c1a, s * b.c1b, s * b.alpha_a, s * b.alpha_b, s * b.k0, s * b.k1,
                b.stroke_scale * b.x0, g * b.gamma, g * b.beta, math.log(b.stroke_scale))

    def input_range(self) -> tuple[float, float]:
        return 0.0, self.params.v_max

    def yield_force(self, volts: float) -> float:
        """``c1/(c0 + c1) alpha z_max`` at a steady voltage [N]: the force the hysteresis adds at large
        velocities, ``z_max = (A/(beta + gamma))**(1/n)`` its saturation."""
        b = self.params
        s = b.force_scale / b.stroke_scale
        c0, c1, alpha = (s * (b.c0a + b.c0b * volts), s * (b.c1a + b.c1b * volts), s * (b.alpha_a + b.alpha_b * volts))
        z_max = b.stroke_scale * (b.A / (b.beta + b.gamma)) ** (1.0 / b.n)
        return c1 / (c0 + c1) * alpha * z_max

    def post_yield_damping(self, volts: float) -> float:
        """``c0 c1/(c0 + c1)`` at a steady voltage [N s/m]: the slope of force on velocity past yield."""
        b = self.params
        s = b.force_scale / b.stroke_scale
        c0, c1 = s * (b.c0a + b.c0b * volts), s * (b.c1a + b.c1b * volts)
        return c0 * c1 / (c0 + c1)


def corner_scaling(yield_force: float, soft_damping: float, params: MRDamperParams | None = None) -> dict:
    """``{"force_scale": sF, "stroke_scale": sx}`` that give the damper ``params`` (the paper's by
    default) the yield force ``yield_force`` [N] at ``v_max`` and the post-yield damping
    ``soft_damping`` [N s/m] at 0 V: ``sF`` from the first, then ``sF/sx`` from the second."""
    params = params or MRDamperParams()
    base = MRDamper(MRDamperParams(**{**_fields(params), "force_scale": 1.0, "stroke_scale": 1.0}))
    sf = yield_force / base.yield_force(params.v_max)
    sx = sf * base.post_yield_damping(0.0) / soft_damping
    return {"force_scale": sf, "stroke_scale": sx}


def _fields(params) -> dict:
    return {name: getattr(params, name) for name in params.__dataclass_fields__}


def drive(element: MRDamper, times, displacement, velocity, volts: float, rtol: float = 1e-9):
    """The damper driven by a prescribed displacement ``displacement(t)`` [m] (its rate
    ``velocity(t)``) at a steady command ``volts``: the force and the states at ``times``, from
    rest with the filter already at the command (``solve_ivp``, Radau: the law is stiff).

    Returns ``(force, states)``, shapes ``(len(times),)`` and ``(len(times), 3)``.
    """
    from scipy.integrate import solve_ivp

    p = np.array(element.pack())
    times = np.asarray(times, dtype=float)

    def rhs(t, q):
        return np.array(element.rates(displacement(t), velocity(t), volts, q, 0, p, 0))

    def jac(t, q):
        rows = np.array(element.rate_partials(displacement(t), velocity(t), volts, q, 0, p, 0)).reshape(3, 6)
        return rows[:, 3:]

    q0 = np.array([displacement(times[0]), 0.0, min(max(volts, 0.0), element.params.v_max)])
    sol = solve_ivp(rhs, (times[0], times[-1]), q0, method="Radau", t_eval=times, jac=jac, rtol=rtol,
                    atol=[1e-12, 1e-12, 1e-9])
    if not sol.success:
        raise RuntimeError(sol.message)
    states = sol.y.T
    force = np.array([element.force(displacement(t), velocity(t), volts, q, 0, p, 0) for t, q in zip(times, states)])
    return force, states
