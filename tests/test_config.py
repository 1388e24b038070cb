"""Configuration: round trip, strict validation, property-based fuzzing of the loader."""

import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from ridecontrol.config import Config, load_config
from ridecontrol.params import Analysis, ConfigError, Horizon
from ridecontrol.results import SimulationDiverged


def test_default_toml_round_trips(paper):
    text = paper.to_toml()
    again = Config.from_dict(tomllib.loads(text))
    assert again.to_dict() == paper.to_dict()
    assert again.problem().cost(None) == paper.problem().cost(None)


def test_paper_data(paper):
    v = paper.model_params["vehicle"]
    assert (v.m1, v.m2, v.k1, v.k2, v.r1, v.r2) == (40, 300, 140000, 12000, 80, 800)
    assert paper.initial_state == (0.001, 0.002, 0.03, 0.04, 0.001)
    assert paper.horizon.n_steps == 5000 and paper.t_ss == 2.5


BAD = [
    ("[vehicle]\nm1 = 0.0", "vehicle.m1", "greater than 0"),
    ("[vehicle]\nm2 = -300.0", "vehicle.m2", "greater than 0"),
    ("[horizon]\ndt = 0.0", "horizon.dt", "greater than 0"),
    ("[horizon]\ndt = -0.001", "horizon.dt", "greater than 0"),
    ("[horizon]\nT = 5.0\ndt = 0.003", "horizon.dt", "whole number"),
    ("[vehicle]\nk1 = nan", "vehicle.k1", "finite"),
    ("[bouc_wen]\nbeta = inf", "bouc_wen.beta", "finite"),
    ("[weights]\nQu = nan", "weights.Qu", "finite"),
    ("[vehicle]\nmass = 1.0", "vehicle.mass", "unknown key"),
    ("[vehicles]\nm1 = 1.0", "vehicles", "unknown section"),
    ("[vehicle]\nm1 = \"40\"", "vehicle.m1", "valid number"),
    ("[vehicle]\nm1 = true", "vehicle.m1", "valid number"),
    ("[road]\namplitudes = 0.1", "road.amplitudes", "tuple"),
    ("[initial_state]\nx3 = 0.0", "initial_state.x3", "unknown key"),
    ("[model]\nkind = \"bicycle\"", "model.kind", "must be one of"),
    ("[analysis]\nt_ss = 9.0", "analysis.t_ss", "must be < T"),
    ("[bouc_wen]\np = 0.5", "bouc_wen.p", "greater than or equal to 1"),
    ("[weights]\nQz = -1.0", "weights.Qz", "positive semi-definite"),
    ("[controllers]\nmethod = \"newton\"\n[actuator]\nu_max = 3000.0", "controllers.method", "must be one of"),
]


@pytest.mark.parametrize("text,key,rule", BAD)
def test_bad_values_are_rejected_with_the_key(text, key, rule):
    with pytest.raises(ConfigError) as info:
        Config.from_dict(tomllib.loads(text))
    assert info.value.key == key
    assert rule in str(info.value)


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle\nm1 = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


# --- property-based: the loader never fails in any other way ---------------------------

KEYS = {
    "vehicle": ["m1", "m2", "k1", "k2", "r1", "r2", "mass"],
    "bouc_wen": ["alpha", "a", "beta", "gamma", "p", "q"],
    "road": ["kind", "amplitudes", "frequencies", "phases", "speed"],
    "initial_state": ["x1", "x2", "v1", "v2", "s", "x9"],
    "horizon": ["T", "dt", "N"],
    "weights": ["QT", "Qz", "Qu"],
    "analysis": ["t_ss"],
    "actuator": ["u_max"],
    "model": ["kind"],
    "nonsense": ["x"],
}

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.floats(min_value=1e-4, max_value=1e6),
    st.integers(min_value=-10**6, max_value=10**6),
)
values = st.one_of(
    numbers,
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(["harmonic", "flat", "quarter_car"]),
    st.lists(numbers, max_size=6),
    st.lists(st.lists(numbers, max_size=5), max_size=5),
    st.dictionaries(st.text(max_size=3), numbers, max_size=2),
)
documents = st.dictionaries(
    st.sampled_from(sorted(KEYS)),
    st.sampled_from(sorted(KEYS)).flatmap(lambda s: st.dictionaries(st.sampled_from(KEYS[s]), values, max_size=4)),
    max_size=4,
)


@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(documents)
def test_loader_raises_only_config_errors(document):
    try:
        config = Config.from_dict(document)
    except ConfigError as error:
        assert error.key is not None and str(error)
        event("rejected")
        return
    event("accepted")
    # An accepted configuration simulates to finite numbers or names the time it diverged.
    dt = config.horizon.dt
    short = config.replace(horizon=Horizon(T=dt * min(config.horizon.n_steps, 50), dt=dt), analysis=Analysis())
    try:
        problem = short.problem()
        trajectory = problem.simulate()
    except ConfigError:
        return
    except SimulationDiverged as error:
        event("diverged")
        assert 0 < error.t <= short.horizon.T * (1 + 1e-12)
        assert f"{error.t:.6g}" in str(error)
        return
    assert np.all(np.isfinite(trajectory.z))
    assert math.isfinite(problem.cost(None))
