"""Compiled box-constrained QP of a control-limited Riccati (DDP) step.

    min_x  1/2 x' H x + q' x   subject to  lower <= x <= upper

for a small, symmetric positive definite ``H`` (one stage's ``Q_uu``): projected Newton
with an active set, as in control-limited DDP (Y. Tassa, N. Mansard, E. Todorov,
"Control-limited differential dynamic programming", ICRA 2014, Algorithm 1). A variable
is *clamped* when it sits at a bound with the gradient pushing outwards; Newton steps
are taken on the free variables only, projected onto the box and shortened by an
Armijo search along the projected path. The solver stops when a full, unprojected
Newton step leaves the free set unchanged (the KKT conditions then hold to round-off)
or when every variable is clamped.

:func:`box_qp_gains` adds what a Riccati sweep needs: the feedforward step and the
feedback gain ``K = -H_ff^{-1} Q_ux`` on the free rows, zero on the clamped ones (a
clamped control stays at its bound to first order).

Every function takes its scratch space from the caller (no allocation), so a sweep can
call it at every step.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .jit import njit
from .types import VEC as _vec, MAT as _mat

__all__ = ["box_qp", "box_qp_gains", "window_box", "BOX_QP_MAX_ITER"]

_mask = types.boolean[::1]

#: Newton iterations at most (n + 1 suffice unless the free set cycles through round-off).
BOX_QP_MAX_ITER = 50
_ARMIJO = 0.1  # accept a projected step that gains this fraction of its first-order decrease
_MIN_STEP = 1e-12


@njit(nogil=True)
def _free_cholesky(H, free, L):
    """Cholesky factor of ``H`` restricted to the ``free`` variables, into ``L[:nf, :nf]`` (rows
    and columns in the order of the free variables). False if that block is not positive definite."""
    n = free.shape[0]
    a = 0
    for i in range(n):
        if not free[i]:
            continue
        b = 0
        for j in range(i + 1):
            if not free[j]:
                continue
            acc = H[i, j]
            for c in range(b):
                acc -= L[a, c] * L[b, c]
            if a == b:
                if not acc > 0.0:  # also catches NaN
                    return False
                L[a, a] = np.sqrt(acc)
            else:
                L[a, b] = acc / L[b, b]
            b += 1
        a += 1
    return True


@njit(nogil=True)
def _cholesky_solve_in_place(L, nf, y):
    """``y[:nf] = (L L')^{-1} y[:nf]``."""
    for i in range(nf):
        acc = y[i]
        for c in range(i):
            acc -= L[i, c] * y[c]
        y[i] = acc / L[i, i]
    for i in range(nf - 1, -1, -1):
        acc = y[i]
        for c in range(i + 1, nf):
            acc -= L[c, i] * y[c]
        y[i] = acc / L[i, i]


@njit(nogil=True)
def _value(H, q, x):
    n = x.shape[0]
    acc = 0.0
    for i in range(n):
        hx = 0.0
        for j in range(n):
            hx += H[i, j] * x[j]
        acc += x[i] * (0.5 * hx + q[i])
    return acc


@njit(nogil=True)
def _newton_direction(H, g, x, lower, upper, free, nf, L, d, y, held):
    """Newton step ``d`` on the free variables, holding also those at a bound that it would push out.

    Holding one changes the step of the others, so this repeats (at most ``n`` times). ``held``
    (float 0/1 mask) ends as the variables the step moves; the number of them is returned (0: none).
    """
    n = g.shape[0]
    for i in range(n):
        held[i] = 1.0 if free[i] else 0.0
    moving = nf
    first = True
    while moving > 0:
        if not first:
            _free_cholesky(H, held, L)  # a principal block of a positive definite one
        first = False
        a = 0
        for i in range(n):
            if held[i]:
                y[a] = -g[i]
                a += 1
        _cholesky_solve_in_place(L, moving, y)
        a = 0
        out = False
        for i in range(n):
            if held[i]:
                d[i] = y[a]
                a += 1
                if (x[i] <= lower[i] and d[i] < 0.0) or (x[i] >= upper[i] and d[i] > 0.0):
                    held[i] = 0.0
                    moving -= 1
                    out = True
            else:
                d[i] = 0.0
        if not out:
            return moving
    return 0


@njit(types.boolean(_mat, _vec, _vec, _vec, _vec, _mask, _mat, _mat), nogil=True, error_model="numpy")
def box_qp(H, q, lower, upper, x, free, L, work):
    """Solve ``min 1/2 x' H x + q' x`` s.t. ``lower <= x <= upper`` (projected Newton, active set).

    Parameters
    ----------
    H : shape (n, n), symmetric; positive definite at least on the free variables
    q : shape (n,)
    lower, upper : shape (n,), ``lower < upper`` (``-inf``/``inf`` for an unbounded side)
    x : shape (n,), in: the start (projected onto the box first), out: the solution
    free : shape (n,) bool, output: True for a free variable, False for a clamped one
        (at a bound with the gradient ``H x + q`` pointing out of the box)
    L : shape (n, n), output: the Cholesky factor of ``H`` on the free variables, in
        ``L[:nf, :nf]`` with the free variables in their order (``nf = free.sum()``)
    work : shape (5, n), scratch

    Returns
    -------
    bool
        False if ``H`` is not positive definite on the free variables (regularise and retry).

    Notes
    -----
    Where the Newton step on the free variables would leave the box through a bound that
    a variable already touches, that variable is held too and the step recomputed; if no
    Newton step descends, the step is the projected Cauchy step along ``-g``, so every
    iteration lowers the value.
    """
    n = q.shape[0]
    if n == 1:  # one control (a quarter-car): the projection of the Newton point, in closed form
        if not H[0, 0] > 0.0:
            return False
        L[0, 0] = np.sqrt(H[0, 0])
        newton = -q[0] / H[0, 0]
        free[0] = lower[0] <= newton <= upper[0]  # else at the bound it crosses, the gradient pointing out
        x[0] = min(max(newton, lower[0]), upper[0])
        return True
    g, d, xt, y, held = work[0], work[1], work[2], work[3], work[4]
    for i in range(n):
        x[i] = min(max(x[i], lower[i]), upper[i])
    newton_done = False  # the last step was a full Newton step on all free variables that no bound cut
    for it in range(BOX_QP_MAX_ITER):
        for i in range(n):
            acc = q[i]
            for j in range(n):
                acc += H[i, j] * x[j]
            g[i] = acc
        changed = False
        nf = 0
        for i in range(n):
            f = not ((x[i] <= lower[i] and g[i] > 0.0) or (x[i] >= upper[i] and g[i] < 0.0))
            changed |= f != free[i]
            free[i] = f
            nf += f
        if nf == 0:
            return True
        if not _free_cholesky(H, free, L):
            return False
        if (newton_done and not changed) or it == BOX_QP_MAX_ITER - 1:
            return True
        moving = _newton_direction(H, g, x, lower, upper, free, nf, L, d, y, held)
        slope = 0.0
        for i in range(n):
            slope += g[i] * d[i]
        newton = moving > 0 and slope < 0.0
        if not newton:  # the Cauchy step: the minimiser along -g on the free variables
            gg = 0.0
            gHg = 0.0
            for i in range(n):
                if free[i]:
                    gg += g[i] * g[i]
                    for j in range(n):
                        if free[j]:
                            gHg += g[i] * H[i, j] * g[j]
            if not gg > 0.0:
                return _free_cholesky(H, free, L)  # already optimal
            for i in range(n):
                d[i] = -g[i] * gg / gHg if free[i] else 0.0
        value = _value(H, q, x)
        step = 1.0
        while True:
            cut = False
            slope = 0.0  # first-order change along the projected step
            for i in range(n):
                t = x[i] + step * d[i]
                xt[i] = min(max(t, lower[i]), upper[i])
                cut |= xt[i] != t
                slope += g[i] * (xt[i] - x[i])
            if slope < 0.0 and _value(H, q, xt) - value <= _ARMIJO * slope:
                break
            step *= 0.5
            if step < _MIN_STEP:  # no descent left at this precision: x is optimal to round-off
                return _free_cholesky(H, free, L)
        newton_done = newton and moving == nf and step == 1.0 and not cut
        for i in range(n):
            x[i] = xt[i]
    return True


@njit(types.boolean(_mat, _vec, _mat, _vec, _vec, _vec, _mat, _mask, _mat, _mat),
      nogil=True, error_model="numpy")
def box_qp_gains(Quu, Qu, Qux, lower, upper, kff, K, free, L, work):
    """The control-limited Riccati step of one stage: ``kff`` from :func:`box_qp`, ``K`` on its free rows.

    Parameters
    ----------
    Quu : shape (nu, nu), Qu : shape (nu,), Qux : shape (nu, nz): the stage's quadratic model
    lower, upper : shape (nu,), bounds on the step ``du``
    kff : shape (nu,), in: the start of the QP, out: the feedforward step
    K : shape (nu, nz), output: ``-Quu_ff^{-1} Qux_f`` on the free rows, zero on the clamped rows
    free, L, work : as for :func:`box_qp` (``work`` of shape (5, nu))

    Returns
    -------
    bool
        False if ``Quu`` is not positive definite on the free controls.
    """
    if not box_qp(Quu, Qu, lower, upper, kff, free, L, work):
        return False
    nu, nz = K.shape
    y = work[3]
    nf = 0
    for i in range(nu):
        nf += free[i]
    for c in range(nz):
        a = 0
        for i in range(nu):
            if free[i]:
                y[a] = -Qux[i, c]
                a += 1
        _cholesky_solve_in_place(L, nf, y)
        a = 0
        for i in range(nu):
            if free[i]:
                K[i, c] = y[a]
                a += 1
            else:
                K[i, c] = 0.0
    return True


@njit(nogil=True)
def window_box(Z, lower, upper, window_state, window_half, stage_lower, stage_upper):
    """Per stage ``k < len(stage_lower)``, the box ``lower, upper`` (shape (1, nu); (0, nu): none)
    narrowed to each input's command window around the plan's state ``Z[k]``:
    ``Z[k, s_i] - h_i <= u_k,i <= Z[k, s_i] + h_i`` where ``s_i = window_state[i] >= 0``
    (:meth:`ridecontrol.models.Model.command_windows`), into ``stage_lower, stage_upper``.

    The window is frozen at the plan's states (not a constraint on the state's step), so a plan
    never asks for a command its actuator cannot follow: through a saturated rate the model's
    ``dF/du`` is zero, and a plan that strays there sees no effect of its command (windup).
    """
    n, nu = stage_lower.shape
    bounded = lower.shape[0] > 0
    for k in range(n):
        for i in range(nu):
            lo = lower[0, i] if bounded else -np.inf
            hi = upper[0, i] if bounded else np.inf
            s = window_state[i]
            if s >= 0:
                a, b = max(lo, Z[k, s] - window_half[i]), min(hi, Z[k, s] + window_half[i])
                # a state beyond the box (the window outside it): the box's nearest bound
                lo, hi = (a, b) if a <= b else ((hi, hi) if a > hi else (lo, lo))
            stage_lower[k, i] = lo
            stage_upper[k, i] = hi

