"""Metric windows (``[analysis] metrics_from``, ``--from``), figure formats (``--format``) and what the
figures show: the window, the zoom column, steady-state hysteresis loops, the compare bar charts,
the gradient norm (angles in degrees: tests/test_half_car.py)."""

import json

import numpy as np
import pytest

from ridecontrol.analysis import ride_metrics
from ridecontrol.cli import main
from ridecontrol.comparison import COLUMNS
from ridecontrol.config import Config
from ridecontrol.io import read_csv
from ridecontrol.params import ConfigError, Horizon
from ridecontrol.plotting import (ZOOM_SECONDS, comparison_figure, convergence_figure, optimum_figures,
                                  response_figure, zoom_window)

from .test_cli import SHORT, short_config  # noqa: F401  (the fixture: the paper's case over 0.5 s)


def summary(folder) -> dict:
    return json.loads((folder / "summary.json").read_text())


# --- the window ---------------------------------------------------------------------------


def test_the_window_is_a_validated_configuration_key():
    assert Config().metrics_from == 0.0
    assert Config.from_dict({"analysis": {"metrics_from": 2.0}}).metrics_from == 2.0
    assert Config.from_dict({"analysis": {"metrics_from": 4.999}}).metrics_from == 4.999  # the last step
    for value, words in ((-0.1, "greater than or equal to 0"), (5.0, "must be < T = 5.0 s"),
                         (4.9995, "at most T - dt = 4.999 s"), (float("nan"), "finite")):
        with pytest.raises(ConfigError) as error:
            Config.from_dict({"analysis": {"metrics_from": value}})
        assert error.value.key == "analysis.metrics_from" and words in error.value.rule


