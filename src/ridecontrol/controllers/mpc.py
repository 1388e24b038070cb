"""Receding-horizon (MPC) control with road preview: the controller ``mpc``.

Every sample of ``Ts`` (``[controllers.mpc] sample_time``, a multiple of ``dt``) the
controller measures the plant's state and re-plans the force over the next
``horizon`` seconds of previewed road, on the cost of the problem (its weights), with
``iterations`` Gauss-Newton iterations warm-started from the previous plan shifted by
one sample (1: the real-time iteration); it holds the first force of the plan until the
next sample. The compiled loop is :mod:`ridecontrol.kernels.mpc`.

The plan uses the design problem's model (the nominal one in a robustness study) on its
own grid, one RK4 step per sample, and the road as a preview sensor reports it: perfect,
``preview_delay`` seconds late (it reports ``h(t - preview_delay)``), and/or with an ISO
8608 roughness of class ``preview_noise`` added (seeded by ``preview_noise_seed``); the
plant always meets its true road. A window that ends before the road does ends with the
terminal weight ``terminal``: the value function of the discrete-time LQR of the
model's reduced linearisation (``"lqr"``, the default) or the cost's ``QT``; a window
that reaches ``T`` ends with ``QT``, as the problem does (with ``fixed_horizon``
every window is ``horizon`` long, past ``T`` on the previewed road, and ends with
``terminal``). With a box on the inputs (a force limit ``u_max``, or the actuator's, within
the model's input range: an MR damper's ``[0, v_max]``) each stage of the Riccati sweep
solves a box-constrained QP (control-limited Gauss-Newton, as the open-loop ``gn``) and the
rollouts clip the input.

With output terms in ``[objective]`` (``problem.output_cost``) the plan is on the whole cost
(:class:`ObjectiveMPCPolicy`, compiled in :mod:`ridecontrol.kernels.objective_mpc`): each
sample solves its window with the open-loop problem's Gauss-Newton on the state augmented by
the Wk filters' states, ``iterations`` iterations warm-started from the previous plan shifted
by one sample. That plan lives on its own grid of step ``plan_step`` (``dt`` by default; at
most 5 ms, the Wk filter's 100 Hz band), one force per step, and the plant receives the
plan's forces until the next sample. ``plan_step`` divides ``sample_time``, or
``sample_time`` is ``dt``: a coarser plan re-planned every step, whose warm start
interpolates the previous plan between its grid points. The window's Wk filters start from
the state they reached on the closed loop so far (body accelerations from the measured
states and the applied forces, on the plan's model, at the plan's step ending at the
sample), not from rest; the terminal weight is as above (the output terms have no terminal
part). :class:`PythonObjectiveMPCPolicy` makes the same plan with the problem's own solver,
``window(t0, n, z).solve(...)``, in Python: the compiled plan is tested against it.

On the paper's cost a ``plan_step`` puts the plan on that grid too: the same planner with no
output terms (the model must declare its corners). Without one, the plan steps once per
``sample_time`` as above, so a 1 kHz plan is a 1 ms plan; with a 5 or 10 ms plan re-planned
every millisecond the full car's plan fits in the sample.

Each run stores the solve time of every sample, wall and thread CPU time
(:attr:`MPCPolicy.solve_times`, :attr:`MPCPolicy.solve_cpu_times`), and their median, 99th
percentile, maximum and the samples whose wall time exceeded ``Ts`` in
``policy.info["solve_time"]``.
"""

from __future__ import annotations

import time

from typing import Annotated, Literal, NamedTuple

import numpy as np
from pydantic import Field, Strict
from pydantic.dataclasses import dataclass

from .core import MAX_MPC_ITERATIONS, Controller, SampledPolicy, register_controller
from ..interrupts import raise_if_interrupted
from ..optimizers import GaussNewton
from ..optimizers.base import SolverOptions
from ..params import STRICT, ConfigError, Horizon, NonNegative, Positive, Seed, input_box, unbounded_box
from ..results import SimulationDiverged, Trajectory
from ..roads import DelayedRoad, ISO8608Road, SumRoad, iso_block

__all__ = ["MPC", "MPCPolicy", "ObjectiveMPCPolicy", "PythonObjectiveMPCPolicy", "PlanFailed", "preview_road", "lqr_terminal", "NOISE_SPEED"]

#: Speed of the preview error's ISO 8608 roughness when the road has no speed of its own [m/s].
NOISE_SPEED = 20.0
#: With several iterations per sample, stop when the predicted decrease is below this share of the cost.
TOL = 1e-12
_CHUNK = 256  # samples per compiled call: an interrupt is seen between calls


