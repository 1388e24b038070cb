"""Force elements: exact partial derivatives, and new elements registered from this file alone.

A cubic spring and a Dahl friction element (with an internal state) are defined and registered
here, compiled into the quarter-car and the half-car by ridecontrol, and then run through
optimisation, a comparison of controllers and a gradient test.
"""

from dataclasses import asdict

import numpy as np
import pytest
from pydantic.dataclasses import dataclass

from ridecontrol import ConfigError
from ridecontrol.comparison import compare
from ridecontrol.config import Config
from ridecontrol.costs import ObjectiveTerm, register_objective_term
from ridecontrol.controllers import build_controllers
from ridecontrol.elements import ELEMENTS, Element, register_element
from ridecontrol.elements.bouc_wen import sign
from ridecontrol.gradcheck import check_gradient
from ridecontrol.kernels.jit import njit
from ridecontrol.params import STRICT, Positive

from .conftest import assert_vjp_and_dfdp_exact


@dataclass(frozen=True, config=STRICT)
class CubicSpringParams:
    k3: Positive = 4e7
    """Cubic stiffness [N/m**3]."""


@njit
def _cubic_force(d, dd, u, z, iq, p, ip):
    return p[ip] * d * d * d


@njit
def _cubic_force_partials(d, dd, u, z, iq, p, ip):
    return (3.0 * p[ip] * d * d, 0.0, 0.0)


@njit
def _cubic_param_partials(d, dd, u, z, iq, p, ip, full):
    return (d * d * d,)


@register_element
class CubicSpring(Element):
    """``f = k3 d**3``: a progressive spring."""

    name = "cubic_spring"
    Params = CubicSpringParams
    force_signal = "cubic_spring_force"
    force = staticmethod(_cubic_force)
    force_partials = staticmethod(_cubic_force_partials)
    param_partials = staticmethod(_cubic_param_partials)


@dataclass(frozen=True, config=STRICT)
class DahlParams:
    sigma: Positive = 5e4
    """Stiffness at zero friction force [N/m]."""
    fc: Positive = 150.0
    """Coulomb friction force [N]."""


@njit
def _dahl_force(d, dd, u, z, iq, p, ip):
    return z[iq]


@njit
def _dahl_rates(d, dd, u, z, iq, p, ip):
    return (p[ip] * (1.0 - z[iq] / p[ip + 1] * sign(dd)) * dd,)


@njit
def _dahl_force_partials(d, dd, u, z, iq, p, ip):
    return (0.0, 0.0, 0.0, 1.0)


@njit
def _dahl_rate_partials(d, dd, u, z, iq, p, ip):
    sigma, fc, s = p[ip], p[ip + 1], sign(dd)
    return (0.0, sigma * (1.0 - z[iq] / fc * s), 0.0, -sigma / fc * s * dd)


@njit
def _dahl_param_partials(d, dd, u, z, iq, p, ip, full):
    sigma, fc, s = p[ip], p[ip + 1], sign(dd)
    return (0.0, 0.0, (1.0 - z[iq] / fc * s) * dd, sigma * z[iq] / (fc * fc) * s * dd)


@register_element
class Dahl(Element):
    """Dahl friction: ``dF/dt = sigma (1 - F/fc sign(dd)) dd``, ``f = F``."""

    name = "dahl"
    Params = DahlParams
    state_names = ("F",)
    state_units = ("N",)
    force_signal = "friction_force"
    force = staticmethod(_dahl_force)
    rates = staticmethod(_dahl_rates)
    force_partials = staticmethod(_dahl_force_partials)
    rate_partials = staticmethod(_dahl_rate_partials)
    param_partials = staticmethod(_dahl_param_partials)


def _point(element, rng):
    """A point away from the kinks: d, dd, u, the element's states (in z from 0), packed parameters."""
    z = rng.normal(size=max(element.n_states, 1)) * 0.01
    if element.name == "dahl":
        z *= 1e4
    return rng.normal() * 0.03, rng.normal() * 0.5, rng.normal() * 500.0, z, np.array(element.pack())


