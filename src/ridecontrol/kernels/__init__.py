"""Compiled loops (numba): plain arrays in, arrays out.

The kernels know the stepper and the linear algebra, not the car: a model enters through its
compiled functions, whose signatures are in :mod:`ridecontrol.kernels.types`. Importing this
package loads nothing compiled; each name below loads its module on first use.
"""

from importlib import import_module

#: public name -> module that defines it
_EXPORTS = {
    "rk4_sweep": "rk4", "forward": "rk4", "adjoint": "rk4", "adjoint_vjp": "rk4", "quadratic_cost": "rk4",
    "closed_loop": "closed_loop", "step_jacobians": "riccati", "riccati_sweep": "riccati",
    "riccati_sweep_boxed": "riccati", "box_qp": "boxqp", "box_qp_gains": "boxqp",
}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_EXPORTS])
