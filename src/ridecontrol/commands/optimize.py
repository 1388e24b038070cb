"""``ridecontrol optimize``: the optimal open-loop control of the configured case."""

from __future__ import annotations

import sys

from . import SUMMARIES
from ..errors import ConfigError
from .common import (LazyChoices, LazyText, add_config, add_format, add_output, add_window, figure_name, load, metrics_window, output_dir,
                     validity_warnings, write_trajectory)


def _default_method_text() -> str:
    from ..optimizers import DEFAULT_BOUNDED_METHOD, DEFAULT_METHOD

    bounded = "" if DEFAULT_BOUNDED_METHOD == DEFAULT_METHOD else f", {DEFAULT_BOUNDED_METHOD} with a force limit"
    return f"{DEFAULT_METHOD}{bounded}"


def _methods():
    from ..optimizers import METHODS

    return sorted(METHODS)


def _default_max_iter() -> int:
    from ..optimizers import DEFAULT_MAX_ITER

    return DEFAULT_MAX_ITER


def add_solver_options(parser, max_iter: int | None = None) -> None:
    """The optimiser's options; their registry loads only when ``--method`` is given or help is shown."""
    parser.add_argument("--method", choices=LazyChoices(_methods), default=None, metavar="METHOD",
                        help=LazyText(lambda: f"optimiser: {', '.join(_methods())} (default: {_default_method_text()}; "
                                              "'steepest' is the paper's method)"))
    parser.add_argument("--max-iter", type=int, default=max_iter, metavar="N",
                        help=LazyText(lambda: f"iteration limit (default: {max_iter or _default_max_iter()})"))
    parser.add_argument("--tol", type=float, default=1e-12, metavar="X",
                        help="stop when one iteration lowers J by less than this fraction (default: 1e-12)")
    parser.add_argument("--warm-start", metavar="FILE", help="start from this control (a control.csv written "
                                                              "by optimize) instead of u = 0")
    parser.add_argument("--quiet", action="store_true", help="no progress line per iteration")


def register(sub) -> None:
    parser = sub.add_parser(
        "optimize", help=SUMMARIES["optimize"],
        description="Minimise the cost J over the open-loop actuator force with the "
                    "adjoint gradient, for any model. Writes control.csv, trajectory_controlled.csv, "
                    "cost_history.csv, summary.json and the figures cost_history.png, control.png, "
                    "displacements.png (controlled against uncontrolled) and hysteresis.png (one loop "
                    "per corner, in the steady state). The ride metrics in summary.json and the time "
                    "histories are taken over t >= --from. One progress line per iteration (the cost J, "
                    "the L2 norm of its projected gradient dJ/du, the L2 norm of the step in u); Ctrl-C "
                    "stops and writes the best control found so far, marked not converged.")
    add_config(parser)
    add_window(parser)
    add_output(parser, "out/optimize")
    add_format(parser)
    add_solver_options(parser)
    parser.set_defaults(run=run)


def progress_printer(stream=None):
    """One line per iteration: the cost, the L2 norm of the (projected) gradient dJ/du, and the
    L2 norm of the step in u (both as sqrt(dt) times the Euclidean norm over the steps)."""
    stream = stream or sys.stdout
    print(f"{'iter':>6}  {'cost J':>16}  {'|dJ/du|_L2':>11}  {'|du|_L2':>10}", file=stream, flush=True)

    def show(info) -> bool:
        print(f"{info.iteration:>6}  {info.cost:>16.10g}  {info.grad_norm:>11.4e}  {info.step:>10.3e}",
              file=stream, flush=True)
        return False

    return show


#: Library option -> the command-line flag that sets it, for error messages.
FLAGS = {"method": "--method", "max_iter": "--max-iter", "tol": "--tol", "gtol": "--gtol"}


def solver_options(args, problem) -> SolverOptions:
    """The validated solver options of the command line, refused before anything runs or is written.

    Also reads ``--warm-start`` into ``args.u0``.
    """
    from ..optimizers import SolverOptions, resolve_method
    from ..params import validated

    max_iter = _default_max_iter() if args.max_iter is None else args.max_iter
    try:
        options = validated(SolverOptions, "", method=args.method, max_iter=max_iter, tol=args.tol)
        resolve_method(options.method, problem.u_max is not None)
    except ConfigError as error:
        raise ConfigError(FLAGS.get(error.key, error.key), error.rule) from None
    args.u0 = None if args.warm_start is None else read_control(args.warm_start, problem)
    return options


