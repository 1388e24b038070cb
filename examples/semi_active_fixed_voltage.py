"""The best fixed voltage of the semi-active example: the MR damper held at a constant command,
swept over [0, v_max], with the comfort metric `ridecontrol compare` reports (the ISO 2631-1
Wk-weighted RMS body acceleration) and the suspension travel and tyre load beside it.

    python examples/semi_active_fixed_voltage.py [--config FILE] [--T SECONDS] [voltages ...]
"""

import argparse
import tomllib
from pathlib import Path

import numpy as np

from ridecontrol.comparison import evaluate
from ridecontrol.config import Config
from ridecontrol.controllers import CONTROLLERS

EXAMPLE = Path(__file__).resolve().parent / "semi_active_iso_c.toml"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=EXAMPLE, help="a semi-active configuration (the example by default)")
    parser.add_argument("--T", type=float, default=None, help="horizon [s] (the example's by default)")
    parser.add_argument("voltages", type=float, nargs="*", default=[0.0, 0.1, 0.2, 0.4, 0.8, 1.5, 2.25])
    args = parser.parse_args(argv)
    data = tomllib.loads(args.config.read_text())
    if args.T is not None:
        data["horizon"]["T"] = args.T
    config = Config.from_dict(data)
    problem = config.problem()
    params = config.sections["controllers"]
    print("| voltage [V] | a_w (Wk) [m/s^2] | travel rms [m] | travel max [m] | tyre load rms [-] |")
    print("|---|---|---|---|---|")
    rows = []
    for volts in args.voltages:
        controller = CONTROLLERS["semi_fixed"](params.with_settings("semi_fixed", voltage=volts))
        m = evaluate(problem, controller.design(problem)).metrics
        rows.append((volts, m["wk_rms_body_acceleration"]))
        print(f"| {volts:g} | {m['wk_rms_body_acceleration']:.4f} | {m['rms_suspension_travel']:.4f} | "
              f"{m['max_suspension_travel']:.4f} | {m['rms_tyre_load_ratio']:.4f} |", flush=True)
    best = min(rows, key=lambda r: r[1])
    print(f"best fixed voltage of these: {best[0]:g} V, a_w {best[1]:.4f} m/s^2")


if __name__ == "__main__":
    main()
