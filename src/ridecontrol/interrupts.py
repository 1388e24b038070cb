"""Interrupts as outcomes: one handler per command, one flag per command, a typed exception for studies.

Ctrl-C (and, through :mod:`ridecontrol.cli`, SIGTERM, SIGHUP, ...) reaches one SIGINT
handler. While an optimiser runs (:func:`deferred`), the first interrupt only raises a flag
that the optimiser reads between evaluations, so it stops cleanly with the best point so
far and returns ``Status.INTERRUPTED``; a second interrupt, or one outside an optimiser,
raises :class:`KeyboardInterrupt` at once.

A command installs the handler once (:func:`handling`), so the flag lives as long as the
command: an optimiser nested in a study (a controller's design, each window of a receding
horizon, ...) cannot swallow an interrupt by installing a fresh handler, and no later solve
starts once the command was interrupted. A study that gets an interrupted result back raises
:class:`Interrupted` (:func:`raise_if_interrupted`), so the interrupt ends the study instead
of being reported as a non-converged design.

Light on purpose (only the standard library): :mod:`ridecontrol.cli` imports it before
anything numerical loads.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager

from .errors import Interrupted

__all__ = ["Interrupted", "handling", "deferred", "interrupted", "raise_if_interrupted"]




class _State:
    flag = threading.Event()  # an interrupt arrived (in this command, or in this solve in library use)
    deferring = 0  # optimisers running in the main thread that read the flag
    command = False  # a command installed the handler: the flag lasts until the command ends


def _handler(signum, frame):
    if _State.deferring and not _State.flag.is_set():
        _State.flag.set()  # the optimiser stops at its next evaluation
        return
    _State.flag.set()
    raise KeyboardInterrupt


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def handling():
    """Handle SIGINT for the whole of one command (outside the main thread: nothing to handle)."""
    if not _main_thread() or _State.command:
        yield
        return
    previous = signal.signal(signal.SIGINT, _handler)
    previous_hook = sys.unraisablehook
    _State.flag.clear()
    _State.command = True

    def unraisable(report):  # an interrupt a C callback (numba's compiler) could not raise: the flag carries it
        if not isinstance(report.exc_value, KeyboardInterrupt):
            previous_hook(report)

    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        _State.command = False
        _State.flag.clear()
        sys.unraisablehook = previous_hook
        signal.signal(signal.SIGINT, previous)


def interrupted() -> bool:
    """Whether an interrupt arrived during this command (or the running solve, in library use)."""
    return _State.flag.is_set()


@contextmanager
def deferred():
    """While an optimiser runs: the flag it reads between evaluations (a :class:`threading.Event`).

    Inside a command that was already interrupted this raises :class:`Interrupted` at once.
    Outside a command (library use) the handler is installed for this solve only, and the
    flag is cleared when it ends. Outside the main thread (a Dask worker's thread) the flag
    stays down: signals are not delivered there.
    """
    if not _main_thread():
        yield threading.Event()
        return
    if _State.command and _State.flag.is_set():
        raise Interrupted("interrupted before the optimisation started")
    previous = None
    if not _State.command and not _State.deferring:
        previous = signal.signal(signal.SIGINT, _handler)
        _State.flag.clear()
    _State.deferring += 1
    try:
        yield _State.flag
    finally:
        _State.deferring -= 1
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
            _State.flag.clear()


def raise_if_interrupted(result, what: str) -> None:
    """Raise :class:`Interrupted` if optimisation ``result`` stopped on an interrupt (``Status.INTERRUPTED``).

    For studies that run an optimiser as one step of something larger: an interrupted step
    ends the study; it is never taken as a design that merely did not converge.
    """
    if int(getattr(result, "status", -1)) == _INTERRUPTED:
        raise Interrupted(f"{what}: {getattr(result, 'message', 'interrupted')}")


#: ``ridecontrol.optimizers.Status.INTERRUPTED`` (kept here as a number: this module loads nothing heavy).
_INTERRUPTED = 3
