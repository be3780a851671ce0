"""Heave hydrodynamic databases: capytaine NetCDF datasets read and validated.

The data model is :class:`HydroDatabase`: the heave entries of a capytaine
dataset (``added_mass``, ``radiation_damping``, ``excitation_force`` over
``omega``), the infinite-frequency added mass and the hydrostatics, with the
file it came from, and every coefficient with capytaine's dimensions
(:attr:`HydroDatabase.coefficients`). Shipped databases are reached by name
(:data:`SHIPPED`); :func:`floatover_fmu.hydro.load.load_database` reads any source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from floatover_fmu.errors import DatabaseError, ExcitationError, ParameterError

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
SHIPPED = {"hemisphere": DATA_DIR / "hemisphere.nc", "barge": DATA_DIR / "barge.nc"}
DOF = "Heave"


@dataclass(frozen=True)
class HydroDatabase:
    """Heave frequency-domain coefficients of one floating body.

    Attributes
    ----------
    omega : ndarray
        Finite angular frequencies, strictly increasing [rad/s].
    added_mass : ndarray
        A(omega) [kg].
    radiation_damping : ndarray
        B(omega) [N s/m].
    excitation_force : ndarray or None
        Complex heave excitation force per unit wave amplitude [N/m], or None
        when the source holds no excitation.
    added_mass_inf : float or None
        A(inf) [kg]; None when the source does not give it (see
        :func:`floatover_fmu.hydro.irf.estimate_added_mass_inf`).
    hydrostatic_stiffness : float or None
        K33 [N/m].
    rho, g : float
        Water density [kg/m^3] and gravity [m/s^2].
    name : str
        Body name.
    source : str
        Where the data came from (a path), for messages and provenance.
    recommended_cutoff : float or None
        Frequency above which the data should be replaced by an asymptotic tail
        [rad/s], when the source recommends one.
    """

    omega: np.ndarray
    added_mass: np.ndarray
    radiation_damping: np.ndarray
    excitation_force: np.ndarray | None = None
    added_mass_inf: float | None = None
    hydrostatic_stiffness: float | None = None
    rho: float = 1025.0
    g: float = 9.81
    name: str = "body"
    source: str = "<memory>"
    recommended_cutoff: float | None = None
    attrs: dict = field(default_factory=dict)
    dataset: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        validate_arrays(
            self.omega, self.added_mass, self.radiation_damping, self.excitation_force, self.source
        )
        check_constants(self, self.source)
        for label, value in (
            ("added_mass_inf", self.added_mass_inf),
            ("hydrostatic_stiffness", self.hydrostatic_stiffness),
        ):
            if value is not None:
                check_magnitude(label, np.asarray(value, float), 0, self.source)

    @property
    def coefficients(self):
        """The coefficients with capytaine's dimensions and names, as an xarray Dataset:
        ``added_mass`` and ``radiation_damping`` over ``(omega, radiating_dof,
        influenced_dof)``, ``excitation_force`` (complex) over ``(omega, wave_direction,
        influenced_dof)``, finite frequencies only: every DOF and heading the source holds
        (the attributes above are the heave entries the models use today)."""
        if self.dataset is not None:
            return self.dataset
        if Path(self.source).suffix == ".nc" and Path(self.source).is_file():
            return read_capytaine(self.source).dataset  # a database read from the fit cache
        return coefficient_dataset(
            self.omega, self.added_mass, self.radiation_damping, self.excitation_force
        )

    def check_damping(self, cutoff: float) -> None:
        """DatabaseError if B < 0 anywhere up to ``cutoff`` [rad/s]."""
        bad = negative_damping(self.omega, self.radiation_damping, cutoff)
        if bad.size:
            i = int(np.flatnonzero(self.omega == bad[0])[0])
            raise DatabaseError(
                f"{self.source}: variable 'radiation_damping' must be >= 0 up to the cut-off "
                f"{cutoff:g} rad/s, got {self.radiation_damping[i]:g} N s/m at "
                f"omega={bad[0]:g} rad/s (lower the cut-off or refine the BEM mesh)"
            )

    @property
    def default_cutoff(self) -> float:
        """Cut-off frequency for eq. (5) [rad/s]: the recommended one, else the last."""
        if self.recommended_cutoff is not None:
            return min(float(self.recommended_cutoff), float(self.omega[-1]))
        return float(self.omega[-1])

    def with_added_mass_inf(self, value: float) -> HydroDatabase:
        """A copy with A(inf) replaced by ``value`` [kg]."""
        from dataclasses import replace

        if not np.isfinite(value) or value < 0:
            raise DatabaseError(f"added_mass_inf={value!r} must be a finite value >= 0 kg")
        return replace(self, added_mass_inf=float(value))


def coefficient_dataset(omega, added_mass, damping, excitation, *, dof=DOF, heading=np.pi):
    """Heave arrays over omega as a Dataset with capytaine's dimensions (one DOF, one
    wave direction [rad])."""
    import xarray as xr

    coords = {"omega": np.asarray(omega, float), "radiating_dof": [dof], "influenced_dof": [dof]}
    data = {
        name: (
            ("omega", "radiating_dof", "influenced_dof"),
            np.asarray(values, float)[:, None, None],
        )
        for name, values in (("added_mass", added_mass), ("radiation_damping", damping))
    }
    if excitation is not None:
        coords["wave_direction"] = [float(heading)]
        data["excitation_force"] = (
            ("omega", "wave_direction", "influenced_dof"),
            np.asarray(excitation, complex)[:, None, None],
        )
    return xr.Dataset(data, coords=coords)


#: the largest magnitude a coefficient may have [SI], by the number of rotational DOFs among
#: its two indices (kg, kg m, kg m^2 and the like): a thousand times the largest ships'
#: (a VLCC displaces 5e8 kg); past it a file is wrong (a unit or a factor slipped), and a
#: fit and a solver on it would not end
COEFFICIENT_LIMIT = (1e13, 1e16, 1e19)
#: the water's density [kg/m^3] and gravity [m/s^2] a database may state
RHO_RANGE = (500.0, 2000.0)
G_RANGE = (1.0, 30.0)


def check_magnitude(label, arr, rotations, source) -> None:
    """DatabaseError when a coefficient is not finite or is beyond
    :data:`COEFFICIENT_LIMIT` (``rotations``: 0, 1 or 2 rotational indices, or an array of
    them broadcast against ``arr``'s last two axes)."""
    arr = np.abs(np.asarray(arr))
    if not np.all(np.isfinite(arr)):
        raise DatabaseError(f"{source}: variable '{label}' is not finite everywhere")
    limit = np.asarray(COEFFICIENT_LIMIT)[np.asarray(rotations, int)]
    over = arr > limit
    if np.any(over):
        worst = float(np.max(np.where(over, arr, 0.0)))
        raise DatabaseError(
            f"{source}: variable '{label}' reaches {worst:.3g} (SI), beyond the "
            f"{float(np.max(np.where(over, limit, 0))):.0e} a floating body can have "
            "(a unit or a factor is wrong)"
        )


def check_constants(db, source) -> None:
    """DatabaseError when rho, g or the recommended cut-off is not a plausible number."""
    for label, value, (low, high), unit in (
        ("rho", db.rho, RHO_RANGE, "kg/m^3"),
        ("g", db.g, G_RANGE, "m/s^2"),
    ):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
            raise DatabaseError(f"{source}: {label}={value!r}: expected {low:g} to {high:g} {unit}")
    cut = db.recommended_cutoff
    if cut is not None and not (isinstance(cut, (int, float)) and math.isfinite(cut) and cut > 0):
        raise DatabaseError(
            f"{source}: attribute recommended_cutoff={cut!r}: expected a frequency > 0 rad/s"
        )


def number_attribute(ds, key, default, source):
    """A number of a dataset (coordinate, variable or attribute ``key``), ``default`` when
    absent; DatabaseError naming it when it is not a number."""
    if key in ds.coords or key in ds.data_vars:
        raw = np.asarray(ds[key].values).ravel()
        raw = raw[0] if raw.size else None
    else:
        raw = ds.attrs.get(key, default)
    if raw is None:
        return None
    try:
        return float(raw)
    except (TypeError, ValueError):
        raise DatabaseError(f"{source}: {key}={raw!r} is not a number") from None


def validate_arrays(omega, added_mass, damping, excitation, source):
    """Check shapes, finiteness, magnitudes and monotone frequencies; raise DatabaseError."""
    omega = np.asarray(omega)
    if omega.ndim != 1 or omega.size < 4:
        raise DatabaseError(
            f"{source}: variable 'omega' must be 1-D with at least 4 finite "
            f"frequencies, got shape {omega.shape}"
        )
    if not np.all(np.isfinite(omega)) or omega[0] < 0:
        raise DatabaseError(f"{source}: variable 'omega' must be finite and >= 0 rad/s")
    steps = np.diff(omega)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise DatabaseError(
            f"{source}: variable 'omega' must be strictly increasing, but "
            f"omega[{i + 1}]={omega[i + 1]:g} follows omega[{i}]={omega[i]:g}"
        )
    for label, arr in (
        ("added_mass", added_mass),
        ("radiation_damping", damping),
        ("excitation_force", excitation),
    ):
        if arr is None:
            continue
        arr = np.asarray(arr)
        if arr.shape != omega.shape:
            raise DatabaseError(
                f"{source}: variable '{label}' has shape {arr.shape}, "
                f"expected {omega.shape} (one value per omega)"
            )
        if not np.all(np.isfinite(arr)):
            i = int(np.argmax(~np.isfinite(arr)))
            raise DatabaseError(
                f"{source}: variable '{label}' is not finite at omega={omega[i]:g} rad/s"
            )
        check_magnitude(label, arr, 0, source)


def negative_damping(omega, damping, below=np.inf):
    """Frequencies [rad/s] up to ``below`` where B < 0 (beyond round-off of the peak).

    Unconverged BEM results often go negative at high frequency; that is allowed in a
    database as long as it lies above the cut-off of eq. (5), where the fitted tail
    replaces the data.
    """
    omega, damping = np.asarray(omega), np.asarray(damping)
    bad = (damping < -1e-9 * np.max(np.abs(damping))) & (omega <= below)
    return omega[bad]


def resolve(name_or_path: str | Path) -> Path:
    """Path of a shipped database name or of a file; DatabaseError if it does not exist."""
    key = str(name_or_path)
    path = SHIPPED.get(key, Path(key))
    if not path.exists():
        raise DatabaseError(
            f"{path}: no such hydrodynamic database (expected a file, or one of "
            f"the shipped names {sorted(SHIPPED)})"
        )
    return regular_file(path)


def regular_file(path: Path) -> Path:
    """``path`` when it is a regular file; DatabaseError for a folder, a device, a FIFO or a
    socket (reading ``/dev/zero`` would fill the memory, a FIFO would wait for ever)."""
    if not path.is_file():
        raise DatabaseError(f"{path}: is not a regular file (expected a hydrodynamic database)")
    return path


def _heave(da, source, name):
    """Select the heave entry of a capytaine DataArray, keeping the omega dimension."""
    for dim in ("radiating_dof", "influenced_dof"):
        if dim in da.dims:
            if DOF not in da[dim].values:
                raise DatabaseError(
                    f"{source}: variable '{name}' has no '{DOF}' entry along "
                    f"'{dim}' (found {list(map(str, da[dim].values))})"
                )
            da = da.sel({dim: DOF})
    if "wave_direction" in da.dims:
        da = da.isel(wave_direction=0)
    extra = [d for d in da.dims if d != "omega" and da.sizes[d] > 1]
    if extra:
        raise DatabaseError(
            f"{source}: variable '{name}' has unexpected dimensions {extra}; "
            "expected a single body, depth, rho and g"
        )
    # one frequency stays an array (validate_arrays then names the count)
    return da.squeeze([d for d in da.dims if d != "omega" and da.sizes[d] == 1], drop=True)


def open_capytaine(path: Path):
    """A capytaine NetCDF dataset, loaded, with complex values split along a ``complex``
    dimension (capytaine's ``export_dataset``) joined again; DatabaseError naming the file
    when it does not read."""
    import xarray as xr

    try:
        ds = xr.open_dataset(path)
        ds.load()
        ds.close()
    except (OSError, ValueError) as exc:
        raise DatabaseError(f"{path}: cannot be read as NetCDF ({exc})") from None
    if "complex" in ds.dims:
        for var in list(ds.data_vars):
            if "complex" in ds[var].dims:
                ds[var] = ds[var].sel(complex="re") + 1j * ds[var].sel(complex="im")
        ds = ds.drop_dims("complex")
    return ds


def read_capytaine(path: str | Path) -> HydroDatabase:
    """Read the heave data of a capytaine dataset written to NetCDF.

    Complex values split along a ``complex`` dimension (capytaine's
    ``export_dataset``) are joined again. An ``omega = inf`` entry of
    ``added_mass`` becomes A(inf); ``omega = 0`` entries are dropped.
    """
    path = Path(path)
    ds = open_capytaine(path)
    for var in ("omega",):
        if var not in ds.coords and var not in ds.variables:
            raise DatabaseError(
                f"{path}: has no coordinate 'omega' (angular frequency [rad/s]);"
                " expected a capytaine dataset"
            )
    for var in ("added_mass", "radiation_damping"):
        if var not in ds.data_vars:
            raise DatabaseError(
                f"{path}: has no variable '{var}'; expected a capytaine dataset "
                "with 'added_mass' and 'radiation_damping' over 'omega'"
            )
    omega_all = np.asarray(ds["omega"].values, dtype=float)
    if np.any(np.diff(omega_all) <= 0):
        i = int(np.argmax(np.diff(omega_all) <= 0))
        raise DatabaseError(
            f"{path}: variable 'omega' must be strictly increasing, but "
            f"omega[{i + 1}]={omega_all[i + 1]:g} follows "
            f"omega[{i}]={omega_all[i]:g}"
        )
    added = np.asarray(_heave(ds["added_mass"], path, "added_mass").values, dtype=float)
    damping = np.asarray(
        _heave(ds["radiation_damping"], path, "radiation_damping").values, dtype=float
    )
    excitation = None
    if "excitation_force" in ds.data_vars:
        excitation = np.asarray(_heave(ds["excitation_force"], path, "excitation_force").values)
    a_inf = None
    inf = np.isinf(omega_all)
    if inf.any() and np.isfinite(added[inf][0]):
        a_inf = float(added[inf][0])
    keep = np.isfinite(omega_all) & (omega_all > 0)
    units = ds["omega"].attrs.get("units")
    if units not in (None, "rad/s"):
        raise DatabaseError(f"{path}: variable 'omega' has units {units!r}, expected 'rad/s'")
    stiffness = None
    if "hydrostatic_stiffness" in ds.data_vars:
        k = np.asarray(ds["hydrostatic_stiffness"].values, dtype=float).ravel()
        if k.size == 1:
            stiffness = float(k[0])
        else:  # a dof x dof matrix
            k = np.asarray(_heave(ds["hydrostatic_stiffness"], path, "hydrostatic_stiffness"))
            if k.size != 1:
                raise DatabaseError(
                    f"{path}: variable 'hydrostatic_stiffness' has dimensions "
                    f"{ds['hydrostatic_stiffness'].dims}; expected one value or a DOF x DOF "
                    "matrix (no omega)"
                )
            stiffness = float(k.ravel()[0])

    def scalar(key, default):
        return number_attribute(ds, key, default, path)

    return HydroDatabase(
        omega=omega_all[keep],
        added_mass=added[keep],
        radiation_damping=damping[keep],
        excitation_force=None if excitation is None else excitation[keep],
        added_mass_inf=a_inf,
        hydrostatic_stiffness=stiffness,
        rho=scalar("rho", 1025.0),
        g=scalar("g", 9.81),
        name=str(ds.attrs.get("body_name", path.stem)),
        source=str(path),
        recommended_cutoff=number_attribute(ds, "recommended_cutoff", None, path),
        attrs={k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items()},
        dataset=_finite(ds, keep),
    )


def _finite(ds, keep):
    """The coefficient variables at the kept (finite, > 0) frequencies, with their dims."""
    names = [v for v in ("added_mass", "radiation_damping", "excitation_force") if v in ds]
    return ds[names].isel(omega=np.flatnonzero(keep))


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
    #: the hull is symmetric about y = 0 (the plane xOz): a heading beta not held is read as
    #: 360 - beta with the antisymmetric DOFs' (sway, roll, yaw) forces negated
    symmetric_y: bool = False
    #: the hull's outline at the waterline (N, 2) [m], counter-clockwise, or None
    waterline: np.ndarray | None = None

    def __post_init__(self):
        omega = np.asarray(self.omega)
        if omega.ndim != 1 or omega.size < 4 or not np.all(np.isfinite(omega)):
            raise DatabaseError(
                f"{self.source}: variable 'omega' must be 1-D with at least 4 finite "
                f"frequencies, got {omega.size}"
            )
        check_constants(self, self.source)
        rot = np.array([d in ("Roll", "Pitch", "Yaw") for d in self.dofs], int)
        pair = rot[:, None] + rot[None, :]
        for label, arr, rotations in (
            ("added_mass", self.added_mass, pair),
            ("radiation_damping", self.radiation_damping, pair),
            ("added_mass", self.added_mass_inf, pair),
            ("hydrostatic_stiffness", self.hydrostatic_stiffness, pair),
            ("excitation_force", self.excitation_force, rot),
        ):
            if arr is not None:
                check_magnitude(label, arr, rotations, self.source)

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

    def _find(self, heading):
        diff = np.abs((self.headings - float(heading) + 180.0) % 360.0 - 180.0)
        i = int(np.argmin(diff)) if diff.size else -1
        return i if i >= 0 and diff[i] <= 1e-6 else None

    def held_headings(self) -> np.ndarray:
        """Every heading [deg, 0 to 360] the excitation is known at: the database's, and
        their mirror images 360 - beta for a hull symmetric about y = 0."""
        held = np.mod(self.headings, 360.0)
        if self.symmetric_y:
            held = np.concatenate([held, np.mod(360.0 - held, 360.0)])
        return np.unique(np.round(held, 9))

    def heading_source(self, heading) -> tuple:
        """``(index, signs)``: the database heading whose excitation is that of ``heading``
        [deg] and the sign of each DOF's force (all +1 for a heading held; a hull symmetric
        about y = 0 reads beta as 360 - beta with sway, roll and yaw negated).
        ParameterError for the column ``wave_heading`` naming the nearest two held
        headings otherwise."""
        i = self._find(heading)
        if i is not None:
            return i, np.ones(self.n_dofs)
        if self.symmetric_y:
            i = self._find(360.0 - float(heading))
            if i is not None:
                anti = {"Sway", "Roll", "Yaw"}
                return i, np.array([-1.0 if d in anti else 1.0 for d in self.dofs])
        held = self.held_headings()
        gap = np.abs((held - float(heading) + 180.0) % 360.0 - 180.0)
        near = sorted(held[np.argsort(gap, kind="stable")[:2]].tolist())
        mirror = " and their mirror images about y = 0" if self.symmetric_y else ""
        raise ParameterError.of(
            "wave_heading",
            f"{float(heading):g} deg: {Path(self.source).name} holds the excitation at "
            f"{', '.join(f'{h:g}' for h in self.headings)} deg{mirror} only (the nearest: "
            f"{' and '.join(f'{h:g}' for h in near)} deg)",
        )

    def heading_index(self, heading) -> int:
        """The index of the database heading ``heading`` [deg] is read at
        (:meth:`heading_source`); ParameterError naming the headings it holds."""
        return self.heading_source(heading)[0]

    def excitation_at(self, heading) -> np.ndarray:
        """The database's excitation (W, n) at ``heading`` [deg], mirrored where the hull's
        symmetry gives it (:meth:`heading_source`)."""
        i, signs = self.heading_source(heading)
        return self.excitation_force[:, i, :] * signs

    def excitation(self, omega, heading) -> np.ndarray:
        """X_i(omega) per unit amplitude at ``heading`` [deg], (len(omega), n) complex,
        interpolated between the database's frequencies with the travel phase removed
        (:func:`floatover_fmu.hydro.interpolation.interpolate`; never extrapolated)."""
        from floatover_fmu.hydro.interpolation import interpolate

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
        return interpolate(self.omega, self.excitation_at(heading), omega, self.g)

    def added_mass_at(self, omega) -> np.ndarray:
        """A(omega) (n, n) interpolated linearly [SI]."""
        return np.stack(
            [
                [np.interp(omega, self.omega, self.added_mass[:, i, j]) for j in range(self.n_dofs)]
                for i in range(self.n_dofs)
            ]
        )
