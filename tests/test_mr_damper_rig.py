"""The Spencer MR damper on a rig (model ``mr_damper_rig``): its force is the element's, its force
sensitivities are exact, and ``identify`` recovers the damper's parameters from a rig record."""

import json

import numpy as np
import pytest

from ridecontrol.cli import main
from ridecontrol.elements.mr_damper import PAPER_X0, MRDamper, MRDamperParams, drive
from ridecontrol.identification import Record, damper_rig_record, identify, rig_config, write_record
from ridecontrol.identification.simulator import RecordSimulator
from ridecontrol.models import MODELS
from ridecontrol.params import ConfigError

from .test_identify import assert_sensitivities_match_central_differences

#: The parameters a rig fit estimates (docs/identification.md, section 7): n, A and k1 stay known.
FITTED = ("c0a", "c0b", "k0", "c1a", "c1b", "x0", "alpha_a", "alpha_b", "gamma", "beta", "eta")


def _short_record(**options):
    """Two blocks of the rich excitation: 0 and 2.25 V, one cycle of each frequency (1.6 s)."""
    return damper_rig_record(excitation="rich", volts=(0.0, 2.25), cycles=1, **options)


def test_rig_force_is_the_elements_along_a_prescribed_motion():
    """The rig's RK4 force at each of the paper's voltages against the element driven by Radau."""
    assert MODELS["mr_damper_rig"]().name == "mr_damper_rig"
    element = MRDamper(MRDamperParams(x0=PAPER_X0))
    omega = 2 * np.pi * 2.5
    for volts in (0.0, 2.25):
        # the driver's filter starts at the command, as drive() starts it
        config = rig_config(**{"initial_state.mr_u": volts})
        _, clean = damper_rig_record(config, excitation="paper", volts=(volts,), cycles=2, relative_noise=0.0)
        reference, _ = drive(element, clean.t, lambda s: 0.015 * np.sin(omega * s),
                             lambda s: 0.015 * omega * np.cos(omega * s), volts)
        force = clean.signals["force"]
        assert np.abs(force).max() > 500.0
        np.testing.assert_allclose(force, reference, rtol=0, atol=1e-5 * np.abs(reference).max())


def test_force_sensitivities_match_central_differences():
    """Every declared parameter and initial state: dF/dtheta against a central difference of the sweep."""
    config = rig_config()
    record, _ = _short_record(relative_noise=0.0, config=config)
    model = config.model()
    keys = list(model.parameters) + [f"initial_state.{n}" for n in model.state_names]
    sim = RecordSimulator(model, record, config.horizon.dt, keys, ["force"])
    z0 = np.array([1e-4, 1e-4, 0.1])  # away from rest, so that the initial states' columns are not zero

    def run(theta, sensitivities=False):
        values = dict(zip(keys, theta))
        z = z0.copy()
        for name in model.state_names:
            z[model.state_index(name)] = values[f"initial_state.{name}"]
        changed = model.with_parameters({k: v for k, v in values.items() if not k.startswith("initial_state.")})
        return sim.run(changed, z, sensitivities)

    theta0 = np.array([model.parameter_values()[k] for k in model.parameters] + list(z0))
    assert_sensitivities_match_central_differences(run, theta0, keys)


def test_a_and_the_scale_of_alpha_trade_exactly():
    """z -> lambda z with alpha / lambda, A lambda, (gamma, beta) lambda**(1 - n) leaves the force alone:
    the force's derivative along that direction is zero, so A is fixed in a fit."""
    config = rig_config()
    record, _ = _short_record(relative_noise=0.0, config=config)
    model = config.model()
    keys = [f"damper.{k}" for k in ("alpha_a", "alpha_b", "A", "gamma", "beta")]
    values = model.parameter_values()
    n = values["damper.n"]
    direction = np.array([-values[keys[0]], -values[keys[1]], values[keys[2]], (1 - n) * values[keys[3]],
                          (1 - n) * values[keys[4]]])  # d theta / d log(lambda) at lambda = 1
    sim = RecordSimulator(model, record, config.horizon.dt, keys, ["force"])
    y, dy = sim.run(model, np.zeros(3), True)
    along = dy[:, 0, :] @ direction
    one_alone = dy[:, 0, 2] * values[keys[2]]
    assert np.abs(along).max() <= 1e-8 * np.abs(one_alone).max()


def test_fit_recovers_the_damper_from_starts_25_percent_off():
    """A noise-free short record: the eleven parameters to 1e-5 from 25 % off; with 1 % noise the
    estimates lie within four standard errors of the truth and the fit's RMSE is the noise's."""
    config = rig_config()
    truth = config.model().parameter_values()
    signs = np.resize([1.0, -1.0], len(FITTED))
    start = config.with_values({f"damper.{k}": truth[f"damper.{k}"] * (1 + 0.25 * s) for k, s in zip(FITTED, signs)})
    parameters = {f"damper.{k}": None for k in FITTED}
    noisy, clean = _short_record(config=config, relative_noise=0.01, seed=4)
    exact = identify(start, clean, parameters)
    for key in parameters:
        assert exact.estimates[key] == pytest.approx(truth[key], rel=1e-5), key
    fitted = identify(start, noisy, parameters)
    noise = 0.01 * np.sqrt(np.mean(clean.signals["force"] ** 2))
    assert fitted.fit["force"]["rmse"] == pytest.approx(noise, rel=0.05)
    for key in parameters:
        assert abs(fitted.estimates[key] - truth[key]) <= 4 * fitted.std_errors[key], key


def test_identify_command_fits_a_rig_record(tmp_path, capsys):
    config = rig_config()
    noisy, _ = _short_record(config=config, relative_noise=0.01, seed=3)
    write_record(tmp_path / "rig.csv", config.model(), noisy)
    header = (tmp_path / "rig.csv").read_text().splitlines()[0]
    assert header.split(",") == ["t", "v", "x", "xdot", "force"]
    start = tmp_path / "start.toml"
    start.write_text(config.with_values({"damper.c0a": 2600.0, "damper.alpha_b": 55000.0}).to_toml())
    out = tmp_path / "fit"
    assert main(["identify", str(tmp_path / "rig.csv"), "--config", str(start), "--fit",
                 "damper.c0a,damper.alpha_b", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["estimates"]["damper.c0a"] == pytest.approx(2100.0, rel=0.02)
    assert summary["estimates"]["damper.alpha_b"] == pytest.approx(69500.0, rel=0.02)
    assert {p.name for p in out.iterdir()} >= {"fitted.toml", "fit.csv", "fit.png", "hysteresis.png"}
    # a rig record without the prescribed displacement: refused, naming the column
    (tmp_path / "bad.csv").write_text("t,v,force\n" + "".join(f"{i / 1000},0,0\n" for i in range(12)))
    capsys.readouterr()
    assert main(["identify", str(tmp_path / "bad.csv"), "--config", str(start), "--fit", "damper.c0a",
                 "--out", str(tmp_path / "no")]) == 2
    assert "'x'" in capsys.readouterr().err


def test_a_generated_record_needs_every_road_input():
    config = rig_config()
    from ridecontrol.identification import generate_record

    with pytest.raises(ValueError, match="xdot"):
        generate_record(config, np.arange(20) / 1000, ["force"], road={"x": np.zeros(20)})
    with pytest.raises(ConfigError, match="'deflection' is not a signal"):
        RecordSimulator(config.model(), Record(t=np.arange(20) / 1000, u=np.zeros((20, 1)),
                                               road={"x": np.zeros(20), "xdot": np.zeros(20)},
                                               signals={"force": np.zeros(20)}), config.horizon.dt, (),
                        ["deflection"])
