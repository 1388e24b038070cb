"""mpc at 1 kHz on the quarter, half and full car: a plan on its own, coarser grid against the 1 ms plan.

Usage::

    python benchmarks/bench_plan_grid.py [--T 5] [--cars quarter,half,full] [--plan-steps 0.005,0.01]
                                         [--skip-estimated] [--road-class C] [--seed 1]

Every car runs the paper's cost (``[weights]``, no ``[objective]`` terms) on ISO 8608 class C (or
``--road-class``, road ``--seed``) at 20 m/s (the full car: ``examples/fullcar_mpc_1khz.toml``, on two tracks), from rest, with
|u| <= 3 kN at every corner and mpc's 0.5 s of preview re-planned every 1 ms sample, one
Gauss-Newton iteration per sample:

* the peer, in the same run: the 1 ms plan (``MPCPolicy``: 500 steps of 1 ms, the plan stepping
  once per sample);
* ``[controllers.mpc] plan_step`` of 5 and 10 ms (``ObjectiveMPCPolicy`` with no output terms: 100
  and 50 steps over the same 0.5 s, the plan's force applied on each of its steps), from the true
  state and, unless ``--skip-estimated``, from the default estimator and sensors
  (``[controllers] state = "estimated"``: then the time is the estimate plus the plan, per sample).

Printed per row: J and the share of the 1 ms plan's reduction of J against passive that it keeps;
the Wk-weighted RMS body acceleration; the per-sample time, wall and thread CPU (median, p99,
max, p99/median), the samples over 1 ms in each; and the 1 ms plan's median over this row's. The
load average before and after: wall-time tails are the scheduler's on a busy machine.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
U_MAX = 3000.0


def car_config(car: str, T: float, road_class: str = "C", seed: int = 1):
    """The paper's cost on the car, from rest, |u| <= 3 kN (the full car: examples/fullcar_mpc_1khz.toml)."""
    from ridecontrol import load_config
    from ridecontrol.config import Config

    if car == "full":
        data = load_config(EXAMPLES / "fullcar_mpc_1khz.toml").to_dict()
        data["road"] |= {"road_class": road_class, "seed": seed}
    else:
        data = load_config(EXAMPLES / {"quarter": "iso_c_20ms.toml", "half": "halfcar.toml"}[car]).to_dict()
        data["road"] = {"kind": "iso8608", "road_class": road_class, "speed": 20.0, "seed": seed}
        data["initial_state"] = {"at_rest": True}
        data["actuator"] = dict(data.get("actuator", {}), u_max=U_MAX)
    data["horizon"] = {"T": T, "dt": 0.001}
    return Config.from_dict(data)


def run(config, plan_step: float | None, state: str) -> dict:
    """One mpc run: its evaluation and per-sample times (estimate + plan from an estimate) [s]."""
    from ridecontrol.comparison import compare
    from ridecontrol.controllers import ControllerParams, build_controllers

    settings = {"horizon": 0.5, "sample_time": 0.001} | ({} if plan_step is None else {"plan_step": plan_step})
    params = ControllerParams(names=("mpc",), settings={"mpc": settings}, state=state)
    e, = compare(config.problem(), build_controllers(params, ["mpc"]), sensors=config.sections["sensors"],
                 estimator=config.sections["estimator"])
    policy = e.policy
    if state == "estimated":
        steps = config.horizon.n_steps  # the estimate at the last grid point ends the run: no sample of its own
        wall = (policy.estimate_times + policy.plan_times)[:steps]  # a sample per step: the plan acts every step
        cpu = (policy.estimate_cpu_times + policy.plan_cpu_times)[:steps]
    else:
        wall, cpu = policy.solve_times, policy.solve_cpu_times
    return {"J": e.cost, "a_w": e.metrics["wk_rms_body_acceleration"], "wall": wall, "cpu": cpu}


def passive_cost(config) -> float:
    problem = config.problem()
    return problem.trajectory_cost(problem.simulate())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--T", type=float, default=5.0, help="length of each run [s] (default 5)")
    parser.add_argument("--cars", default="quarter,half,full", help="cars, comma-separated")
    parser.add_argument("--plan-steps", default="0.005,0.01", help="coarser plan steps [s], comma-separated")
    parser.add_argument("--skip-estimated", action="store_true", help="only from the true state")
    parser.add_argument("--road-class", default="C", help="ISO 8608 class of the road (default C)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the road (default 1)")
    args = parser.parse_args(argv)
    plan_steps = [float(h) for h in args.plan_steps.split(",")]
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; every run {args.T:g} s of 1 ms samples "
          f"on ISO 8608 class {args.road_class}, seed {args.seed}")
    print("| car | plan step | state | J | share of the 1 ms plan's J reduction | a_w [m/s^2] | wall median / p99 / max "
          "[ms] | p99/median | CPU median / p99 / max [ms] | over 1 ms: wall, CPU | 1 ms plan's median / this |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for car in args.cars.split(","):
        config = car_config(car, args.T, args.road_class, args.seed)
        j0 = passive_cost(config)
        rows = [(None, "true")] + [(h, s) for h in plan_steps for s in ("true", "estimated")
                                   if s == "true" or not args.skip_estimated]
        peer = None
        for plan_step, state in rows:
            r = run(config, plan_step, state)
            peer = peer or r
            w, c = 1e3 * r["wall"], 1e3 * r["cpu"]
            share = (j0 - r["J"]) / (j0 - peer["J"])
            print(f"| {car} | {1e3 * (plan_step or 0.001):g} ms | {state} | {r['J']:.5g} | {100 * share:.1f} % | "
                  f"{r['a_w']:.4g} | {np.median(w):.3f} / {np.percentile(w, 99):.3f} / {w.max():.3f} | "
                  f"{np.percentile(w, 99) / np.median(w):.2f} | {np.median(c):.3f} / {np.percentile(c, 99):.3f} / "
                  f"{c.max():.3f} | {int(np.sum(w > 1))}, {int(np.sum(c > 1))} | "
                  f"{np.median(peer['wall']) / np.median(r['wall']):.2f} |", flush=True)
        print(f"| {car} | passive | - | {j0:.5g} | 0 % | | | | | | |", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