def _element_instances():
    out = []
    for name, cls in sorted(ELEMENTS.items()):
        if name == "bump_stop":
            out.append(cls(cls.Params(travel=0.01)))
        elif name == "lagged_actuator":  # the plain lag, a limit never reached and one always reached
            out += [cls(), cls(cls.Params(rate_limit=1e9)), cls(cls.Params(rate_limit=1e3))]
        else:
            out.append(cls())
    return out


def _element_id(element):
    limit = getattr(element.params, "rate_limit", None)
    return element.name + ("" if limit is None else f"-rate_limit={limit:g}")


@pytest.mark.parametrize("element", _element_instances(), ids=_element_id)
def test_every_elements_partial_derivatives_match_central_differences(element):
    rng = np.random.default_rng(3)
    nq, h = element.n_states, 1e-6
    for _ in range(5):
        d, dd, u, z, p = _point(element, rng)
        x0 = np.array([d, dd, u, *z[:nq]])

        def values(x, p=p):
            q = np.array(x[3:]) if nq else np.zeros(1)
            f = element.force(x[0], x[1], x[2], q, 0, p, 0)
            r = element.rates(x[0], x[1], x[2], q, 0, p, 0) if nq else ()
            return np.array([f, *r])

        exact = np.vstack([np.array(element.force_partials(d, dd, u, z, 0, p, 0))]
                          + ([np.array(element.rate_partials(d, dd, u, z, 0, p, 0)).reshape(nq, -1)] if nq else []))
        numeric = np.column_stack([(values(x0 + h * e) - values(x0 - h * e)) / (2 * h) for e in np.eye(len(x0))])
        scale = np.abs(numeric).max() + 1.0
        assert np.allclose(exact, numeric, atol=1e-6 * scale, rtol=1e-6)

        # parameters: perturb each physical parameter and pack again (derived coefficients follow)
        names = element.parameter_names()
        if not names:
            continue
        exact = np.array(element.param_partials(d, dd, u, z, 0, p, 0, True)).reshape(1 + nq, len(names))
        values_at = lambda params: values(x0, np.array(type(element)(params).pack()))  # noqa: E731
        for k, name in enumerate(names):
            base = asdict(element.params)
            if base[name] is None:  # an optional parameter left out (no rate limit): nothing depends on it
                assert np.all(exact[:, k] == 0.0), name
                continue
            step = 1e-6 * max(abs(base[name]), 1.0)
            up, down = dict(base, **{name: base[name] + step}), dict(base, **{name: base[name] - step})
            numeric = (values_at(element.Params(**up)) - values_at(element.Params(**down))) / (2 * step)
            assert np.allclose(exact[:, k], numeric, rtol=1e-5, atol=1e-7 * (np.abs(numeric).max() + 1e-3)), name


_ELEMENTS = ["bouc_wen", "linear_damper", "cubic_spring", "dahl", "actuator"]


def _config(kind="quarter_car", T=0.5, **sections):
    return Config.from_dict({"model": {"kind": kind}, "horizon": {"T": T, "dt": 0.001}, **sections,
                             "suspension": {"elements": _ELEMENTS, "parameters": {"cubic_spring": {"k3": 2e7}}}})


@pytest.mark.parametrize("kind", ["quarter_car", "half_car"])
def test_a_car_with_registered_elements_has_exact_jacobians(kind):
    model = _config(kind).model()
    assert model.state_names[-2:] == (("s", "F") if kind == "quarter_car" else ("sr", "Fr"))
    rng = np.random.default_rng(0)
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    z, u, w = rng.normal(size=nz) * 0.02, rng.normal(size=nu) * 300, rng.normal(size=nw) * 0.01
    z[model.state_index("F" if kind == "quarter_car" else "Ff")] = 40.0
    A, B = model.jacobians(z, u, w)
    h = 1e-7
    numeric = np.column_stack([(model.f(z + h * e, u, w) - model.f(z - h * e, u, w)) / (2 * h) for e in np.eye(nz)])
    assert np.allclose(A, numeric, rtol=1e-6, atol=1e-6 * np.abs(numeric).max())
    assert_vjp_and_dfdp_exact(model, z, u, w, A, B, rng)


