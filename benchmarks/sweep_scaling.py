"""Cases per second of a sweep with 1 and 2 local workers, and the parallel efficiency.

    python benchmarks/sweep_scaling.py [SWEEP.toml] [--repeats 3] [--workers 1 2]

Runs ``ridecontrol sweep`` (a fresh LocalCluster each time) alternating the worker counts,
and reads the rate from each run's summary.json: cases / time from the first submission to
the last result (cluster start-up excluded, reported separately as total wall time). The
1-minute load average before each run is printed: on a shared machine it explains outliers.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep.toml"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("sweep", nargs="?", default=str(EXAMPLE))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    rates = {w: [] for w in args.workers}
    print(f"{'workers':>7} {'cases':>5} {'sweep [s]':>9} {'cases/s':>8} {'total [s]':>9} {'load 1 min':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for w in args.workers:
                out = Path(tmp) / f"w{w}-{r}"
                load = os.getloadavg()[0]
                started = time.perf_counter()
                subprocess.run([sys.executable, "-m", "ridecontrol.cli", "sweep", args.sweep, "--out", str(out),
                                "--workers", str(w), "--quiet"], check=True, capture_output=True)
                total = time.perf_counter() - started
                s = json.loads((out / "summary.json").read_text())
                rates[w].append(s["cases_per_second"])
                print(f"{w:>7} {s['computed']:>5} {s['elapsed_s']:>9.2f} {s['cases_per_second']:>8.2f} "
                      f"{total:>9.2f} {load:>10.2f}", flush=True)
    base = statistics.median(rates[args.workers[0]])
    print()
    for w in args.workers:
        med = statistics.median(rates[w])
        eff = med / (base * w / args.workers[0])
        print(f"{w} workers: median {med:.2f} cases/s, speed-up {med / base:.2f}, parallel efficiency {eff:.0%}")


if __name__ == "__main__":
    main()
