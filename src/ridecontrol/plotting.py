"""Figures. Each function draws on the ``ax`` it is given (or a new figure) and returns it.

Only ``matplotlib.figure.Figure`` is used, never pyplot, so nothing depends on a display.
Conventions every figure keeps: labels in words with SI units (angles in degrees); time
histories show ``t >= t_from`` (``[analysis] metrics_from``) and, when that window is longer
than ``2 * ZOOM_SECONDS``, a zoom column with its last :data:`ZOOM_SECONDS`, where content
at 10 Hz is readable (over 5 s it is a blur); hysteresis loops show the steady state only.
"""

from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatterSciNotation, MaxNLocator

__all__ = ["new_axes", "plot_signals", "plot_comparison", "plot_cost_history", "plot_hysteresis", "optimum_figures",
           "response_figure", "plot_runs", "comparison_figure", "plot_metric_bars", "retained_figure", "plot_sweep",
           "transmissibility_figure", "convergence_figure", "zoom_window", "ZOOM_SECONDS"]

#: Length of the zoom column of the time histories [s]: ten periods of 10 Hz content.
ZOOM_SECONDS = 1.0


def new_axes(nrows: int = 1, ncols: int = 1, size=(7.0, 3.0), **kwargs):
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes.ravel() if axes.size > 1 else axes[0, 0]


def _display(name, trajectory, keep=slice(None)):
    """A signal's values (at ``keep``) and unit as figures show them: angles in degrees, the rest in SI."""
    unit = trajectory.model.unit(name)
    values = np.asarray(trajectory[name])[keep]
    if unit.startswith("rad"):
        return np.degrees(values), "deg" + unit[3:]
    return values, unit


def _unit(name, trajectory) -> str:
    """A signal's unit as figures show it (see :func:`_display`), in mathtext."""
    return _display(name, trajectory, slice(0))[1].replace("^2", "$^2$")


def _window(t, t_from: float = 0.0, t_to: float | None = None):
    """The samples with ``t_from <= t <= t_to`` (a tolerance of a microsecond keeps grid points)."""
    keep = t >= t_from - 1e-9
    return keep if t_to is None else keep & (t <= t_to + 1e-9)


def zoom_window(t, t_from: float = 0.0):
    """``(t0, t1)`` of the zoom column, the last :data:`ZOOM_SECONDS` of the record; ``None`` when
    the window ``t >= t_from`` is at most twice that long and readable as it is."""
    t_end = float(t[-1])
    return (t_end - ZOOM_SECONDS, t_end) if t_end - t_from > 2 * ZOOM_SECONDS else None


def time_axes(n_rows: int, zoom, fig=None, width: float = 8.0, row_height: float = 2.2):
    """Rows of time-history axes sharing the time axis, beside a zoom column a quarter as wide when
    ``zoom`` (from :func:`zoom_window`) is given, sharing each row's ordinate.

    Returns ``(fig, mains, zooms)``; ``zooms`` holds ``None`` per row without a zoom. ``fig`` may be
    a subfigure to draw into.
    """
    fig = fig or Figure(figsize=(width, row_height * n_rows), layout="constrained")
    if zoom is None:
        return fig, list(fig.subplots(n_rows, 1, squeeze=False, sharex=True)[:, 0]), [None] * n_rows
    axes = fig.subplots(n_rows, 2, squeeze=False, sharex="col", sharey="row", width_ratios=[3, 1])
    return fig, list(axes[:, 0]), list(axes[:, 1])


def draw_with_zoom(mains, zooms, zoom, t_from: float, draw) -> None:
    """``draw(ax, i, t_from, t_to)`` for row ``i`` on its main axes over ``t >= t_from`` and on its
    zoom axes over ``zoom``; the zoomed span is shaded on the main axes. Time labels go to the
    bottom row, the zoom column keeps no legend and no ordinate label."""
    for i, (ax, small) in enumerate(zip(mains, zooms)):
        draw(ax, i, t_from, None)
        ax.set_xlabel("")
        if small is None:
            continue
        draw(small, i, *zoom)
        ax.axvspan(*zoom, color="0.92", zorder=0)
        small.set_xlim(*zoom)
        small.set_xlabel("")
        small.set_ylabel("")
        small.set_title("")
        if small.get_legend() is not None:
            small.get_legend().remove()
    mains[-1].set_xlabel("time $t$ [s]")
    if zooms[0] is not None:
        zooms[-1].set_xlabel("time $t$ [s]")
        zooms[0].set_title(f"zoom: last {ZOOM_SECONDS:g} s (shaded)", fontsize="medium")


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