def test_registered_elements_optimise_compare_and_pass_the_gradient_test():
    # the paper's weights on the paper's states; the friction force [N] is not weighted
    weights = [1e4] * 5 + [0.0]
    config = _config(weights={"Qz": weights, "QT": weights})
    problem = config.problem()
    model = problem.model
    assert [e.name for e in model.suspensions[0].elements] == _ELEMENTS
    assert model.suspensions[0].elements[2].params.k3 == 2e7
    result = problem.solve("gn")
    assert result.success and result.cost < 0.5 * problem.cost(None)
    check = check_gradient(problem, 0.5 * result.u, seed=1)
    assert check.relative_error < 1e-6 and check.order > 1.8
    controllers = build_controllers(config.sections["controllers"], ["passive", "lqr", "optimal"], model)
    rows = {e.name: e for e in compare(problem, controllers)}
    assert rows["optimal"].cost == pytest.approx(result.cost, rel=1e-6)
    assert rows["optimal"].cost <= min(row.cost for row in rows.values()) < rows["passive"].cost
    outputs = rows["optimal"].trajectory.outputs
    assert {"cubic_spring_force", "friction_force", "restoring_force"} <= set(outputs)
    assert np.max(np.abs(outputs["friction_force"])) <= 150.0 * (1 + 1e-6)  # Dahl's force stays below fc


def test_a_suspension_that_is_not_valid_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"suspension\.elements.*unknown element 'coil'"):
        Config.from_dict({"suspension": {"elements": ["coil", "actuator"]}})
    with pytest.raises(ConfigError, match=r"suspension\.elements.*exactly one element that takes"):
        Config.from_dict({"suspension": {"elements": ["bouc_wen", "linear_damper"]}})
    with pytest.raises(ConfigError, match=r"suspension\.parameters\.linear_damper.*vehicle\.r2"):
        Config.from_dict({"suspension": {"elements": ["linear_damper", "actuator"],
                                         "parameters": {"linear_damper": {"r": 100.0}}}})
    with pytest.raises(ConfigError, match=r"suspension\.parameters\.cubic_spring\.k3"):
        Config.from_dict({"suspension": {"elements": ["cubic_spring", "actuator"],
                                         "parameters": {"cubic_spring": {"k3": -1.0}}}})


def test_the_paper_suspension_is_the_default_composition():
    model = Config().model()
    assert [e.name for e in model.suspensions[0].elements] == ["bouc_wen", "linear_damper", "actuator"]
    assert model.state_names == ("x1", "x2", "v1", "v2", "s")
    k, c = model.suspensions[0].linear_equivalent()
    b = model.bouc_wen
    assert k == pytest.approx(model.vehicle.k2 * (b.alpha + (1 - b.alpha) * b.a)) and c == model.vehicle.r2


# --- an objective term registered from this file alone ----------------------------------------

def _wheel_acceleration(model, corner):
    """The wheel's vertical acceleration: the row of dz/dt of the corner's wheel velocity."""
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    wheel = model.state_index("v1" if model.name == "quarter_car" else ("v1f", "v1r")[corner])
    return np.zeros(nz), np.zeros(nu), np.eye(nz)[wheel], np.zeros(nw)


register_objective_term(ObjectiveTerm("wheel_acceleration", _wheel_acceleration))


def test_a_registered_objective_term_on_registered_elements_optimises_compares_and_passes_the_gradient_test():
    config = _config(weights={"Qz": 0.0, "QT": 0.0, "Qu": 1e-8},
                     objective={"wk_body_acceleration": 1.0, "other_terms": {"wheel_acceleration": 1e-3}})
    problem = config.problem()
    assert problem.output_cost.names == ("wk_body_acceleration", "wheel_acceleration")
    result = problem.solve("gn")
    assert result.success and result.cost < problem.cost(None)
    check = check_gradient(problem, 0.5 * result.u, seed=2)
    assert check.relative_error < 1e-6 and check.order > 1.8
    controllers = build_controllers(config.sections["controllers"], ["passive", "optimal"], problem.model)
    rows = {e.name: e for e in compare(problem, controllers)}
    assert rows["optimal"].cost == pytest.approx(result.cost, rel=1e-6) and rows["optimal"].cost < rows["passive"].cost
    # the term's output is the wheel's acceleration, dv1/dt of the model along the trajectory
    trajectory, model = rows["passive"].trajectory, problem.model
    Z, U = np.array(trajectory.z), np.array(trajectory.u_grid[:-1])
    Y, _, _ = problem.output_cost.outputs(model, Z, U, problem.W)
    iv, k = model.state_index("v1"), np.arange(0, problem.n_steps, 97)
    expected = [model.f(Z[i], U[i], problem.W[2 * i])[iv] for i in k]
    assert np.allclose(Y[k, 1], expected, rtol=1e-12, atol=1e-9)


