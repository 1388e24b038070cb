"""``ridecontrol modal``: natural frequencies and damping ratios of the linearised model."""

from __future__ import annotations

import json

from . import SUMMARIES
from .common import add_config, load, modes_json, modes_table


def register(sub) -> None:
    parser = sub.add_parser(
        "modal", help=SUMMARIES["modal"],
        description="Natural frequencies and damping ratios of the vibration modes of "
                    "the model linearised about z = 0, sorted by frequency.")
    add_config(parser)
    parser.add_argument("--json", action="store_true", help='print one JSON object {"modes": [...]}')
    parser.set_defaults(run=run)


def run(args) -> int:
    model = load(args).model()
    print(json.dumps({"modes": modes_json(model)}) if args.json else modes_table(model))
    return 0
