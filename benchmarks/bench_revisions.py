"""This tree against an earlier revision of ridecontrol, in one run: is any hot path slower?

Usage::

    python benchmarks/bench_revisions.py [--base REV] [--rounds 5]

Checks ``REV`` (default ``HEAD~1``) out into a temporary git worktree, then times the same
workloads in fresh processes of each tree, alternating base and this tree round by round so
that both see the same load: one forward sweep and one adjoint gradient of the paper's
problem (5000 steps), the paper's ``gn`` solve, the solve with ``|u| <= 3 kN``, 200
samples of ``mpc`` with 0.5 s of preview, and the identification sweeps of the Bouc-Wen
benchmark's multisine record (8192 samples, 20 RK4 steps each): plain, and with the
sensitivities of six parameters. Each process reports the median thread CPU time and
wall time of its repetitions; the table gives the medians over rounds and the ratio
this / base (> 1: this tree is slower). The first round of each tree also compiles its
kernels and is not counted. The load average is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

# One process: every workload, its median thread CPU and wall time over `repeat` calls, as JSON.
WORKLOADS = r"""
import json, sys, time
import numpy as np
from ridecontrol.config import Config, load_config
from ridecontrol.params import Horizon

def timed(fn, repeat):
    cpu, wall = [], []
    for _ in range(repeat):
        c0, w0 = time.thread_time(), time.perf_counter()
        fn()
        cpu.append(time.thread_time() - c0); wall.append(time.perf_counter() - w0)
    return float(np.median(cpu)), float(np.median(wall))

examples = sys.argv[1]
problem = Config().problem()
u = np.random.default_rng(2).normal(0.0, 300.0, problem.control_shape)
bounded = load_config(f"{examples}/paper_3kN.toml").problem()
config = Config()
from ridecontrol.controllers import build_controllers
short = config.problem(horizon=Horizon(T=0.2))
mpc = build_controllers(config.sections["controllers"], names=["mpc"])[0]
policy = mpc.design(short)
from ridecontrol.identification import benchmark_config, benchmark_record
from ridecontrol.identification.simulator import RecordSimulator
record_config = benchmark_config()
record_model = record_config.model()
record = benchmark_record(n=8192, seed=0)[0]
record_z0 = np.array(record_config.initial_state, dtype=float)
plain = RecordSimulator(record_model, record, record_config.horizon.dt)
fitted = ("benchmark.mL", "benchmark.cL", "benchmark.kL", "benchmark.alpha", "benchmark.gamma", "benchmark.delta")
sensitivities = RecordSimulator(record_model, record, record_config.horizon.dt, fitted)
results = {
    "forward sweep (5000 steps)": timed(lambda: problem.simulate(u), 20),
    "adjoint gradient (5000 steps)": timed(lambda: problem.cost_and_gradient(u), 20),
    "gn solve, paper": timed(lambda: problem.solve(), 3),
    "gn solve, |u| <= 3 kN": timed(lambda: bounded.solve(), 3),
    "mpc, 200 samples, 0.5 s preview": timed(lambda: policy.run(short), 3),
    "record sweep (163820 steps)": timed(lambda: plain.run(record_model, record_z0, False), 5),
    "sensitivity sweep, 6 columns": timed(lambda: sensitivities.run(record_model, record_z0, True), 5),
}
print(json.dumps(results))
"""


def _run(tree: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    env.update(PYTHONPATH=str(tree / "src"), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", WORKLOADS, str(tree / "examples")], capture_output=True,
                          text=True, env=env, cwd=tempfile.gettempdir())
    if done.returncode != 0:
        raise SystemExit(f"{tree}: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", default="HEAD~1", help="revision to compare with (default HEAD~1)")
    parser.add_argument("--rounds", type=int, default=5, help="timed rounds per tree (default 5)")
    args = parser.parse_args(argv)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base), args.base], check=True)
        try:
            trees = {"base": base, "this": ROOT}
            for tree in trees.values():  # compile each tree's kernels into its own cache
                _run(tree)
            runs = {name: [] for name in trees}
            for _ in range(args.rounds):
                for name, tree in trees.items():
                    runs[name].append(_run(tree))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)
    print(f"base {args.base} against this tree, medians over {args.rounds} rounds (thread CPU | wall) [ms]")
    print(f"{'workload':34s} {'base cpu':>9s} {'this cpu':>9s} {'ratio':>6s}   {'base wall':>9s} {'this wall':>9s} {'ratio':>6s}")
    for key in runs["base"][0]:
        b = np.median([r[key] for r in runs["base"]], axis=0) * 1e3
        t = np.median([r[key] for r in runs["this"]], axis=0) * 1e3
        print(f"{key:34s} {b[0]:9.3f} {t[0]:9.3f} {t[0] / b[0]:6.3f}   {b[1]:9.3f} {t[1]:9.3f} {t[1] / b[1]:6.3f}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
