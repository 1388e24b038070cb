"""Guarded reading of input files, memory estimates, short excerpts and provenance.

Every file a user names (configurations, sweep files, measured roads, warm-start controls)
is read through :func:`read_input_text`: only a regular file, at most
:data:`MAX_INPUT_BYTES`, UTF-8; anything else is a :class:`ConfigError` naming the file.
A FIFO, ``/dev/zero`` or a folder is refused without reading from it (no hang, no endless
read). Messages quote file contents only through :func:`excerpt` (short, printable).
"""

from __future__ import annotations

import contextvars
import datetime
import hashlib
import json
import os
import stat
from contextlib import contextmanager
from pathlib import Path

from .errors import QUOTE_CLOSE, QUOTE_OPEN, ConfigError

__all__ = ["MAX_INPUT_BYTES", "key_text", "read_input_bytes", "read_input_text", "read_toml", "excerpt",
           "quote_content", "shown", "for_terminal", "for_file", "number", "integer", "memory_budget",
           "check_memory", "provenance", "config_hash", "format_bytes", "tracked_inputs", "inputs_read",
           "inputs_inside"]

#: Largest seed of a random generator (every integer setting has an upper bound).
MAX_SEED = 2**63 - 1

#: Largest input file read [bytes].
MAX_INPUT_BYTES = 64 * 1024 * 1024

#: Fraction of the physical memory a run may plan to use unless RIDECONTROL_MEMORY_BUDGET_MB says otherwise.
MEMORY_FRACTION = 0.5
BUDGET_ENV = "RIDECONTROL_MEMORY_BUDGET_MB"


