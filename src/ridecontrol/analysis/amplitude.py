"""Steady-state amplitudes and their reduction by control (docs/method.md, section 5)."""

from __future__ import annotations

__all__ = ["amplitude_reduction"]


def amplitude_reduction(uncontrolled, controlled, name: str, t_ss: float) -> tuple[float, float, float]:
    """``(X_u, X_c, 100 (X_u - X_c) / X_u)``: peak ``|name|`` for ``t >= t_ss`` and its reduction [%]."""
    x_u = uncontrolled.peak(name, t_ss)
    x_c = controlled.peak(name, t_ss)
    return x_u, x_c, 100.0 * (x_u - x_c) / x_u
