"""Steady-state amplitudes and their reduction by control (docs/method.md, section 5)."""

from __future__ import annotations

__all__ = ["amplitude_reduction", "amplitude_keys", "amplitudes"]


def amplitude_reduction(uncontrolled, controlled, name: str, t_ss: float) -> tuple[float, float, float]:
    """``(X_u, X_c, 100 (X_u - X_c) / X_u)``: peak ``|name|`` for ``t >= t_ss`` and its reduction [%]."""
    x_u = uncontrolled.peak(name, t_ss)
    x_c = controlled.peak(name, t_ss)
    return x_u, x_c, 100.0 * (x_u - x_c) / x_u if x_u > 0 else float("nan")  # nan: nothing to reduce


def amplitude_keys(name: str) -> tuple[str, str, str]:
    """Keys of a signal's steady-state amplitudes and reduction: ``X1_uncontrolled`` ... for ``x1``."""
    return f"{name.upper()}_uncontrolled", f"{name.upper()}_controlled", f"reduction_{name}_percent"


def amplitudes(model, uncontrolled, controlled, t_ss: float) -> dict[str, float]:
    """Steady-state amplitudes (``t >= t_ss``) of the model's response signals and their reductions [%],
    under the keys of :func:`amplitude_keys`."""
    out = {}
    for name, _ in model.response_panels:
        out |= dict(zip(amplitude_keys(name), amplitude_reduction(uncontrolled, controlled, name, t_ss)))
    return out
