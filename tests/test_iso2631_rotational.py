"""ISO 2631-1 We weighting (rotational vibration) and the ride metrics of the body's rotations."""

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from ridecontrol.analysis import ride_metrics
from ridecontrol.analysis.iso2631 import K_ROTATION, WE, weighting_analog, weighting_filter, weighting_sos, wk_filter
from ridecontrol.analysis.ride import ROTATION_METRICS
from ridecontrol.config import Config, load_config
from ridecontrol.params import Horizon

FULLCAR = Path(__file__).parents[1] / "examples" / "fullcar.toml"


def we_by_hand(f: float) -> float:
    """|We(j 2 pi f)| from the closed forms of its three sections (f1 = 0.4, f2 = 100, f3 = f4 = 1 Hz, Q4 = 0.63)."""
    high = (f / 0.4) ** 2 / np.sqrt(1 + (f / 0.4) ** 4)  # Butterworth: |H| = r^2 / sqrt(1 + r^4)
    low = 1 / np.sqrt(1 + (f / 100.0) ** 4)
    r = f / 1.0
    transition = np.sqrt(1 + r ** 2) / np.sqrt((1 - r ** 2) ** 2 + (r / 0.63) ** 2)
    return high * low * transition


@pytest.mark.parametrize("f", [0.5, 1.0, 2.0, 5.0, 10.0, 20.0])
def test_analytic_we_is_the_standard_transfer_function(f):
    assert abs(weighting_analog(f, WE)) == pytest.approx(we_by_hand(f), rel=1e-12)


@pytest.mark.parametrize("fs", [1000.0, 2000.0])
def test_digital_we_magnitude_matches_the_analytic_weighting(fs):
    f = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0]
    _, h = signal.sosfreqz(weighting_sos(fs, WE, "We"), worN=f, fs=fs)
    assert np.allclose(np.abs(h), np.abs(weighting_analog(f, WE)), rtol=2e-3, atol=0)


def test_we_rms_of_a_one_hertz_sine():
    # at f3 = f4 = 1 Hz the transition is 0.63 (1 - j): |H_t| = 0.63 sqrt(2); the high-pass at 2.5 f1 gives
    # 6.25 / sqrt(1 + 6.25^2) and the low-pass 1: |We(1 Hz)| = 0.8910 * 0.9874 = 0.8798
    expected = 0.63 * np.sqrt(2) * 6.25 / np.sqrt(1 + 6.25 ** 2)
    assert expected == pytest.approx(0.8798, abs=1e-4)
    dt = 1e-3
    t = np.arange(0.0, 40.0, dt)
    aw = weighting_filter(3.0 * np.sin(2 * np.pi * t), dt, WE, "We")[t >= 20.0]  # after the high-pass settles
    assert np.sqrt(np.mean(aw ** 2)) == pytest.approx(expected * 3.0 / np.sqrt(2), rel=2e-3)


def test_we_needs_a_fast_enough_sampling_rate():
    with pytest.raises(ValueError, match="We filter needs a sampling rate"):
        weighting_sos(100.0, WE, "We")


@pytest.fixture(scope="module")
def fullcar():
    config = load_config(FULLCAR)
    return config.replace(horizon=Horizon(T=0.5, dt=0.001)).problem().simulate()


def test_full_car_reports_the_rotations(fullcar):
    m = ride_metrics(fullcar)
    assert set(ROTATION_METRICS) <= set(m)
    for axis in ("pitch", "roll"):
        aw = np.sqrt(np.mean(weighting_filter(fullcar[f"{axis}_acceleration"], 0.001, WE) ** 2))
        assert m[f"we_rms_{axis}_acceleration"] == pytest.approx(aw, rel=1e-12) and aw > 0
    vertical = np.sqrt(np.mean(wk_filter(fullcar["seat_acceleration"], 0.001) ** 2))
    assert m["wk_rms_body_acceleration"] == pytest.approx(vertical, rel=1e-12)
    total = np.sqrt(vertical ** 2 + (K_ROTATION["pitch"] * m["we_rms_pitch_acceleration"]) ** 2
                    + (K_ROTATION["roll"] * m["we_rms_roll_acceleration"]) ** 2)
    assert m["vibration_total_value"] == pytest.approx(total, rel=1e-12)
    assert m["vibration_total_value"] > m["wk_rms_body_acceleration"]


def test_quarter_car_has_no_rotation_metrics():
    m = ride_metrics(Config().replace(horizon=Horizon(T=0.2, dt=0.001)).problem().simulate())
    assert not set(ROTATION_METRICS) & set(m)


@pytest.mark.parametrize("kind", ["quarter_car", "half_car", "full_car", "bouc_wen_benchmark"])
def test_each_model_declares_the_rotations_whose_metrics_its_runs_have(kind):
    """``body_rotations`` (what the studies' table columns come from before any run) is what a run's ride
    metrics give: the columns of every study agree with the values of every run."""
    from ridecontrol.analysis.ride import rotation_columns
    from ridecontrol.models import MODELS

    config = Config(model_kind=kind).replace(horizon=Horizon(T=0.05, dt=0.001))
    trajectory = config.problem().simulate()
    declared = MODELS[kind].body_rotations
    assert [a for a in ("pitch", "roll") if f"{a}_acceleration" in trajectory.outputs] == list(declared)
    if kind == "bouc_wen_benchmark":
        return  # no corners: no ride metrics
    measured = [k for k in ride_metrics(trajectory) if k in ROTATION_METRICS]
    assert measured == list(rotation_columns(MODELS[kind]))
