"""Input guards: guarded reading of the files a user names, and what messages may show of them.

Every file a user names (configurations, sweep files, measured roads, warm-start controls)
is read through :func:`read_input_text`: only a regular file, at most
:data:`MAX_INPUT_BYTES`, UTF-8; anything else is a :class:`ConfigError` naming the file.
A FIFO, ``/dev/zero`` or a folder is refused without reading from it (no hang, no endless
read). Messages quote file contents only through :func:`excerpt` (short, printable), and
result files never (:func:`for_file`). Light on purpose: bad input is refused before anything
numerical loads.
"""

from __future__ import annotations

import contextvars
import math
import numbers
import os
import re
import stat
from contextlib import contextmanager
from pathlib import Path

from .errors import QUOTE_CLOSE, QUOTE_OPEN, ConfigError

__all__ = ["MAX_INPUT_BYTES", "MAX_SEED", "MAX_DEPTH", "key_text", "read_input_bytes", "read_input_text", "read_toml",
           "excerpt", "quote_content", "shown", "escaped", "for_terminal", "for_file", "number", "integer",
           "format_bytes", "tracked_inputs", "note_input", "inputs_read", "inputs_inside", "provided_files",
           "input_exists"]

#: Largest seed of a random generator (every integer setting has an upper bound).
MAX_SEED = 2**63 - 1

#: Largest input file read [bytes].
MAX_INPUT_BYTES = 64 * 1024 * 1024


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
_QUOTED = re.compile(f"{QUOTE_OPEN}[^{QUOTE_CLOSE}]*{QUOTE_CLOSE}")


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
    return escaped(_QUOTED.sub("(content not stored)", str(message)), keep="\n\t")


def number(value, key: str, *, low: float | None = None, high: float | None = None, low_open: bool = False) -> float:
    """``value`` as a finite float within ``[low, high]`` (``(low, high]`` with ``low_open``), else a
    :class:`ConfigError` under ``key`` naming the rule."""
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
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):  # numpy's integers are Integral
        raise ConfigError(key, f"must be an integer, got {shown(value)}")
    value = int(value)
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


def format_bytes(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover
