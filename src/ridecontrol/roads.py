"""Road profiles ``h(t)`` seen by a wheel, and their exact time derivatives ``hdot(t)``.

Every profile is a function of time (a vehicle speed turns a spatial profile into one),
vectorised over ``t``. Profiles are frozen, validated dataclasses; :data:`ROADS` maps the
``kind`` used in configuration files to the class.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict
from functools import cached_property
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, Strict, field_validator, model_validator
from pydantic.dataclasses import dataclass

from .params import STRICT, ConfigError, NonNegative, Positive, Real, Seed
from .registry import Registry

__all__ = ["RoadProfile", "HarmonicRoad", "FlatRoad", "ISO8608Road", "ISO8608TwoTrackRoad", "BumpRoad",
           "MeasuredRoad", "MeasuredTwoTrackRoad", "SampledTrack", "WaveSum", "isotropic_coherence", "DelayedRoad", "SumRoad", "ROADS", "register_road", "ISO8608_GD_N0", "ISO8608_N0", "ISO8608_BAND"]


class RoadProfile:
    """A road elevation ``h(t)`` [m] and its rate ``hdot(t)`` [m/s]."""

    kind: ClassVar[str]

    def h(self, t):
        raise NotImplementedError

    def hdot(self, t):
        raise NotImplementedError

    def describe(self) -> dict:
        """The profile's defining data, JSON-serialisable (stored with results)."""
        return {"kind": self.kind, **{k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}}

    @property
    def title(self) -> str:
        """A short name for figure titles."""
        return f"{self.kind} road"

    @property
    def right_track(self) -> RoadProfile | None:
        """The right track of a two-track road (``h``, ``hdot`` are then the left track's); ``None``
        for a single-track road, whose one profile a car with two tracks maps onto both itself
        (:class:`ridecontrol.models.FullCar`: its ``right_track_gain`` and ``right_track_offset``)."""
        return None


@dataclass(frozen=True, config=STRICT)
class FlatRoad(RoadProfile):
    """``h = 0``."""

    kind: ClassVar[str] = "flat"

    def h(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))

    def hdot(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))


@dataclass(frozen=True, config=STRICT)
class HarmonicRoad(RoadProfile):
    """Sum of sines, ``h(t) = sum_i H_i sin(2 pi f_i t + phase_i)``: the paper's worst case."""

    kind: ClassVar[str] = "harmonic"

    @property
    def title(self):
        return "harmonic road (" + ", ".join(f"{f:g}" for f in self.frequencies) + " Hz)"

    amplitudes: tuple[Real, ...] = (0.12, 0.03)
    """Amplitudes H_i [m]."""
    frequencies: tuple[Positive, ...] = (1.0, 10.0)
    """Frequencies f_i [Hz]."""
    phases: tuple[Real, ...] | None = Field(default=None)
    """Phases [rad]; zero when omitted."""

    @model_validator(mode="after")
    def _same_lengths(self):
        n = len(self.amplitudes)
        if len(self.frequencies) != n or (self.phases is not None and len(self.phases) != n):
            raise ValueError("amplitudes, frequencies and phases must have the same length")
        return self

    def _arg(self, t):
        phases = np.zeros(len(self.amplitudes)) if self.phases is None else np.asarray(self.phases)
        return 2 * np.pi * np.asarray(self.frequencies) * np.asarray(t, dtype=float)[..., None] + phases

    def h(self, t):
        return np.sin(self._arg(t)) @ np.asarray(self.amplitudes)

    def hdot(self, t):
        return np.cos(self._arg(t)) @ (2 * np.pi * np.asarray(self.frequencies) * np.asarray(self.amplitudes))


# --- ISO 8608 random road ------------------------------------------------------------

#: ISO 8608 road classes: geometric mean of the displacement PSD ``Gd(n0)`` at the
#: reference spatial frequency ``n0 = 0.1`` cycles/m [m**3]. Each class is four times the
#: previous one (a factor 2 in RMS elevation).
ISO8608_GD_N0: dict[str, float] = {
    "A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6,
    "E": 4096e-6, "F": 16384e-6, "G": 65536e-6, "H": 262144e-6,
}
ISO8608_N0 = 0.1
"""Reference spatial frequency of ISO 8608 [cycles/m]."""

#: Spatial-frequency range of ISO 8608's classification [cycles/m].
ISO8608_BAND = (0.011, 2.83)

_EVAL_BLOCK = 4096  # time samples per block when summing many sinusoids (bounded memory)


