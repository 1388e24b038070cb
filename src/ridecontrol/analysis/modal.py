"""Linearisation about equilibrium and the vibration modes of the linearised model."""

from __future__ import annotations

import numpy as np

from ..models.base import Mode

__all__ = ["modes"]


def modes(model) -> list[Mode]:
    """Natural frequencies and damping ratios of the oscillatory modes, sorted by frequency.

    Each complex-conjugate eigenvalue pair ``lam = -zeta w_n +- i w_n sqrt(1 - zeta**2)`` of
    the Jacobian ``A = df/dz`` at ``z = 0`` is one mode, with ``f_n = |lam| / (2 pi)`` and
    ``zeta = -Re(lam) / |lam|``. Real eigenvalues (overdamped motion, and the conserved
    ``s - a d`` of the Bouc-Wen spring at zero) are not vibration modes and are left out.
    """
    A, _ = model.linearise()
    lam = np.linalg.eigvals(A)
    scale = max(np.abs(lam).max(), 1.0)
    pairs = lam[lam.imag > 1e-9 * scale]
    found = [Mode(float(abs(l) / (2 * np.pi)), float(-l.real / abs(l))) for l in pairs]
    return sorted(found, key=lambda m: m.frequency_hz)
