"""A hydrodynamic database from a hull mesh, with capytaine's BEM solver (the ``bem`` extra).

:func:`make_database` reads a mesh (:func:`read_hull`: STL, Gmsh ``.msh`` and the other
meshio formats, WAMIT ``.gdf``, NEMOH ``.dat``/``.nemoh``; a half or quarter mesh with its
symmetry planes), checks it (:func:`check_hull`), solves the radiation and diffraction
problems one frequency at a time and writes a capytaine NetCDF dataset in the layout of the
shipped databases (``floatover_fmu/data``): ``added_mass``, ``radiation_damping`` and
``excitation_force`` over ``omega`` with A(inf) at ``omega = inf``, the buoyancy and
waterplane stiffness about the rotation centre (the gravity terms are left to the
scenario's masses, as :mod:`floatover_fmu.models.rigid` adds them), the displaced volume and
the centre of buoyancy, and its provenance (the mesh's sha256, capytaine's version, every
option).

Each frequency's solution is kept in ``OUT.parts/`` as it is solved, under a key of the mesh
and the options: a run that was interrupted goes on where it stopped, and parts made for
another mesh or other options are never reused. The folder is removed once the database
is written.

Choices (documented in docs/hydrodynamics.md):

* the direct BEM method with a lid on the inner free surface against irregular
  frequencies, at 5 % of the draft below the waterline by default (a lid at the waterline
  on coarse panels inflates the high-frequency damping); A(inf) is solved without it (at
  ``omega = inf`` the free-surface condition is phi = 0, where the irregular frequencies do
  not arise);
* the recommended cut-off of the radiation fit is the deep-water frequency whose
  wavelength is six panels (a BEM solution is trusted to about six panels per wavelength;
  a panel's size is twice capytaine's face radius, averaged over the wetted panels), or
  the top of the grid when that is lower. ``floatover hydro fit`` says when a fit up to it
  misses its targets; ``--cutoff`` sets it.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from floatover_fmu.errors import FloatoverError

#: the DOF sets a database can be made for, in capytaine's names
DOF_SETS = {
    "heave": ("Heave",),
    "heave_roll_pitch": ("Heave", "Roll", "Pitch"),
    "six": ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw"),
}
#: the symmetry planes a mesh may be declared with (capytaine's names)
SYMMETRIES = {"none": (), "xOz": ("xOz",), "yOz": ("yOz",), "xOz,yOz": ("xOz", "yOz")}
#: file suffixes read as NEMOH meshes (meshio would read ``.dat`` as another format)
_NEMOH = {".dat", ".nemoh"}
#: formats capytaine reads itself; the others go through meshio
_CAPYTAINE_FORMATS = {"gdf", "wamit", "nemoh", "mar", "pnl", "hst", "hydrostar", "hams"}
#: a change here invalidates every stored part
_PARTS_FORMAT = 1


class MeshError(FloatoverError, ValueError):
    """A hull mesh that cannot be read or that no BEM solution should be made on."""


@dataclass(frozen=True)
class MakeOptions:
    """What a database is made with.

    dofs : a key of :data:`DOF_SETS`;
    headings : wave directions [deg] (capytaine's ``wave_direction``: 180 = head seas on a
        bow at +x);
    omega : the frequencies [rad/s];
    water_depth : [m], ``inf`` for deep water;
    rho, g : water density [kg/m^3] and gravity [m/s^2];
    rotation_center : (x, y, z) [m] the rotations are about;
    lid_z : the lid's height [m] (None: 5 % of the draft below the waterline); ``lid``
        False for none; ``lid_mesh`` a mesh file of the lid's own panels instead (read with
        the hull's symmetry; its sha256 is recorded);
    symmetry : a key of :data:`SYMMETRIES`, or None for what the file says;
    mass, center_of_mass : the hull's mass properties [kg, m] when given (recorded; the mass
        is checked against the displacement); None: the displacement rho V and the centre of
        buoyancy's plan position;
    cutoff : the recommended cut-off of the radiation fit [rad/s] (None: from the panels).
    """

    dofs: str = "heave"
    headings: tuple = (180.0,)
    omega: tuple = tuple(np.round(np.arange(0.02, 2.47 + 1e-9, 0.05), 10))
    water_depth: float = math.inf
    rho: float = 1025.0
    g: float = 9.81
    rotation_center: tuple = (0.0, 0.0, 0.0)
    lid: bool = True
    lid_z: float | None = None
    lid_mesh: str | None = None
    symmetry: str | None = None
    mass: float | None = None
    center_of_mass: tuple | None = None
    cutoff: float | None = None
    file_format: str | None = field(default=None, compare=False)

    def __post_init__(self):
        if self.dofs not in DOF_SETS:
            raise MeshError(f"dofs={self.dofs!r}: expected one of {', '.join(DOF_SETS)}")
        if self.symmetry is not None and self.symmetry not in SYMMETRIES:
            raise MeshError(f"symmetry={self.symmetry!r}: expected one of {', '.join(SYMMETRIES)}")
        omega = np.asarray(self.omega, float)
        if omega.size < 4 or not np.all(np.isfinite(omega)) or np.any(omega <= 0):
            raise MeshError(
                f"omega: {omega.size} frequencies; expected at least 4, finite and > 0 rad/s"
            )
        if np.any(np.diff(omega) <= 0):
            raise MeshError("omega: expected strictly increasing frequencies [rad/s]")
        if not self.headings or not all(math.isfinite(h) for h in self.headings):
            raise MeshError(f"headings={self.headings!r}: expected finite angles [deg]")
        for name in ("rho", "g"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise MeshError(f"{name}={value!r}: expected a finite number > 0")
        if not (self.water_depth > 0):
            raise MeshError(f"water_depth={self.water_depth!r}: expected > 0 m or inf")
        if self.mass is not None and not (math.isfinite(self.mass) and self.mass > 0):
            raise MeshError(f"mass={self.mass!r}: expected a finite number > 0 [kg]")
        if self.lid_mesh is not None and (not self.lid or self.lid_z is not None):
            raise MeshError("lid_mesh: a lid mesh file excludes lid=False and lid_z")
        if self.cutoff is not None and not (math.isfinite(self.cutoff) and self.cutoff > 0):
            raise MeshError(f"cutoff={self.cutoff!r}: expected a finite number > 0 [rad/s]")

    def key(self) -> dict:
        """The options as JSON-ready values (what the database's provenance records)."""
        out = asdict(self)
        out.pop("file_format")
        out["headings"] = [float(h) for h in self.headings]
        out["omega"] = [float(w) for w in self.omega]
        out["water_depth"] = "inf" if math.isinf(self.water_depth) else float(self.water_depth)
        if self.lid_mesh is not None:  # the file's name; its content is in lid_mesh_sha256
            out["lid_mesh"] = Path(self.lid_mesh).name
        return out


def _capytaine():
    try:
        import capytaine
    except ImportError:
        raise FloatoverError(
            "making a database needs capytaine: pip install 'floatover[bem]'"
        ) from None
    return capytaine


def _meshio():
    try:
        import meshio
    except ImportError:
        raise MeshError(
            "reading this mesh format needs meshio: pip install 'floatover[bem]'"
        ) from None
    return meshio


def read_hull(path, *, file_format=None, symmetry=None):
    """The mesh in ``path`` as a capytaine mesh, with the symmetry planes of ``symmetry``
    (a key of :data:`SYMMETRIES`; None: as the file declares them, a GDF's ISX/ISY flags);
    MeshError naming the file when it cannot be read."""
    cpt = _capytaine()
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file")
    suffix = path.suffix.lower().lstrip(".")
    fmt = file_format or ("nemoh" if f".{suffix}" in _NEMOH else None)
    try:
        with warnings.catch_warnings():  # meshio tells binary from ASCII STL by an overflow
            warnings.simplefilter("ignore", RuntimeWarning)
            if (fmt or suffix) in _CAPYTAINE_FORMATS:
                mesh = cpt.load_mesh(str(path), file_format=fmt)
            else:  # meshio names its formats itself (capytaine passes "msh" for Gmsh)
                mesh = cpt.load_mesh(_meshio().read(str(path), file_format=fmt))
    except MeshError:
        raise
    except Exception as exc:  # the readers raise anything from ValueError to IndexError
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MeshError(f"{path}: cannot be read as a mesh ({detail})") from None
    if symmetry is not None:
        mesh = _unfold(mesh)
        for plane in SYMMETRIES[symmetry]:
            mesh = cpt.ReflectionSymmetricMesh(half=mesh, plane=plane)
    return mesh


def declared_planes(mesh) -> str:
    """The symmetry planes a capytaine mesh is declared with, as :data:`SYMMETRIES` spells
    them ("" for none)."""
    planes = []
    while hasattr(mesh, "half"):
        planes.append(str(getattr(mesh, "plane", "")))
        mesh = mesh.half
    return ",".join(p for p in ("xOz", "yOz") if p in planes)


def _unfold(mesh):
    """The mesh as the file holds it, its declared symmetries removed (the half itself)."""
    while hasattr(mesh, "half"):
        mesh = mesh.half
    return mesh


@dataclass(frozen=True)
class HullSummary:
    """What :func:`check_hull` measured: panels below the waterline, displaced volume
    [m^3], centre of buoyancy [m], draft [m] and the mean panel size [m] (twice the mean
    face radius)."""

    wetted_panels: int
    disp_volume: float
    center_of_buoyancy: tuple
    draft: float
    panel_size: float


def check_hull(mesh, path) -> HullSummary:
    """MeshError in one line for a mesh with no wetted surface, normals pointing into the
    hull, or holes below the waterline (a hull open at the waterline is normal, and so is a
    half or quarter mesh whose symmetry planes are declared); else what it measured."""
    full = mesh.merged()  # the whole hull of a mesh with symmetry planes
    wet = full.immersed_part()
    if wet.nb_faces == 0:
        z = full.vertices[:, 2]
        raise MeshError(
            f"{path}: no panel below the waterline z = 0 (the mesh spans z = {z.min():g} to "
            f"{z.max():g} m); expected a hull whose draft is below z = 0"
        )
    centres, normals, areas = wet.faces_centers, wet.faces_normals, wet.faces_areas
    volume = float(np.sum(centres[:, 2] * normals[:, 2] * areas))
    size = float(np.ptp(full.vertices, axis=0).max())
    if volume <= 1e-9 * size**3:
        raise MeshError(
            f"{path}: the normals point into the hull (displaced volume {volume:.6g} m^3 with "
            "them); expected outward normals (reverse the order of each panel's vertices)"
        )
    holes = _open_edges(wet.vertices, wet.faces, tol=1e-6 * size)
    if holes:
        (a, b), count = holes[0], len(holes)
        planes = _planes_of(holes, 1e-6 * size)
        hint = f"; a part of a symmetric hull? declare its symmetry ({planes})" if planes else ""
        raise MeshError(
            f"{path}: {count} open edge(s) below the waterline, the first from "
            f"({a[0]:g}, {a[1]:g}, {a[2]:g}) to ({b[0]:g}, {b[1]:g}, {b[2]:g}) m; expected a "
            f"hull closed below z = 0{hint}"
        )
    # the centre of buoyancy by the divergence theorem on the wetted surface closed by the
    # waterplane (where z = 0): int x dV = int x z n_z dS, int z dV = int z^2 / 2 n_z dS
    weight = centres[:, 2] * normals[:, 2] * areas
    cob = (
        np.array(
            [
                np.sum(centres[:, 0] * weight),
                np.sum(centres[:, 1] * weight),
                np.sum(centres[:, 2] * weight) / 2.0,
            ]
        )
        / volume
    )
    return HullSummary(
        wetted_panels=int(wet.nb_faces),
        disp_volume=volume,
        center_of_buoyancy=tuple(float(c) for c in cob),
        draft=float(-wet.vertices[:, 2].min()),
        panel_size=float(2.0 * np.mean(wet.faces_radiuses)),
    )


def _open_edges(vertices, faces, *, tol):
    """The edges used by one panel only and lying below the waterline (both ends deeper
    than ``tol``), as pairs of points; vertices closer than ``tol`` are one (an STL repeats
    each triangle's vertices)."""
    keys = np.round(np.asarray(vertices) / tol).astype(np.int64)
    _, ids = np.unique(keys, axis=0, return_inverse=True)
    ids = ids.ravel()
    counts = {}
    for face in np.asarray(faces):
        f = [int(ids[i]) for i in face]
        for a, b in zip(f, f[1:] + f[:1], strict=True):
            if a != b:  # a triangle stored as a quad repeats a vertex
                edge = (min(a, b), max(a, b))
                counts[edge] = counts.get(edge, 0) + 1
    point = {int(ids[i]): vertices[i] for i in range(len(ids))}
    return [
        (point[a], point[b])
        for (a, b), n in counts.items()
        if n == 1 and point[a][2] < -tol and point[b][2] < -tol
    ]


def _planes_of(edges, tol) -> str:
    """The symmetry declaration every open edge lies on (``xOz``: y = 0, ``yOz``: x = 0),
    or "" when some edge lies on neither."""
    on = {
        name: [abs(a[axis]) < tol and abs(b[axis]) < tol for a, b in edges]
        for name, axis in (("xOz", 1), ("yOz", 0))
    }
    if all(on["xOz"]):
        return "xOz"
    if all(on["yOz"]):
        return "yOz"
    if all(x or y for x, y in zip(on["xOz"], on["yOz"], strict=True)):
        return "xOz,yOz"
    return ""


def default_cutoff(options: MakeOptions, hull: HullSummary) -> float:
    """The fit's recommended cut-off [rad/s]: the deep-water frequency of a wavelength of
    six panels, at most the top of the grid."""
    if options.cutoff is not None:
        return float(options.cutoff)
    k = 2.0 * np.pi / (6.0 * hull.panel_size)
    return float(min(np.sqrt(options.g * k), options.omega[-1]))


def _sha256(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


class _Parts:
    """Per-frequency solutions in ``folder``, kept under ``key``: parts of another key are
    removed before any is written."""

    def __init__(self, folder: Path, key: str):
        self.folder, self.key = folder, key
        stamp = folder / "key.json"
        if folder.exists():
            try:
                same = json.loads(stamp.read_text())["key"] == key
            except (OSError, ValueError, KeyError, TypeError):
                same = False
            if not same:
                for p in folder.glob("*"):
                    p.unlink()
        folder.mkdir(parents=True, exist_ok=True)
        if not stamp.exists():
            stamp.write_text(json.dumps({"key": key}))

    def path(self, index) -> Path:
        return self.folder / f"omega_{index}.nc"

    def load(self, index):
        import xarray as xr

        path = self.path(index)
        if not path.exists():
            return None
        try:
            with xr.open_dataset(path) as ds:
                return _complex(ds.load())
        except (OSError, ValueError, RuntimeError):  # a part cut short: solved again
            path.unlink(missing_ok=True)
            return None

    def save(self, index, ds):
        import capytaine as cpt

        tmp = self.path(index).with_suffix(".tmp")
        cpt.export_dataset(str(tmp), ds, format="netcdf")
        os.replace(tmp, self.path(index))

    def remove(self):
        for p in self.folder.glob("*"):
            p.unlink()
        self.folder.rmdir()


def _complex(ds):
    """A dataset read back from capytaine's NetCDF export, its complex variables joined."""
    for name in list(ds.data_vars):
        if "complex" in ds[name].dims:
            ds[name] = ds[name].sel(complex="re") + 1j * ds[name].sel(complex="im")
    return ds.drop_vars("complex", errors="ignore")


def _read_lid(path, options: MakeOptions, hull: HullSummary):
    """The lid mesh in ``path`` with the hull's symmetry; MeshError naming the file when
    it is not a lid of this hull (a lid lies inside the hull, on or below the waterline)."""
    lid = read_hull(path, symmetry=options.symmetry)
    z = lid.merged().vertices[:, 2]
    if lid.nb_faces == 0 or z.max() > 1e-6 or z.min() < -hull.draft:
        raise MeshError(
            f"{path}: {lid.nb_faces} lid panels at z = {z.min() if z.size else 0:.4g} to "
            f"{z.max() if z.size else 0:.4g} m; expected panels between the keel "
            f"({-hull.draft:.4g} m) and the waterline (0 m)"
        )
    return lid


def bodies(mesh, options: MakeOptions, hull: HullSummary, lid=None):
    """``(body, body_without_lid)``: the capytaine bodies of the finite frequencies (with
    the lid: ``lid``, a mesh read from a file, or one generated at ``options.lid_z``) and of
    ``omega = inf``."""
    cpt = _capytaine()
    dofs = cpt.rigid_body_dofs(
        only=list(DOF_SETS[options.dofs]), rotation_center=tuple(options.rotation_center)
    )
    # the centre of mass at the rotation centre: the stiffness holds the buoyancy and
    # waterplane terms only (the scenario's masses add their gravity terms)
    com = tuple(options.rotation_center)
    hull_mesh = mesh.immersed_part()
    if lid is None and options.lid:
        z = -0.05 * hull.draft if options.lid_z is None else float(options.lid_z)
        lid = mesh.generate_lid(z=z)
    body = cpt.FloatingBody(mesh=hull_mesh, lid_mesh=lid, dofs=dofs, center_of_mass=com)
    bare = cpt.FloatingBody(mesh=hull_mesh, dofs=dofs, center_of_mass=com)
    return body, bare


def solve_frequency(solver, body, omega, options: MakeOptions):
    """capytaine's solution at one frequency [rad/s] (``inf`` for A(inf)): every radiating
    DOF and, at a finite frequency, every heading."""
    import xarray as xr

    coords = {
        "omega": [omega],
        "radiating_dof": list(body.dofs),
        "water_depth": [options.water_depth],
        "rho": [options.rho],
        "g": [options.g],
    }
    if np.isfinite(omega):
        coords["wave_direction"] = np.radians(np.asarray(options.headings, float))
    ds = solver.fill_dataset(
        xr.Dataset(coords=coords), body, hydrostatics=False, progress_bar=False
    )
    if not np.isfinite(omega):
        ds = ds[["added_mass", "radiation_damping"]]
    return ds


def _release_matrices():
    """Drop the influence matrices capytaine keeps past their frequency: in capytaine 3.0,
    ``NestedBlockCirculantMatrix.to_BlockCirculantMatrix`` (the matrices of a mesh with two
    symmetry planes) is an ``lru_cache`` holding every frequency's expanded S and K, about
    0.55 GB a frequency for the 4,800 panels of the hemisphere and its lid (measured: 51
    frequencies filled 24 GB). The solver keeps its own last matrices; nothing else reads
    these."""
    try:
        from capytaine.tools.block_circulant_matrices import NestedBlockCirculantMatrix
    except ImportError:  # another capytaine: nothing of this kind to release
        return
    clear = getattr(NestedBlockCirculantMatrix.to_BlockCirculantMatrix, "cache_clear", None)
    if clear is not None:
        clear()


def solve(body, bare, options: MakeOptions, *, parts=None, progress=None):
    """The database's coefficients as one capytaine dataset: the finite frequencies of
    ``options`` on ``body`` (each loaded from ``parts`` when it holds it, else solved and
    stored there) and A(inf) on ``bare`` (the body without its lid). ``progress`` is called
    with the number of frequencies done after each."""
    import xarray as xr

    cpt = _capytaine()
    solver = cpt.BEMSolver(method="direct")
    grid = [float(w) for w in options.omega] + [math.inf]
    done = []
    for index, omega in enumerate(grid):
        ds = parts.load(index) if parts is not None else None
        if ds is None:
            ds = solve_frequency(solver, bare if math.isinf(omega) else body, omega, options)
            _release_matrices()
            if parts is not None:
                parts.save(index, ds)
        done.append(ds)
        if progress is not None:
            progress(index + 1)
    finite = xr.concat(done[:-1], dim="omega", data_vars="all", coords="minimal", compat="override")
    return finite.combine_first(done[-1])


def make_database(mesh_path, out, options: MakeOptions = MakeOptions(), *, progress=True) -> dict:
    """Make the database of the hull in ``mesh_path`` and write it to ``out`` (NetCDF);
    returns a summary (what was solved and what was resumed)."""
    cpt = _capytaine()
    import xarray as xr

    import floatover_fmu

    mesh_path, out = Path(mesh_path), Path(out)
    mesh = read_hull(mesh_path, file_format=options.file_format, symmetry=options.symmetry)
    hull = check_hull(mesh, mesh_path)
    sha = _sha256(mesh_path)
    lid, lid_sha = None, None
    if options.lid_mesh is not None:
        lid = _read_lid(options.lid_mesh, options, hull)
        lid_sha = _sha256(options.lid_mesh)
    provenance = {
        "mesh_sha256": sha,
        "lid_mesh_sha256": lid_sha,
        "capytaine_version": cpt.__version__,
        "options": options.key(),
        "format": _PARTS_FORMAT,
    }
    key = hashlib.sha256(json.dumps(provenance, sort_keys=True).encode()).hexdigest()
    parts = _Parts(out.with_name(out.name + ".parts"), key)
    n = len(options.omega) + 1
    resumed = sum(1 for i in range(n) if parts.path(i).exists())
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, initial=0, unit="frequency", desc=f"{mesh_path.name} BEM")
    body, bare = bodies(mesh, options, hull, lid)
    try:
        ds = solve(
            body,
            bare,
            options,
            parts=parts,
            progress=None if bar is None else lambda k: bar.update(k - bar.n),
        )
    finally:
        if bar is not None:
            bar.close()
    dofs = list(DOF_SETS[options.dofs])
    stiffness = body.immersed_part().compute_hydrostatic_stiffness(rho=options.rho, g=options.g)
    if len(dofs) == 1:
        ds["hydrostatic_stiffness"] = xr.DataArray(
            float(stiffness.values.ravel()[0]), attrs={"units": "N/m"}
        )
    else:
        ds["hydrostatic_stiffness"] = stiffness.assign_attrs(
            description="buoyancy and waterplane terms about the rotation centre; gravity "
            "terms excluded"
        )
    ds["center_of_buoyancy"] = xr.DataArray(
        np.asarray(hull.center_of_buoyancy, float), dims=["xyz"], attrs={"units": "m"}
    )
    ds["disp_volume"] = xr.DataArray(hull.disp_volume, attrs={"units": "m^3"})
    displacement = options.rho * hull.disp_volume
    mass = displacement if options.mass is None else float(options.mass)
    com = options.center_of_mass
    if com is None:
        com = (hull.center_of_buoyancy[0], hull.center_of_buoyancy[1], options.rotation_center[2])
    cutoff = default_cutoff(options, hull)
    ds.attrs.clear()
    ds.attrs.update(
        {
            "body_name": mesh_path.stem,
            "generator": f"floatover {floatover_fmu.__version__} hydro make",
            "mesh_file": mesh_path.name,
            "mesh_sha256": sha,
            **({"lid_mesh_sha256": lid_sha} if lid_sha is not None else {}),
            "capytaine_version": cpt.__version__,
            "options": json.dumps(options.key(), sort_keys=True),
            "method": "direct" + (", irregular-frequency lid" if options.lid else ""),
            "hull_panels": int(hull.wetted_panels),
            "lid_panels": int(body.lid_mesh.nb_faces) if body.lid_mesh is not None else 0,
            "recommended_cutoff": cutoff,
            "mass": mass,
            "mass_source": "given" if options.mass is not None else "displacement rho V",
            "center_of_mass": json.dumps([float(c) for c in com]),
            # the hull's symmetry: a hull symmetric about y = 0 gives the headings 180 to 360
            # deg from 0 to 180 (floatover_fmu.hydro.database.MultiDofDatabase.heading_source)
            "symmetry_planes": declared_planes(mesh),
        }
    )
    tmp = out.with_name(out.name + ".tmp")
    cpt.export_dataset(str(tmp), ds, format="netcdf")
    os.replace(tmp, out)
    parts.remove()
    return {
        "database": str(out),
        "frequencies": n - 1,
        "solved": n - resumed,
        "resumed": resumed,
        "dofs": dofs,
        "headings": [float(h) for h in options.headings],
        "wetted_panels": hull.wetted_panels,
        "disp_volume": hull.disp_volume,
        "displacement": displacement,
        "mass": mass,
        "recommended_cutoff": cutoff,
    }