def test_an_unknown_objective_term_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"objective\.other_terms\.squat.*unknown term"):
        Config.from_dict({"objective": {"other_terms": {"squat": 1.0}}})
    with pytest.raises(ConfigError, match=r"objective\.other_terms\.wheel_acceleration.*list of 1"):
        Config.from_dict({"objective": {"other_terms": {"wheel_acceleration": [1.0, 2.0]}}})


# --- the actuator with a bandwidth ------------------------------------------------------------

def _lagged(tau, T=0.2, dt=1e-4):
    return Config.from_dict({"horizon": {"T": T, "dt": dt},
                             "suspension": {"elements": ["bouc_wen", "linear_damper", "lagged_actuator"],
                                            "parameters": {"lagged_actuator": {"tau": tau}}}})


def test_the_lagged_actuator_tends_to_the_ideal_one_as_its_time_constant_goes_to_zero():
    ideal = Config.from_dict({"horizon": {"T": 0.2, "dt": 1e-4}}).problem()
    rng = np.random.default_rng(4)
    u = np.repeat(rng.normal(size=(20, 1)) * 2000.0, ideal.n_steps // 20, axis=0)  # a force held 10 ms each
    x2 = ideal.simulate(u).z[:, 1]
    errors = []
    for tau in (4e-3, 2e-3, 1e-3, 5e-4):
        problem = _lagged(tau).problem()
        assert problem.model.state_names == ("x1", "x2", "v1", "v2", "s", "fa")
        trajectory = problem.simulate(u)
        assert trajectory.outputs["actuator_force"].shape == (problem.n_steps + 1,)
        errors.append(np.max(np.abs(trajectory.z[:, 1] - x2)))
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)
    order = np.polyfit(np.log([4e-3, 2e-3, 1e-3, 5e-4]), np.log(errors), 1)[0]  # first order in tau
    assert 0.8 < order < 1.2


def test_controllers_plan_with_the_actuator_lag():
    config = Config.from_dict({"horizon": {"T": 0.5, "dt": 0.001},
                               "weights": {"Qz": [1e4] * 5 + [0.0], "QT": [1e4] * 5 + [0.0]},
                               "suspension": {"elements": ["bouc_wen", "linear_damper", "lagged_actuator"]}})
    problem = config.problem()
    model = problem.model
    assert model.hysteresis_states == (4,)                  # the lag stays a state of the LQR design
    assert model.mechanical_states == ("x1", "x2", "v1", "v2", "fa")
    check = check_gradient(problem, seed=5)
    assert check.relative_error < 1e-6
    controllers = build_controllers(config.sections["controllers"], ["passive", "lqr", "optimal"], model)
    rows = {e.name: e for e in compare(problem, controllers)}
    assert rows["optimal"].cost < rows["lqr"].cost < rows["passive"].cost


@pytest.mark.parametrize("kind", ["quarter_car", "half_car"])
def test_the_accelerations_reported_are_the_models_with_a_lagged_actuator(kind):
    # the actuator acts through its lag: the body and wheel accelerations follow its force, not the command
    config = Config.from_dict({"model": {"kind": kind}, "horizon": {"T": 0.1, "dt": 0.001},
                               "suspension": {"elements": ["bouc_wen", "linear_damper", "lagged_actuator"]}})
    problem = config.problem()
    model = problem.model
    u = np.full((problem.n_steps, model.n_inputs), 800.0)
    trajectory = problem.simulate(u)
    Z, U, W = np.array(trajectory.z), np.array(trajectory.u_grid), np.array(trajectory.w)
    out = model.outputs(Z, U, W)
    rows = {"quarter_car": [("body_acceleration", "v2"), ("wheel_acceleration", "v1")],
            "half_car": [("body_acceleration", "vb"), ("wheel_acceleration_front", "v1f"),
                         ("wheel_acceleration_rear", "v1r")]}[kind]
    for k in (10, 50, 99):
        f = model.f(Z[k], U[k], W[k])
        for name, state in rows:
            assert out[name][k] == pytest.approx(f[model.state_index(state)], rel=1e-12, abs=1e-9), (name, k)


