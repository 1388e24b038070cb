"""``ridecontrol robustness``: how much of its benefit each controller keeps on a perturbed plant."""

from __future__ import annotations

import math

from . import SUMMARIES
from .common import (add_config, add_format, add_output, add_window, figure_name, load, metrics_window, output_dir,
                     validity_warnings)
from .compare import add_controllers_option, chosen_controllers


def register(sub) -> None:
    parser = sub.add_parser(
        "robustness", help=SUMMARIES["robustness"],
        description="Design the controllers on the nominal model and road, then run them "
                    "on plants with the sprung mass, tyre stiffness and hysteresis changed, "
                    "the road delayed and roughened ([robustness] section). Benefit = "
                    "reduction of J (and of the Wk-weighted RMS body acceleration) "
                    "relative to passive on the same plant; retained = perturbed / nominal "
                    "benefit; a_w over t >= --from. Writes robustness.csv, robustness.png and "
                    "summary.json.")
    add_config(parser)
    add_controllers_option(parser)
    add_window(parser)
    add_output(parser, "out/robustness")
    add_format(parser)
    parser.set_defaults(run=run)


def _matrix_table(title: str, plants, names, values) -> str:
    head = [title, *names]
    body = [[p, *("-" if math.isnan(v) else f"{100 * v:.1f}" for v in row)] for p, row in zip(plants, values)]
    widths = [max(len(line[i]) for line in (head, *body)) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(line, widths)))
                     for line in (head, *body))


def run(args) -> int:
    config = load(args)
    from ..controllers import CONTROLLERS
    from ..errors import ConfigError
    from ..robustness import RobustnessRow, check_supported, retained_matrix, robustness_study

    model = config.model()
    check_supported(model)
    controllers = [c for c in chosen_controllers(args, config, model) if c.name != "passive"]
    if not controllers:  # passive is the reference of every benefit: alone there is nothing to study
        others = [n for n in CONTROLLERS if n != "passive"]
        raise ConfigError("--controllers" if args.controllers is not None else "controllers.names",
                          f"names no controller but passive, the reference of every benefit; name at least one "
                          f"of {','.join(others)}")
    from ..io import save_figure, write_summary, write_table
    from ..plotting import retained_figure

    out = output_dir(args)
    rows, plants = robustness_study(config, controllers, config.sections["robustness"],
                                    progress=lambda c: print(f"designing {c.label} ...", flush=True))
    rotating = bool(rows) and rows[0].vtv is not None  # a car that pitches or rolls
    write_table(out / "robustness.csv", RobustnessRow.columns(rotating), [r.as_dict() for r in rows],
                units=RobustnessRow.UNITS)
    labels = {p.name: p.label for p in plants}
    panels = {}
    kept = (("retained_cost", "cost J"), ("retained_wk", "Wk-weighted RMS body acceleration"))
    for key, what in kept + ((("retained_vtv", "ISO 2631-1 vibration total value"),) if rotating else ()):
        plant_names, names, values = retained_matrix(rows, key)
        panels[f"benefit over passive kept: {what} (no bar: no benefit on the nominal plant)"] = values
        print(f"\nbenefit kept [% of nominal], {what} ('-': no nominal benefit)")
        print(_matrix_table("plant", plant_names, names, values))
    fig = retained_figure([labels[p] for p in plant_names], names, panels,
                          "Controllers designed on the nominal model, run on perturbed plants")
    figure = figure_name(args, "robustness")
    save_figure(fig, out / figure)
    write_summary(out / "summary.json", {
        "metrics_window": metrics_window(config),
        "plants": [{"name": p.name, "label": p.label, "road": p.problem.road.describe()} for p in plants],
        "rows": [r.as_dict() for r in rows],
        "config": config.to_dict(),
        "warnings": validity_warnings(config, plants[0].problem, {}),  # the nominal case's
    })
    print(f"\nwrote {args.out}/robustness.csv, {figure}, summary.json")
    return 0
