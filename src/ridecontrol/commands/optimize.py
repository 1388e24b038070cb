"""``ridecontrol optimize``: the optimal open-loop control of the configured case."""

from __future__ import annotations

import sys

from ..analysis import ride_metrics
import numpy as np

from ..io import read_csv, write_csv, write_summary
from ..params import ConfigError
from ..optimizers import DEFAULT_BOUNDED_METHOD, DEFAULT_MAX_ITER, DEFAULT_METHOD, METHODS
from .common import add_config, add_output, load, output_dir, write_trajectory


def add_solver_options(parser, max_iter: int = DEFAULT_MAX_ITER) -> None:
    parser.add_argument("--method", choices=sorted(METHODS), default=None,
                        help=f"optimiser (default: {DEFAULT_METHOD}, or {DEFAULT_BOUNDED_METHOD} with a force "
                             "limit; 'steepest' is the paper's method)")
    parser.add_argument("--max-iter", type=int, default=max_iter, metavar="N",
                        help=f"iteration limit (default: {max_iter})")
    parser.add_argument("--tol", type=float, default=1e-12, metavar="X",
                        help="stop when one iteration lowers J by less than this fraction (default: 1e-12)")
    parser.add_argument("--warm-start", metavar="FILE", help="start from this control (a control.csv written "
                                                              "by optimize) instead of u = 0")
    parser.add_argument("--quiet", action="store_true", help="no progress line per iteration")


def register(sub) -> None:
    parser = sub.add_parser("optimize", help="compute the optimal actuator force (adjoint method)",
                            description="Minimise the cost J over the open-loop actuator force with the "
                                        "adjoint gradient. One progress line per iteration; Ctrl-C stops "
                                        "and writes the best control found so far, marked not converged.")
    add_config(parser)
    add_output(parser, "out/optimize")
    add_solver_options(parser)
    parser.set_defaults(run=run)


def progress_printer(stream=None):
    stream = stream or sys.stdout
    print(f"{'iter':>6}  {'cost J':>16}  {'|grad J|':>11}  {'step':>10}", file=stream, flush=True)

    def show(info) -> bool:
        print(f"{info.iteration:>6}  {info.cost:>16.10g}  {info.grad_norm:>11.4e}  {info.step:>10.3e}",
              file=stream, flush=True)
        return False

    return show


def check_solver_args(args, problem) -> None:
    """Refuse bad solver arguments before anything runs or is written."""
    if args.max_iter < 1:
        raise ConfigError("--max-iter", f"must be >= 1, got {args.max_iter}")
    if not 0 <= args.tol < float("inf"):
        raise ConfigError("--tol", f"must be a finite number >= 0, got {args.tol}")
    if args.method == "gn" and problem.u_max is not None:
        raise ConfigError("--method", "gn does not handle the force limit [actuator] u_max; "
                                      "use lbfgs (the default then), cg or steepest")
    args.u0 = None if args.warm_start is None else read_control(args.warm_start, problem)


def read_control(path, problem):
    """A control written by ``optimize`` (``control.csv``: ``t`` and one column per input)."""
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


def run_solver(args, problem):
    """Solve with progress unless ``--quiet`` (after :func:`check_solver_args`)."""
    callback = None if args.quiet else progress_printer()
    return problem.solve(args.method, u0=args.u0, max_iter=args.max_iter, tol=args.tol, callback=callback)


def result_summary(result) -> dict:
    return {
        "method": result.method,
        "converged": bool(result.success),
        "status": result.status,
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
    names = result.trajectory.model.input_names
    write_csv(out / "control.csv", ["t", *names], [problem_t, *result.u.T])
    write_trajectory(out / "trajectory_controlled.csv", result.trajectory)
    n = len(result.cost_history)
    write_csv(out / "cost_history.csv", ["iteration", "cost", "gradient_norm"],
              [range(n), result.cost_history, result.grad_norm_history])


def run(args) -> int:
    config = load(args)
    problem = config.problem()
    check_solver_args(args, problem)
    out = output_dir(args)
    result = run_solver(args, problem)
    write_result(out, result)
    summary = result_summary(result) | {
        "cost_uncontrolled": problem.cost(None),
        "ride": ride_metrics(result.trajectory, config.u_max),
        "ride_uncontrolled": ride_metrics(problem.simulate(), config.u_max),
        "config": config.to_dict(),
    }
    write_summary(out / "summary.json", summary)
    print(result.message)
    print(f"J = {result.cost:.10g} after {result.iterations} iterations ({result.solve_time_s:.2f} s); wrote {args.out}")
    return exit_status(result)


def exit_status(result) -> int:
    """0 converged, 130 interrupted (the best control is written), 1 otherwise."""
    return 0 if result.success else 130 if result.status == 3 else 1
