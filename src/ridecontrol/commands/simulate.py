"""``ridecontrol simulate``: the uncontrolled response (u = 0)."""

from __future__ import annotations

from . import SUMMARIES
from ..analysis import ride_metrics
from ..io import save_figure, write_summary
from ..plotting import response_figure
from ..safeio import finite_cost
from .common import add_config, add_output, load, output_dir, validity_warnings, write_trajectory


def register(sub) -> None:
    parser = sub.add_parser(
        "simulate", help=SUMMARIES["simulate"],
        description="Simulate the configured vehicle on the configured road without "
                    "control; write trajectory.csv, summary.json and response.png.")
    add_config(parser)
    add_output(parser, "out/simulate")
    parser.set_defaults(run=run)


def run(args) -> int:
    config = load(args)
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
        "ride": ride_metrics(trajectory, config.u_max),
        "road": config.road.describe(),
        "config": config.to_dict(),
    }
    summary["warnings"] = validity_warnings(config, problem, {"passive": summary["ride"]})
    write_summary(out / "summary.json", summary)
    save_figure(response_figure(trajectory, "Uncontrolled response (u = 0)"), out / "response.png")
    for n in names:
        unit = model.unit(n)
        print(f"{n}: peak {summary['peak'][n]:.6g} {unit}, steady-state amplitude (t >= {t_ss:g} s) "
              f"{summary['steady_state_amplitude'][n]:.6g} {unit}")
    print(f"wrote {args.out}/trajectory.csv, summary.json, response.png")
    return 0
