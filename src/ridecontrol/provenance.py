"""Provenance of a result: the versions that produced it, the date, and the hash of its configuration."""

from __future__ import annotations

import datetime
import hashlib
import json

__all__ = ["config_hash", "provenance"]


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