def plot_signals(trajectory, names, ax=None, t_from: float = 0.0, t_to: float | None = None, **style):
    """Signals of one trajectory against time, over ``t_from <= t <= t_to``."""
    if ax is None:
        _, ax = new_axes()
    keep = _window(trajectory.t, t_from, t_to)
    for name in names:
        ax.plot(trajectory.t[keep], _display(name, trajectory, keep)[0], label=_words(name, trajectory), **style)
    ax.set_xlabel("time $t$ [s]")
    unit = {_unit(n, trajectory) for n in names}
    if len(names) == 1:
        ax.set_ylabel(_label(names[0], trajectory))
    elif len(unit) == 1:  # several signals of one unit: what they are, when they are all forces of the actuators
        inputs = set(getattr(trajectory.model, "input_names", ()))
        unit = unit.pop()
        ax.set_ylabel(f"{_input_words(unit) if set(names) <= inputs else 'value'} [{unit}]")
    else:
        ax.set_ylabel("")
    ax.grid(True, alpha=0.3)
    if len(names) > 1:
        ax.legend(loc="upper right")
    return ax


def plot_comparison(runs: dict, name: str, ax=None, t_ss: float | None = None, t_from: float = 0.0,
                    t_to: float | None = None):
    """One signal of several trajectories (e.g. uncontrolled and controlled) overlaid, over
    ``t_from <= t <= t_to``."""
    if ax is None:
        _, ax = new_axes()
    for (label, trajectory), width in zip(runs.items(), (1.0, 1.4, 1.2, 1.2, 1.2)):
        keep = _window(trajectory.t, t_from, t_to)
        ax.plot(trajectory.t[keep], _display(name, trajectory, keep)[0], label=label, lw=width)
    if t_ss is not None and t_ss > t_from:
        ax.axvline(t_ss, color="0.5", ls=":", lw=1, label=f"steady state from {t_ss:g} s")
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(_label(name, next(iter(runs.values()), None)))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return ax


def plot_cost_history(costs, ax=None, label=None, ylabel: str = "cost $J$ [-]", iterations=None, **style):
    """Cost ``J`` (or another per-iteration quantity) against iteration number (log scale)."""
    if ax is None:
        _, ax = new_axes()
    x = np.arange(len(costs)) if iterations is None else iterations
    ax.semilogy(x, costs, marker="." if len(costs) < 60 else None, label=label, **style)
    positive = np.asarray(costs, dtype=float)
    positive = positive[np.isfinite(positive) & (positive > 0)]
    if positive.size and positive.max() < 10 * positive.min():  # under a decade: label the minor ticks too
        ax.yaxis.set_minor_formatter(LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(2, 2)))
        ax.tick_params(axis="y", which="minor", labelsize="x-small")
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_hysteresis(runs: dict, ax=None, t_from: float = 0.0, corner: str = ""):
    """Restoring force against suspension deflection of one corner (suffix) over ``t >= t_from``
    (the steady state: the loop a periodic road traces again and again)."""
    if ax is None:
        _, ax = new_axes(size=(5.0, 4.0))
    x, y = f"deflection{corner}", f"restoring_force{corner}"
    for label, trajectory in runs.items():
        keep = _window(trajectory.t, t_from)
        ax.plot(_display(x, trajectory, keep)[0], _display(y, trajectory, keep)[0], label=label, lw=1)
    first = next(iter(runs.values()))
    ax.set_xlabel(_label(x, first))
    ax.set_ylabel(_label(y, first))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return ax


