"""One entry for every hydro database source: shipped name, capytaine NetCDF, WAMIT."""

from __future__ import annotations

from pathlib import Path

from floatover_fmu.hydro.database import HydroDatabase, read_capytaine, resolve
from floatover_fmu.hydro.wamit import read_wamit


def load_database(name_or_path: str | Path) -> HydroDatabase:
    """Load a heave database by shipped name, capytaine NetCDF path or WAMIT ``.1`` path.

    A WAMIT ``.1`` file is read with its ``.3`` sibling when one exists (see
    :func:`floatover_fmu.hydro.wamit.read_wamit`).
    """
    path = resolve(name_or_path)
    if path.suffix.lower() == ".1":
        return read_wamit(path)
    return read_capytaine(path)
