"""The library's input error, importable without loading numerical code."""

from __future__ import annotations

__all__ = ["ConfigError", "QUOTE_OPEN", "QUOTE_CLOSE"]

#: Private-use characters around a quote of an input file's content in a rule
#: (:func:`ridecontrol.safeio.quote_content`); ``str(error)`` shows the quote without them.
QUOTE_OPEN, QUOTE_CLOSE = "\ue000", "\ue001"


class ConfigError(ValueError):
    """A configuration value broke a rule.

    Attributes
    ----------
    key : str
        Dotted name of the offending field, e.g. ``"vehicle.m1"``.
    rule : str
        The rule it broke, in words.
    """

    def __init__(self, key: str, rule: str):
        self.key = key
        self.rule = rule
        """The rule in words; a quote of a file's content in it is marked (see :data:`QUOTE_OPEN`)."""
        text = f"{key}: {rule}" if key else rule
        super().__init__(text.replace(QUOTE_OPEN, "").replace(QUOTE_CLOSE, ""))
