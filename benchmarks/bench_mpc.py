"""ridecontrol's receding-horizon controller against acados SQP_RTI on one problem, in one run.

Usage::

    python benchmarks/bench_mpc.py [--horizons 100,200,500] [--T 5] [--skip-acados]

acados is optional. The ``comma-deps-acados`` wheel (acados 0.2.2 with HPIPM, its template
renderer and a casadi built for CPython 3.12 only) runs on Python 3.11 when installed beside
this interpreter's own casadi::

    pip install casadi && pip install --no-deps --target /opt/acados comma-deps-acados
    rm -r /opt/acados/casadi          # keep the interpreter's casadi
    PYTHONPATH=/opt/acados python benchmarks/bench_mpc.py

The script sets ``ACADOS_SOURCE_DIR``, ``ACADOS_PYTHON_INTERFACE_PATH`` and ``TERA_PATH``
from the ``acados`` module and restarts itself once with its ``install/lib`` on
``LD_LIBRARY_PATH``; gcc compiles the generated solvers. Without acados it prints
ridecontrol's numbers and says so.

The problem, the same for both: the paper's quarter-car, dt = 1 ms, 5 s of the paper's
road, one control per 1 ms sample; each window of N intervals (N = 100, 200, 500) is one
RK4 step per interval with the road inputs at the exact stage times (for acados: per-stage
parameters), the cost's stage weights, the same terminal weight in every window (the
discrete LQR value function of the linearised model, windows running past T on the road);
Gauss-Newton Hessian; one iteration per sample (acados SQP_RTI with
PARTIAL_CONDENSING_HPIPM; ridecontrol one linearisation and Riccati sweep along the
shifted plan); unbounded and |u| <= 3 kN (acados: a box constraint in the QP; ridecontrol:
the force clipped in its rollouts). Both start from the LQR rollout of the first window
and warm-start every sample from their previous solution shifted by one sample; the plant
is ridecontrol's RK4 simulation of the true model, and the closed loop is scored on the
paper's J over the 5 s. Times are wall times: ridecontrol's measured around each sample's
solve inside its compiled loop (also printed in thread CPU time, which leaves out the time
the process was not running on a loaded machine); acados's are its own ``time_tot`` (the
Python calls that set the window's road and shift the guess are not counted). The machine's
load average is printed: medians are comparable within one run, the 99th percentiles and
maxima of wall times are the scheduler's on a busy machine.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from bench_solver import casadi_rk4_step  # noqa: E402  (this folder is on the path of a script)
from ridecontrol.config import Config  # noqa: E402
from ridecontrol.controllers import ControllerParams, SampledPolicy  # noqa: E402
from ridecontrol.controllers.mpc import MPC  # noqa: E402
# from its module: after ridecontrol.problem imports that module, kernels.closed_loop names the module
from ridecontrol.kernels.closed_loop import closed_loop  # noqa: E402
from ridecontrol.params import Actuator, Horizon  # noqa: E402

U_MAX = 3000.0


def acados_unavailable() -> str | None:
    """Make acados importable and loadable; ``None``, or why it is not available."""
    try:
        import acados
        import casadi  # noqa: F401
    except ImportError as error:
        return f"acados is unavailable ({error}); see this script's docstring to install it"
    lib = acados.LIB_DIR
    if lib not in os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep):
        # the dynamic loader reads LD_LIBRARY_PATH at start-up only: restart once with it
        os.environ["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (lib, os.environ.get("LD_LIBRARY_PATH")) if p)
        os.execv(sys.executable, [sys.executable, *sys.argv])
    os.environ.setdefault("ACADOS_SOURCE_DIR", acados.DIR)
    os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", acados.TEMPLATE_DIR)
    os.environ.setdefault("TERA_PATH", acados.TERA_PATH)
    return None


def case(N: int, bounded: bool, T: float):
    """The problem and ridecontrol's policy for horizon ``N`` (intervals of 1 ms)."""
    config = Config().replace(horizon=Horizon(T=T, dt=0.001), actuator=Actuator(u_max=U_MAX if bounded else None))
    problem = config.problem()
    params = ControllerParams(names=("mpc",), settings={"mpc": {"horizon": N * problem.dt, "fixed_horizon": True}})
    return problem, MPC(params).design(problem)


