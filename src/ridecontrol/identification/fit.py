"""Least-squares identification of model parameters from a record, on the exact RK4 sensitivities.

The residual of signal ``s`` at sample ``i`` is ``w_s (y_s(t_i; theta) - y_s,measured(t_i)) / rms_s``
(``rms_s`` the RMS of the measured signal, ``w_s`` the user's weight, 1 by default): with
sensor noise proportional to each signal's RMS the weighting is the maximum-likelihood one.
:func:`scipy.optimize.least_squares` (trust-region reflective, bounds) minimises their sum of
squares on the Jacobian from :mod:`ridecontrol.kernels.sensitivity`. A parameter whose lower
bound is positive is fitted as ``log theta``; the others are fitted scaled by their start.

Uncertainty is the Gauss-Newton one: ``cov = s^2 (J' J)^-1`` with ``s^2 = |r|^2 / (m - n)``,
mapped back to the physical parameters; correlations beyond :data:`CORRELATION_LIMIT` are
reported as parameters that the record does not separate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..params import ConfigError
from ..results import SimulationDiverged
from .limits import MAX_SPREAD, MAX_STARTS
from .record import Record
from .simulator import RecordSimulator, split_keys

__all__ = ["identify", "IdentificationResult", "FitParameter", "signal_fit", "CORRELATION_LIMIT", "Z_95"]

#: |correlation| above which two estimates are reported as not separately identifiable.
CORRELATION_LIMIT = 0.99
#: Two-sided 95 % quantile of the normal distribution (the confidence of ``ci95``).
Z_95 = 1.959963984540054


@dataclass(frozen=True)
class FitParameter:
    """A fitted parameter: dotted key and bounds; ``log`` when the lower bound is positive."""

    key: str
    lower: float
    upper: float

    @property
    def log(self) -> bool:
        return self.lower > 0


@dataclass
class IdentificationResult:
    """What :func:`identify` found.

    ``estimates``, ``std_errors`` and ``ci95`` by key; ``correlation`` (n, n) in ``keys``
    order; ``warnings`` in words; ``fit`` and ``validation`` per signal (RMSE, NRMSE = RMSE
    over the measured signal's standard deviation, fit % = 100 (1 - NRMSE)); ``starts`` one
    entry per start; ``config`` the fitted :class:`ridecontrol.config.Config`.
    """

    keys: tuple[str, ...]
    estimates: dict
    std_errors: dict
    ci95: dict
    correlation: np.ndarray
    warnings: list
    fit: dict
    validation: dict | None
    starts: list
    config: object
    cost: float
    jacobian: str
    time_s: float
    n_simulations: int
    """Sweeps along the record (plain and with sensitivities), validation not included."""
    n_sensitivity_simulations: int
    """Those of them with sensitivities."""
    simulated: dict = field(default_factory=dict)
    interrupted: bool = False
    """An interrupt (Ctrl-C) stopped the multi-start; the result is the best of the starts that finished."""

    def summary(self) -> dict:
        """JSON-ready summary."""
        return {"parameters": list(self.keys), "estimates": self.estimates, "std_errors": self.std_errors,
                "ci95": self.ci95, "correlation": self.correlation.tolist(), "warnings": self.warnings,
                "fit": self.fit, "validation": self.validation, "starts": self.starts, "cost": self.cost,
                "jacobian": self.jacobian, "time_s": self.time_s, "simulations": self.n_simulations,
                "sensitivity_simulations": self.n_sensitivity_simulations,
                "interrupted": self.interrupted}


def signal_fit(simulated: np.ndarray, measured: dict) -> dict:
    """RMSE, NRMSE and fit % per signal (``simulated`` (n, nsignals) in ``measured``'s order)."""
    out = {}
    for j, (name, y) in enumerate(measured.items()):
        rmse = float(np.sqrt(np.mean((simulated[:, j] - y) ** 2)))
        spread = float(np.std(y))
        nrmse = rmse / spread if spread > 0 else float("inf")
        out[name] = {"rmse": rmse, "nrmse": nrmse, "fit_percent": 100.0 * (1.0 - nrmse)}
    return out


def _parameters(config, model, parameters) -> list[FitParameter]:
    """Bounds of each key: given ``(lower, upper)``, else a decade either side of a positive start."""
    values = _start_values(config, model, list(parameters))
    found = []
    for key, bounds in parameters.items():
        start = values[key]
        if bounds is None:
            bounds = (start / 10.0, start * 10.0) if start > 0 else (-np.inf, np.inf)
        lower, upper = (float(b) for b in bounds)
        if not lower < upper:
            raise ConfigError(f"identify.parameters.{key}", f"bounds must have lower < upper, got {bounds}")
        found.append(FitParameter(key, lower, upper))
    return found


def _start_values(config, model, keys) -> dict:
    values = model.parameter_values()
    states = dict(zip(model.state_names, config.initial_state))
    return {k: states[k.split(".", 1)[1]] if k.startswith("initial_state.") else values[k] for k in keys}


class _Problem:
    """Residuals and their Jacobian in the fitted coordinates ``phi`` (cached per point)."""

    def __init__(self, config, record: Record, params: list[FitParameter], signals, weights):
        self.model = config.model()
        self.z0 = np.array(config.initial_state, dtype=float)
        self.params = params
        self.keys = tuple(p.key for p in params)
        self.model_keys, self.state_keys = split_keys(self.model, self.keys)
        self.sim = RecordSimulator(self.model, record, config.horizon.dt, self.keys, signals)
        self.measured = np.column_stack([record.signals[s] for s in self.sim.signals])
        rms = np.sqrt(np.mean(self.measured ** 2, axis=0))
        weights = weights or {}
        for name in weights:
            if name not in self.sim.signals:
                raise ConfigError("identify.weights", f"{name!r} is not a fitted signal; the signals are "
                                                      f"{list(self.sim.signals)}")
        w = np.array([float(weights.get(s, 1.0)) for s in self.sim.signals])
        if np.any(~np.isfinite(w) | (w <= 0)):
            raise ConfigError("identify.weights", "weights must be finite and > 0")
        with np.errstate(over="ignore"):
            self.scale = w / np.where(rms > 0, rms, 1.0)
        if not np.all(np.isfinite(self.scale)):
            raise ConfigError("identify.weights", "a weight divided by its signal's RMS overflows: the weights are "
                                                  "too large; scale them down")
        self.start = _start_values(config, self.model, self.keys)
        self.ref = np.array([abs(self.start[k]) or 1.0 for k in self.keys])
        self._cache = {}
        #: compute the sensitivities with every residual (the exact fit: least_squares asks for the
        #: Jacobian at each accepted point, and one sensitivity sweep is cheaper than a plain sweep and
        #: another sensitivity sweep; a rejected trial point then costs a sensitivity sweep)
        self.jacobian_with_residuals = False

    # coordinates: log theta for positive parameters, theta / |start| otherwise
    def theta(self, phi):
        return np.array([np.exp(x) if p.log else x * r for x, p, r in zip(phi, self.params, self.ref)])

    def phi(self, theta):
        return np.array([np.log(t) if p.log else t / r for t, p, r in zip(theta, self.params, self.ref)])

    def dtheta_dphi(self, theta):
        return np.array([t if p.log else r for t, p, r in zip(theta, self.params, self.ref)])

    def bounds(self):
        return (self.phi([p.lower for p in self.params]), self.phi([p.upper for p in self.params]))

    def model_and_state(self, theta):
        values = dict(zip(self.keys, theta))
        model = self.model.with_parameters({k: values[k] for k in self.model_keys})
        z0 = self.z0.copy()
        for name in self.state_keys:
            z0[self.model.state_index(name)] = values[f"initial_state.{name}"]
        return model, z0

    def simulate(self, theta, sensitivities: bool):
        model, z0 = self.model_and_state(theta)
        return self.sim.run(model, z0, sensitivities)

    def _evaluate(self, phi, sensitivities: bool):
        key = phi.tobytes()
        found = self._cache.get(key)
        if found is None or (sensitivities and found[1] is None):
            theta = self.theta(phi)
            try:
                y, dy = self.simulate(theta, sensitivities)
            except (SimulationDiverged, ConfigError):
                r = np.full(self.measured.size, np.inf)
                J = np.zeros((self.measured.size, len(phi))) if sensitivities else None
            else:
                with np.errstate(over="ignore", invalid="ignore"):
                    r = ((y - self.measured) * self.scale).ravel(order="F")
                if not np.all(np.isfinite(r)) and np.all(np.isfinite(y)):
                    raise ConfigError("identify.weights", "the weighted residuals overflow although the simulation "
                                                          "is finite: the weights are too large; scale them down")
                J = None
                if sensitivities:  # rows signal by signal, as in r: the kernel's own layout, scaled in place
                    J = dy.transpose(1, 0, 2)
                    J *= self.scale[:, None, None] * self.dtheta_dphi(theta)
                    J = J.reshape(-1, len(phi))
            if len(self._cache) > 8:
                self._cache.clear()
            found = self._cache[key] = (r, J)
        return found

    def residuals(self, phi):
        """``r(phi)``; with :attr:`jacobian_with_residuals` the sensitivities come along, for the Jacobian
        call that ``least_squares`` makes next at an accepted point."""
        return self._evaluate(phi, self.jacobian_with_residuals)[0]

    def jacobian(self, phi):
        return self._evaluate(phi, True)[1]


def _starts(problem: _Problem, n_starts: int, spread: float, seed: int):
    """The configured values, then ``n_starts - 1`` draws ``theta (1 + spread U(-1, 1))`` within the bounds,
    each drawn when it is needed (a generator: no start is built ahead of its run)."""
    rng = np.random.default_rng(seed)
    lo = np.array([p.lower for p in problem.params])
    hi = np.array([p.upper for p in problem.params])
    start = np.array([problem.start[k] for k in problem.keys])
    inside = lambda t: np.clip(t, np.where(np.isfinite(lo), lo + 1e-9 * np.abs(lo), lo),
                               np.where(np.isfinite(hi), hi - 1e-9 * np.abs(hi), hi))
    yield inside(start)
    for _ in range(n_starts - 1):
        yield inside(start * (1.0 + spread * rng.uniform(-1.0, 1.0, size=start.size)))


def check_signals(model, record: Record, signals, validation: Record | None = None) -> tuple[str, ...]:
    """The signals to fit: ``signals`` (all of the record's by default), each a measurable signal of
    ``model``, in the record and in the validation record, none twice; else :class:`ConfigError`."""
    from ..guards import shown

    names = tuple(record.signals) if signals is None else tuple(signals)
    if not names:
        raise ConfigError("identify.signals", f"names no signal; give one or more of the record's "
                                              f"{list(record.signals)}")
    measurable = model.record_signals()
    for name in names:
        if not isinstance(name, str) or name not in measurable:
            raise ConfigError("identify.signals", f"{shown(name, 40)} is not a signal of {model.name}; choose "
                                                  f"from {list(measurable)}")
        if name not in record.signals:
            raise ConfigError("identify.signals", f"the record has no column {name!r}; its measured signals are "
                                                  f"{list(record.signals)}")
        if validation is not None and name not in validation.signals:
            raise ConfigError("identify.validate", f"the validation record has no column {name!r}, a fitted signal; "
                                                   f"its measured signals are {list(validation.signals)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError("identify.signals", f"names {', '.join(repeated)} more than once; give each signal once")
    return names


def check_sampling(model, record: Record, key: str = "record") -> None:
    """Refuse a record sampled too slowly for ``model``'s fastest mode (a record in milliseconds read as
    seconds looks like this): its sample interval must be below half that mode's period."""
    if not model.offers("linearisation"):
        return
    from ..analysis import modes

    fastest = max((m.frequency_hz for m in modes(model)), default=0.0)
    if fastest > 0 and record.dt > 0.5 / fastest:
        raise ConfigError(key, f"the sample interval {record.dt:.6g} s is longer than half the period of "
                               f"{model.name}'s fastest mode ({fastest:.4g} Hz, {0.5 / fastest:.4g} s): the record "
                               "cannot resolve it. If its time is in milliseconds, give t in seconds or say so in "
                               'its units sidecar (<name>.units.json: {"columns": {"t": "ms"}})')


def _uncertainty(problem: _Problem, phi, cost: float):
    """Standard errors and correlation of theta from the Gauss-Newton Hessian at ``phi``."""
    J = problem.jacobian(phi)
    m, n = J.shape
    s2 = 2.0 * cost / max(m - n, 1)
    H = J.T @ J
    eigenvalues = np.linalg.eigvalsh(H)
    singular = eigenvalues[0] <= 1e-13 * max(eigenvalues[-1], 1e-300)
    cov_phi = s2 * np.linalg.pinv(H)
    D = problem.dtheta_dphi(problem.theta(phi))
    cov = cov_phi * np.outer(D, D)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    if singular:
        se = np.full(n, np.inf)
    return se, np.nan_to_num(corr), singular


def identify(config, record: Record, parameters: dict, *, signals=None, weights: dict | None = None,
             n_starts: int = 1, spread: float = 0.5, seed: int = 0, validation: Record | None = None,
             jacobian: str = "exact", max_nfev: int = 200, tol: float = 1e-10, progress=None) -> IdentificationResult:
    """Fit ``parameters`` of ``config``'s model to ``record``.

    Parameters
    ----------
    config : Config
        The model, its starting values (parameters and ``initial_state``) and the RK4 step
        ``[horizon] dt`` (the record's sample interval must be a whole multiple of it).
    record : Record
        See :mod:`ridecontrol.identification.record`.
    parameters : dict
        Dotted key -> ``(lower, upper)`` or ``None`` (a decade either side of a positive
        start; unbounded otherwise). Keys: :attr:`Model.parameters` and ``initial_state.<state>``.
    signals : sequence of str, optional
        The record's signals to fit (all by default).
    weights : dict, optional
        Signal -> weight (1 by default) on top of the normalisation by the signal's RMS.
    n_starts, spread, seed : multi-start from the configured values and ``n_starts - 1``
        seeded draws ``theta (1 + spread U(-1, 1))``; the best fit is kept.
    validation : Record, optional
        Simulated with the fitted model for the validation fit per signal.
    jacobian : "exact" or "2-point"
        The exact sensitivities, or scipy's finite differences (the peer of the benchmark).
    progress : callable, optional
        Called with one line of text per start.
    """
    from scipy.optimize import least_squares

    if not parameters:
        raise ConfigError("identify.parameters", "name at least one parameter to fit")
    if jacobian not in ("exact", "2-point", "3-point"):
        raise ConfigError("identify.jacobian", f"must be 'exact', '2-point' or '3-point', got {jacobian!r}")
    from ..params import MAX_SEED
    from ..guards import integer, number

    n_starts = integer(n_starts, "identify.starts", low=1, high=MAX_STARTS)
    spread = number(spread, "identify.spread", low=0.0, high=MAX_SPREAD)
    seed = integer(seed, "identify.seed", low=0, high=MAX_SEED)
    model = config.model()
    split_keys(model, parameters)
    signals = check_signals(model, record, signals, validation)
    params = _parameters(config, model, dict(parameters))
    problem = _Problem(config, record, params, signals, weights)
    # the records must resolve the model the fit starts from: the configured values brought into the bounds
    first = config.with_values(dict(zip(problem.keys, map(float, next(_starts(problem, 1, 0.0, 0)))))).model()
    check_sampling(first, record, "record")
    if validation is not None:
        check_sampling(first, validation, "identify.validate")
    problem.jacobian_with_residuals = jacobian == "exact"
    if record.n * len(problem.sim.signals) <= len(params):
        raise ConfigError("record", f"{record.n} samples of {len(problem.sim.signals)} signals cannot determine "
                                    f"{len(params)} parameters")
    lo, hi = problem.bounds()
    clock = time.perf_counter()
    best, starts, interrupted = None, [], False
    for i, theta0 in enumerate(_starts(problem, n_starts, spread, seed)):
        phi0 = problem.phi(theta0)
        entry = {"start": dict(zip(problem.keys, map(float, theta0)))}
        if not np.all(np.isfinite(problem.residuals(phi0))):
            entry |= {"status": "the start diverges", "cost": None}
            starts.append(entry)
            continue
        jac = problem.jacobian if jacobian == "exact" else jacobian
        try:
            result = least_squares(problem.residuals, phi0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                                   ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev)
        except KeyboardInterrupt:
            if best is None:
                raise
            interrupted = True  # keep the starts that finished
            break
        entry |= {"cost": float(result.cost), "nfev": int(result.nfev), "njev": int(result.njev or 0),
                  "status": result.message, "estimate": dict(zip(problem.keys, map(float, problem.theta(result.x))))}
        starts.append(entry)
        if progress is not None:
            progress(f"start {i + 1}/{n_starts}: cost {result.cost:.6g} after {result.nfev} evaluations")
        if best is None or result.cost < best.cost:
            best = result
    elapsed = time.perf_counter() - clock
    if best is None:
        raise ConfigError("identify.parameters", "every start diverges; give starting values nearer the record")
    theta = problem.theta(best.x)
    se, corr, singular = _uncertainty(problem, best.x, best.cost)
    keys = problem.keys
    warnings = []
    if singular:
        warnings.append("the Gauss-Newton Hessian is singular: the record does not determine these parameters "
                        "together (fix one of them)")
    for a in range(len(keys)):
        for b in range(a + 1, len(keys)):
            if abs(corr[a, b]) > CORRELATION_LIMIT:
                warnings.append(f"{keys[a]} and {keys[b]} are not separately identifiable from this record "
                                f"(correlation {corr[a, b]:+.4f})")
    for p, value in zip(params, theta):
        if np.isclose(value, p.lower, rtol=1e-6) or np.isclose(value, p.upper, rtol=1e-6):
            warnings.append(f"{p.key} = {value:.6g} is at its bound [{p.lower:g}, {p.upper:g}]")
    y_fit, _ = problem.simulate(theta, False)
    estimates = dict(zip(keys, map(float, theta)))
    fitted_config = config.with_values(estimates)
    simulated = {"record": (record, y_fit, problem.sim.signals)}
    validation_fit = None
    if validation is not None:
        val = RecordSimulator(problem.model, validation, config.horizon.dt, (), problem.sim.signals)
        model_fit, z0 = problem.model_and_state(theta)
        y_val, _ = val.run(model_fit, z0, False)
        measured = {s: validation.signals[s] for s in val.signals}
        validation_fit = signal_fit(y_val, measured)
        simulated["validation"] = (validation, y_val, val.signals)
    return IdentificationResult(
        keys=keys, estimates=estimates, std_errors=dict(zip(keys, map(float, se))),
        ci95={k: [v - Z_95 * s, v + Z_95 * s] for k, v, s in zip(keys, estimates.values(), se)},
        correlation=corr, warnings=warnings,
        fit=signal_fit(y_fit, {s: record.signals[s] for s in problem.sim.signals}), validation=validation_fit,
        starts=starts, config=fitted_config, cost=float(best.cost), jacobian=jacobian, time_s=elapsed,
        n_simulations=problem.sim.n_runs, n_sensitivity_simulations=problem.sim.n_sensitivity_runs,
        simulated=simulated, interrupted=interrupted)
