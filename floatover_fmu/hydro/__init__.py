"""Hydrodynamic databases, impulse responses and radiation state-space models."""

from floatover_fmu.hydro.database import SHIPPED, HydroDatabase
from floatover_fmu.hydro.identification import FitReport, RadiationFit, fit_radiation
from floatover_fmu.hydro.irf import ImpulseResponse, impulse_response
from floatover_fmu.hydro.load import load_database
from floatover_fmu.statespace import StateSpace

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
