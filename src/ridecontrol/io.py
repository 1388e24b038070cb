"""Writing results: output folders published whole, atomic files, and guarded CSV reading.

A command's results go into a fresh hidden sibling of ``--out`` (``.<name>....partial-*``)
and the folder is published by one rename when the run ends (:class:`OutputRun`): an
``--out`` folder holds one complete run or the previous one, never a mixture. A lock file
next to it (``.<name>....lock``, removed at the end) makes a second concurrent run into the
same folder fail at once. Leftovers of a killed run (SIGKILL) are removed by the next run.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .guards import excerpt, for_file, inputs_inside, quote_content, read_input_text
from .provenance import provenance

__all__ = ["prepare_output_dir", "OutputRun", "output_run", "OutputLock", "write_text", "write_bytes",
           "write_json", "write_summary", "write_csv", "save_figure", "read_csv", "column_unit", "MANIFEST",
           "write_manifest", "check_replaceable"]

#: The manifest in every result folder: it marks the folder as one that ridecontrol wrote and lists
#: its entries, so that ``--force`` replaces only such a folder and never a file it did not write.
MANIFEST = ".ridecontrol.json"


def check_names(path: Path) -> None:
    """Refuse a path with a component longer than the file system allows (before anything runs)."""
    absolute = path.absolute()
    existing = Path(absolute.anchor or "/")
    for candidate in reversed(absolute.parents):  # the deepest existing folder, from the root down
        try:
            if not candidate.is_dir():
                break
        except OSError:
            break
        existing = candidate
    try:
        name_max = os.pathconf(existing, "PC_NAME_MAX")
        path_max = os.pathconf(existing, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    for part in absolute.parts:
        if len(os.fsencode(part)) > name_max - 24:  # room for the hidden sibling's suffix
            raise ConfigError("out", f"the name {excerpt(part)} has {len(os.fsencode(part))} bytes; the file "
                                       f"system allows {name_max} (ridecontrol needs {name_max - 24} at most)")
    if len(os.fsencode(str(absolute))) > path_max - 64:
        raise ConfigError("out", f"the path has {len(os.fsencode(str(absolute)))} bytes; at most "
                                   f"{path_max - 64} are allowed")


def prepare_output_dir(path, force: bool = False) -> Path:
    """Check that results may be written into folder ``path``; create nothing yet.

    An existing non-empty folder needs ``force``. A symlink to a folder means that folder;
    a dangling symlink, a name too long for the file system or an unwritable parent is
    refused here, before any computation.
    """
    path = Path(path)
    check_names(path)
    if path.is_symlink() and not path.exists():
        raise ConfigError("out", f"{path} is a symlink to {excerpt(os.readlink(path), 80)}, which does not "
                                   "exist; remove the link or give another folder")
    if path.exists() and not path.is_dir():
        raise ConfigError("out", f"{path} exists and is not a folder")
    if path.is_dir():
        if any(path.iterdir()) and not force:
            raise ConfigError("out", f"{path} is not empty; pass --force to replace it with the new results")
        existing = path
    else:
        existing = next(parent for parent in path.absolute().parents if parent.exists())
        if not existing.is_dir():
            raise ConfigError("out", f"cannot create {path}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError("out", f"cannot write into {existing}: permission denied")
    return path


def write_manifest(folder, entries, command: str | None = None) -> Path:
    """Write :data:`MANIFEST` into ``folder``: the command and the names of the entries it writes there."""
    from . import __version__

    return write_json(Path(folder) / MANIFEST, {
        "written_by": "ridecontrol", "version": __version__, "command": command, "entries": sorted(entries)})


def _read_manifest(folder: Path) -> dict | None:
    """The manifest of ``folder`` if it is a regular file that ridecontrol wrote, else None."""
    import stat

    path = folder / MANIFEST
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode) or path.stat().st_size > 1 << 24:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = isinstance(data, dict) and data.get("written_by") == "ridecontrol" and isinstance(data.get("entries"), list)
    return data if ok else None


def check_inputs_outside(folder, what: str = "--force would delete it") -> None:
    """Refuse (``out``) a folder that holds an input file of this run (:func:`ridecontrol.guards.inputs_read`)."""
    inside = inputs_inside(folder)
    if inside:
        key, path = inside[0]
        raise ConfigError("out", f"{folder} holds {excerpt(str(path), 80)}, an input of this run "
                                   f"({FLAG_NAMES.get(key, key)}); {what}. Choose another --out, or move the "
                                   "input out of it")


#: Keys under which inputs are read -> how the user gave them, for messages.
FLAG_NAMES = {"config_file": "--config", "record": "RECORD.csv", "SWEEP": "SWEEP.toml", "file": "a measured road",
              "road.file": "a measured road"}


def check_replaceable(folder, allowed: tuple = (), what: str = "--force") -> None:
    """Refuse replacing (or emptying) the non-empty ``folder`` unless ridecontrol wrote it.

    The folder must hold no input of this run, and a :data:`MANIFEST` that ridecontrol wrote,
    and nothing beyond the entries that manifest lists (and the names in ``allowed``): a file
    put there afterwards, such as notes, is never deleted.
    """
    folder = Path(folder)
    check_inputs_outside(folder)
    manifest = _read_manifest(folder)
    if manifest is None:
        raise ConfigError("out", f"{folder} has no {MANIFEST} (the mark of a folder that ridecontrol wrote), so "
                                   f"its files may be yours; {what} replaces only folders that ridecontrol wrote. "
                                   "Choose another --out, or empty the folder yourself")
    listed = set(manifest["entries"]) | set(allowed) | {MANIFEST}
    extra = sorted(p.name for p in folder.iterdir() if p.name not in listed)
    if extra:
        raise ConfigError("out", f"{folder} holds {excerpt(extra[0])}, which ridecontrol did not write there; "
                                   f"{what} would delete it. Move it out of the folder, or choose another --out")


def _stem(path: Path) -> str:
    """Prefix of the hidden siblings of ``path`` (short even for long names)."""
    name = path.name or "out"
    return f".{name[:40]}.{hashlib.sha256(os.fsencode(name)).hexdigest()[:8]}"


def remove_created(folders: list[Path]) -> list[Path]:
    """Remove the folders a run created (innermost first) while they are empty; returns ``[]``."""
    for folder in reversed(folders):
        try:
            folder.rmdir()
        except OSError:
            break
    return []


class OutputLock:
    """An exclusive lock on output folder ``path``: a lock file next to it, held with ``flock``.

    A second holder fails at once with :class:`ConfigError` (exit 2). The kernel drops the
    lock of a killed process, so a stale lock file never blocks; it is removed on release.
    The lock belongs to the folder, not to its spelling: the path is resolved first (symlinks,
    ``..``), so a link to the folder, or a path through a linked parent, takes the same lock.
    """

    def __init__(self, path, create_parents: bool = False):
        self.path = Path(path)  # as given, for messages
        target = Path(os.path.realpath(self.path))
        self.file = target.parent / (_stem(target) + ".lock")
        self.fd = None
        self.create_parents = create_parents
        self._created: list[Path] = []

    def acquire(self) -> "OutputLock":
        if self.create_parents:  # folders made for the lock file go again on release, if still empty
            parent = self.file.parent
            try:
                for folder in reversed([p for p in (parent, *parent.parents) if not p.exists()]):
                    folder.mkdir()
                    self._created.append(folder)
            except OSError as error:
                self._remove_created()
                raise ConfigError("out", f"cannot create {parent}: {error.strerror or error}") from None
        try:
            return self._acquire()
        except BaseException:
            self._remove_created()
            raise

    def _remove_created(self) -> None:
        self._created = remove_created(self._created)

    def _acquire(self) -> "OutputLock":
        for _ in range(100):  # bounded: another process may remove the file between open and flock
            try:
                fd = os.open(self.file, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
            except OSError as error:
                raise ConfigError("out", f"cannot lock {self.path}: {error.strerror or error}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                try:
                    holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
                except OSError:
                    holder = ""
                os.close(fd)
                if error.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    who = f" (process {holder})" if holder.isdigit() else ""
                    raise ConfigError("out", f"{self.path} is in use by another ridecontrol run{who}; wait "
                                               "for it to finish or choose another --out") from None
                raise ConfigError("out", f"cannot lock {self.path}: {error.strerror or error}") from None
            try:
                same = os.stat(self.file).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                self.fd = fd
                return self
            os.close(fd)
        raise ConfigError("out", f"cannot lock {self.path}: the lock file keeps changing")

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            self.file.unlink(missing_ok=True)
        finally:
            os.close(self.fd)
            self.fd = None
            self._remove_created()

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


def _dir_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o777 & ~umask


class OutputRun:
    """One run's output folder: files go into :attr:`tmp`, :meth:`publish` renames it to ``path``.

    Built by :func:`output_run`. ``force`` allows replacing an existing folder (only one that
    ridecontrol wrote, :func:`check_replaceable`: files and no subfolders, never the working
    folder or one of its parents, none of them an input of the run); the old
    folder is replaced at publication, so a failed or interrupted run leaves it as it was.
    :meth:`abort` removes everything the run created (its temporary folder, parents created
    for it, the lock).
    """

    def __init__(self, path, force: bool = False, command: str | None = None):
        self.command = command
        path = Path(path)
        check_names(path)
        if path.is_symlink() and path.exists():
            path = path.resolve()  # results go where the link points; the link stays
        self.path = prepare_output_dir(path, force)
        self.force = force
        if self.path.exists():
            self._check_replaceable()
        self._created: list[Path] = []
        self.tmp: Path | None = None
        parent = self.path.absolute().parent
        missing = [p for p in (parent, *parent.parents) if not p.exists()]
        try:
            for folder in reversed(missing):
                folder.mkdir()
                self._created.append(folder)
        except OSError as error:
            self._remove_created()
            raise ConfigError("out", f"cannot create {self.path}: {error.strerror or error}") from None
        self.lock = OutputLock(self.path)
        try:
            self.lock.acquire()
            self._clean_leftovers()
            self.tmp = Path(tempfile.mkdtemp(prefix=_stem(self.path) + ".partial-", dir=parent))
            os.chmod(self.tmp, _dir_mode())
        except BaseException as error:
            self.lock.release()
            self._remove_created()
            if isinstance(error, OSError):
                raise ConfigError("out", f"cannot create {self.path}: {error.strerror or error}") from None
            raise

    def _check_replaceable(self) -> None:
        here = Path.cwd().resolve()
        target = self.path.resolve()
        if target == here or target in here.parents:
            raise ConfigError("out", f"{self.path} is the working folder or one of its parents; "
                                       "give a folder of its own")
        if not any(self.path.iterdir()):
            return  # an empty folder: nothing to lose
        if any(p.is_dir() and not p.is_symlink() for p in self.path.iterdir()):
            raise ConfigError("out", f"{self.path} holds subfolders, so it is not a result folder of this "
                                       "command; --force replaces only such folders. Choose another --out")
        check_replaceable(self.path)

    def _clean_leftovers(self) -> None:
        """Remove temporary siblings of runs that were killed (we hold the lock: none is alive)."""
        parent = self.path.absolute().parent
        stem = _stem(self.path)
        for leftover in parent.glob(glob_escape(stem) + ".partial-*"):
            shutil.rmtree(leftover, ignore_errors=True)
        for leftover in parent.glob(glob_escape(stem) + ".old-*"):
            shutil.rmtree(leftover, ignore_errors=True)

    def _remove_created(self) -> None:
        self._created = remove_created(self._created)

    def publish(self) -> Path:
        """Make the run's folder ``path`` (replacing the old one, if any), release the lock."""
        try:
            if self.path.exists():  # inputs read since the start count too
                check_inputs_outside(self.path)
            write_manifest(self.tmp, [p.name for p in self.tmp.iterdir() if p.name != MANIFEST], self.command)
            parent = self.path.absolute().parent
            if self.path.exists() or self.path.is_symlink():
                old = Path(tempfile.mkdtemp(prefix=_stem(self.path) + ".old-", dir=parent))
                try:
                    os.replace(self.path, old / "previous")
                except OSError:  # the folder cannot move (a mount point, say): replace its files
                    shutil.rmtree(old, ignore_errors=True)
                    self._publish_in_place()
                else:
                    try:
                        os.replace(self.tmp, self.path)
                    except BaseException:
                        os.replace(old / "previous", self.path)  # the old run back in place
                        raise
                    shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(self.tmp, self.path)
            self.tmp = None
            self._created = []
        finally:
            self.lock.release()
        return self.path

    def _publish_in_place(self) -> None:
        """Replace the files of ``path`` by the run's (``path`` itself stays): its old files go first."""
        for entry in self.path.iterdir():  # files only: a folder with subfolders was refused up front
            if not entry.is_dir() or entry.is_symlink():
                entry.unlink()
        for entry in self.tmp.iterdir():
            os.replace(entry, self.path / entry.name)
        self.tmp.rmdir()

    def __enter__(self) -> Path:
        return self.tmp

    def __exit__(self, kind, value, traceback) -> bool:
        if kind is None:
            self.publish()
        else:
            self.abort()
        return False

    def abort(self) -> None:
        """Remove the temporary folder and what was created for it; keep any old folder."""
        try:
            if self.tmp is not None:
                shutil.rmtree(self.tmp, ignore_errors=True)
                self.tmp = None
        finally:
            self.lock.release()  # the lock file first: it lives in the parent, which may go next
            self._remove_created()


