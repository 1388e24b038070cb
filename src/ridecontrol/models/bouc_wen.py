"""The Bouc-Wen hysteresis law, compiled once for every model that has such a spring.

    ds/dt = (a - (beta*sign(s*dd) + gamma) * |s|**p) * dd           (docs/method.md, section 1)

with ``dd`` the deflection rate of the spring. Scalar functions: numba inlines them into
each model's right-hand side and Jacobian.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["sign", "abs_pow", "hysteresis_rate", "hysteresis_partials"]


@njit(cache=True)
def sign(x):
    """``sign(x)``, with ``sign(0) = 0``."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True)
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


@njit(cache=True, error_model="numpy")
def hysteresis_rate(s, dd, a, beta, gamma, p):
    """``ds/dt``; ``sign(s*dd)`` as ``sign(s)*sign(dd)``, which no underflow of the product can zero."""
    return (a - (beta * sign(s) * sign(dd) + gamma) * abs_pow(s, p)) * dd


@njit(cache=True, error_model="numpy")
def hysteresis_partials(s, dd, a, beta, gamma, p):
    """``(d(ds/dt)/d(dd), d(ds/dt)/ds)``, the derivative of ``sign()`` taken as zero (section 4).

    ``d|s|**p/ds = p |s|**(p-1) sign(s) = p |s|**p / s``: no second ``pow``; 0 at ``s = 0``.
    """
    c = beta * sign(s) * sign(dd) + gamma
    s_pow = abs_pow(s, p)
    return a - c * s_pow, (-c * p * (s_pow / s) * dd if s != 0.0 else 0.0)
