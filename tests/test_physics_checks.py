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


class TestMeasuredRoads:
    """Local interpolants, and delayed copies of a measured road that start before it."""

    @pytest.fixture()
    def profile(self, tmp_path):
        t = np.arange(0.0, 2.0001, 0.01)
        h = 0.01 * np.sin(2 * np.pi * 1.3 * t) + 0.002 * np.cos(2 * np.pi * 7 * t)
        path = tmp_path / "p.csv"
        path.write_text("t,h\n" + "\n".join(f"{a:.17g},{b:.17g}" for a, b in zip(t, h)) + "\n")
        return path, t, h

    @pytest.mark.parametrize("interpolation", ["linear", "pchip", "akima"])
    def test_local_interpolants_do_not_look_ahead(self, profile, tmp_path, interpolation):
        from ridecontrol.roads import MeasuredRoad

        path, t, h = profile
        road = MeasuredRoad(file=str(path), interpolation=interpolation)
        assert np.allclose(road.h(t), h, atol=1e-15)
        h2 = h.copy()
        h2[150:] += 0.05  # change the profile from t = 1.5 s on
        changed = tmp_path / "q.csv"
        changed.write_text("t,h\n" + "\n".join(f"{a:.17g},{b:.17g}" for a, b in zip(t, h2)) + "\n")
        other = MeasuredRoad(file=str(changed), interpolation=interpolation)
        before = np.linspace(0.0, 1.45, 300)  # 50 ms and more ahead of the change: the same road
        assert np.array_equal(road.h(before), other.h(before)) and np.array_equal(road.hdot(before), other.hdot(before))
        cubic = MeasuredRoad(file=str(path)), MeasuredRoad(file=str(changed))
        assert not np.array_equal(cubic[0].h(before), cubic[1].h(before))  # the global spline looks ahead
        # hdot is the derivative of h
        mid = t[10:190] + 0.0037  # between samples
        eps = 1e-7
        slope = (road.h(mid + eps) - road.h(mid - eps)) / (2 * eps)
        assert np.allclose(road.hdot(mid), slope, atol=1e-5 if interpolation != "linear" else 1e-3)

    @pytest.mark.parametrize("delay", [0.02, 0.5])
    def test_a_delayed_measured_road_holds_its_first_sample(self, profile, delay):
        from ridecontrol.roads import DelayedRoad, MeasuredRoad

        path, t, h = profile
        for interpolation in ("cubic", "pchip"):
            late = DelayedRoad(MeasuredRoad(file=str(path), interpolation=interpolation), delay)
            early = np.linspace(0.0, delay, 20, endpoint=False)
            assert np.all(late.h(early) == h[0]) and np.all(late.hdot(early) == 0.0)
            assert late.h(np.array([delay + 0.3]))[0] == pytest.approx(np.interp(0.3, t, h), abs=1e-4)

    def test_preview_delay_and_road_delay_run_on_a_profile_that_starts_at_0(self, profile, tmp_path, capsys):
        import json

        from ridecontrol.cli import main

        path, _, _ = profile
        config = tmp_path / "c.toml"
        config.write_text(f'[road]\nkind = "measured"\nfile = "{path}"\n[horizon]\nT = 0.3\n'
                          '[initial_state]\nat_rest = true\n[controllers.mpc]\npreview_delay = 0.02\nhorizon = 0.05\n')
        assert main(["compare", "--config", str(config), "--controllers", "passive,mpc",
                     "--out", str(tmp_path / "o")]) == 0
        assert main(["preview", "--config", str(config), "--lengths", "0.01", "--out", str(tmp_path / "p")]) == 0
        err = capsys.readouterr().err
        assert "PCHIP" in err  # the preview study takes the local interpolant
        assert json.loads((tmp_path / "p" / "summary.json").read_text())


