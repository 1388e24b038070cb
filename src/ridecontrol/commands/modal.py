"""``ridecontrol modal``: natural frequencies and damping ratios of the linearised model."""

from __future__ import annotations

import json

from . import SUMMARIES
from .common import add_config, load, modes_json, modes_table


def register(sub) -> None:
    parser = sub.add_parser(
        "modal", help=SUMMARIES["modal"],
        description="Natural frequencies, damping ratios and shapes of the vibration modes of "
                    "the model linearised about z = 0, sorted by frequency.")
    add_config(parser)
    parser.add_argument("--json", action="store_true", help='print one JSON object {"modes": [...]}')
    parser.set_defaults(run=run)


def run(args) -> int:
    model = load(args).model()
    from ..analysis import mode_shapes

    if not model.offers("linearisation"):
        print(json.dumps({"modes": modes_json(model)}) if args.json else modes_table(model))
        return 0
    shapes = mode_shapes(model)
    if args.json:
        print(json.dumps({"modes": [m | {"shape": s} for m, s in zip(modes_json(model), shapes)]}))
        return 0
    print(modes_table(model))
    names = list(shapes[0]) if shapes else []
    print("\nmode shapes (displacements, the largest 1)")
    print("mode  " + "  ".join(f"{n:>8}" for n in names))
    for i, shape in enumerate(shapes, 1):
        print(f"{i:>4}  " + "  ".join(f"{shape[n]:>8.4f}" for n in names))
    return 0
