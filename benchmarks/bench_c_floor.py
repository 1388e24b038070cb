"""ridecontrol's Riccati sweep and real-time iteration against a plain C floor of the same sweep and rollout.

Usage::

    python benchmarks/bench_c_floor.py [--horizons 100,200,500] [--T 1] [--rounds 50]

The floor (``c_floor/riccati_rollout.c``) is one backward time-varying Riccati sweep of the
Gauss-Newton LQ step (the problem of ``ridecontrol.kernels.riccati_sweep``: the cost
``1/2 z_N' P z_N + dt sum 1/2 (z' Qz z + u' Qu u)`` around a trajectory, feedforward ``kff``
and gain ``K`` per stage) and the linear rollout of its solution ``dz_{k+1} = A dz + B du``,
with nx = 5, nu = 1 as compile-time constants (and the same source at run-time sizes). It is
compiled here with ``gcc -O3 -march=native`` (``$CC`` if set) into a temporary folder and called
through ctypes; without a compiler the script says so and times ridecontrol alone.

The data, for each window of N = 100, 200, 500 samples of 1 ms on the paper's quarter-car:
the window ``bench_mpc.py`` starts from (the LQR rollout of its first window), its RK4 step
Jacobians from ``step_jacobians`` as ``mpc`` forms them, and ``mpc``'s terminal weight ``P``.
The C result is checked against ridecontrol's sweep as ``mpc`` runs it (``sized_riccati_sweep_boxed``) on
the same data first (to 1e-10 relative).
Timed, in rounds that alternate so that all see the same load, each call on its own inside
compiled code (the C loop, or a small ``@njit`` loop: no call overhead counted), with the clocks
``mpc_closed_loop`` times its samples with (``CLOCK_MONOTONIC`` and ``CLOCK_THREAD_CPUTIME_ID``,
``time.thread_time``'s clock), so that all medians are per call, as the RTI's are per sample:

- the C floor: sweep + rollout;
- ridecontrol's compiled sweep (``riccati_sweep_boxed`` unbounded, compiled for nx = 5, nu = 1 as ``mpc`` runs it)
  + the same linear rollout compiled by numba; and the sweep with ``|u| <= 3 kN`` (its
  box-QP per stage) against the same, unboxed, floor;
- the rest of ridecontrol's real-time iteration: the closed-loop RK4 rollout storing its
  stages and the step Jacobians along it;
- ridecontrol's whole real-time iteration per sample, as ``bench_mpc.py`` measures it: its
  closed loop of ``--T`` seconds, the median of the per-sample solve times.

Times per call in microseconds, medians, wall and thread CPU time (which leaves out the time
the thread was not running on the shared cores); the load average is printed at the start and
the end. The nonlinear (RK4) rollout and the step Jacobians are not in the C floor: ridecontrol's
are timed beside it.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

import numpy as np

from bench_mpc import U_MAX, case, first_guess, run_ridecontrol  # this folder is on the path of a script
from ridecontrol import kernels
from ridecontrol.kernels.jit import njit
from ridecontrol.kernels.mpc import monotonic_ns, thread_cpu_ns
from ridecontrol.kernels.riccati import sized_riccati_sweep_boxed, sized_step_jacobians
from ridecontrol.kernels.rk4 import rk4_sweep
from ridecontrol.kernels.types import JAC_SIGNATURE, RHS_SIGNATURE, addressed  # the handles mpc's kernels get

SOURCE = pathlib.Path(__file__).resolve().parent / "c_floor" / "riccati_rollout.c"
# calls of each kernel per round; the rounds alternate the kernels, so that all see the same load
CALLS_PER_ROUND = 10


def load_floor(folder: str):
    """The compiled floor's ``rc_floor_5x1`` and ``rc_floor`` by ctypes, or the reason there is none."""
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None, "no C compiler found (gcc, cc or $CC)"
    library = os.path.join(folder, "riccati_rollout.so")
    command = [cc, "-O3", "-march=native", "-shared", "-fPIC", "-o", library, str(SOURCE), "-lm"]
    try:
        done = subprocess.run(command, capture_output=True, text=True)
    except OSError as error:
        return None, f"{cc} cannot run ({error})"
    if done.returncode != 0:
        return None, f"{' '.join(command)} failed: {done.stderr.strip()}"
    lib = ctypes.CDLL(library)
    array = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    i, d = ctypes.c_int, ctypes.c_double
    tail = [array, array, array, array, d, array, array, array, d, array, array, array, array, array, array, i, array,
            array]
    lib.rc_floor_5x1.argtypes = [i] + tail
    lib.rc_floor.argtypes = [i, i, i] + tail
    lib.rc_floor_5x1.restype = lib.rc_floor.restype = i
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return lib, f"{' '.join(command[:5])}: {version}"


