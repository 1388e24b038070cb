"""``ridecontrol config``: print the complete configuration as TOML."""

from __future__ import annotations

from . import SUMMARIES
from .common import add_config, load


def register(sub) -> None:
    parser = sub.add_parser(
        "config", help=SUMMARIES["config"],
        description="Print the complete configuration as commented TOML. Without "
                    "--config it is the paper's case; edit it and pass it back with "
                    "--config FILE. With --config it validates FILE and prints it in full.")
    add_config(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    print(load(args).to_toml(), end="")
    return 0
