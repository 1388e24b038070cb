"""scipy's L-BFGS-B stop messages (Fortran-era capitals and abbreviations) in words."""

from __future__ import annotations

__all__ = ["lbfgs_message"]

#: Upper-cased fragment of scipy's message -> what it means.
_LBFGS = (
    ("RELATIVE REDUCTION OF F", "the relative decrease of J in one iteration fell below tol"),
    ("NORM OF PROJECTED GRADIENT", "the projected gradient vanished"),
    ("TOTAL NO. OF ITERATIONS", "the iteration limit max_iter was reached"),
    ("TOTAL NO. OF F,G EVALUATIONS", "the limit on cost and gradient evaluations was reached"),
    ("ABNORMAL", "the line search found no lower cost along the search direction"),
    ("ERROR: ", "scipy rejected the input"),
)


def lbfgs_message(message) -> str:
    """``message`` of ``scipy.optimize.minimize(method="L-BFGS-B")`` in words (unchanged if unknown)."""
    text = message.decode() if isinstance(message, bytes) else str(message)
    upper = text.upper()
    for fragment, words in _LBFGS:
        if fragment in upper:
            return words
    return text
