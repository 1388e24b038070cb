"""ISO 2631-1 Wk weighting: analytic transfer function, digital filter, weighted RMS."""

import numpy as np
import pytest
from scipy import signal

from ridecontrol.analysis.iso2631 import weighted_rms, wk_analog, wk_sos

FREQUENCIES = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 31.5]

#: ISO 2631-1:1997 Table 3, Wk weighting factors (x 1000 in the standard) at the nominal
#: one-third-octave frequencies.
TABLE_3 = {0.5: 0.418, 1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 8.0: 1.036, 16.0: 0.768, 31.5: 0.405}


def test_analytic_weighting_matches_the_standard_table():
    f = np.array(list(TABLE_3))
    assert np.allclose(np.abs(wk_analog(f)), list(TABLE_3.values()), rtol=5e-3)


@pytest.mark.parametrize("fs", [1000.0, 2000.0])
def test_digital_filter_magnitude_matches_the_analytic_weighting(fs):
    _, h = signal.sosfreqz(wk_sos(fs), worN=FREQUENCIES, fs=fs)
    assert np.allclose(np.abs(h), np.abs(wk_analog(FREQUENCIES)), rtol=5e-3, atol=0)


def test_weighted_rms_of_a_sine_is_its_weighted_amplitude():
    dt, f = 1e-3, 4.0
    t = np.arange(0.0, 40.0, dt)
    a = 2.0 * np.sin(2 * np.pi * f * t)
    # after the 0.4 Hz high-pass settles (skip 20 s), a_w = |Wk(f)| * 2 / sqrt(2)
    from ridecontrol.analysis.iso2631 import wk_filter

    aw = wk_filter(a, dt)[t >= 20.0]
    assert np.sqrt(np.mean(aw ** 2)) == pytest.approx(abs(wk_analog(f)) * np.sqrt(2), rel=2e-3)
    assert weighted_rms(a, dt) > 0


def test_filter_needs_a_fast_enough_sampling_rate():
    with pytest.raises(ValueError, match="sampling rate"):
        wk_sos(100.0)
