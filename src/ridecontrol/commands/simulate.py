"""``ridecontrol simulate``: the uncontrolled response (u = 0)."""

from __future__ import annotations

from . import SUMMARIES
from .common import (add_config, add_format, add_output, add_window, figure_name, load, metrics_window, output_dir,
                     validity_warnings, write_trajectory)


def register(sub) -> None:
    parser = sub.add_parser(
        "simulate", help=SUMMARIES["simulate"],
        description="Simulate the configured vehicle on the configured road without "
                    "control; write trajectory.csv, summary.json and response.png (the ride metrics "
                    "and the figure over t >= --from).")
    add_config(parser)
    add_window(parser)
    add_output(parser, "out/simulate")
    add_format(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    config = load(args)
    from ..analysis import ride_metrics
    from ..io import save_figure, write_summary
    from ..plotting import response_figure
    from ..errors import finite_cost

    problem = config.problem()
    trajectory = problem.simulate()
    out = output_dir(args)
    write_trajectory(out / "trajectory.csv", trajectory)
    t_ss = config.t_ss
    model = problem.model
    # the states the model plots (quarter-car: x1, x2) get peak and steady-state amplitude
    plotted = [n for p in model.plot_signals for n in ([p] if isinstance(p, str) else p)]
    names = [n for n in plotted if n in model.state_names]
    summary = {
        "t_ss": t_ss,
        "peak": {n: trajectory.peak(n) for n in names},
        "steady_state_amplitude": {n: trajectory.peak(n, t_ss) for n in names},
        "cost": finite_cost(problem.trajectory_cost(trajectory)),
        "metrics_window": metrics_window(config),
        "ride": ride_metrics(trajectory, config.u_max, config.metrics_from),
        "road": config.road.describe(),
        "config": config.to_dict(),
    }
    summary["warnings"] = validity_warnings(config, problem, {"passive": summary["ride"]})
    write_summary(out / "summary.json", summary)
    figure = figure_name(args, "response")
    save_figure(response_figure(trajectory, "Uncontrolled response (u = 0)", config.metrics_from), out / figure)
    for n in names:
        unit = model.unit(n)
        print(f"{n}: peak {summary['peak'][n]:.6g} {unit}, steady-state amplitude (t >= {t_ss:g} s) "
              f"{summary['steady_state_amplitude'][n]:.6g} {unit}")
    print(f"wrote {args.out}/trajectory.csv, summary.json, {figure}")
    return 0
