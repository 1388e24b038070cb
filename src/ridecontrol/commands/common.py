"""Arguments and output shared by the subcommands."""

from __future__ import annotations

import argparse

from ..analysis import modes
from ..config import load_config
from ..io import prepare_output_dir, write_csv

__all__ = ["add_config", "add_output", "load", "output_dir", "modes_table", "modes_json", "write_trajectory"]


def add_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE", help="TOML configuration (default: the paper's case; "
                                                         "`ridecontrol config` prints it)")


def add_output(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument("--out", metavar="DIR", default=default, help=f"output folder (default: {default})")
    parser.add_argument("--force", action="store_true", help="write into a non-empty output folder")


def load(args):
    """The configuration of ``--config``."""
    return load_config(args.config)


def output_dir(args):
    return prepare_output_dir(args.out, args.force)


def modes_json(model) -> list[dict]:
    return [{"frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio} for m in modes(model)]


def modes_table(model) -> str:
    rows = ["mode  frequency [Hz]  damping ratio [-]"]
    rows += [f"{i:>4}  {m.frequency_hz:>14.4f}  {m.damping_ratio:>17.4f}" for i, m in enumerate(modes(model), 1)]
    return "\n".join(rows)


def write_trajectory(path, trajectory) -> None:
    header, data = trajectory.table()
    write_csv(path, header, data)

