"""The Spencer MR damper on a test rig: the damper alone, driven by a prescribed displacement.

A rig moves the damper's rod along a displacement ``x(t)`` (rate ``xdot(t)``) and commands the
driver's voltage ``v(t)``; a load cell measures the damper's force ``F``. Here that is a model
(``[model] kind = "mr_damper_rig"``, section ``[damper]``: the parameters of
:class:`ridecontrol.elements.mr_damper.MRDamperParams`) whose states are the element's
``(mr_y, mr_z, mr_u)``, whose road inputs are the prescribed ``x`` [m] and ``xdot`` [m/s], and
whose input is the voltage command ``v`` [V]. Its equations are the element's own compiled
``rates``; nothing is copied.

The measured force ``F = c1(u) ydot + k1 (x - x0)`` is not linear in the states (``c1`` grows
with the filtered voltage ``u``), so it is not one of :attr:`Model.measurable_outputs` (``c @ z
+ d @ f``) but a :attr:`Model.nonlinear_outputs` entry: :meth:`MRDamperRig.nonlinear_output`
gives it with its exact partials in the states and the parameters, from the element's
``force_partials`` and ``param_partials``. The fit's sensitivity of ``F`` is then
``F_z S + F_theta`` at each sample, exact for the RK4 scheme as the states' are.

The fitted parameters are the element's physical ones (:attr:`MRDamperRig.parameters`), without
the driver's limit ``v_max`` and the scales ``force_scale``, ``stroke_scale`` (the scales are
exactly redundant with the coefficients they multiply). The exponent ``n`` comes last: its
``log`` is the costly column a fit that fixes ``n`` does not ask for.

The rig starts at rest (all states zero): ``y = x(0) = 0`` for a record whose displacement starts
at zero (:func:`ridecontrol.identification.generate.damper_rig_record`).
"""

from __future__ import annotations

import numpy as np

from ..elements.mr_damper import MRDamper, MRDamperParams
from ..kernels.jit import njit, plain
from ..kernels.types import DFDP_SIGNATURE, JAC_SIGNATURE, RHS_SIGNATURE
from .base import Model

__all__ = ["MRDamperRig", "PARAMETERS"]

#: The fitted parameters, in dfdp's column order (the exponent last: its log is the costly column).
PARAMETERS = ("c0a", "c0b", "k0", "c1a", "c1b", "k1", "x0", "alpha_a", "alpha_b", "gamma", "beta", "A", "eta", "n")
#: Each one's column among the element's ``param_partials`` (the fields of MRDamperParams, in order).
_ELEMENT_COLUMN = np.array([list(MRDamperParams.__dataclass_fields__).index(name) for name in PARAMETERS],
                           dtype=np.int64)
_N_ELEMENT = len(MRDamperParams.__dataclass_fields__)
_N_STATES = 3

_element_force = MRDamper.force
_element_rates = MRDamper.rates
_element_force_partials = MRDamper.force_partials
_element_rate_partials = MRDamper.rate_partials
_element_param_partials = MRDamper.param_partials


@njit(error_model="numpy")
def rig_rhs(z, u, w, p, out):
    out[0], out[1], out[2] = _element_rates(w[0], w[1], u[0], z, 0, p, 0)


@njit(error_model="numpy")
def rig_jac(z, u, w, p, dfdz, dfdu):
    # the element's rows are (d, dd, u, y, z, uf) for each of its three rates
    rows = _element_rate_partials(w[0], w[1], u[0], z, 0, p, 0)
    for i in range(3):
        dfdu[i, 0] = rows[6 * i + 2]
        for j in range(3):
            dfdz[i, j] = rows[6 * i + 3 + j]


@njit(error_model="numpy")
def rig_dfdp(z, u, w, p, out):
    """``df/dtheta`` over :data:`PARAMETERS` (without the exponent ``n`` when ``out`` has a column fewer)."""
    full = out.shape[1] == len(_ELEMENT_COLUMN)
    rows = _element_param_partials(w[0], w[1], u[0], z, 0, p, 0, full)
    for j in range(out.shape[1]):
        col = _ELEMENT_COLUMN[j]
        for i in range(3):  # rows 1, 2, 3 of the element: the rates of y, z, u (row 0 is the force)
            out[i, j] = rows[(i + 1) * _N_ELEMENT + col]


