"""Taylor tests (order 2) of the Spencer MR damper's partials and of the semi-active problem's
gradient in the voltage command, each at a point checked to be away from the law's kinks.

The kinks: ``sign(z)`` and ``sign(w)`` (``w = xdot - ydot``) in the Bouc-Wen term and the driver's
saturation of the command to ``[0, v_max]``. Each test evaluates the law at every point the
check_gradient perturbations reach and asserts that no sign changes and the command stays inside
``(0, v_max)``: at a kink the Taylor remainder drops to first order in the step, and a test that
skipped this check could pass or fail by luck."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from ridecontrol.config import Config
from ridecontrol.elements.mr_damper import MRDamper, MRDamperParams, corner_scaling
from ridecontrol.gradcheck import check_gradient

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "semi_active_iso_c.toml"
STEPS = 1e-2 * 0.5 ** np.arange(8)   # check_gradient's default steps, named to check the kinks at each


def _reached(steps):
    """The multiples of the direction check_gradient evaluates: the Taylor steps and the central difference's."""
    return np.concatenate([[0.0], steps, -steps[-1:]])


class ElementAsProblem:
    """``J(x) = c . (f, ydot, zdot, udot)`` of the damper at ``x = (d, dd, v, y, z, u)``, its gradient
    from the element's partials: the interface check_gradient uses."""

    def __init__(self, element, weights):
        self.element, self.weights, self.p = element, weights, np.array(element.pack())

    def as_control(self, x):
        return np.array(x, dtype=float)

    def values(self, x):
        q = x[3:]
        e, p = self.element, self.p
        return np.array([e.force(x[0], x[1], x[2], q, 0, p, 0), *e.rates(x[0], x[1], x[2], q, 0, p, 0)])

    def cost(self, x):
        return float(self.weights @ self.values(x))

    def cost_and_gradient(self, x):
        e, p, q = self.element, self.p, x[3:]
        jac = np.vstack([e.force_partials(x[0], x[1], x[2], q, 0, p, 0),
                         np.reshape(e.rate_partials(x[0], x[1], x[2], q, 0, p, 0), (3, 6))])
        return self.cost(x), self.weights @ jac

    def signs(self, x):
        """``(sign z, sign w, v inside (0, v_max))`` at ``x``."""
        ydot = self.values(x)[1]
        return np.sign(x[4]), np.sign(x[1] - ydot), 0.0 < x[2] < self.element.params.v_max


@pytest.mark.parametrize("params", [MRDamperParams(), MRDamperParams(n=1.5, **corner_scaling(1500.0, 800.0))],
                         ids=["paper", "corner"])
def test_the_dampers_partials_pass_the_taylor_test_away_from_its_kinks(params):
    element = MRDamper(params)
    sx = params.stroke_scale
    # extending faster than y follows (w > 0), z at half its saturation, both command and filter mid-range
    z_max = sx * (params.A / (params.beta + params.gamma)) ** (1 / params.n)
    x = np.array([0.01 * sx, 0.2 * sx, 1.2, 0.005 * sx, 0.5 * z_max, 0.9])
    direction = np.array([0.003 * sx, 0.05 * sx, 0.3, 0.002 * sx, 0.002 * sx, 0.2])
    problem = ElementAsProblem(element, np.array([1.0, 1e3, 1e3, 1e3]))  # the rates' partials weigh with f's
    reached = {problem.signs(x + e * direction) for e in _reached(STEPS)}
    assert reached == {(1.0, 1.0, True)}, reached   # one smooth piece: z > 0, w > 0, 0 < v < v_max
    check = check_gradient(problem, x, direction, steps=STEPS)
    print(f"order {check.order:.4f}, relative error {check.relative_error:.2e}")
    assert abs(check.order - 2.0) < 0.05 and check.relative_error < 1e-7


class ParametersAsProblem:
    """``J(theta) = c . (f, ydot, zdot, udot)`` at a fixed ``x`` over the damper's 17 parameters, the
    gradient from ``param_partials`` (identification's sensitivities)."""

    def __init__(self, params, x, weights):
        self.names, self.x, self.weights = list(params.__dataclass_fields__), x, weights

    def as_control(self, theta):
        return np.array(theta, dtype=float)

    def element(self, theta):
        return MRDamper(MRDamperParams(**dict(zip(self.names, theta))))

    def cost(self, theta):
        return ElementAsProblem(self.element(theta), self.weights).cost(self.x)

    def cost_and_gradient(self, theta):
        element, x = self.element(theta), self.x
        rows = np.reshape(element.param_partials(x[0], x[1], x[2], x[3:], 0, np.array(element.pack()), 0, True),
                          (4, len(self.names)))
        return self.cost(theta), self.weights @ rows


