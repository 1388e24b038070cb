"""Output objectives: comfort, travel, road holding and actuator terms added to the paper's cost.

Each term of ``[objective]`` (:class:`ridecontrol.params.ObjectiveParams`) adds, per corner,

    1/2 dt sum_{k<N} q r_k**2

to ``J``, with the residual ``r_k`` one of

* an output ``y_k`` (body acceleration, travel, dynamic tyre load, force: affine in ``z``,
  ``u``, ``f(z, u, w)`` and ``w``; :mod:`ridecontrol.kernels.outputs`);
* the Wk-weighted body acceleration, the output through the digital ISO 2631-1 filter of
  the ride metrics (:func:`ridecontrol.analysis.iso2631.wk_sos`), run from rest;
* the travel beyond the soft limit, ``sign(d) max(|d| - d_max, 0)``;
* the power ``u_c`` times the deflection rate.

Each term is an :class:`ObjectiveTerm` in :data:`OBJECTIVE_TERMS`: its residual's kind and a
function giving, for one corner of a model, the rows of its output. A new term is one such
function and one :func:`register_objective_term`; its weight is ``[objective.other_terms]``.

The gradient is exact for this discrete cost: the filter's adjoint is the same filter run
backwards in time (its matrix is lower-triangular Toeplitz), and the outputs' Jacobians come
from the model's ``jac``. For Gauss-Newton, :meth:`OutputCost.lq_model` gives the
linear-quadratic model in which the filter's states augment the state, so that the
Riccati sweep sees the weighting exactly.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import signal

from .analysis.iso2631 import wk_sos
from .params import ConfigError, ObjectiveParams
from .registry import Registry

__all__ = ["OutputCost", "wk_state_space", "ObjectiveTerm", "OBJECTIVE_TERMS", "register_objective_term",
           "PLAIN", "FILTERED", "EXCESS", "POWER"]

#: The residual of a term's output ``y``: ``y`` itself, ``y`` through the Wk filter, ``y`` beyond the
#: soft travel limit, and ``u_c y`` (a power).
PLAIN, FILTERED, EXCESS, POWER = range(4)


@dataclass(frozen=True)
class ObjectiveTerm:
    """An ``[objective]`` output term.

    Attributes
    ----------
    name : str
        Its weight's name in ``[objective]`` (``[objective.other_terms]`` for a registered one).
    rows : callable
        ``rows(model, corner) -> (Cz, Cu, Cf, Cw)``: the output is ``Cz z + Cu u + Cf f(z, u, w) + Cw w``
        at that corner (shapes (nz,), (nu,), (nz,), (nw,)).
    kind : int
        How the residual follows from the output: :data:`PLAIN`, :data:`FILTERED`, :data:`EXCESS` or :data:`POWER`.
    """

    name: str
    rows: Callable
    kind: int = PLAIN


#: ``[objective]`` term name -> :class:`ObjectiveTerm`.
OBJECTIVE_TERMS = Registry("objective term", ObjectiveTerm, instances=True)
register_objective_term = OBJECTIVE_TERMS.register


def _none(model):
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    return np.zeros(nz), np.zeros(nu), np.zeros(nz), np.zeros(nw)


def _body_acceleration(model, c):
    """d/dt of the body velocity above the corner."""
    z, u, _, w = _none(model)
    return z, u, model.body_velocity_matrix()[c], w


def _travel(model, c):
    z, u, f, w = _none(model)
    return model.deflection_matrix()[c], u, f, w


def _tyre_load(model, c):
    tyres = model.tyre_load_matrices()
    if tyres is None:
        raise ConfigError("objective.tyre_load", f"{model.name!r} declares no tyre loads")
    z, u, f, w = _none(model)
    return tyres[0][c], u, f, tyres[1][c]


def _force(model, c):
    z, _, f, w = _none(model)
    return z, np.eye(model.n_inputs)[c], f, w


def _deflection_rate(model, c):
    """The deflection rate, ``D f``: the power's factor beside ``u_c``."""
    z, u, _, w = _none(model)
    return z, u, model.deflection_matrix()[c], w


