"""Identification on the exact RK4 sensitivities against scipy's finite differences, in one run.

Usage::

    python benchmarks/bench_identify.py [--periods 1] [--skip-quarter-car]

1. The Bouc-Wen benchmark system (Noel and Schoukens): a generated multisine record of one
   period (8192 samples at 750 Hz, 20 RK4 sub-steps a sample), clean and with the benchmark's
   output noise (8e-6 m); ``mL, cL, kL, alpha, gamma, delta`` fitted from starts 40-50 % off
   (``beta`` known: with ``nu = 1`` only ``beta gamma`` and ``beta delta`` are identifiable).
   The same ``scipy.optimize.least_squares`` fit (trust-region reflective, same tolerances)
   runs with the exact Jacobian and with ``jac="2-point"``; the script prints both
   estimates, their errors, the wall times and the speed ratio. The fitted model is
   validated on a generated sine sweep.
2. The quarter-car: ``k2, r2, alpha, beta, gamma`` from a 10 s record of wheel and body
   acceleration and suspension deflection, 1 kHz, noise 1 % of each signal's RMS, on the
   paper's road, an ISO 8608 class D and a class C road at 20 m/s; estimates, standard
   errors and the correlations that exceed 0.8.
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
from ridecontrol.params import Horizon  # noqa: E402
from ridecontrol.roads import ISO8608Road  # noqa: E402

BENCHMARK_START = {"benchmark.mL": 1.5, "benchmark.cL": 0.5, "benchmark.kL": 1.4, "benchmark.alpha": 0.6,
                   "benchmark.gamma": 1.5, "benchmark.delta": 0.5}


def errors_line(result, truth) -> str:
    return "  ".join(f"{k.split('.')[1]} {100 * (v / truth[k] - 1):+.4f} %" for k, v in result.estimates.items())


def benchmark_system(periods: int) -> None:
    truth = benchmark_config().model().parameter_values()
    start = benchmark_config(**{k: truth[k] * f for k, f in BENCHMARK_START.items()})
    parameters = {k: (-10.0, 10.0) if k == "benchmark.delta" else None for k in BENCHMARK_START}
    noisy, clean = benchmark_record(n=8192, periods=periods, seed=0)
    sweep, _ = benchmark_record("sweep", n=8192, seed=10)
    identify(start, benchmark_record(n=64)[1], parameters, max_nfev=2)  # compile outside the clocks
    print(f"== Bouc-Wen benchmark: multisine, {noisy.n} samples at 750 Hz, 20 sub-steps; "
          f"start {', '.join(f'{k.split(chr(46))[1]} x{f}' for k, f in BENCHMARK_START.items())}")
    for label, record in (("clean", clean), ("noisy (8e-6 m)", noisy)):
        runs = {}
        for jac in ("exact", "2-point"):
            clock = time.perf_counter()
            runs[jac] = identify(start, record, parameters, jacobian=jac, validation=sweep)
            runs[jac].time_s = time.perf_counter() - clock
        for jac, r in runs.items():
            print(f"{label:>15} {jac:>7}: {r.time_s:7.2f} s, {r.starts[0]['nfev']:3d} evaluations, "
                  f"{r.n_simulations:4d} simulations, cost {r.cost:.6g}")
            print(f"{'':>25}errors: {errors_line(r, truth)}")
            print(f"{'':>25}validation (sine sweep) RMSE {r.validation['y']['rmse']:.3g} m, fit "
                  f"{r.validation['y']['fit_percent']:.3f} %; estimation RMSE {r.fit['y']['rmse']:.3g} m")
        exact, fd = runs["exact"], runs["2-point"]
        diff = max(abs(exact.estimates[k] / fd.estimates[k] - 1) for k in exact.estimates)
        print(f"{label:>15}: finite differences / exact = {fd.time_s / exact.time_s:.2f}x wall time; "
              f"largest relative difference of the estimates {diff:.2e}")
        se = "  ".join(f"{k.split('.')[1]} {100 * exact.std_errors[k] / abs(truth[k]):.3g} %" for k in exact.keys)
        print(f"{'':>17}standard errors: {se}")


def quarter_car() -> None:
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
        runs = {}
        for jac in ("exact", "2-point"):
            clock = time.perf_counter()
            runs[jac] = identify(start, noisy, keys, jacobian=jac)
            runs[jac].time_s = time.perf_counter() - clock
        r = runs["exact"]
        for k in r.keys:
            print(f"   {k:16s} {r.estimates[k]:12.6g}  error {100 * (r.estimates[k] / truth[k] - 1):+8.4f} %  "
                  f"std error {100 * r.std_errors[k] / truth[k]:7.3f} %")
        strong = [f"{r.keys[a].split('.')[1]}/{r.keys[b].split('.')[1]} {r.correlation[a, b]:+.3f}"
                  for a in range(len(r.keys)) for b in range(a + 1, len(r.keys)) if abs(r.correlation[a, b]) > 0.8]
        print(f"   correlations beyond 0.8: {', '.join(strong) or 'none'}; warnings: {r.warnings or 'none'}")
        fd = runs["2-point"]
        diff = max(abs(r.estimates[k] / fd.estimates[k] - 1) for k in r.estimates)
        print(f"   exact {r.time_s:.2f} s ({r.starts[0]['nfev']} evaluations), finite differences {fd.time_s:.2f} s "
              f"({fd.starts[0]['nfev']}): ratio {fd.time_s / r.time_s:.2f}x; estimates differ by {diff:.2e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--periods", type=int, default=1, help="multisine periods of the benchmark record")
    parser.add_argument("--skip-quarter-car", action="store_true")
    args = parser.parse_args()
    benchmark_system(args.periods)
    if not args.skip_quarter_car:
        quarter_car()


if __name__ == "__main__":
    main()