# --- the actuator's force-rate limit ------------------------------------------------------------

def _rate_limited(limit, T=0.3, dt=1e-3, kind="quarter_car", **sections):
    parameters = {} if limit is None else {"rate_limit": limit}
    return Config.from_dict({"model": {"kind": kind}, "horizon": {"T": T, "dt": dt}, **sections,
                             "suspension": {"elements": ["bouc_wen", "linear_damper", "lagged_actuator"],
                                            "parameters": {"lagged_actuator": parameters}}})


def _steps(problem, amplitude=2000.0, hold=20, seed=4):
    """A command held ``hold`` steps at a time, random steps of ``amplitude`` [N]: it jumps faster than a 15 Hz lag follows."""
    rng = np.random.default_rng(seed)
    n = problem.n_steps
    return np.repeat(rng.normal(size=(-(-n // hold), problem.model.n_inputs)) * amplitude, hold, axis=0)[:n]


def test_the_force_rate_limit_is_never_exceeded_on_the_grid():
    # What is checked: |F_k+1 - F_k| / dt <= R at every step. Each of RK4's four stage rates is
    # saturated to [-R, R], so their weighted mean, the step's increment / dt, is too: the bound
    # holds on the grid exactly, to rounding (between grid points the stages are not a trajectory).
    limit, dt = 5e4, 1e-3
    plain = _rate_limited(None, dt=dt).problem()
    u = _steps(plain)
    fa = plain.model.state_index("fa")
    free_rate = np.abs(np.diff(plain.simulate(u).z[:, fa])) / dt
    assert free_rate.max() > 2 * limit                   # without the limit the lag moves faster
    for kind in ("quarter_car", "half_car"):
        problem = _rate_limited(limit, dt=dt, kind=kind).problem()
        model = problem.model
        Z = problem.simulate(_steps(problem)).z
        for name in [n for n in model.state_names if n.startswith("fa")]:
            rate = np.abs(np.diff(Z[:, model.state_index(name)])) / dt
            assert rate.max() <= limit * (1 + 1e-12), (kind, name)
            assert rate.max() > 0.999 * limit, (kind, name)  # and the limit is reached: the check can fail
            assert np.mean(rate > 0.999 * limit) > 0.1


def test_a_rate_limit_never_reached_is_the_plain_lag_to_the_digit():
    plain = _rate_limited(None).problem()
    loose = _rate_limited(1e12).problem()
    u = _steps(plain)
    assert np.array_equal(plain.simulate(u).z, loose.simulate(u).z)
    assert plain.cost(u) == loose.cost(u)
    assert np.array_equal(plain.gradient(u), loose.gradient(u))


@pytest.mark.parametrize("kind", ["quarter_car", "half_car"])
def test_the_rate_limited_actuators_jacobians_are_exact_saturated_or_not(kind):
    model = _rate_limited(5e4, kind=kind).model()
    rng = np.random.default_rng(7)
    nz, nu, nw = model.n_states, model.n_inputs, len(model.road_input_names)
    fa = [model.state_index(n) for n in model.state_names if n.startswith("fa")]
    for command in (100.0, 3000.0, -3000.0):           # |u - F| / tau: 9.4e3 (free), 2.8e5 (saturated, both signs)
        z, w = rng.normal(size=nz) * 0.02, rng.normal(size=nw) * 0.01
        z[fa] = 0.0
        u = np.full(nu, command)
        A, B = model.jacobians(z, u, w)
        h = 1e-6
        numeric_z = np.column_stack([(model.f(z + h * e, u, w) - model.f(z - h * e, u, w)) / (2 * h) for e in np.eye(nz)])
        numeric_u = np.column_stack([(model.f(z, u + h * e, w) - model.f(z, u - h * e, w)) / (2 * h) for e in np.eye(nu)])
        assert np.allclose(A, numeric_z, rtol=1e-6, atol=1e-6 * np.abs(numeric_z).max())
        assert np.allclose(B, numeric_u, rtol=1e-6, atol=1e-9)
        saturated = abs(command) > 1000.0
        assert np.all((np.diag(B[fa]) == 0.0) == saturated) and np.all((A[fa, fa] == 0.0) == saturated)  # corner i's command, corner i's lag
        assert_vjp_and_dfdp_exact(model, z, u, w, A, B, rng)


def test_the_gradient_with_a_rate_limit_passes_the_taylor_test():
    # the paper's weights on the paper's states, the actuator's force not weighted; a command that
    # saturates the rate on part of the run, so the test goes through both sides of the kink
    config = _rate_limited(5e4, T=0.5, weights={"Qz": [1e4] * 5 + [0.0], "QT": [1e4] * 5 + [0.0]})
    problem = config.problem()
    u = _steps(problem, amplitude=800.0, hold=25, seed=9)
    Z, dt = problem.simulate(u).z, problem.dt
    saturated = np.abs(np.diff(Z[:, problem.model.state_index("fa")])) / dt > 0.999 * 5e4
    assert 0.05 < saturated.mean() < 0.7
    check = check_gradient(problem, u, seed=3)
    assert check.relative_error < 1e-6 and check.order > 1.8, check
    result = problem.solve("gn")
    assert result.success and result.cost < 0.5 * problem.cost(None)


def _mpc_with_a_rate_limit(limit, comfort):
    """mpc with 0.2 s of preview on 0.5 s: the paper's cost (the force not weighted; samples of dt) or
    examples/comfort_iso_c.toml's (10 ms samples), with a 15 Hz lag limited to ``limit`` N/s."""
    from ridecontrol.config import load_config
    from ridecontrol.controllers import ControllerParams
    from ridecontrol.controllers.mpc import MPC

    from .test_objectives import EXAMPLES

    suspension = {"elements": ["bouc_wen", "linear_damper", "lagged_actuator"],
                  "parameters": {"lagged_actuator": {} if limit is None else {"rate_limit": limit}}}
    if comfort:
        config = load_config(EXAMPLES / "comfort_iso_c.toml")
        config = Config.from_dict({**config.to_dict(), "horizon": {"T": 0.5, "dt": 1e-3}, "suspension": suspension})
        settings = {"horizon": 0.2, "sample_time": 0.01}
    else:
        config = _rate_limited(limit, T=0.5, weights={"Qz": [1e4] * 5 + [0.0], "QT": [1e4] * 5 + [0.0]})
        settings = {"horizon": 0.2}
    problem = config.problem()
    policy = MPC(ControllerParams(names=("mpc",), settings={"mpc": settings})).design(problem)
    return problem, policy


@pytest.mark.parametrize("comfort", [False, True], ids=["paper_cost", "comfort_cost"])
def test_mpc_commands_only_what_the_rate_limited_actuator_follows(comfort):
    # Through a saturated rate the model's dF/du is zero, so a plan that strays beyond |u - F| <= R tau
    # sees no effect of its command there, and nothing but Qu holds it (windup: before the window, J
    # above passive). The plans keep that window as each stage's box around their states: at each
    # sample's first stage, where the plan's state is the plant's, the command lies in it.
    limit = 5e4
    problem, policy = _mpc_with_a_rate_limit(limit, comfort)
    model = problem.model
    window = model.command_windows()
    fa = model.state_index("fa")
    tau = model.suspensions[0].elements[-1].params.tau
    assert window[0].tolist() == [fa] and window[1].tolist() == [limit * tau]
    run = policy.run(problem)
    m = round(policy.Ts / problem.dt)
    gap = np.abs(run.u[::m, 0] - run.z[:-1:m, fa])
    assert gap.max() <= limit * tau * (1 + 1e-12)
    assert np.mean(gap > 0.999 * limit * tau) > 0.02  # the window binds: the check can fail
    passive = problem.trajectory_cost(problem.simulate(None))
    assert problem.trajectory_cost(run) < 0.7 * passive
    # without a rate limit there is no window, and the plan is the plain lag's
    assert _mpc_with_a_rate_limit(None, comfort)[0].model.command_windows() is None


def test_mpc_that_ignores_the_lag_plans_on_the_ideal_actuator_and_reads_the_state_without_its_force():
    from ridecontrol.controllers import ControllerParams
    from ridecontrol.controllers.mpc import MPC, without_lag

    config = _rate_limited(None, T=0.5, weights={"Qz": [1e4] * 5 + [0.0], "QT": [1e4] * 5 + [0.0]})
    problem = config.problem()
    plan, kept = without_lag(problem)
    assert plan.model.state_names == ("x1", "x2", "v1", "v2", "s") and kept.tolist() == [0, 1, 2, 3, 4]
    assert [e.name for e in plan.model.suspensions[0].elements][-1] == "actuator"
    assert np.array_equal(plan.Qz, problem.Qz[:5, :5]) and np.array_equal(plan.z0, problem.z0[:5])

    def design(problem, lag):
        return MPC(ControllerParams(names=("mpc",), settings={"mpc": {"horizon": 0.2, "actuator_lag": lag}})).design(problem)

    ignoring = design(problem, "ignored")
    run = ignoring.run(problem)
    # its first command is the ideal car's mpc's from the same state; then the plant's lag shows
    ideal = design(plan, "planned").run(plan)
    assert run.u[0, 0] == pytest.approx(ideal.u[0, 0], rel=1e-12)
    assert np.abs(run.u[50:] - ideal.u[50:]).max() > 1.0
    planned = design(problem, "planned").run(problem)
    passive = problem.trajectory_cost(problem.simulate(None))
    assert problem.trajectory_cost(planned) < problem.trajectory_cost(run) < 0.2 * passive
    assert ignoring.info["actuator_lag"] == "ignored" and ignoring.info["solve_time"]["samples"] == 500
    # a car with no lag to ignore is refused, naming the setting, before anything is designed
    with pytest.raises(ConfigError, match=r"controllers\.mpc\.actuator_lag"):
        MPC(ControllerParams(names=("mpc",), settings={"mpc": {"actuator_lag": "ignored"}})).check(plan)


def test_the_python_comfort_planner_refuses_a_command_window():
    from ridecontrol.controllers.mpc import MPCSettings, PythonObjectiveMPCPolicy

    problem, policy = _mpc_with_a_rate_limit(5e4, comfort=True)
    with pytest.raises(ConfigError, match=r"suspension\.parameters.*command window"):
        PythonObjectiveMPCPolicy(problem, MPCSettings(horizon=0.2, sample_time=0.01), {})


def test_a_rate_limit_that_is_not_positive_is_refused_naming_the_field():
    for bad in (0.0, -1e4, "fast", float("inf")):
        with pytest.raises(ConfigError, match=r"suspension\.parameters\.lagged_actuator\.rate_limit"):
            _rate_limited(bad).model()


def test_simulate_and_compare_run_with_a_rate_limit(tmp_path, capsys):
    from ridecontrol.cli import main
    from ridecontrol.io import read_csv

    config = tmp_path / "lag.toml"
    config.write_text("""
[road]
kind = "iso8608"
road_class = "C"
speed = 20.0
seed = 1
n_waves = 200

[initial_state]
at_rest = true

[actuator]
u_max = 3000.0

[horizon]
T = 0.3
dt = 0.001

[suspension]
elements = ["bouc_wen", "linear_damper", "lagged_actuator"]

[suspension.parameters.lagged_actuator]
tau = 0.0106
rate_limit = 20000.0
""")
    assert main(["simulate", "--config", str(config), "--out", str(tmp_path / "sim")]) == 0
    assert main(["compare", "--config", str(config), "--out", str(tmp_path / "cmp"),
                 "--controllers", "passive,skyhook,optimal"]) == 0
    printed = capsys.readouterr().out
    assert "skyhook" in printed and "optimal" in printed
    for name in ("skyhook", "optimal"):
        run = read_csv(tmp_path / "cmp" / f"trajectory_{name}.csv")
        rate = np.abs(np.diff(run["fa"])) / 0.001
        assert rate.max() <= 20000.0 * (1 + 1e-9), name  # the file's digits: relative 1e-9
