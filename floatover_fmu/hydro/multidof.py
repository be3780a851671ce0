"""Databases of several rigid-body DOFs: heave, roll and pitch with their couplings.

:class:`MultiDofDatabase` holds the (n, n) added mass and damping over omega, A(inf), the
excitation per unit amplitude at each heading the source holds, and the hydrostatics
about the origin (buoyancy and waterplane terms: the gravity terms of the mass
distribution are added by :mod:`floatover_fmu.models.rigid`). It is read from a capytaine
NetCDF dataset (:func:`read_multidof`; ``barge_3dof.nc`` is shipped) or from WAMIT files
(:func:`floatover_fmu.hydro.wamit.read_wamit_dofs`).

Conventions: the DOFs are capytaine's (``Heave``, ``Roll``, ``Pitch``, and ``Surge``,
``Sway``, ``Yaw`` in six) about the origin on the waterline, midships (x to the bow, y to
port, z up), read in the order asked for; headings are capytaine's ``wave_direction`` in
degrees (180: head seas on a bow at +x; 90: waves travelling towards +y). A hull symmetric
about y = 0 gives the headings 180 to 360 deg from 0 to 180 deg
(:meth:`~floatover_fmu.hydro.database.MultiDofDatabase.heading_source`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floatover_fmu.errors import DatabaseError
from floatover_fmu.hydro.database import (
    DATA_DIR,
    MultiDofDatabase,
    number_attribute,
    open_capytaine,
    regular_file,
)

#: the DOFs of a heave-roll-pitch model, in capytaine's names and in this order
DOFS = ("Heave", "Roll", "Pitch")
SHIPPED_MULTIDOF = {
    "barge_3dof": DATA_DIR / "barge_3dof.nc",
    "barge_6dof": DATA_DIR / "barge_6dof.nc",
}
#: the shipped hulls are meshed symmetric about y = 0 (``make_databases``)
_SHIPPED_SYMMETRIC = {p.resolve() for p in SHIPPED_MULTIDOF.values()}


def symmetric_about_y(path, attrs) -> bool:
    """Whether the database's hull is symmetric about y = 0: a shipped one, or one whose
    ``symmetry_planes`` attribute (written by ``floatover hydro make``) holds ``xOz``."""
    if Path(path).resolve() in _SHIPPED_SYMMETRIC:
        return True
    return "xOz" in str(attrs.get("symmetry_planes", "")).split(",")


def resolve_multidof(name_or_path) -> Path:
    key = str(name_or_path)
    path = SHIPPED_MULTIDOF.get(key, Path(key))
    if not path.exists():
        raise DatabaseError(
            f"{path}: no such hydrodynamic database (expected a file, or the shipped "
            f"{sorted(SHIPPED_MULTIDOF)})"
        )
    return regular_file(path)


def read_multidof(path, dofs=DOFS) -> MultiDofDatabase:
    """The ``dofs`` of a capytaine NetCDF dataset (``export_dataset`` format), or of WAMIT
    files (a ``.1`` path, with its ``.3`` and ``.hst`` siblings); DatabaseError naming the
    file and the missing variable, DOF or value otherwise."""
    path = resolve_multidof(path)
    if path.suffix.lower() == ".1":
        from floatover_fmu.hydro.wamit import read_wamit_dofs

        return read_wamit_dofs(path, dofs=dofs)
    ds = open_capytaine(path)
    for var in ("added_mass", "radiation_damping", "hydrostatic_stiffness"):
        if var not in ds.data_vars:
            raise DatabaseError(f"{path}: has no variable '{var}'")
    for dim in ("radiating_dof", "influenced_dof"):
        held = [str(d) for d in ds[dim].values]
        missing = [d for d in dofs if d not in held]
        if missing:
            raise DatabaseError(
                f"{path}: has no {', '.join(missing)} along '{dim}' (it holds {held}); "
                f"expected {list(dofs)}"
            )
    sel = {"radiating_dof": list(dofs), "influenced_dof": list(dofs)}
    omega_all = np.asarray(ds["omega"].values, float)
    keep = np.isfinite(omega_all) & (omega_all > 0)
    inf = np.isinf(omega_all)

    def arranged(var, dims, **select):
        """``var`` with exactly ``dims``, in that order; DatabaseError naming it otherwise."""
        da = ds[var].sel(select)
        if set(da.dims) != set(dims):
            raise DatabaseError(
                f"{path}: variable '{var}' has dimensions {da.dims}; expected {dims}"
            )
        return np.asarray(da.transpose(*dims))

    def matrix(var):
        return arranged(var, ("omega", "influenced_dof", "radiating_dof"), **sel)

    added, damping = matrix("added_mass"), matrix("radiation_damping")
    if not inf.any() or not np.all(np.isfinite(added[inf][0])):
        raise DatabaseError(f"{path}: has no finite 'added_mass' at omega = inf (A(inf))")
    for name, arr in (("added_mass", added[keep]), ("radiation_damping", damping[keep])):
        if not np.all(np.isfinite(arr)):
            raise DatabaseError(f"{path}: variable '{name}' is not finite everywhere")
    excitation, headings = None, np.array([])
    if "excitation_force" in ds.data_vars:
        dims = ("omega", "wave_direction", "influenced_dof")
        excitation = arranged("excitation_force", dims, influenced_dof=list(dofs))[keep]
        headings = np.degrees(np.asarray(ds["wave_direction"].values, float))
    k = arranged("hydrostatic_stiffness", ("influenced_dof", "radiating_dof"), **sel)
    cob = (
        np.asarray(ds["center_of_buoyancy"].values, float)
        if "center_of_buoyancy" in ds
        else np.full(3, np.nan)
    )

    def scalar(key, default):
        return number_attribute(ds, key, default, path)

    return MultiDofDatabase(
        omega=omega_all[keep],
        dofs=tuple(dofs),
        added_mass=added[keep],
        radiation_damping=damping[keep],
        added_mass_inf=added[inf][0],
        excitation_force=excitation,
        headings=headings,
        hydrostatic_stiffness=np.asarray(k, float),
        disp_volume=scalar("disp_volume", np.nan),
        center_of_buoyancy=cob,
        rho=scalar("rho", 1025.0),
        g=scalar("g", 9.81),
        source=str(path),
        recommended_cutoff=number_attribute(ds, "recommended_cutoff", None, path),
        attrs={k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items()},
        symmetric_y=symmetric_about_y(path, ds.attrs),
        waterline=(
            np.asarray(ds["waterline"].transpose("waterline_point", "xy"), float)
            if "waterline" in ds.data_vars
            else None
        ),
    )