@njit(nogil=True)
def linear_rollout(A, B, kff, K, dz0, dZ, dU):
    """The LQ solution rolled out: ``du_k = kff_k + K_k dz_k``, ``dz_{k+1} = A_k dz_k + B_k du_k`` (the C floor's)."""
    n, nu = kff.shape
    nz = dz0.shape[0]
    for i in range(nz):
        dZ[0, i] = dz0[i]
    for k in range(n):
        for i in range(nu):
            acc = kff[k, i]
            for j in range(nz):
                acc += K[k, i, j] * dZ[k, j]
            dU[k, i] = acc
        for i in range(nz):
            acc = 0.0
            for j in range(nz):
                acc += A[k, i, j] * dZ[k, j]
            for j in range(nu):
                acc += B[k, i, j] * dU[k, j]
            dZ[k + 1, i] = acc


# Each loop below repeats its work ``reps`` times inside compiled code (no dispatch counted) and
# times every repetition as mpc_closed_loop times a sample: wall and thread CPU [s] into ``wall, cpu``.


@njit(nogil=True)
def sweep_rollout(riccati_sweep_boxed, A, B, Z, U, dt, P, Qz, Qu, lower, upper, dz0, kff, K, expected, dZ, dU, reps,
                  wall, cpu):
    """ridecontrol's sweep (compiled for the model's sizes, as mpc runs it) and the linear rollout."""
    ok = True
    for r in range(reps):
        w0, c0 = monotonic_ns(), thread_cpu_ns()
        ok = riccati_sweep_boxed(A, B, Z, U, dt, P, Qz, Qu, 0.0, lower, upper, kff, K, expected)
        linear_rollout(A, B, kff, K, dz0, dZ, dU)
        wall[r] = 1e-9 * (monotonic_ns() - w0)
        cpu[r] = 1e-9 * (thread_cpu_ns() - c0)
    return ok


@njit(nogil=True)
def linearise(step_jacobians, rhs, jac, z0, Uff, K, Zref, u_box, W, p, dt, Z, U, Y, A, B, reps, wall, cpu):
    """The rest of a real-time iteration: the closed-loop RK4 rollout of the plan and its step Jacobians."""
    no_rates = np.empty((0, z0.shape[0]))
    for r in range(reps):
        w0, c0 = monotonic_ns(), thread_cpu_ns()
        rk4_sweep(rhs, z0, Uff, K, Zref, u_box, W, p, dt, 1, Z, U, Y, no_rates)
        step_jacobians(jac, Z, Y, U, W, p, dt, A, B)
        wall[r] = 1e-9 * (monotonic_ns() - w0)
        cpu[r] = 1e-9 * (thread_cpu_ns() - c0)


def window(N: int, T: float):
    """The first window of ``bench_mpc.py``'s problem: its trajectory, stages, step Jacobians and weights."""
    problem, policy = case(N, False, T)
    model = problem.model
    nz, nu = model.n_states, model.n_inputs
    Z, U = first_guess(policy, problem)
    W = policy.Wc[:2 * N + 1]
    Y, A, B = np.empty((N, 3, nz)), np.empty((N, nz, nz)), np.empty((N, nz, nu))
    kernels.rk4_sweep(model.rhs, Z[0], U.copy(), np.empty((0, nu, nz)), np.empty((0, nz)), policy.u_box, W, model.p,
                      policy.Ts, 1, Z, U, Y, np.empty((0, nz)))
    kernels.step_jacobians(model.jac, Z, Y, U, W, model.p, policy.Ts, A, B)
    # any state error from the plan's start, so that the rollout exercises the gains too
    dz0 = 0.1 * np.asarray(problem.z0, dtype=float)
    return dict(problem=problem, policy=policy, Z=Z, U=U, Y=Y, W=W, A=A, B=B, dz0=dz0)


def outputs(N: int, nz: int, nu: int):
    """Empty ``kff, K, expected, dZ, dU``."""
    return np.empty((N, nu)), np.empty((N, nu, nz)), np.empty(2), np.empty((N + 1, nz)), np.empty((N, nu))


