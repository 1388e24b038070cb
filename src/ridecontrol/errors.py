"""The typed errors of ridecontrol, in one place, importing nothing of the package (nor pydantic:
bad input is refused before numerical code loads).

Every layer raises these; the CLI maps them to exit statuses (a :class:`ConfigError` is
exit 2, an interrupt 130, a failed run 1).
"""

from __future__ import annotations

import math

__all__ = ["ConfigError", "UnsupportedModel", "SimulationDiverged", "Stop", "Interrupted", "CaseFailed",
           "QUOTE_OPEN", "QUOTE_CLOSE", "cost_not_finite", "finite_cost"]

#: Private-use characters around a quote of an input file's content in a rule
#: (:func:`ridecontrol.guards.quote_content`); ``str(error)`` shows the quote without them.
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


class UnsupportedModel(ConfigError):
    """A controller or study needs a capability that the model does not declare."""

    def __init__(self, what: str, model, missing):
        self.missing = tuple(missing)
        super().__init__("model.kind", f"{what} needs a model that declares {', '.join(missing)}; "
                                       f"{model.name!r} does not")


class SimulationDiverged(ArithmeticError):
    """The state left the finite numbers; ``t`` is the end of the step where it did."""

    def __init__(self, t: float):
        self.t = t
        super().__init__(
            f"simulation diverged at t = {t:.6g} s: the state is no longer finite; "
            "reduce dt or check the parameters"
        )


class Stop(Exception):
    """Raised inside an optimiser to end it (Ctrl-C or a callback asking to stop)."""


class Interrupted(KeyboardInterrupt):
    """An interrupt that ended a study: an optimiser inside it stopped on Ctrl-C or SIGTERM.

    A :class:`KeyboardInterrupt`, so that everything that cleans up after Ctrl-C does so here
    too; the command ends with status 130 and publishes nothing as a finished study.
    """


class CaseFailed(Exception):
    """A sweep case ran but its result is not usable (e.g. not converged); ``metrics`` what it got."""

    def __init__(self, message: str, metrics: dict | None = None):
        super().__init__(message)
        self.metrics = metrics or {}


def cost_not_finite(cost: float) -> ConfigError:
    """The error for a cost ``J`` that is not finite although the simulation is (an overflow of the weights)."""
    return ConfigError("weights", f"the cost J = {cost} is not a finite number although the simulation is: the "
                                  "weights QT, Qz, Qu are too large for this response (J overflows); scale them down")


def finite_cost(cost: float) -> float:
    """``cost`` if it is finite, else :func:`cost_not_finite` raised."""
    if not math.isfinite(cost):
        raise cost_not_finite(cost)
    return cost
