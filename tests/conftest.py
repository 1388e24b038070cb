import contextlib
import signal
from pathlib import Path

import numpy as np
import pytest

from ridecontrol.config import Config
from ridecontrol.params import BoucWenParams, Horizon


@pytest.fixture
def paper():
    """The paper's configuration."""
    return Config()


@pytest.fixture
def short_problem():
    """The paper's problem on a 0.5 s horizon: quick, same physics."""
    return Config().replace(horizon=Horizon(T=0.5, dt=0.001)).problem()


@pytest.fixture
def rng():
    return np.random.default_rng(20130285)


def config_with(**sections):
    """The paper's configuration with some sections replaced."""
    return Config().replace(**sections)


SMOOTH_BOUC_WEN = BoucWenParams(alpha=0.5, a=1.0, beta=0.0, gamma=100.0, p=2.0)
"""Bouc-Wen data without the sign() term and with an even integer exponent: a smooth
(polynomial) but still nonlinear right-hand side, for convergence-order tests."""


def write(folder, text: str, name: str) -> Path:
    """Write ``text`` to ``folder/name``; the path."""
    path = Path(folder) / name
    path.write_text(text)
    return path


def hidden(folder) -> list[str]:
    """Hidden entries (temporary folders, lock files, the manifest) in ``folder``."""
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


#: The signals the interrupt tests send, to this process or to the commands they start.
SIGNALS_SENT = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1",
                                                        "SIGUSR2", "SIGALRM") if hasattr(signal, name))


@contextlib.contextmanager
def default_signals():
    """The default disposition of every signal in :data:`SIGNALS_SENT` (SIGINT: KeyboardInterrupt)
    while the block runs, whatever the suite was started under (``nohup`` ignores SIGHUP, a
    background job of a script ignores SIGINT); a command started in the block inherits it. The
    dispositions before are restored afterwards."""
    previous = {sig: signal.getsignal(sig) for sig in SIGNALS_SENT}
    try:
        for sig in SIGNALS_SENT:
            signal.signal(sig, signal.default_int_handler if sig == signal.SIGINT else signal.SIG_DFL)
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


@pytest.fixture
def signal_dispositions():
    """:func:`default_signals` for the duration of a test that sends signals."""
    with default_signals():
        yield


def assert_vjp_and_dfdp_exact(model, z, u, w, A, B, rng):
    """The model's vjp is its Jacobians ``A, B`` transposed, and identification's df/dtheta matches
    a central difference in each physical parameter, at ``(z, u, w)``."""
    nz, nu = model.n_states, model.n_inputs
    lam, zbar, ubar = rng.standard_normal(nz), np.empty(nz), np.empty(nu)
    model.vjp(z, u, w, model.p, lam, zbar, ubar)
    np.testing.assert_allclose(zbar, A.T @ lam, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ubar, B.T @ lam, rtol=1e-12, atol=1e-12)
    P = np.empty((nz, len(model.parameters)))
    model.dfdp(z, u, w, model.p, P)
    values = model.parameter_values()
    for k, key in enumerate(model.parameters):
        step = 1e-6 * abs(values[key])
        f = [model.with_parameters({key: values[key] + s}).f(z, u, w) for s in (step, -step)]
        np.testing.assert_allclose(P[:, k], (f[0] - f[1]) / (2 * step), rtol=1e-5,
                                   atol=1e-6 * np.abs(f[0]).max(), err_msg=key)
