"""Identification: fit model parameters to measured records with the exact RK4 sensitivities.

:func:`identify` fits; :func:`read_record` / :func:`write_record` read and write records
(:mod:`.record` describes the CSV); :mod:`.generate` makes records (multisine, sine sweep,
the Bouc-Wen benchmark, the damper rig). See docs/identification.md.
"""

import importlib

#: Name -> submodule: loaded on first use, so that reading a record loads no compiled kernel.
_WHERE = {"identify": "fit", "IdentificationResult": "fit", "signal_fit": "fit", "CORRELATION_LIMIT": "fit",
          "Record": "record", "read_record": "record", "write_record": "record", "generate_record": "generate",
          "benchmark_record": "generate", "benchmark_config": "generate", "multisine": "generate",
          "sine_sweep": "generate", "damper_rig_record": "generate", "rig_config": "generate"}

__all__ = ["identify", "IdentificationResult", "signal_fit", "CORRELATION_LIMIT", "Record", "read_record",
           "write_record", "generate_record", "benchmark_record", "benchmark_config", "multisine", "sine_sweep", "damper_rig_record", "rig_config"]


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_WHERE])
