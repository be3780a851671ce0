"""Hydrodynamic databases, impulse responses and radiation state-space models."""

from floatover_fmu.hydro.database import SHIPPED, HydroDatabase, load_database
from floatover_fmu.hydro.identification import FitReport, RadiationFit, StateSpace, fit_radiation
from floatover_fmu.hydro.irf import ImpulseResponse, impulse_response

__all__ = [
    "SHIPPED",
    "FitReport",
    "HydroDatabase",
    "ImpulseResponse",
    "RadiationFit",
    "StateSpace",
    "fit_radiation",
    "impulse_response",
    "load_database",
]
