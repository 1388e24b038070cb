"""Output feedback: a designed policy run from the estimator's state instead of the plant's.

``[controllers] state = "estimated"``: every step the sensors read the plant (its own model,
possibly perturbed), the estimator (the design problem's nominal model and road) updates, and
the policy acts on the estimate: an affine policy ``u_k = sat(u_ff_k - K_k (z_hat_k - z_ref_k))``,
a sampled one (``mpc``) its ``act(k, t, z_hat)`` at its samples. The plant is stepped by the
same RK4 kernel as every other run.
"""

from __future__ import annotations

import time

import numpy as np

from ..controllers.core import AffinePolicy, Policy, SampledPolicy
from ..results import SimulationDiverged, Trajectory
from .ekf import EstimationResult, make_filter, true_states
from .params import EstimatorParams, SensorParams
from .sensors import Sensors

__all__ = ["EstimatedStatePolicy", "output_feedback", "reads_state"]


def reads_state(policy) -> bool:
    """Whether the policy's force depends on the state (an affine policy with a zero gain does not)."""
    if isinstance(policy, AffinePolicy):
        return bool(np.any(policy.K != 0.0))
    return isinstance(policy, SampledPolicy)


class EstimatedStatePolicy(Policy):
    """``policy`` run from the estimate of the ``[estimator]``'s filter, extended or unscented (module docstring).

    Attributes
    ----------
    estimation : EstimationResult of the latest run (its truth: the plant's states)
    estimate_times, plan_times : shape (N,), wall time of each step's estimator work and of the
        policy's own [s]; ``info["estimate_and_plan_time"]`` has their median, p99 and maximum per sample
    """

    def __init__(self, policy: Policy, problem, sensors: SensorParams, estimator: EstimatorParams):
        self.policy, self.name = policy, policy.name
        self.info = dict(policy.info)
        self.info["state"] = "estimated"
        self.design_problem, self.sensor_params, self.estimator_params = problem, sensors, estimator
        self.estimation: EstimationResult | None = None

    def compiled(self) -> bool:
        """Whether :meth:`run` takes the compiled loop (:mod:`ridecontrol.kernels.output_feedback`): the
        policy is an :class:`~ridecontrol.controllers.mpc.MPCPolicy` (the paper's cost; not its
        ``[objective]`` subclass) and the estimator is the extended filter (``filter = "ekf"``) with the
        road known, without ``linearisation_noise``;
        and :attr:`use_compiled` (True by default; False: always the Python loop, :meth:`run_python`)."""
        from ..controllers.mpc import MPCPolicy

        e = self.estimator_params
        return self.use_compiled and type(self.policy) is MPCPolicy and e.filter == "ekf" and e.road == "known" \
            and not e.linearisation_noise

    #: False: :meth:`run` always takes the Python loop.
    use_compiled = True

    def run(self, plant) -> Trajectory:
        """The closed loop on ``plant`` from the estimate: compiled where :meth:`compiled`, else in Python."""
        return self.run_compiled(plant) if self.compiled() else self.run_python(plant)

    def _setup(self, plant):
        design = self.design_problem
        if (plant.n_steps, plant.dt) != (design.n_steps, design.dt):
            raise ValueError("the plant must have the design problem's grid")
        reading = Sensors(plant.model, self.sensor_params, plant.dt)  # what the plant's sensors read
        sensors = Sensors(design.model, self.sensor_params, design.dt)  # what the estimator expects
        ekf = make_filter(design.model, sensors, self.estimator_params, design.dt, design.road, design.W, design.z0)
        noise = reading.noise_sequence(plant.n_steps + 1) + reading.bias
        return reading, sensors, ekf, noise

    def run_python(self, plant) -> Trajectory:
        """The closed loop in Python: per step the filter's methods and the policy's ``act``."""
        from ..kernels import forward

        reading, _, ekf, noise = self._setup(plant)
        n, nu, nz = plant.n_steps, plant.model.n_inputs, plant.model.n_states
        u_min, u_max = plant.u_box
        policy = self.policy
        sampled = isinstance(policy, SampledPolicy)
        if sampled:
            policy.reset(plant)
            every = policy.sample_steps
        else:
            K, u_ff, z_ref = policy.K, policy.u_ff, policy.z_ref
            varying = K.shape[0] > 1
        Z = np.empty((n + 1, nz))
        U = np.empty((n, nu))
        Y = np.full((n + 1, reading.n_signals), np.nan)
        Y_true = np.empty((n + 1, reading.n_signals))
        X = np.empty((n + 1, ekf.n))
        P = np.empty((n + 1, ekf.n, ekf.n))
        Y_est = np.empty((n + 1, reading.n_signals))
        t_est, t_plan = np.zeros(n + 1), np.zeros(n + 1)
        c_est, c_plan = np.zeros(n + 1), np.zeros(n + 1)  # thread CPU times
        Z[0] = plant.z0
        u_prev = np.zeros(nu)
        u = np.zeros(nu)
        Z2 = np.empty((2, nz))
        no_stages = np.empty((0, 3, nz))
        U1 = np.empty((1, nu))
        from ..kernels.types import RHS_SIGNATURE, addressed

        rhs = addressed(plant.model.rhs, RHS_SIGNATURE)
        for k in range(n + 1):
            w = plant.W[2 * k]
            Y_true[k] = reading.true_signals(Z[k], u_prev, w)
            read = reading.sampled(k)
            Y[k, read] = Y_true[k, read] + noise[k, read]
            ekf.update(k, Y[k], u_prev)
            t_est[k], c_est[k] = ekf.update_time, ekf.update_cpu_time
            X[k], P[k] = ekf.x, ekf.P
            Y_est[k] = ekf.measurement(k, ekf.x, u_prev)[0]
            if k == n:
                break
            z_hat = ekf.z.copy()
            start, start_cpu = time.perf_counter(), time.thread_time()
            if sampled:
                if k % every == 0:
                    u = np.asarray(policy.act(k, float(plant.t[k]), z_hat), dtype=float).reshape(nu)
            else:
                g = k if varying else 0
                u = u_ff[k] - K[g] @ (z_hat - z_ref[k])
            t_plan[k], c_plan[k] = time.perf_counter() - start, time.thread_time() - start_cpu
            u = np.clip(u, u_min, u_max)
            U[k] = u
            U1[0] = u
            if forward(rhs, np.ascontiguousarray(Z[k]), U1, plant.W[2 * k: 2 * k + 3], plant.model.p, plant.dt,
                       Z2, no_stages) >= 0:
                raise SimulationDiverged(float(plant.t[k + 1]))
            Z[k + 1] = Z2[1]
            ekf.predict(k, u)
            t_est[k] += ekf.predict_time
            c_est[k] += ekf.predict_cpu_time
            u_prev = u
        return self._finish(plant, reading, ekf, Z, U, X, P, Y_true, Y, Y_est, (t_est, c_est, t_plan, c_plan),
                            every if sampled else 1)

    def run_compiled(self, plant) -> Trajectory:
        """The closed loop of :meth:`run_python` for an ``MPCPolicy`` in one compiled loop
        (:func:`ridecontrol.kernels.output_feedback.sized_output_feedback_loop`), one call per
        :data:`~ridecontrol.controllers.mpc._CHUNK` samples (an interrupt is seen between calls);
        each step's estimate and plan timed inside it."""
        from ..controllers.mpc import _CHUNK
        from ..kernels.output_feedback import FILTER_DIVERGED, PLAN_FAILED, sized_output_feedback_loop
        from ..kernels.types import JAC_SIGNATURE, RHS_SIGNATURE, addressed

        if not self.compiled():
            raise ValueError("the compiled output-feedback loop runs an MPCPolicy with [estimator] filter = \"ekf\", "
                             "road = \"known\" and no linearisation_noise")
        reading, sensors, ekf, noise = self._setup(plant)
        design, policy = self.design_problem, self.policy
        n, nu, nz, ny = plant.n_steps, plant.model.n_inputs, plant.model.n_states, reading.n_signals
        policy.reset(plant)
        every = policy.sample_steps
        Z = np.empty((n + 1, nz))
        Z[0] = plant.z0
        U = np.empty((n, nu))
        Y, Y_true, Y_est = np.empty((n + 1, ny)), np.empty((n + 1, ny)), np.empty((n + 1, ny))
        X, P = np.empty((n + 1, ekf.n)), np.empty((n + 1, ekf.n, ekf.n))
        times = tuple(np.zeros(n + 1) for _ in range(4))  # estimate wall, CPU; plan wall, CPU
        x, Pk = np.array(ekf.x, dtype=float), np.ascontiguousarray(ekf.P, dtype=float)
        u_prev, u, failure = np.zeros(nu), np.zeros(nu), np.zeros(1, dtype=np.int64)
        c = np.ascontiguousarray
        plant_args = (addressed(plant.model.rhs, RHS_SIGNATURE), plant.model.p, c(plant.W), c(plant.u_box),
                      float(plant.dt), c(reading.C), c(reading.D), int(reading.uses_rates), c(noise), reading.steps)
        m = design.model
        filter_args = (addressed(m.rhs, RHS_SIGNATURE), addressed(m.jac, JAC_SIGNATURE), m.p, ekf.W, c(sensors.C),
                       c(sensors.D), int(sensors.uses_rates), c(ekf.R), c(ekf.Q_states))
        output_feedback_loop = sized_output_feedback_loop(policy.model.n_states, policy.model.n_inputs,
                                                          policy.Wc.shape[1])
        chunk = _CHUNK * every
        for k0 in range(0, n + 1, chunk):
            failed = output_feedback_loop(*plant_args, *filter_args, every, k0, min(k0 + chunk, n + 1),
                                          *policy._controller_args(), policy.n_road, *policy._plan, *policy._work,
                                          policy._state, x, Pk, u_prev, u, Z, U, Y_true, Y, X, P, Y_est,
                                          times[0], times[1], times[2], times[3], policy.solve_times,
                                          policy.solve_cpu_times, policy.gn_iterations, failure)
            if failed >= 0:
                if failure[0] == PLAN_FAILED:
                    policy._raise_failed(failed // every, int(policy.gn_iterations[failed // every]))
                raise SimulationDiverged(float("nan") if failure[0] == FILTER_DIVERGED else float(plant.t[failed + 1]))
        ekf.x, ekf.P = x, Pk
        t_est, c_est, t_plan, c_plan = times
        return self._finish(plant, reading, ekf, Z, U, X, P, Y_true, Y, Y_est, (t_est, c_est, t_plan, c_plan), every)

    def _finish(self, plant, reading, ekf, Z, U, X, P, Y_true, Y, Y_est, times, every) -> Trajectory:
        design, policy, n = self.design_problem, self.policy, plant.n_steps
        t_est, c_est, t_plan, c_plan = times
        sampled = isinstance(policy, SampledPolicy)
        trajectory = Trajectory(plant.model, plant.t, Z, U, plant.W[::2])
        truth = true_states(ekf, trajectory) if plant.model.n_states == design.model.n_states else None
        self.estimation = EstimationResult(plant.t, ekf.state_names, tuple(design.model.state_units)
                                           + tuple("m" for _ in ekf.wheels), X, P, truth, reading.names,
                                           reading.units, Y_true, Y, Y_est, t_est, np.zeros(n + 1))
        self.estimate_times, self.plan_times = t_est[:n], t_plan[:n]
        self.estimate_cpu_times, self.plan_cpu_times = c_est[:n], c_plan[:n]
        if sampled and hasattr(policy, "_summarise") and getattr(policy, "solve_times", np.empty(0)).size:
            policy._summarise()
            self.info.update({k: v for k, v in policy.info.items() if k != "state"})
        # a plan per sample: mpc on [objective] terms acts every step and re-plans every replan_steps
        self._summarise(sampled, getattr(policy, "replan_steps", every) if sampled else 1)
        return trajectory

    def _summarise(self, sampled: bool, every: int) -> None:
        n = len(self.estimate_times)
        # per sample: the estimator's work over the sample's steps and the policy's plan at its start
        per_sample = np.add.reduceat(self.estimate_times + self.plan_times, np.arange(0, n, every))
        per_sample_cpu = np.add.reduceat(self.estimate_cpu_times + self.plan_cpu_times, np.arange(0, n, every))
        Ts = every * self.design_problem.dt
        stats = lambda a: {"median_s": float(np.median(a)), "p99_s": float(np.percentile(a, 99)),
                           "max_s": float(a.max())}
        self.info["estimate_time_per_step"] = stats(self.estimate_times)
        self.info["estimate_and_plan_time"] = stats(per_sample) | {"sample_time_s": Ts,
                                                                   "missed_samples": int(np.sum(per_sample > Ts)),
                                                                   "samples": int(per_sample.size),
                                                                   "cpu": stats(per_sample_cpu)}
        if self.estimation is not None and self.estimation.x_true is not None:
            s = self.estimation.summary()
            self.info["estimation"] = {"rms_error": {k: v["value"] for k, v in s["rms_error"].items()},
                                       "nees_time_average": s["nees"]["time_average"]}


def output_feedback(policies, problem, sensors: SensorParams, estimator: EstimatorParams) -> list[Policy]:
    """Each policy that reads the state, run from the estimate (:class:`EstimatedStatePolicy`);
    the others (passive, the open-loop optimum) unchanged."""
    return [EstimatedStatePolicy(p, problem, sensors, estimator) if reads_state(p) else p for p in policies]
