"""Linearisation about equilibrium and the vibration modes of the linearised model."""

from __future__ import annotations

import numpy as np

from ..models.base import Mode

__all__ = ["modes", "mode_shapes"]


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


def mode_shapes(model) -> list[dict[str, float]]:
    """The shape of each mode of :func:`modes`, in the same order: the displacement states
    (units m or rad) of its eigenvector, scaled so that the largest is 1.

    From the reduced linearisation (the hysteresis states as ``s = a d``), whose eigenvalues
    are the oscillatory ones of the full model. The eigenvector is turned to make its largest
    displacement real and positive; the shapes of these lightly damped modes are then nearly
    real, and their real parts are returned.
    """
    A, _, _ = model.reduced_linearisation()
    names = model.mechanical_states
    positions = [i for i, n in enumerate(names) if model.unit(n) in ("m", "rad")]
    lam, vectors = np.linalg.eig(A)
    scale = max(np.abs(lam).max(), 1.0)
    order = np.argsort(np.abs(lam))
    shapes = []
    for i in order:
        if lam[i].imag <= 1e-9 * scale:
            continue
        v = vectors[positions, i]
        v = v / v[np.argmax(np.abs(v))]
        shapes.append({names[j]: float(c.real) for j, c in zip(positions, v)})
    return shapes
