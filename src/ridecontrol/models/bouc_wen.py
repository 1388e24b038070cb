"""The Bouc-Wen hysteresis law, compiled once for every model that has such a spring.

    ds/dt = (a - (beta*sign(s*dd) + gamma) * |s|**p) * dd           (docs/method.md, section 1)

with ``dd`` the deflection rate of the spring. Scalar functions: numba inlines them into
each model's right-hand side and Jacobian.
"""

from __future__ import annotations

import numpy as np

from ..kernels.jit import njit

__all__ = ["sign", "abs_pow", "hysteresis_rate", "hysteresis_partials", "BoucWen"]


@njit
def sign(x):
    """``sign(x)``, with ``sign(0) = 0``."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit
def abs_pow(x, e):
    """``|x|**e``: products and at most one ``sqrt`` when ``2e`` is an integer up to 8.

    ``pow`` costs about as much as the rest of the right-hand side together; Bouc-Wen
    exponents are almost always such half-integers (the paper's is 2.5).
    """
    a = abs(x)
    twice = 2.0 * e
    n = int(twice)
    if n != twice or n < 1 or n > 8:
        return a ** e
    r = np.sqrt(a) if n % 2 == 1 else 1.0
    for _ in range(n // 2):
        r *= a
    return r


@njit(error_model="numpy")
def hysteresis_rate(s, dd, a, beta, gamma, p):
    """``ds/dt``; ``sign(s*dd)`` as ``sign(s)*sign(dd)``, which no underflow of the product can zero."""
    return (a - (beta * sign(s) * sign(dd) + gamma) * abs_pow(s, p)) * dd


@njit(error_model="numpy")
def hysteresis_partials(s, dd, a, beta, gamma, p):
    """``(d(ds/dt)/d(dd), d(ds/dt)/ds)``, the derivative of ``sign()`` taken as zero (section 4).

    ``d|s|**p/ds = p |s|**(p-1) sign(s) = p |s|**p / s``: no second ``pow``; 0 at ``s = 0``.
    """
    c = beta * sign(s) * sign(dd) + gamma
    s_pow = abs_pow(s, p)
    return a - c * s_pow, (-c * p * (s_pow / s) * dd if s != 0.0 else 0.0)


class BoucWen:
    """The Bouc-Wen law as one piece that a model takes (its parameters, rate and linear equivalent).

    A model with Bouc-Wen springs holds one of these as ``hysteresis``; its compiled right-hand
    side and Jacobian call :attr:`rate` and :attr:`partials` (numba inlines them), and the
    reduced linearisation for LQR uses :attr:`linear_gain`. Another hysteresis law offers the
    same attributes.

    Parameters
    ----------
    params : BoucWenParams
        Defaults to the paper's Table 1.
    """

    name = "bouc_wen"
    #: internal states per spring
    n_states = 1
    rate = staticmethod(hysteresis_rate)
    partials = staticmethod(hysteresis_partials)

    def __init__(self, params=None):
        from ..params import BoucWenParams

        self.params = params or BoucWenParams()

    def __repr__(self):
        return f"BoucWen({self.params!r})"

    @property
    def linear_gain(self) -> float:
        """``ds/dd`` at equilibrium: near ``s = 0`` the law is ``s = a d``."""
        return self.params.a

    def packed(self) -> tuple[float, float, float, float]:
        """``(a, beta, gamma, p)``, the arguments of :attr:`rate` and :attr:`partials` after ``(s, dd)``."""
        b = self.params
        return (b.a, b.beta, b.gamma, b.p)

    def linear_stiffness(self, k: float) -> float:
        """Stiffness of a Bouc-Wen spring of stiffness ``k`` linearised about equilibrium,
        ``k (alpha + (1 - alpha) a)`` [N/m]."""
        b = self.params
        return k * (b.alpha + (1.0 - b.alpha) * b.a)
