"""The Spencer MR damper identified on a rig: records, then the fitted loops.

    python examples/mr_damper_rig.py records       # rig_record.csv, rig_validation.csv here
    ridecontrol identify rig_record.csv --config examples/mr_damper_rig.toml \\
        --validate rig_validation.csv --out out/rig \\
        --fit damper.c0a,damper.c0b,damper.k0,damper.c1a,damper.c1b,damper.x0,damper.alpha_a,damper.alpha_b,damper.gamma,damper.beta,damper.eta
    python examples/mr_damper_rig.py loops out/rig  # out/rig/loops.png: measured against fitted

The estimation record is the rig model (``mr_damper_rig``, the paper's damper with x0 = 14.3 cm)
driven by the "rich" excitation of :func:`ridecontrol.identification.damper_rig_record`: at each
of the paper's voltages 0, 0.75, 1.5 and 2.25 V, 16 cycles of its 2.5 Hz, 1.5 cm sinusoid and 16
of 5 Hz, 0.75 cm, with the voltage stepped a quarter of each cycle; the force with white noise
of 1 % of its RMS. The validation record is the paper's own test (4 cycles of 2.5 Hz, 1.5 cm at
each voltage; other noise). examples/mr_damper_rig.toml starts every fitted parameter 20-30 %
off the paper's value; ``n = 2``, ``A`` and ``k1`` stay at theirs (see the docstring of
:mod:`ridecontrol.models.mr_damper_rig` and docs/identification.md, section 7).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ridecontrol.identification import damper_rig_record, write_record
from ridecontrol.identification.generate import rig_config

ESTIMATION = dict(excitation="rich", cycles=16, seed=1)
VALIDATION = dict(excitation="paper", cycles=4, seed=2)


def records(folder: Path = Path(".")) -> None:
    for name, options in (("rig_record.csv", ESTIMATION), ("rig_validation.csv", VALIDATION)):
        noisy, _ = damper_rig_record(relative_noise=0.01, **options)
        print("wrote", write_record(folder / name, rig_config().model(), noisy))


def loops(fit: Path, validation: Path = Path("rig_validation.csv")) -> None:
    """Force against time, displacement and velocity on the validation record: measured and fitted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ridecontrol.config import load_config
    from ridecontrol.identification import generate_record, read_record

    config = load_config(fit / "fitted.toml")
    model = config.model()
    record = read_record(validation, model)
    _, fitted = generate_record(config, record.t, ["force"], u=record.u, road=record.road)
    measured, simulated = record.signals["force"], fitted.signals["force"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    edges = np.flatnonzero(np.diff(record.u[:, 0])) + 1
    for block, (lo, hi) in enumerate(zip([0, *edges], [*edges, record.n])):
        last_cycle = slice(max(lo, hi - int(round(0.4 / record.dt))), hi)  # the block's last 2.5 Hz cycle
        volts = record.u[lo, 0]
        color = f"C{block}"
        for ax, x in zip(axes[1:], (record.road["x"], record.road["xdot"])):
            ax.plot(100 * x[last_cycle], measured[last_cycle], ".", ms=2, color=color, alpha=0.4)
            ax.plot(100 * x[last_cycle], simulated[last_cycle], color=color, lw=1.0, label=f"{volts:g} V")
    axes[0].plot(record.t, measured, lw=2.0, color="C0", alpha=0.35, label="measured")
    axes[0].plot(record.t, simulated, lw=0.7, color="C3", label="fitted model")
    for ax, xlabel in zip(axes, ["time [s]", "displacement [cm]", "velocity [cm/s]"]):
        ax.set_xlabel(xlabel)
        ax.set_ylabel("force [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    rmse = float(np.sqrt(np.mean((measured - simulated) ** 2)))
    fig.suptitle(f"MR damper rig, the paper's test (validation record): measured (dots) and fitted (lines), "
                 f"RMSE {rmse:.3g} N")
    fig.tight_layout()
    fig.savefig(fit / "loops.png", dpi=110)
    print("wrote", fit / "loops.png", f"(validation RMSE {rmse:.4g} N)")


if __name__ == "__main__":
    what, *rest = sys.argv[1:] or ["records"]
    if what == "records":
        records(*map(Path, rest))
    elif what == "loops":
        loops(*map(Path, rest or ["out/rig"]))
    else:
        sys.exit(f"usage: {sys.argv[0]} records [FOLDER] | loops [FIT_FOLDER [VALIDATION.csv]]")