def glob_escape(text: str) -> str:
    return "".join(f"[{c}]" if c in "*?[" else c for c in text)


def output_run(path, force: bool = False, command: str | None = None) -> OutputRun:
    """Start a run into output folder ``path``: see :class:`OutputRun` (use as a context manager)."""
    return OutputRun(path, force, command)


def _file_mode() -> int:
    """The mode an ordinary new file gets under the process's umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _atomic(path: Path, write, mode: str) -> Path:
    """Write through a temporary file in the same folder, then rename: never a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as handle:
            write(handle)
        os.chmod(tmp, _file_mode())  # mkstemp makes it private; results are ordinary files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path, text: str, units: dict | None = None) -> Path:
    """Write ``text``; a ``.csv`` file also gets its units sidecar (:func:`write_units`)."""
    path = _atomic(path, lambda f: f.write(text), "w")
    if Path(path).suffix == ".csv":
        first = text.split("\n", 1)[0]
        write_units(path, [c.strip() for c in first.split(",")], units)
    return path


def table_cell(v) -> str:
    """A table cell: floats in full precision, lists and dicts as JSON, ``None`` empty."""
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(json_safe(v))
    return for_file(str(v))


def write_table(path, columns, rows, units: dict | None = None) -> Path:
    """A CSV table of mixed cells (names, numbers, lists) and its units sidecar.

    ``rows`` are dicts (read by ``columns``) or sequences in ``columns`` order. The one writer of
    the tables of ``compare``, ``robustness`` and sweeps.
    """
    import csv
    import io as text_io

    text = text_io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow([for_file(str(c)) for c in columns])
    for row in rows:
        values = [row.get(c) for c in columns] if isinstance(row, dict) else row
        writer.writerow([table_cell(v) for v in values])
    return write_text(path, text.getvalue(), units=units)


