"""``ridecontrol compare``: the controllers side by side on the configured road and vehicle."""

from __future__ import annotations

from . import SUMMARIES
from .common import (LazyText, add_config, add_format, add_output, add_window, figure_name, load, metrics_window, name_list,
                     output_dir, validity_warnings, write_estimation, write_trajectory)

#: Short column headings of the printed table (unit in brackets).
SHORT = {
    "J": "J", "rms_body_acceleration": "a_rms", "peak_body_acceleration": "a_peak",
    "wk_rms_body_acceleration": "a_w(Wk)", "rms_roll_acceleration": "roll_acc_rms",
    "we_rms_pitch_acceleration": "pitch_w(We)", "we_rms_roll_acceleration": "roll_w(We)", "vibration_total_value": "VTV",
    "rms_suspension_travel": "trav_rms",
    "max_suspension_travel": "trav_max", "rms_tyre_load_ratio": "tyre_rms", "contact_loss_fraction": "no_contact",
    "rms_force": "u_rms", "peak_force": "u_peak", "mean_power": "P_mean", "at_bound_fraction": "at_bound",
}


def add_controllers_option(parser, default: str | None = None, available: str | None = None) -> None:
    """``--controllers``; ``available`` says which controllers the command takes (all registered ones by default)."""
    def text():
        from ..controllers import CONTROLLERS

        return (f"comma-separated controllers (default: {default or '[controllers] names'}); "
                f"available: {available or ','.join(CONTROLLERS)}")

    parser.add_argument("--controllers", metavar="LIST", default=default, help=LazyText(text))


def chosen_controllers(args, config, model):
    """The controllers of ``--controllers`` (or ``[controllers] names``), each checked to support ``model``."""
    from ..controllers import CONTROLLERS, build_controllers

    names = None
    if args.controllers is not None:
        names = name_list(args.controllers, "--controllers", CONTROLLERS)
    return build_controllers(config.sections["controllers"], names, model=model)


def register(sub) -> None:
    parser = sub.add_parser(
        "compare", help=SUMMARIES["compare"],
        description="Design the chosen controllers on the configured vehicle and road, "
                    "run each through the same closed-loop simulation (with the actuator "
                    "limit of [actuator]), and write comparison.csv, comparison.png (time histories "
                    "and the table as bar charts), summary.json and one trajectory per controller. "
                    "The ride metrics and figures are taken over t >= --from; J over the whole horizon.")
    add_config(parser)
    add_controllers_option(parser)
    add_window(parser)
    add_output(parser, "out/compare")
    add_format(parser)
    parser.set_defaults(run=run)


def _fmt(value: float) -> str:
    return f"{value:.4g}"


def format_table(first_heading: str, rows: dict[str, dict[str, float]], columns: dict | None = None) -> str:
    """A fixed-width table: one row per entry of ``rows``, one column per key of ``columns``
    (:data:`COLUMNS` by default)."""
    from ..comparison import COLUMNS

    columns = columns or COLUMNS
    keys = list(columns)
    head = [first_heading, *(f"{SHORT[k]}" for k in keys)]
    units = ["", *(f"[{columns[k][0]}]" for k in keys)]
    body = [[name, *(_fmt(r[k]) for k in keys)] for name, r in rows.items()]
    widths = [max(len(line[i]) for line in (head, units, *body)) for i in range(len(head))]
    lines = [head, units, *body]
    return "\n".join("  ".join(cell.rjust(w) if i else cell.ljust(w) for i, (cell, w) in enumerate(zip(line, widths)))
                     for line in lines)


def box_words(box, unit: str) -> str:
    """The input's box ``(lower, upper)`` for a title: ``|u| <= 3000 N``, ``0 <= u <= 2.25 V``, or none."""
    lower, upper = box
    if upper is None:
        return "unbounded actuator"
    if (lower == -upper).all():
        return f"|u| <= {upper.max():g} {unit}"
    return f"{lower.min():g} <= u <= {upper.max():g} {unit}"


