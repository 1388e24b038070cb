"""The compare and robustness commands, end to end on a short horizon."""

import json

import numpy as np

from ridecontrol.cli import main
from ridecontrol.io import read_csv

SHORT_ISO = """
[road]
kind = "iso8608"
road_class = "C"
speed = 20.0
seed = 1
n_waves = 200

[initial_state]
x1 = 0.0
x2 = 0.0
v1 = 0.0
v2 = 0.0
s = 0.0

[actuator]
u_max = 3000.0

[horizon]
T = 0.5
dt = 0.001

[controllers.skyhook]
gain = 2000.0
"""


def _config(tmp_path):
    path = tmp_path / "iso.toml"
    path.write_text(SHORT_ISO)
    return str(path)


def test_compare_writes_table_figure_and_summary(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--config", _config(tmp_path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for name in ("passive", "skyhook", "lqr", "optimal", "tracking", "a_w(Wk)"):
        assert name in printed
    lines = (out / "comparison.csv").read_text().splitlines()
    assert lines[0].startswith("controller,J,rms_body_acceleration,")
    # the quarter-car neither pitches nor rolls: no ISO 2631-1 rotation metric, the columns of COLUMNS as before
    from ridecontrol.analysis.ride import ROTATION_METRICS
    from ridecontrol.comparison import COLUMNS

    assert lines[0].split(",") == ["controller", *COLUMNS]
    assert not set(ROTATION_METRICS) & set(json.loads((out / "comparison.units.json").read_text())["columns"])
    heading = next(line for line in printed.splitlines() if line.startswith("controller")).split()
    assert heading[5] == "roll_acc_rms" and heading[6] == "trav_rms"
    assert not {"pitch_w(We)", "roll_w(We)", "VTV"} & set(heading)
    assert [line.split(",")[0] for line in lines[1:]] == ["passive", "skyhook", "lqr", "optimal", "tracking"]
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["controllers"]
    assert rows["optimal"]["J"] < rows["passive"]["J"]
    assert rows["tracking"]["J"] == rows["optimal"]["J"]
    assert summary["road"]["seed"] == 1
    assert (out / "comparison.png").stat().st_size > 10000
    skyhook = read_csv(out / "trajectory_skyhook.csv")
    assert np.allclose(skyhook["u"][:-1], -2000.0 * skyhook["v2"][:-1])


def test_compare_subset_and_errors(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--config", _config(tmp_path), "--controllers", "passive,lqr", "--out", str(out)]) == 0
    assert len((out / "comparison.csv").read_text().splitlines()) == 3
    assert main(["compare", "--config", _config(tmp_path), "--controllers", "passive", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["compare", "--config", _config(tmp_path), "--controllers", "pid", "--out", str(tmp_path / "x")]) == 2
    assert "pid" in capsys.readouterr().err
    assert main(["compare", "--config", _config(tmp_path), "--controllers", " , ", "--out", str(tmp_path / "x")]) == 2
    assert "--controllers" in capsys.readouterr().err
    # --force rewrites the set: the lqr trajectory of the first run does not linger
    assert main(["compare", "--config", _config(tmp_path), "--controllers", "passive", "--out", str(out),
                 "--force"]) == 0
    assert sorted(p.name for p in out.glob("trajectory_*.csv")) == ["trajectory_passive.csv"]


def test_robustness_writes_retained_benefits(tmp_path, capsys):
    out = tmp_path / "rob"
    assert main(["robustness", "--config", _config(tmp_path), "--controllers", "skyhook,optimal,tracking",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "benefit kept" in printed and "m2+20%" in printed
    summary = json.loads((out / "summary.json").read_text())
    plants = [p["name"] for p in summary["plants"]]
    assert plants[0] == "nominal" and len(plants) == 9
    nominal = [r for r in summary["rows"] if r["plant"] == "nominal"]
    # retained is 1 on the nominal plant, or undefined (null) without a nominal benefit
    assert all(r["retained_J"] in (1.0, None) for r in nominal)
    assert {r["controller"]: r["retained_J"] for r in nominal}["optimal"] == 1.0
    assert (out / "robustness.csv").read_text().startswith("plant,controller,J,J_passive,wk_rms_body_acceleration,")
    assert (out / "robustness.png").stat().st_size > 10000


def test_robustness_names_its_columns_as_compare_does(tmp_path, capsys):
    """The cost and a_w columns of robustness.csv carry compare's names and units, and the
    passive reference on the nominal plant is compare's passive row."""
    config = _config(tmp_path)
    assert main(["compare", "--config", config, "--controllers", "passive,skyhook", "--out",
                 str(tmp_path / "cmp")]) == 0
    assert main(["robustness", "--config", config, "--controllers", "skyhook", "--out", str(tmp_path / "rob")]) == 0
    cmp_units = json.loads((tmp_path / "cmp" / "comparison.units.json").read_text())["columns"]
    rob_units = json.loads((tmp_path / "rob" / "robustness.units.json").read_text())["columns"]
    for name in ("J", "wk_rms_body_acceleration"):
        assert rob_units[name] == rob_units[f"{name}_passive"] == cmp_units[name]
    assert rob_units["at_bound_fraction"] == cmp_units["at_bound_fraction"]
    assert "cost" not in rob_units and "wk" not in rob_units
    passive = json.loads((tmp_path / "cmp" / "summary.json").read_text())["controllers"]["passive"]
    nominal = [r for r in json.loads((tmp_path / "rob" / "summary.json").read_text())["rows"]
               if r["plant"] == "nominal"][0]
    assert nominal["J_passive"] == passive["J"]
    assert nominal["wk_rms_body_acceleration_passive"] == passive["wk_rms_body_acceleration"]
    # retained on the nominal plant: 1, or undefined (null) where skyhook has no nominal benefit
    assert nominal["retained_J"] in (1.0, None) and nominal["retained_wk_rms_body_acceleration"] in (1.0, None)


def test_roughness_must_not_reuse_the_road_seed(tmp_path, capsys):
    path = tmp_path / "same_seed.toml"
    path.write_text(SHORT_ISO + "\n[robustness]\nroughness_seed = 1\n")
    assert main(["robustness", "--config", str(path), "--controllers", "skyhook", "--out", str(tmp_path / "r")]) == 2
    assert "robustness.roughness_seed" in capsys.readouterr().err


def test_coarse_steps_leave_the_wk_metric_undefined_not_crashing(tmp_path):
    path = tmp_path / "coarse.toml"
    path.write_text("[horizon]\nT = 0.5\ndt = 0.01\n")
    assert main(["simulate", "--config", str(path), "--out", str(tmp_path / "s")]) == 0
    ride = json.loads((tmp_path / "s" / "summary.json").read_text())["ride"]
    assert ride["wk_rms_body_acceleration"] is None and ride["rms_body_acceleration"] > 0


def test_the_readme_mean_power_of_the_iso_c_example(tmp_path):
    """The mean-power column of README's ISO 8608 class C table (examples/iso_c_20ms.toml)."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "iso_c_20ms.toml"
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(example), "--controllers", "passive,skyhook,lqr,optimal",
                 "--out", str(out)]) == 0
    rows = json.loads((out / "summary.json").read_text())["controllers"]
    power = {name: round(rows[name]["mean_power"], 1) for name in rows}
    assert power == {"passive": 0.0, "skyhook": -2.9, "lqr": -1.5, "optimal": 8.9}