def read_control(path, problem):
    """A control written by ``optimize`` (``control.csv``: ``t`` and one column per input)."""
    import numpy as np

    from ..io import read_csv

    table = read_csv(path, key="--warm-start")  # a regular UTF-8 CSV of numbers, else a ConfigError
    names = problem.model.input_names
    missing = [n for n in ("t", *names) if n not in table]
    if missing:
        raise ConfigError("--warm-start", f"{path} has no column {missing[0]!r}; expected t,{','.join(names)}")
    u = np.column_stack([table[n] for n in names])
    if u.shape[0] != problem.n_steps or not np.allclose(table["t"], problem.t[:-1]):
        raise ConfigError("--warm-start", f"{path} has {u.shape[0]} rows; the horizon needs {problem.n_steps} "
                                          f"at t = k*{problem.dt:g} s")
    if not np.all(np.isfinite(u)):
        raise ConfigError("--warm-start", f"{path} has values that are not finite numbers")
    return u


def run_solver(args, problem, options: SolverOptions):
    """Solve with progress unless ``--quiet`` (after :func:`solver_options`)."""
    callback = None if args.quiet else progress_printer()
    return problem.solve(u0=args.u0, options=options, callback=callback)


def result_summary(result) -> dict:
    return {
        "method": result.method,
        "converged": bool(result.success),
        "status": int(result.status),
        "status_name": result.status.name,
        "message": result.message,
        "iterations": result.iterations,
        "cost_optimal": result.cost,
        "u_max_abs": float(abs(result.u).max()),
        "n_forward": result.n_forward,
        "n_adjoint": result.n_adjoint,
        "n_linesearch_trials": result.n_linesearch_trials,
        "solve_time_s": result.solve_time_s,
    }


def write_result(out, result) -> None:
    """``control.csv``, ``trajectory_controlled.csv`` and ``cost_history.csv``."""
    problem_t = result.trajectory.t[:-1]
    from ..io import write_csv

    names = result.trajectory.model.input_names
    write_csv(out / "control.csv", ["t", *names], [problem_t, *result.u.T],
              {n: result.trajectory.model.unit(n) for n in names})
    write_trajectory(out / "trajectory_controlled.csv", result.trajectory)
    n = len(result.cost_history)
    write_csv(out / "cost_history.csv", ["iteration", "cost", "gradient_norm"],
              [range(n), result.cost_history, result.grad_norm_history])


def write_figures(args, out, result, uncontrolled, config) -> None:
    """The figures of :func:`ridecontrol.plotting.optimum_figures`, in the format of ``--format``."""
    from ..io import save_figure
    from ..plotting import optimum_figures

    for name, figure in optimum_figures(result, uncontrolled, config.t_ss, config.metrics_from).items():
        save_figure(figure, out / figure_name(args, name))


def run(args) -> int:
    config = load(args)
    from ..io import write_summary

    problem = config.problem()
    options = solver_options(args, problem)
    out = output_dir(args)
    result = run_solver(args, problem, options)
    write_result(out, result)
    uncontrolled = problem.simulate()
    write_figures(args, out, result, uncontrolled, config)
    summary = result_summary(result) | {
        "cost_uncontrolled": problem.trajectory_cost(uncontrolled),
        **ride_summary(config, problem, result.trajectory, uncontrolled),
        "config": config.to_dict(),
    }
    write_summary(out / "summary.json", summary)
    print(result.message)
    print(f"J = {result.cost:.10g} after {result.iterations} iterations ({result.solve_time_s:.2f} s); wrote {args.out}")
    return exit_status(result)


def ride_summary(config, problem, controlled, uncontrolled) -> dict:
    """``metrics_window``, the ride metrics of both runs over it, and the validity ``warnings`` (printed)."""
    from ..analysis import ride_metrics

    t_from = config.metrics_from
    ride = {"ride": ride_metrics(controlled, config.u_max, t_from),
            "ride_uncontrolled": ride_metrics(uncontrolled, config.u_max, t_from)}
    warnings = validity_warnings(config, problem, {"passive": ride["ride_uncontrolled"], "optimal": ride["ride"]})
    return {"metrics_window": metrics_window(config), **ride, "warnings": warnings}


def exit_status(result) -> int:
    """0 converged, 130 interrupted (the best control is written), 1 otherwise."""
    from ..optimizers import Status

    return 0 if result.success else 130 if result.status == Status.INTERRUPTED else 1
