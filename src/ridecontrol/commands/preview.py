"""``ridecontrol preview``: the value of preview, mpc against its preview length on two roads."""

from __future__ import annotations

import math
import sys

from . import SUMMARIES
from ..errors import ConfigError
from .common import add_config, add_format, add_output, add_window, figure_name, load, metrics_window, output_dir

DEFAULT_LENGTHS = "0.001,0.01,0.02,0.05,0.1,0.15,0.2,0.3,0.4,0.5,0.6,0.8,1.0"
_TIMES = ("median_s", "p99_s", "max_s", "cpu_median_s", "cpu_p99_s", "cpu_max_s")
COLUMNS = ["road", "preview_s", "J", "wk_rms_body_acceleration", *(f"solve_{t}" for t in _TIMES),
           "solve_missed_samples", "solve_mean_gn_iterations"]
UNITS = {"road": "name", "preview_s": "s", "J": "-", "wk_rms_body_acceleration": "m/s^2",
         "rms_roll_acceleration": "rad/s^2", "we_rms_roll_acceleration": "rad/s^2",
         **{f"solve_{t}": "s" for t in _TIMES}, "solve_missed_samples": "-", "solve_mean_gn_iterations": "-"}
#: The columns of references.csv (a car that rolls adds its roll metrics after a_w, see :func:`with_roll`).
REFERENCE_COLUMNS = ["road", "controller", "J", "wk_rms_body_acceleration"]
#: Most preview lengths one run takes.
MAX_LENGTHS = 1000
STYLES = {"passive": ":", "lqr": "--", "semi_skyhook": "--", "optimal": "-."}
REFERENCE_LABELS = {"lqr": "lqr (no preview)", "semi_skyhook": "semi_skyhook (no preview)",
                    "optimal": "optimal (the whole road known)"}


def register(sub) -> None:
    parser = sub.add_parser(
        "preview", help=SUMMARIES["preview"],
        description="Run the receding-horizon controller mpc (settings of [controllers]) with each preview "
                    "length on the configured road and on an ISO 8608 road, with passive, LQR (no preview) and "
                    "the open-loop optimum (the whole road known) as references. Writes preview.csv (one row "
                    "per road and length: J, Wk-weighted RMS body acceleration, per-sample solve times; on a car "
                    "that rolls also the RMS roll acceleration, plain and We-weighted, with a row of the figure), "
                    "references.csv, preview.png and summary.json. The accelerations are taken over t >= --from; "
                    "J over the whole horizon.")
    add_config(parser)
    add_window(parser)
    add_format(parser)
    parser.add_argument("--lengths", metavar="LIST", default=DEFAULT_LENGTHS,
                        help=f"preview lengths [s], comma-separated, each a whole number of mpc samples "
                             f"(default {DEFAULT_LENGTHS}; 0.001 s is one sample: no preview to speak of)")
    parser.add_argument("--iso-class", metavar="CLASS", default="C", help="ISO 8608 class of the second road "
                                                                          "(default C)")
    parser.add_argument("--iso-speed", metavar="M/S", type=float, default=20.0,
                        help="speed on the ISO 8608 road (default 20)")
    add_output(parser, "out/preview")
    parser.set_defaults(run=run)


def _parse_lengths(text: str) -> list[float]:
    """The numbers of ``--lengths`` (each finite and > 0, at most :data:`MAX_LENGTHS`), checked before the
    configuration loads."""
    from ..guards import number

    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise ConfigError("--lengths", "must list at least one finite preview length > 0 [s]")
    if len(items) > MAX_LENGTHS:
        raise ConfigError("--lengths", f"lists {len(items)} lengths; at most {MAX_LENGTHS} are allowed")
    return [number(x, "--lengths", low=0.0, low_open=True) for x in items]


def _lengths(text: str, config) -> list[float]:
    """The preview lengths of ``--lengths``, each checked against the horizon and the mpc sample time."""
    lengths = _parse_lengths(text)
    mpc = config.sections["controllers"].of("mpc")
    Ts = mpc.sample_time or config.horizon.dt
    T = config.horizon.T
    beyond = [x for x in lengths if x > T * (1 + 1e-12)]
    if beyond and not mpc.fixed_horizon:
        raise ConfigError("--lengths", f"{beyond[0]:g} s is longer than the horizon T = {T:g} s: a window ends at T, "
                                       f"so every length >= T gives the row of T; give lengths up to {T:g} s (or "
                                       "set [controllers.mpc] fixed_horizon = true for windows that run past T)")
    for x in lengths:
        if abs(x / Ts - round(x / Ts)) > 1e-9 * max(1.0, x / Ts) or round(x / Ts) < 1:
            raise ConfigError("--lengths", f"{x:g} s is not a whole number of mpc samples of {Ts:g} s")
    return sorted(set(lengths))


