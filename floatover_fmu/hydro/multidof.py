"""Databases of several rigid-body DOFs: heave, roll and pitch with their couplings.

:class:`MultiDofDatabase` holds the (n, n) added mass and damping over omega, A(inf), the
excitation per unit amplitude at each heading the source holds, and the hydrostatics
about the origin (buoyancy and waterplane terms: the gravity terms of the mass
distribution are added by :mod:`floatover_fmu.models.rigid`). It is read from a capytaine
NetCDF dataset (:func:`read_multidof`; ``barge_3dof.nc`` is shipped) or from WAMIT files
(:func:`floatover_fmu.hydro.wamit.read_wamit_dofs`).

Conventions: the DOFs are capytaine's ``Heave``, ``Roll`` and ``Pitch`` about the origin
on the waterline, midships (x to the bow, y to port, z up); headings are capytaine's
``wave_direction`` in degrees (180: head seas on a bow at +x; 90: waves travelling
towards +y).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from floatover_fmu.errors import DatabaseError, ParameterError
from floatover_fmu.hydro.database import DATA_DIR, open_capytaine

#: the DOFs of a heave-roll-pitch model, in capytaine's names and in this order
DOFS = ("Heave", "Roll", "Pitch")
SHIPPED_MULTIDOF = {"barge_3dof": DATA_DIR / "barge_3dof.nc"}


@dataclass(frozen=True)
class MultiDofDatabase:
    """Frequency-domain coefficients of one body in several DOFs.

    Attributes
    ----------
    omega : (W,) ndarray
        Finite frequencies [rad/s], increasing.
    dofs : tuple of str
        DOF names, in the order of every matrix.
    added_mass, radiation_damping : (W, n, n) ndarray
        A_ij(omega), B_ij(omega) [kg, kg m, kg m^2 / rad ...]; i influenced, j radiating.
    added_mass_inf : (n, n) ndarray
    excitation_force : (W, H, n) complex ndarray or None
        Per unit wave amplitude, capytaine's exp(-i omega t) convention.
    headings : (H,) ndarray
        Wave headings [deg].
    hydrostatic_stiffness : (n, n) ndarray
        Buoyancy and waterplane restoring about the origin (gravity excluded).
    disp_volume : float
        [m^3].
    center_of_buoyancy : (3,) ndarray
        [m].
    """

    omega: np.ndarray
    dofs: tuple
    added_mass: np.ndarray
    radiation_damping: np.ndarray
    added_mass_inf: np.ndarray
    excitation_force: np.ndarray | None
    headings: np.ndarray
    hydrostatic_stiffness: np.ndarray
    disp_volume: float
    center_of_buoyancy: np.ndarray
    rho: float = 1025.0
    g: float = 9.81
    source: str = "<memory>"
    recommended_cutoff: float | None = None
    attrs: dict = field(default_factory=dict)

    @property
    def n_dofs(self) -> int:
        return len(self.dofs)

    @property
    def default_cutoff(self) -> float:
        if self.recommended_cutoff is not None:
            return min(float(self.recommended_cutoff), float(self.omega[-1]))
        return float(self.omega[-1])

    def index(self, dof) -> int:
        return self.dofs.index(dof)

    def heading_index(self, heading) -> int:
        """The index of ``heading`` [deg]; DatabaseError naming the headings it holds."""
        diff = np.abs((self.headings - float(heading) + 180.0) % 360.0 - 180.0)
        i = int(np.argmin(diff)) if diff.size else -1
        if i < 0 or diff[i] > 1e-6:
            raise ParameterError.of(
                "wave_heading",
                f"{float(heading):g} deg: {Path(self.source).name} holds the excitation at "
                f"{', '.join(f'{h:g}' for h in self.headings)} deg only",
            )
        return i

    def excitation(self, omega, heading) -> np.ndarray:
        """X_i(omega) per unit amplitude at ``heading`` [deg], (len(omega), n) complex:
        magnitude and unwrapped phase interpolated linearly in omega (never extrapolated)."""
        from floatover_fmu.models.excitation import ExcitationError

        if self.excitation_force is None:
            raise ExcitationError(f"{self.source} has no excitation_force")
        omega = np.atleast_1d(np.asarray(omega, float))
        lo, hi = float(self.omega[0]), float(self.omega[-1])
        out = omega[(omega < lo * (1 - 1e-12)) | (omega > hi * (1 + 1e-12))]
        if out.size:
            w = float(out[0])
            raise ExcitationError(
                f"wave frequency omega = {w:.6g} rad/s (T = {2 * np.pi / w:.6g} s) is outside "
                f"{self.source}'s range {lo:g} to {hi:g} rad/s"
            )
        x = self.excitation_force[:, self.heading_index(heading), :]
        mag = np.stack(
            [np.interp(omega, self.omega, np.abs(x[:, i])) for i in range(self.n_dofs)], 1
        )
        ph = np.stack(
            [
                np.interp(omega, self.omega, np.unwrap(np.angle(x[:, i])))
                for i in range(self.n_dofs)
            ],
            1,
        )
        return mag * np.exp(1j * ph)

    def added_mass_at(self, omega) -> np.ndarray:
        """A(omega) (n, n) interpolated linearly [SI]."""
        return np.stack(
            [
                [np.interp(omega, self.omega, self.added_mass[:, i, j]) for j in range(self.n_dofs)]
                for i in range(self.n_dofs)
            ]
        )


def resolve_multidof(name_or_path) -> Path:
    key = str(name_or_path)
    path = SHIPPED_MULTIDOF.get(key, Path(key))
    if not path.exists():
        raise DatabaseError(
            f"{path}: no such hydrodynamic database (expected a file, or the shipped "
            f"{sorted(SHIPPED_MULTIDOF)})"
        )
    return path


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

    def matrix(var):
        return np.asarray(ds[var].sel(sel).transpose("omega", "influenced_dof", "radiating_dof"))

    added, damping = matrix("added_mass"), matrix("radiation_damping")
    if not inf.any() or not np.all(np.isfinite(added[inf][0])):
        raise DatabaseError(f"{path}: has no finite 'added_mass' at omega = inf (A(inf))")
    for name, arr in (("added_mass", added[keep]), ("radiation_damping", damping[keep])):
        if not np.all(np.isfinite(arr)):
            raise DatabaseError(f"{path}: variable '{name}' is not finite everywhere")
    excitation, headings = None, np.array([])
    if "excitation_force" in ds.data_vars:
        ex = ds["excitation_force"].sel(influenced_dof=list(dofs))
        excitation = np.asarray(ex.transpose("omega", "wave_direction", "influenced_dof"))[keep]
        headings = np.degrees(np.asarray(ds["wave_direction"].values, float))
    k = ds["hydrostatic_stiffness"].sel(sel).transpose("influenced_dof", "radiating_dof")
    cob = (
        np.asarray(ds["center_of_buoyancy"].values, float)
        if "center_of_buoyancy" in ds
        else np.full(3, np.nan)
    )

    def scalar(key, default):
        if key in ds.coords or key in ds.data_vars:
            return float(np.asarray(ds[key].values).ravel()[0])
        return float(ds.attrs.get(key, default))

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
        recommended_cutoff=(
            float(ds.attrs["recommended_cutoff"]) if "recommended_cutoff" in ds.attrs else None
        ),
        attrs={k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items()},
    )