def iso_block(n_waves: int) -> int:
    """Time samples per block for ``n_waves`` sinusoids: 4096 up to 1000 waves, then fewer, so
    that a block holds at most about 4096 x 1000 values (~33 MB)."""
    return _EVAL_BLOCK if n_waves <= 1000 else max(16, _EVAL_BLOCK * 1000 // n_waves)


@dataclass(frozen=True, config=STRICT)
class ISO8608Road(RoadProfile):
    """Random road of an ISO 8608 class, driven at a constant speed.

    Sum of sinusoids in space, ``h(x) = sum_i A_i cos(2 pi n_i x + phi_i)``, ``x = speed*t``,
    with ``n_waves`` equally wide bands covering ``[n_min, n_max]``, ``n_i`` the band
    centres, random phases ``phi_i`` uniform on ``[0, 2 pi)`` drawn from ``seed``, and
    amplitudes ``A_i = sqrt(2 int_band Gd(n) dn)`` so that each band carries exactly the
    variance of the PSD ``Gd(n) = Gd(n0) (n/n0)**(-waviness)``. The profile variance is then
    ``int Gd dn``, which for ``waviness = 2`` is ``Gd(n0) n0**2 (1/n_min - 1/n_max)``.

    References
    ----------
    ISO 8608:2016, Mechanical vibration - Road surface profiles - Reporting of measured data.
    """

    kind: ClassVar[str] = "iso8608"

    @property
    def title(self):
        return f"ISO 8608 class {self.road_class} road at {self.speed:g} m/s"

    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = "C"
    """ISO 8608 class, A (very good) to H (very poor); case-insensitive ("c" is "C")."""
    speed: Positive = 20.0
    """Vehicle speed [m/s]."""
    seed: Seed = 0
    """Seed of the random phases: the same seed gives the same road."""
    n_waves: Annotated[int, Strict(), Field(ge=1, le=100000)] = 1000
    """Number of sinusoids (spatial-frequency bands)."""
    n_min: Positive = ISO8608_BAND[0]
    """Lowest spatial frequency [cycles/m]."""
    n_max: Positive = ISO8608_BAND[1]
    """Highest spatial frequency [cycles/m]."""
    waviness: Positive = 2.0
    """Exponent w of ``Gd(n) = Gd(n0) (n/n0)**(-w)`` [-]."""

    @field_validator("road_class", mode="before")
    @classmethod
    def _upper_case(cls, value):
        return value.strip().upper() if isinstance(value, str) and len(value.strip()) == 1 else value

    @model_validator(mode="after")
    def _band(self):
        if not self.n_min < self.n_max:
            raise ValueError(f"n_max: must be > n_min = {self.n_min}, got {self.n_max}")
        return self

    @property
    def gd_n0(self) -> float:
        """``Gd(n0)`` of the class [m**3]."""
        return ISO8608_GD_N0[self.road_class]

    def _psd_integral(self, lo, hi):
        """``int_lo^hi Gd(n) dn`` [m**2]."""
        w, c = self.waviness, self.gd_n0 * ISO8608_N0 ** self.waviness
        if w == 1.0:
            return c * np.log(hi / lo)
        return c * (hi ** (1.0 - w) - lo ** (1.0 - w)) / (1.0 - w)

    @property
    def variance(self) -> float:
        """Variance of the elevation, ``int_{n_min}^{n_max} Gd(n) dn`` [m**2]."""
        return float(self._psd_integral(self.n_min, self.n_max))

    def waves(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(n_i, A_i, phi_i)``: spatial frequencies [cycles/m], amplitudes [m], phases [rad]."""
        edges = np.linspace(self.n_min, self.n_max, self.n_waves + 1)
        n = 0.5 * (edges[:-1] + edges[1:])
        amplitude = np.sqrt(2.0 * self._psd_integral(edges[:-1], edges[1:]))
        phase = np.random.default_rng(self.seed).uniform(0.0, 2.0 * np.pi, self.n_waves)
        return n, amplitude, phase

    def h(self, t):
        return wave_sum(t, self.speed, self.waves(), derivative=False)

    def hdot(self, t):
        return wave_sum(t, self.speed, self.waves(), derivative=True)


def wave_sum(t, speed, waves, derivative: bool):
    """``sum_i A_i cos(2 pi n_i speed t + phi_i)`` (or its time derivative) for ``waves = (n_i, A_i, phi_i)``,
    in blocks of time samples (bounded memory)."""
    n, amplitude, phase = waves
    omega = 2.0 * np.pi * n * speed  # temporal angular frequencies [rad/s]
    t = np.asarray(t, dtype=float)
    flat = t.ravel()
    out = np.empty_like(flat)
    weights = -omega * amplitude if derivative else amplitude
    wave = np.sin if derivative else np.cos
    size = iso_block(len(n))
    for start in range(0, flat.size, size):
        block = flat[start:start + size]
        out[start:start + size] = wave(np.multiply.outer(block, omega) + phase) @ weights
    return out.reshape(t.shape)


class WaveSum(RoadProfile):
    """A sum of sinusoids in space, ``(n_i, A_i, phi_i)``, driven at ``speed``: the right track of
    :class:`ISO8608TwoTrackRoad`."""

    kind = "waves"

    def __init__(self, waves, speed: float):
        self.waves, self.speed = waves, float(speed)

    def h(self, t):
        return wave_sum(t, self.speed, self.waves, derivative=False)

    def hdot(self, t):
        return wave_sum(t, self.speed, self.waves, derivative=True)

    def describe(self) -> dict:
        return {"kind": self.kind, "speed": self.speed, "n_waves": len(self.waves[0])}


def isotropic_coherence(n, track_width, waviness=2.0):
    """Coherence ``rho(n) = G_lr(n)/G(n)`` of two parallel tracks ``track_width`` apart on an isotropic
    surface whose profiles have the PSD ``G(n) ~ n**(-waviness)`` [-]; its square is the magnitude-squared
    coherence (see :class:`ISO8608TwoTrackRoad`)."""
    from scipy.special import gamma, kv

    nu = 0.5 * waviness
    a = 2.0 * np.pi * np.asarray(n, dtype=float) * track_width
    with np.errstate(invalid="ignore"):  # a = 0: the limit 1 (the same track)
        rho = 2.0 ** (1.0 - nu) / gamma(nu) * a ** nu * kv(nu, a)
    return np.where(a > 0.0, rho, 1.0)


@dataclass(frozen=True, config=STRICT)
class ISO8608TwoTrackRoad(ISO8608Road):
    """Left and right tracks of an ISO 8608 class, ``track_width`` apart, correlated as on an
    isotropic road surface.

    The left track is the :class:`ISO8608Road` of the same data (the same seed gives the same
    left track). Isotropy (Dodds and Robson 1973; Kamash and Robson 1978) makes the surface's 2-D
    PSD a function of ``|kappa|`` alone; the one of the profiles' ``Gd(n) ~ n**(-w)`` is
    ``S(kappa) ~ |kappa|**(-(w+1))``. The cross-spectrum of two parallel tracks a distance ``b``
    apart, ``G_lr(n) = int S(sqrt(n**2 + m**2)) cos(2 pi m b) dm``, is then real and
    ``rho(n) = G_lr/Gd = 2**(1-nu)/Gamma(nu) (2 pi n b)**nu K_nu(2 pi n b)``, ``nu = w/2``
    (Basset's integral, ``int_0^inf cos(a u) (1 + u**2)**(-nu-1/2) du``; ``K_nu`` the modified
    Bessel function of the second kind). For ISO 8608's ``w = 2``: ``rho = 2 pi n b K_1(2 pi n b)``.
    The magnitude-squared coherence (``scipy.signal.coherence``'s) is ``rho**2``
    (:meth:`coherence`): at ``b = 1.55`` m, 0.92 at 0.02, 0.38 at 0.1 and 0.09 at 0.2 cycles/m.
    The model takes the power law beyond the band ``[n_min, n_max]`` in the lateral direction.

    Synthesis: band ``i`` of the left track is ``A_i cos(2 pi n_i x + phi_i)``; the right track's is
    a common part ``rho_i A_i cos(2 pi n_i x + phi_i)`` plus an independent part
    ``sqrt(1 - rho_i**2) A_i cos(2 pi (n_i + dn/2) x + psi_i)`` with its own phases ``psi_i``
    (``rho_i = rho(n_i)``, ``dn`` the band width). The independent part lies half a band above the
    common one so that the two never add at one frequency with a fixed phase (that would make the
    right track's power per band random): each track carries exactly the class's variance per
    band, and over a road much longer than ``2/dn`` the cross-spectrum is ``rho Gd``.

    References
    ----------
    ISO 8608:2016. C. J. Dodds, J. D. Robson, The description of road surface roughness,
    J. Sound Vib. 31(2), 175-183, 1973. K. M. A. Kamash, J. D. Robson, The application of
    isotropy in road surface modelling, J. Sound Vib. 57(1), 89-100, 1978.
    """

    kind: ClassVar[str] = "iso8608_two_track"

    @property
    def title(self):
        return f"ISO 8608 class {self.road_class} two-track road at {self.speed:g} m/s"

    track_width: Positive = 1.55
    """Lateral distance between the left and right tracks (the car's track width) [m]."""

    def coherence(self, n):
        """The model's magnitude-squared coherence of the tracks at spatial frequencies ``n`` [-]."""
        return isotropic_coherence(n, self.track_width, self.waviness) ** 2

    def right_waves(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(n_i, A_i, phi_i)`` of the right track: the common waves, then the independent ones."""
        n, amplitude, phase = self.waves()
        rho = isotropic_coherence(n, self.track_width, self.waviness)
        rng = np.random.default_rng(self.seed)
        rng.uniform(0.0, 2.0 * np.pi, self.n_waves)  # the left track's phases
        independent = rng.uniform(0.0, 2.0 * np.pi, self.n_waves)
        half_band = 0.5 * (self.n_max - self.n_min) / self.n_waves
        weights = np.concatenate([rho, np.sqrt(1.0 - rho ** 2)])
        return np.concatenate([n, n + half_band]), weights * np.tile(amplitude, 2), np.concatenate([phase, independent])

    @property
    def right_track(self) -> WaveSum:
        return WaveSum(self.right_waves(), self.speed)


# --- a single bump -------------------------------------------------------------------


@dataclass(frozen=True, config=STRICT)
class BumpRoad(RoadProfile):
    """One half-cosine bump, ``h = height/2 (1 - cos(2 pi (x - start)/length))`` on
    ``start <= x <= start + length``, flat elsewhere; ``x = speed*t``.

    ``h`` and ``hdot`` are continuous (``hdot`` has kinks at both ends).
    """

    kind: ClassVar[str] = "bump"

    @property
    def title(self):
        return f"{self.height:g} m x {self.length:g} m bump at {self.speed:g} m/s"

    height: Real = 0.05
    """Bump height [m]; negative for a pothole."""
    length: Positive = 2.0
    """Bump length along the road [m]."""
    speed: Positive = 10.0
    """Vehicle speed [m/s]."""
    start: NonNegative = 5.0
    """Distance travelled when the wheel reaches the bump [m] (at ``t = start/speed``)."""
    side: Literal["both", "left", "right"] = "both"
    """The track the bump lies on: "both" (one road under both sides), or only the "left" or "right" track (a two-track road, the other track flat; a single-track model rides the left)."""

    def _phase(self, t):
        x = self.speed * np.asarray(t, dtype=float) - self.start
        on = (x >= 0.0) & (x <= self.length) & (self.side != "right")  # h is the left track's
        return 2.0 * np.pi * x / self.length, on

    def h(self, t):
        theta, on = self._phase(t)
        return np.where(on, 0.5 * self.height * (1.0 - np.cos(theta)), 0.0)

    def hdot(self, t):
        theta, on = self._phase(t)
        return np.where(on, np.pi * self.height * self.speed / self.length * np.sin(theta), 0.0)

    @property
    def right_track(self) -> RoadProfile | None:
        if self.side == "both":
            return None
        return FlatRoad() if self.side == "left" else dataclasses.replace(self, side="both")


# --- a measured profile --------------------------------------------------------------


@dataclass(frozen=True, config=STRICT)
class MeasuredRoad(RoadProfile):
    """A measured profile read from a CSV file with a header line: columns ``t,h``
    (time [s], elevation [m]) or ``x,h`` (distance [m], elevation [m], needs ``speed``).

    Interpolated by a global not-a-knot cubic spline (``"cubic"``, ``hdot`` its exact
    derivative, continuous), or locally: piecewise linearly (``"linear"``, ``hdot`` the slope
    of each segment), by PCHIP (``"pchip"``, monotone piecewise cubic Hermite, C1) or by
    Akima's piecewise cubic (``"akima"``, C1). The global spline makes ``h(t)`` depend on
    every sample, also those far ahead of ``t`` (by about 1e-14 m 50 ms ahead): a causal
    study on it is not exactly causal. A local interpolant depends only on the samples next
    to ``t`` (linear: the two around it; PCHIP and Akima: two and three on each side), so the
    ``preview`` study takes PCHIP for a cubic profile. Evaluating outside the measured range
    is an error, never a silent extrapolation; a delayed copy of the road
    (:class:`DelayedRoad`: a late preview, a late plant) holds the first sample before it. A relative ``file`` in a
    configuration file is relative to that file's folder (:func:`ridecontrol.config.load_config`).
    """

    kind: ClassVar[str] = "measured"

    @property
    def title(self):
        return f"measured road {Path(self.file).name}" + (f" at {self.speed:g} m/s" if self.speed else "")

    file: str = ""
    """CSV file with columns t,h or x,h."""
    speed: Positive | None = None
    """Vehicle speed [m/s]; required for an x,h profile, not allowed for t,h."""
    interpolation: Literal["cubic", "linear", "pchip", "akima"] = "cubic"
    """Interpolant between samples: "cubic" (a global not-a-knot spline: h(t) depends on samples far ahead), or a local one that depends only on the neighbouring samples: "linear", "pchip" (monotone cubic Hermite) or "akima"."""

    #: the interpolants that depend only on the samples next to t
    LOCAL: ClassVar[tuple[str, ...]] = ("linear", "pchip", "akima")
    #: the file's height columns, the first the track that ``h`` reads
    HEIGHTS: ClassVar[tuple[str, ...]] = ("h",)

    @model_validator(mode="after")
    def _load(self):
        from .io import read_csv
        from .guards import excerpt, input_exists, quote_content

        path = Path(self.file)
        if not self.file or not input_exists(path):  # a sweep's case may get the content, not the file
            raise ValueError(f"file: no such file {excerpt(self.file, 200)}")
        # read_csv reads only a regular UTF-8 file of bounded size and quotes at most a short
        # excerpt of a bad line: a file that is no road profile does not end up in messages
        try:
            columns = read_csv(path, key="file")
        except ConfigError as error:  # pydantic keeps str(error): its rule keeps the marks of quoted content
            raise ValueError(f"file: {error.rule}") from None
        names, heights = set(columns), self.HEIGHTS
        expected = " or ".join(",".join((along, *heights)) for along in "tx")
        if not set(heights) <= names or not names & {"t", "x"} or {"t", "x"} <= names:
            raise ValueError(f"file: line 1 of {path} must name the columns {expected}; found "
                             f"{quote_content(','.join(columns))}")
        if "x" in names and self.speed is None:
            raise ValueError("speed: required for a profile given against distance x")
        if "t" in names and self.speed is not None:
            raise ValueError("speed: not used for a profile given against time t; remove it")
        along = "t" if "t" in names else "x"
        for name in (along, *heights):
            bad = ~np.isfinite(columns[name])
            if bad.any():  # +1 header, +1 from 1
                raise ValueError(f"file: line {int(np.flatnonzero(bad)[0]) + 2}, column {name} of {path} is not "
                                 "a finite number")
        t = columns["t"] if along == "t" else columns["x"] / self.speed
        if t.size < 4:
            raise ValueError(f"file: {path} has {t.size} samples; at least 4 are needed")
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"file: the {along} column of {path} must increase strictly")
        object.__setattr__(self, "_tracks", tuple(SampledTrack(t, columns[name], self.interpolation, self.file)
                                                  for name in heights))
        return self

    @property
    def t_range(self) -> tuple[float, float]:
        """First and last measured instant [s]."""
        return self._tracks[0].t_range

    def h(self, t):
        return self._tracks[0].h(t)

    def hdot(self, t):
        return self._tracks[0].hdot(t)


class SampledTrack(RoadProfile):
    """Samples ``h`` at instants ``t`` interpolated as :class:`MeasuredRoad` says, read from ``file``
    (named in errors): one track of a measured road."""

    kind = "sampled"

    def __init__(self, t, h, interpolation: str, file: str):
        self._samples, self.interpolation, self.file = (t, h), interpolation, file

    def describe(self) -> dict:
        return {"kind": self.kind, "file": self.file, "interpolation": self.interpolation}

    @property
    def t_range(self) -> tuple[float, float]:
        """First and last measured instant [s]."""
        t, _ = self._samples
        return float(t[0]), float(t[-1])

    def _check(self, t):
        t = np.asarray(t, dtype=float)
        lo, hi = self.t_range
        if t.size and t.max() > hi + 1e-12:
            raise ConfigError("road.file", f"{self.file} covers t in [{lo:g}, {hi:g}] s but t = {t.max():g} s "
                                           "is needed; shorten the horizon or give a longer profile")
        if t.size and t.min() < lo - 1e-12:
            raise ConfigError("road.file", f"{self.file} starts at t = {lo:g} s but t = {t.min():g} s is needed "
                                           "(a delayed copy of the road, such as a rear wheel's or a late road, "
                                           "reads before the start); give a profile that starts earlier")
        return t

    @cached_property
    def _spline(self):
        from scipy.interpolate import Akima1DInterpolator, CubicSpline, PchipInterpolator

        cls = {"cubic": CubicSpline, "pchip": PchipInterpolator, "akima": Akima1DInterpolator}[self.interpolation]
        return cls(*self._samples)

    def h(self, t):
        t = self._check(t)
        if self.interpolation != "linear":
            return self._spline(t)
        return np.interp(t, *self._samples)

    def hdot(self, t):
        t = self._check(t)
        if self.interpolation != "linear":
            return self._spline(t, 1)
        ts, hs = self._samples
        slope = np.diff(hs) / np.diff(ts)
        # the segment [t_i, t_i+1) holds t; the last sample belongs to the last segment
        return slope[np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(slope) - 1)]


@dataclass(frozen=True, config=STRICT)
class MeasuredTwoTrackRoad(MeasuredRoad):
    """A measured two-track profile: a CSV file with columns ``t,h_left,h_right`` (time [s], the
    left and right tracks' elevations [m]) or ``x,h_left,h_right`` (distance [m], needs ``speed``),
    each track read and interpolated as :class:`MeasuredRoad` reads its one; ``h`` is the left track."""

    kind: ClassVar[str] = "measured_two_track"
    HEIGHTS: ClassVar[tuple[str, ...]] = ("h_left", "h_right")

    file: str = ""
    """CSV file with columns t,h_left,h_right or x,h_left,h_right."""

    @property
    def title(self):
        return "two-track " + super().title

    @property
    def right_track(self) -> SampledTrack:
        return self._tracks[1]


# --- compositions (used to perturb a road; not configuration kinds) ------------------


class DelayedRoad(RoadProfile):
    """``road`` reached ``delay`` seconds later: ``h(t) = road.h(t - delay)``.

    A road that starts at a time (a measured profile's first sample, :attr:`MeasuredRoad.t_range`)
    is held at its first height before it (``hdot = 0``), as the half-car's rear wheel holds
    ``h(0)`` until it reaches the front wheel's start: behind its start the road is not known.
    A road given for every time (harmonic, ISO 8608, bump) is read at ``t - delay`` throughout.
    """

    kind = "delayed"

    def __init__(self, road: RoadProfile, delay: float):
        self.road, self.delay = road, float(delay)

    def _shifted(self, t):
        """``t - delay``, and where it falls before the road's start (held there)."""
        shifted = np.asarray(t, dtype=float) - self.delay
        start = getattr(self.road, "t_range", (-np.inf,))[0]
        before = shifted < start
        return np.where(before, start, shifted), before

    def h(self, t):
        shifted, _ = self._shifted(t)
        return self.road.h(shifted)

    def hdot(self, t):
        shifted, before = self._shifted(t)
        return np.where(before, 0.0, self.road.hdot(shifted))

    def describe(self) -> dict:
        return {"kind": self.kind, "delay": self.delay, "road": self.road.describe()}

    @property
    def right_track(self):
        right = self.road.right_track
        return None if right is None else DelayedRoad(right, self.delay)


class SumRoad(RoadProfile):
    """The elevation of several profiles added, e.g. a harmonic road with extra roughness."""

    kind = "sum"

    def __init__(self, *roads: RoadProfile):
        self.roads = roads

    def h(self, t):
        return sum(road.h(t) for road in self.roads)

    def hdot(self, t):
        return sum(road.hdot(t) for road in self.roads)

    def describe(self) -> dict:
        return {"kind": self.kind, "roads": [road.describe() for road in self.roads]}

    @property
    def right_track(self):
        """With a two-track road among the terms, the sum of the right tracks (a single-track term under both)."""
        rights = [road.right_track for road in self.roads]
        if all(right is None for right in rights):
            return None
        return SumRoad(*(road if right is None else right for road, right in zip(self.roads, rights)))


#: Configuration ``[road] kind`` -> profile class.
ROADS = Registry("road", RoadProfile, key="kind")
#: Make a profile class (a frozen, validated dataclass whose fields are its configuration keys)
#: the road of ``[road] kind = cls.kind``.
register_road = ROADS.register


for _cls in (HarmonicRoad, FlatRoad, ISO8608Road, ISO8608TwoTrackRoad, BumpRoad, MeasuredRoad,
             MeasuredTwoTrackRoad):
    register_road(_cls)
