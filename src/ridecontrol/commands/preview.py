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
         **{f"solve_{t}": "s" for t in _TIMES}, "solve_missed_samples": "-", "solve_mean_gn_iterations": "-"}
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
                    "per road and length: J, Wk-weighted RMS body acceleration, per-sample solve times), "
                    "references.csv, preview.png and summary.json. The acceleration is taken over t >= --from; "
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


def figure(curves: dict, refs: dict, titles: dict):
    """Rows J and a_w against preview length (log-spaced: the short previews, where everything
    changes, spread out), one column per road; the references as horizontal lines.

    ``curves`` maps a road to its points (:meth:`ridecontrol.preview.PreviewPoint.as_dict`),
    ``refs`` a road to ``{controller: {"J": .., "wk_rms_body_acceleration": ..}}``.
    """
    import numpy as np
    from matplotlib.ticker import FuncFormatter

    from ..plotting import new_axes

    fig, axes = new_axes(2, len(curves), size=(5.5, 3.2), sharex=True)
    axes = np.asarray(axes).reshape(2, len(curves))
    for col, (road, points) in enumerate(curves.items()):
        for row, (key, label, scale) in enumerate(ROWS):
            ax = axes[row, col]
            x = [p["preview_s"] for p in points]
            ax.plot(x, [p[key] for p in points], "o-", color="C0", label="mpc")
            for i, (name, values) in enumerate(refs[road].items()):
                ax.axhline(values[key], color=f"C{i + 1}", ls=STYLES.get(name, "--"), label=REFERENCE_LABELS.get(name, name))
            ax.set_yscale(scale)
            ax.set_xscale("log")
            plain = FuncFormatter(lambda v, _: f"{v:g}")
            ax.xaxis.set_major_formatter(plain)
            if scale == "log":
                ax.yaxis.set_major_formatter(plain)
                ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:g}"[0] in "25" else ""))
            if col == 0:
                ax.set_ylabel(label)
            if row == 1:
                ax.set_xlabel("preview length [s] (log scale)")
            else:
                ax.set_title(titles[road])
            ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize="small")
    return fig


def run(args) -> int:
    _check_options(args)
    config = load(args)
    from ..io import save_figure, write_summary, write_table
    from ..preview import check_preview, references, value_of_preview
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
                print(f"{road}: preview {point.preview_s:6.3f} s  J = {point.cost:11.6g}  a_w = {point.wk:.4g} m/s^2  "
                      f"solve median {1e3 * row['solve_median_s']:.3f} ms, p99 {1e3 * row['solve_p99_s']:.3f} ms",
                      flush=True)
    except KeyboardInterrupt:
        interrupted = True
        print("interrupted: writing the points computed so far", flush=True)
    rows = [{"road": road, **p} for road, points in curves.items() for p in points]
    write_table(out / "preview.csv", COLUMNS, rows, units=UNITS)
    ref_rows = [{"road": road, "controller": name, "J": e.cost,
                 "wk_rms_body_acceleration": e.metrics["wk_rms_body_acceleration"]}
                for road, evaluations in refs.items() for name, e in evaluations.items()]
    write_table(out / "references.csv", ["road", "controller", "J", "wk_rms_body_acceleration"], ref_rows,
                units={"road": "name", "controller": "name", "J": "-", "wk_rms_body_acceleration": "m/s^2"})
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
