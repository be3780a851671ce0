"""Regenerate the shipped hydrodynamic databases with capytaine.

Run from anywhere with capytaine installed (``pip install floatover[bem]``)::

    python -m floatover_fmu.data.make_databases --out floatover_fmu/data  # all four
    python -m floatover_fmu.data.make_databases hemisphere                # one, here

The solutions come from :func:`floatover_fmu.hydro.make.solve`, the solver of
``floatover hydro make`` (a database of a user's hull mesh); this script holds the meshes
of the shipped bodies.

Each database is a capytaine dataset written with
``capytaine.export_dataset(..., format="netcdf")`` so that complex values are
split along a ``complex`` dimension. It holds ``added_mass``,
``radiation_damping`` and ``excitation_force`` (with its Froude-Krylov and
diffraction parts) over ``omega`` [rad/s], the infinite-frequency added mass as
the ``omega = inf`` entry of ``added_mass``, and the hydrostatics
(``hydrostatic_stiffness`` [N/m], ``disp_volume`` [m^3], ``rho``, ``g``).
``barge.nc`` and ``hemisphere.nc`` are heave only, in head seas. ``barge_3dof.nc`` holds heave,
roll and pitch about the origin on the waterline (3x3 coefficients with their couplings), the
excitation at headings 90 to 180 deg every 15 deg, the 3x3 buoyancy stiffness (the centre of
mass put at the origin, so gravity terms are left to the mass distribution) and the centre of
buoyancy. ``barge_6dof.nc`` is the same hull in all six DOFs (6x6 coefficients) at headings
0 to 180 deg every 15 deg.

Meshing choices (see the project's design notes):

* the direct BEM method with an irregular-frequency lid;
* hemisphere, radius 2 m: 3200 hull panels and a lid at z = 0, axial symmetry; agrees with
  Hulme (1982) to ~0.2 % on added mass and ~1 % on damping; about 15 s;
* barge, 198 m long, 51.2 m wide at the stern, 42.06 m at the bow, 7.2 m
  draft: a prism with ~2600 hull panels and a lid slightly below the free
  surface (z = -0.5 m: a lid at z = 0 with coarse panels inflates the
  high-frequency damping), reflection symmetry about y = 0; a few minutes on 2 cores. Damping is converged to
  ~1 % below 0.9 rad/s and degrades above ~1.5 rad/s, which is why the
  impulse response uses a fitted tail beyond the cut-off.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

RHO = 1025.0
G = 9.81


def _half_prism_mesh(length, width_stern, width_bow, draft, nx, ny, nz):
    """Half (y >= 0) of a closed wall-sided hull below z = 0 whose beam varies
    linearly with x, as a capytaine ``ReflectionSymmetricMesh`` about y = 0.

    The stern is at x = -length/2, the bow at +length/2. Panels are quads with
    outward normals; the symmetry halves the size of the BEM problem.
    """
    import capytaine as cpt

    xs = np.linspace(-length / 2, length / 2, nx + 1)
    half = 0.5 * (width_stern + (width_bow - width_stern) * (xs + length / 2) / length)
    eta = np.linspace(0.0, 1.0, ny + 1)
    zs = np.linspace(-draft, 0.0, nz + 1)
    vertices, faces = [], []

    def grid(points):  # points[i][j]: quads (i, j) -> (i + 1, j + 1)
        base = len(vertices)
        n_i, n_j = len(points), len(points[0])
        for row in points:
            vertices.extend(row)
        return [
            (
                base + i * n_j + j,
                base + (i + 1) * n_j + j,
                base + (i + 1) * n_j + j + 1,
                base + i * n_j + j + 1,
            )
            for i in range(n_i - 1)
            for j in range(n_j - 1)
        ]

    faces += grid(
        [[(x, h * e, -draft) for e in eta] for x, h in zip(xs, half, strict=False)]
    )  # bottom
    faces += grid(
        [[(x, h, z) for z in zs] for x, h in zip(xs, half, strict=False)]
    )  # side y = +half
    faces += grid([[(xs[0], half[0] * e, z) for e in eta] for z in zs])  # stern
    faces += grid([[(xs[-1], half[-1] * e, z) for e in eta] for z in zs])  # bow
    vertices, faces = np.array(vertices), np.array(faces)
    mesh = cpt.Mesh(vertices=vertices, faces=faces)
    # orient every normal out of the hull (the grids above are wound by hand)
    inward = (
        np.einsum("ij,ij->i", mesh.faces_centers - [0.0, 0.0, -draft / 2], mesh.faces_normals) < 0
    )
    faces[inward] = faces[inward][:, ::-1]
    return cpt.ReflectionSymmetricMesh(
        half=cpt.Mesh(vertices=vertices, faces=faces), plane="xOz", name="barge"
    )


def hemisphere_body():
    import capytaine as cpt

    sphere = cpt.mesh_sphere(radius=2.0, resolution=(80, 80), axial_symmetry=True)
    hull = sphere.immersed_part()  # 40 x 80 = 3200 panels
    lid = cpt.mesh_disk(radius=2.0, resolution=(20, 80), normal=(0, 0, 1), axial_symmetry=True)
    body = cpt.FloatingBody(
        mesh=hull,
        lid_mesh=lid,
        dofs=cpt.rigid_body_dofs(only=["Heave"]),
        center_of_mass=(0, 0, 0),
        name="hemisphere",
    )
    omega = np.arange(0.02, 5.02 + 1e-9, 0.1)
    return body, omega, 5.02


def barge_body():
    import capytaine as cpt

    hull = _half_prism_mesh(198.0, 51.2, 42.06, 7.2, nx=80, ny=10, nz=5)  # 2600 panels
    lid = hull.generate_lid(z=-0.5)
    body = cpt.FloatingBody(
        mesh=hull,
        lid_mesh=lid,
        dofs=cpt.rigid_body_dofs(only=["Heave"]),
        center_of_mass=(0, 0, -3.6),
        name="barge",
    )
    omega = np.arange(0.02, 2.47 + 1e-9, 0.05)
    return body, omega, 1.3


def barge_3dof_body():
    """The barge of ``barge_body`` in heave, roll and pitch about the origin on the waterline.

    The centre of mass is put at the rotation centre so that capytaine's rigid-body stiffness
    holds the buoyancy and waterplane terms only: the gravity terms -m g z_G belong to the
    mass distribution (barge, ballast, deck), which the scenario gives (see
    ``floatover_fmu.models.rigid``).
    """
    import capytaine as cpt

    hull = _half_prism_mesh(198.0, 51.2, 42.06, 7.2, nx=80, ny=10, nz=5)  # 2600 panels
    lid = hull.generate_lid(z=-0.5)
    body = cpt.FloatingBody(
        mesh=hull,
        lid_mesh=lid,
        dofs=cpt.rigid_body_dofs(only=list(DOFS_3), rotation_center=(0.0, 0.0, 0.0)),
        center_of_mass=(0.0, 0.0, 0.0),
        name="barge_3dof",
    )
    omega = np.arange(0.02, 2.47 + 1e-9, 0.05)
    return body, omega, 1.3


def barge_6dof_body():
    """The barge of ``barge_body`` in all six DOFs about the origin on the waterline.

    The same mesh, lid, frequencies and rotation centre as ``barge_3dof_body``; the centre of
    mass at the rotation centre for the same reason (gravity terms from the mass
    distribution). Headings 0 to 180 deg every 15 deg; the hull's symmetry about y = 0 gives
    180 to 360 deg (``floatover_fmu.models.rigid``).
    """
    import capytaine as cpt

    hull = _half_prism_mesh(198.0, 51.2, 42.06, 7.2, nx=80, ny=10, nz=5)  # 2600 panels
    lid = hull.generate_lid(z=-0.5)
    body = cpt.FloatingBody(
        mesh=hull,
        lid_mesh=lid,
        dofs=cpt.rigid_body_dofs(only=list(DOFS_6), rotation_center=(0.0, 0.0, 0.0)),
        center_of_mass=(0.0, 0.0, 0.0),
        name="barge_6dof",
    )
    omega = np.arange(0.02, 2.47 + 1e-9, 0.05)
    return body, omega, 1.3


#: the degrees of freedom of the three-DOF database, in order
DOFS_3 = ("Heave", "Roll", "Pitch")
#: the headings of the three-DOF database [deg]: beam to head seas every 15 deg
HEADINGS_3 = tuple(range(90, 181, 15))
#: the degrees of freedom of the six-DOF database, in capytaine's order
DOFS_6 = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")
#: the headings of the six-DOF database [deg]: following to head seas every 15 deg
HEADINGS_6 = tuple(range(0, 181, 15))

BODIES = {
    "hemisphere": hemisphere_body,
    "barge": barge_body,
    "barge_3dof": barge_3dof_body,
    "barge_6dof": barge_6dof_body,
}


def waterline(mesh) -> np.ndarray:
    """The hull's outline at the waterline (z = 0), (N, 2) [m], counter-clockwise: the convex
    hull in plan of the mesh's vertices on z = 0 (the shipped hulls are convex in plan)."""
    from scipy.spatial import ConvexHull

    full = mesh.merged() if hasattr(mesh, "merged") else mesh
    v = np.asarray(full.vertices, float)
    on = v[np.abs(v[:, 2]) < 1e-9, :2]
    return on[ConvexHull(on).vertices]


