"""ISO 2631-1 frequency weightings Wk (vertical) and We (rotational) of whole-body vibration, seated.

Each weighting is the product of up to four analogue filters (ISO 2631-1:1997 Annex A,
ISO 8041): band limiting (2nd-order Butterworth high-pass at ``f1`` and low-pass at
``f2``), the acceleration-velocity transition and the upward step,

    H_h(s) = s^2 / (s^2 + w1 s / Q1 + w1^2)
    H_l(s) = w2^2 / (s^2 + w2 s / Q2 + w2^2)
    H_t(s) = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)
    H_s(s) = (1 + s / (Q5 w5) + s^2 / w5^2) / (1 + s / (Q6 w6) + s^2 / w6^2) * (w5 / w6)^2

with ``wi = 2 pi fi``; We has no upward step (``f5 = f6 = infinity`` in the standard).
:func:`weighting_analog` gives the exact ``H(j 2 pi f)``; :func:`weighting_sos` a digital
filter for a sampling rate ``fs``, each section mapped by the bilinear transform pre-warped
at its own characteristic frequency: at ``fs = 1 kHz`` (``dt = 1 ms``) the digital
magnitude of Wk is within 0.25 % of the analytic one over 0.5-31.5 Hz. ``wk_*`` are the Wk
forms the rest of the package uses.

For comfort, ISO 2631-1:1997 clause 8.2 weights the seat surface's rotations (roll ``rx``,
pitch ``ry``, yaw ``rz``) with We and multiplies them by :data:`K_ROTATION` [m/rad], so that
``k a_w`` is in m/s**2 and combines with the translational axes in the vibration total value
``a_v = sqrt(sum_j (k_j a_wj)**2)`` (Eq. (10)).
"""

from __future__ import annotations

import numpy as np

# scipy.signal is imported where it is used: it takes about a second to load, and every command that
# only reads a configuration (modal, config) would pay it through the ride metrics' import.

__all__ = ["WK", "WE", "K_ROTATION", "weighting_analog", "weighting_sos", "weighting_filter",
           "wk_analog", "wk_sos", "wk_filter", "weighted_rms"]

#: Wk parameters [Hz] and quality factors [-] of ISO 2631-1:1997 Table A.2.
WK = {"f1": 0.4, "Q1": 1 / np.sqrt(2), "f2": 100.0, "Q2": 1 / np.sqrt(2),
      "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91}

#: We parameters (rotational vibration) of ISO 2631-1:1997 Table A.2 (= ISO 8041 Table 3): no upward step.
WE = {"f1": 0.4, "Q1": 1 / np.sqrt(2), "f2": 100.0, "Q2": 1 / np.sqrt(2), "f3": 1.0, "f4": 1.0, "Q4": 0.63}

#: Comfort multiplying factors k [m/rad] of the seat surface's rotations (ISO 2631-1:1997, 8.2.2).
K_ROTATION = {"roll": 0.63, "pitch": 0.40, "yaw": 0.20}


def _sections(p: dict):
    """The analogue sections of weighting ``p`` as ``(b, a, prewarp frequency [Hz])``, coefficients in s."""
    w = {k: 2 * np.pi * v for k, v in p.items() if k.startswith("f")}
    w1, w2, w3, w4 = (w[f"f{i}"] for i in range(1, 5))
    sections = [
        ([1.0, 0.0, 0.0], [1.0, w1 / p["Q1"], w1 ** 2], p["f1"]),
        ([w2 ** 2], [1.0, w2 / p["Q2"], w2 ** 2], p["f2"]),
        ([1 / w3, 1.0], [1 / w4 ** 2, 1 / (p["Q4"] * w4), 1.0], p["f4"]),
    ]
    if "f5" in p:  # the upward step (Wk; We has none)
        w5, w6 = w["f5"], w["f6"]
        sections.append((np.array([1 / w5 ** 2, 1 / (p["Q5"] * w5), 1.0]) * (w5 / w6) ** 2,
                         [1 / w6 ** 2, 1 / (p["Q6"] * w6), 1.0], np.sqrt(p["f5"] * p["f6"])))
    return sections


def weighting_analog(f, p: dict) -> np.ndarray:
    """The analytic weighting ``H(j 2 pi f)`` (complex) of parameters ``p`` (:data:`WK`, :data:`WE`), ``f`` in Hz."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    out = np.ones_like(s)
    for b, a, _ in _sections(p):
        out = out * np.polyval(b, s) / np.polyval(a, s)
    return out


def weighting_sos(fs: float, p: dict, name: str = "Wk") -> np.ndarray:
    """Second-order sections of the digital weighting ``p`` (called ``name`` in errors) at sampling rate ``fs`` [Hz].

    Raises
    ------
    ValueError
        If ``fs`` is below ``2 f2`` (200 Hz): the band-limiting pole at 100 Hz must lie below Nyquist.
    """
    if not fs >= 2 * p["f2"]:
        raise ValueError(f"the {name} filter needs a sampling rate >= {2 * p['f2']:g} Hz (dt <= "
                         f"{1 / (2 * p['f2']):g} s), got {fs:g} Hz")
    from scipy import signal

    sos = []
    for b, a, f_warp in _sections(p):
        # s = 2 fs' (z-1)/(z+1) with fs' = pi f / tan(pi f / fs) maps f_warp to itself
        f_warp = min(f_warp, 0.45 * fs)
        bz, az = signal.bilinear(b, a, fs=np.pi * f_warp / np.tan(np.pi * f_warp / fs))
        sos.append(np.concatenate([bz, az]) / az[0])
    return np.array(sos)


def weighting_filter(x, dt: float, p: dict, name: str = "Wk") -> np.ndarray:
    """``x`` weighted by ``p``, same shape (filtered from rest)."""
    from scipy import signal

    return signal.sosfilt(weighting_sos(1.0 / dt, p, name), np.asarray(x, dtype=float))


def wk_analog(f) -> np.ndarray:
    """The analytic Wk weighting ``H(j 2 pi f)`` (complex), ``f`` in Hz."""
    return weighting_analog(f, WK)


def wk_sos(fs: float) -> np.ndarray:
    """Second-order sections of the digital Wk filter at sampling rate ``fs`` [Hz] (>= 200 Hz)."""
    return weighting_sos(fs, WK)


def wk_filter(acceleration, dt: float) -> np.ndarray:
    """The Wk-weighted acceleration, same shape as ``acceleration`` (filtered from rest)."""
    return weighting_filter(acceleration, dt, WK)


def weighted_rms(acceleration, dt: float) -> float:
    """``a_w``: RMS of the Wk-weighted acceleration over the whole record [m/s**2]."""
    aw = wk_filter(acceleration, dt)
    return float(np.sqrt(np.mean(aw ** 2)))
