"""Physics and usability checks: starts at rest on the road, the dt advice, and more."""

import glob
import os

import numpy as np
import pytest

from ridecontrol.analysis.equilibrium import initial_tyre_load, rest_road_inputs, rest_state
from ridecontrol.analysis.validity import case_warnings, dividing_dt
from ridecontrol.config import Config, load_config
from ridecontrol.params import ConfigError, Horizon

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "examples")


class TestStartAtRest:
    """Every example and default starts at rest on its road, or is warned about; at_rest is checked."""

    @pytest.mark.parametrize("path", sorted(glob.glob(os.path.join(EXAMPLES, "*.toml"))))
    def test_every_example_starts_on_its_road(self, path):
        from ridecontrol.config import read_toml

        if "config" in read_toml(path) or "axes" in read_toml(path) or "study" in read_toml(path):
            return  # a sweep file: its base configuration is an example of its own
        config = load_config(path)
        problem = config.problem(horizon=Horizon(T=0.1, dt=config.horizon.dt))
        model = problem.model
        if model.static_tyre_loads is None:
            return
        load = initial_tyre_load(model, problem.z0, rest_road_inputs(model, problem.road))
        starts_off = [w for w in case_warnings(problem) if w.key == "initial_state"]
        # the paper's own initial state (halfcar.toml, paper_3kN.toml, mpc_late_preview.toml) is
        # the paper's data, a small offset from rest; every other example starts at rest
        assert np.all(np.abs(load) < 0.1 * np.asarray(model.static_tyre_loads)) and not starts_off, path

    @pytest.mark.parametrize("kind, road", [("quarter_car", {"kind": "iso8608", "road_class": "C", "speed": 20.0}),
                                            ("half_car", {"kind": "iso8608", "road_class": "D", "speed": 15.0}),
                                            ("quarter_car", {"kind": "harmonic", "amplitudes": [0.02],
                                                             "frequencies": [1.0], "phases": [1.0]})])
    def test_rest_is_static_equilibrium_and_zero_states_are_warned(self, kind, road):
        data = {"model": {"kind": kind}, "road": road, "horizon": {"T": 0.5}}
        rest = Config.from_dict(data | {"initial_state": {"at_rest": True}})
        model = rest.model()
        w0 = rest_road_inputs(model, rest.road)
        assert np.abs(w0[0]) > 1e-3  # the road does not start at 0
        assert np.allclose(model.f(rest.initial_state, np.zeros(model.n_inputs), w0), 0.0, atol=1e-9)
        assert np.allclose(initial_tyre_load(model, rest.initial_state, w0), 0.0, atol=1e-6)
        assert not [w for w in case_warnings(rest.problem()) if w.key == "initial_state"]
        zero = Config.from_dict(data | {"initial_state": dict.fromkeys(model.state_names, 0.0)})
        off = [w for w in case_warnings(zero.problem()) if w.key == "initial_state"]
        assert len(off) == 1 and "at_rest = true" in off[0].message and abs(off[0].value) > 100.0
        # a state set on a start at rest (a sweep axis, a fit) is that state changed from rest
        moved = rest.with_values({f"initial_state.{model.state_names[0]}": 0.01})
        assert moved.initial_state[0] == 0.01 and moved.initial_state[1:] == rest.initial_state[1:]
        assert Config.from_dict(rest.to_dict()).initial_state == rest.initial_state  # round trip

    @pytest.mark.parametrize("table, words", [({"at_rest": 1}, "true or false"),
                                              ({"at_rest": "yes"}, "true or false"),
                                              ({"at_rest": True, "x1": 0.0}, "no state values")])
    def test_bad_at_rest_is_refused_with_exit_2(self, tmp_path, capsys, table, words):
        from ridecontrol.cli import main

        with pytest.raises(ConfigError) as error:
            Config.from_dict({"initial_state": table})
        assert error.value.key == "initial_state.at_rest" and words in str(error.value)
        body = "\n".join(f"{k} = {str(v).lower() if isinstance(v, bool) else repr(v).replace(chr(39), chr(34))}"
                         for k, v in table.items())
        path = tmp_path / "c.toml"
        path.write_text(f"[initial_state]\n{body}\n")
        assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "o")]) == 2
        assert "initial_state.at_rest" in capsys.readouterr().err and not (tmp_path / "o").exists()


class TestDtAdvice:
    """The advised time step divides T, so that the loader accepts it."""

    @pytest.mark.parametrize("T, dt_max", [(5.0, 0.000883), (3.0, 0.00088), (1.7, 0.00031), (0.7, 1e-3 / 3),
                                           (2 ** 0.5, 1e-3), (10.0, 0.0123)])
    def test_the_advised_step_divides_T(self, T, dt_max):
        dt = dividing_dt(T, dt_max)
        assert dt <= dt_max and dt > 0.09 * dt_max
        Horizon(T=T, dt=dt)  # accepted

    def test_the_warning_advises_a_step_that_loads(self):
        config = load_config(os.path.join(EXAMPLES, "comfort_iso_c.toml"))
        (warning,) = [w for w in case_warnings(config.problem()) if w.key == "horizon.dt"]
        advised = float(warning.message.split("reduce dt to ")[1].split(" s")[0])
        assert advised == 0.0008
        Horizon(T=config.horizon.T, dt=advised)
