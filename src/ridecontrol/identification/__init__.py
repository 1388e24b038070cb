"""Identification: fit model parameters to measured records with the exact RK4 sensitivities.

:func:`identify` fits; :func:`read_record` / :func:`write_record` read and write records
(:mod:`.record` describes the CSV); :mod:`.generate` makes records (multisine, sine sweep,
the Bouc-Wen benchmark). See docs/identification.md.
"""

from .fit import CORRELATION_LIMIT, IdentificationResult, identify, signal_fit
from .generate import benchmark_config, benchmark_record, generate_record, multisine, sine_sweep
from .record import Record, read_record, write_record

__all__ = ["identify", "IdentificationResult", "signal_fit", "CORRELATION_LIMIT", "Record", "read_record",
           "write_record", "generate_record", "benchmark_record", "benchmark_config", "multisine", "sine_sweep"]
