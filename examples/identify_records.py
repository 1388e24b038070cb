"""Write the records and the starting configuration of the README's identification example.

    python examples/identify_records.py            # record.csv, validation.csv, start.toml here
    ridecontrol identify record.csv --config start.toml --validate validation.csv --starts 3 \\
        --fit vehicle.k2,vehicle.r2,bouc_wen.alpha=0.01:1,bouc_wen.beta,bouc_wen.gamma --out fit

The paper's quarter-car on an ISO 8608 class D road at 20 m/s for 10 s at 1 kHz: wheel and
body acceleration and suspension deflection with noise of 1 % of each signal's RMS. The
validation record is a second class D road (another seed). The start is 30-40 % off the truth.
"""

from pathlib import Path

import numpy as np

from ridecontrol import Config
from ridecontrol.identification import generate_record, write_record
from ridecontrol.params import Horizon
from ridecontrol.roads import ISO8608Road

SIGNALS = ["wheel_acceleration", "body_acceleration", "deflection"]
OFF = {"vehicle.k2": 1.3, "vehicle.r2": 0.7, "bouc_wen.alpha": 0.7, "bouc_wen.beta": 1.4, "bouc_wen.gamma": 0.6}


def main(folder: Path = Path(".")) -> None:
    t = np.arange(0, 10.0 + 1e-9, 0.001)
    for name, seed in (("record.csv", 1), ("validation.csv", 2)):
        config = Config(road=ISO8608Road(road_class="D", speed=20.0, seed=seed)).replace(horizon=Horizon(T=10.0))
        noisy, _ = generate_record(config, t, SIGNALS, relative_noise=0.01, seed=5)
        print("wrote", write_record(folder / name, config.model(), noisy))
    base = Config(road=ISO8608Road(road_class="D", speed=20.0, seed=1)).replace(horizon=Horizon(T=10.0))
    truth = base.model().parameter_values()
    start = base.with_values({key: truth[key] * factor for key, factor in OFF.items()})
    (folder / "start.toml").write_text(start.to_toml())
    print("wrote", folder / "start.toml")


if __name__ == "__main__":
    main()
