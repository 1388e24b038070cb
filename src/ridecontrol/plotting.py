"""Figures. Each function draws on the ``ax`` it is given (or a new figure) and returns it.

Only ``matplotlib.figure.Figure`` is used, never pyplot, so nothing depends on a display.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["new_axes", "plot_signals", "plot_comparison", "plot_cost_history", "plot_hysteresis",
           "response_figure", "plot_runs", "comparison_figure", "retained_figure", "plot_sweep"]

UNITS = {"x1": "m", "x2": "m", "v1": "m/s", "v2": "m/s", "s": "m", "u": "N", "h": "m",
         "deflection": "m", "restoring_force": "N", "body_acceleration": "m/s$^2$"}
LABELS = {"x1": "wheel $x_1$", "x2": "body $x_2$", "h": "road $h$", "u": "actuator force $u$",
          "s": "hysteretic $s$", "deflection": "suspension deflection $x_2 - x_1$",
          "restoring_force": r"restoring force $\Phi$", "body_acceleration": "body acceleration"}


def new_axes(nrows: int = 1, ncols: int = 1, size=(7.0, 3.0), **kwargs):
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes.ravel() if axes.size > 1 else axes[0, 0]


def _unit(name, trajectory=None):
    """A signal's unit: what the trajectory's model declares, else the quarter-car names above."""
    unit = "-" if trajectory is None else trajectory.model.unit(name)
    return UNITS.get(name, "-") if unit == "-" else unit


def _label(name, trajectory=None):
    return f"{LABELS.get(name, name)} [{_unit(name, trajectory)}]"


def plot_signals(trajectory, names, ax=None, **style):
    """Signals of one trajectory against time."""
    if ax is None:
        _, ax = new_axes()
    for name in names:
        ax.plot(trajectory.t, trajectory[name], label=LABELS.get(name, name), **style)
    ax.set_xlabel("time $t$ [s]")
    unit = {_unit(n, trajectory) for n in names}
    ax.set_ylabel(_label(names[0], trajectory) if len(names) == 1 else f"[{unit.pop()}]" if len(unit) == 1 else "")
    ax.grid(True, alpha=0.3)
    if len(names) > 1:
        ax.legend(loc="upper right")
    return ax


def plot_comparison(runs: dict, name: str, ax=None, t_ss: float | None = None):
    """One signal of several trajectories (e.g. uncontrolled and controlled) overlaid."""
    if ax is None:
        _, ax = new_axes()
    for (label, trajectory), width in zip(runs.items(), (1.0, 1.4, 1.2, 1.2, 1.2)):
        ax.plot(trajectory.t, trajectory[name], label=label, lw=width)
    if t_ss is not None:
        ax.axvline(t_ss, color="0.5", ls=":", lw=1, label=f"steady state from {t_ss:g} s")
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(_label(name, next(iter(runs.values()), None)))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return ax


def plot_cost_history(costs, ax=None, label=None):
    """Cost ``J`` against iteration number (log scale)."""
    if ax is None:
        _, ax = new_axes()
    ax.semilogy(np.arange(len(costs)), costs, marker="." if len(costs) < 60 else None, label=label)
    ax.set_xlabel("iteration")
    ax.set_ylabel("cost $J$ [-]")
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_hysteresis(runs: dict, ax=None, t_from: float = 0.0):
    """Restoring force against suspension deflection: the hysteresis loop."""
    if ax is None:
        _, ax = new_axes(size=(5.0, 4.0))
    for label, trajectory in runs.items():
        keep = trajectory.t >= t_from
        ax.plot(trajectory["deflection"][keep], trajectory["restoring_force"][keep], label=label, lw=1)
    ax.set_xlabel(_label("deflection"))
    ax.set_ylabel(_label("restoring_force"))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return ax


def response_figure(trajectory, title: str = ""):
    """The model's ``plot_signals`` (quarter-car: road, wheel, body), one panel each."""
    panels = [[p] if isinstance(p, str) else list(p) for p in trajectory.model.plot_signals]
    fig, axes = new_axes(len(panels), 1, size=(8.0, 2.2), sharex=True)
    axes = [axes] if len(panels) == 1 else axes
    for ax, names in zip(axes, panels):
        plot_signals(trajectory, names, ax=ax)
        ax.set_xlabel("")
    axes[-1].set_xlabel("time $t$ [s]")
    if title:
        fig.suptitle(title)
    return fig


