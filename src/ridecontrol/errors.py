"""The library's input error, importable without loading numerical code."""

from __future__ import annotations

__all__ = ["ConfigError"]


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
        super().__init__(f"{key}: {rule}" if key else rule)
