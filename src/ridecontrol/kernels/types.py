"""The numba signatures of the model functions that the kernels call (the kernel contract), and
the rules of the Gauss-Newton step on the kernels' sweeps.

A model's compiled ``rhs``, ``jac``, ``vjp`` and ``dfdp`` have these signatures
(:mod:`ridecontrol.models.base` documents what each writes); the kernels take them as
first-class function arguments of the ``*_TYPE`` types, so one compiled sweep serves every model.

The step rules below are plain Python, used as they are by the optimiser
(:mod:`ridecontrol.optimizers.gauss_newton`) and compiled into its real-time accelerator
(:mod:`ridecontrol.kernels.mpc`): one algorithm, two speeds. Nothing here loads compiled code.
"""

from numba import types

__all__ = ["MIN_STEP", "MU_START", "MU_MAX", "ACCEPT", "raised_regularisation", "sufficient_decrease", "F8", "I8", "VEC", "IVEC", "MAT", "CUBE", "RHS_SIGNATURE", "JAC_SIGNATURE", "VJP_SIGNATURE", "DFDP_SIGNATURE",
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