class TestComfortPoint:
    """ISO 2631 at the seat (configurable), and a_w above each axle reported beside it."""

    @pytest.mark.parametrize("seat_x", [0.0, 0.6, -1.0])
    def test_a_w_at_the_seat_and_above_each_axle(self, seat_x):
        from ridecontrol.analysis import ride_metrics
        from ridecontrol.analysis.iso2631 import wk_filter

        config = load_config(os.path.join(EXAMPLES, "comfort_halfcar_iso_c.toml")).with_values(
            {"horizon.T": 0.5, "vehicle.seat_x": seat_x})
        trajectory = config.problem().simulate()
        metrics = ride_metrics(trajectory)
        dt = config.horizon.dt
        v = config.model().vehicle
        seat = trajectory["body_acceleration"] - seat_x * trajectory["pitch_acceleration"]
        rms = lambda x: float(np.sqrt(np.mean(x ** 2)))
        assert metrics["wk_rms_body_acceleration"] == pytest.approx(rms(wk_filter(seat, dt)), rel=1e-12)
        for corner, lever in (("front", -v.a), ("rear", v.b)):
            point = trajectory["body_acceleration"] + lever * trajectory["pitch_acceleration"]
            assert metrics[f"wk_rms_body_acceleration_{corner}"] == pytest.approx(rms(wk_filter(point, dt)), rel=1e-12)
        quarter = ride_metrics(Config().replace(horizon=Horizon(T=0.5)).problem().simulate())
        assert not [k for k in quarter if k.startswith("wk_rms_body_acceleration_")]  # one corner: one a_w

    def test_compare_before_the_road_reaches_the_car_prints_no_share_of_a_zero_a_w(self, tmp_path, capsys):
        from ridecontrol.cli import main

        path = tmp_path / "c.toml"
        path.write_text('[model]\nkind = "half_car"\n[road]\nkind = "bump"\nspeed = 10.0\nstart = 5.0\n'
                        '[initial_state]\nat_rest = true\n[horizon]\nT = 0.2\ndt = 0.001\n')
        assert main(["compare", "--config", str(path), "--controllers", "passive,skyhook",
                     "--out", str(tmp_path / "o")]) == 0
        out = capsys.readouterr().out
        assert "above each axle" in out and "% vs passive" not in out

    @pytest.mark.parametrize("seat_x", [1.3, -1.5, "front"])
    def test_a_seat_off_the_body_is_refused(self, tmp_path, capsys, seat_x):
        from ridecontrol.cli import main

        path = tmp_path / "c.toml"
        value = f'"{seat_x}"' if isinstance(seat_x, str) else seat_x
        path.write_text(f'[model]\nkind = "half_car"\n[vehicle]\nseat_x = {value}\n')
        assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert "vehicle.seat_x" in err and "Traceback" not in err


class TestFailureMessages:
    """An OSError says what failed; a shutdown that fails after the results are written does not fail the run."""

    @pytest.mark.parametrize("error, words", [(TimeoutError(), "TimeoutError: no message"),
                                              (OSError(28, "No space left on device", "/x/results.csv"),
                                               "OSError: No space left on device (/x/results.csv)"),
                                              (ConnectionResetError("peer closed"), "ConnectionResetError: peer closed")])
    def test_an_os_error_names_what_failed(self, monkeypatch, capsys, error, words):
        from ridecontrol import cli
        from ridecontrol.commands import modal

        def fail(args):
            raise error

        monkeypatch.setattr(modal, "run", fail)
        assert cli.main(["modal"]) == 1
        err = capsys.readouterr().err
        assert words in err and "error: ;" not in err

    def test_shutdown_after_the_body(self, capsys):
        from ridecontrol.sweeps.cluster import _shut_down_after

        def close(timeout):
            raise TimeoutError()

        with _shut_down_after(close, 1.0, "the local cluster"):
            pass  # the results are written: a failed shutdown is a warning
        assert "warning: the local cluster did not shut down cleanly (TimeoutError" in capsys.readouterr().err
        with pytest.raises(ValueError):  # a failed body: its own error, not the shutdown's
            with _shut_down_after(close, 1.0, "the local cluster"):
                raise ValueError("case")

    def test_a_sweep_whose_cluster_times_out_on_shutdown_succeeds(self, tmp_path, monkeypatch, capsys):
        pytest.importorskip("dask.distributed")
        import distributed

        from ridecontrol.cli import main

        original = distributed.LocalCluster.close

        def close(self, *args, **kwargs):
            original(self, *args, **kwargs)
            raise TimeoutError()

        monkeypatch.setattr(distributed.LocalCluster, "close", close)
        path = tmp_path / "s.toml"
        path.write_text('[config.horizon]\nT = 0.1\n[work]\nkind = "simulate"\n[axes]\n"vehicle.m2" = [250.0, 300.0]\n')
        assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet"]) == 0
        err = capsys.readouterr().err
        assert "did not shut down cleanly" in err and "nothing was published" not in err
        assert (tmp_path / "o" / "results.csv").read_text().count("\n") == 3


