"""Writing results: output folders that are never silently overwritten, atomic files."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from .params import ConfigError

__all__ = ["prepare_output_dir", "write_text", "write_bytes", "write_json", "write_csv", "save_figure", "read_csv"]


def prepare_output_dir(path, force: bool = False) -> Path:
    """Create ``path`` if needed; refuse an existing non-empty folder unless ``force``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError("--out", f"{path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise ConfigError("--out", f"{path} is not empty; pass --force to overwrite the files ridecontrol writes there")
    path.mkdir(parents=True, exist_ok=True)
    return path


def _atomic(path: Path, write, mode: str) -> Path:
    """Write through a temporary file in the same folder, then rename: never a half-written file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as handle:
            write(handle)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path, text: str) -> Path:
    return _atomic(path, lambda f: f.write(text), "w")


def write_bytes(path, data: bytes) -> Path:
    return _atomic(path, lambda f: f.write(data), "wb")


def write_json(path, data) -> Path:
    return write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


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
