"""``ridecontrol estimate``: the state estimator on a simulated run or a measured record."""

from __future__ import annotations

from . import SUMMARIES
from .common import add_config, add_format, add_output, add_window, figure_name, load, output_dir, write_estimation


def register(sub) -> None:
    parser = sub.add_parser(
        "estimate", help=SUMMARIES["estimate"],
        description="Run the Kalman filter of [estimator] (extended or unscented) on the signals of [sensors]: on the "
                    "configured vehicle's passive run on the configured road (sensor noise seeded by "
                    "[sensors] seed), or on a measured record (--record, the CSV format of `identify`: "
                    "t, the forces, the road inputs and the measured signals). Writes estimation.csv "
                    "(true, measured and estimated signals and states, 3-sigma of each state), "
                    "summary.json (RMS error per state, time-averaged NEES and its 95 % chi-square bounds, "
                    "time per step) and estimation.png.")
    add_config(parser)
    parser.add_argument("--record", metavar="CSV", help="a measured record (the `identify` format) instead of "
                                                        "a simulated run; its signals must hold [sensors] signals")
    add_window(parser)
    add_output(parser, "out/estimate")
    add_format(parser)
    parser.set_defaults(run=run)


def _record_run(config, args):
    """``(estimation, None)`` of the filter on a record: its forces, road inputs and measured signals."""
    import numpy as np

    from ..errors import ConfigError
    from ..estimation.ekf import make_filter, run_filter
    from ..estimation.sensors import Sensors
    from ..identification.record import read_record, simulation_inputs

    model = config.model()
    record = read_record(args.record, model, key="--record", columns=args.record_columns)
    sensors = Sensors(model, config.sections["sensors"], record.dt)
    missing = [n for n in sensors.names if n not in record.signals]
    if missing:
        raise ConfigError("--record", f"has no column for the signals {missing} of [sensors]; its signals are "
                                      f"{sorted(record.signals)}")
    W = simulation_inputs(model, record, 1)[1]
    Y = np.column_stack([record.signals[n] for n in sensors.names])
    for i, m in enumerate(sensors.steps):
        Y[np.arange(len(Y)) % m != 0, i] = np.nan
    z0 = np.array(config.initial_state)
    ekf = make_filter(model, sensors, config.sections["estimator"], record.dt, config.road, W, z0)
    truth = None
    if all(n in record.signals for n in ekf.state_names):
        truth = np.column_stack([record.signals[n] for n in ekf.state_names])
    return run_filter(ekf, record.u[:-1], Y, truth, record.t - record.t[0] + 0.0, None)


def run(args) -> int:
    columns = None
    if args.record is not None:  # a bad record is refused before the numerical code loads
        if args.config is not None:
            from ..guards import read_toml

            read_toml(args.config)
        from ..identification.record import read_record_columns

        columns = read_record_columns(args.record, "--record")
    config = load(args)
    args.record_columns = columns
    from ..estimation.sensors import Sensors

    Sensors(config.model(), config.sections["sensors"], config.horizon.dt)  # signals the model has, before any run
    from ..estimation.ekf import estimate
    from ..io import save_figure, write_summary
    from ..plotting import estimation_figure

    kind = {"ekf": "extended", "ukf": "unscented"}[config.sections["estimator"].filter]
    print(f"estimating {'the record' if args.record else f'{config.horizon.n_steps} steps'} with the {kind} "
          f"Kalman filter ...", flush=True)
    if args.record is not None:
        estimation = _record_run(config, args)
        where = f"record {args.record}"
    else:
        problem = config.problem()
        estimation = estimate(problem, config.sections["sensors"], config.sections["estimator"])
        where = f"{config.road.title}, passive"
    out = output_dir(args)
    write_estimation(out / "estimation.csv", estimation)
    model = config.model()
    summary = {"run": "record" if args.record else "simulated passive run",
               "metrics_window": {"t_from": config.metrics_from, "unit": "s"},
               "sensors": {n: {"unit": u, "noise_rms": float(s), "bias": float(b), "sample_steps": int(k)}
                           for n, u, s, b, k in zip(estimation.signal_names, estimation.signal_units,
                                                    *_sensor_arrays(model, config, estimation))},
               "estimation": estimation.summary(config.metrics_from),
               "config": config.to_dict()}
    if args.record is None:
        summary["road"] = config.road.describe()
    write_summary(out / "summary.json", summary)
    hysteresis = tuple(model.state_names[i] for i in model.hysteresis_states)
    figure = figure_name(args, "estimation")
    save_figure(estimation_figure(estimation, hysteresis, f"{kind.capitalize()} Kalman filter: {where}", config.metrics_from),
                out / figure)
    s = summary["estimation"]
    if "rms_error" in s:
        print("state   rms error      rms of state   error / rms")
        for name, v in s["rms_error"].items():
            rel = "" if v["relative_to_rms"] is None else f"{100 * v['relative_to_rms']:.3g} %"
            print(f"{name:<6}  {v['value']:.4g} {v['unit']:<6}  {v['rms_of_state']:.4g}   {rel}")
        nees = s["nees"]
        lo, hi = nees["bounds_95_one_sample"]
        print(f"NEES: time average {nees['time_average']:.4g} over {nees['n_states']} states (95 % chi-square "
              f"interval of one sample [{lo:.3g}, {hi:.3g}], {100 * nees['fraction_inside_95']:.1f} % of samples inside)")
    t = s["time_per_step"]
    print(f"estimator time per step: median {1e3 * t['median_s']:.3f} ms, p99 {1e3 * t['p99_s']:.3f} ms")
    print(f"wrote {args.out}/estimation.csv, summary.json, {figure}")
    return 0


def _sensor_arrays(model, config, estimation):
    from ..estimation.sensors import Sensors

    s = Sensors(model, config.sections["sensors"], config.horizon.dt)
    return s.noise, s.bias, s.steps