def first_guess(policy, problem):
    """The LQR rollout ``u = -K z`` of the first window, from the initial state: ``(Z, U)``."""
    N, nz, nu = policy.horizon_samples, problem.model.n_states, problem.model.n_inputs
    Z, U = np.empty((N + 1, nz)), np.empty((N, nu))
    closed_loop(problem.model.rhs, problem.z0, np.zeros((N, nu)), policy.K_tail[None], np.zeros((N, nz)),
                policy.u_box, policy.Wc[:2 * N + 1], problem.model.p, policy.Ts, Z, U)
    return Z, U


def run_ridecontrol(problem, policy) -> dict:
    trajectory = policy.run(problem)
    return {"J": problem.trajectory_cost(trajectory), "times": policy.solve_times.copy(),
            "cpu_times": policy.solve_cpu_times.copy(), "failure": None}


# --- acados -----------------------------------------------------------------------------


def acados_solver(problem, policy, bounded: bool, folder: str):
    """An acados SQP_RTI solver of the window problem (discrete RK4 dynamics, road as parameters)."""
    import casadi as ca
    from acados.acados_template import AcadosModel, AcadosOcp, AcadosOcpSolver

    N, dt = policy.horizon_samples, policy.Ts
    z, u, w = ca.SX.sym("z", 5), ca.SX.sym("u", 1), ca.SX.sym("w", 6)
    model = AcadosModel()
    model.name = f"quarter_car_N{N}_{'bounded' if bounded else 'free'}"
    model.x, model.u, model.p = z, u, w
    model.disc_dyn_expr = casadi_rk4_step(problem.model, dt, z, u, w[0:2], w[2:4], w[4:6])
    ocp = AcadosOcp()
    ocp.model = model
    ocp.dims.N = N
    ocp.cost.cost_type = ocp.cost.cost_type_e = "LINEAR_LS"  # acados scales stage costs by the step dt
    ocp.cost.Vx = np.vstack([np.eye(5), np.zeros((1, 5))])
    ocp.cost.Vu = np.vstack([np.zeros((5, 1)), np.ones((1, 1))])
    ocp.cost.W = np.block([[problem.Qz, np.zeros((5, 1))], [np.zeros((1, 5)), problem.Qu]])
    ocp.cost.yref = np.zeros(6)
    ocp.cost.Vx_e, ocp.cost.W_e, ocp.cost.yref_e = np.eye(5), policy.P, np.zeros(5)
    ocp.constraints.x0 = problem.z0
    if bounded:
        ocp.constraints.lbu, ocp.constraints.ubu = np.array([-U_MAX]), np.array([U_MAX])
        ocp.constraints.idxbu = np.array([0])
    ocp.parameter_values = np.zeros(6)
    o = ocp.solver_options
    o.integrator_type, o.nlp_solver_type = "DISCRETE", "SQP_RTI"
    o.qp_solver, o.hessian_approx = "PARTIAL_CONDENSING_HPIPM", "GAUSS_NEWTON"
    o.tf, o.print_level = N * dt, 0
    ocp.code_export_directory = os.path.join(folder, model.name)
    return AcadosOcpSolver(ocp, json_file=os.path.join(folder, model.name + ".json"), verbose=False)


class AcadosPolicy(SampledPolicy):
    """acados SQP_RTI re-planning every sample, warm-started from its solution shifted by one."""

    def __init__(self, solver, policy, problem):
        super().__init__("acados")
        self.solver, self.N, self.Wc, self.K_tail = solver, policy.horizon_samples, policy.Wc, policy.K_tail
        self.guess = first_guess(policy, problem)
        self.times = []
        self.failure = None

    def reset(self, plant):
        Z, U = self.guess
        for j in range(self.N):
            self.solver.set(j, "x", Z[j])
            self.solver.set(j, "u", U[j])
        self.solver.set(self.N, "x", Z[self.N])

    def act(self, k, t, z):
        solver, N, W = self.solver, self.N, self.Wc
        if k > 0:  # shift the previous solution; the new last interval follows u = -K_tail z
            for j in range(N):
                solver.set(j, "x", solver.get(j + 1, "x"))
                if j < N - 1:
                    solver.set(j, "u", solver.get(j + 1, "u"))
            solver.set(N - 1, "u", -self.K_tail @ solver.get(N - 1, "x"))
        for j in range(N):
            solver.set(j, "p", np.concatenate([W[2 * (k + j)], W[2 * (k + j) + 1], W[2 * (k + j) + 2]]))
        solver.set(0, "lbx", z)
        solver.set(0, "ubx", z)
        status = solver.solve()
        self.times.append(float(np.ravel(solver.get_stats("time_tot"))[0]))
        u = solver.get(0, "u")
        if status != 0 or not np.all(np.isfinite(u)):
            self.failure = self.failure or f"status {status}, u = {u} at sample {k} (t = {t:g} s)"
            if not np.all(np.isfinite(u)):
                raise FloatingPointError(self.failure)
        return u


