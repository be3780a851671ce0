"""Hydrodynamic databases, impulse responses and radiation state-space models.

The names below are imported on first use, so that reading a cached fit
(:mod:`floatover_fmu.hydro.cache`) does not pay for the fitting code's imports.
"""

import importlib

_WHERE = {
    "SHIPPED": "floatover_fmu.hydro.database",
    "HydroDatabase": "floatover_fmu.hydro.database",
    "FitReport": "floatover_fmu.hydro.identification",
    "RadiationFit": "floatover_fmu.hydro.identification",
    "fit_radiation": "floatover_fmu.hydro.identification",
    "ImpulseResponse": "floatover_fmu.hydro.irf",
    "impulse_response": "floatover_fmu.hydro.irf",
    "load_database": "floatover_fmu.hydro.load",
    "StateSpace": "floatover_fmu.statespace",
}
__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
