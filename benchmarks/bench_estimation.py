"""The targets of output feedback: the estimator's accuracy and consistency, and what mpc keeps from the estimate.

Usage::

    python benchmarks/bench_estimation.py [--runs 20] [--skip-estimation] [--skip-control] [--road known] [--table]
        [--car quarter-car|half-car] [--calibrate N | --process-noise JSON] [--linearisation-noise] [--filter ekf|ukf]

``--calibrate N`` sets the estimation part's ``[estimator] process_noise`` per car and class from
:func:`ridecontrol.estimation.ekf.linearisation_residual` on N development runs (road seeds 101..,
sensor seeds 201..), then evaluates on the held-out seeds. ``--filter ukf``: the estimation part's
``[estimator] filter`` (the unscented filter; the calibration's remainder is still the extended
filter's linearisation, at the unscented filter's estimates).

1. **Estimation** (default sensors): the quarter-car (``examples/iso_c_20ms.toml``) and the
   half-car (``examples/halfcar.toml`` on an ISO road, at rest), each on ISO 8608 class C and D
   roads at 20 m/s, passive, with road seeds 7001, 7002, ... and sensor seeds 9001, 9002, ...
   (seeds used nowhere else). Per case: the RMS error of each hysteresis state over the RMS of
   that state (mean and worst over the runs), and the NEES averaged over the runs at each step
   and then over time, against the 95 % interval ``chi2(M n)/M`` of an average over ``M`` runs,
   with the share of steps whose run average lies inside it.
2. **Output feedback**: ``mpc`` from the true and from the estimated state, and passive, on
   ``examples/comfort_iso_c.toml`` with ``[controllers.mpc] horizon = 0.5`` and ``sample_time = 0.01``,
   then with the plan on a 5 ms grid (``plan_step = 0.005``) re-planned every 10 ms and every 1 ms
   (Wk-weighted RMS body acceleration: the share of the full-state reduction against passive
   that the estimate keeps) and on the paper's case (mpc ``horizon = 0.5``, 1 ms samples: the
   share of the full-state reduction of J). The time of each sample's estimate plus plan,
   wall and thread CPU, median / p99 / max.

The load average is printed at the start and the end: wall times are the scheduler's on a
busy machine; thread CPU times leave out the time the process did not run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

import numpy as np


def _config(base: str, road_class: str, seed: int):
    from ridecontrol import load_config
    from ridecontrol.config import Config

    data = load_config(base).to_dict()
    data["road"] = {"kind": "iso8608", "road_class": road_class, "speed": 20.0, "seed": seed}
    data["initial_state"] = {"at_rest": True}
    return Config.from_dict(data)


def estimation(runs: int, road: str, linearisation_noise: bool = False, only_car: str | None = None,
               process_noise: dict | None = None, calibrate: int = 0, filter: str = "ekf") -> None:
    import dataclasses

    from ridecontrol.estimation.ekf import estimate, nees_bounds
    from ridecontrol.estimation.params import EstimatorParams, SensorParams

    print(f"\n== estimation: default sensors, [estimator] filter = {filter!r}, road = {road!r}, linearisation_noise = "
          f"{linearisation_noise}, process_noise = {'calibrated per case' if calibrate else process_noise or {}}, "
          f"{runs} runs per case ==")
    print("car          class  s rms error / rms of s (mean, worst)         NEES: run average over time  "
          "95 % interval     steps inside  time per step (median)")
    for car, base in (("quarter-car", "examples/iso_c_20ms.toml"), ("half-car", "examples/halfcar.toml")):
        if only_car and car != only_car:
            continue
        for road_class in ("C", "D"):
            ratios, nees, step_times = [], [], []
            if calibrate:  # the process noise of what the linearisation misses, on development runs of this class
                from ridecontrol.estimation.ekf import linearisation_residual

                dev = [(_config(base, road_class, 101 + r).problem(u_max=None),
                        dataclasses.replace(SensorParams(), seed=201 + r)) for r in range(calibrate)]
                process_noise = {n: float(f"{q:.2g}") for n, q in
                                 linearisation_residual(dev, EstimatorParams(road=road, filter=filter)).items() if q > 0}
                print(f"{car}, class {road_class}: process_noise calibrated on {calibrate} development runs (road "
                      f"seeds 101.., sensor seeds 201..), 2 digits: {process_noise}")
            for r in range(runs):
                config = _config(base, road_class, 7001 + r)
                problem = config.problem(u_max=None)
                sensors = dataclasses.replace(SensorParams(), seed=9001 + r)
                result = estimate(problem, sensors, EstimatorParams(road=road, linearisation_noise=linearisation_noise,
                                                                  process_noise=process_noise or {}, filter=filter))
                model = problem.model
                e, x = result.errors, result.x_true
                ratios.append([np.sqrt(np.mean(e[:, i] ** 2)) / np.sqrt(np.mean(x[:, i] ** 2))
                               for i in model.hysteresis_states])
                nees.append(result.nees())
                step_times.append(np.median(result.update_times + result.predict_times))
            ratios = np.array(ratios)
            n_states = len(result.state_names)
            average = np.mean(nees, axis=0)[1:]  # over the runs at each step (t = 0 is the drawn start)
            lo, hi = nees_bounds(n_states, runs)
            inside = np.mean((average >= lo) & (average <= hi))
            names = [model.state_names[i] for i in model.hysteresis_states]
            cells = ", ".join(f"{n}: {100 * ratios[:, j].mean():.3f} %, {100 * ratios[:, j].max():.3f} %"
                              for j, n in enumerate(names))
            print(f"{car:<12} {road_class:<5}  {cells:<44} {average.mean():>8.3f} (n = {n_states})"
                  f"         [{lo:.3f}, {hi:.3f}]   {100 * inside:5.1f} %       {1e3 * np.median(step_times):.3f} ms")


def _mpc_pair(config, label: str, key: str) -> None:
    from ridecontrol.comparison import evaluate
    from ridecontrol.controllers import MPC, Passive
    from ridecontrol.estimation.feedback import EstimatedStatePolicy

    problem = config.problem()
    params = config.sections["controllers"]
    passive = evaluate(problem, Passive(params).design(problem))
    start = time.perf_counter()
    true = evaluate(problem, MPC(params).design(problem))
    t_true = time.perf_counter() - start
    policy = EstimatedStatePolicy(MPC(params).design(problem), problem, config.sections["sensors"],
                                  config.sections["estimator"])
    start = time.perf_counter()
    est = evaluate(problem, policy)
    t_est = time.perf_counter() - start

    def value(e):
        return e.cost if key == "J" else e.metrics[key]

    kept = (value(passive) - value(est)) / (value(passive) - value(true))
    print(f"\n-- {label} --")
    print(f"{key}: passive {value(passive):.6g}, mpc true state {value(true):.6g}, mpc estimated state "
          f"{value(est):.6g}: keeps {100 * kept:.1f} % of the full-state reduction "
          f"(runs of {t_true:.1f} s and {t_est:.1f} s wall)")
    for name, e in (("true", true), ("estimated", est)):
        print(f"  {name:<9} J {e.cost:.6g}, a_w {e.metrics['wk_rms_body_acceleration']:.4g} m/s^2, travel max "
              f"{e.metrics['max_suspension_travel']:.4g} m, tyre load rms {e.metrics['rms_tyre_load_ratio']:.4g}")
    t = policy.info["estimate_and_plan_time"]
    s = policy.info.get("solve_time", {})
    print(f"  estimate + plan per sample of {1e3 * t['sample_time_s']:g} ms: wall median {1e3 * t['median_s']:.3f} / "
          f"p99 {1e3 * t['p99_s']:.3f} / max {1e3 * t['max_s']:.3f} ms, thread CPU median "
          f"{1e3 * t['cpu']['median_s']:.3f} / p99 {1e3 * t['cpu']['p99_s']:.3f} / max {1e3 * t['cpu']['max_s']:.3f} ms; "
          f"{t['missed_samples']} of {t['samples']} samples over the sample time")
    every = t["samples"] and len(policy.estimate_times) // t["samples"]
    cpu = np.add.reduceat(policy.estimate_cpu_times + policy.plan_cpu_times, np.arange(0, len(policy.estimate_times), every))
    print(f"  {int(np.sum(cpu > t['sample_time_s']))} of {t['samples']} samples over the sample time in thread CPU time; "
          f"{'compiled loop' if getattr(policy, 'compiled', lambda: False)() else 'Python loop'}")
    est_step = policy.info["estimate_time_per_step"]
    print(f"  of which the estimator per step: median {1e3 * est_step['median_s']:.3f} ms; the plan alone "
          f"(mpc's solve time): median {1e3 * s.get('median_s', float('nan')):.3f} ms")
    s_true = getattr(true.policy, "info", {}).get("solve_time")
    if s_true:
        print(f"  mpc from the true state, its compiled loop: plan median {1e3 * s_true['median_s']:.3f} / p99 "
              f"{1e3 * s_true['p99_s']:.3f} ms wall, CPU median {1e3 * s_true['cpu_median_s']:.3f} / p99 "
              f"{1e3 * s_true['cpu_p99_s']:.3f} ms; {s_true['missed_samples']} of {s_true['samples']} samples over")
    print(f"  estimation errors: {policy.info['estimation']['rms_error']}")


def control() -> None:
    from ridecontrol import Config
    from ridecontrol.config import Config as C
    from ridecontrol import load_config

    print("\n== output feedback: mpc from the true and the estimated state (default sensors and estimator) ==")
    data = load_config("examples/comfort_iso_c.toml").to_dict()
    data["controllers"]["mpc"] = {**data["controllers"]["mpc"], "horizon": 0.5, "sample_time": 0.01}
    _mpc_pair(C.from_dict(data), "examples/comfort_iso_c.toml, [controllers.mpc] horizon 0.5 s, sample_time 0.01 s",
              "wk_rms_body_acceleration")
    for sample_time in (0.01, 0.001):  # the plan on a 5 ms grid (what the Wk filter's band allows)
        data["controllers"]["mpc"] = {**data["controllers"]["mpc"], "sample_time": sample_time, "plan_step": 0.005}
        _mpc_pair(C.from_dict(data), f"examples/comfort_iso_c.toml, [controllers.mpc] horizon 0.5 s, sample_time "
                  f"{sample_time:g} s, plan_step 0.005 s", "wk_rms_body_acceleration")
    _mpc_pair(Config(), "the paper's case, mpc horizon 0.5 s, 1 ms samples", "J")


def _lagged(config):
    """``config`` with the 15 Hz lag (``lagged_actuator``, default tau) at every corner, its force states
    (``fa``; ``faf``, ``far`` on the half-car) weighted 0 in ``Qz`` and ``QT``, the others as before."""
    from ridecontrol.config import Config

    data = config.to_dict()
    data["suspension"] = {**data.get("suspension", {}), "elements": ["bouc_wen", "linear_damper", "lagged_actuator"]}
    names = Config.from_dict(data).problem().model.state_names
    for key in ("Qz", "QT"):
        data["weights"][key] = [0.0 if n.startswith("fa") else float(data["weights"][key]) for n in names]
    return Config.from_dict(data)


def table(only_car: str | None = None) -> None:
    """Every feedback controller from the true and the estimated state, with the ideal actuator and the
    15 Hz lag, quarter-car and half-car on ISO C. A controller that raises gets the error in its row."""
    import dataclasses

    from ridecontrol.comparison import compare
    from ridecontrol.controllers import build_controllers

    print("\n== controllers from the true and the estimated state, ideal actuator and 15 Hz lag, ISO 8608 class C "
          "at 20 m/s, 3 kN, the examples' horizons (quarter-car 5 s, half-car 2 s) ==")
    print("| car | actuator | controller | state | J | a_w (Wk) [m/s^2] | travel max [m] | tyre load rms [-] | "
          "estimate + plan per sample, median / p99 [ms] (CPU median) |")
    print("|---|---|---|---|---|---|---|---|---|")
    names = ("passive", "skyhook", "lqr", "tracking", "mpc")
    kept = []
    for car, base in (("quarter-car", "examples/iso_c_20ms.toml"), ("half-car", "examples/halfcar.toml")):
        if only_car and car != only_car:
            continue
        ideal = _config(base, "C", 1)
        ideal = ideal.replace(actuator=dataclasses.replace(ideal.sections["actuator"], u_max=3000.0))
        rows = {}
        for actuator, config in (("ideal", ideal), ("15 Hz lag", _lagged(ideal))):
            problem = config.problem()
            for state in ("true", "estimated"):
                params = dataclasses.replace(config.sections["controllers"], state=state)
                for name in names if state == "true" else names[1:]:  # passive reads no state: once
                    row = f"| {car} | {actuator} | {name} | {state if name != 'passive' else '-'} |"
                    try:
                        e, = compare(problem, build_controllers(params, [name]), sensors=config.sections["sensors"],
                                     estimator=config.sections["estimator"])
                    except Exception as error:  # noqa: BLE001 - the table reports it
                        text = f"{type(error).__name__}: {error}".replace("\n", " ").replace("|", "/")
                        print(f"{row} {text} | | | | |", flush=True)
                        continue
                    rows[actuator, name, state] = e
                    t = e.policy.info.get("estimate_and_plan_time")
                    if t is None and "solve_time" in e.policy.info:  # full state: mpc's plan alone
                        t = e.policy.info["solve_time"] | {"cpu": {"median_s": e.policy.info["solve_time"]["cpu_median_s"]}}
                    timing = "" if t is None else (f"{1e3 * t['median_s']:.3f} / {1e3 * t['p99_s']:.3f} "
                                                   f"({1e3 * t['cpu']['median_s']:.3f})")
                    m = e.metrics
                    print(f"{row} {e.cost:.5g} | {m['wk_rms_body_acceleration']:.4g} | "
                          f"{m['max_suspension_travel']:.4g} | {m['rms_tyre_load_ratio']:.4g} | {timing} |", flush=True)

        def share(name, state, value):
            e = {a: (rows.get((a, "passive", "true")), rows.get((a, name, state))) for a in ("ideal", "15 Hz lag")}
            if None in (*e["ideal"], *e["15 Hz lag"]):
                return "-"
            (p0, c0), (p1, c1) = e["ideal"], e["15 Hz lag"]
            if value(c0) >= value(p0):
                return "- (ideal not below passive)"
            return f"{100 * (value(p1) - value(c1)) / (value(p0) - value(c0)):.1f} %"

        for key, value in (("J", lambda e: e.cost), ("a_w", lambda e: e.metrics["wk_rms_body_acceleration"])):
            kept.append(f"{car}, {key}: " + ", ".join(f"{n} {s} {share(n, s, value)}"
                                                      for s in ("true", "estimated") for n in names[1:]))
    print("\nshare of each controller's reduction against passive with the ideal actuator that it keeps with the 15 Hz "
          "lag (negative: worse than passive):")
    print("\n".join(kept))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--road", default="known", help='[estimator] road of the estimation part (default "known")')
    parser.add_argument("--linearisation-noise", action="store_true",
                        help="[estimator] linearisation_noise = true in the estimation part")
    parser.add_argument("--process-noise", type=json.loads, default=None, metavar="JSON",
                        help='[estimator] process_noise of the estimation part, e.g. \'{"s": 1e-21}\'')
    parser.add_argument("--calibrate", type=int, default=0, metavar="N",
                        help="process noise from ridecontrol.estimation.ekf.linearisation_residual on N development runs of each car and class")
    parser.add_argument("--filter", choices=("ekf", "ukf"), default="ekf", help="[estimator] filter of the estimation part")
    parser.add_argument("--car", choices=("quarter-car", "half-car"), help="only this car in the estimation part and the table")
    parser.add_argument("--skip-estimation", action="store_true")
    parser.add_argument("--skip-control", action="store_true")
    parser.add_argument("--table", action="store_true", help="also every controller, true and estimated state, ideal actuator and 15 Hz lag, both cars")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(f"load average at start: {os.getloadavg()}")
    if not args.skip_estimation:
        estimation(args.runs, args.road, args.linearisation_noise, args.car, args.process_noise, args.calibrate,
                   args.filter)
    if not args.skip_control:
        control()
    if args.table:
        table(args.car)
    print(f"\nload average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
