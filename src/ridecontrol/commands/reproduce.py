"""``ridecontrol reproduce``: the paper's case end to end, with its figures and numbers."""

from __future__ import annotations

from . import SUMMARIES
from .common import (add_config, add_format, add_output, add_window, load, modes_json, modes_table, output_dir,
                     write_trajectory)
from .optimize import (add_solver_options, exit_status, result_summary, ride_summary, run_solver, solver_options,
                       write_figures, write_result)


def register(sub) -> None:
    parser = sub.add_parser(
        "reproduce", help=SUMMARIES["reproduce"],
        description="The paper's case end to end: modal table, optimal control, "
                    "uncontrolled and controlled responses, amplitude reductions, and "
                    "the figures (time histories over t >= --from), written into --out.")
    add_config(parser)
    add_window(parser)
    add_output(parser, "out/reproduce")
    add_format(parser)
    add_solver_options(parser)
    parser.set_defaults(run=run)


def summary_table(s: dict, model) -> str:
    from ..analysis import amplitude_keys

    rows = [
        ("method", s["method"]),
        ("converged", s["converged"]),
        ("iterations", s["iterations"]),
        ("cost J, uncontrolled", f"{s['cost_uncontrolled']:.6g}"),
        ("cost J, optimal", f"{s['cost_optimal']:.10g}"),
    ]
    for name, _ in model.response_panels:
        before, after, _ = amplitude_keys(name)
        rows.append((f"{name.upper()} (t >= {s['t_ss']:g} s), uncontrolled -> controlled [{model.unit(name)}]",
                     f"{s[before]:.5f} -> {s[after]:.5f}"))
    rows += [(f"reduction {name} [%]", f"{s[amplitude_keys(name)[2]]:.2f}") for name, _ in model.response_panels]
    rows += [
        ("max |u| [N]", f"{s['u_max_abs']:.2f}"),
        ("solve time [s]", f"{s['solve_time_s']:.3f}"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def run(args) -> int:
    config = load(args)
    from ..analysis import amplitudes
    from ..io import write_summary

    problem = config.problem()
    model = problem.model
    options = solver_options(args, problem)
    out = output_dir(args)
    print("Modes of the system linearised about equilibrium")
    print(modes_table(model))
    print()
    uncontrolled = problem.simulate()
    result = run_solver(args, problem, options)
    controlled = result.trajectory
    t_ss = config.t_ss
    summary = result_summary(result) | {
        "cost_uncontrolled": problem.trajectory_cost(uncontrolled),
        "t_ss": t_ss,
        **amplitudes(model, uncontrolled, controlled, t_ss),
        **ride_summary(config, problem, controlled, uncontrolled),
        "modes": modes_json(model),
        "config": config.to_dict(),
    }
    write_result(out, result)
    write_trajectory(out / "trajectory_uncontrolled.csv", uncontrolled)
    write_figures(args, out, result, uncontrolled, config)
    write_summary(out / "summary.json", summary)
    print()
    print(summary_table(summary, model))
    print(f"\n{result.message}\nwrote {args.out}")
    return exit_status(result)
