"""Road profiles: ISO 8608 statistics and reproducibility, bump, measured profiles."""

import numpy as np
import pytest

from ridecontrol.config import Config
from ridecontrol.params import ConfigError
from ridecontrol.roads import (ISO8608_GD_N0, BumpRoad, DelayedRoad, HarmonicRoad, ISO8608Road, MeasuredRoad,
                               SumRoad)


def test_iso8608_class_constants_are_the_standard_ones():
    expected = [16, 64, 256, 1024, 4096, 16384, 65536, 262144]
    assert list(ISO8608_GD_N0) == list("ABCDEFGH")
    assert np.allclose(list(ISO8608_GD_N0.values()), np.array(expected) * 1e-6, rtol=0, atol=1e-18)


@pytest.mark.parametrize("road_class", ["A", "C", "F"])
def test_iso8608_sample_variance_matches_the_psd_integral(road_class, rng):
    road = ISO8608Road(road_class=road_class, speed=20.0, seed=3)
    gd = ISO8608_GD_N0[road_class]
    expected = gd * 0.1 ** 2 * (1 / 0.011 - 1 / 2.83)  # int Gd dn for waviness 2
    assert road.variance == pytest.approx(expected, rel=1e-12)
    # Spatial average over 100 km (>> 1/(band width) = 355 m, so the cross terms of the
    # sinusoids average out), estimated at 30000 uniformly random positions.
    x = rng.uniform(0.0, 1e5, 30000)
    sample = road.h(x / road.speed)
    assert np.var(sample) == pytest.approx(expected, rel=0.05)


def test_iso8608_same_seed_same_road_other_seed_other_road():
    t = np.linspace(0.0, 5.0, 2001)
    a = ISO8608Road(road_class="C", seed=11).h(t)
    assert np.array_equal(a, ISO8608Road(road_class="C", seed=11).h(t))
    b = ISO8608Road(road_class="C", seed=12).h(t)
    assert np.abs(a - b).max() > 0.1 * np.abs(a).max()
    assert ISO8608Road(road_class="C", seed=11).describe()["seed"] == 11


def test_iso8608_speed_scales_time():
    road, fast = ISO8608Road(speed=10.0, seed=2), ISO8608Road(speed=20.0, seed=2)
    t = np.linspace(0, 2, 101)
    assert np.allclose(road.h(t), fast.h(t / 2), rtol=0, atol=1e-15)


@pytest.mark.parametrize("road", [ISO8608Road(road_class="D", seed=5, n_waves=200), BumpRoad(),
                                  HarmonicRoad(), DelayedRoad(ISO8608Road(seed=1, n_waves=200), 0.1)])
def test_hdot_is_the_derivative_of_h(road):
    t = np.linspace(0.0, 1.0, 40001)
    fd = np.gradient(road.h(t), t)
    err = np.abs(fd - road.hdot(t))[1:-1]
    scale = np.abs(road.hdot(t)).max()
    # central differences are O(dt^2) except across the bump's kinks in hdot
    assert np.quantile(err, 0.999) < 1e-4 * scale


def test_bump_shape():
    bump = BumpRoad(height=0.05, length=2.0, speed=10.0, start=5.0)
    t = np.array([0.0, 0.49, 0.5, 0.6, 0.7, 0.71, 1.0])
    assert np.allclose(bump.h(t), [0, 0, 0, 0.05, 0, 0, 0], atol=1e-15)
    assert bump.hdot(0.55) == pytest.approx(np.pi * 0.05 * 10 / 2 * np.sin(np.pi / 2))


def _write(tmp_path, header, columns):
    path = tmp_path / "profile.csv"
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="")
    return str(path)


def test_measured_cubic_spline_is_exact_on_a_cubic(tmp_path):
    x = np.linspace(0.0, 50.0, 26)
    cubic = lambda x: 1e-6 * (x ** 3 - 30 * x ** 2) + 1e-3 * x  # noqa: E731
    road = MeasuredRoad(file=_write(tmp_path, "x,h", [x, cubic(x)]), speed=5.0)
    t = np.linspace(0.0, 10.0, 77)
    assert np.allclose(road.h(t), cubic(5.0 * t), rtol=0, atol=1e-12)
    dcubic = 1e-6 * (3 * (5 * t) ** 2 - 60 * (5 * t)) + 1e-3
    assert np.allclose(road.hdot(t), 5.0 * dcubic, rtol=0, atol=1e-12)


def test_measured_linear_slope(tmp_path):
    road = MeasuredRoad(file=_write(tmp_path, "t,h", [[0, 1, 2, 3], [0, 0.1, 0.1, -0.2]]), interpolation="linear")
    assert np.allclose(road.h([0.5, 1.5, 2.5]), [0.05, 0.1, -0.05])
    assert np.allclose(road.hdot([0.5, 1.5, 2.5, 3.0]), [0.1, 0.0, -0.3, -0.3])


def test_measured_errors(tmp_path):
    path = _write(tmp_path, "x,h", [np.arange(5.0), np.zeros(5)])
    with pytest.raises(ConfigError, match="road.speed"):
        Config.from_dict({"road": {"kind": "measured", "file": path}})
    with pytest.raises(ConfigError, match="road.file"):
        Config.from_dict({"road": {"kind": "measured", "file": str(tmp_path / "none.csv")}})
    road = MeasuredRoad(file=path, speed=1.0)
    with pytest.raises(ConfigError, match="covers t in"):
        road.h(np.array([0.0, 5.0]))


def test_iso8608_from_config_and_errors():
    config = Config.from_dict({"road": {"kind": "iso8608", "road_class": "B", "speed": 15.0, "seed": 4}})
    assert config.road.describe() == {"kind": "iso8608", "road_class": "B", "speed": 15.0, "seed": 4,
                                      "n_waves": 1000, "n_min": 0.011, "n_max": 2.83, "waviness": 2.0}
    with pytest.raises(ConfigError, match="road.road_class"):
        Config.from_dict({"road": {"kind": "iso8608", "road_class": "Z"}})
    with pytest.raises(ConfigError, match="road.n_max"):
        Config.from_dict({"road": {"kind": "iso8608", "n_min": 1.0, "n_max": 0.5}})


def test_sum_and_delay():
    a, b = HarmonicRoad(), ISO8608Road(seed=1)
    t = np.linspace(0, 1, 11)
    assert np.allclose(SumRoad(a, b).h(t), a.h(t) + b.h(t))
    assert np.allclose(DelayedRoad(a, 0.25).h(t + 0.25), a.h(t))
