"""Figures of an identification: measured against simulated signals, and hysteresis loops."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..results import SimulationDiverged
from ..plotting import draw_with_zoom, new_axes, time_axes, zoom_window
from .simulator import RecordSimulator

__all__ = ["fit_figure", "hysteresis_figure"]


def fit_figure(result, model):
    """Per record (estimation, validation), one row per signal: measured and simulated against time,
    and their difference, beside a zoom on the record's last second where the two can be told apart."""
    runs = result.simulated
    signals = runs["record"][2]
    fig = Figure(figsize=(7.0 * len(runs), 2.4 * len(signals)), layout="constrained")
    for sub, (label, (record, y, names)) in zip(np.atleast_1d(fig.subfigures(1, len(runs))), runs.items()):
        fits = result.fit if label == "record" else result.validation
        zoom = zoom_window(record.t)
        _, mains, zooms = time_axes(len(signals), zoom, fig=sub)

        def draw(ax, row, t0, t1, record=record, y=y, names=names, fits=fits, label=label):
            name = signals[row]
            measured, simulated = record.signals[name], y[:, names.index(name)]
            ax.plot(record.t, measured, lw=1.6, color="0.6", label="measured")
            ax.plot(record.t, simulated, lw=0.7, color="C3", label="fitted model")
            ax.plot(record.t, measured - simulated, lw=0.5, color="C0", label="measured - fitted")
            ax.set_ylabel(f"{model.label(name)} [{model.unit(name)}]".replace("^2", "$^2$"), fontsize=8)
            ax.set_title(f"{'estimation' if label == 'record' else 'validation'} record: {model.label(name)}, "
                         f"fit {fits[name]['fit_percent']:.2f} %", fontsize=9)
            ax.grid(True, alpha=0.3)
            if row == 0:
                ax.legend(loc="upper right", fontsize=7)

        draw_with_zoom(mains, zooms, zoom, 0.0, draw)
    return fig


def _loop(model, record, dt, z0, names):
    """The loop signals of ``model`` simulated along ``record`` (states or ``model.outputs``)."""
    sim = RecordSimulator(model, record, dt, (), [next(iter(record.signals))])
    Z = sim.states(model, z0, False)[0]
    W = sim.W[:: 2 * sim.substeps]
    values = dict(zip(model.state_names, Z.T)) | model.outputs(Z, record.u, W)
    return values[names[0]], values[names[1]]


def hysteresis_figure(result, start_config):
    """The hysteresis loop the model declares (:attr:`Model.identification_loop`) along the estimation
    record: the start model, the fitted model, and the loop seen in the measurements where the model
    can tell it (:meth:`Model.measured_loop`, e.g. the quarter-car's spring force from its body's
    force balance)."""
    fitted = result.config
    model = fitted.model()
    names = model.identification_loop
    fig, ax = new_axes(size=(6.0, 4.5))
    if names is None:
        ax.set_title(f"{model.name} declares no hysteresis loop")
        return fig
    record = result.simulated["record"][0]
    dt = fitted.horizon.dt
    start = result.starts[0]["start"] if result.starts else {}
    start_config = start_config.with_values(start) if start else start_config  # the start the fit used (clipped)
    for config, label, style in ((start_config, "start model", dict(color="0.6", lw=0.8, ls="--")),
                                 (fitted, "fitted model", dict(color="C3", lw=1.0))):
        try:
            x, y = _loop(config.model(), record, dt, np.array(config.initial_state), names)
        except SimulationDiverged as error:  # a start far off may diverge: the fit still stands
            ax.plot([], [], label=f"{label}: not drawn, its simulation diverges at t = {error.t:g} s", **style)
            continue
        ax.plot(x, y, label=label, **style)
    z0 = np.array(fitted.initial_state)
    measured = model.measured_loop(record.signals, record.u, lambda name: _loop(model, record, dt, z0, (name, name))[0],
                                   fitted=tuple(getattr(result, "keys", ())))
    if measured is not None:
        ax.plot(measured[0], measured[1], ".", ms=1.5, color="C0", alpha=0.5, label=measured[2])
    ax.set_xlabel(f"{model.label(names[0])} [{model.unit(names[0])}]")
    ax.set_ylabel(f"{model.label(names[1])} [{model.unit(names[1])}]")
    ax.set_title("Hysteresis loop along the estimation record")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return fig
