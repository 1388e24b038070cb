"""The Bouc-Wen benchmark system of Noel and Schoukens: one mass on a spring, a damper and a Bouc-Wen force.

    mL y'' + cL y' + kL y + z = u(t)
    z' = alpha y' - beta (gamma |y'| |z|**(nu - 1) z + delta y' |z|**nu)

with the displacement ``y`` [m], the hysteretic force ``z`` [N] and the applied force ``u``
[N], the model's one input (no road: ``road_input_names`` is empty and any configured road
is ignored). State ``(y, v, z)`` with ``v = y'``. Defaults are the benchmark's data:
``mL = 2 kg``, ``cL = 10 N s/m``, ``kL = 5e4 N/m``, ``alpha = 5e4 N/m``, ``beta = 1e3 1/m``,
``gamma = 0.8``, ``delta = -1.1``, ``nu = 1``.

With ``|z|**(nu-1) z = sign(z) |z|**nu`` the force law is ridecontrol's Bouc-Wen law
(:mod:`ridecontrol.elements.bouc_wen`) with ``a = alpha``, ``beta_rc = beta gamma``,
``gamma_rc = beta delta``, ``p = nu`` and the deflection rate ``y'``: the same compiled
functions serve both. It also shows that ``beta``, ``gamma`` and ``delta`` enter only as
the products ``beta gamma`` and ``beta delta``: the three are not separately identifiable,
and a fit takes ``beta`` as known (docs/identification.md).

References
----------
J.P. Noel, M. Schoukens, "Hysteretic benchmark with a dynamic nonlinearity", Workshop on
Nonlinear System Identification Benchmarks, Brussels, 2016, pp. 7-14.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass
from typing import Annotated

from ..params import STRICT, Positive, Real
from ..kernels.jit import njit, plain
from ..kernels.types import DFDP_SIGNATURE, JAC_SIGNATURE, RHS_SIGNATURE
from .base import Model
from ..elements.bouc_wen import abs_pow, hysteresis_partials, hysteresis_rate, sign

__all__ = ["BoucWenBenchmark", "BoucWenBenchmarkParams"]


@dataclass(frozen=True, config=STRICT)
class BoucWenBenchmarkParams:
    """The Bouc-Wen benchmark system (Noel and Schoukens, 2016)."""

    mL: Positive = 2.0
    """Mass [kg]."""
    cL: Positive = 10.0
    """Linear damping [N s/m]."""
    kL: Positive = 5e4
    """Linear stiffness [N/m]."""
    alpha: Positive = 5e4
    """Bouc-Wen stiffness alpha [N/m]."""
    beta: Positive = 1e3
    """Bouc-Wen beta [1/m]."""
    gamma: Real = 0.8
    """Bouc-Wen gamma [-]."""
    delta: Real = -1.1
    """Bouc-Wen delta [-]."""
    nu: Annotated[Real, Field(ge=1)] = 1.0
    """Bouc-Wen exponent nu [-], >= 1 (below 1 the law is not Lipschitz at z = 0)."""


_ML, _CL, _KL, _ALPHA, _BETA, _GAMMA, _DELTA, _NU, _INV_ML, _BG, _BD = range(11)


def _pack(b: BoucWenBenchmarkParams) -> np.ndarray:
    return np.array([b.mL, b.cL, b.kL, b.alpha, b.beta, b.gamma, b.delta, b.nu,
                     1.0 / b.mL, b.beta * b.gamma, b.beta * b.delta])


@njit(error_model="numpy")
def benchmark_rhs(z, u, w, p, out):
    y, v, force = z[0], z[1], z[2]
    out[0] = v
    out[1] = (u[0] - p[_KL] * y - p[_CL] * v - force) * p[_INV_ML]
    out[2] = hysteresis_rate(force, v, p[_ALPHA], p[_BG], p[_BD], p[_NU])


@njit(error_model="numpy")
def benchmark_jac(z, u, w, p, dfdz, dfdu):
    dfdz[:, :] = 0.0
    dfdz[0, 1] = 1.0
    dfdz[1, 0] = -p[_KL] * p[_INV_ML]
    dfdz[1, 1] = -p[_CL] * p[_INV_ML]
    dfdz[1, 2] = -p[_INV_ML]
    dfdz[2, 1], dfdz[2, 2] = hysteresis_partials(z[2], z[1], p[_ALPHA], p[_BG], p[_BD], p[_NU])
    dfdu[0, 0] = 0.0
    dfdu[1, 0] = p[_INV_ML]
    dfdu[2, 0] = 0.0


@njit(error_model="numpy")
def benchmark_dfdp(z, u, w, p, out):
    """``df/dtheta`` for ``theta = (mL, cL, kL, alpha, beta, gamma, delta, nu)`` (without ``nu`` when ``out``
    has a column fewer)."""
    y, v, force = z[0], z[1], z[2]
    inv_m = p[_INV_ML]
    out[:, :] = 0.0
    out[1, _ML] = -(u[0] - p[_KL] * y - p[_CL] * v - force) * inv_m * inv_m
    out[1, _CL] = -v * inv_m
    out[1, _KL] = -y * inv_m
    z_pow = abs_pow(force, p[_NU])
    shape = (p[_GAMMA] * sign(force) * abs(v) + p[_DELTA] * v) * z_pow  # (gamma |v| sign z + delta v) |z|^nu
    out[2, _ALPHA] = v
    out[2, _BETA] = -shape
    out[2, _GAMMA] = -p[_BETA] * sign(force) * abs(v) * z_pow
    out[2, _DELTA] = -p[_BETA] * v * z_pow
    if out.shape[1] > _NU:  # the exponent's column, last: its log costs as much as the rest
        out[2, _NU] = -p[_BETA] * shape * np.log(abs(force)) if force != 0.0 else 0.0


def _typed(dispatcher, signature):
    """``dispatcher`` with ``signature`` compiled (or loaded), as the kernels take it."""
    if signature.args not in dispatcher.overloads:
        dispatcher.compile(signature)
    return dispatcher


_FUNCTIONS = {"rhs": (benchmark_rhs, RHS_SIGNATURE), "jac": (benchmark_jac, JAC_SIGNATURE),
              "dfdp": (benchmark_dfdp, DFDP_SIGNATURE)}


class BoucWenBenchmark(Model):
    """The Bouc-Wen benchmark system: ``mL y'' + cL y' + kL y + z = u``, Bouc-Wen ``z``.

    Parameters
    ----------
    benchmark : BoucWenBenchmarkParams
        Defaults to the benchmark's data.
    """

    name = "bouc_wen_benchmark"
    state_names = ("y", "v", "z")
    state_units = ("m", "m/s", "N")
    input_names = ("u",)
    road_input_names = ()
    sections = {"benchmark": BoucWenBenchmarkParams}
    #: one corner: the spring between the ground and the mass (deflection y, velocity v)
    corners = ("",)
    hysteresis_states = (2,)
    #: released from 1 mm, so that the control studies have a response to act on; the benchmark's
    #: records start from rest (:func:`ridecontrol.identification.benchmark_config`)
    default_initial_state = (0.001, 0.0, 0.0)
    plot_signals = ("u", "y")
    response_panels = (("y", None),)
    identification_loop = ("y", "z")
    signal_units = {"u": "N", "restoring_force": "N"}
    signal_labels = {"y": "displacement $y$", "v": "velocity $y'$", "z": "hysteretic force $z$",
                     "u": "applied force $u$", "restoring_force": "restoring force $k_L y + z$"}
    parameters = tuple(f"benchmark.{name}" for name in ("mL", "cL", "kL", "alpha", "beta", "gamma", "delta", "nu"))
    measurable_outputs = {"body_acceleration": ((0.0, 0.0, 0.0), (0.0, 1.0, 0.0))}
    # compiled for the kernels' signatures on first use (loaded from the disk cache), not on import
    rhs = property(lambda self: _typed(*_FUNCTIONS["rhs"]))
    jac = property(lambda self: _typed(*_FUNCTIONS["jac"]))
    dfdp = property(lambda self: _typed(*_FUNCTIONS["dfdp"]))

    def __init__(self, benchmark: BoucWenBenchmarkParams | None = None):
        self.benchmark = benchmark or BoucWenBenchmarkParams()
        self._p = _pack(self.benchmark)

    def plain(self, name: str):
        return plain(_FUNCTIONS[name][0])

    def __repr__(self):
        return f"BoucWenBenchmark(benchmark={self.benchmark!r})"

    @property
    def p(self) -> np.ndarray:
        return self._p

    def hysteresis_gains(self):
        """The law's linear equivalent for LQR: near ``z = 0``, ``z = alpha y``."""
        return ((2, 0, self.benchmark.alpha),)

    def deflection_matrix(self):
        """``y``: the spring's deflection."""
        return np.array([[1.0, 0.0, 0.0]])

    def body_velocity_matrix(self):
        """``v``."""
        return np.array([[0.0, 1.0, 0.0]])

    def road_inputs(self, road, t):
        """No road: shape (len(t), 0)."""
        return np.zeros((len(np.atleast_1d(t)), 0))

    def outputs(self, z, u, w):
        """Deflection ``y`` and its rate, the restoring force ``kL y + z``, the spring and damper force
        and the mass's acceleration ``y''`` (``body_acceleration``)."""
        b = self.benchmark
        y, v, force = z.T
        restoring = b.kL * y + force
        suspension = restoring + b.cL * v
        return {"deflection": y, "deflection_rate": v, "restoring_force": restoring, "suspension_force": suspension,
                "body_acceleration": (u[:, 0] - suspension) / b.mL}