def relative_gap(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--horizons", default="100,200,500", help="window lengths N, comma-separated")
    parser.add_argument("--T", type=float, default=1.0,
                        help="length of the closed loop for the full RTI [s] (default 1)")
    parser.add_argument("--rounds", type=int, default=50,
                        help=f"rounds of {CALLS_PER_ROUND} timed calls of each kernel (default 50)")
    args = parser.parse_args(argv)
    horizons = [int(n) for n in args.horizons.split(",")]
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    folder = tempfile.mkdtemp(prefix="bench_c_floor_")
    try:
        lib, about = load_floor(folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)  # the loaded library stays mapped
    print(f"C floor: {about}" if lib else f"C floor: {about}; timing ridecontrol alone")
    rows = []
    for N in horizons:
        d = window(N, args.T)
        problem, policy, A, B, Z, U, dz0 = (d[k] for k in ("problem", "policy", "A", "B", "Z", "U", "dz0"))
        nz, nu = Z.shape[1], U.shape[1]
        Ts, P, Qz, Qu = policy.Ts, policy.P, problem.Qz, problem.Qu
        none = np.empty((0, nu))
        box = (np.full((1, nu), -U_MAX), np.full((1, nu), U_MAX))
        rc, rc_box, c = outputs(N, nz, nu), outputs(N, nz, nu), outputs(N, nz, nu)
        reps = CALLS_PER_ROUND
        wall, cpu = np.empty(reps), np.empty(reps)
        sized_sweep, jacobians = sized_riccati_sweep_boxed(nz, nu), sized_step_jacobians(nz, nu, d["W"].shape[1])
        work = {
            "rc": lambda r: sweep_rollout(sized_sweep, A, B, Z, U, Ts, P, Qz, Qu, none, none, dz0, *rc, r, wall, cpu),
            "rc_box": lambda r: sweep_rollout(sized_sweep, A, B, Z, U, Ts, P, Qz, Qu, *box, dz0, *rc_box, r, wall, cpu),
        }
        # the rest of the iteration replays the plan: u = U - K (z - Z) from Z[0] (mpc's sign)
        lin = (Z.copy(), U.copy(), np.empty_like(d["Y"]), np.empty_like(A), np.empty_like(B))
        rhs, jac = addressed(problem.model.rhs, RHS_SIGNATURE), addressed(problem.model.jac, JAC_SIGNATURE)
        work["rest"] = lambda r: linearise(jacobians, rhs, jac, Z[0].copy(), U, -rc[1], Z[:N], policy.u_box, d["W"],
                                           problem.model.p, Ts, *lin, r, wall, cpu)
        for f in work.values():
            f(1)  # compile / warm up
        if not work["rc"](1):
            raise SystemExit(f"N = {N}: ridecontrol's sweep failed")
        if lib:
            generic = outputs(N, nz, nu)
            work["c"] = lambda r: lib.rc_floor_5x1(N, A, B, Z, U, Ts, P, Qz, Qu, 0.0, dz0, *c, r, wall, cpu)
            work["c_generic"] = lambda r: lib.rc_floor(N, nz, nu, A, B, Z, U, Ts, P, Qz, Qu, 0.0, dz0, *generic, r,
                                                       wall, cpu)
            for status in (work["c"](1), work["c_generic"](1)):
                if status != 0:
                    raise SystemExit(f"N = {N}: the C floor failed ({status})")
            gaps = [max(relative_gap(x, y) for x, y in zip(out, rc)) for out in (c, generic)]
            # kff, K, expected against riccati_sweep; dz, du against the same rollout compiled by numba
            print(f"N = {N}: C against ridecontrol (kff, K, expected, dz, du), max relative difference "
                  f"{gaps[0]:.1e} (5x1), {gaps[1]:.1e} (generic)")
            if max(gaps) > 1e-10:
                raise SystemExit("the C floor and ridecontrol disagree")
        walls, cpus = {k: [] for k in work}, {k: [] for k in work}
        for _ in range(args.rounds):
            for key, f in work.items():
                f(reps)
                walls[key].extend(wall)
                cpus[key].extend(cpu)
        med = {k: (1e6 * np.median(walls[k]), 1e6 * np.median(cpus[k])) for k in work}
        rti = run_ridecontrol(problem, policy)
        rti_box = run_ridecontrol(*case(N, True, args.T))
        med["rti"] = (1e6 * np.median(rti["times"]), 1e6 * np.median(rti["cpu_times"]))
        med["rti_box"] = (1e6 * np.median(rti_box["times"]), 1e6 * np.median(rti_box["cpu_times"]))
        rows.append((N, med, len(rti["times"])))
    print(f"\nmedians per call [us], wall (thread CPU), of {args.rounds * CALLS_PER_ROUND} calls each; "
          f"full RTI: median over the {rows[0][2]} samples of a {args.T:g} s closed loop")

    def cell(m, key):
        return f"{m[key][0]:8.1f} ({m[key][1]:7.1f})" if key in m else f"{'-':>8} {'':9}"

    def ratio(m, key):
        return f"{m[key][0] / m['c'][0]:6.2f} ({m[key][1] / m['c'][1]:5.2f})" if "c" in m else f"{'-':>6} {'':7}"

    header = ("C floor", "rc sweep+roll", "rc RTI", "sweep+roll / C", "RTI / C", "C generic", "rc roll+Jac")
    print(f"{'N':>4} {'|u| <=':>7} " + " ".join(f"{h:>18}" for h in header[:3]) + " "
          + " ".join(f"{h:>14}" for h in header[3:5]) + " " + " ".join(f"{h:>18}" for h in header[5:]))
    for N, m, _ in rows:
        for bound, sweep, rti in (("-", "rc", "rti"), (f"{U_MAX:g}", "rc_box", "rti_box")):
            print(f"{N:>4} {bound:>7} {cell(m, 'c')} {cell(m, sweep)} {cell(m, rti)} {ratio(m, sweep)} "
                  f"{ratio(m, rti)}" + (f" {cell(m, 'c_generic')} {cell(m, 'rest')}" if sweep == "rc" else ""))
    print("C floor: nx = 5, nu = 1 at compile time, unboxed in both rows; |u| <= 3000: ridecontrol's sweep with its "
          "box-QP per stage and its RTI with the force limit;\nC generic: the same C with the sizes at run time; "
          "rc roll+Jac: the rest of the RTI (closed-loop RK4 rollout and step Jacobians), unbounded")
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