def excerpt(text, limit: int = 40) -> str:
    """At most ``limit`` printable characters of ``text``, quoted; others shown as ``?``."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    text = str(text)
    cut = len(text) > limit
    clean = "".join(c if c.isprintable() and c not in "\"'\\" else "?" for c in text[:limit])
    return f"'{clean}'" + ("..." if cut else "")


# QUOTE_OPEN, QUOTE_CLOSE: private-use characters around a quote of a file's content
# (:func:`quote_content`). They are not printable, so a quote (made by :func:`excerpt`) never holds
# them: content cannot forge them.
_QUOTED = None


def quote_content(text, limit: int = 40, quotes: bool = True) -> str:
    """A quote of a file's content for a message: :func:`excerpt` (without its quote marks if not
    ``quotes``), marked so that :func:`for_file` leaves it out of result files while
    :func:`for_terminal` and ``str(ConfigError)`` show it."""
    shown_text = excerpt(text, limit)
    if not quotes:
        shown_text = shown_text[1:].replace("'", "", 1)
    return QUOTE_OPEN + shown_text + QUOTE_CLOSE


def _escape(c: str) -> str:
    code = ord(c)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def escaped(text: str, keep: str = "") -> str:
    """``text`` with every non-printable character (but those in ``keep``) as a backslash escape."""
    return "".join(c if c.isprintable() or c in keep else _escape(c) for c in text)


def shown(name, limit: int = 60) -> str:
    """A name or value from the user or from a file, for a message: quoted, every non-printable
    character escaped, at most ``limit`` characters of it (longer ones end with ``...`` and their length)."""
    text = name.decode("utf-8", errors="replace") if isinstance(name, bytes) else str(name)
    cut = len(text) > limit
    body = escaped(text[:limit]).replace("'", "\\'")
    return f"'{body}'" + (f"... ({len(text)} characters)" if cut else "")


def for_terminal(message: str) -> str:
    """``message`` as printed: quotes of file content kept, every other non-printable character escaped."""
    return escaped(str(message).replace(QUOTE_OPEN, "").replace(QUOTE_CLOSE, ""), keep="\n\t")


def for_file(message: str) -> str:
    """``message`` as stored in a result file: quotes of file content left out, non-printables escaped."""
    global _QUOTED
    import re

    if _QUOTED is None:
        _QUOTED = re.compile(f"{QUOTE_OPEN}[^{QUOTE_CLOSE}]*{QUOTE_CLOSE}")
    return escaped(_QUOTED.sub("(content not stored)", str(message)), keep="\n\t")


def number(value, key: str, *, low: float | None = None, high: float | None = None, low_open: bool = False) -> float:
    """``value`` as a finite float within ``[low, high]`` (``(low, high]`` with ``low_open``), else a
    :class:`ConfigError` under ``key`` naming the rule."""
    import math

    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(key, f"must be a number, got {shown(value)}") from None
    if not math.isfinite(x):
        raise ConfigError(key, f"must be a finite number, got {value}")
    if low is not None and (x <= low if low_open else x < low):
        raise ConfigError(key, f"must be {'>' if low_open else '>='} {low:g}, got {x:g}")
    if high is not None and x > high:
        raise ConfigError(key, f"must be at most {high:g}, got {x:g}")
    return x


def integer(value, key: str, *, low: int, high: int) -> int:
    """``value`` as an integer in ``[low, high]`` (every integer setting has both bounds), else a
    :class:`ConfigError` under ``key``."""
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            import numpy as np

            if isinstance(value, np.integer):
                value = int(value)
            else:
                raise TypeError
        except TypeError:
            raise ConfigError(key, f"must be an integer, got {shown(value)}") from None
    if not low <= value <= high:
        shown_value = f"{value}" if abs(value) < 10 ** 30 else f"an integer of {len(str(abs(value)))} digits"
        raise ConfigError(key, f"must be an integer from {low} to {high}, got {shown_value}")
    return value


def key_text(key, limit: int = 60) -> str:
    """A configuration key as written: bare if it is an identifier (or an index), else quoted as in
    TOML, with unprintable characters shown as ``?``."""
    key = str(key)
    if key.isidentifier() or key.isdigit():
        return key
    shown = "".join(c if c.isprintable() and c not in '"\\' else "?" for c in key[:limit])
    return f'"{shown}"' + ("..." if len(key) > limit else "")


def _kind_of(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


# --- the inputs of a run ---------------------------------------------------------------

#: The files read through :func:`read_input_bytes` in this run (``None``: not tracked), as
#: ``(key, path as given)``: an output folder that holds one of them is never replaced.
_INPUTS: contextvars.ContextVar[list | None] = contextvars.ContextVar("ridecontrol_inputs", default=None)


@contextmanager
def tracked_inputs():
    """Track the input files read inside this block (one command): see :func:`inputs_read`."""
    token = _INPUTS.set([])
    try:
        yield
    finally:
        _INPUTS.reset(token)


def note_input(path, key: str) -> None:
    """Count ``path`` among the inputs of the run (done by :func:`read_input_bytes`)."""
    found = _INPUTS.get()
    if found is not None:
        found.append((key, Path(path)))


def inputs_read() -> list[tuple[str, Path]]:
    """``(key, path)`` of every input file read so far in this run (empty when not tracked)."""
    return list(_INPUTS.get() or ())


def _places(path: Path) -> list[Path]:
    """Where the entry ``path`` is: its name in its resolved folder, and the file it leads to."""
    absolute = Path(os.path.abspath(path))
    return [Path(os.path.realpath(absolute.parent)) / absolute.name, Path(os.path.realpath(absolute))]


def inputs_inside(folder, inputs=None) -> list[tuple[str, Path]]:
    """The inputs (``(key, path)``, default :func:`inputs_read`) that lie in ``folder`` or below it."""
    target = Path(os.path.realpath(folder))
    inputs = inputs_read() if inputs is None else inputs
    return [(key, path) for key, path in inputs
            if any(place == target or target in place.parents for place in _places(path))]


#: Contents given with a task (absolute path -> bytes), read in place of the file system: a sweep's
#: case gets every file it reads from the client, by content (:func:`provided_files`).
_PROVIDED: contextvars.ContextVar[dict | None] = contextvars.ContextVar("ridecontrol_provided", default=None)


@contextmanager
def provided_files(contents: dict | None):
    """Inside this block, a file whose absolute path is a key of ``contents`` is read from there."""
    token = _PROVIDED.set({os.path.abspath(k): v for k, v in (contents or {}).items()} or None)
    try:
        yield
    finally:
        _PROVIDED.reset(token)


def _provided(path) -> bytes | None:
    provided = _PROVIDED.get()
    return None if provided is None else provided.get(os.path.abspath(path))


def input_exists(path) -> bool:
    """Whether ``path`` names an entry to read (a provided content, a file, or a link to report on)."""
    path = Path(path)
    return _provided(path) is not None or path.exists() or path.is_symlink()


def read_input_bytes(path, key: str, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of the regular file ``path``; :class:`ConfigError` under ``key`` otherwise.

    Opened without blocking (a FIFO with no writer does not hang) and checked with
    ``fstat`` on the open descriptor before a byte is read. The file counts among the
    run's inputs (:func:`inputs_read`).
    """
    path = Path(path)
    data = _provided(path)
    if data is not None:
        if len(data) > limit:
            raise ConfigError(key, f"{path} is {format_bytes(len(data))}; input files may have at most "
                                   f"{format_bytes(limit)}")
        return bytes(data)
    note_input(path, key)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as error:
        raise ConfigError(key, f"cannot read {path}: {error.strerror or error}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(key, f"cannot read {path}: it is {_kind_of(info.st_mode)}; give a regular file")
        if info.st_size > limit:
            raise ConfigError(key, f"{path} is {format_bytes(info.st_size)}; input files may have at most "
                                   f"{format_bytes(limit)}")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise ConfigError(key, f"{path} has more than {format_bytes(limit)}; input files may have at "
                                       f"most that")
        return b"".join(chunks)
    except OSError as error:
        raise ConfigError(key, f"cannot read {path}: {error.strerror or error}") from None
    finally:
        os.close(fd)


def read_input_text(path, key: str, limit: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (see :func:`read_input_bytes`)."""
    data = read_input_bytes(path, key, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        raise ConfigError(key, f"{path} is not UTF-8 text (byte {error.start}, line {line}); save it as UTF-8") \
            from None


#: Deepest nesting of tables and arrays a configuration or sweep file may have.
MAX_DEPTH = 32


def _depth(value, limit: int) -> int:
    """Nesting depth of parsed TOML ``value`` (iterative: no recursion limit), capped at ``limit + 1``."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, depth = stack.pop()
        deepest = max(deepest, depth)
        if deepest > limit:
            break
        if isinstance(item, dict):
            stack.extend((v, depth + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, depth + 1) for v in item)
    return deepest


def read_toml(path, key: str = "config_file") -> dict:
    """Parse a TOML file; an unreadable or invalid file is a :class:`ConfigError` under ``key``.

    Only a regular UTF-8 file of at most :data:`MAX_INPUT_BYTES` is read (a FIFO, a device or
    a folder is refused without reading), nested at most :data:`MAX_DEPTH` deep. Light: this
    module loads no numerical code, so a bad file is refused at once.
    """
    import tomllib

    path = Path(path)
    text = read_input_text(path, key)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(key, f"{path} is not valid TOML: {error}") from None
    except RecursionError:
        raise ConfigError(key, f"{path} nests tables or arrays too deeply (at most {MAX_DEPTH} levels)") from None
    if _depth(data, MAX_DEPTH) > MAX_DEPTH:
        raise ConfigError(key, f"{path} nests tables or arrays too deeply (at most {MAX_DEPTH} levels)")
    return data


# --- memory ---------------------------------------------------------------------------


def format_bytes(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def memory_budget() -> int:
    """Bytes a run may plan to use: ``$RIDECONTROL_MEMORY_BUDGET_MB`` MiB, else half the physical memory."""
    text = os.environ.get(BUDGET_ENV)
    if text is not None and text.strip():
        try:
            mb = float(text)
        except ValueError:
            mb = float("nan")
        if not mb > 0 or mb == float("inf"):
            raise ConfigError(BUDGET_ENV, f"must be a positive number of MiB, got {excerpt(text)}")
        return int(mb * 1024 * 1024)
    physical = physical_memory()
    return int(MEMORY_FRACTION * physical) if physical else 8 * 1024 ** 3


def check_memory(nbytes: float, key: str, what: str) -> None:
    """Refuse (:class:`ConfigError` under ``key``) a run whose estimate ``nbytes`` exceeds the budget."""
    budget = memory_budget()
    if nbytes > budget:
        source = f"${BUDGET_ENV}" if os.environ.get(BUDGET_ENV, "").strip() else \
            f"{MEMORY_FRACTION:.0%} of the physical memory; set ${BUDGET_ENV} to change it"
        raise ConfigError(key, f"{what} needs about {format_bytes(nbytes)} of memory, more than the budget of "
                               f"{format_bytes(budget)} ({source})")


def run_memory(config) -> list[tuple[str, float, str]]:
    """Estimated memory of one simulation or optimisation of ``config``: ``[(key, bytes, what)]``.

    Per time step: the states, RK4 stages and adjoint, road inputs at half steps, the
    optimisers' vectors (L-BFGS memory, CG directions) and Gauss-Newton's per-step
    Jacobians and gains, with copies for results; ISO 8608 roads add the block of sinusoids
    evaluated at once.
    """
    from .models import MODELS

    model = MODELS[config.model_kind]
    nz, nu, nw = len(model.state_names), len(model.input_names), len(model.road_input_names)
    n = config.horizon.n_steps
    per_step = 8 * (3 * nz * nz + 12 * nz + 4 * nw + 50 * nu)
    horizon = n * per_step
    checks = [("horizon.dt", horizon, f"a horizon of T/dt = {n} steps")]
    road = config.road
    if getattr(road, "kind", None) == "iso8608":
        from .roads import iso_block

        waves = 3 * 8 * iso_block(road.n_waves) * road.n_waves
        checks.append(("road.n_waves", horizon + waves, f"an ISO 8608 road of {road.n_waves} waves on {n} steps"))
    return checks


def check_run_memory(config) -> None:
    """:func:`check_memory` for every estimate of :func:`run_memory`."""
    for key, nbytes, what in run_memory(config):
        check_memory(nbytes, key, what)


def cost_not_finite(cost: float) -> ConfigError:
    """The error for a cost ``J`` that is not finite although the simulation is (an overflow of the weights)."""
    return ConfigError("weights", f"the cost J = {cost} is not a finite number although the simulation is: the "
                                  "weights QT, Qz, Qu are too large for this response (J overflows); scale them down")


def finite_cost(cost: float) -> float:
    """``cost`` if it is finite, else :func:`cost_not_finite` raised."""
    import math

    if not math.isfinite(cost):
        raise cost_not_finite(cost)
    return cost


# --- provenance -----------------------------------------------------------------------


def config_hash(data) -> str:
    """SHA-256 of the canonical JSON of a configuration dict (first 16 hex digits)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _version(name: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def provenance(config: dict | None = None) -> dict:
    """What produced a result: versions of ridecontrol and its numerical stack, the date, the config hash."""
    from . import __version__

    return {
        "ridecontrol": __version__,
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "numba": _version("numba"),
        "config_sha256": None if config is None else config_hash(config),
        "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