def response_figure(trajectory, title: str = "", t_from: float = 0.0):
    """The model's ``plot_signals`` (quarter-car: road, wheel, body), one row each, over ``t >= t_from``
    with a zoom column (:func:`zoom_window`)."""
    panels = [[p] if isinstance(p, str) else list(p) for p in trajectory.model.plot_signals]
    zoom = zoom_window(trajectory.t, t_from)
    fig, mains, zooms = time_axes(len(panels), zoom, width=10.0 if zoom else 8.0)
    draw_with_zoom(mains, zooms, zoom, t_from,
                   lambda ax, i, t0, t1: plot_signals(trajectory, panels[i], ax=ax, t_from=t0, t_to=t1))
    if title:
        fig.suptitle(title)
    return fig


def plot_runs(runs: dict, name: str, ax=None, wrap: int | None = None, t_from: float = 0.0,
              t_to: float | None = None):
    """One signal of any number of trajectories overlaid over ``t_from <= t <= t_to``, line styles
    cycling so that coinciding curves (e.g. tracking on the nominal plant and the optimum) stay visible."""
    if ax is None:
        _, ax = new_axes()
    for i, (label, trajectory) in enumerate(runs.items()):
        keep = _window(trajectory.t, t_from, t_to)
        # earlier curves wider and later ones dashed, so coinciding curves leave both visible
        ax.plot(trajectory.t[keep], _display(name, trajectory, keep)[0], label=label, lw=max(2.2 - 0.4 * i, 0.8),
                ls="-" if i < 4 else (0, (4, 2)), color=f"C{i}")
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(_label(name, next(iter(runs.values())), wrap))
    ax.grid(True, alpha=0.3)
    return ax


def identical_groups(runs: dict, names) -> list[list[str]]:
    """The labels of ``runs`` grouped so that the runs of a group have all signals ``names`` equal."""
    groups: list[list[str]] = []
    for label, trajectory in runs.items():
        twin = next((g for g in groups if all(np.array_equal(runs[g[0]][n], trajectory[n]) for n in names)), None)
        if twin is None:
            groups.append([label])
        else:
            twin.append(label)
    return groups


def merge_identical(runs: dict, names) -> dict:
    """Runs whose signals ``names`` are all equal to an earlier run's become one legend entry."""
    return {" = ".join(g): runs[g[0]] for g in identical_groups(runs, names)}


#: Words for the metrics of :data:`ridecontrol.comparison.COLUMNS` in figure titles.
METRIC_WORDS = {
    "J": "cost $J$", "rms_body_acceleration": "RMS body acceleration",
    "peak_body_acceleration": "peak body acceleration",
    "wk_rms_body_acceleration": "Wk-weighted RMS body acceleration $a_w$",
    "rms_roll_acceleration": "RMS roll acceleration",
    "we_rms_pitch_acceleration": "We-weighted RMS pitch acceleration",
    "we_rms_roll_acceleration": "We-weighted RMS roll acceleration",
    "vibration_total_value": "ISO 2631-1 vibration total value",
    "rms_suspension_travel": "RMS suspension travel", "max_suspension_travel": "max suspension travel",
    "rms_tyre_load_ratio": "RMS dynamic / static tyre load", "contact_loss_fraction": "time without tyre contact",
    "rms_force": "RMS actuator force", "peak_force": "peak actuator force", "mean_power": "mean actuator power",
    "at_bound_fraction": "time at the force bound",
}

#: :data:`METRIC_WORDS` of the effort metrics when the input is not a force (an MR damper's voltage).
INPUT_METRIC_WORDS = {"rms_force": "RMS input $u$", "peak_force": "peak input $u$",
                      "mean_power": "mean input $u$ times deflection rate",
                      "at_bound_fraction": "time at the input bound"}


def _input_words(unit: str) -> str:
    return "actuator force" if unit == "N" else "input"


