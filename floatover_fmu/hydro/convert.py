"""WAMIT output made dimensional once, with its ULEN, rho and g, and written as a capytaine
NetCDF database (:func:`wamit_to_netcdf`, ``floatover hydro convert``).

WAMIT's ``.1``, ``.3`` and ``.hst`` files hold non-dimensional coefficients; the length scale
``ULEN``, the density and gravity they were made with are in the run's own input files, not in
the outputs. Rather than carrying those three numbers in every scenario row (and in every cache
key and unit parameter a database reaches), the scale is applied here, once: the written file
holds dimensional coefficients every command reads, with the WAMIT files' sha256 and the scale
in its attributes. It is read back before it is kept, and must give the WAMIT reader's arrays
exactly.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

import floatover_fmu
from floatover_fmu.hydro.database import DatabaseError
from floatover_fmu.hydro.multidof import read_multidof
from floatover_fmu.hydro.wamit import read_wamit_dofs

DOF_SETS = {"heave": ("Heave",), "heave_roll_pitch": ("Heave", "Roll", "Pitch")}


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def dataset(db, attrs=None):
    """A :class:`~floatover_fmu.hydro.multidof.MultiDofDatabase` as an xarray Dataset in
    capytaine's ``export_dataset`` layout: ``omega`` with an ``inf`` entry holding A(inf),
    ``influenced_dof`` x ``radiating_dof`` matrices, the excitation over ``wave_direction``
    [rad], complex values split along ``complex``."""
    import xarray as xr

    dofs = list(db.dofs)
    omega = np.append(db.omega, np.inf)
    n = len(dofs)
    added = np.concatenate([db.added_mass, db.added_mass_inf[None]])
    damping = np.concatenate([db.radiation_damping, np.zeros((1, n, n))])
    matrix = ("omega", "influenced_dof", "radiating_dof")
    coords = {
        "omega": ("omega", omega, {"units": "rad/s"}),
        "influenced_dof": dofs,
        "radiating_dof": dofs,
        "complex": ["re", "im"],
    }
    data = {
        "added_mass": (matrix, added),
        "radiation_damping": (matrix, damping),
        "hydrostatic_stiffness": (("influenced_dof", "radiating_dof"), db.hydrostatic_stiffness),
    }
    if db.excitation_force is not None:
        coords["wave_direction"] = np.radians(np.asarray(db.headings, float))
        # no excitation at omega = inf: NaN, as capytaine's merged datasets hold it
        force = np.concatenate(
            [db.excitation_force, np.full((1,) + db.excitation_force.shape[1:], np.nan)]
        )
        data["excitation_force"] = (
            ("omega", "wave_direction", "influenced_dof", "complex"),
            np.stack([force.real, force.imag], axis=-1),
        )
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({"rho": float(db.rho), "g": float(db.g), **(attrs or {})})
    return ds


def wamit_to_netcdf(
    path_1,
    out,
    *,
    dofs: str = "heave",
    ulen: float = 1.0,
    rho: float = 1025.0,
    g: float = 9.81,
    cutoff: float | None = None,
) -> dict:
    """Read WAMIT's ``path_1`` (``.1``) with its ``.3`` and ``.hst`` siblings, dimensional
    with ``ulen`` [m], ``rho`` [kg/m^3] and ``g`` [m/s^2], and write ``out`` (NetCDF);
    ``cutoff`` [rad/s], when given, is recorded as the database's recommended cut-off.
    Returns a summary (frequencies, headings, DOFs, the written file). DatabaseError naming
    the file, line or value for WAMIT input that does not read."""
    from floatover_fmu.files import atomic_write

    if dofs not in DOF_SETS:
        raise DatabaseError(f"dofs={dofs!r}: expected one of {sorted(DOF_SETS)}")
    for name, value in (("ulen", ulen), ("rho", rho), ("g", g)):
        if not (np.isfinite(value) and value > 0):
            raise DatabaseError(f"{name}={value!r}: expected a finite number > 0")
    path_1, out = Path(path_1), Path(out)
    db = read_wamit_dofs(path_1, rho=rho, g=g, ulen=ulen, dofs=DOF_SETS[dofs])
    files = [path_1, path_1.with_suffix(".3"), path_1.with_suffix(".hst")]
    attrs = {
        "body_name": path_1.stem,
        "generator": f"floatover {floatover_fmu.__version__} hydro convert",
        "wamit_files": json.dumps({p.name: _sha256(p) for p in files}, sort_keys=True),
        "ulen": float(ulen),
    }
    if cutoff is not None:
        attrs["recommended_cutoff"] = float(cutoff)
    ds = dataset(db, attrs)
    atomic_write(out, lambda tmp: ds.to_netcdf(tmp))
    back = read_multidof(out, dofs=DOF_SETS[dofs])
    for name in ("omega", "added_mass", "radiation_damping", "added_mass_inf"):
        np.testing.assert_array_equal(getattr(back, name), getattr(db, name), err_msg=name)
    np.testing.assert_array_equal(back.excitation_force, db.excitation_force)
    np.testing.assert_array_equal(back.hydrostatic_stiffness, db.hydrostatic_stiffness)
    return {
        "out": str(out),
        "dofs": list(db.dofs),
        "frequencies": int(db.omega.size),
        "omega": [float(db.omega[0]), float(db.omega[-1])],
        "headings": [float(h) for h in db.headings],
        "ulen": float(ulen),
        "rho": float(rho),
        "g": float(g),
    }
