"""The box-constrained QP of the control-limited Riccati step, against scipy."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from ridecontrol.kernels import box_qp, box_qp_gains


def random_problem(rng, n, scale=1.0):
    """An SPD ``H`` with condition number up to ~1e3, ``q`` and a box that cuts the unconstrained minimiser."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    H = Q @ np.diag(10.0 ** rng.uniform(-1.5, 1.5, n)) @ Q.T * scale
    H = 0.5 * (H + H.T)
    q = rng.standard_normal(n) * scale
    x_free = np.linalg.solve(H, -q)
    width = np.abs(x_free).max()
    lower = -width * rng.uniform(0.05, 1.2, n)
    upper = width * rng.uniform(0.05, 1.2, n)
    return H, q, lower, upper


def scipy_solution(H, q, lower, upper):
    """``min 1/2 x'Hx + q'x`` on the box as bounded least squares ``|R x + R^-T q|^2`` (``H = R'R``)."""
    R = np.linalg.cholesky(H).T
    return lsq_linear(R, -np.linalg.solve(R.T, q), bounds=(lower, upper), method="bvls", tol=1e-14).x


def solve(H, q, lower, upper, x0=None):
    n = len(q)
    x = np.zeros(n) if x0 is None else x0.copy()
    free, L, work = np.zeros(n, dtype=bool), np.zeros((n, n)), np.empty((5, n))
    ok = box_qp(H, q, lower, upper, x, free, L, work)
    return ok, x, free, L


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_box_qp_matches_scipy_and_meets_kkt(n):
    rng = np.random.default_rng(100 + n)
    active = 0
    for trial in range(200):
        H, q, lower, upper = random_problem(rng, n, scale=10.0 ** rng.uniform(-3, 3))
        x0 = rng.uniform(lower, upper) if trial % 2 else None
        ok, x, free, L = solve(H, q, lower, upper, x0)
        assert ok
        assert np.all(lower <= x) and np.all(x <= upper)
        ref = scipy_solution(H, q, lower, upper)
        value = lambda v: 0.5 * v @ H @ v + q @ v  # noqa: E731
        scale = np.abs(q).max() * np.abs(ref).max() + 1e-300
        assert value(x) <= value(ref) + 1e-12 * scale
        np.testing.assert_allclose(x, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())
        g = H @ x + q
        gscale = np.abs(q).max()
        # KKT: zero gradient on the free variables, pointing outwards at the clamped ones
        assert np.all(np.abs(g[free]) <= 1e-9 * gscale)
        at_lower, at_upper = ~free & (x <= lower), ~free & (x >= upper)
        assert np.all(at_lower | at_upper == ~free)
        assert np.all(g[at_lower] > 0) and np.all(g[at_upper] < 0)
        # L is the Cholesky factor of the free block
        nf = int(free.sum())
        if nf:
            Lf = np.tril(L[:nf, :nf])
            np.testing.assert_allclose(Lf @ Lf.T, H[np.ix_(free, free)], rtol=1e-12, atol=1e-12 * np.abs(H).max())
        active += nf < n
    assert active >= 100  # the boxes do cut


def test_box_qp_without_active_bounds_is_the_newton_step():
    rng = np.random.default_rng(7)
    H, q, _, _ = random_problem(rng, 2)
    ok, x, free, _ = solve(H, q, np.full(2, -np.inf), np.full(2, np.inf))
    assert ok and free.all()
    np.testing.assert_allclose(x, np.linalg.solve(H, -q), rtol=1e-12)


def test_box_qp_reports_an_indefinite_free_block():
    H = np.array([[1.0, 0.0], [0.0, -1.0]])
    ok, *_ = solve(H, np.array([1.0, 1.0]), np.full(2, -10.0), np.full(2, 10.0))
    assert not ok


def test_gains_are_zero_on_clamped_rows_and_the_newton_gain_on_free_ones():
    rng = np.random.default_rng(11)
    nz = 5
    for _ in range(50):
        H, q, lower, upper = random_problem(rng, 2)
        Qux = rng.standard_normal((2, nz))
        kff, K = np.zeros(2), np.full((2, nz), np.nan)
        free, L, work = np.zeros(2, dtype=bool), np.zeros((2, 2)), np.empty((5, 2))
        assert box_qp_gains(H, q, Qux, lower, upper, kff, K, free, L, work)
        np.testing.assert_allclose(kff, scipy_solution(H, q, lower, upper), rtol=1e-7, atol=1e-9)
        assert np.all(K[~free] == 0.0)
        if free.any():
            Hf = H[np.ix_(free, free)]
            np.testing.assert_allclose(K[free], -np.linalg.solve(Hf, Qux[free]), rtol=1e-10, atol=1e-12)