def test_the_window_is_documented_in_the_configuration(capsys):
    assert main(["config"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("metrics_from"))
    assert line.startswith("metrics_from = 0.0  # ") and "--from" in line and "[s]" in line


def test_metrics_over_the_window_are_those_of_its_samples(tmp_path, short_config):
    out = tmp_path / "sim"
    assert main(["simulate", "--config", str(short_config), "--from", "0.3", "--out", str(out)]) == 0
    s = summary(out)
    assert s["metrics_window"] == {"t_from": 0.3, "t_to": 0.5, "unit": "s"}
    table = read_csv(out / "trajectory.csv")
    late = table["t"] >= 0.3 - 1e-12
    assert s["ride"]["max_suspension_travel"] == pytest.approx(np.abs(table["x2"] - table["x1"])[late].max(), rel=1e-8)
    whole = read_csv(out / "trajectory.csv")  # the record itself is whole: only the metrics are windowed
    assert whole["t"][0] == 0.0 and len(whole["t"]) == 501


def test_the_default_window_keeps_every_number(tmp_path, short_config):
    assert main(["simulate", "--config", str(short_config), "--out", str(tmp_path / "a")]) == 0
    assert main(["simulate", "--config", str(short_config), "--from", "0", "--out", str(tmp_path / "b")]) == 0
    trajectory = Config().replace(horizon=Horizon(T=0.5)).problem().simulate()
    assert summary(tmp_path / "a")["ride"] == summary(tmp_path / "b")["ride"] == ride_metrics(trajectory)
    assert summary(tmp_path / "a")["metrics_window"]["t_from"] == 0.0


@pytest.mark.parametrize("value, words", [("-1", "must be >= 0, got -1"), ("0.5", "must be < T = 0.5 s"),
                                          ("nan", "finite")])
def test_a_bad_window_is_refused_naming_the_option(tmp_path, capsys, short_config, value, words):
    out = tmp_path / "out"
    assert main(["simulate", "--config", str(short_config), "--from", value, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "error: --from: " in err and words in err
    assert not out.exists()


def test_a_bad_window_in_the_configuration_names_the_key(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(SHORT + "[analysis]\nmetrics_from = 0.7\n")
    assert main(["compare", "--config", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "error: analysis.metrics_from: must be < T = 0.5 s (at most T - dt = 0.499 s" in err and "got 0.7" in err


@pytest.mark.parametrize("command", ["simulate", "optimize", "reproduce", "compare", "robustness"])
def test_every_command_with_metrics_takes_the_window(tmp_path, short_config, command):
    extra = ["--quiet"] if command in ("optimize", "reproduce") else []
    out = tmp_path / "out"
    assert main([command, "--config", str(short_config), "--from", "0.2", "--out", str(out), *extra]) == 0
    assert summary(out)["metrics_window"] == {"t_from": 0.2, "t_to": 0.5, "unit": "s"}


def test_compare_takes_its_metrics_over_the_window(tmp_path, short_config):
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(short_config), "--controllers", "passive,skyhook", "--from", "0.25",
                 "--out", str(out)]) == 0
    rows = {r["controller"]: r for r in read_csv_rows(out / "comparison.csv")}
    for name in ("passive", "skyhook"):
        table = read_csv(out / f"trajectory_{name}.csv")
        late = table["t"] >= 0.25 - 1e-12
        peak = np.abs(table["u"][late]).max()
        assert float(rows[name]["peak_force"]) == pytest.approx(peak, rel=1e-8, abs=1e-12)
        assert float(rows[name]["max_suspension_travel"]) == pytest.approx(
            np.abs(table["x2"] - table["x1"])[late].max(), rel=1e-8)
    problem = Config().replace(horizon=Horizon(T=0.5)).problem()
    passive = problem.simulate()
    assert float(rows["passive"]["rms_body_acceleration"]) != ride_metrics(passive)["rms_body_acceleration"]
    assert float(rows["passive"]["J"]) == pytest.approx(problem.trajectory_cost(passive), rel=1e-9)  # J: the horizon


def read_csv_rows(path):
    import csv

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_sweep_works_take_the_window_of_their_configuration():
    from ridecontrol.sweeps.works import WORKS

    config = Config().replace(horizon=Horizon(T=0.5)).with_values({"analysis.metrics_from": 0.3})
    metrics = WORKS["simulate"].run(config, WORKS["simulate"].options())
    expected = ride_metrics(config.problem().simulate(), t_from=0.3)
    assert {k: metrics[k] for k in expected} == expected
    assert expected != ride_metrics(config.problem().simulate())


# --- formats ------------------------------------------------------------------------------

MAGIC = {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml"}


@pytest.mark.parametrize("command, figures", [
    ("simulate", ["response"]),
    ("optimize", ["cost_history", "control", "displacements", "hysteresis"]),
    ("reproduce", ["cost_history", "control", "displacements", "hysteresis"]),
    ("compare", ["comparison"]),
    ("robustness", ["robustness"]),
    ("frequency", ["transmissibility"]),
])
@pytest.mark.parametrize("fmt", ["pdf", "svg"])
def test_every_command_writes_its_figures_in_the_format_asked(tmp_path, short_config, command, figures, fmt):
    extra = ["--quiet"] if command in ("optimize", "reproduce") else []
    out = tmp_path / "out"
    assert main([command, "--config", str(short_config), "--format", fmt.upper() if fmt == "svg" else fmt,
                 "--out", str(out), *extra]) == 0
    for name in figures:
        assert (out / f"{name}.{fmt}").read_bytes()[:len(MAGIC[fmt])] == MAGIC[fmt]
    assert not list(out.glob("*.png"))


@pytest.mark.parametrize("command", ["simulate", "optimize", "reproduce", "compare", "robustness", "frequency"])
def test_an_unknown_format_is_refused_before_anything_runs(tmp_path, capsys, short_config, command):
    out = tmp_path / "out"
    assert main([command, "--config", str(short_config), "--format", "jpg", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "error: --format: must be one of png, pdf, svg, got 'jpg'" in err
    assert not out.exists()


def test_the_sweep_refuses_an_unknown_format(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[work]\nkind = "simulate"\n[axes]\n"vehicle.m2" = [250.0, 300.0]\n')
    assert main(["sweep", str(sweep), "--format", "gif", "--out", str(tmp_path / "out")]) == 2
    assert "error: --format: must be one of png, pdf, svg" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# --- what the figures show ----------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_optimum():
    problem = Config().problem()
    return problem.solve(), problem.simulate()


def test_the_zoom_window_is_the_last_second_of_a_long_record():
    assert zoom_window(np.linspace(0, 5, 5001)) == (5.0 - ZOOM_SECONDS, 5.0)
    assert zoom_window(np.linspace(0, 5, 5001), t_from=3.5) is None  # 1.5 s left: readable as it is
    assert zoom_window(np.linspace(0, 2, 2001)) is None


def lines_x(ax):
    return np.concatenate([line.get_xdata() for line in ax.get_lines()])


def test_time_histories_show_the_window_and_a_zoom(paper_optimum):
    result, uncontrolled = paper_optimum
    figures = optimum_figures(result, uncontrolled, t_ss=2.5, t_from=1.0)
    fig = figures["displacements"]
    mains, zooms = fig.axes[0::2], fig.axes[1::2]
    assert len(mains) == len(zooms) == 2
    for main_ax, zoom_ax in zip(mains, zooms):
        assert lines_x(main_ax).min() == pytest.approx(1.0) and lines_x(main_ax).max() == pytest.approx(5.0)
        x = lines_x(zoom_ax)
        assert x.min() == pytest.approx(4.0) and x.max() == pytest.approx(5.0)
        assert zoom_ax.get_xlim() == pytest.approx((4.0, 5.0))
        assert zoom_ax.get_ylim() == main_ax.get_ylim()  # the same scale: a zoom in time only
    assert "zoom" in zooms[0].get_title()


def test_hysteresis_loops_show_the_steady_state_only(paper_optimum):
    result, uncontrolled = paper_optimum
    for t_from, steady in ((0.0, 2.5), (3.0, 3.0)):
        ax = optimum_figures(result, uncontrolled, t_ss=2.5, t_from=t_from)["hysteresis"].axes[0]
        d = uncontrolled["deflection"][uncontrolled.t >= steady - 1e-12]
        assert np.array_equal(ax.get_lines()[0].get_xdata(), d)
        assert f"t >= {steady:g} s" in ax.get_title()


def test_the_convergence_figure_shows_the_gradient_norm_on_a_log_scale(paper_optimum):
    result, _ = paper_optimum
    ax = convergence_figure(result).axes[2]
    assert ax.get_yscale() == "log" and "dJ/du" in ax.get_ylabel()
    assert np.array_equal(ax.get_lines()[0].get_ydata(), result.grad_norm_history)


def test_compare_draws_its_table_as_bars_beside_the_histories():
    from ridecontrol.comparison import compare
    from ridecontrol.controllers import build_controllers

    config = Config().replace(horizon=Horizon(T=3.0))
    problem = config.problem()
    evaluations = compare(problem, build_controllers(config.sections["controllers"], ["passive", "skyhook"]))
    rows = {e.label: e.row() for e in evaluations}
    fig = comparison_figure({e.label: e.trajectory for e in evaluations}, "t", rows, COLUMNS)
    bars = [ax for ax in fig.axes if ax.get_visible() and ax.patches]
    titles = [ax.get_title() for ax in bars]
    assert any(t.startswith("cost $J$") for t in titles) and any("mean actuator power [W]" in t for t in titles)
    power = next(ax for ax in bars if "mean actuator power" in ax.get_title())
    widths = sorted(p.get_width() for p in power.patches)
    assert widths == pytest.approx(sorted(r["mean_power"] for r in rows.values()))
    contact = next(ax for ax in bars if "tyre contact" in ax.get_title())
    assert "[%]" in contact.get_title()
    assert max(p.get_width() for p in contact.patches) == pytest.approx(
        100 * max(r["contact_loss_fraction"] for r in rows.values()))
    # passive has no force: the actuator panels still show skyhook's; a metric zero for all has no panel
    assert not any("force bound" in t for t in titles)


def test_the_preview_figure_keeps_one_scale_per_quantity_and_spreads_the_short_previews():
    from ridecontrol.commands.preview import figure

    lengths = [0.001, 0.002, 0.005, 0.01, 0.1, 1.0]
    # the configured road's J spans decades, the ISO road's does not: the scale must not follow the data
    curves = {"configured": [{"preview_s": x, "J": 1e5 / (1 + 100 * x), "wk_rms_body_acceleration": 10 - x}
                             for x in lengths],
              "iso8608": [{"preview_s": x, "J": 300 - x, "wk_rms_body_acceleration": 1.4 - 0.1 * x} for x in lengths]}
    refs = {road: {"passive": {"J": 2e5, "wk_rms_body_acceleration": 9.0},
                   "lqr": {"J": 9e4, "wk_rms_body_acceleration": 10.8},
                   "optimal": {"J": 1e3, "wk_rms_body_acceleration": 9.7}} for road in curves}
    fig = figure(curves, refs, {"configured": "harmonic", "iso8608": "ISO"})
    fig.canvas.draw()
    top, bottom = fig.axes[:2], fig.axes[2:]
    assert [ax.get_yscale() for ax in top] == ["log", "log"]
    assert [ax.get_yscale() for ax in bottom] == ["linear", "linear"]
    assert "cost $J$ [-]" in top[0].get_ylabel()
    assert "Wk-weighted RMS body" in bottom[0].get_ylabel() and "[m/s$^2$]" in bottom[0].get_ylabel()
    assert not any("(Wk)" in ax.get_ylabel() for ax in fig.axes)
    for ax in fig.axes:
        assert ax.get_xscale() == "log"
        # the short previews are apart: 1 ms to 10 ms spans a third of the axis (1 ms to 1 s)
        x0, x1 = ax.transData.transform([(0.001, 1.0), (0.01, 1.0)])[:, 0]
        width = ax.bbox.width
        assert (x1 - x0) / width > 0.25
    legend = fig.legends[0]
    assert [t.get_text() for t in legend.get_texts()] == ["mpc", "passive", "lqr (no preview)",
                                                         "optimal (the whole road known)"]
    assert not any(ax.get_legend() for ax in fig.axes)  # the legend is outside every panel


def test_the_preview_figure_of_a_car_that_rolls_adds_a_roll_row():
    from ridecontrol.commands.preview import figure

    lengths = [0.01, 0.1, 0.5]
    point = lambda x, roll: {"preview_s": x, "J": 1e4 / (1 + x), "wk_rms_body_acceleration": 1 - x,  # noqa: E731
                             **({"rms_roll_acceleration": 2 - x, "we_rms_roll_acceleration": 1 - x} if roll else {})}
    refs = {name: {"J": 1e4 * f, "wk_rms_body_acceleration": 0.5 * f, "rms_roll_acceleration": 1.1 * f,
                   "we_rms_roll_acceleration": 0.6 * f} for name, f in (("passive", 1.0), ("lqr", 1.0), ("optimal", 0.2))}
    rolls = figure({"configured": [point(x, True) for x in lengths], "iso8608": [point(x, True) for x in lengths]},
                   {"configured": refs, "iso8608": refs}, {"configured": "two tracks", "iso8608": "ISO"})
    rolls.canvas.draw()
    assert len(rolls.axes) == 6
    bottom = rolls.axes[4:]
    assert all("roll" in ax.get_ylabel() or not ax.get_ylabel() for ax in bottom)
    assert "RMS body roll" in bottom[0].get_ylabel() and "[rad/s$^2$]" in bottom[0].get_ylabel()
    assert [ax.get_title() for ax in rolls.axes] == ["two tracks", "ISO", "", "", "", ""]
    assert list(bottom[0].lines[0].get_ydata()) == [2 - x for x in lengths]
    assert all(ax.get_xlabel() == "" for ax in rolls.axes[:4]) and all(ax.get_xlabel() for ax in bottom)
    # an LQR of zero gain is passive: one line, named by both, not one hidden under the other
    assert [t.get_text() for t in rolls.legends[0].get_texts()] == ["mpc", "passive = lqr (no preview)",
                                                                   "optimal (the whole road known)"]
    assert [line.get_ydata()[0] for line in bottom[0].lines[1:]] == [1.1, pytest.approx(0.22)]
    # twins by J and a_w: their roll may differ within rounding of zero (identical tracks: no roll)
    refs["lqr"] = refs["passive"] | {"rms_roll_acceleration": 6.5e-15}
    refs["passive"] = refs["passive"] | {"rms_roll_acceleration": 9.7e-17}
    twins = figure({"iso8608": [point(x, True) for x in lengths]}, {"iso8608": refs}, {"iso8608": "ISO"})
    assert [t.get_text() for t in twins.legends[0].get_texts()][1] == "passive = lqr (no preview)"
    # without roll (the quarter-car, the half-car) the figure keeps its two rows
    plain = figure({"configured": [point(x, False) for x in lengths]}, {"configured": refs}, {"configured": "x"})
    assert len(plain.axes) == 2


def test_the_fit_figure_shows_measured_below_fitted_and_the_residual_on_its_own_scale():
    from types import SimpleNamespace

    from ridecontrol.identification.figures import fit_figure

    model = Config().model()
    t = np.linspace(0.0, 3.0, 1501)
    names = ["body_acceleration", "deflection"]
    measured = {"body_acceleration": 3 * np.sin(2 * np.pi * 1.3 * t), "deflection": 0.05 * np.cos(2 * np.pi * 0.7 * t)}
    noise = np.random.default_rng(0).normal(size=(t.size, 2))
    y = np.column_stack([measured[n] for n in names]) + 0.01 * noise * [3, 0.05]  # a 99 % fit
    record = SimpleNamespace(t=t, signals=measured)
    result = SimpleNamespace(simulated={"record": (record, y, names)},
                             fit={n: {"fit_percent": 99.0} for n in names})
    fig = fit_figure(result, model)
    fig.canvas.draw()
    sub = fig.subfigs[0]
    mains = [ax for ax in sub.axes if ax.get_subplotspec().colspan.start == 0]
    assert len(mains) == 4  # signal, residual, signal, residual
    for i, name in enumerate(names):
        signal, residual = mains[2 * i], mains[2 * i + 1]
        below, above = signal.get_lines()[:2]
        assert (below.get_label(), above.get_label()) == ("measured", "fitted model")
        assert below.get_linewidth() > 2 * above.get_linewidth() and below.get_alpha() < 1  # seen around it
        assert np.array_equal(below.get_ydata(), measured[name])
        assert np.allclose(residual.get_lines()[0].get_ydata(), measured[name] - y[:, i])
        # the residual has its own scale: about 1 % of the signal's span, not a flat line on it
        span = np.ptp(signal.get_ylim())
        assert 0.01 * span < np.ptp(residual.get_ylim()) < 0.2 * span
        assert "residual" in residual.get_ylabel() and model.unit(name).replace("^2", "$^2$") in residual.get_ylabel()
    # one legend per record, outside the panels, naming all three lines
    assert not any(ax.get_legend() for ax in fig.axes)
    assert [t.get_text() for t in sub.legends[0].get_texts()] == ["measured", "fitted model",
                                                                  "measured - fitted (own scale)"]
    legend_box = sub.legends[0].get_window_extent()
    assert all(not legend_box.overlaps(ax.get_window_extent()) for ax in sub.axes)


@pytest.mark.parametrize("kind", ["quarter_car", "half_car"])
def test_each_line_style_of_the_transmissibility_figure_means_one_thing(kind):
    from ridecontrol.analysis.frequency import transmissibility
    from ridecontrol.plotting import transmissibility_figure

    model = Config(model_kind=kind).model()
    f = np.geomspace(0.1, 50, 50)
    K = np.full((model.n_inputs, model.n_states), 10.0)
    results = {"passive": transmissibility(model, f), "other": transmissibility(model, f, K)}
    fig = transmissibility_figure(results, model)
    meaning, colour = {}, {}
    for ax in fig.axes:
        for line in ax.get_lines():
            controller, variant = line.get_label().split(": ")
            style = str(line.get_linestyle())
            assert meaning.setdefault(style, variant) == variant  # a style never means two things
            assert colour.setdefault(controller, line.get_color()) == line.get_color()
    assert len(set(meaning.values())) == len(meaning)  # nor two styles one thing
    expected = {"quarter_car": 2, "half_car": 4}[kind]  # (unweighted, Wk-weighted) [+ front, rear]
    assert len(meaning) == expected
    colours, styles = fig.legends
    assert [t.get_text() for t in colours.get_texts()] == ["passive", "other"]
    assert sorted(t.get_text() for t in styles.get_texts()) == sorted(meaning.values())
    assert not any(ax.get_legend() for ax in fig.axes)