def _check_options(args) -> None:
    """Refuse a bad ``--lengths``, ``--iso-class`` or ``--iso-speed`` before anything heavy loads."""
    _parse_lengths(args.lengths)
    if not (math.isfinite(args.iso_speed) and args.iso_speed > 0):
        raise ConfigError("--iso-speed", f"must be a finite speed > 0, got {args.iso_speed}")
    if args.iso_class.strip().upper() not in "ABCDEFGH" or len(args.iso_class.strip()) != 1:
        from ..guards import excerpt

        raise ConfigError("--iso-class", f"must be one of A-H, got {excerpt(args.iso_class)}")


def with_roll(columns: list[str], rows) -> list[str]:
    """``columns`` with the roll metrics (:data:`ridecontrol.preview.ROLL_METRICS`) after a_w when the rows
    have them (a car that rolls); else ``columns`` themselves (the quarter-car's and the half-car's tables)."""
    from ..preview import ROLL_METRICS

    if not any(k in row for row in rows for k in ROLL_METRICS):
        return list(columns)
    at = columns.index("wk_rms_body_acceleration") + 1
    return [*columns[:at], *ROLL_METRICS, *columns[at:]]


def _roads(args, config):
    from ..preview import causal_road, iso_variant

    configured = causal_road(config)
    if configured is not config:
        print(f"the measured road is interpolated by PCHIP (local) in place of the cubic spline, whose road "
              f"at t depends on samples far ahead", file=sys.stderr)
    return {"configured": configured, "iso8608": iso_variant(config, args.iso_class.strip().upper(), args.iso_speed)}


#: The quantities of the figure's rows: (key, axis label, scale), one scale per quantity in every column.
ROWS = (("J", "closed-loop cost $J$ [-]", "log"),
        ("wk_rms_body_acceleration", "Wk-weighted RMS body\nacceleration $a_w$ [m/s$^2$]", "linear"))
#: The row a car that rolls adds (its points carry ``rms_roll_acceleration``).
ROLL_ROW = ("rms_roll_acceleration", "RMS body roll\nacceleration [rad/s$^2$]", "linear")


def merged_references(values: dict, keys) -> list[tuple[list[str], dict]]:
    """The references of one road, ``values`` (name -> metrics), in groups whose ``keys`` all agree to 1e-9
    (an LQR of zero gain, on an objective without state weights, is passive): a line drawn over its twin
    would hide it. Each group is ``(names, values of the first)``."""
    import math

    groups: list[tuple[list[str], dict]] = []
    for name, v in values.items():
        twin = next((g for g in groups if all(math.isclose(g[1][k], v[k], rel_tol=1e-9, abs_tol=0.0) for k in keys)),
                    None)
        if twin is None:
            groups.append(([name], v))
        else:
            twin[0].append(name)
    return groups


