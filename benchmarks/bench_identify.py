"""Identification on the exact RK4 sensitivities against scipy's finite differences, in one run.

Usage::

    python benchmarks/bench_identify.py [--periods 1] [--repeat 7] [--fits 3] [--skip-quarter-car]

1. What one evaluation costs on the benchmark record (163820 RK4 steps): a plain sweep (the
   residuals) and a sensitivity sweep (residuals and exact Jacobian together) for 1 to 11
   columns (parameters, then initial states), median CPU time of ``--repeat``; scipy's
   ``jac="2-point"`` Jacobian costs ``n`` plain sweeps on top of the residual's, so one
   Gauss-Newton iteration costs ``n + 1`` plain sweeps by finite differences against one
   sensitivity sweep: the printed ratio ``(n + 1) plain / sensitivity`` is the most the exact
   fit can gain per iteration, and ``n + 1`` the most any exact Jacobian could (at the price
   of the residuals alone).
2. The Bouc-Wen benchmark system (Noel and Schoukens): a generated multisine record of one
   period (8192 samples at 750 Hz, 20 RK4 sub-steps a sample), clean and with the benchmark's
   output noise (8e-6 m); ``mL, cL, kL, alpha, gamma, delta`` fitted from starts 40-50 % off
   (``beta`` known: with ``nu = 1`` only ``beta gamma`` and ``beta delta`` are identifiable),
   and once more with the initial state ``(y, v, z)`` too (9 columns). The same
   ``scipy.optimize.least_squares`` call (trust-region reflective, ``x_scale="jac"``, same
   bounds and tolerances) runs with the exact Jacobian and with ``jac="2-point"``, ``--fits`` times
   each in turn; printed: estimates, median wall and CPU time, evaluations (``nfev``, ``njev``), sweeps (plain and with
   sensitivities), the time ratio, and the ratio that a free Jacobian would give. The fitted
   model is validated on a generated sine sweep.
3. The quarter-car: ``k2, r2, alpha, beta, gamma`` from a 10 s record of wheel and body
   acceleration and suspension deflection, 1 kHz, noise 1 % of each signal's RMS, on the
   paper's road, an ISO 8608 class D and a class C road at 20 m/s; estimates, standard
   errors and the correlations that exceed 0.8; then on the class D road the evaluation costs
   for 5, 8 and 13 columns and the fits of 8 parameters (the tyre's ``k1, r1`` and the exponent
   ``p`` too) and of 8 parameters with the 5 initial states.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from ridecontrol.config import Config  # noqa: E402
from ridecontrol.identification import benchmark_config, benchmark_record, generate_record, identify  # noqa: E402
from ridecontrol.identification.simulator import RecordSimulator  # noqa: E402
from ridecontrol.params import Horizon  # noqa: E402
from ridecontrol.roads import ISO8608Road  # noqa: E402

BENCHMARK_START = {"benchmark.mL": 1.5, "benchmark.cL": 0.5, "benchmark.kL": 1.4, "benchmark.alpha": 0.6,
                   "benchmark.gamma": 1.5, "benchmark.delta": 0.5}
BENCHMARK_STATES = {"initial_state.y": (-0.01, 0.01), "initial_state.v": (-1.0, 1.0), "initial_state.z": (-100.0, 100.0)}


def errors_line(result, truth) -> str:
    return "  ".join(f"{k.split('.')[1]} {100 * (v / truth[k] - 1):+.4f} %" if truth.get(k) else
                     f"{k.split('.')[1]} {v:+.3g}" for k, v in result.estimates.items())


def cpu_time(f, repeat: int) -> float:
    """Median CPU time of ``f()`` [s] (CPU time: the machine is shared)."""
    times = []
    for _ in range(repeat):
        clock = time.process_time()
        f()
        times.append(time.process_time() - clock)
    return float(np.median(times))


def sweep_costs(label, config, record, keys, counts, repeat: int) -> None:
    """Plain and sensitivity sweeps along ``record`` (all its signals) for the first ``counts`` of ``keys``."""
    model = config.model()
    z0 = np.array(config.initial_state, dtype=float)
    plain = RecordSimulator(model, record, config.horizon.dt)
    plain.run(model, z0, False)
    t_plain = cpu_time(lambda: plain.run(model, z0, False), repeat)
    steps = plain.U.shape[0] - 1
    print(f"== one evaluation on the {label} ({steps} RK4 steps, {record.n} samples of {len(plain.signals)} "
          f"signals), median CPU time of {repeat}")
    print(f"   plain sweep (residuals): {1e3 * t_plain:.2f} ms ({1e9 * t_plain / steps:.0f} ns a step)")
    for n in counts:
        sim = RecordSimulator(model, record, config.horizon.dt, keys[:n])
        sim.run(model, z0, True)
        t_sens = cpu_time(lambda: sim.run(model, z0, True), repeat)
        print(f"   {n:2d} columns: sensitivity sweep {1e3 * t_sens:6.2f} ms = {t_sens / t_plain:4.2f} plain sweeps; "
              f"finite differences: residual + Jacobian = {n + 1:2d} plain sweeps; "
              f"(n + 1) plain / sensitivity = {(n + 1) * t_plain / t_sens:.2f}x")


def timed_fits(start, record, parameters, fits: int, **kwargs) -> dict:
    """The same fit with the exact Jacobian and with finite differences, ``fits`` times each in turn:
    the results with the median wall and CPU times."""
    runs, times = {}, {"exact": [], "2-point": []}
    for _ in range(fits):
        for jac in times:
            wall, cpu = time.perf_counter(), time.process_time()
            runs[jac] = identify(start, record, parameters, jacobian=jac, **kwargs)
            times[jac].append((time.perf_counter() - wall, time.process_time() - cpu))
    for jac, r in runs.items():
        r.time_s, r.cpu_s = np.median(times[jac], axis=0)
    return runs


def speed_lines(runs, indent: str) -> None:
    """Counts, times and ratios of :func:`timed_fits`, and the ratio a free exact Jacobian would give."""
    for jac, r in runs.items():
        s = r.starts[0]
        print(f"{indent}{jac:>7}: {r.time_s:6.2f} s wall, {r.cpu_s:6.2f} s CPU; nfev {s['nfev']:3d}, njev "
              f"{s['njev']:3d}; sweeps {r.n_simulations - r.n_sensitivity_simulations:4d} plain + "
              f"{r.n_sensitivity_simulations:3d} with sensitivities; cost {r.cost:.6g}")
    exact, fd = runs["exact"], runs["2-point"]
    diff = max(abs(exact.estimates[k] / fd.estimates[k] - 1) if fd.estimates[k] else abs(exact.estimates[k])
               for k in exact.estimates)
    free = (fd.n_simulations - fd.n_sensitivity_simulations) / exact.starts[0]["nfev"]
    print(f"{indent}finite differences / exact = {fd.time_s / exact.time_s:.2f}x wall, {fd.cpu_s / exact.cpu_s:.2f}x "
          f"CPU; with a Jacobian for free at most {free:.1f}x (plain sweeps of the finite-difference fit per "
          f"evaluation of the exact fit); estimates differ by {diff:.2e}")


def benchmark_system(periods: int, repeat: int, fits: int) -> None:
    truth = benchmark_config().model().parameter_values()
    start = benchmark_config(**{k: truth[k] * f for k, f in BENCHMARK_START.items()})
    parameters = {k: (-10.0, 10.0) if k == "benchmark.delta" else None for k in BENCHMARK_START}
    noisy, clean = benchmark_record(n=8192, periods=periods, seed=0)
    sweep, _ = benchmark_record("sweep", seed=10)  # the benchmark's sine-sweep length, 153,000 samples
    identify(start, benchmark_record(n=64)[1], parameters, max_nfev=2)  # compile outside the clocks
    identify(start, benchmark_record(n=64)[1], parameters, max_nfev=2, jacobian="2-point")
    sweep_costs("benchmark record", start, noisy,
                list(parameters) + list(BENCHMARK_STATES) + ["benchmark.beta", "benchmark.nu"], (1, 3, 6, 9, 11), repeat)
    print(f"== Bouc-Wen benchmark: multisine, {noisy.n} samples at 750 Hz, 20 sub-steps; "
          f"start {', '.join(f'{k.split(chr(46))[1]} x{f}' for k, f in BENCHMARK_START.items())}")
    for label, record, fitted in (("clean", clean, parameters), ("noisy (8e-6 m)", noisy, parameters),
                                  ("noisy, + (y, v, z)0", noisy, parameters | BENCHMARK_STATES)):
        runs = timed_fits(start, record, fitted, fits, validation=sweep)
        print(f"{label:>19}, {len(fitted)} parameters:")
        for jac, r in runs.items():
            print(f"{'':>9}{jac:>7} errors: {errors_line(r, truth)}")
            print(f"{'':>17}validation (sine sweep) RMSE {r.validation['y']['rmse']:.3g} m, fit "
                  f"{r.validation['y']['fit_percent']:.3f} %; estimation RMSE {r.fit['y']['rmse']:.3g} m")
        speed_lines(runs, " " * 9)
        exact = runs["exact"]
        se = "  ".join(f"{k.split('.')[1]} {100 * exact.std_errors[k] / abs(truth[k]):.3g} %"
                       if truth.get(k) else f"{k.split('.')[1]} {exact.std_errors[k]:.3g}" for k in exact.keys)
        print(f"{'':>9}standard errors: {se}")


def quarter_car(fits: int, repeat: int) -> None:
    keys = {"vehicle.k2": None, "vehicle.r2": None, "bouc_wen.alpha": (0.01, 1.0), "bouc_wen.beta": None,
            "bouc_wen.gamma": None}
    off = {"vehicle.k2": 1.3, "vehicle.r2": 0.7, "bouc_wen.alpha": 0.7, "bouc_wen.beta": 1.4, "bouc_wen.gamma": 0.6}
    t = np.arange(0, 10.0 + 1e-9, 0.001)
    signals = ["wheel_acceleration", "body_acceleration", "deflection"]
    for road in (None, "D", "C"):
        base = Config(road=None if road is None else ISO8608Road(road_class=road, speed=20.0, seed=1)) \
            .replace(horizon=Horizon(T=10.0, dt=0.001))
        truth = base.model().parameter_values()
        start = base.with_values({k: truth[k] * f for k, f in off.items()})
        noisy, clean = generate_record(base, t, signals, relative_noise=0.01, seed=5)
        name = "paper's road" if road is None else f"ISO 8608 class {road} at 20 m/s"
        print(f"== quarter-car, 10 s at 1 kHz, noise 1 % RMS, {name}: max |deflection| "
              f"{np.abs(clean.signals['deflection']).max():.3f} m")
        runs = timed_fits(start, noisy, keys, fits)
        r = runs["exact"]
        for k in r.keys:
            print(f"   {k:16s} {r.estimates[k]:12.6g}  error {100 * (r.estimates[k] / truth[k] - 1):+8.4f} %  "
                  f"std error {100 * r.std_errors[k] / truth[k]:7.3f} %")
        strong = [f"{r.keys[a].split('.')[1]}/{r.keys[b].split('.')[1]} {r.correlation[a, b]:+.3f}"
                  for a in range(len(r.keys)) for b in range(a + 1, len(r.keys)) if abs(r.correlation[a, b]) > 0.8]
        print(f"   correlations beyond 0.8: {', '.join(strong) or 'none'}; warnings: {r.warnings or 'none'}")
        speed_lines(runs, "   ")
        if road == "D":
            more = keys | {"vehicle.k1": None, "vehicle.r1": None, "bouc_wen.p": None}
            states = {f"initial_state.{s}": (-1.0, 1.0) for s in base.model().state_names}
            sweep_costs("quarter-car record", base, noisy, list(more | states), (5, 8, 13), repeat)
            for label, fitted in (("8 parameters", more), ("8 parameters and the 5 initial states", more | states)):
                print(f"   -- {label} (k1 x1.1, r1 x0.9, p x1.05 besides the five above):")
                runs = timed_fits(start.with_values({"vehicle.k1": 1.1 * truth["vehicle.k1"],
                                                     "vehicle.r1": 0.9 * truth["vehicle.r1"],
                                                     "bouc_wen.p": 1.05 * truth["bouc_wen.p"]}), noisy, fitted,
                                  fits)
                print(f"      exact errors: {errors_line(runs['exact'], truth)}")
                print(f"      warnings: {runs['exact'].warnings or 'none'}")
                speed_lines(runs, "      ")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--periods", type=int, default=1, help="multisine periods of the benchmark record")
    parser.add_argument("--repeat", type=int, default=7, help="repetitions of each timed sweep (median)")
    parser.add_argument("--fits", type=int, default=3, help="repetitions of each timed fit (median)")
    parser.add_argument("--skip-quarter-car", action="store_true")
    args = parser.parse_args()
    benchmark_system(args.periods, args.repeat, args.fits)
    if not args.skip_quarter_car:
        quarter_car(args.fits, args.repeat)


if __name__ == "__main__":
    main()
