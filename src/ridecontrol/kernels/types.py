"""The numba signatures of the model functions that the kernels call (the kernel contract), and
the rules of the Gauss-Newton step on the kernels' sweeps.

A model's compiled ``rhs``, ``jac``, ``vjp`` and ``dfdp`` have these signatures
(:mod:`ridecontrol.models.base` documents what each writes); the kernels take them as
first-class function arguments of the ``*_TYPE`` types, so one compiled sweep serves every model.

The step rules below are plain Python, used as they are by the optimiser
(:mod:`ridecontrol.optimizers.gauss_newton`) and compiled into its real-time accelerator
(:mod:`ridecontrol.kernels.mpc`): one algorithm, two speeds. Nothing here loads compiled code.
"""

import warnings

from numba import types
from numba.core.errors import NumbaExperimentalFeatureWarning

# The kernels take the model's functions as numba's first-class function type (``addressed``);
# numba warns that the type is experimental each time a kernel using it compiles, which a
# user of the command line would read on every first run. numba attributes the warning to the
# calling kernel's file (not a module name a ``module=`` filter sees), so it is matched by its text.
warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)

__all__ = ["addressed", "MIN_STEP", "MU_START", "MU_MAX", "ACCEPT", "raised_regularisation", "sufficient_decrease", "F8", "I8", "VEC", "IVEC", "MAT", "CUBE", "RHS_SIGNATURE", "JAC_SIGNATURE", "VJP_SIGNATURE", "DFDP_SIGNATURE",
           "RHS_TYPE", "JAC_TYPE", "VJP_TYPE", "DFDP_TYPE"]

F8 = types.float64
I8 = types.int64
VEC = types.float64[::1]
IVEC = types.int64[::1]
MAT = types.float64[:, ::1]
CUBE = types.float64[:, :, ::1]

RHS_SIGNATURE = types.void(VEC, VEC, VEC, VEC, VEC)
JAC_SIGNATURE = types.void(VEC, VEC, VEC, VEC, MAT, MAT)
VJP_SIGNATURE = types.void(VEC, VEC, VEC, VEC, VEC, VEC, VEC)
DFDP_SIGNATURE = types.void(VEC, VEC, VEC, VEC, MAT)
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
JAC_TYPE = types.FunctionType(JAC_SIGNATURE)
VJP_TYPE = types.FunctionType(VJP_SIGNATURE)
DFDP_TYPE = types.FunctionType(DFDP_SIGNATURE)

# The constants of the Gauss-Newton step on these sweeps, shared by the optimiser
# (ridecontrol.optimizers.gauss_newton) and its compiled real-time loop (kernels/mpc.py):
#: smallest step length of the line search along the sweep's direction
MIN_STEP = 1e-10
#: first Levenberg-Marquardt regularisation of Q_uu when a sweep fails, relative to the scale of Q_uu
MU_START = 1e-8
#: the regularisation at which the step gives up, relative to the scale of Q_uu
MU_MAX = 1e6
#: a step is accepted if J falls by at least this share of the decrease the sweep predicts for it
ACCEPT = 1e-4


def raised_regularisation(mu: float, mu_scale: float) -> float:
    """The regularisation after a sweep failed (``Q_uu`` not positive definite) with ``mu``."""
    return max(10.0 * mu, MU_START * mu_scale)


def sufficient_decrease(f: float, f_try: float, alpha: float, predicted: float, curvature: float) -> bool:
    """Whether the step of length ``alpha``, which took J from ``f`` to ``f_try``, is accepted: J fell,
    by at least :data:`ACCEPT` of the sweep's predicted change ``alpha e0 + alpha^2/2 e1`` (``< 0``;
    ``predicted, curvature = e0, e1``, the sweep's ``expected``)."""
    change = alpha * predicted + 0.5 * alpha**2 * curvature
    return f_try < f and f - f_try >= -ACCEPT * change


def addressed(function, signature):
    """``function`` (a compiled model function of ``signature``) as the kernels' first-class function
    argument, typed and addressed once: numba types a dispatcher passed from Python, and looks its
    address up, at every call (0.35 to 0.75 ms here), which costs more than a kernel of one sample;
    this handle costs tens of microseconds. For kernels called from Python once per sample or step.
    Any other numba than the one this was written for gets the dispatcher itself."""
    try:
        from numba.core.types.function_type import WrapperAddressProtocol
        from numba.experimental.function_type import _get_wrapper_address

        class Addressed(WrapperAddressProtocol):
            def __init__(self):
                self.function, self._address = function, _get_wrapper_address(function, signature)
                self._numba_type_ = types.FunctionType(signature)  # read by numba's typeof, once

            def __wrapper_address__(self):
                return self._address

            def signature(self):
                return signature

        return Addressed()
    except Exception:  # noqa: BLE001 (an internal interface of numba: fall back to the plain call)
        return function