def figure(curves: dict, refs: dict, titles: dict):
    """Rows J and a_w against preview length (log-spaced: the short previews, where everything
    changes, spread out), one column per road; the references as horizontal lines (twins as one,
    :func:`merged_references`). A car that
    rolls (points with ``rms_roll_acceleration``) gets a third row, its RMS roll acceleration.

    ``curves`` maps a road to its points (:meth:`ridecontrol.preview.PreviewPoint.as_dict`),
    ``refs`` a road to ``{controller: {"J": .., "wk_rms_body_acceleration": .., ...}}``.
    """
    import numpy as np
    from matplotlib.ticker import FuncFormatter

    from ..plotting import new_axes

    rows = ROWS + ((ROLL_ROW,) if any(ROLL_ROW[0] in p for points in curves.values() for p in points) else ())
    fig, axes = new_axes(len(rows), len(curves), size=(5.5, 3.2), sharex=True)
    axes = np.asarray(axes).reshape(len(rows), len(curves))
    for col, (road, points) in enumerate(curves.items()):
        for row, (key, label, scale) in enumerate(rows):
            ax = axes[row, col]
            x = [p["preview_s"] for p in points]
            ax.plot(x, [p[key] for p in points], "o-", color="C0", label="mpc")
            order = list(refs[road])
            # twins by J and a_w: a roll within rounding of zero (a road without roll) may differ in its digits
            for names, values in merged_references(refs[road], [k for k, _, _ in ROWS]):
                ax.axhline(values[key], color=f"C{order.index(names[0]) + 1}", ls=STYLES.get(names[0], "--"),
                           label=" = ".join(REFERENCE_LABELS.get(n, n) for n in names))
            ax.set_yscale(scale)
            ax.set_xscale("log")
            plain = FuncFormatter(lambda v, _: f"{v:g}")
            ax.xaxis.set_major_formatter(plain)
            if scale == "log":
                ax.yaxis.set_major_formatter(plain)
                ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:g}"[0] in "25" else ""))
            if col == 0:
                ax.set_ylabel(label)
            if row == len(rows) - 1:
                ax.set_xlabel("preview length [s] (log scale)")
            if row == 0:
                ax.set_title(titles[road])
            ax.grid(True, which="both", alpha=0.3)
    legend = {}  # every road's entries (references merged on one road may not be on another)
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    fig.legend(list(legend.values()), list(legend), loc="outside lower center", ncols=len(legend), fontsize="small")
    return fig


def run(args) -> int:
    _check_options(args)
    config = load(args)
    from ..io import save_figure, write_summary, write_table
    from ..preview import check_preview, references, roll_metrics, value_of_preview
    from ..config import check_run_memory

    lengths = _lengths(args.lengths, config)
    roads = _roads(args, config)
    for road, case in roads.items():  # the ISO 8608 road added here, and every length, before anything runs
        try:
            check_run_memory(case)
        except ConfigError as error:
            if road == "configured":
                raise
            raise ConfigError("--iso-class", f"the ISO 8608 road that preview adds ({error.key}): {error.rule}; "
                                             "shorten the horizon or raise the budget") from None
        check_preview(case, lengths)
    out = output_dir(args)
    curves = {road: [] for road in roads}
    refs, interrupted = {}, False
    try:
        for road, case in roads.items():
            refs[road] = references(case, progress=lambda c, r=road: print(f"{r}: {c.label} ...", flush=True))
            for point in value_of_preview(case, lengths):
                row = point.as_dict()
                curves[road].append(row)
                roll = (f"roll acc. rms = {point.roll['rms_roll_acceleration']:.4g} rad/s^2 "
                        f"(We {point.roll['we_rms_roll_acceleration']:.4g})  ") if point.roll else ""
                print(f"{road}: preview {point.preview_s:6.3f} s  J = {point.cost:11.6g}  a_w = {point.wk:.4g} m/s^2  "
                      f"{roll}solve median {1e3 * row['solve_median_s']:.3f} ms, p99 {1e3 * row['solve_p99_s']:.3f} ms",
                      flush=True)
    except KeyboardInterrupt:
        interrupted = True
        print("interrupted: writing the points computed so far", flush=True)
    rows = [{"road": road, **p} for road, points in curves.items() for p in points]
    write_table(out / "preview.csv", with_roll(COLUMNS, rows), rows, units=UNITS)
    ref_rows = [{"road": road, "controller": name, "J": e.cost,
                 "wk_rms_body_acceleration": e.metrics["wk_rms_body_acceleration"], **roll_metrics(e.metrics)}
                for road, evaluations in refs.items() for name, e in evaluations.items()]
    write_table(out / "references.csv", with_roll(REFERENCE_COLUMNS, ref_rows), ref_rows,
                units={"controller": "name", **UNITS})
    done = {road: points for road, points in curves.items() if points and road in refs}
    name = figure_name(args, "preview")
    if done:
        ref_values = {road: {name: e.row() for name, e in refs[road].items()} for road in done}
        save_figure(figure(done, ref_values, {road: roads[road].road.title for road in done}), out / name)
    write_summary(out / "summary.json", {
        "complete": not interrupted, "rows": rows, "references": ref_rows, "metrics_window": metrics_window(config),
        "roads": {road: case.road.describe() for road, case in roads.items()}, "config": config.to_dict()})
    print(f"wrote {args.out}/preview.csv, references.csv, {name}, summary.json")
    return 130 if interrupted else 0
