"""Frequency responses of the linearised model: from the road to body acceleration, suspension
travel and dynamic tyre load (transmissibility), passive or under a linear state feedback.

About equilibrium the model is ``dz/dt = A z + B u + E w``, its outputs
``y = C z + D u + F w``, and a linear policy ``u = -K z`` closes the loop. The road inputs
follow from the road profile ``h`` by the transfer factors the model declares
(:meth:`ridecontrol.models.Model.road_input_transfer`: ``(1, s)`` for ``(h, hdot)`` of the
quarter-car, with the wheelbase delay ``exp(-s tau)`` for the half-car's rear road), so

    H(j w) = sum_i G_i(j w) g_i(j w),     G = (C - D K) (j w I - A + B K)^-1 E + F,

with ``G`` evaluated by python-control. ``E`` is the central difference of the compiled
right-hand side in ``w`` and ``C, D, F`` those of the model's outputs: exact to rounding for
models affine in the road inputs and outputs, as the cars are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.base import require
from .iso2631 import wk_analog

__all__ = ["Transmissibility", "transmissibility", "OUTPUT_KINDS", "road_jacobian", "linear_outputs"]

#: The outputs whose transmissibility is computed, per corner where the model has corners.
OUTPUT_KINDS = ("body_acceleration", "deflection", "tyre_load")


@dataclass(frozen=True)
class Transmissibility:
    """Complex frequency responses from the road profile ``h`` to outputs of one closed loop.

    Attributes
    ----------
    frequency_hz : shape (nf,)
    responses : dict
        Output name (``body_acceleration``, ``wk_body_acceleration`` (ISO 2631-1 Wk-weighted),
        ``deflection<c>``, ``tyre_load<c>``) -> complex response, shape (nf,), per metre of road.
    units : dict
        Output name -> unit of ``|H|`` (e.g. ``"1/s^2"`` for acceleration per road metre).
    """

    frequency_hz: np.ndarray
    responses: dict
    units: dict

    def magnitude(self, name: str) -> np.ndarray:
        return np.abs(self.responses[name])

    def peak_frequency(self, name: str) -> float:
        """Frequency [Hz] of the largest ``|H|`` of output ``name``."""
        return float(self.frequency_hz[np.argmax(self.magnitude(name))])


def road_jacobian(model, step: float = 1e-6) -> np.ndarray:
    """``E = df/dw`` at equilibrium, shape (nz, nw), by central differences of the compiled rhs."""
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    E = np.empty((nz, nw))
    for j in range(nw):
        e = np.zeros(nw)
        e[j] = step
        E[:, j] = (model.f(np.zeros(nz), np.zeros(nu), e) - model.f(np.zeros(nz), np.zeros(nu), -e)) / (2 * step)
    return E


def linear_outputs(model, names) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(C, D, F)`` with ``y = C z + D u + F w`` for the outputs ``names``, from ``model.outputs``.

    The outputs are evaluated on unit vectors when they are linear (checked on a random point);
    otherwise (an MR damper's force, ``c1(u) ydot``, is a product of states) they are linearised at
    rest, the point the frequency response is of, by central differences.
    """
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    n = nz + nu + nw
    eye = np.eye(n)

    def evaluate(points):
        out = model.outputs(points[:, :nz], points[:, nz:nz + nu], points[:, nz + nu:])
        return np.column_stack([out[name] for name in names])  # (len(points), ny)

    M = evaluate(eye).T - evaluate(np.zeros((1, n))).T  # (ny, n)
    x = np.random.default_rng(0).normal(size=(1, n))
    if not np.allclose(evaluate(x).T, M @ x.T, rtol=1e-9, atol=1e-12 * np.abs(M).max()):
        h = 1e-6
        M = (evaluate(h * eye).T - evaluate(-h * eye).T) / (2 * h)
    return M[:, :nz], M[:, nz:nz + nu], M[:, nz + nu:]


def transmissibility(model, frequency_hz, K=None) -> Transmissibility:
    """Road-to-output frequency responses of ``model`` linearised about equilibrium.

    Parameters
    ----------
    model : Model
        Declaring corners and ``road_input_transfer``.
    frequency_hz : array_like, shape (nf,)
        Frequencies [Hz], > 0.
    K : array_like, shape (nu, nz), optional
        Feedback gain of the policy ``u = -K z`` (passive when omitted).
    """
    import control

    require(model, ("corners", "frequency"), "a frequency response")
    f = np.asarray(frequency_hz, dtype=float)
    if f.ndim != 1 or not np.all(f > 0):
        raise ValueError("frequency_hz must be a 1-d array of frequencies > 0")
    names = ["body_acceleration", *(f"{kind}{c}" for kind in OUTPUT_KINDS[1:] for c in model.corners)]
    A, B = model.linearise()
    E = road_jacobian(model)
    C, D, F = linear_outputs(model, names)
    K = np.zeros((model.n_inputs, model.n_states)) if K is None else np.asarray(K, dtype=float)
    loop = control.ss(A - B @ K, E, C - D @ K, F)
    omega = 2 * np.pi * f
    G = loop.frequency_response(omega).complex.reshape(len(names), E.shape[1], len(f))
    gains = model.road_input_transfer(1j * omega)  # (nw, nf)
    H = np.einsum("ywf,wf->yf", G, gains)
    responses = dict(zip(names, H))
    responses["wk_body_acceleration"] = responses["body_acceleration"] * wk_analog(f)
    units = {name: f"{model.unit(name)}/m" for name in names}
    units = {k: v.replace("m/s^2/m", "1/s^2").replace("m/m", "-") for k, v in units.items()}
    units["wk_body_acceleration"] = units["body_acceleration"]
    return Transmissibility(f, responses, units)