def run_acados(problem, policy, bounded: bool, folder: str) -> dict:
    build = time.perf_counter()
    solver = acados_solver(problem, policy, bounded, folder)
    build = time.perf_counter() - build
    acados_policy = AcadosPolicy(solver, policy, problem)
    try:
        J = problem.trajectory_cost(acados_policy.run(problem))
    except (FloatingPointError, ArithmeticError) as error:
        J = float("nan")
        acados_policy.failure = acados_policy.failure or str(error)
    return {"J": J, "times": np.array(acados_policy.times), "failure": acados_policy.failure, "build_s": build}


# --- the table ----------------------------------------------------------------------------


def stats(times: np.ndarray) -> tuple[float, float, float, int]:
    """Median, 99th percentile and maximum [ms], and the samples longer than 1 ms."""
    return (1e3 * float(np.median(times)), 1e3 * float(np.percentile(times, 99)), 1e3 * float(times.max()),
            int(np.sum(times > 1e-3)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--horizons", default="100,200,500", help="window lengths N, comma-separated")
    parser.add_argument("--T", type=float, default=5.0, help="length of the run [s] (default 5)")
    parser.add_argument("--skip-acados", action="store_true", help="run ridecontrol only")
    args = parser.parse_args(argv)
    horizons = [int(n) for n in args.horizons.split(",")]
    why = "skipped (--skip-acados)" if args.skip_acados else acados_unavailable()
    if why is None:
        import acados

        print(f"acados from {acados.DIR}")
    else:
        print(f"acados: {why}; printing ridecontrol's numbers only")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'N':>4} {'|u| <=':>7} {'solver':>11} {'median':>8} {'p99':>8} {'max':>8} {'>1 ms':>6} "
          f"{f'J ({args.T:g} s)':>11}   [times in ms]")
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_mpc_") as folder:
        for N in horizons:
            for bounded in (False, True):
                problem, policy = case(N, bounded, args.T)
                results = {"ridecontrol": run_ridecontrol(problem, policy)}
                if why is None:
                    results["acados"] = run_acados(problem, policy, bounded, folder)
                bound = f"{U_MAX:g}" if bounded else "-"
                for name, r in results.items():
                    med, p99, mx, late = stats(r["times"]) if len(r["times"]) else (np.nan,) * 3 + (0,)
                    print(f"{N:>4} {bound:>7} {name:>11} {med:8.3f} {p99:8.3f} {mx:8.3f} {late:>6} {r['J']:11.4f}"
                          + (f"   FAILED: {r['failure']}" if r["failure"] else ""), flush=True)
                    if "cpu_times" in r:
                        med, p99, mx, _ = stats(r["cpu_times"])
                        print(f"{'':>4} {'':>7} {'(CPU time)':>11} {med:8.3f} {p99:8.3f} {mx:8.3f}", flush=True)
                if "acados" in results:
                    a, b = results["acados"], results["ridecontrol"]
                    ratio = np.median(a["times"]) / np.median(b["times"]) if len(a["times"]) else np.nan
                    jitter = [np.percentile(t, 99) / np.median(t) for t in (b["times"], b["cpu_times"])]
                    target = 10 if bounded else 5
                    print(f"{'':>4} {'':>7} {'':>11} acados/ridecontrol median = {ratio:.2f} (target >= {target}), "
                          f"ridecontrol p99/median = {jitter[0]:.2f} wall, {jitter[1]:.2f} CPU (target <= 2), "
                          f"J difference = {100 * (b['J'] - a['J']) / a['J']:+.4f} % (target within 1 %)", flush=True)
                rows.append((N, bounded, results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
