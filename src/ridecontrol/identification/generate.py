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

__all__ = ["multisine", "sine_sweep", "generate_record", "benchmark_record", "rig_config", "damper_rig_record",
           "RIG_FS", "RIG_SUBSTEPS", "PAPER_VOLTS", "BENCHMARK_FS", "BENCHMARK_NOISE",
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
                    seed: int = 0, road: dict | None = None) -> tuple[Record, Record]:
    """The response of ``config``'s model along sample times ``t``: ``(noisy, clean)`` records.

    The known inputs are ``u`` (samples, (n, nu) or (n,); zero if omitted) and the road inputs
    ``road`` (name -> samples at ``t``, every one of ``model.road_input_names``; by default the
    configured road sampled at ``t``, ``model.road_inputs``); the response is simulated exactly as
    :func:`ridecontrol.identify` simulates a record (RK4 steps of ``[horizon] dt``, inputs held,
    the road interpolated from its samples), from ``config.initial_state``. Noise: white
    Gaussian of standard deviation ``noise[signal]``, or ``relative_noise`` times the signal's
    RMS, from ``seed``.
    """
    model = config.model()
    t = np.asarray(t, dtype=float)
    u = np.zeros((t.size, model.n_inputs)) if u is None else np.asarray(u, dtype=float).reshape(t.size, -1)
    if road is None:
        w = model.road_inputs(config.road, t)
        road = {name: w[:, j] for j, name in enumerate(model.road_input_names)}
    else:
        missing = [name for name in model.road_input_names if name not in road]
        if missing:
            raise ValueError(f"road gives no samples of {missing}; {model.name} needs {list(model.road_input_names)}")
        road = {name: np.asarray(road[name], dtype=float) for name in model.road_input_names}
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


#: Sampling frequency of a generated damper-rig record [Hz].
RIG_FS = 1000.0
#: RK4 sub-steps per rig sample: a 50 us step (the damper's hysteresis relaxes at some 2e4 1/s
#: at the paper's 24 cm/s, and RK4 is stable below about 2.8 / 2e4 = 140 us).
RIG_SUBSTEPS = 20
#: The paper's test voltages [V] (Spencer et al. 1997: 2.5 Hz, 1.5 cm).
PAPER_VOLTS = (0.0, 0.75, 1.5, 2.25)


def rig_config(duration: float = 1.0, **values):
    """A configuration of the damper rig (``mr_damper_rig``) with the paper's accumulator
    displacement ``x0 = 0.143 m``, from rest, with the step of :data:`RIG_FS` and
    :data:`RIG_SUBSTEPS` (keys override, e.g. ``{"damper.c0a": 2000.0}``)."""
    from ..config import Config
    from ..elements.mr_damper import PAPER_X0
    from ..params import Horizon

    dt = 1.0 / (RIG_FS * RIG_SUBSTEPS)
    config = Config(model_kind="mr_damper_rig").replace(horizon=Horizon(T=duration, dt=dt))
    return config.with_values({"damper.x0": PAPER_X0} | values)


def damper_rig_record(config=None, excitation: str = "paper", volts=PAPER_VOLTS, cycles: int = 4,
                      amplitude: float = 0.015, frequency: float = 2.5, relative_noise: float = 0.01,
                      seed: int = 0, fs: float = RIG_FS):
    """A damper-rig record: prescribed displacement ``x`` and velocity ``xdot``, voltage command
    ``v``, and the measured ``force`` with white Gaussian noise of ``relative_noise`` times its
    RMS (from ``seed``): ``(noisy, clean)``, simulated from rest by :func:`generate_record`.

    ``excitation``:

    ``"paper"``
        the paper's test: ``x = amplitude sin(2 pi frequency t)`` for ``cycles`` cycles at each of
        ``volts`` in turn (the voltage steps at the start of each block of cycles);
    ``"rich"``
        the same blocks, each followed by as many cycles at twice the frequency and half the
        amplitude (the same peak velocity, a quarter of the displacement: the pre-yield part of
        the loops, where ``k0`` and the roll-off ``c1`` show), and the voltage stepped within
        the blocks as well (the filter's rate ``eta``).

    ``config`` defaults to :func:`rig_config` (the paper's damper); its ``[horizon] dt`` must
    divide ``1/fs``.
    """
    if excitation not in ("paper", "rich"):
        raise ValueError(f"excitation must be 'paper' or 'rich', got {excitation!r}")
    period = 1.0 / frequency
    n_block = int(round(cycles * period * fs))
    t_block = np.arange(n_block) / fs
    omega = 2 * np.pi * frequency
    x, xdot, v = [], [], []
    for volt in volts:
        x.append(amplitude * np.sin(omega * t_block))
        xdot.append(amplitude * omega * np.cos(omega * t_block))
        v.append(np.full(n_block, float(volt)))
        if excitation == "rich":
            x.append(0.5 * amplitude * np.sin(2 * omega * t_block))
            xdot.append(amplitude * omega * np.cos(2 * omega * t_block))
            # half a cycle at the next of the paper's voltages (or the previous at the last), then back
            other = volts[(list(volts).index(volt) + 1) % len(volts)]
            block = np.full(n_block, float(volt))
            block[(t_block % period) < 0.25 * period] = other
            v.append(block)
    x, xdot, v = (np.concatenate(a) for a in (x, xdot, v))
    t = np.arange(x.size) / fs
    if config is None:
        config = rig_config(duration=float(t[-1]))
    return generate_record(config, t, ["force"], u=v, relative_noise=relative_noise, seed=seed,
                           road={"x": x, "xdot": xdot})