def plot_runs(runs: dict, name: str, ax=None):
    """One signal of any number of trajectories overlaid, line styles cycling so that
    coinciding curves (e.g. tracking on the nominal plant and the optimum) stay visible."""
    if ax is None:
        _, ax = new_axes()
    for i, (label, trajectory) in enumerate(runs.items()):
        # earlier curves wider and later ones dashed, so coinciding curves leave both visible
        ax.plot(trajectory.t, trajectory[name], label=label, lw=max(2.2 - 0.4 * i, 0.8),
                ls="-" if i < 4 else (0, (4, 2)))
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(_label(name))
    ax.grid(True, alpha=0.3)
    return ax


def merge_identical(runs: dict, names) -> dict:
    """Runs whose signals ``names`` are all equal to an earlier run's become one legend entry."""
    merged: dict = {}
    for label, trajectory in runs.items():
        twin = next((k for k, t in merged.items()
                     if all(np.array_equal(t[n], trajectory[n]) for n in names)), None)
        if twin is None:
            merged[label] = trajectory
        else:
            merged[f"{twin} = {label}"] = merged.pop(twin)
    return merged


def comparison_figure(runs: dict, title: str = ""):
    """Body acceleration, suspension travel and actuator force of several controllers."""
    names = ("body_acceleration", "deflection", "u")
    runs = merge_identical(runs, names)  # a curve hidden under its twin would look missing
    fig, axes = new_axes(3, 1, size=(9.0, 2.6), sharex=True)
    for ax, name in zip(axes, names):
        plot_runs(runs, name, ax=ax)
        ax.set_xlabel("")
    axes[-1].set_xlabel("time $t$ [s]")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", fontsize="small",
               ncol=min(len(runs), 5))
    if title:
        fig.suptitle(title)
    return fig


def retained_figure(plants, controllers, values: dict, title: str = ""):
    """Grouped bars: the fraction of its nominal benefit each controller keeps on each plant.

    ``values`` maps a panel title to an array (len(plants), len(controllers)); ``nan``
    (no nominal benefit to keep) is drawn as a hatched gap at zero.
    """
    fig, axes = new_axes(len(values), 1, size=(10.0, 3.2))
    axes = np.atleast_1d(axes)
    x = np.arange(len(plants))
    width = 0.8 / max(len(controllers), 1)
    for ax, (panel, v) in zip(axes, values.items()):
        for j, name in enumerate(controllers):
            ax.bar(x + (j - (len(controllers) - 1) / 2) * width, 100 * np.nan_to_num(v[:, j], nan=0.0),
                   width, label=name, hatch=None)
        ax.axhline(100, color="0.3", lw=0.8, ls="--")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(x, plants, rotation=20, ha="right", fontsize="small")
        ax.set_ylabel("benefit kept [%]")
        ax.set_title(panel, fontsize="medium")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(loc="best", fontsize="small", ncol=len(controllers))
    if title:
        fig.suptitle(title)
    return fig


def _positions(values):
    """Numbers stay numbers; anything else (lists, names) becomes categories 0, 1, ..."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float), None
    labels = list(dict.fromkeys(map(str, values)))
    return np.array([labels.index(str(v)) for v in values], dtype=float), labels


def plot_sweep(x, y, groups=None, x_label="", y_label="", group_label=None, ax=None, max_lines=8):
    """A metric of sweep cases against one swept value, one line per value of another.

    Where several cases share ``x`` within a group (more axes were swept), their points are
    drawn and the line joins their means. Beyond ``max_lines`` numeric groups the points
    are coloured by group value instead.
    """
    if ax is None:
        _, ax = new_axes(size=(6.5, 4.0))
    xs, x_ticks = _positions(x)
    y = np.asarray(y, dtype=float)
    if groups is None:
        groups = [None] * len(xs)
    g_values, g_labels = _positions(groups) if groups[0] is not None else (np.zeros(len(xs)), None)
    unique = np.unique(g_values)
    if g_labels is None and groups[0] is not None and len(unique) > max_lines:
        points = ax.scatter(xs, y, c=g_values, cmap="viridis", s=18)
        ax.figure.colorbar(points, ax=ax, label=group_label)
    else:
        for g in unique:
            keep = g_values == g
            xg, yg = xs[keep], y[keep]
            at = np.unique(xg)
            mean = np.array([yg[xg == v].mean() for v in at])
            if groups[0] is None:
                label = None
            else:
                label = g_labels[int(g)] if g_labels is not None else f"{g:g}"
            line, = ax.plot(at, mean, marker="o", ms=4, label=label)
            if len(at) < len(xg):
                ax.plot(xg, yg, ".", color=line.get_color(), alpha=0.5)
        if groups[0] is not None:
            ax.legend(title=group_label, fontsize=8, title_fontsize=8, loc="best")
    if x_ticks is not None:
        ax.set_xticks(range(len(x_ticks)), x_ticks, rotation=20, fontsize=8)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.grid(True, alpha=0.3)
    return ax
