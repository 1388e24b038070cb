"""Verification of the adjoint gradient: a Taylor test and a central finite difference."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["check_gradient", "GradientCheck"]


@dataclass(frozen=True)
class GradientCheck:
    """Outcome of :func:`check_gradient`.

    Attributes
    ----------
    directional_derivative : float
        ``grad J(u) . d`` from the adjoint.
    finite_difference : float
        ``(J(u + e d) - J(u - e d)) / (2 e)`` at the step ``fd_step``.
    relative_error : float
        ``|finite_difference - directional_derivative| / |directional_derivative|``.
    steps, remainders : ndarray
        Taylor test: ``r(e) = |J(u + e d) - J(u) - e grad J . d|`` for decreasing ``e``.
    order : float
        Least-squares slope of ``log r`` against ``log e``; 2 for a correct gradient
        (1 if the gradient were wrong).
    """

    directional_derivative: float
    finite_difference: float
    relative_error: float
    fd_step: float
    steps: np.ndarray
    remainders: np.ndarray
    order: float


def check_gradient(problem, u=None, direction=None, seed=0, steps=None, fd_step=None) -> GradientCheck:
    """Taylor test of ``problem.gradient`` at ``u`` along ``direction``.

    Parameters
    ----------
    problem : OptimalControlProblem
    u : array_like, shape (N, nu), optional
        Where to test; zero control by default.
    direction : array_like, shape (N, nu), optional
        Perturbation ``d``; by default standard normal (``seed``), scaled to the RMS of ``u``
        (where ``u`` is zero, to ``|J| / |grad J|``, a first-order change of the order of ``J``).
    steps : sequence of float, optional
        Step sizes ``e`` of the Taylor test; by default ``1e-2`` halved 7 times (small, so
        that few of the kinks of ``sign()`` lie within reach of the perturbation).
    fd_step : float, optional
        Step of the central difference; default the smallest of ``steps``.
    """
    u = problem.as_control(u)
    J, g = problem.cost_and_gradient(u)
    if direction is None:
        rng = np.random.default_rng(seed)
        rms = float(np.sqrt(np.mean(u**2)))
        scale = rms if rms > 0 else abs(J) / max(float(np.linalg.norm(g)), 1e-300)
        direction = rng.standard_normal(u.shape) * scale
    d = problem.as_control(direction)
    dJ = float(np.sum(g * d))
    steps = 1e-2 * 0.5 ** np.arange(8) if steps is None else np.asarray(steps, dtype=float)
    remainders = np.array([abs(problem.cost(u + e * d) - J - e * dJ) for e in steps])
    ok = remainders > 0
    order = float(np.polyfit(np.log(steps[ok]), np.log(remainders[ok]), 1)[0]) if ok.sum() >= 2 else np.nan
    h = float(steps.min() if fd_step is None else fd_step)
    fd = (problem.cost(u + h * d) - problem.cost(u - h * d)) / (2 * h)
    rel = abs(fd - dJ) / max(abs(dJ), 1e-300)
    return GradientCheck(dJ, float(fd), float(rel), h, steps, remainders, order)
