"""The ``ridecontrol`` command: a thin layer over the library.

Each subcommand lives in :mod:`ridecontrol.commands` as a module with ``register(subparsers)``;
only the module of the command being run is imported, so ``--version`` and ``--help`` start
without loading the numerical kernels.

Exit status: 0 success, 1 a run that failed (diverged, not converged where required),
2 bad input (configuration, arguments, an output folder that needs ``--force``),
130 interrupted.

This is the one place where the library's typed errors become messages and exit codes.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .commands import SUMMARIES


def _chosen_command(argv) -> str | None:
    """The subcommand named in ``argv`` (its first word that is no option), if any."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The parser, with the full arguments of the command in ``argv`` (every command if ``None``)."""
    parser = argparse.ArgumentParser(
        prog="ridecontrol",
        description="Vehicle ride control with hysteretic (Bouc-Wen) suspensions: simulation, "
                    "iterative adjoint-based optimal control, controller comparisons and scenario sweeps.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = None if argv is None else _chosen_command(argv)
    for name, summary in SUMMARIES.items():
        if argv is None or name == chosen:
            importlib.import_module(f".commands.{name}", __package__).register(sub)
        else:
            sub.add_parser(name, help=summary)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv).parse_args(argv)
    from .params import ConfigError
    from .results import SimulationDiverged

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
