"""Modal analysis against an independent eigen-analysis of the linear 2-DOF system."""

import numpy as np
import pytest
from scipy.linalg import eig

from ridecontrol.analysis import mode_shapes, modes
from ridecontrol.models import QuarterCar
from ridecontrol.params import BoucWenParams, QuarterCarParams


def two_dof_modes(v: QuarterCarParams, k2_eff: float):
    """Quadratic eigenproblem (lam^2 M + lam C + K) q = 0 solved as a generalised problem."""
    M = np.diag([v.m1, v.m2])
    C = np.array([[v.r1 + v.r2, -v.r2], [-v.r2, v.r2]])
    K = np.array([[v.k1 + k2_eff, -k2_eff], [-k2_eff, k2_eff]])
    Z, I = np.zeros((2, 2)), np.eye(2)
    lam = eig(np.block([[Z, I], [-K, -C]]), np.block([[I, Z], [Z, M]]), right=False)
    lam = lam[lam.imag > 0]
    order = np.argsort(np.abs(lam))
    return np.abs(lam[order]) / (2 * np.pi), -lam[order].real / np.abs(lam[order])


@pytest.mark.parametrize("bouc_wen", [BoucWenParams(), BoucWenParams(alpha=0.2, a=0.7), BoucWenParams(alpha=1.0)])
def test_modes_match_linear_two_dof(bouc_wen):
    model = QuarterCar(QuarterCarParams(), bouc_wen)
    found = modes(model)
    assert len(found) == 2
    f_ref, zeta_ref = two_dof_modes(model.vehicle, model.vehicle.k2 * (bouc_wen.alpha + (1 - bouc_wen.alpha) * bouc_wen.a))
    np.testing.assert_allclose([m.frequency_hz for m in found], f_ref, rtol=1e-10)
    np.testing.assert_allclose([m.damping_ratio for m in found], zeta_ref, rtol=1e-10)


def test_paper_modes_are_near_road_frequencies():
    f = [m.frequency_hz for m in modes(QuarterCar())]
    assert 0.8 < f[0] < 1.2 and 8.0 < f[1] < 12.0  # the paper's road excites both (1 and 10 Hz)


def test_linearised_model_has_conserved_hysteretic_combination():
    """s - a*d is conserved by the linearised model: a zero eigenvalue, with left eigenvector e_s - a (e_x2 - e_x1)."""
    model = QuarterCar()
    A, B = model.linearise()
    a = model.bouc_wen.a
    left = np.array([a, -a, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(left @ A, 0.0, atol=1e-12)
    np.testing.assert_allclose(left @ B, 0.0, atol=1e-12)


def test_mode_shapes_solve_the_quadratic_eigenproblem_of_the_two_dof_system():
    """(lam^2 M + lam C + K) x = 0 for each mode's eigenvalue; its null vector, scaled like the
    returned shape (largest displacement 1), has the shape as its real part."""
    model = QuarterCar()
    v, kl = model.vehicle, model.linear_suspension_stiffness
    M = np.diag([v.m1, v.m2])
    C = np.array([[v.r1 + v.r2, -v.r2], [-v.r2, v.r2]])
    K = np.array([[v.k1 + kl, -kl], [-kl, kl]])
    shapes = mode_shapes(model)
    assert len(shapes) == 2
    for mode, shape in zip(modes(model), shapes):
        w = 2 * np.pi * mode.frequency_hz
        lam = w * (-mode.damping_ratio + 1j * np.sqrt(1 - mode.damping_ratio**2))
        _, _, vh = np.linalg.svd(lam**2 * M + lam * C + K)
        x = vh[-1].conj()
        x = x / x[np.argmax(np.abs(x))]
        assert np.allclose([shape["x1"], shape["x2"]], x.real, atol=1e-8)
    assert abs(shapes[0]["x2"]) == 1.0 and abs(shapes[0]["x1"]) < 0.1  # body bounce
    assert abs(shapes[1]["x1"]) == 1.0 and abs(shapes[1]["x2"]) < 0.1  # wheel hop


_SUSPENSIONS = [None, ("bouc_wen", "linear_damper", "lagged_actuator"),
                ("linear_spring", "linear_damper", "bump_stop", "actuator"), ("linear_spring", "mr_damper")]


def _models() -> list:
    from ridecontrol.elements import SuspensionParams
    from ridecontrol.models import MODELS

    found = []
    for name, cls in MODELS.items():
        if "suspension" not in cls.sections:
            found.append(pytest.param(cls(), id=name))
            continue
        vehicle = cls.sections["vehicle"](bump_stop_travel=0.05)
        found += [pytest.param(cls(vehicle=vehicle, suspension=SuspensionParams(elements=elements)),
                               id=f"{name}-{'+'.join(elements or ('default',))}") for elements in _SUSPENSIONS]
    return found


@pytest.mark.parametrize("model", _models())
def test_plain_python_linearisation_is_the_compiled_jacobian(model):
    """linearise() runs the Jacobian's code as plain Python: the compiled Jacobian's A, B at rest,
    and at any other point too (the same code, not a second derivation)."""
    rest = [np.zeros(n) for n in (model.n_states, model.n_inputs, len(model.road_input_names))]
    A, B = model.linearise()
    A_jit, B_jit = model.jacobians(*rest)
    np.testing.assert_allclose(A, A_jit, rtol=1e-12, atol=1e-12 * np.abs(A_jit).max())
    np.testing.assert_allclose(B, B_jit, rtol=1e-12, atol=1e-12 * np.abs(B_jit).max())
    rng = np.random.default_rng(3)
    point = [0.01 * rng.standard_normal(len(x)) for x in rest]
    for plain_part, jit_part in zip(model.jacobians(*point, plain=True), model.jacobians(*point)):
        np.testing.assert_allclose(plain_part, jit_part, rtol=1e-12, atol=1e-12 * np.abs(jit_part).max())


_NO_KERNEL_PROBE = """
import gc, sys
from ridecontrol.cli import main
status = main(sys.argv[1:])
from numba.core.dispatcher import Dispatcher
used = sorted(d.py_func.__qualname__ for d in gc.get_objects() if isinstance(d, Dispatcher) and d.overloads)
print(status, used, sorted(m for m in sys.modules if m.startswith("rc_")), file=sys.__stdout__)
"""


@pytest.mark.parametrize("argv", [["modal"], ["modal", "--json", "--config", "examples/halfcar.toml"],
                                  ["modal", "--config", "examples/comfort_halfcar_iso_c.toml"],  # at rest, [objective]
                                  ["config"], ["config", "--config", "examples/comfort_iso_c.toml"]])
def test_modal_and_config_run_no_compiled_code(argv):
    """A dispatcher that was compiled or loaded from numba's cache has an overload; a car's compiled
    functions live in a generated module named rc_*: neither happens in modal or config."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    done = subprocess.run([sys.executable, "-c", _NO_KERNEL_PROBE, *argv], cwd=root, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "0 [] []", done.stdout
