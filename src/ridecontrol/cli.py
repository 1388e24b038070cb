"""The ``ridecontrol`` command: a thin layer over the library.

Each subcommand lives in :mod:`ridecontrol.commands` as a module with ``register(subparsers)``;
only the module of the command being run is imported, so ``--version`` and ``--help`` start
without loading the numerical kernels, and an interrupt at any time (while numpy, numba or
Dask load, or a cluster starts) ends with one line and status 130.

Exit status: 0 success, 1 a run that failed (diverged, not converged where required, a file
that could not be written), 2 bad input (configuration, arguments, an output folder that
needs ``--force`` or is in use), 130 interrupted (Ctrl-C, SIGTERM, SIGHUP, ...).

This is the one place where the library's typed errors become messages and exit codes.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys

from . import __version__, interrupts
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


def _terminate(signum, frame):
    """SIGTERM (and the like) does what SIGINT does at this moment (the optimisers defer it to a clean stop:
    :mod:`ridecontrol.interrupts`)."""
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler) and handler is not _terminate:
        return handler(signal.SIGINT, frame)
    raise KeyboardInterrupt


#: Signals that would end the process without cleaning up: handled as SIGINT instead, so that an
#: interrupted run removes its temporary files (only SIGKILL, which cannot be caught, leaves them).
TERMINATING = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2",
                                                         "SIGALRM", "SIGXCPU") if hasattr(signal, name))


def _forget_the_interrupt() -> None:
    """Exit with 130 after a handled interrupt, as the handler decided.

    CPython remembers a KeyboardInterrupt raised inside code that a C extension runs through
    ``PyRun_*`` while it is imported, even when the exception is handled, and at exit then kills
    the process with SIGINT (status -2). Running an empty statement through the same C API
    clears that flag (and changes nothing else: ``main`` may run inside another program).
    """
    try:
        import ctypes

        ctypes.pythonapi.PyRun_SimpleString(b"")
    except (ImportError, AttributeError):  # another Python implementation: nothing to clear
        pass


class PrintableStream:
    """A text stream that writes through :func:`ridecontrol.guards.for_terminal`: every character
    that is not printable (an escape sequence in a file name, say) reaches the terminal escaped,
    and quotes of file content are shown (they are left out of result files only)."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text) -> int:
        from .guards import for_terminal

        self.stream.write(for_terminal(text))
        return len(text)

    def __getattr__(self, name):  # flush, fileno, isatty, encoding, ...
        return getattr(self.stream, name)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = "ridecontrol"
    previous = {}
    streams = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = PrintableStream(sys.stdout), PrintableStream(sys.stderr)
    try:
        try:
            for sig in TERMINATING:
                if signal.getsignal(sig) is not signal.SIG_IGN:  # e.g. SIGHUP under nohup stays ignored
                    previous[sig] = signal.signal(sig, _terminate)
        except ValueError:  # not the main thread: no signal handling
            pass
        try:
            with interrupts.handling():  # one SIGINT handler for the whole command, nested solves included
                args = build_parser(argv).parse_args(argv)
                command = f"ridecontrol {args.command}"
                try:
                    return _run(args, command)
                except Exception:
                    # an interrupt inside numba's compilation is dropped by llvmlite's callback and
                    # surfaces as another error; the flag says the command was interrupted
                    if interrupts.interrupted():
                        raise KeyboardInterrupt from None
                    raise
        except KeyboardInterrupt:
            _forget_the_interrupt()
            print(f"{command}: interrupted", file=sys.stderr)
            return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        sys.stdout, sys.stderr = streams


#: Keys of the library's errors that a command-line option sets -> that option, for messages.
FLAGS = {"out": "--out", "config_file": "--config", "resume": "--resume", "scheduler": "--scheduler",
         "workers": "--workers"}


def _run(args, command: str) -> int:
    from .commands.common import finish_output
    from .errors import ConfigError, SimulationDiverged
    from .guards import tracked_inputs

    try:
        with tracked_inputs():  # an output folder that holds an input of the run is never replaced
            status = args.run(args) or 0
            finish_output(args, True)
        return status
    except ConfigError as error:
        key = FLAGS.get(error.key, error.key)
        print(f"{command}: error: {key}: {error.rule}" if key else f"{command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # e.g. a full disk while writing results
        where = f" ({error.filename})" if getattr(error, "filename", None) else ""
        # what failed, also for an error without a message (a TimeoutError, say)
        what = error.strerror or str(error) or "no message"
        print(f"{command}: error: {type(error).__name__}: {what}{where}; nothing was published", file=sys.stderr)
        return 1
    except SimulationDiverged as error:
        print(f"{command}: error: {error}", file=sys.stderr)
        return 1
    finally:
        finish_output(args, False)  # the command raised: its unfinished folder goes


def run() -> None:
    """The ``ridecontrol`` program: :func:`main`, then exit with its status.

    After an interrupt the process ends at once: objects that an interrupted import or
    compilation left half-built may complain while the interpreter tears down ("Exception
    ignored in ..."), which says nothing to the user, so those reports are dropped.
    """
    status = main()
    if status == 130:
        sys.unraisablehook = lambda unraisable: None
    sys.exit(status)


if __name__ == "__main__":
    run()
