"""The comfort controller: mpc on examples/comfort_iso_c.toml, the compiled plan against the Python one, in one run.

Usage::

    python benchmarks/bench_comfort_mpc.py [--horizon 0.5] [--skip-python]

Every row is ``mpc`` with ``horizon`` of preview, one Gauss-Newton iteration per sample, on
the example's cost (Wk-weighted and plain body acceleration, soft travel limit, tyre load,
3 kN), scored on the plant's grid (1 ms):

* the Python planner (``PythonObjectiveMPCPolicy``: the problem's own Gauss-Newton per
  window), 10 ms samples, the plan on the 1 ms grid;
* the compiled planner with the same settings (the same plan to rounding);
* the compiled planner with a coarser plan (``plan_step``), re-planned every 10 ms and
  every 1 ms (a 1 kHz sample rate).

Times are per sample, wall and thread CPU, measured around each plan (inside the compiled
loop for the compiled planner); a sample is missed when its plan's wall time exceeds the
sample time (in brackets: its plan's thread CPU time does, which leaves out the time the
process was not running). The load average is printed before and after: the machine is shared, and the
CPU times and the ratio between planners in the same run are what compare across runs.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import time

import numpy as np

from ridecontrol.analysis.ride import ride_metrics
from ridecontrol.comparison import compare
from ridecontrol.config import load_config
from ridecontrol.controllers import ControllerParams, build_controllers
from ridecontrol.controllers.mpc import MPC, MPCSettings, PythonObjectiveMPCPolicy

EXAMPLE = pathlib.Path(__file__).resolve().parent.parent / "examples" / "comfort_iso_c.toml"


def run(problem, settings, python=False):
    design = MPC(ControllerParams(names=("mpc",), settings={"mpc": settings})).design(problem)
    policy = PythonObjectiveMPCPolicy(problem, MPCSettings(**settings), dict(design.info)) if python else design
    start = time.perf_counter()
    trajectory = policy.run(problem)
    elapsed = time.perf_counter() - start
    metrics = ride_metrics(trajectory, problem.u_max)
    return policy, trajectory, metrics, elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--horizon", type=float, default=0.5)
    parser.add_argument("--skip-python", action="store_true", help="leave out the Python planner (about 15 s)")
    args = parser.parse_args()
    problem = load_config(EXAMPLE).problem()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    passive, = compare(problem, build_controllers(ControllerParams(names=("passive",))))
    wk = "wk_rms_body_acceleration"
    a_passive = passive.metrics[wk]
    H = args.horizon
    cases = [("Python planner", dict(sample_time=0.01), True),
             ("compiled", dict(sample_time=0.01), False),
             ("compiled, plan step 5 ms", dict(sample_time=0.01, plan_step=0.005), False),
             ("compiled, plan step 5 ms, 1 kHz", dict(sample_time=0.001, plan_step=0.005), False)]
    if args.skip_python:
        cases = cases[1:]
    run(problem, dict(horizon=0.01, sample_time=0.01))  # load the compiled code before any timing
    print(f"\nexamples/comfort_iso_c.toml, {H:g} s preview, 1 iteration per sample; passive a_w = {a_passive:.6f} m/s^2\n")
    print("| planner | samples | plan step [ms] | a_w [m/s^2] | vs passive | J | travel max [m] | "
          "wall median / p99 / max [ms] | CPU median / p99 / max [ms] | missed (in CPU time) | run [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    results = {}
    for name, settings, python in cases:
        settings = dict(horizon=H, **settings)
        policy, trajectory, metrics, elapsed = run(problem, settings, python)
        st = policy.info["solve_time"]
        cpu = policy.solve_cpu_times
        results[name] = (trajectory, st)
        print(f"| {name} | {st['samples']} | {policy.info['plan_step_s'] * 1e3:g} | {metrics[wk]:.6f} | "
              f"{100 * (metrics[wk] / a_passive - 1):+.1f} % | {problem.trajectory_cost(trajectory):.2f} | "
              f"{metrics['max_suspension_travel']:.5f} | {st['median_s'] * 1e3:.3f} / {st['p99_s'] * 1e3:.3f} / "
              f"{st['max_s'] * 1e3:.3f} | {st['cpu_median_s'] * 1e3:.3f} / {st['cpu_p99_s'] * 1e3:.3f} / "
              f"{cpu.max() * 1e3:.3f} | {st['missed_samples']} ({int(np.sum(cpu > policy.Ts))}) | {elapsed:.2f} |")
    if "Python planner" in results:
        (u_py, st_py), (u_c, st_c) = ((results[k][0].u, results[k][1]) for k in ("Python planner", "compiled"))
        print(f"\ncompiled against Python, same settings: largest force difference "
              f"{np.abs(u_c - u_py).max() / np.abs(u_py).max():.1e} of the largest force; median CPU per sample "
              f"{st_py['cpu_median_s'] / st_c['cpu_median_s']:.1f}x less")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