def write_bytes(path, data: bytes) -> Path:
    return _atomic(path, lambda f: f.write(data), "wb")


def json_safe(value):
    """``value`` with every non-finite float replaced by None (JSON has no NaN or infinity), and every
    string as a result file holds it (:func:`ridecontrol.guards.for_file`: no quote of an input file's
    content, no unprintable character)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, str):
        return for_file(value)
    if isinstance(value, dict):
        return {for_file(k) if isinstance(k, str) else k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path, data) -> Path:
    """Write ``data`` as JSON; non-finite numbers (a metric that does not apply) become null."""
    return write_text(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


def write_summary(path, data: dict, config: dict | None = None) -> Path:
    """Write a ``summary.json``: ``data`` plus ``provenance`` (versions, date, hash of the configuration).

    The configuration hashed is ``config``, else ``data["config"]``.
    """
    return write_json(path, {**data, "provenance": provenance(config if config is not None else data.get("config"))})


# --- units of CSV columns ---------------------------------------------------------------

#: Units of columns that are not model signals or ride metrics.
_UNITS = {"t": "s", "iteration": "-", "cost": "-", "gradient_norm": "1/(N s^0.5)", "controller": "name",
          "plant": "name", "index": "-", "case_id": "id", "status": "text", "error": "text",
          "wall_time_s": "s", "J": "-"}


def column_unit(name: str) -> str | None:
    """The unit of a CSV column that is no model's signal (time, iterations, names), or None.

    Model signals, metrics and study columns get their units from whoever writes them (the
    model's :meth:`~ridecontrol.models.base.Model.unit`, a study's table of units).
    """
    return _UNITS.get(name)


def units_path(path) -> Path:
    """``<name>.units.json`` next to the CSV file ``<name>.csv``."""
    path = Path(path)
    return path.with_name(path.stem + ".units.json")


def write_units(path, header, units: dict | None = None) -> Path:
    """The sidecar of CSV ``path``: ``{"file", "columns": {name: unit}}`` (unit ``"-"``: dimensionless)."""
    units = units or {}
    columns = {name: units.get(name) or column_unit(name) or "unknown" for name in header}
    return _atomic(units_path(path), lambda f: f.write(json.dumps(
        {"file": Path(path).name, "columns": columns}, indent=2) + "\n"), "w")


def write_csv(path, header, columns, units: dict | None = None) -> Path:
    """``columns``: a 2-D array (rows) or a sequence of equally long 1-D arrays.

    Writes the units of the columns to ``<name>.units.json`` beside it (``units`` overrides
    :func:`column_unit`).
    """
    data = np.asarray(columns, dtype=float)
    if data.ndim == 2 and data.shape[1] != len(header):
        data = data.T
    _atomic(path, lambda f: np.savetxt(f, data, delimiter=",", header=",".join(header),
                                       comments="", fmt="%.10g"), "w")
    write_units(path, header, units)
    return Path(path)


def read_csv(path, key: str = "file") -> dict[str, np.ndarray]:
    """A CSV of numbers with a header line, as ``{column: values}``.

    Only a regular UTF-8 file of limited size is read (:func:`ridecontrol.guards.read_input_text`).
    A malformed file is a :class:`ConfigError` under ``key`` naming the file, the line and
    the column, quoting at most a short printable excerpt of the content.
    """
    text = read_input_text(path, key)
    lines = text.splitlines()
    numbered = [(i + 1, line) for i, line in enumerate(lines) if line.strip()]
    if not numbered:
        raise ConfigError(key, f"{path} is empty; expected a header line of column names and rows of numbers")
    head_line, head = numbered[0]
    names = [name.strip() for name in head.split(",")]
    for column, name in enumerate(names, 1):
        if not name.isidentifier():
            raise ConfigError(key, f"line {head_line}, column {column} of {path}: {quote_content(name)} is not a column "
                                   "name; the first line must name the columns (e.g. t,h)")
    if len(set(names)) != len(names):
        raise ConfigError(key, f"line {head_line} of {path} names a column twice")
    rows = numbered[1:]
    if not rows:
        raise ConfigError(key, f"{path} has a header but no rows of numbers")
    data = np.empty((len(rows), len(names)))
    for r, (line_no, line) in enumerate(rows):
        fields = line.split(",")
        if len(fields) != len(names):
            raise ConfigError(key, f"line {line_no} of {path} has {len(fields)} fields; the header has "
                                   f"{len(names)}")
        for c, field in enumerate(fields):
            try:
                data[r, c] = float(field)
            except ValueError:
                raise ConfigError(key, f"line {line_no}, column {c + 1} ({quote_content(names[c], quotes=False)}) of {path} is not a "
                                       f"number: {quote_content(field.strip())}") from None
    return {name: data[:, i].copy() for i, name in enumerate(names)}


def save_figure(fig, path) -> Path:
    path = Path(path)
    return _atomic(path, lambda f: fig.savefig(f, format=path.suffix.lstrip(".") or "png", dpi=150,
                                               bbox_inches="tight"), "wb")