@dataclass(frozen=True, config=STRICT)
class MPCSettings:
    """``[controllers.mpc]``: the receding-horizon controller and its road preview."""

    horizon: Positive = 0.5
    """Preview horizon [s]: it plans over this much road ahead (less near the end of the road), a whole number of sample times."""
    sample_time: Positive | None = None
    """Sample time [s], a multiple of dt dividing T: it re-plans this often and holds the force in between (on a plan grid of its own, with [objective] output terms or a plan_step, the plan has a force per plan step, applied in between); dt when omitted."""
    iterations: Annotated[int, Strict(), Field(ge=1, le=MAX_MPC_ITERATIONS)] = 1
    """Gauss-Newton iterations per sample; 1 is the real-time iteration (one linearisation and Riccati sweep along the shifted previous plan)."""
    terminal: Literal["lqr", "QT"] = "lqr"
    """Terminal weight of a window that ends before the road: "lqr" (the value function of the discrete LQR of the model's linearisation) or "QT" (the cost's); a window reaching T ends with QT."""
    fixed_horizon: Annotated[bool, Strict()] = False
    """Keep every window horizon long, past T on the previewed road, ending with terminal (by default windows end at T, with QT)."""
    u_max: Positive | None = None
    """Force limit it plans with, |u| <= u_max [N] within the model's input range (a box-constrained QP per stage of its Riccati sweep); the actuator's u_max when omitted."""
    plan_step: Positive | None = None
    """The step of the plan's own grid [s], a multiple of dt of at most T (with a Wk term of [objective], of at most 5 ms: the filter's 100 Hz band); dt when omitted with [objective] output terms. On the paper's cost, given, it plans as with output terms (the planner of ObjectiveMPCPolicy, a line search per iteration); omitted, the plan steps once per sample_time (MPCPolicy: another plan even at the same step, summary.json's design.planner says which). A coarser plan re-planned every sample_time is what runs at 1 kHz."""
    preview_delay: NonNegative = 0.0
    """Lateness of the road preview [s]: it reports h(t - preview_delay); the plant always meets the true road."""
    preview_noise: Literal["A", "B", "C", "D", "E", "F", "G", "H"] | None = None
    """ISO 8608 class of a random error added to the road preview (at the road's speed, or 20 m/s); none when omitted."""
    preview_noise_seed: Seed = 2631
    """Seed of the preview error; must differ from an ISO 8608 road's own seed."""
    actuator_lag: Literal["planned", "ignored"] = "planned"
    """With a lagged actuator (suspension element lagged_actuator): "planned", the plan's model has the lag (its force a state); "ignored", the plan's model has the ideal actuator in its place and reads the plant's state without the lag's force."""


class PlanFailed(SimulationDiverged):
    """The controller's own plan failed (its rollout diverged, or its Riccati sweep)."""

    def __init__(self, t: float, what: str):
        ArithmeticError.__init__(self, f"mpc: {what} at t = {t:.6g} s; shorten [controllers.mpc] horizon, "
                                       f"lower sample_time or check the model")
        self.t = t


def preview_road(road, settings):
    """The road as mpc's preview sensor reports it (see the module docstring)."""
    seen = DelayedRoad(road, settings.preview_delay) if settings.preview_delay > 0 else road
    if settings.preview_noise is not None:
        if getattr(road, "seed", None) == settings.preview_noise_seed:
            raise ConfigError("controllers.mpc.preview_noise_seed", f"must differ from road.seed = {road.seed}: the "
                                                                "same phases would only scale the road")
        error = ISO8608Road(road_class=settings.preview_noise, speed=getattr(road, "speed", None) or NOISE_SPEED,
                            seed=settings.preview_noise_seed)
        seen = SumRoad(seen, error)
    return seen


def lqr_terminal(model, Qz, Qu, Ts) -> tuple[np.ndarray, np.ndarray]:
    """``(P, K)``: value function ``1/2 z' P z`` and gain ``u = -K z`` of the discrete-time LQR.

    The model's reduced linearisation (:meth:`ridecontrol.models.Model.reduced_linearisation`)
    with the force held over ``Ts`` (exact zero-order hold), stage cost
    ``Ts/2 (q' T'QzT q + u' Qu u)``; both embedded in the full state with zeros on the
    hysteresis states (as the LQR controller's gain).
    """
    import scipy.linalg  # on first use: it costs most of a command's start-up

    A, B, T = model.reduced_linearisation()
    nq, nu = B.shape
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((nu, nq + nu))]]) * Ts)
    Ad, Bd = M[:nq, :nq], M[:nq, nq:]
    R, Q = Ts * Qu, Ts * (T.T @ Qz @ T)
    try:
        Pq = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    except (np.linalg.LinAlgError, ValueError) as error:
        if not Q.any():  # no state cost: the LQR is u = 0 at no cost, whatever the solver makes of a mode it cannot move
            return np.zeros((model.n_states, model.n_states)), np.zeros((nu, model.n_states))
        raise ConfigError("controllers.mpc.terminal", f"the discrete LQR has no stabilising solution ({error}); "
                                                      f'use [controllers.mpc] terminal = "QT"') from None
    Kq = np.linalg.solve(R + Bd.T @ Pq @ Bd, Bd.T @ Pq @ Ad)
    mech = [model.state_index(n) for n in model.mechanical_states]
    P = np.zeros((model.n_states, model.n_states))
    P[np.ix_(mech, mech)] = 0.5 * (Pq + Pq.T)
    K = np.zeros((nu, model.n_states))
    K[:, mech] = Kq
    return P, K


def check_mpc_memory(model, settings, n_samples: int, horizon_samples: int, n_road: int, sample_steps: int,
                     on_plan_grid: bool) -> None:
    """Refuse (:func:`ridecontrol.budget.check_memory`) an mpc whose arrays would not fit, before any is made.

    Per sample of a window: the plan, its gains and the Gauss-Newton work arrays; per sample of
    previewed road: its inputs at half samples; on a plan grid of its own (``[objective]`` terms or a
    ``plan_step``) a planning problem over the whole previewed road, step by step; with ``preview_noise`` the ISO 8608 waves added.
    """
    from ..budget import check_memory

    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    window = horizon_samples * 8 * (2 * nz * nz + 4 * nu * nz + 12 * nz + 8 * nu)
    road = (2 * n_road + 1) * 8 * (2 * nw + 2) + 3 * 8 * n_samples
    if on_plan_grid:
        road += n_road * sample_steps * 8 * (3 * nz * nz + 12 * nz + 4 * nw + 50 * nu)
    if settings.preview_noise is not None:
        road += 3 * 8 * iso_block(1000) * 1000
    what = (f"an mpc window of {horizon_samples:.4g} samples on {n_road:.4g} samples of previewed road"
            + (" (fixed_horizon: every window is horizon long)" if settings.fixed_horizon else ""))
    check_memory(window + road, "controllers.mpc.horizon", what)


#: Most samples an mpc window or road may have (far more than any memory budget holds).
MAX_SAMPLES = 10**12


def _whole(ratio: float, key: str, rule: str) -> int:
    if not ratio <= MAX_SAMPLES:  # also NaN and infinity
        raise ConfigError(key, f"gives {ratio:g} samples, more than the {MAX_SAMPLES:.0e} mpc allows")
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(key, f"{rule}, got {ratio:g} of them")
    return n


class MPCGrid(NamedTuple):
    """How an mpc samples a problem, every setting checked (:func:`mpc_grid`)."""

    sample_time: float
    sample_steps: int  # steps dt per sample
    n_samples: int
    horizon_samples: int  # samples per window
    n_road: int  # samples of previewed road
    plan_steps: int  # steps dt per step of the plan's grid (on a grid of its own; 1 otherwise)
    plan_length: int  # plan steps per window (on a grid of its own; horizon_samples otherwise)
    plan_cost: object  # the output terms on the plan's own grid (an OutputCost, maybe of no terms), or None


def plans_on_own_grid(problem, settings) -> bool:
    """Whether mpc plans on a grid of its own (:class:`ObjectiveMPCPolicy`): with ``[objective]`` output
    terms, or with a ``plan_step`` on the paper's cost."""
    return getattr(problem, "output_cost", None) is not None or settings.plan_step is not None