def plot_metric_bars(rows: dict, columns: dict, colors: dict, fig=None, ncols: int = 3):
    """One small horizontal bar chart per metric, a bar per controller (the table of ``compare``).

    ``rows`` maps a controller label to its metrics, ``columns`` a metric to ``(unit, description)``,
    ``colors`` a label to its colour. Fractions are shown in percent. Metrics that are NaN, or zero
    for every controller, get no panel; a note under the panels names them.
    """
    fig = fig or Figure(figsize=(8.0, 6.0), layout="constrained")
    words = METRIC_WORDS if columns.get("rms_force", ("N",))[0] == "N" else METRIC_WORDS | INPUT_METRIC_WORDS
    labels = list(rows)
    shown, left_out = [], []
    for key in columns:
        values = np.array([rows[c][key] for c in labels], dtype=float)
        (shown if np.all(np.isfinite(values)) and np.any(values != 0) else left_out).append(key)
    nrows = max(-(-len(shown) // ncols), 1)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    y = np.arange(len(labels))[::-1]
    for ax, key in zip(axes, shown):
        unit = columns[key][0]
        scale, unit = (100.0, "%") if unit == "-" and key.endswith("fraction") else (1.0, unit)
        values = scale * np.array([rows[c][key] for c in labels], dtype=float)
        # values over more than a decade and a half, all positive (a cost): a log axis keeps the small bars visible
        logarithmic = bool(np.all(values > 0) and values.max() > 30 * values.min())
        if logarithmic:
            ax.set_xscale("log")
        base = values.min() / 3 if logarithmic else 0.0  # a log axis has no zero: bars start below the least
        ax.barh(y, values - base, left=base, color=[colors[c] for c in labels], height=0.7)
        for yi, v in zip(y, values):
            ax.annotate(f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.3g}", (v, yi), xytext=(2 if v >= 0 else -2, 0),
                        textcoords="offset points", ha="left" if v >= 0 else "right", va="center", fontsize="x-small")
        if not logarithmic:
            ax.axvline(0, color="k", lw=0.6)
            ax.xaxis.set_major_locator(MaxNLocator(nbins=3))
        ax.margins(x=0.35)
        ax.set_yticks(y, labels if ax in axes[::ncols] else [""] * len(labels), fontsize="x-small")
        ax.tick_params(axis="x", labelsize="x-small")
        title = f"{words.get(key, key.replace('_', ' '))} [{unit.replace('^2', '$^2$')}]" + \
            (", log scale" if logarithmic else "")
        ax.set_title(textwrap.fill(title, 28), fontsize="small")
        ax.grid(True, axis="x", alpha=0.3)
    for ax in axes[len(shown):]:
        ax.set_visible(False)
    if left_out:
        fig.supxlabel(f"zero or undefined for every controller: {', '.join(words.get(k, k) for k in left_out)}",
                      fontsize="x-small")
    return fig


def comparison_figure(runs: dict, title: str = "", metrics: dict | None = None, columns: dict | None = None,
                      t_from: float = 0.0):
    """Body acceleration, suspension travel per corner and force per actuator of several controllers
    over ``t >= t_from``, with a zoom column (:func:`zoom_window`); with ``metrics`` (label -> the row of
    ``compare``) and ``columns`` (:data:`ridecontrol.comparison.COLUMNS`) their bar charts beside them."""
    model = next(iter(runs.values())).model
    names = ("body_acceleration", *(f"deflection{c}" for c in model.corners), *model.input_names)
    groups = identical_groups(runs, names)  # a curve hidden under its twin would look missing
    merged = {" = ".join(g): runs[g[0]] for g in groups}
    colors = {label: f"C{i}" for i, g in enumerate(groups) for label in g}
    many = len(names) > 3
    row_height = 2.0 if many else 2.6
    t = next(iter(runs.values())).t
    zoom = zoom_window(t, t_from)
    width = 10.0 if zoom else 8.0
    if metrics:
        fig = Figure(figsize=(width + 7.0, max(row_height * len(names), 7.0) + 0.8), layout="constrained")
        histories, bars = fig.subfigures(1, 2, width_ratios=[width, 7.0])
        plot_metric_bars(metrics, columns, colors, fig=bars)
        bars.suptitle(f"Metrics over {t_from:g} s <= t <= {t[-1]:g} s", fontsize="medium")
    else:
        fig = histories = Figure(figsize=(width, row_height * len(names) + 0.6), layout="constrained")
    _, mains, zooms = time_axes(len(names), zoom, fig=histories)
    draw_with_zoom(mains, zooms, zoom, t_from, lambda ax, i, t0, t1: plot_runs(
        merged, names[i], ax=ax, wrap=22 if many else None, t_from=t0, t_to=t1))
    fig.legend(*mains[0].get_legend_handles_labels(), loc="outside lower center", fontsize="small",
               ncol=min(len(merged), 5))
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
            ax.legend(title=textwrap.fill(group_label or "", 24), fontsize=8, title_fontsize=8, loc="upper left",
                      bbox_to_anchor=(1.01, 1.0))  # beside the axes: never over the data
    if x_ticks is not None:
        ax.set_xticks(range(len(x_ticks)), x_ticks, rotation=20, fontsize=8)
    elif _geometric(xs):  # a log-spaced axis (log = true, loguniform) on a log scale
        ax.set_xscale("log")
    ax.set_xlabel(textwrap.fill(x_label, 60))
    ax.set_ylabel(y_label)
    ax.grid(True, alpha=0.3)
    return ax


def _geometric(values) -> bool:
    """Whether positive numbers spread over more than a factor 10 are spaced evenly on a log scale
    rather than a linear one."""
    v = np.unique(np.asarray(values, dtype=float))
    if len(v) < 3 or not np.all(v > 0) or v[-1] < 10 * v[0]:
        return False
    return float(np.std(np.diff(np.log(v)))) < float(np.std(np.diff(v)) / np.mean(np.diff(v))) * \
        float(np.mean(np.diff(np.log(v))))


def _capitalised(text: str) -> str:
    return text[:1].upper() + text[1:]


def optimum_figures(result, uncontrolled, t_ss: float | None = None, t_from: float = 0.0) -> dict:
    """The figures of an optimisation, by name (without extension), for any model.

    ``cost_history`` (the cost, its distance to the final cost and the norm of the projected
    gradient against iteration), ``control`` (force per actuator), ``displacements`` (the model's
    ``response_panels``, uncontrolled against controlled, with the road beneath), ``hysteresis``
    (the loop of each corner's spring in the steady state ``t >= max(t_ss, t_from)``, if the model
    has corners). Time histories show ``t >= t_from`` with a zoom column (:func:`zoom_window`).
    """
    controlled = result.trajectory
    model = controlled.model
    figures = {"cost_history": convergence_figure(result)}

    zoom = zoom_window(controlled.t, t_from)
    width = 10.0 if zoom else 8.0
    fig, mains, zooms = time_axes(1, zoom, width=width, row_height=3.0)
    draw_with_zoom(mains, zooms, zoom, t_from, lambda ax, i, t0, t1: plot_signals(
        controlled, list(model.input_names), ax=ax, t_from=t0, t_to=t1))
    if mains[0].get_legend() is not None:  # several actuators: their legend below the panels, off the peaks
        mains[0].get_legend().remove()
        fig.legend(*mains[0].get_legend_handles_labels(), loc="outside lower center", ncols=model.n_inputs,
                   fontsize="small")
    fig.suptitle(f"Optimal {_input_words(model.unit(model.input_names[0]))}" + ("s" if model.n_inputs > 1 else ""))
    figures["control"] = fig

    runs = {"uncontrolled (u = 0)": uncontrolled, "controlled (optimal u)": controlled}
    panels = model.response_panels
    if panels:
        fig, mains, zooms = time_axes(len(panels), zoom, width=width, row_height=3.0 if len(panels) <= 2 else 2.2)

        def draw(ax, i, t0, t1):
            name, road = panels[i]
            if road is not None:
                keep = _window(uncontrolled.t, t0, t1)
                ax.plot(uncontrolled.t[keep], _display(road, uncontrolled, keep)[0], color="0.6", lw=0.8,
                        label=model.label(road))
            plot_comparison(runs, name, ax=ax, t_ss=t_ss, t_from=t0, t_to=t1)
            ax.set_title(_capitalised(model.label(name)))
            ax.get_legend().remove()

        draw_with_zoom(mains, zooms, zoom, t_from, draw)
        handles = {}
        for ax in mains:  # a road drawn only in a later panel still gets its entry
            handles |= {k: v for k, v in zip(*reversed(ax.get_legend_handles_labels())) if k not in handles}
        fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=4, fontsize="small")
        figures["displacements"] = fig

    if model.offers("corners"):
        corners = model.corners
        steady = max(t_ss or 0.0, t_from)
        fig, axes = new_axes(1, len(corners), size=(6.0, 4.5))
        for ax, corner in zip(np.atleast_1d(axes), corners):
            plot_hysteresis(runs, ax=ax, corner=corner, t_from=steady)
            where = f" ({corner.strip('_')})" if corner else ""
            ax.set_title(f"Hysteresis loop of the suspension spring{where}\nsteady state, t >= {steady:g} s",
                         fontsize="medium")
        figures["hysteresis"] = fig
    return figures