class TestBenchmarkRecords:
    """The generated benchmark records have the benchmark's lengths."""

    def test_sweep_and_multisine_lengths(self):
        from ridecontrol.identification.generate import (BENCHMARK_MULTISINE_SAMPLES, BENCHMARK_SWEEP_SAMPLES,
                                                         benchmark_record)

        assert BENCHMARK_SWEEP_SAMPLES == 153000 and BENCHMARK_MULTISINE_SAMPLES == 8192
        sweep, _ = benchmark_record("sweep", noise=0.0)
        multisine, _ = benchmark_record(noise=0.0)
        assert sweep.n == 153000 and multisine.n == 8192
        assert benchmark_record("sweep", n=600)[0].n == 600  # adjustable
        docs = open(os.path.join(EXAMPLES, "..", "docs", "identification.md")).read()
        assert "153,000 samples" in docs


class TestSignalDispositions:
    """Tests that send signals set the dispositions they rely on: they hold under nohup too."""

    def test_ignored_signals_are_defaults_inside_and_restored_after(self):
        import signal
        import subprocess
        import sys

        from tests.conftest import SIGNALS_SENT, default_signals

        before = {sig: signal.getsignal(sig) for sig in SIGNALS_SENT}
        try:
            for sig in SIGNALS_SENT:  # as nohup and a script's background job leave them
                signal.signal(sig, signal.SIG_IGN)
            with default_signals():
                child = subprocess.run([sys.executable, "-c", "import signal, sys; print(*[int(signal.getsignal(s) "
                                        f"is signal.SIG_IGN) for s in {[int(s) for s in SIGNALS_SENT]}])"],
                                       capture_output=True, text=True, check=True)
                assert child.stdout.split() == ["0"] * len(SIGNALS_SENT)  # the child can be signalled
                assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
            assert all(signal.getsignal(sig) is signal.SIG_IGN for sig in SIGNALS_SENT)
        finally:
            for sig, handler in before.items():
                signal.signal(sig, handler)

    def test_a_sighup_under_nohup_still_interrupts_the_command(self, tmp_path):
        """The suite's own SIGHUP test, run with SIGHUP ignored in the runner (as under nohup)."""
        import signal
        import subprocess
        import sys

        code = ("import signal, sys, pytest\n"
                "signal.signal(signal.SIGHUP, signal.SIG_IGN)\n"
                "sys.exit(pytest.main(['-q', '-p', 'no:cacheprovider', 'tests/test_reliability.py::"
                f"test_a_signal_during_the_solve_keeps_a_complete_result_marked_not_converged[{int(signal.SIGHUP)}]']))\n")
        root = os.path.join(os.path.dirname(__file__), "..")
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root, timeout=600)
        assert proc.returncode == 0, proc.stdout[-2000:]
        assert "1 passed" in proc.stdout


class TestFigureLabels:
    """Figure labels are words and units, not docstrings or bare units; log-spaced axes are drawn on log scales."""

    def test_sweep_axis_labels_and_scales(self):
        from ridecontrol.plotting import plot_sweep
        from ridecontrol.sweeps import parse_sweep
        from ridecontrol.sweeps.outputs import _axis_label, _tex

        sweep = parse_sweep({"config": {"horizon": {"T": 0.1}}, "work": {"kind": "simulate"},
                             "axes": {"objective.tyre_load": [1e-4, 1e-3], "vehicle.m2": [250.0, 300.0],
                                      "horizon.dt": [0.001, 0.0005]}})
        for key in sweep.axes:
            label = _tex(_axis_label(sweep, key))
            assert len(label) < 80 and "**" not in label, label
        assert _tex(_axis_label(sweep, "objective.tyre_load")) == \
            "weight of the dynamic tyre load (objective.tyre_load) [1/(N$^{2}$ s)]"
        log = plot_sweep(np.geomspace(1e-4, 1e-3, 6), np.arange(6.0), x_label="w")
        linear = plot_sweep(np.linspace(1e-4, 1e-3, 6), np.arange(6.0), x_label="w")
        assert log.get_xscale() == "log" and linear.get_xscale() == "linear"

    @pytest.mark.parametrize("kind", ["half_car", "quarter_car"])
    def test_force_panels_name_the_force(self, kind):
        from ridecontrol.plotting import plot_signals

        config = Config.from_dict({"model": {"kind": kind}, "horizon": {"T": 0.05}})
        trajectory = config.problem().simulate()
        names = list(config.model().input_names)
        ax = plot_signals(trajectory, names)
        assert ax.get_ylabel().endswith("[N]") and len(ax.get_ylabel()) > 4
        if len(names) > 1:
            assert ax.get_ylabel() == "actuator force [N]"