def run(args) -> int:
    config = load(args)
    from ..comparison import REQUIRES, columns, compare
    from ..controllers import CONTROLLERS
    from ..models.base import require

    model = config.model()
    require(model, REQUIRES, "`ridecontrol compare`")
    controllers = chosen_controllers(args, config, model)  # before the problem and the figures load
    from ..io import save_figure, write_summary, write_table
    from ..plotting import comparison_figure
    from ..params import input_box

    problem = config.problem()
    out = output_dir(args)
    evaluations = compare(problem, controllers, progress=lambda c: print(f"designing {c.label} ...", flush=True),
                          t_from=config.metrics_from, sensors=config.sections["sensors"],
                          estimator=config.sections["estimator"])
    rows = {e.name: e.row() for e in evaluations}
    # the effort metrics in the input's unit; a car that pitches or rolls adds ISO 2631-1's rotation metrics
    table_columns = columns(problem.model)
    table = format_table("controller", rows, table_columns)
    write_table(out / "comparison.csv", ["controller", *table_columns],
                [{"controller": name, **{k: float(r[k]) for k in table_columns}} for name, r in rows.items()],
                units={k: unit for k, (unit, _) in table_columns.items()})
    for e in evaluations:
        write_trajectory(out / f"trajectory_{e.name}.csv", e.trajectory)
        if getattr(e.policy, "estimation", None) is not None:  # state = "estimated": measured and estimated signals
            write_estimation(out / f"estimation_{e.name}.csv", e.policy.estimation)
    for name in set(CONTROLLERS) - set(rows):  # with --force: no trajectory left from an earlier run
        (out / f"trajectory_{name}.csv").unlink(missing_ok=True)
    for name in set(CONTROLLERS) - {e.name for e in evaluations if getattr(e.policy, "estimation", None) is not None}:
        (out / f"estimation_{name}.csv").unlink(missing_ok=True)
    model = evaluations[0].trajectory.model
    unit = model.unit(model.input_names[0])  # N for a force actuator, V for an MR damper's command
    title = f"{config.road.title}, " + box_words(input_box(model, config.u_max), unit)
    figure = figure_name(args, "comparison")
    save_figure(comparison_figure({e.label: e.trajectory for e in evaluations}, title,
                                  {e.label: e.row() for e in evaluations}, table_columns, config.metrics_from),
                out / figure)
    summary = {
        "metrics_window": metrics_window(config),
        "columns": {k: {"unit": u, "description": d} for k, (u, d) in table_columns.items()},
        "controllers": {e.name: {"label": e.label, "design": e.policy.info, **e.row()} for e in evaluations},
        "road": config.road.describe(),
        "config": config.to_dict(),
    }
    summary["warnings"] = validity_warnings(config, problem, {e.name: e.metrics for e in evaluations})
    write_summary(out / "summary.json", summary)
    print()
    print(table)
    above = [c for c in problem.model.corners if c and f"wk_rms_body_acceleration{c}" in evaluations[0].metrics]
    if above:  # the body points the per-corner objective terms weight, beside the seat's a_w of the table
        seat = getattr(getattr(problem.model, "vehicle", None), "seat_x", None)  # a model may have no seat
        where = "the centre of mass" if not seat else f"the seat, {seat:g} m ahead of the centre of mass"
        points = "axle" if len(above) == 2 else "corner"
        print(f"\na_w(Wk) [m/s^2] above each {points} (the table's a_w is at {where}):")
        first = evaluations[0].metrics
        for e in evaluations:
            cells = []
            for c in above:
                value, reference = e.metrics[f"wk_rms_body_acceleration{c}"], first[f"wk_rms_body_acceleration{c}"]
                # no share of a reference that is zero (a window before the road's first bump)
                change = f" ({100 * (value / reference - 1):+.1f} % vs {evaluations[0].name})" \
                    if e is not evaluations[0] and reference > 0 else ""
                cells.append(f"{c.lstrip('_')} {value:.4g}{change}")
            print(f"  {e.name:<10} " + ", ".join(cells))
    window = f" (ride metrics over t >= {config.metrics_from:g} s)" if config.metrics_from else ""
    print(f"\nwrote {args.out}/comparison.csv, {figure}, summary.json, trajectory_<controller>.csv{window}")
    not_converged = [e.name for e in evaluations if e.policy.info.get("converged") is False]
    if not_converged:
        print(f"warning: the optimiser did not converge for {', '.join(not_converged)}; raise "
              f"[controllers] max_iter")
    return 0
