"""Two-track roads: the ISO 8608 two-track road against its isotropic coherence model and its class,
measured two-track profiles, one-sided bumps, and the full car on them."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import coherence, welch

from ridecontrol.config import Config
from ridecontrol.models import FullCar, FullCarParams
from ridecontrol.params import ConfigError
from ridecontrol.roads import (ISO8608_GD_N0, DelayedRoad, HarmonicRoad, ISO8608Road, ISO8608TwoTrackRoad,
                               MeasuredTwoTrackRoad, SumRoad, isotropic_coherence)

DX = 0.15        # [m]: Nyquist 3.3 cycles/m, above ISO 8608's 2.83
LENGTH = 1e4     # [m]: >> 2/dn = 709 m, the period over which a common and an independent wave decorrelate


@pytest.fixture(scope="module")
def tracks():
    """The two tracks of a class C road (speed 1 m/s: time is distance) sampled every DX over LENGTH."""
    road = ISO8608TwoTrackRoad(road_class="C", speed=1.0, seed=7)
    x = np.arange(0.0, LENGTH, DX)
    return road, x, road.h(x), road.right_track.h(x)


@pytest.mark.parametrize("waviness", [2.0, 3.0])
def test_isotropic_coherence_is_the_integral_over_the_isotropic_spectrum(waviness):
    """The closed form against its definition: the 2-D spectrum |kappa|**-(w+1) integrated across the road,
    with and without the phase of a track b apart."""
    b = 1.55
    for n in (0.02, 0.05, 0.1, 0.3):
        spectrum = lambda m: (n * n + m * m) ** (-(waviness + 1) / 2)  # noqa: E731
        cross = quad(spectrum, 0.0, np.inf, weight="cos", wvar=2 * np.pi * b)[0]
        auto = quad(spectrum, 0.0, np.inf)[0]
        assert isotropic_coherence(n, b, waviness) == pytest.approx(cross / auto, rel=1e-8)
    assert isotropic_coherence(0.0, b) == 1.0


def test_two_track_coherence_matches_the_isotropic_model(tracks):
    road, x, left, right = tracks
    f, estimate = coherence(left, right, fs=1 / DX, nperseg=512)  # 77 m segments, 0.013 cycles/m bins
    model = road.coherence(f)
    # where the model's coherence is below 0.1, the estimator's bias (about 1/segments) and scatter dominate
    resolved = (f >= road.n_min) & (model >= 0.1)
    assert f[resolved].min() < 0.015 and f[resolved].max() > 0.18 and resolved.sum() >= 14
    error = estimate[resolved] / model[resolved] - 1
    print(f"coherence: {resolved.sum()} bins {f[resolved].min():.3f}-{f[resolved].max():.3f} cycles/m, "
          f"model {model[resolved].max():.3f}-{model[resolved].min():.3f}, max relative error {np.abs(error).max():.3f}")
    assert np.abs(error).max() < 0.05
    uncorrelated = (f > 0.5) & (f < road.n_max)  # the model: < 5e-4
    assert estimate[uncorrelated].mean() < 0.01


def test_each_track_has_the_iso_class_psd(tracks):
    road, x, left, right = tracks
    for track in (left, right):
        f, psd = welch(track, fs=1 / DX, nperseg=1024)
        band = (f >= 0.05) & (f <= 2.5)
        expected = ISO8608_GD_N0["C"] * (f[band] / 0.1) ** -2
        assert np.abs(psd[band] / expected - 1).max() < 0.05
        assert np.var(track) == pytest.approx(road.variance, rel=0.05)
    # per band, the right track's common and independent waves carry exactly the left one's variance
    _, amplitude, _ = road.waves()
    _, right_amplitude, _ = road.right_waves()
    assert np.allclose(right_amplitude[:road.n_waves] ** 2 + right_amplitude[road.n_waves:] ** 2, amplitude ** 2,
                       rtol=1e-12, atol=0)


def test_the_left_track_is_the_single_track_road_of_the_same_seed_and_the_right_one_another():
    t = np.linspace(0.0, 3.0, 3001)
    two = ISO8608TwoTrackRoad(road_class="B", speed=15.0, seed=4, n_waves=300)
    one = ISO8608Road(road_class="B", speed=15.0, seed=4, n_waves=300)
    assert np.array_equal(two.h(t), one.h(t)) and np.array_equal(two.hdot(t), one.hdot(t))
    assert np.abs(two.right_track.h(t) - two.h(t)).max() > 0.1 * np.abs(two.h(t)).max()
    fine = np.linspace(0.0, 1.0, 40001)
    fd = np.gradient(two.right_track.h(fine), fine)[1:-1]
    assert np.abs(fd - two.right_track.hdot(fine)[1:-1]).max() < 1e-4 * np.abs(fd).max()
    config = Config.from_dict({"road": {"kind": "iso8608_two_track", "road_class": "c", "track_width": 1.5}})
    assert config.road.describe()["track_width"] == 1.5 and config.road.road_class == "C"
    # the printed configuration documents the keys the two-track road inherits too
    assert 'road_class = "C"  # ISO 8608 class' in config.to_toml()


def test_delayed_and_summed_roads_keep_both_tracks():
    road, rough = ISO8608TwoTrackRoad(seed=2, n_waves=200), HarmonicRoad()
    t = np.linspace(0.0, 1.0, 101)
    assert np.array_equal(DelayedRoad(road, 0.1).right_track.h(t), road.right_track.h(t - 0.1))
    assert np.allclose(SumRoad(road, rough).right_track.h(t), road.right_track.h(t) + rough.h(t), rtol=0, atol=1e-15)
    assert DelayedRoad(rough, 0.1).right_track is None and SumRoad(rough, rough).right_track is None


# --- the full car on two tracks --------------------------------------------------------------

def test_the_full_car_takes_the_right_track_from_the_road_and_the_rear_wheels_a_wheelbase_later():
    car = FullCar()
    road = ISO8608TwoTrackRoad(speed=car.vehicle.V, seed=3, n_waves=200)
    t = np.linspace(0.0, 1.0, 1001)
    w = car.road_inputs(road, t)
    left, right = road, road.right_track
    assert np.array_equal(w[:, 0], left.h(t)) and np.array_equal(w[:, 2], right.h(t))
    assert np.array_equal(w[:, 3], right.hdot(t))
    late = t >= car.vehicle.delay
    assert np.allclose(w[late, 4], left.h(t[late] - car.vehicle.delay), rtol=0, atol=1e-15)
    assert np.allclose(w[late, 6], right.h(t[late] - car.vehicle.delay), rtol=0, atol=1e-15)
    # flat at the start's height until the rear wheels reach it
    assert np.allclose(w[~late, 6], right.h(0.0), rtol=0, atol=1e-15) and np.all(w[~late, 7] == 0.0)
    offset = FullCar(FullCarParams(right_track_offset=1.0))
    with pytest.raises(ConfigError, match="vehicle.right_track_gain"):
        offset.road_inputs(road, t)


def _write(path, header, columns):
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="", fmt="%.17g")
    return str(path)


def test_measured_two_track_round_trip(tmp_path):
    """Two tracks written to a file and read back are the same road under the full car."""
    car = FullCar()
    source = ISO8608TwoTrackRoad(speed=car.vehicle.V, seed=5, n_waves=300)
    x = np.arange(0.0, 60.0, 0.01)
    t = x / car.vehicle.V
    path = _write(tmp_path / "tracks.csv", "x,h_left,h_right", [x, source.h(t), source.right_track.h(t)])
    road = Config.from_dict({"road": {"kind": "measured_two_track", "file": path, "speed": car.vehicle.V}}).road
    assert isinstance(road, MeasuredTwoTrackRoad) and road.t_range == (0.0, pytest.approx(t[-1]))
    samples = t[t <= 2.0]
    w, expected = car.road_inputs(road, samples), car.road_inputs(source, samples)
    assert np.allclose(w[:, ::2], expected[:, ::2], rtol=0, atol=1e-12)  # the heights: the samples themselves
    between = samples[:-1] + 2.5e-4
    w, expected = car.road_inputs(road, between), car.road_inputs(source, between)
    scale = np.abs(expected).max(axis=0)
    assert np.all(np.abs(w - expected).max(axis=0) < 1e-3 * scale)  # heights and rates between samples
    linear = MeasuredTwoTrackRoad(file=_write(tmp_path / "t.csv", "t,h_left,h_right", [[0, 1, 2, 3], [0, 1, 1, 0],
                                                                                        [0, -1, 0, 0]]),
                                  interpolation="linear")
    assert np.allclose(linear.h([0.5, 1.5]), [0.5, 1.0]) and np.allclose(linear.right_track.h([0.5, 1.5]), [-0.5, -0.5])
    assert np.allclose(linear.right_track.hdot([0.5, 1.5]), [-1.0, 1.0])


@pytest.mark.parametrize("header, rows, key, words", [
    ("t,h_left", [[0, 0], [1, 0], [2, 0], [3, 0]], "road.file", "must name the columns t,h_left,h_right or "
                                                                "x,h_left,h_right"),
    ("t,h", [[0, 0], [1, 0], [2, 0], [3, 0]], "road.file", "t,h_left,h_right"),
    ("t,h_left,h_right", [[0, 0, 0], [1, 0, 0], [2, 0, "nan"], [3, 0, 0]], "road.file", "line 4, column h_right"),
    ("t,h_left,h_right", [[0, 0, 0], [1, 0, 0], [2, 0, "x"], [3, 0, 0]], "road.file", "column 3 (h_right)"),
    ("t,h_left,h_right", [[0, 0, 0], [2, 0, 0], [1, 0, 0], [3, 0, 0]], "road.file", "t column"),
    ("x,h_left,h_right", [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], "road.speed", "required"),
])
def test_bad_two_track_files_are_refused_naming_the_field(tmp_path, header, rows, key, words):
    profile = tmp_path / "tracks.csv"
    profile.write_text(header + "\n" + "".join(",".join(map(str, row)) + "\n" for row in rows))
    config = tmp_path / "road.toml"
    config.write_text(f'[model]\nkind = "full_car"\n[road]\nkind = "measured_two_track"\nfile = "{profile}"\n')
    done = subprocess.run([sys.executable, "-m", "ridecontrol.cli", "simulate", "--config", str(config), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    assert key in done.stderr and words in done.stderr, done.stderr


def _roll(side):
    config = Config.from_dict({"model": {"kind": "full_car"}, "initial_state": {"at_rest": True},
                               "road": {"kind": "bump", "side": side, "height": 0.03, "speed": 20.0, "start": 2.0},
                               "horizon": {"T": 1.0, "dt": 0.001}})
    problem = config.problem()
    trajectory = problem.simulate()
    return trajectory["phi"], trajectory["zb"], trajectory["roll_acceleration"]


def test_a_one_sided_bump_rolls_the_car_a_bump_across_the_road_does_not():
    phi_both, zb_both, roll_both = _roll("both")
    assert np.abs(zb_both).max() > 5e-3
    # the roll state stays exactly zero; its acceleration, a sum of the corners' moments, to rounding
    assert np.abs(phi_both).max() == 0.0 and np.abs(roll_both).max() < 1e-12
    phi_left, zb_left, roll_left = _roll("left")
    phi_right, zb_right, _ = _roll("right")
    print(f"3 cm bump at 20 m/s: peak roll {np.degrees(np.abs(phi_left).max()):.3f} deg left side, "
          f"peak roll acceleration {np.abs(roll_left).max():.3g} rad/s^2")
    assert phi_left.max() > 5e-3 and np.abs(roll_left).max() > 1.0  # the bump lifts the left side
    assert np.allclose(phi_right, -phi_left, rtol=0, atol=1e-12 * np.abs(phi_left).max())  # mirror images
    assert np.allclose(zb_right, zb_left, rtol=0, atol=1e-12 * np.abs(zb_left).max())
