"""Figures. Each function draws on the ``ax`` it is given (or a new figure) and returns it.

Only ``matplotlib.figure.Figure`` is used, never pyplot, so nothing depends on a display.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["new_axes", "plot_signals", "plot_comparison", "plot_cost_history", "plot_hysteresis", "optimum_figures",
           "response_figure", "plot_runs", "comparison_figure", "retained_figure", "plot_sweep", "transmissibility_figure"]



def new_axes(nrows: int = 1, ncols: int = 1, size=(7.0, 3.0), **kwargs):
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes.ravel() if axes.size > 1 else axes[0, 0]


def _unit(name, trajectory) -> str:
    """A signal's unit as the trajectory's model declares it, in mathtext."""
    return trajectory.model.unit(name).replace("^2", "$^2$")


def _words(name, trajectory) -> str:
    return trajectory.model.label(name)


def _label(name, trajectory, wrap: int | None = None):
    """``words [unit]``; with ``wrap``, broken onto two lines at the space nearest the middle when longer."""
    text = f"{_words(name, trajectory)} [{_unit(name, trajectory)}]"
    if wrap is None or len(text) <= wrap:
        return text
    spaces = [i for i, c in enumerate(text) if c == " " and text[:i].count("$") % 2 == 0]  # not inside $...$
    cut = min(spaces, key=lambda i: abs(i - len(text) / 2))
    return text[:cut] + "\n" + text[cut + 1:]


def plot_signals(trajectory, names, ax=None, **style):
    """Signals of one trajectory against time."""
    if ax is None:
        _, ax = new_axes()
    for name in names:
        ax.plot(trajectory.t, trajectory[name], label=_words(name, trajectory), **style)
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


def plot_hysteresis(runs: dict, ax=None, t_from: float = 0.0, corner: str = ""):
    """Restoring force against suspension deflection of one corner (suffix): the hysteresis loop."""
    if ax is None:
        _, ax = new_axes(size=(5.0, 4.0))
    x, y = f"deflection{corner}", f"restoring_force{corner}"
    for label, trajectory in runs.items():
        keep = trajectory.t >= t_from
        ax.plot(trajectory[x][keep], trajectory[y][keep], label=label, lw=1)
    first = next(iter(runs.values()))
    ax.set_xlabel(_label(x, first))
    ax.set_ylabel(_label(y, first))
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


def plot_runs(runs: dict, name: str, ax=None, wrap: int | None = None):
    """One signal of any number of trajectories overlaid, line styles cycling so that
    coinciding curves (e.g. tracking on the nominal plant and the optimum) stay visible."""
    if ax is None:
        _, ax = new_axes()
    for i, (label, trajectory) in enumerate(runs.items()):
        # earlier curves wider and later ones dashed, so coinciding curves leave both visible
        ax.plot(trajectory.t, trajectory[name], label=label, lw=max(2.2 - 0.4 * i, 0.8),
                ls="-" if i < 4 else (0, (4, 2)))
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(_label(name, next(iter(runs.values())), wrap))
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
    """Body acceleration, suspension travel per corner and force per actuator of several controllers."""
    model = next(iter(runs.values())).model
    names = ("body_acceleration", *(f"deflection{c}" for c in model.corners), *model.input_names)
    runs = merge_identical(runs, names)  # a curve hidden under its twin would look missing
    many = len(names) > 3
    fig, axes = new_axes(len(names), 1, size=(9.0, 2.2 if many else 2.6), sharex=True)
    for ax, name in zip(axes, names):
        plot_runs(runs, name, ax=ax, wrap=22 if many else None)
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


def _capitalised(text: str) -> str:
    return text[:1].upper() + text[1:]


def optimum_figures(result, uncontrolled, t_ss: float | None = None) -> dict:
    """The figures of an optimisation, by file name, for any model.

    ``cost_history.png`` (cost and distance to the final cost against iteration),
    ``control.png`` (force per actuator), ``displacements.png`` (the model's
    ``response_panels``, uncontrolled against controlled, with the road beneath),
    ``hysteresis.png`` (the loop of each corner's spring, if the model has corners).
    """
    controlled = result.trajectory
    model = controlled.model
    figures = {}
    fig, (ax, gap) = new_axes(1, 2, size=(5.0, 3.2))
    plot_cost_history(result.cost_history, ax=ax)
    ax.set_title(f"Cost against iteration ({result.method})")
    excess = result.cost_history[:-1] - result.cost
    plot_cost_history(excess[excess > 0], ax=gap)
    gap.set_ylabel("$J - J_{final}$ [-]")
    gap.set_title(f"Distance to the final cost $J_{{final}}$ = {result.cost:.10g}")
    figures["cost_history.png"] = fig

    fig, ax = new_axes()
    plot_signals(controlled, list(model.input_names), ax=ax)
    ax.set_title("Optimal actuator force" + ("s" if model.n_inputs > 1 else ""))
    figures["control.png"] = fig

    runs = {"uncontrolled (u = 0)": uncontrolled, "controlled (optimal u)": controlled}
    panels = model.response_panels
    if panels:
        fig, axes = new_axes(len(panels), 1, size=(8.0, 3.0 if len(panels) <= 2 else 2.2), sharex=True)
        axes = np.atleast_1d(axes)
        for ax, (name, road) in zip(axes, panels):
            if road is not None:
                ax.plot(uncontrolled.t, uncontrolled[road], color="0.6", lw=0.8, label=model.label(road))
            plot_comparison(runs, name, ax=ax, t_ss=t_ss)
            ax.set_title(_capitalised(model.label(name)))
            ax.get_legend().remove()
            ax.set_xlabel("")
        axes[-1].set_xlabel("time $t$ [s]")
        handles = dict(zip(*reversed(axes[0].get_legend_handles_labels())))
        for ax in axes[1:]:  # a road drawn only in a later panel still gets its entry
            handles |= {k: v for k, v in zip(*reversed(ax.get_legend_handles_labels())) if k not in handles}
        fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=4, fontsize="small")
        figures["displacements.png"] = fig

    if model.offers("corners"):
        corners = model.corners
        fig, axes = new_axes(1, len(corners), size=(6.0, 4.5))
        for ax, corner in zip(np.atleast_1d(axes), corners):
            plot_hysteresis(runs, ax=ax, corner=corner)
            where = f" ({corner.strip('_')})" if corner else ""
            ax.set_title(f"Hysteresis loop of the suspension spring{where}")
        figures["hysteresis.png"] = fig
    return figures


def transmissibility_figure(results: dict, model, title: str = ""):
    """``|H|`` from the road to body acceleration (plain and Wk-weighted), suspension travel and
    dynamic tyre load per corner, one line per controller, on log-log axes.

    ``results`` maps a controller label to its :class:`ridecontrol.analysis.frequency.Transmissibility`.
    """
    panels = (("body acceleration / road", ["body_acceleration", "wk_body_acceleration"]),
              ("suspension travel / road", [f"deflection{c}" for c in model.corners]),
              ("dynamic tyre load / road", [f"tyre_load{c}" for c in model.corners]))
    fig, axes = new_axes(3, 1, size=(8.0, 2.8), sharex=True)
    styles = ("-", "--", ":", "-.")
    for ax, (what, names) in zip(axes, panels):
        for i, (label, tr) in enumerate(results.items()):
            for j, name in enumerate(names):
                corner = next((c for c in model.corners if c and name.endswith(c)), "")
                detail = "Wk-weighted" if name.startswith("wk_") else corner.strip("_")
                line_label = f"{label} ({detail})" if detail else label
                ax.loglog(tr.frequency_hz, tr.magnitude(name), ls=styles[j % len(styles)], color=f"C{i}",
                          lw=1.2, label=line_label)
        unit = next(iter(results.values())).units[names[0]].replace("^2", "$^2$")
        ax.set_ylabel(f"|H| [{unit}]")
        ax.set_title(what, fontsize="medium")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="x-small", ncol=2, loc="best")
    axes[-1].set_xlabel("frequency $f$ [Hz]")
    if title:
        fig.suptitle(title)
    return fig
