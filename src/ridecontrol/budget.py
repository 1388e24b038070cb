"""The memory budget: a run that would need more than it is refused before it allocates.

The budget is ``$RIDECONTROL_MEMORY_BUDGET_MB`` MiB, else half the physical memory; each
study estimates its own arrays (a configuration's run: :func:`ridecontrol.config.run_memory`).
"""

from __future__ import annotations

import os

from .errors import ConfigError
from .guards import excerpt, format_bytes

__all__ = ["MEMORY_FRACTION", "BUDGET_ENV", "physical_memory", "memory_budget", "check_memory"]

#: Fraction of the physical memory a run may plan to use unless RIDECONTROL_MEMORY_BUDGET_MB says otherwise.
MEMORY_FRACTION = 0.5
BUDGET_ENV = "RIDECONTROL_MEMORY_BUDGET_MB"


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