def mpc_grid(problem, settings) -> MPCGrid:
    """The sampling of an mpc with ``settings`` on ``problem``; :class:`ConfigError` naming the setting
    that does not fit (a sample time that is no whole number of steps, a plan step that does not divide
    it, a window that would not fit in memory, ...)."""
    dt = problem.dt
    Ts = dt if settings.sample_time is None else settings.sample_time
    on_outputs = getattr(problem, "output_cost", None) is not None
    on_plan_grid = plans_on_own_grid(problem, settings)
    sample_steps = _whole(Ts / dt, "controllers.mpc.sample_time", f"must be a whole number of steps dt = {dt:g} s")
    n_samples = _whole(problem.n_steps / sample_steps, "controllers.mpc.sample_time",
                       f"must divide T = {problem.horizon.T:g} s into whole samples")
    horizon_samples = _whole(settings.horizon / Ts, "controllers.mpc.horizon",
                             f"must be a whole number of samples of {Ts:g} s")
    if not settings.fixed_horizon:
        horizon_samples = min(horizon_samples, n_samples)
    # samples of previewed road: to T, or a whole horizon past it for windows of fixed length
    n_road = n_samples + (horizon_samples if settings.fixed_horizon else 0)
    check_mpc_memory(problem.model, settings, n_samples, horizon_samples, n_road, sample_steps, on_plan_grid)
    if not on_plan_grid:
        return MPCGrid(Ts, sample_steps, n_samples, horizon_samples, n_road, 1, horizon_samples, None)
    from ..costs import OutputCost

    if not on_outputs and not problem.model.offers("corners"):
        raise ConfigError("controllers.mpc.plan_step", f"on the paper's cost needs a model that declares its corners; "
                                                       f"{problem.model.name!r} does not: leave plan_step out")
    h = dt if settings.plan_step is None else settings.plan_step
    plan_steps = _whole(h / dt, "controllers.mpc.plan_step", f"must be a whole number of steps dt = {dt:g} s")
    if sample_steps != 1 and sample_steps % plan_steps:
        # measured on examples/comfort_iso_c.toml: a 5 ms plan re-planned every 1, 5 or 10 ms cut a_w
        # by 47-52 %, re-planned every 2 or 4 ms it rode worse than the passive car
        raise ConfigError("controllers.mpc.plan_step", f"must divide sample_time = {Ts:g} s, or "
                                                       f"sample_time must be dt (a re-plan every step)")
    plan_length = _whole(settings.horizon / (plan_steps * dt), "controllers.mpc.horizon",
                         f"must be a whole number of plan steps of {plan_steps * dt:g} s")
    if not settings.fixed_horizon:
        plan_length = min(plan_length, problem.n_steps // plan_steps)
        if plan_length < 1:  # a window of no plan step would leave the force at zero
            raise ConfigError("controllers.mpc.plan_step", f"must be at most T = {problem.horizon.T:g} s, got "
                                                           f"{plan_steps * dt:g} s")
    try:
        # on the paper's cost: no output terms (the model must still declare its corners)
        cost = problem.output_cost if on_outputs and plan_steps == 1 else \
            OutputCost(problem.model, problem.objective, plan_steps * dt)
    except ConfigError as error:
        raise ConfigError("controllers.mpc.plan_step", error.rule) from None
    return MPCGrid(Ts, sample_steps, n_samples, horizon_samples, n_road, plan_steps, plan_length, cost)


def _handles(model) -> tuple:
    """``(rhs, jac)`` of ``model`` for the kernels called from Python once per sample or step
    (:func:`ridecontrol.kernels.types.addressed`)."""
    from ..kernels.types import JAC_SIGNATURE, RHS_SIGNATURE, addressed

    return addressed(model.rhs, RHS_SIGNATURE), addressed(model.jac, JAC_SIGNATURE)


def _closed_loop_arrays(plant) -> tuple[np.ndarray, np.ndarray]:
    """The states (from ``plant.z0``) and the forces of a closed loop on ``plant``, to be filled."""
    Z = np.empty((plant.n_steps + 1, plant.model.n_states))
    Z[0] = plant.z0
    return Z, np.empty((plant.n_steps, plant.model.n_inputs))


class MPCPolicy(SampledPolicy):
    """The receding-horizon policy: re-plans every sample (see the module docstring).

    :meth:`run` is one compiled loop; :meth:`act` (what :meth:`SampledPolicy.run` calls) runs
    the same compiled sample from Python, one call per sample.

    Attributes
    ----------
    horizon_samples : int, the plan's length ``N`` in samples
    solve_times, solve_cpu_times : ndarray, the solve time of each sample of the latest run, wall
        and thread CPU time [s] (a sample missed its deadline when its wall time exceeds ``Ts``)
    gn_iterations : ndarray of int, the Gauss-Newton iterations of each sample of the latest run
    """

    def __init__(self, problem, settings, info: dict):
        self.grid = grid = mpc_grid(problem, settings)
        Ts = grid.sample_time
        super().__init__("mpc", grid.sample_steps, info)
        model = problem.model
        self.model, self.dt, self.Ts = model, problem.dt, Ts
        self.n_steps, self.t0 = problem.n_steps, problem.t0
        self.n_samples, self.horizon_samples, self.n_road = grid.n_samples, grid.horizon_samples, grid.n_road
        times = problem.t0 + 0.5 * Ts * np.arange(2 * self.n_road + 1)
        self.Wc = np.ascontiguousarray(model.road_inputs(preview_road(problem.road, settings), times), dtype=float)
        self.Qz, self.Qu, self.QT = problem.Qz, problem.Qu, problem.QT
        P, self.K_tail = None, np.zeros((model.n_inputs, model.n_states))
        if model.offers("linearisation"):
            try:
                P, self.K_tail = lqr_terminal(model, problem.Qz, problem.Qu, Ts)
            except ConfigError:  # with "QT" the LQR only seeds a window's new last interval: zero force then
                if settings.terminal == "lqr":
                    raise
        if settings.terminal == "QT":
            P = problem.QT
        elif P is None:
            raise ConfigError("controllers.mpc.terminal", f'"lqr" needs a model that declares a linearisation; '
                                                          f'{model.name!r} does not: use "QT"')
        self.P = np.ascontiguousarray(P)
        # the box the plan keeps: its own force limit within the model's input range, or the problem's
        self.u_min, self.u_max = input_box(model, settings.u_max) if settings.u_max is not None else \
            (problem.u_min, problem.u_max)
        self.bounded = self.u_max is not None
        self.u_box = np.stack([self.u_min, self.u_max]) if self.bounded else unbounded_box(model.n_inputs)
        self.lower, self.upper = (self.u_box[:1].copy(), self.u_box[1:].copy()) if self.bounded else \
            (np.empty((0, model.n_inputs)),) * 2
        # a rate-limited actuator's command windows, which the plans keep per stage (none: empty)
        self.window_state, self.window_half = model.command_windows() or (np.empty(0, dtype=np.int64), np.empty(0))
        self.n_iter = settings.iterations
        self.solve_times = self.solve_cpu_times = np.empty(0)
        self.gn_iterations = np.empty(0, dtype=np.int64)

    # --- the work arrays of one run --------------------------------------------------------

    def _allocate(self) -> None:
        N, nz, nu = self.horizon_samples, self.model.n_states, self.model.n_inputs
        e = np.empty
        self._plan = (e((N, nu)), e((N, nu, nz)), e((N, nz)))
        self._work = (e((N + 1, nz)), e((N, 3, nz)), e((N, nu)), e((N, nz, nz)), e((N, nz, nu)), e((N, nu)),
                      e((N, nu, nz)), e(2), e((N + 1, nz)), e((N, 3, nz)), e((N, nu)), e((N, nu)), e((N, nu)),
                      e((N, nu)))
        self._state = np.zeros(1, dtype=np.int64)
        self.solve_times = np.zeros(self.n_samples)
        self.solve_cpu_times = np.zeros(self.n_samples)
        self.gn_iterations = np.zeros(self.n_samples, dtype=np.int64)

    def _kernels(self) -> tuple:
        """``(mpc_sample, mpc_closed_loop)`` compiled for the controller's model's sizes."""
        from ..kernels.mpc import sized_mpc

        return sized_mpc(self.model.n_states, self.model.n_inputs, self.Wc.shape[1])

    def _controller_args(self) -> tuple:
        m = self.model
        return (*self._functions, m.p, self.Wc, self.Ts, self.Qz, self.Qu, self.QT, self.P, self.K_tail, self.u_box,
                self.lower, self.upper, self.window_state, self.window_half, self.n_iter, TOL)

    def _check_plant(self, plant) -> None:
        if (plant.n_steps, plant.dt, plant.t0) != (self.n_steps, self.dt, self.t0) \
                or (plant.model.n_states, plant.model.n_inputs) != (self.model.n_states, self.model.n_inputs):
            raise ValueError(f"mpc was designed for {self.n_steps} steps of {self.dt:g} s from t0 = {self.t0:g} "
                             f"of a {self.model.name}; the plant has {plant.n_steps} of {plant.dt:g} s from "
                             f"{plant.t0:g} of a {plant.model.name}")

    def _raise_failed(self, s: int, status: int) -> None:
        from ..kernels.mpc import ROLLOUT_DIVERGED

        t = self.t0 + s * self.Ts
        raise PlanFailed(t, "the plan's rollout diverged" if status == ROLLOUT_DIVERGED
                         else "the plan's Riccati sweep found no positive definite Q_uu")

    # --- the two ways to run ---------------------------------------------------------------

    def reset(self, plant) -> None:
        self._check_plant(plant)
        self._allocate()
        self._functions = _handles(self.model)

    def act(self, k, t, z):
        mpc_sample = self._kernels()[0]
        s = k // self.sample_steps
        u = np.empty(self.model.n_inputs)
        start, start_cpu = time.perf_counter(), time.thread_time()
        status = mpc_sample(*self._controller_args(), s, self.n_road, np.ascontiguousarray(z, dtype=float),
                            *self._plan, *self._work, self._state, u)
        self.solve_times[s] = time.perf_counter() - start
        self.solve_cpu_times[s] = time.thread_time() - start_cpu
        self.gn_iterations[s] = status
        if status < 0:
            self._raise_failed(s, status)
        if s == self.n_samples - 1:
            self._summarise()
        return u

    def run(self, plant) -> Trajectory:
        """The closed loop on ``plant`` (same grid as the design problem), one compiled call per
        :data:`_CHUNK` samples; solve times measured inside the compiled loop."""
        mpc_closed_loop = self._kernels()[1]
        self.reset(plant)
        Z, U = _closed_loop_arrays(plant)
        plant_args = (plant.model.rhs, plant.model.p, plant.W, plant.u_box, plant.dt, self.sample_steps)
        for s0 in range(0, self.n_samples, _CHUNK):
            s1 = min(s0 + _CHUNK, self.n_samples)
            failed = mpc_closed_loop(*plant_args, s0, s1, *self._controller_args(), self.n_road,
                                     *self._plan, *self._work, self._state, Z, U, self.solve_times,
                                     self.solve_cpu_times, self.gn_iterations)
            if failed >= 0:
                if self.gn_iterations[failed] < 0:
                    self._raise_failed(failed, int(self.gn_iterations[failed]))
                raise SimulationDiverged(float(plant.t[min((failed + 1) * self.sample_steps, plant.n_steps)]))
        self._summarise()
        return Trajectory(plant.model, plant.t, Z, U, plant.W[::2])

    def _summarise(self) -> None:
        wall, cpu = self.solve_times, self.solve_cpu_times
        self.info["solve_time"] = {
            "median_s": float(np.median(wall)), "p99_s": float(np.percentile(wall, 99)), "max_s": float(wall.max()),
            "missed_samples": int(np.sum(wall > self.Ts)), "samples": int(wall.size),
            "cpu_median_s": float(np.median(cpu)), "cpu_p99_s": float(np.percentile(cpu, 99)),
            "cpu_max_s": float(cpu.max()), "mean_gn_iterations": float(self.gn_iterations.mean()),
        }


class _WindowGaussNewton(GaussNewton):
    """``gn`` for a window of mpc: a step predicted to lower the cost by less than :data:`TOL`
    of it is not taken (the warm start is converged to rounding), as the compiled plan does."""

    def converged(self, f) -> bool:
        return -self.expected[0] <= TOL * abs(f)


def _compiled_terms(cost):
    """The output terms of ``cost`` (:class:`~ridecontrol.costs.OutputCost`) as the compiled plan takes them:
    ``(rows, filter)`` (:data:`ridecontrol.kernels.objective_mpc.ROWS`, :data:`~ridecontrol.kernels.objective_mpc.FILTER`)."""
    m = len(cost.rows)
    slot = np.full(m, -1, dtype=np.int64)
    slot[cost.filtered] = np.arange(len(cost.filtered))
    u_index = np.array([r.u_index for r in cost.rows], dtype=np.int64)
    travel_max = np.inf if cost.travel_max is None else float(cost.travel_max)
    rows = (cost.Cz, cost.Cu, cost.Cf, cost.Cw, np.ascontiguousarray(cost.q, dtype=float),
            cost.kind.astype(np.int64), slot, u_index, travel_max)
    if not len(cost.filtered):
        return rows, (np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0, 0)
    return rows, _modal_filter(*cost.filter)


def _modal_filter(Ad, Bd, Cd, Dd):
    """The filter ``(Ad, Bd, Cd, Dd)`` in real modal form, ``Ad`` block-diagonal in 2x2 blocks (one per
    pair of poles), with the flag 1 (:data:`ridecontrol.kernels.objective_mpc.FILTER`); as it is, flag 0,
    where that form is not well conditioned. The Riccati sweep of the plan then skips the zeros."""
    import scipy.linalg

    poles, vectors = np.linalg.eig(Ad)
    c = np.ascontiguousarray
    try:
        _, T = scipy.linalg.cdf2rdf(poles, vectors)
        F = np.linalg.solve(T, Ad @ T)
    except (ValueError, np.linalg.LinAlgError):
        return c(Ad), c(Bd), c(Cd), float(Dd), 0
    blocks = np.kron(np.eye(len(Ad) // 2), np.ones((2, 2))) if len(Ad) % 2 == 0 else None
    if blocks is None or np.linalg.cond(T) > 1e6 or np.abs(F * (1 - blocks)).max() > 1e-10 * np.abs(Ad).max():
        return c(Ad), c(Bd), c(Cd), float(Dd), 0
    return c(F * blocks), c(np.linalg.solve(T, Bd)), c(Cd @ T), float(Dd), 1


class ObjectiveMPCPolicy(MPCPolicy):
    """mpc on a plan grid of its own, compiled (:mod:`ridecontrol.kernels.objective_mpc`): on a cost with
    ``[objective]`` output terms, or on the paper's cost with a ``plan_step`` (no output terms);
    every sample solves its window with the Gauss-Newton of the open-loop problem on the plan's grid
    ``plan_step`` (see the module docstring); the plant gets the plan's force of every step.

    :attr:`planner` is the problem over the whole previewed road on the plant's grid: its road
    inputs are the plan's. :class:`PythonObjectiveMPCPolicy` is the same plan made by the
    problem's own solver, in Python (the reference of the compiled one).
    """

    def __init__(self, problem, settings, info: dict):
        from ..problem import OptimalControlProblem

        super().__init__(problem, settings, info)
        self.replan_steps, self.sample_steps = self.sample_steps, 1  # act() every step, re-plan every sample
        self.plan_steps, self.plan_length = self.grid.plan_steps, self.grid.plan_length
        self.plan_step = self.plan_steps * problem.dt
        n = self.n_road * self.replan_steps
        self.planner = OptimalControlProblem(self.model, preview_road(problem.road, settings), problem.z0,
                                             Horizon(T=n * self.dt, dt=self.dt), problem.weights,
                                             t0=problem.t0, objective=problem.objective)
        self.planner.u_min, self.planner.u_max = self.u_min, self.u_max  # the plan's box
        cost = self.grid.plan_cost
        self._terms = _compiled_terms(cost)
        self._n_filter_states = cost.n_filter_states
        options = SolverOptions()  # the optimiser's stopping tests, as the Python plan has them
        self._tolerances = (options.tol, options.gtol)

    def reset(self, plant) -> None:
        self._check_plant(plant)
        nz, nu = self.model.n_states, self.model.n_inputs
        N, m = self.plan_length, len(self._terms[0][4])
        nx, ns = nz + self._n_filter_states, len(self._terms[1][1])
        e = np.empty
        self._plan = np.zeros((N, nu))
        self._filters = np.zeros((self.plan_steps, int(np.sum(self._terms[0][6] >= 0)), ns))
        self._ring = np.zeros((self.plan_steps, m))
        self._last = np.zeros((2, max(nz, nu)))
        self._state = np.array([-1, 0], dtype=np.int64)
        self._mats = (e((N + 1, nz)), e((N + 1, nz)), e((N, m)), e((N, m)), e((N, m)), e((N, nx)), e((N, nu)),
                      e((N, nu)), e((N, nu)), e((N, nu)), e((N + 1, nx)), e((nx, nx)), e((N, nu)), e((N, nu)))
        self._cubes = (e((N, 3, nz)), e((N, 3, nz)), e((N, nz, nz)), e((N, nz, nu)), e((N, m, nz)), e((N, m, nu)),
                       e((N, nx, nx)), e((N, nx, nu)), e((N, nx, nx)), e((N, nu, nx)), e((N, nu, nu)), e((N, nu, nx)))
        self._vectors = (e(nx), e(2), e(nu))
        self._box = self.u_box if self.bounded else np.empty((0, nu))
        self._plant_box = plant.u_box
        self.solve_times = np.zeros(self.n_samples)
        self.solve_cpu_times = np.zeros(self.n_samples)
        self.gn_iterations = np.zeros(self.n_samples, dtype=np.int64)
        self._functions = _handles(self.model)

    def _kernels(self) -> tuple:
        """``(objective_mpc_step, objective_mpc_closed_loop)`` compiled for the plan's sizes."""
        from ..kernels.objective_mpc import sized_objective_mpc

        m = self.model
        return sized_objective_mpc(m.n_states, m.n_inputs, self.planner.W.shape[1],
                                   m.n_states + self._n_filter_states)

    def act(self, k, t, z):
        objective_mpc_step = self._kernels()[0]
        u = self._vectors[2]
        before_k, after_k = self._grid_args(), self._cost_args()
        plan, filters, ring, last, state, mats, cubes, lxN, expected = self._work_args()
        rows, filt = self._terms
        status = objective_mpc_step(*before_k, k, *after_k, *rows, *filt, np.ascontiguousarray(z, dtype=float),
                                    plan, filters, ring, last, state, *mats, *cubes, lxN, expected, u,
                                    self.solve_times, self.solve_cpu_times, self.gn_iterations)
        if status < 0:
            self._raise_failed(k // self.replan_steps, status)
        return u.copy()

    def _grid_args(self) -> tuple:
        """The plan's model, road and grids: the kernels' arguments before the step."""
        m = self.model
        return (*self._functions, m.p, self.planner.W, self.dt, self.plan_steps, self.replan_steps,
                self.planner.n_steps)

    def _cost_args(self) -> tuple:
        """The cost, the limits and the stopping tests: the kernels' arguments after the step."""
        return (self.Qz, self.Qu, self.QT, self.P, self._box, self._plant_box, self.window_state, self.window_half,
                self.n_iter, *self._tolerances, TOL)

    def _work_args(self) -> tuple:
        return (self._plan, self._filters, self._ring, self._last, self._state, self._mats, self._cubes,
                *self._vectors[:2])

    def run(self, plant) -> Trajectory:
        """The closed loop on ``plant`` (same grid as the design problem), one compiled call per
        :data:`_CHUNK` samples; solve times measured inside the compiled loop."""
        objective_mpc_closed_loop = self._kernels()[1]
        self.reset(plant)
        Z, U = _closed_loop_arrays(plant)
        chunk = _CHUNK * self.replan_steps
        for k0 in range(0, plant.n_steps, chunk):
            failed = objective_mpc_closed_loop(
                plant.model.rhs, plant.model.p, plant.W, k0, min(k0 + chunk, plant.n_steps),
                *self._grid_args(), *self._cost_args(), *self._terms, *self._work_args(), self.solve_times,
                self.solve_cpu_times, self.gn_iterations, Z, U)
            if failed >= 0:
                s = failed // self.replan_steps
                if failed % self.replan_steps == 0 and self.gn_iterations[s] < 0:
                    self._raise_failed(s, int(self.gn_iterations[s]))
                raise SimulationDiverged(float(plant.t[failed + 1]))
        self._summarise()
        return Trajectory(plant.model, plant.t, Z, U, plant.W[::2])


class PythonObjectiveMPCPolicy(ObjectiveMPCPolicy):
    """The plan of :class:`ObjectiveMPCPolicy` made in Python: each sample solves its window with
    the problem's own Gauss-Newton, ``planner.window(t0, n, z).solve(...)``, ``iterations``
    iterations warm-started from the previous plan shifted by one sample, on the plant's grid
    (``plan_step`` is ``dt``). The compiled planner is tested against it."""

    def __init__(self, problem, settings, info: dict):
        super().__init__(problem, settings, info)
        if self.plan_steps != 1:
            raise ConfigError("controllers.mpc.plan_step", "the Python planner plans on the problem's grid dt")
        if len(self.window_state):
            raise ConfigError("suspension.parameters", "the Python planner keeps no command window (an actuator's "
                                                       "rate limit): plan with the compiled one")

    def reset(self, plant) -> None:
        self._check_plant(plant)
        nz, nu = self.model.n_states, self.model.n_inputs
        self._Z = np.empty((self.n_steps + 1, nz))  # the closed loop so far: for the filters' state
        self._U = np.empty((self.n_steps, nu))
        self._plant_box = plant.u_box
        self._plan = np.zeros((0, nu))
        self._filter_zi = None
        self.solve_times = np.zeros(self.n_samples)
        self.solve_cpu_times = np.zeros(self.n_samples)
        self.gn_iterations = np.zeros(self.n_samples, dtype=np.int64)

    def act(self, k, t, z):
        s, j = divmod(k, self.replan_steps)
        self._Z[k] = z
        if j == 0:
            start, start_cpu = time.perf_counter(), time.thread_time()
            self._replan(s, k, z)
            self.solve_times[s] = time.perf_counter() - start
            self.solve_cpu_times[s] = time.thread_time() - start_cpu
        self._U[k] = np.clip(self._plan[j], *self._plant_box)
        return self._U[k]

    def _replan(self, s: int, k: int, z) -> None:
        planner, m = self.planner, self.replan_steps
        cost = self.grid.plan_cost  # no terms on the paper's cost: its plan is Gauss-Newton on output terms all the same
        if len(cost.filtered) and s > 0:  # the filters over the last sample, from their state before it
            Y = cost.outputs(self.model, self._Z[k - m:k + 1], self._U[k - m:k], planner.W[2 * (k - m): 2 * k + 1])[0]
            self._filter_zi = cost.filter_state_after(Y, self._filter_zi)
        n = min(self.plan_length, planner.n_steps - k)
        window = planner.window(planner.t[k], n, z)
        if k + n < planner.n_steps:  # a window that ends before the road does
            window.QT = self.P
        window.output_cost = cost if self._filter_zi is None else cost.starting_from(self._filter_zi)
        u0 = np.zeros((n, self.model.n_inputs))
        shifted = self._plan[m:m + n]
        u0[:len(shifted)] = shifted
        try:
            result = window.solve(_WindowGaussNewton, u0=u0, max_iter=self.n_iter)
        except SimulationDiverged:
            raise PlanFailed(float(planner.t[k]), "the plan's rollout diverged") from None
        raise_if_interrupted(result, f"the mpc plan at t = {float(planner.t[k]):g} s")  # the loop stops here
        self._plan = np.array(result.u)
        self.gn_iterations[s] = result.nit

    def run(self, plant) -> Trajectory:
        """The closed loop on ``plant``, step by step (:meth:`SampledPolicy.run`), re-planning every sample."""
        trajectory = SampledPolicy.run(self, plant)
        self._summarise()
        return trajectory


def without_lag(problem):
    """``(problem, kept)``: ``problem`` on the same car with the ideal actuator in place of each lagged one,
    and the indices of the states it keeps (all but the lags' forces); None for a car with no lag."""
    import dataclasses

    from ..params import Weights
    from ..problem import OptimalControlProblem

    model = problem.model
    suspension = getattr(model, "suspension", None)
    names = suspension and (suspension.elements or model.default_elements)
    if not names or "lagged_actuator" not in names:
        return None
    ideal = dataclasses.replace(
        suspension, elements=tuple("actuator" if n == "lagged_actuator" else n for n in names),
        parameters={k: v for k, v in (suspension.parameters or {}).items() if k != "lagged_actuator"} or None)
    plan_model = type(model)(**{s: getattr(model, s) for s in model.sections} | {"suspension": ideal})
    kept = np.array([model.state_index(n) for n in plan_model.state_names])
    weights = Weights(QT=tuple(np.diag(problem.QT)[kept]), Qz=tuple(np.diag(problem.Qz)[kept]), Qu=problem.weights.Qu)
    plan = OptimalControlProblem(plan_model, problem.road, problem.z0[kept], problem.horizon, weights,
                                 u_max=problem.u_max, t0=problem.t0, objective=problem.objective)
    return plan, kept


class LagIgnoringPolicy(SampledPolicy):
    """mpc planned on the car with the ideal actuator (:func:`without_lag`) driving a plant with the lag:
    each sample it reads the plant's state without the lag's force, and the plant's actuator lags its
    command. Runs from Python, one :meth:`act` of the plan's policy per sample (or per step)."""

    def __init__(self, policy: MPCPolicy, plan_problem, kept: np.ndarray):
        super().__init__(policy.name, policy.sample_steps, policy.info)
        self.policy, self.plan_problem, self.kept = policy, plan_problem, kept
        self.info = policy.info  # one dict: the plan's solve times land in it

    def reset(self, plant) -> None:
        self.policy.reset(self.plan_problem)

    def act(self, k, t, z):
        return self.policy.act(k, t, z[self.kept])

    def run(self, plant) -> Trajectory:
        trajectory = super().run(plant)
        self.policy._summarise()
        return trajectory


class MPC(Controller):
    """Receding-horizon control with road preview (settings :class:`MPCSettings`, ``[controllers.mpc]``)."""

    name, label = "mpc", "MPC (receding horizon)"
    Settings = MPCSettings

    def check(self, problem):
        mpc_grid(problem, self.settings)
        self._lagless(problem)

    def _lagless(self, problem):
        """:func:`without_lag` of ``problem`` where the plan ignores the actuator's lag, else None."""
        if self.settings.actuator_lag == "planned":
            return None
        lagless = without_lag(problem)
        if lagless is None:
            raise ConfigError("controllers.mpc.actuator_lag", '"ignored" needs a car with a lagged actuator '
                                                              '([suspension] elements with "lagged_actuator")')
        return lagless

    def design(self, problem, cache=None):
        p = self.settings
        Ts = problem.dt if p.sample_time is None else p.sample_time
        info = {"horizon_s": p.horizon, "sample_time_s": Ts, "iterations_per_sample": p.iterations,
                "terminal": p.terminal, "preview_delay_s": p.preview_delay, "preview_noise": p.preview_noise}
        planned_on_outputs = getattr(problem, "output_cost", None) is not None
        lagless = self._lagless(problem)
        plan_problem = lagless[0] if lagless else problem
        on_plan_grid = plans_on_own_grid(plan_problem, p)
        policy = (ObjectiveMPCPolicy if on_plan_grid else MPCPolicy)(plan_problem, p,
                                                                     info | {"actuator_lag": p.actuator_lag})
        policy.info |= {"horizon_samples": policy.horizon_samples,
                        "u_max": None if policy.u_max is None else policy.u_max.tolist(),
                        "u_min": None if policy.u_min is None else policy.u_min.tolist(),
                        "plan_cost": "[weights] + [objective]" if planned_on_outputs else "[weights]",
                        "planner": type(policy).__name__,
                        "plan_step_s": policy.plan_step if on_plan_grid else Ts}
        return LagIgnoringPolicy(policy, *lagless) if lagless else policy


register_controller(MPC)
