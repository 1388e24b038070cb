"""``ridecontrol identify``: fit model parameters to a measured record."""

from __future__ import annotations

from . import SUMMARIES
from ..errors import ConfigError
from .common import add_config, add_output, load, output_dir


def register(sub) -> None:
    parser = sub.add_parser(
        "identify", help=SUMMARIES["identify"],
        description="Fit parameters of the configured model to a measured record (CSV: t, the known inputs, "
                    "measured states or outputs; SI units; see docs/identification.md) by least squares on the "
                    "exact RK4 sensitivities. Writes fitted.toml (the configuration with the estimates, accepted "
                    "by every command), summary.json (estimates, standard errors, 95 % intervals, correlations, "
                    "warnings, fit per signal), fit.csv, fit.png and hysteresis.png.")
    parser.add_argument("record", metavar="RECORD.csv", help="the measured record")
    parser.add_argument("--fit", required=True, metavar="KEY[=LO:HI],...",
                        help="parameters to fit, dotted keys (e.g. vehicle.k2=5000:30000,bouc_wen.beta); without "
                             "bounds a decade either side of a positive start, unbounded otherwise")
    add_config(parser)
    parser.add_argument("--signals", metavar="LIST", help="record columns to fit (default: every measured one)")
    parser.add_argument("--weights", metavar="SIGNAL=W,...", help="weight per signal on top of 1/RMS (default 1)")
    parser.add_argument("--validate", metavar="FILE", help="a validation record, simulated with the fitted model")
    parser.add_argument("--starts", type=int, default=1, metavar="N", help="number of starts (default 1: the "
                                                                            "configured values)")
    parser.add_argument("--spread", type=float, default=0.5, metavar="X",
                        help="further starts are theta (1 + X U(-1, 1)) (default 0.5)")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the starts (default 0)")
    parser.add_argument("--jacobian", choices=("exact", "2-point", "3-point"), default="exact",
                        help="exact sensitivities (default) or scipy's finite differences")
    add_output(parser, "out/identify")
    parser.set_defaults(run=run)


def _number(text: str, option: str, item: str) -> float:
    from ..guards import shown

    try:
        value = float(text)
    except ValueError:
        raise ConfigError(option, f"{shown(item)}: {shown(text)} is not a number") from None
    if value != value:  # NaN
        raise ConfigError(option, f"{shown(item)}: NaN is not a number here")
    return value


def parse_fit(text: str) -> dict:
    """``KEY[=LO:HI],...`` -> ``{key: (lo, hi) or None}``."""
    found = {}
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        key, _, bounds = item.partition("=")
        if key in found:
            raise ConfigError("--fit", f"names {_shown(key)} twice")
        if bounds:
            lo, sep, hi = bounds.partition(":")
            if not sep:
                raise ConfigError("--fit", f"{_shown(item)}: bounds are LO:HI")
            found[key] = (_number(lo, "--fit", item), _number(hi, "--fit", item))
        else:
            found[key] = None
    if not found:
        raise ConfigError("--fit", "names no parameter")
    return found


def parse_weights(text: str | None) -> dict:
    if not text:
        return {}
    found = {}
    for item in (s.strip() for s in text.split(",") if s.strip()):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise ConfigError("--weights", f"{_shown(item)}: give SIGNAL=WEIGHT")
        if name in found:
            raise ConfigError("--weights", f"gives {_shown(name)} twice; give each signal's weight once")
        found[name] = _number(value, "--weights", item)
    if not found:
        raise ConfigError("--weights", "gives no weight; give SIGNAL=WEIGHT,...")
    return found


def parse_signals(text: str | None) -> list[str] | None:
    """``--signals``: comma-separated names, at least one, none twice (``None``: every measured one)."""
    if text is None:
        return None
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ConfigError("--signals", f"names no signal (got {_shown(text)}); give one or more record columns, "
                                       "e.g. x1,x2")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError("--signals", f"names {', '.join(map(_shown, repeated))} more than once")
    return names