def compute(name: str, out_dir: Path) -> Path:
    """Solve the heave radiation and diffraction problems and write ``NAME.nc``."""
    import capytaine as cpt
    import xarray as xr
    from tqdm import tqdm

    from floatover_fmu.hydro.make import DOF_SETS, MakeOptions, solve

    body, omega, cutoff = BODIES[name]()
    dofs = list(body.dofs)
    options = MakeOptions(
        dofs=next(k for k, v in DOF_SETS.items() if list(v) == dofs),
        headings={1: (180.0,), 3: HEADINGS_3, 6: HEADINGS_6}[len(dofs)],
        omega=tuple(omega),
        rho=RHO,
        g=G,
    )
    t0 = time.perf_counter()
    # at omega = inf the free surface is phi = 0, where a lid's Green function vanishes; the
    # irregular frequencies are a finite-frequency effect, so the lid is not needed there
    no_lid = cpt.FloatingBody(mesh=body.mesh, dofs=body.dofs, center_of_mass=body.center_of_mass)
    with tqdm(total=len(omega) + 1, unit="frequency", desc=name) as bar:
        ds = solve(body, no_lid, options, progress=lambda k: bar.update(k - bar.n))
    hull_body = body.immersed_part()
    stiffness = hull_body.compute_hydrostatic_stiffness(rho=RHO, g=G)
    if len(dofs) == 1:
        ds["hydrostatic_stiffness"] = xr.DataArray(
            float(stiffness.values.ravel()[0]), attrs={"units": "N/m"}
        )
    else:
        ds["hydrostatic_stiffness"] = stiffness.assign_attrs(
            units="N/m, N/rad, N m/m, N m/rad",
            description="buoyancy and waterplane terms about the origin; gravity terms excluded",
        )
        ds["center_of_buoyancy"] = xr.DataArray(
            np.asarray(hull_body.center_of_buoyancy, dtype=float),
            dims=["xyz"],
            attrs={"units": "m"},
        )
    ds["disp_volume"] = xr.DataArray(float(hull_body.disp_volume), attrs={"units": "m^3"})
    if len(dofs) > 1:  # for the plan views and the fenders' check
        ds["waterline"] = xr.DataArray(
            waterline(body.mesh),
            dims=["waterline_point", "xy"],
            attrs={"units": "m", "description": "the hull's outline at z = 0, counter-clockwise"},
        )
    ds.attrs.update(
        {
            "body_name": name,
            "generator": "floatover_fmu.data.make_databases",
            "capytaine_version": cpt.__version__,
            "method": "direct, irregular-frequency lid",
            "hull_panels": int(body.mesh.nb_faces),
            "lid_panels": int(body.lid_mesh.nb_faces),
            "recommended_cutoff": cutoff,
            "wall_time_s": round(time.perf_counter() - t0, 1),
            **({"symmetry_planes": "xOz"} if name.startswith("barge") else {}),
        }
    )
    path = Path(out_dir) / f"{name}.nc"
    cpt.export_dataset(str(path), ds, format="netcdf")
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=list(BODIES), choices=list(BODIES))
    parser.add_argument(
        "--out", type=Path, default=Path.cwd(), help="folder to write NAME.nc in (default: here)"
    )
    args = parser.parse_args(argv)
    for name in args.names:
        path = compute(name, args.out)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
