"""``ridecontrol reproduce``: the paper's case end to end, with its figures and numbers."""

from __future__ import annotations

from ..analysis import amplitude_reduction
from ..io import save_figure, write_summary
from ..plotting import new_axes, plot_comparison, plot_cost_history, plot_hysteresis, plot_signals
from .common import add_config, add_output, load, modes_json, modes_table, output_dir, write_trajectory
from .optimize import add_solver_options, check_solver_args, exit_status, result_summary, run_solver, write_result


def register(sub) -> None:
    parser = sub.add_parser("reproduce", help="reproduce the paper: modes, optimisation, responses, figures",
                            description="The paper's case end to end: modal table, optimal control, "
                                        "uncontrolled and controlled responses, amplitude reductions, and "
                                        "the figures, written into --out.")
    add_config(parser)
    add_output(parser, "out/reproduce")
    add_solver_options(parser)
    parser.set_defaults(run=run)


def summary_table(s: dict) -> str:
    rows = [
        ("method", s["method"]),
        ("converged", s["converged"]),
        ("iterations", s["iterations"]),
        ("cost J, uncontrolled", f"{s['cost_uncontrolled']:.6g}"),
        ("cost J, optimal", f"{s['cost_optimal']:.10g}"),
        (f"X1 (t >= {s['t_ss']:g} s), uncontrolled -> controlled [m]",
         f"{s['X1_uncontrolled']:.5f} -> {s['X1_controlled']:.5f}"),
        (f"X2 (t >= {s['t_ss']:g} s), uncontrolled -> controlled [m]",
         f"{s['X2_uncontrolled']:.5f} -> {s['X2_controlled']:.5f}"),
        ("reduction x1 [%]", f"{s['reduction_x1_percent']:.2f}"),
        ("reduction x2 [%]", f"{s['reduction_x2_percent']:.2f}"),
        ("max |u| [N]", f"{s['u_max_abs']:.2f}"),
        ("solve time [s]", f"{s['solve_time_s']:.3f}"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def figures(out, result, uncontrolled, controlled, t_ss) -> None:
    fig, (ax, gap) = new_axes(1, 2, size=(5.0, 3.2))
    plot_cost_history(result.cost_history, ax=ax)
    ax.set_title(f"Cost against iteration ({result.method})")
    excess = result.cost_history[:-1] - result.cost
    plot_cost_history(excess[excess > 0], ax=gap)
    gap.set_ylabel("$J - J_{final}$ [-]")
    gap.set_title(f"Distance to the final cost $J_{{final}}$ = {result.cost:.10g}")
    save_figure(fig, out / "cost_history.png")

    fig, ax = new_axes()
    plot_signals(controlled, ["u"], ax=ax)
    ax.set_title("Optimal actuator force")
    save_figure(fig, out / "control.png")

    runs = {"uncontrolled (u = 0)": uncontrolled, "controlled (optimal u)": controlled}
    fig, axes = new_axes(2, 1, size=(8.0, 3.0), sharex=True)
    for ax, name, what in zip(axes, ("x1", "x2"), ("Wheel", "Body")):
        ax.plot(uncontrolled.t, uncontrolled["h"], color="0.6", lw=0.8, label="road $h$")
        plot_comparison(runs, name, ax=ax, t_ss=t_ss)
        ax.set_title(f"{what} displacement ${name[0]}_{name[1]}$")
        ax.get_legend().remove()
    axes[0].set_xlabel("")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=4, fontsize="small")
    save_figure(fig, out / "displacements.png")

    fig, ax = new_axes(size=(6.0, 4.5))
    plot_hysteresis(runs, ax=ax)
    ax.set_title("Hysteresis loop of the suspension spring")
    save_figure(fig, out / "hysteresis.png")


def run(args) -> int:
    config = load(args, quarter_car_only=True)  # the paper's figures and amplitudes are of x1, x2
    problem = config.problem()
    model = problem.model
    check_solver_args(args, problem)
    out = output_dir(args)
    print("Modes of the system linearised about equilibrium")
    print(modes_table(model))
    print()
    uncontrolled = problem.simulate()
    result = run_solver(args, problem)
    controlled = result.trajectory
    t_ss = config.t_ss
    x1_u, x1_c, red1 = amplitude_reduction(uncontrolled, controlled, "x1", t_ss)
    x2_u, x2_c, red2 = amplitude_reduction(uncontrolled, controlled, "x2", t_ss)
    summary = result_summary(result) | {
        "cost_uncontrolled": problem.cost(None),
        "t_ss": t_ss,
        "X1_uncontrolled": x1_u, "X1_controlled": x1_c,
        "X2_uncontrolled": x2_u, "X2_controlled": x2_c,
        "reduction_x1_percent": red1, "reduction_x2_percent": red2,
        "modes": modes_json(model),
        "config": config.to_dict(),
    }
    write_result(out, result)
    write_trajectory(out / "trajectory_uncontrolled.csv", uncontrolled)
    figures(out, result, uncontrolled, controlled, t_ss)
    write_summary(out / "summary.json", summary)
    print()
    print(summary_table(summary))
    print(f"\n{result.message}\nwrote {args.out}")
    return exit_status(result)
