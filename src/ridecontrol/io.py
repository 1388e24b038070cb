"""Writing results: output folders that are never silently overwritten, atomic files."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .params import ConfigError

__all__ = ["prepare_output_dir", "write_text", "write_bytes", "write_json", "write_csv", "save_figure", "read_csv"]


def prepare_output_dir(path, force: bool = False) -> Path:
    """Check that results may be written into folder ``path``; create nothing yet.

    An existing non-empty folder needs ``force``. The folder itself is created with the
    first file written into it, so a run that fails before it has results leaves nothing.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError("--out", f"{path} exists and is not a folder")
    if path.is_dir():
        if any(path.iterdir()) and not force:
            raise ConfigError("--out", f"{path} is not empty; pass --force to overwrite the files ridecontrol writes there")
        existing = path
    else:
        existing = next(parent for parent in path.absolute().parents if parent.exists())
        if not existing.is_dir():
            raise ConfigError("--out", f"cannot create {path}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError("--out", f"cannot write into {existing}: permission denied")
    return path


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


def write_text(path, text: str) -> Path:
    return _atomic(path, lambda f: f.write(text), "w")


def write_bytes(path, data: bytes) -> Path:
    return _atomic(path, lambda f: f.write(data), "wb")


def json_safe(value):
    """``value`` with every non-finite float replaced by None (JSON has no NaN or infinity)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path, data) -> Path:
    """Write ``data`` as JSON; non-finite numbers (a metric that does not apply) become null."""
    return write_text(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


def write_csv(path, header, columns) -> Path:
    """``columns``: a 2-D array (rows) or a sequence of equally long 1-D arrays."""
    data = np.asarray(columns, dtype=float)
    if data.ndim == 2 and data.shape[1] != len(header):
        data = data.T
    return _atomic(path, lambda f: np.savetxt(f, data, delimiter=",", header=",".join(header),
                                               comments="", fmt="%.10g"), "w")


def read_csv(path) -> dict[str, np.ndarray]:
    """A CSV with a header line, as ``{column: values}``."""
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.atleast_1d(data[name]) for name in data.dtype.names}


def save_figure(fig, path) -> Path:
    path = Path(path)
    return _atomic(path, lambda f: fig.savefig(f, format=path.suffix.lstrip(".") or "png", dpi=150,
                                               bbox_inches="tight"), "wb")