def _shown(text) -> str:
    from ..guards import shown

    return shown(text, 40)


#: Library keys of identify's errors -> the options that set them.
FLAGS = {"identify.parameters": "--fit", "identify.weights": "--weights", "identify.signals": "--signals",
         "identify.starts": "--starts", "identify.spread": "--spread", "identify.seed": "--seed",
         "identify.validate": "--validate", "record": "RECORD.csv"}


def run(args) -> int:
    try:
        return _run(args)
    except ConfigError as error:
        raise ConfigError(next((f for k, f in FLAGS.items() if error.key.startswith(k)), error.key),
                          error.rule) from None


def _run(args) -> int:
    from ..identification.limits import MAX_SPREAD, MAX_STARTS
    from ..guards import MAX_SEED, integer, number

    # every option and input file is checked before the numerical code loads
    parameters = parse_fit(args.fit)
    weights = parse_weights(args.weights)
    signals = parse_signals(args.signals)
    integer(args.starts, "--starts", low=1, high=MAX_STARTS)
    number(args.spread, "--spread", low=0.0, high=MAX_SPREAD)
    integer(args.seed, "--seed", low=0, high=MAX_SEED)
    if args.config is not None:  # parsed again by load(): a bad file is refused before numpy loads
        from ..guards import read_toml

        read_toml(args.config)
    from ..identification.record import read_record_columns

    columns = read_record_columns(args.record, "record")
    validation_columns = read_record_columns(args.validate, "--validate") if args.validate else None
    config = load(args)
    from ..identification import identify, read_record
    from ..identification.figures import fit_figure, hysteresis_figure
    from ..io import save_figure, write_csv, write_summary, write_text

    model = config.model()
    record = read_record(args.record, model, key="record", columns=columns)
    validation = read_record(args.validate, model, key="--validate", columns=validation_columns) \
        if args.validate else None
    out = output_dir(args)
    result = identify(config, record, parameters, signals=signals, weights=weights, n_starts=args.starts,
                      spread=args.spread, seed=args.seed, validation=validation, jacobian=args.jacobian,
                      progress=print)
    write_text(out / "fitted.toml", result.config.to_toml())
    _, y, names = result.simulated["record"]
    header = ["t", *(f"{n}_measured" for n in names), *(f"{n}_fitted" for n in names)]
    columns = [record.t, *(record.signals[n] for n in names), *y.T]
    write_csv(out / "fit.csv", header, columns,
              {"t": "s"} | {f"{n}_{w}": model.unit(n) for n in names for w in ("measured", "fitted")})
    write_summary(out / "summary.json", {"record": str(args.record), **result.summary(),
                                         "config": result.config.to_dict()})
    save_figure(fit_figure(result, model), out / "fit.png")
    save_figure(hysteresis_figure(result, config), out / "hysteresis.png")
    print(table(result))
    for warning in result.warnings:
        print(f"warning: {warning}")
    print(f"wrote {args.out}/fitted.toml, summary.json, fit.csv, fit.png, hysteresis.png")
    if result.interrupted:
        print("interrupted: the result is the best of the starts that finished")
        return 130
    return 0


def table(result) -> str:
    """Estimates with standard errors, then the fit per signal."""
    width = max(len(k) for k in result.keys)
    rows = [f"{'parameter':<{width}}  {'estimate':>14}  {'std error':>11}  {'95 % interval':>29}"]
    for k in result.keys:
        lo, hi = result.ci95[k]
        rows.append(f"{k:<{width}}  {result.estimates[k]:>14.8g}  {result.std_errors[k]:>11.3g}  "
                    f"[{lo:>12.6g}, {hi:>12.6g}]")
    for label, fits in (("estimation", result.fit), ("validation", result.validation)):
        for name, f in (fits or {}).items():
            rows.append(f"{label} fit {name}: {f['fit_percent']:.3f} % (NRMSE {f['nrmse']:.3g}, "
                        f"RMSE {f['rmse']:.3g})")
    return "\n".join(rows)