@njit(error_model="numpy")
def rig_force(Z, U, W, p, cols, full, force, dz, dtheta):
    """The damper force at each sample and its partials in the states and in ``PARAMETERS[cols]``."""
    for r in range(Z.shape[0]):
        z = Z[r]
        d, dd, v = W[r, 0], W[r, 1], U[r, 0]
        force[r] = _element_force(d, dd, v, z, 0, p, 0)
        fp = _element_force_partials(d, dd, v, z, 0, p, 0)
        for j in range(3):
            dz[r, j] = fp[3 + j]
        if cols.shape[0]:
            rows = _element_param_partials(d, dd, v, z, 0, p, 0, full)
            for j in range(cols.shape[0]):
                dtheta[r, j] = rows[_ELEMENT_COLUMN[cols[j]]]


def _typed(dispatcher, signature):
    """``dispatcher`` with ``signature`` compiled (or loaded), as the kernels take it."""
    if signature.args not in dispatcher.overloads:
        dispatcher.compile(signature)
    return dispatcher


_FUNCTIONS = {"rhs": (rig_rhs, RHS_SIGNATURE), "jac": (rig_jac, JAC_SIGNATURE), "dfdp": (rig_dfdp, DFDP_SIGNATURE)}


class MRDamperRig(Model):
    """The MR damper alone on a rig: road inputs the prescribed ``x``, ``xdot``; input the voltage ``v``.

    Parameters
    ----------
    damper : MRDamperParams
        The damper (defaults: Spencer et al.'s; the paper's rig has ``x0 = 0.143 m``).
    """

    name = "mr_damper_rig"
    state_names = MRDamper.state_names
    state_units = MRDamper.state_units
    input_names = ("v",)
    road_input_names = ("x", "xdot")
    sections = {"damper": MRDamperParams}
    corners = ()
    default_initial_state = (0.0, 0.0, 0.0)
    plot_signals = ("v", "force")
    response_panels = (("force", None),)
    identification_loop = ("x", "force")
    signal_units = {"v": "V", "x": "m", "xdot": "m/s", "force": "N"}
    signal_labels = {"v": "voltage command $v$", "x": "displacement $x$", "xdot": "velocity $\\dot x$",
                     "force": "damper force $F$", "mr_y": "internal displacement $y$", "mr_z": "evolutionary $z$",
                     "mr_u": "filtered voltage $u$"}
    parameters = tuple(f"damper.{name}" for name in PARAMETERS)
    nonlinear_outputs = ("force",)
    rhs = property(lambda self: _typed(*_FUNCTIONS["rhs"]))
    jac = property(lambda self: _typed(*_FUNCTIONS["jac"]))
    dfdp = property(lambda self: _typed(*_FUNCTIONS["dfdp"]))

    def __init__(self, damper: MRDamperParams | None = None):
        self.damper = damper or MRDamperParams()
        self.element = MRDamper(self.damper)
        self._p = np.array(self.element.pack(), dtype=float)

    def plain(self, name: str):
        return plain(_FUNCTIONS[name][0])

    def __repr__(self):
        return f"MRDamperRig(damper={self.damper!r})"

    @property
    def p(self) -> np.ndarray:
        return self._p

    @property
    def input_range(self):
        return np.array([0.0]), np.array([self.damper.v_max])

    def road_inputs(self, road, t):
        """The configured road's profile as the prescribed displacement (a harmonic road: sinusoids)."""
        t = np.asarray(t, dtype=float)
        return np.column_stack([road.h(t), road.hdot(t)])

    def nonlinear_output(self, name, Z, U, W, cols):
        """``force`` [N] at the samples: ``(F (n,), dF/dz (n, 3), dF/dtheta (n, len(cols)))``, ``cols`` indices
        into :attr:`parameters` (the exponent's column costs a ``log``: only when ``n`` is among them)."""
        if name != "force":
            raise KeyError(f"{self.name} has no nonlinear output {name!r}; it has {list(self.nonlinear_outputs)}")
        n = Z.shape[0]
        cols = np.ascontiguousarray(cols, dtype=np.int64)
        force, dz, dtheta = np.empty(n), np.empty((n, _N_STATES)), np.empty((n, cols.size))
        full = bool(np.any(cols == len(PARAMETERS) - 1))
        rig_force(np.ascontiguousarray(Z, dtype=float), np.ascontiguousarray(U, dtype=float),
                  np.ascontiguousarray(W, dtype=float), self._p, cols, full, force, dz, dtheta)
        return force, dz, dtheta

    def outputs(self, z, u, w):
        """The force, and the prescribed displacement and velocity (for the loops)."""
        force, _, _ = self.nonlinear_output("force", np.atleast_2d(z), np.atleast_2d(u), np.atleast_2d(w),
                                            np.zeros(0, dtype=np.int64))
        return {"force": force, "x": w[:, 0], "xdot": w[:, 1]}

    def measured_loop(self, signals, u, simulated, fitted=()):
        """The measured force against the prescribed displacement."""
        if "force" not in signals:
            return None
        return simulated("x"), signals["force"], "measured"
