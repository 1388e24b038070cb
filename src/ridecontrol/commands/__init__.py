"""Subcommands of the ``ridecontrol`` CLI, one module each, with shared helpers in ``common``."""