for _term in (ObjectiveTerm("body_acceleration", _body_acceleration),
              ObjectiveTerm("wk_body_acceleration", _body_acceleration, FILTERED),
              ObjectiveTerm("travel", _travel), ObjectiveTerm("travel_excess", _travel, EXCESS),
              ObjectiveTerm("tyre_load", _tyre_load), ObjectiveTerm("force", _force),
              ObjectiveTerm("power", _deflection_rate, POWER)):
    register_objective_term(_term)


@dataclass(frozen=True)
class _Row:
    name: str
    kind: int
    weight: float
    Cz: np.ndarray
    Cu: np.ndarray
    Cf: np.ndarray
    Cw: np.ndarray
    u_index: int = -1  # POWER: the input that multiplies the output


def wk_state_space(dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(Ad, Bd, Cd, Dd)`` of the digital Wk filter at step ``dt``: the cascade of its sections.

    ``x_{k+1} = Ad x_k + Bd a_k``, ``a_w,k = Cd x_k + Dd a_k`` from ``x_0 = 0`` gives
    ``scipy.signal.sosfilt(wk_sos(1/dt), a)``.
    """
    Ad, Bd, Cd, Dd = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0
    for section in wk_sos(1.0 / dt):
        a, b, c, d = signal.tf2ss(section[:3], section[3:])
        b, c, d = b[:, 0], c[0], float(d[0, 0])
        n = len(Ad)
        # the section's input is the cascade's output so far: y = Cd x + Dd u
        Ad = np.block([[Ad, np.zeros((n, 2))], [np.outer(b, Cd), a]])
        Bd = np.concatenate([Bd, b * Dd])
        Cd = np.concatenate([d * Cd, c])
        Dd = d * Dd
    return Ad, Bd, Cd, Dd


class OutputCost:
    """The ``[objective]`` terms of one model on a grid of step ``dt``.

    Parameters
    ----------
    model : Model
        It must declare corners (deflection and body velocity rows) and, for ``tyre_load``,
        its tyre rows (:meth:`ridecontrol.models.base.Model.tyre_load_matrices`).
    objective : ObjectiveParams
    dt : float
        Step of the grid [s] (the Wk filter is designed for it).
    """

    #: State of the Wk filters at the first step, as ``scipy.signal.sosfilt``'s ``zi`` of shape
    #: (sections, 2, filtered rows); ``None``: at rest. See :meth:`starting_from`.
    filter_zi = None

    def __init__(self, model, objective: ObjectiveParams, dt: float):
        self.objective = objective
        self.rows = self._rows(model, objective)
        nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
        stack = lambda name, width: np.ascontiguousarray(  # noqa: E731
            np.array([getattr(r, name) for r in self.rows], dtype=float).reshape(len(self.rows), width))
        self.Cz, self.Cu, self.Cf, self.Cw = stack("Cz", nz), stack("Cu", nu), stack("Cf", nz), stack("Cw", nw)
        self.q = np.array([r.weight for r in self.rows])
        self.kind = np.array([r.kind for r in self.rows])
        self.filtered = np.flatnonzero(self.kind == FILTERED)
        self.dt = dt
        if len(self.filtered):
            try:
                self.sos = wk_sos(1.0 / dt)
            except ValueError as error:
                raise ConfigError("objective.wk_body_acceleration", str(error)) from None
            self.filter = wk_state_space(dt)
        self.travel_max = objective.travel_max

    @property
    def names(self) -> tuple[str, ...]:
        """One name per residual, e.g. ``"wk_body_acceleration_front"``."""
        return tuple(r.name for r in self.rows)

    @property
    def n_filter_states(self) -> int:
        return len(self.filtered) * (len(self.filter[0]) if len(self.filtered) else 0)

    @staticmethod
    def _rows(model, objective: ObjectiveParams) -> list[_Row]:
        from .models.base import require

        require(model, ("corners",), "an [objective] with output terms")
        rows = []
        for name in objective.terms:
            if name not in OBJECTIVE_TERMS:
                raise ConfigError(f"objective.other_terms.{name}", f"unknown term; the registered terms are "
                                                                   f"{sorted(OBJECTIVE_TERMS)}")
            term = OBJECTIVE_TERMS[name]
            for c, q in enumerate(objective.corner_weights(name, len(model.corners))):
                if q != 0.0:
                    rows.append(_Row(name + model.corners[c], term.kind, q, *term.rows(model, c),
                                     u_index=c if term.kind == POWER else -1))
        return rows

    # --- a window that starts with the filters' memory of the past ---------------------

    def filter_state_after(self, Y, zi=None) -> np.ndarray:
        """The Wk filters' state (``sosfilt``'s ``zi``, see :attr:`filter_zi`) after the outputs
        ``Y`` (N, m) of :meth:`outputs`, from ``zi`` (``None``: at rest)."""
        return self._wk(Y[:, self.filtered], zi)[1]

    def _wk(self, x, zi):
        """``sosfilt``'s ``(filtered x, final state)`` of the columns ``x`` from state ``zi`` (``None``: rest)."""
        zi = np.zeros((len(self.sos), 2, x.shape[1])) if zi is None else zi
        return signal.sosfilt(self.sos, x, axis=0, zi=zi)

    def starting_from(self, zi) -> "OutputCost":
        """A copy whose Wk-filtered residuals start from the filter state ``zi`` instead of rest
        (a re-planning window after the road so far). The state is a constant of the window:
        the gradients and the Gauss-Newton model keep their form."""
        other = copy.copy(self)
        other.filter_zi = np.array(zi, dtype=float)
        return other

    # --- evaluation ----------------------------------------------------------------------

    def outputs(self, model, Z, U, W, jacobians: bool = False):
        """``(Y, Yz, Yu)``: the outputs (N, m) and, if asked, their Jacobians (N, m, nz), (N, m, nu)."""
        from .kernels.outputs import output_signals  # here: validating a configuration loads no compiled kernel

        n, m = U.shape[0], len(self.rows)
        Y = np.empty((n, m))
        Yz = np.empty((n if jacobians else 0, m, model.n_states))
        Yu = np.empty((n if jacobians else 0, m, model.n_inputs))
        output_signals(model.rhs, model.jac, Z, U, W, model.p, self.Cz, self.Cu, self.Cf, self.Cw, Y, Yz, Yu)
        return Y, Yz, Yu

    def residuals(self, Y, U) -> tuple[np.ndarray, np.ndarray]:
        """``(R, S)``: residuals (N, m) and ``dR/dY`` on the diagonal (N, m; filtered rows: 1)."""
        R, S = Y.copy(), np.ones_like(Y)
        if len(self.filtered):
            R[:, self.filtered] = self._wk(Y[:, self.filtered], self.filter_zi)[0]
        for i, row in enumerate(self.rows):
            if row.kind == EXCESS:
                excess = np.abs(Y[:, i]) - self.travel_max
                beyond = excess > 0.0
                R[:, i] = np.where(beyond, np.sign(Y[:, i]) * excess, 0.0)
                S[:, i] = beyond
            elif row.kind == POWER:
                R[:, i] = U[:, row.u_index] * Y[:, i]
                S[:, i] = U[:, row.u_index]
        return R, S

    def cost(self, model, Z, U, W) -> float:
        """The output terms' share of ``J``."""
        R, _ = self.residuals(self.outputs(model, Z, U, W)[0], U)
        return 0.5 * self.dt * float(np.sum(self.q * np.sum(R * R, axis=0)))

    def cost_and_stage_gradients(self, model, Z, U, W) -> tuple[float, np.ndarray, np.ndarray]:
        """The output terms' cost and their partial derivatives ``dJ/dz_k`` (N, nz), ``dJ/du_k`` (N, nu).

        The partial derivatives hold ``z_k`` and ``u_k`` apart from the dynamics (with the
        filters' states carried through): the discrete adjoint adds them at each step.
        """
        Y, Yz, Yu = self.outputs(model, Z, U, W, jacobians=True)
        R, S = self.residuals(Y, U)
        Rbar = self.dt * self.q * R  # dJ/dR
        Ybar = Rbar * S
        if len(self.filtered):  # the transposed filter: the filter run backwards in time
            Ybar[:, self.filtered] = signal.sosfilt(self.sos, Rbar[::-1, self.filtered], axis=0)[::-1]
        Lz = np.einsum("km,kmz->kz", Ybar, Yz)
        Lu = np.einsum("km,kmu->ku", Ybar, Yu)
        for i, row in enumerate(self.rows):
            if row.kind == POWER:
                Lu[:, row.u_index] += Rbar[:, i] * Y[:, i]
        return 0.5 * float(np.sum(Rbar * R)), np.ascontiguousarray(Lz), np.ascontiguousarray(Lu)

    # --- Gauss-Newton model --------------------------------------------------------------

    def lq_model(self, model, Z, U, W, A, B, QT, Qz, Qu, dt):
        """The Gauss-Newton linear-quadratic model of the whole cost on the augmented state.

        The state ``x = (z, x_f)`` carries one copy of the Wk filter's states per filtered
        row. Second derivatives of the dynamics and of the outputs are left out (Gauss-Newton);
        first derivatives are exact, so ``lx``, ``lu`` give the exact gradient through the sweep.

        Parameters
        ----------
        A (N, nz, nz), B (N, nz, nu) : RK4 step Jacobians along ``(Z, U)``
        QT, Qz, Qu, dt : the quadratic cost of ``[weights]``

        Returns
        -------
        Ax, Bx, lx, lu, Lxx, Lux, Luu, lxN, LxxN
            The arguments of :func:`ridecontrol.kernels.riccati.lq_sweep`.
        """
        n, nz, nu = U.shape[0], model.n_states, model.n_inputs
        nf = self.n_filter_states
        nx = nz + nf
        Y, Yz, Yu = self.outputs(model, Z, U, W, jacobians=True)
        R, S = self.residuals(Y, U)
        # residual Jacobians on the augmented state
        Rx = np.zeros((n, len(self.rows), nx))
        Rx[:, :, :nz] = S[:, :, None] * Yz
        Ru = S[:, :, None] * Yu
        Ax = np.zeros((n, nx, nx))
        Ax[:, :nz, :nz] = A
        Bx = np.zeros((n, nx, nu))
        Bx[:, :nz] = B
        if nf:
            Ad, Bd, Cd, Dd = self.filter
            size = len(Ad)
            for j, i in enumerate(self.filtered):
                block = slice(nz + j * size, nz + (j + 1) * size)
                Ax[:, block, block] = Ad
                Ax[:, block, :nz] = Bd[None, :, None] * Yz[:, i, None, :]
                Bx[:, block, :] = Bd[None, :, None] * Yu[:, i, None, :]
                Rx[:, i, :nz] = Dd * Yz[:, i]
                Rx[:, i, block] = Cd
                Ru[:, i] = Dd * Yu[:, i]
        for i, row in enumerate(self.rows):
            if row.kind == POWER:
                Ru[:, i, row.u_index] += Y[:, i]
        wq = dt * self.q
        lx = np.einsum("km,m,kmx->kx", R, wq, Rx)
        lx[:, :nz] += dt * Z[:-1] @ Qz.T
        lu = np.einsum("km,m,kmu->ku", R, wq, Ru) + dt * U @ Qu.T
        Lxx = np.einsum("kmx,m,kmy->kxy", Rx, wq, Rx, optimize=True)
        Lxx[:, :nz, :nz] += dt * Qz
        Lux = np.einsum("kmu,m,kmx->kux", Ru, wq, Rx, optimize=True)
        Luu = np.einsum("kmu,m,kmv->kuv", Ru, wq, Ru, optimize=True) + dt * Qu
        lxN = np.zeros(nx)
        lxN[:nz] = QT @ Z[-1]
        LxxN = np.zeros((nx, nx))
        LxxN[:nz, :nz] = QT
        c = np.ascontiguousarray
        return tuple(c(a) for a in (Ax, Bx, lx, lu, Lxx, Lux, Luu, lxN, LxxN))
