"""The fast paths of the compiled kernels: caching, the pow shortcut, the Jacobian-transpose sweep."""

import importlib
from pathlib import Path

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from ridecontrol import kernels
from ridecontrol.config import Config
from ridecontrol.kernels import riccati, rk4
from ridecontrol.kernels.jit import PackageSourceLocator
from ridecontrol.elements import bouc_wen
from ridecontrol.elements.compile import cache_dir
from ridecontrol.models import HalfCar, QuarterCar
from ridecontrol.models import bouc_wen_benchmark
from ridecontrol.params import BoucWenParams, Horizon


def _dispatchers(module):
    return {name: obj for name, obj in vars(module).items() if isinstance(obj, CPUDispatcher)}


_MODULES = [importlib.import_module(f"ridecontrol.kernels.{name}")
            for name in ("rk4", "closed_loop", "riccati", "boxqp", "outputs", "sensitivity", "mpc")]
_MODULES += [importlib.import_module(f"ridecontrol.elements.{name}")
             for name in ("bouc_wen", "linear_spring", "linear_damper", "bump_stop", "actuator", "corner")]
_MODULES += [bouc_wen_benchmark]


@pytest.mark.parametrize("module", _MODULES, ids=lambda m: m.__name__)
def test_every_compiled_function_keys_its_cache_on_the_package(module):
    # What a second process compiles is counted in test_jit_cache.py; this finds the function
    # that was compiled with numba's own decorator, whose cache would go stale on a callee's edit.
    found = _dispatchers(module)
    assert found, "no compiled functions found"
    unsound = [name for name, f in found.items() if not isinstance(f._cache._impl.locator, PackageSourceLocator)]
    assert not unsound, f"compiled without ridecontrol.kernels.jit.njit: {unsound}"


@pytest.mark.parametrize("car", [QuarterCar, HalfCar], ids=lambda c: c.name)
def test_a_cars_functions_are_cached_beside_a_module_named_by_its_sources_hash(car):
    # The generated module's name carries the hash of the package and of its own text, so numba's
    # usual per-file cache of it cannot outlive a change to any source it calls.
    module = car()._compiled()
    path = Path(module.__file__)
    assert path.parent == cache_dir() and len(path.stem.rsplit("_", 1)[-1]) == 20
    found = {name: f for name, f in _dispatchers(module).items() if f.py_func.__module__ == module.__name__}
    assert {"rhs", "jac", "vjp", "dfdp", "suspension_force"} <= set(found)
    for name, f in found.items():
        assert Path(f._cache._impl.locator._py_file) == path, name


@pytest.mark.parametrize("e", [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 0.3, 2.3, 4.5, 7.0])
def test_abs_pow_matches_pow(e):
    x = np.array([-1.7, -0.3, -1e-3, 0.0, 2e-6, 0.01, 0.5, 3.0])
    got = np.array([bouc_wen.abs_pow(v, e) for v in x])
    np.testing.assert_allclose(got, np.abs(x) ** e, rtol=4e-16 * 8, atol=0.0)


def _jac_transpose(model, z, u, w, lam):
    A, B = model.jacobians(z, u, w)
    return A.T @ lam, B.T @ lam


@pytest.mark.parametrize("s, dd", [(0.003, 0.2), (-0.002, 0.1), (0.0, 0.3), (0.004, 0.0), (-0.01, -0.5)])
def test_vjp_is_the_jacobian_transposed(s, dd):
    model = Config().model()
    rng = np.random.default_rng(1)
    z = np.array([0.01, 0.01 + 0.0, -0.1, -0.1 + dd, s])
    u, w, lam = np.array([120.0]), np.array([0.02, 0.3]), rng.normal(size=5)
    zbar, ubar = np.empty(5), np.empty(1)
    model.vjp(z, u, w, model.p, lam, zbar, ubar)
    zbar_ref, ubar_ref = _jac_transpose(model, z, u, w, lam)
    np.testing.assert_allclose(zbar, zbar_ref, rtol=1e-14, atol=1e-14 * np.abs(zbar_ref).max())
    np.testing.assert_allclose(ubar, ubar_ref, rtol=1e-14)


def _short_problem(**bouc_wen):
    config = Config()
    if bouc_wen:
        config = config.replace(bouc_wen=BoucWenParams(**bouc_wen))
    return config.problem(horizon=Horizon(T=0.5))


@pytest.mark.parametrize("bouc_wen", [{}, {"p": 1.7}], ids=["p=2.5", "p=1.7 (pow)"])
def test_both_reverse_sweeps_give_the_same_gradient(bouc_wen):
    problem = _short_problem(**bouc_wen)
    u = np.random.default_rng(2).normal(0.0, 300.0, problem.control_shape)
    _, g_vjp = problem.cost_and_gradient(u)
    G = np.empty_like(g_vjp)
    kernels.adjoint_dense(problem.model.jac, problem._Z, problem._Y, u, problem.W, problem.model.p, problem.dt,
                    problem.QT, problem.Qz, problem.Qu, *problem._no_stage_gradients, G)
    np.testing.assert_allclose(g_vjp, G, rtol=1e-12, atol=1e-13 * np.abs(G).max())


def test_gradient_matches_central_differences():
    problem = _short_problem()
    rng = np.random.default_rng(3)
    u = rng.normal(0.0, 300.0, problem.control_shape)
    _, g = problem.cost_and_gradient(u)
    for k in (0, 97, 250, 499):
        # J is nearly quadratic in u: a large step keeps truncation small and roundoff
        # (J ~ 1e3 against dJ/du ~ 1e-2) far below the tolerance.
        e = np.zeros_like(u)
        h = 0.1
        e[k, 0] = h
        fd = (problem.cost(u + e) - problem.cost(u - e)) / (2 * h)
        assert fd == pytest.approx(g[k, 0], rel=1e-6, abs=1e-9 * np.abs(g).max())


def test_forward_reports_the_first_non_finite_step():
    problem = _short_problem()
    U = np.zeros(problem.control_shape)
    U[100:, 0] = 1e300
    Z = np.empty((problem.n_steps + 1, 5))
    failed = kernels.forward(problem.model.rhs, problem.z0, U, problem.W, problem.model.p, problem.dt, Z,
                             np.empty((0, 3, 5)))
    assert failed == 100


def test_a_sized_kernels_cache_key_names_its_sizes_and_the_kernels_it_calls():
    # a closure's disk-cache key: its sizes and the compiled functions in its cells, by name and
    # code (numba's own key pickles a dispatcher with a random id: no second process would find it)
    from ridecontrol.kernels.riccati import lq_sweep, sized_lq_sweep, sized_riccati_sweep_boxed

    def key(dispatcher):
        return dispatcher._cache._index_key(dispatcher.signatures[0], dispatcher.targetctx.codegen())

    assert len({key(sized_lq_sweep(5, 1)), key(sized_lq_sweep(6, 1)), key(lq_sweep)}) == 3
    assert key(sized_riccati_sweep_boxed(5, 1)) != key(sized_riccati_sweep_boxed(6, 1))
    assert key(sized_riccati_sweep_boxed(5, 1)) != key(riccati.riccati_sweep_boxed)
    assert key(sized_riccati_sweep_boxed(5, 1)) == key(sized_riccati_sweep_boxed(5, 1))