def convergence_figure(result):
    """The cost, its distance to the final cost and the norm of the projected gradient against iteration."""
    fig, (ax, gap, grad) = new_axes(1, 3, size=(4.6, 3.4))
    plot_cost_history(result.cost_history, ax=ax)
    ax.set_title(f"Cost against iteration ({result.method})", fontsize="medium")
    excess = result.cost_history[:-1] - result.cost
    positive = excess > 0
    plot_cost_history(excess[positive], ax=gap, iterations=np.flatnonzero(positive), ylabel="$J - J_{final}$ [-]")
    gap.set_title(f"Distance to the final cost\n$J_{{final}}$ = {result.cost:.10g}", fontsize="medium")
    norms = np.asarray(result.grad_norm_history, dtype=float)
    shown = np.isfinite(norms) & (norms > 0)
    plot_cost_history(norms[shown], ax=grad, iterations=np.flatnonzero(shown), color="C2",
                      ylabel=r"$\|dJ/du\|_{L^2}$ [1/(N s$^{1/2}$)]")
    grad.set_title("Norm of the projected gradient", fontsize="medium")
    return fig


#: Line styles of the transmissibility figure, one meaning each: the variant of the signal.
VARIANT_STYLES = ("-", ":", "--", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)))


def transmissibility_figure(results: dict, model, title: str = ""):
    """``|H|`` from the road to body acceleration (plain and Wk-weighted), suspension travel and
    dynamic tyre load per corner, on log-log axes.

    The colour is the controller, the line style the variant of the signal (unweighted or
    Wk-weighted body acceleration; the corner), each style with one meaning in the whole figure;
    two legends below the panels say which is which.

    ``results`` maps a controller label to its :class:`ridecontrol.analysis.frequency.Transmissibility`.
    """
    from matplotlib.lines import Line2D

    corners = [c for c in model.corners if c]
    body = model.label("body_acceleration")
    variants = {"body_acceleration": f"{body}, unweighted" if corners else "unweighted",
                "wk_body_acceleration": f"{body}, ISO 2631-1 Wk-weighted" if corners else "ISO 2631-1 Wk-weighted"}
    variants |= {f"{kind}{c}": f"{c.strip('_')} corner" for kind in ("deflection", "tyre_load") for c in corners}
    styles = {}
    for text in variants.values():
        styles.setdefault(text, VARIANT_STYLES[len(styles) % len(VARIANT_STYLES)])
    panels = (("body acceleration / road height", ["body_acceleration", "wk_body_acceleration"]),
              ("suspension travel / road height", [f"deflection{c}" for c in model.corners]),
              ("dynamic tyre load / road height", [f"tyre_load{c}" for c in model.corners]))
    fig, axes = new_axes(3, 1, size=(8.0, 2.8), sharex=True)
    for ax, (what, names) in zip(axes, panels):
        for i, (label, tr) in enumerate(results.items()):
            for name in names:
                variant = variants.get(name, "unweighted")
                ax.loglog(tr.frequency_hz, tr.magnitude(name), ls=styles.get(variant, "-"), color=f"C{i}", lw=1.2,
                          label=f"{label}: {variant}")
        unit = next(iter(results.values())).units[names[0]].replace("^2", "$^2$")
        ax.set_ylabel(f"gain |H| [{unit}]")
        ax.set_title(what, fontsize="medium")
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].set_xlabel("frequency $f$ [Hz]")
    colours = [Line2D([], [], color=f"C{i}", lw=2.0) for i in range(len(results))]
    fig.legend(colours, list(results), title="colour: controller", loc="outside lower left", ncols=len(results),
               fontsize="small", title_fontsize="small")
    lines = [Line2D([], [], color="0.2", ls=style, lw=1.2) for style in styles.values()]
    fig.legend(lines, list(styles), title="line style", loc="outside lower right", ncols=2 if len(styles) > 2 else 1,
               fontsize="small", title_fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def estimation_figure(estimation, hysteresis: tuple[str, ...] = (), title: str = "", t_from: float = 0.0):
    """The estimator's run (:class:`ridecontrol.estimation.EstimationResult`): one row per measured
    signal (true, measured, estimated), then per hysteresis state its truth and estimate with the
    3-sigma band, and its estimation error with the same band; with a zoom column (:func:`zoom_window`)."""
    e, t = estimation, estimation.t
    sd = np.sqrt(np.maximum(np.einsum("kii->ki", e.P), 0.0))
    rows = [("signal", j) for j in range(len(e.signal_names))]
    for name in hysteresis:
        i = list(e.state_names).index(name)
        rows += [("state", i), ("error", i)]
    zoom = zoom_window(t, t_from)
    fig, mains, zooms = time_axes(len(rows), zoom, width=10.0 if zoom else 8.0, row_height=1.9)

    def draw(ax, r, t0, t1):
        keep = _window(t, t0, t1)
        kind, i = rows[r]
        tk = t[keep]
        if kind == "signal":
            name, unit = e.signal_names[i], e.signal_units[i]
            measured = e.y_measured[keep, i]
            read = np.isfinite(measured)
            ax.plot(tk[read], measured[read], ".", ms=1.5, color="0.6", label="measured")
            if e.y_true is not None:
                ax.plot(tk, e.y_true[keep, i], color="k", lw=0.9, label="true")
            ax.plot(tk, e.y_estimated[keep, i], color="C1", lw=0.8, ls="--", label="estimated")
            ax.set_ylabel(f"{name.replace('_', ' ')}\n[{unit}]", fontsize="small")
        elif kind == "state":
            name, unit = e.state_names[i], e.state_units[i]
            x, band = e.x_hat[keep, i], 3 * sd[keep, i]
            ax.fill_between(tk, x - band, x + band, color="C1", alpha=0.3, lw=0, label=r"estimate $\pm 3\sigma$")
            if e.x_true is not None:
                ax.plot(tk, e.x_true[keep, i], color="k", lw=0.9, label="true")
            ax.plot(tk, x, color="C1", lw=0.8, ls="--", label="estimated")
            ax.set_ylabel(f"hysteresis {name}\n[{unit}]", fontsize="small")
        else:  # on a log scale: the error falls by orders of magnitude from its start
            name, unit = e.state_names[i], e.state_units[i]
            band = 3 * sd[keep, i]
            ax.plot(tk, band, color="C1", lw=1.2, label=r"$3\sigma$ of the estimate")
            if e.x_true is not None:
                ax.plot(tk, np.abs(e.x_hat[keep, i] - e.x_true[keep, i]), color="C3", lw=0.6,
                        label="|estimated - true|")
            ax.set_yscale("log")
            ax.set_ylabel(f"error of {name}\n[{unit}]", fontsize="small")
        ax.legend(loc="upper right", fontsize="x-small", ncols=3)

    draw_with_zoom(mains, zooms, zoom, t_from, draw)
    if title:
        fig.suptitle(title)
    return fig
