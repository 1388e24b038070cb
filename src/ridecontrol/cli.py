"""The ``ridecontrol`` command: a thin layer over the library.

Each subcommand lives in :mod:`ridecontrol.commands` as a module with ``register(subparsers)``.
Exit status: 0 success, 1 a run that failed (diverged, not converged where required),
2 bad input (configuration, arguments, an output folder that needs ``--force``),
130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .params import ConfigError
from .results import SimulationDiverged

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = ("config", "simulate", "modal", "optimize", "reproduce", "compare", "robustness", "sweep")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ridecontrol",
        description="Vehicle ride control with hysteretic (Bouc-Wen) suspensions: simulation, "
                    "iterative adjoint-based optimal control, controller comparisons and scenario sweeps.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f".commands.{name}", __package__).register(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args) or 0
    except ConfigError as error:
        print(f"ridecontrol {args.command}: error: {error}", file=sys.stderr)
        return 2
    except SimulationDiverged as error:
        print(f"ridecontrol {args.command}: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"ridecontrol {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
