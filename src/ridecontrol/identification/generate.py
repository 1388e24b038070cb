"""Generated records: excitations (multisine, sine sweep) and a model's noisy response to them.

The Bouc-Wen benchmark (Noel and Schoukens, 2016) is reproduced as its description and
example script state it (docs/identification.md): a random-phase full multisine with all
lines of resolution ``fs/N`` from ``floor(5/fres)`` to ``ceil(150/fres)`` Hz, scaled to an
RMS of 50 N, ``N = 8192`` samples a period at ``fs = 750 Hz``; the response integrated with
20 sub-steps a sample (15 kHz) from rest; the output ``y`` sampled at 750 Hz with additive
white Gaussian noise. Every draw comes from a seeded :class:`numpy.random.Generator`.
"""

from __future__ import annotations

import numpy as np

from .record import Record
from .simulator import RecordSimulator

__all__ = ["multisine", "sine_sweep", "generate_record", "benchmark_record", "BENCHMARK_FS", "BENCHMARK_NOISE",
           "BENCHMARK_SUBSTEPS", "BENCHMARK_MULTISINE_SAMPLES", "BENCHMARK_SWEEP_SAMPLES"]

#: Sampling frequency of the benchmark's records [Hz].
BENCHMARK_FS = 750.0
#: RK4 sub-steps per sample (the benchmark integrates at 15 kHz).
BENCHMARK_SUBSTEPS = 20
#: Samples a period of the benchmark's multisine (its estimation and multisine test records).
BENCHMARK_MULTISINE_SAMPLES = 8192
#: Samples of the benchmark's sine-sweep test record (``uval_sinesweep``, ``yval_sinesweep``:
#: 153,000 samples at 750 Hz, 204 s).
BENCHMARK_SWEEP_SAMPLES = 153000
#: Standard deviation of the benchmark's output noise [m] (8e-3 mm).
BENCHMARK_NOISE = 8e-6


def multisine(n_per_period: int, fs: float, fmin: float, fmax: float, rms: float, periods: int = 1,
              seed: int = 0, odd: bool = False) -> np.ndarray:
    """A random-phase multisine: unit amplitudes on the lines of ``[fmin, fmax]``, random phases, scaled to ``rms``.

    Lines ``k fs / n_per_period`` for ``k`` from ``floor(fmin/fres)`` to ``ceil(fmax/fres)`` (the
    benchmark's choice), every line (full) or the odd ones (``odd``); ``periods`` periods.
    """
    fres = fs / n_per_period
    lines = np.arange(max(int(np.floor(fmin / fres)), 1), int(np.ceil(fmax / fres)) + 1)
    if odd:
        lines = lines[lines % 2 == 1]
    rng = np.random.default_rng(seed)
    spectrum = np.zeros(n_per_period // 2 + 1, dtype=complex)
    spectrum[lines] = np.exp(2j * np.pi * rng.uniform(size=lines.size))
    u = np.fft.irfft(spectrum, n=n_per_period)
    u *= rms / np.std(u)
    return np.tile(u, periods)


def sine_sweep(n: int, fs: float, f0: float, f1: float, amplitude: float) -> np.ndarray:
    """A linear sine sweep from ``f0`` to ``f1`` [Hz] over ``n`` samples at ``fs``: ``A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))``."""
    t = np.arange(n) / fs
    duration = n / fs
    return amplitude * np.sin(2 * np.pi * (f0 * t + 0.5 * (f1 - f0) * t ** 2 / duration))


def generate_record(config, t, signals, u=None, noise: dict | None = None, relative_noise: float = 0.0,
                    seed: int = 0) -> tuple[Record, Record]:
    """The response of ``config``'s model along sample times ``t``: ``(noisy, clean)`` records.

    The known inputs are ``u`` (samples, (n, nu) or (n,); zero if omitted) and the configured
    road sampled at ``t`` (``model.road_inputs``); the response is simulated exactly as
    :func:`ridecontrol.identify` simulates a record (RK4 steps of ``[horizon] dt``, inputs held,
    the road interpolated from its samples), from ``config.initial_state``. Noise: white
    Gaussian of standard deviation ``noise[signal]``, or ``relative_noise`` times the signal's
    RMS, from ``seed``.
    """
    model = config.model()
    t = np.asarray(t, dtype=float)
    u = np.zeros((t.size, model.n_inputs)) if u is None else np.asarray(u, dtype=float).reshape(t.size, -1)
    w = model.road_inputs(config.road, t)
    road = {name: w[:, j] for j, name in enumerate(model.road_input_names)}
    placeholder = {name: np.zeros(t.size) for name in signals}
    record = Record(t=t, u=u, road=road, signals=placeholder)
    sim = RecordSimulator(model, record, config.horizon.dt, (), list(signals))
    y, _ = sim.run(model, np.array(config.initial_state, dtype=float), False)
    clean = {name: y[:, j].copy() for j, name in enumerate(signals)}
    rng = np.random.default_rng(seed)
    noisy = {}
    for name, values in clean.items():
        sigma = (noise or {}).get(name, relative_noise * np.sqrt(np.mean(values ** 2)))
        noisy[name] = values + sigma * rng.standard_normal(values.size) if sigma else values.copy()
    return Record(t=t, u=u, road=road, signals=noisy), Record(t=t, u=u, road=road, signals=clean)


def benchmark_config(**values):
    """A configuration of the benchmark system from rest with the benchmark's 15 kHz step (keys override)."""
    from ..config import Config
    from ..params import Horizon

    dt = 1.0 / (BENCHMARK_FS * BENCHMARK_SUBSTEPS)
    config = Config(model_kind="bouc_wen_benchmark").replace(horizon=Horizon(T=8192 * dt, dt=dt))
    return config.with_values({"initial_state.y": 0.0} | values)


def benchmark_record(excitation: str = "multisine", n: int | None = None, periods: int = 1, seed: int = 0,
                     noise: float = BENCHMARK_NOISE, config=None, sweep=(5.0, 150.0), amplitude: float = 50.0):
    """A record of the benchmark system: ``(noisy, clean)``.

    ``excitation``: ``"multisine"`` (``n`` samples a period, 8192 by default, ``periods``
    periods, 5-150 Hz, RMS ``amplitude``; phases from ``seed``) or ``"sweep"`` (``n * periods``
    samples, 153,000 by default as the benchmark's sine-sweep test record, linear from
    ``sweep[0]`` to ``sweep[1]`` Hz, peak ``amplitude``: the band and amplitude of the
    benchmark's sweep are not stated in the sources at hand, see docs/identification.md).
    Output ``y`` with white noise of standard deviation ``noise`` [m] (from ``seed + 1``).
    """
    if n is None:
        n = BENCHMARK_SWEEP_SAMPLES if excitation == "sweep" else BENCHMARK_MULTISINE_SAMPLES
    config = config or benchmark_config()
    if excitation == "multisine":
        u = multisine(n, BENCHMARK_FS, 5.0, 150.0, amplitude, periods=periods, seed=seed)
    elif excitation == "sweep":
        u = sine_sweep(n * periods, BENCHMARK_FS, sweep[0], sweep[1], amplitude)
    else:
        raise ValueError(f"excitation must be 'multisine' or 'sweep', got {excitation!r}")
    t = np.arange(u.size) / BENCHMARK_FS
    return generate_record(config, t, ["y"], u=u, noise={"y": noise}, seed=seed + 1)