def test_the_dampers_parameter_partials_pass_the_taylor_test_away_from_its_kinks():
    params = MRDamperParams(x0=0.02, n=1.5, **corner_scaling(1500.0, 800.0))
    sx = params.stroke_scale
    z_max = sx * (params.A / (params.beta + params.gamma)) ** (1 / params.n)
    x = np.array([0.01 * sx, 0.2 * sx, 1.2, 0.005 * sx, 0.5 * z_max, 0.9])
    weights = np.array([1.0, 1e3, 1e3, 1e3])
    problem = ParametersAsProblem(params, x, weights)
    theta = np.array([getattr(params, name) for name in problem.names])
    direction = 0.1 * theta * np.random.default_rng(5).uniform(-1.0, 1.0, theta.size)  # 10 % of each at most
    reached = {ElementAsProblem(problem.element(theta + e * direction), weights).signs(x) for e in _reached(STEPS)}
    assert reached == {(1.0, 1.0, True)}, reached
    check = check_gradient(problem, theta, direction, steps=STEPS)
    print(f"order {check.order:.4f}, relative error {check.relative_error:.2e}")
    assert abs(check.order - 2.0) < 0.05 and check.relative_error < 1e-7


def _semi_active_problem(T):
    """The example's semi-active quarter car (at rest on the ISO C road, input the voltage [V]) over ``T``,
    its cost the paper's weights on the mechanical states: the voltage enters J only through the damper."""
    data = tomllib.loads(EXAMPLE.read_text())
    data["horizon"]["T"] = T
    data["weights"] = {"Qz": [1e4] * 4 + [0.0] * 3, "QT": [1e4] * 4 + [0.0] * 3, "Qu": 1e-8}
    return Config.from_dict(data).problem()


def _kink_signs(problem, u):
    """``sign z`` and ``sign w`` at every evaluation of the damper's law in the RK4 sweep under ``u``: the
    grid state (stage 1) and stages 2-4 of each step, all with the step's command."""
    problem.cost_and_gradient(u)          # stores the stage states
    rollout = problem.last_rollout
    model = problem.model
    element = model.suspensions[0].elements[1]
    p, names = np.array(element.pack()), model.state_names
    states = np.concatenate([rollout.z[:-1, None, :], rollout.stages], axis=1).reshape(-1, model.n_states)
    commands = np.repeat(u[:, 0], 4)
    x1, x2, v1, v2, iq = (names.index(n) for n in ("x1", "x2", "v1", "v2", "mr_y"))
    d, dd = states[:, x2] - states[:, x1], states[:, v2] - states[:, v1]
    ydot = np.array([element.rates(d[i], dd[i], commands[i], states[i], iq, p, 0)[0] for i in range(len(d))])
    return np.sign(states[:, iq + 1]), np.sign(dd - ydot)


def test_the_semi_active_cost_gradient_in_the_voltage_passes_the_taylor_test_away_from_kinks():
    problem = _semi_active_problem(T=0.05)
    assert problem.model.signal_units["u"] == "V"
    n = problem.n_steps
    t = (np.arange(n) + 0.5) / n
    u = (1.1 + 0.4 * np.sin(2 * np.pi * t))[:, None]     # inside (0.7, 1.5) V
    direction = (0.1 * np.cos(2 * np.pi * t))[:, None]   # smooth, 0.1 V
    reached = [u + e * direction for e in _reached(STEPS)]
    assert all(r.min() > 0.0 and r.max() < 2.25 for r in reached)   # off the driver's saturation
    z_sign, w_sign = _kink_signs(problem, u)
    # z and w do change sign along the run (the damper reverses); the perturbations move no crossing past
    # an evaluation of the law, so every reached control lies on the base's smooth piece
    assert np.count_nonzero(np.diff(w_sign)) > 0
    for r in reached[1:]:
        z_r, w_r = _kink_signs(problem, r)
        assert np.array_equal(z_r, z_sign) and np.array_equal(w_r, w_sign)
    check = check_gradient(problem, u, direction, steps=STEPS)
    print(f"order {check.order:.4f}, relative error {check.relative_error:.2e}, "
          f"w changes sign {np.count_nonzero(np.diff(w_sign))} times over {4 * n} evaluations")
    assert abs(check.order - 2.0) < 0.05 and check.relative_error < 1e-7
