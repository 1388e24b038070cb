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
