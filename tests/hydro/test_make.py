"""``floatover hydro make``: a database of a hull mesh, on a coarse box barge.

The box is 40 m x 12 m with a 6 m draft, 124 quad panels below the waterline (248 as the
triangles of an STL), solved at four frequencies: a few seconds a solve.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

cpt = pytest.importorskip("capytaine")
meshio = pytest.importorskip("meshio")

from floatover_fmu.hydro import make  # noqa: E402
from floatover_fmu.hydro.database import read_capytaine  # noqa: E402
from floatover_fmu.hydro.multidof import read_multidof  # noqa: E402
from orchestrator.cli import main  # noqa: E402

L, B, T = 40.0, 12.0, 6.0
OMEGA = (0.3, 0.6, 0.9, 1.2)
RHO, G = 1025.0, 9.81


def _quad_box():
    # the box spans z = -6 to +2 m: the waterline is a line of nodes
    return cpt.mesh_parallelepiped(size=(L, B, 8.0), resolution=(10, 4, 4), center=(0, 0, -2))


def _triangles(mesh):
    faces = np.asarray(mesh.faces)
    return np.vstack([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]])


@pytest.fixture(scope="module")
def box_stl(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hull")
    box = _quad_box()
    path = folder / "box.stl"
    meshio.write(path, meshio.Mesh(box.vertices, [("triangle", _triangles(box))]))
    return path


@pytest.fixture(scope="module")
def box_3dof(box_stl):
    out = box_stl.with_name("box_3dof.nc")
    options = make.MakeOptions(
        dofs="heave_roll_pitch", headings=(180.0, 135.0), omega=OMEGA, rho=RHO, g=G
    )
    summary = make.make_database(box_stl, out, options, progress=False)
    return out, summary


def _triangle_body(path, lid_z, dofs):
    """The STL's hull as capytaine sees it, built here without floatover's reader."""
    raw = meshio.read(path)
    mesh = cpt.Mesh(raw.points, raw.cells_dict["triangle"])
    dofs = cpt.rigid_body_dofs(only=list(dofs), rotation_center=(0, 0, 0))
    hull = mesh.immersed_part()
    body = cpt.FloatingBody(
        mesh=hull, lid_mesh=mesh.generate_lid(z=lid_z), dofs=dofs, center_of_mass=(0, 0, 0)
    )
    return body, cpt.FloatingBody(mesh=hull, dofs=dofs, center_of_mass=(0, 0, 0))


def test_database_is_capytaines_solution_on_the_mesh(box_3dof, box_stl):
    """The database holds capytaine's own solution of the whole test matrix (solved here
    at once, not frequency by frequency) to round-off, in every DOF and heading."""
    import xarray as xr

    out, summary = box_3dof
    assert summary["solved"] == len(OMEGA) + 1 and summary["resumed"] == 0
    dofs = ("Heave", "Roll", "Pitch")
    body, bare = _triangle_body(box_stl, -0.05 * T, dofs)
    solver = cpt.BEMSolver(method="direct")
    coords = {"radiating_dof": list(dofs), "water_depth": [np.inf], "rho": [RHO], "g": [G]}
    direct = solver.fill_dataset(
        xr.Dataset(
            coords={**coords, "omega": list(OMEGA), "wave_direction": np.radians([180, 135])}
        ),
        body,
        hydrostatics=False,
    )
    inf = solver.fill_dataset(
        xr.Dataset(coords={**coords, "omega": [np.inf]}), bare, hydrostatics=False
    )
    db = read_multidof(out)
    ref_a = direct["added_mass"].transpose("omega", "influenced_dof", "radiating_dof").values
    ref_b = direct["radiation_damping"].transpose("omega", "influenced_dof", "radiating_dof").values
    ref_x = direct["excitation_force"].transpose("omega", "wave_direction", "influenced_dof")
    scale = np.abs(ref_a).max()
    assert np.abs(db.added_mass - ref_a).max() <= 1e-10 * scale
    assert np.abs(db.radiation_damping - ref_b).max() <= 1e-10 * np.abs(ref_b).max()
    assert np.allclose(db.headings, [135.0, 180.0])
    x = ref_x.sel(wave_direction=np.radians(db.headings)).values
    assert np.abs(db.excitation_force - x).max() <= 1e-10 * np.abs(x).max()
    a_inf = inf["added_mass"].sel(omega=np.inf).transpose("influenced_dof", "radiating_dof")
    assert np.abs(db.added_mass_inf - a_inf.values).max() <= 1e-10 * scale


def test_hydrostatics_of_the_box(box_3dof):
    """A box's displaced volume, centre of buoyancy and heave stiffness are exact on any
    panelling of its faces: V = L B T, z_B = -T/2, K33 = rho g L B (to round-off)."""
    out, summary = box_3dof
    db = read_multidof(out)
    assert summary["disp_volume"] == pytest.approx(L * B * T, rel=1e-12)
    assert db.disp_volume == pytest.approx(L * B * T, rel=1e-12)
    assert np.allclose(db.center_of_buoyancy, [0, 0, -T / 2], atol=1e-9)
    assert db.hydrostatic_stiffness[0, 0] == pytest.approx(RHO * G * L * B, rel=1e-12)
    # the heave reader takes the same file: its heave entries, the first heading
    heave = read_capytaine(out)
    assert heave.hydrostatic_stiffness == pytest.approx(RHO * G * L * B, rel=1e-12)
    assert np.array_equal(heave.added_mass, db.added_mass[:, 0, 0])


def test_provenance(box_3dof, box_stl):
    import hashlib
    import json

    db = read_multidof(box_3dof[0])
    attrs = db.attrs
    assert attrs["mesh_sha256"] == hashlib.sha256(box_stl.read_bytes()).hexdigest()
    assert attrs["capytaine_version"] == cpt.__version__
    options = json.loads(attrs["options"])
    assert options["dofs"] == "heave_roll_pitch" and options["omega"] == list(OMEGA)
    assert options["rho"] == RHO and options["water_depth"] == "inf"
    # a wavelength of six panels (twice capytaine's mean face radius), at most the grid's top
    wet = cpt.load_mesh(str(box_stl)).immersed_part()
    cutoff = math.sqrt(G * 2 * math.pi / (6 * 2 * wet.faces_radiuses.mean()))
    assert cutoff > OMEGA[-1]  # 1.48 rad/s on these 4 m panels: the grid's top is taken
    assert attrs["recommended_cutoff"] == OMEGA[-1]
    fine = make.MakeOptions(omega=(0.5, 1.0, 1.5, 2.0))
    summary = make.HullSummary(1, 1.0, (0.0, 0.0, 0.0), 1.0, 2 * wet.faces_radiuses.mean())
    assert make.default_cutoff(fine, summary) == pytest.approx(cutoff, rel=1e-12)
    assert not box_stl.with_name("box_3dof.nc.parts").exists()  # removed once written


def _heave_rao(db, m):
    """|X| / |K - w^2 (m + A) - i w B| of a freely floating body [m/m]."""
    x = db.excitation_force
    return np.abs(x) / np.abs(
        db.hydrostatic_stiffness
        - db.omega**2 * (m + db.added_mass)
        - 1j * db.omega * db.radiation_damping
    )


def test_heave_rao_agrees_with_make_databases_on_the_same_mesh(tmp_path):
    """The box's quads written as a Gmsh file and read through meshio, against the same
    quads built in code and solved as make_databases solves the shipped bodies: the heave
    RAO within 2 % (the issue's bound; the same panels give round-off, measured 1e-12)."""
    box = _quad_box()
    msh = tmp_path / "box.msh"
    meshio.write(
        msh, meshio.Mesh(box.vertices, [("quad", np.asarray(box.faces))]), file_format="gmsh"
    )
    out = tmp_path / "box.nc"
    options = make.MakeOptions(omega=OMEGA, lid_z=-0.3)
    make.make_database(msh, out, options, progress=False)
    quad = _quad_box().immersed_part()
    dofs = cpt.rigid_body_dofs(only=["Heave"])
    body = cpt.FloatingBody(
        mesh=quad, lid_mesh=quad.generate_lid(z=-0.3), dofs=dofs, center_of_mass=(0, 0, 0)
    )
    bare = cpt.FloatingBody(mesh=quad, dofs=dofs, center_of_mass=(0, 0, 0))
    ds = make.solve(body, bare, options)
    ref = tmp_path / "quad.nc"
    ds["hydrostatic_stiffness"] = RHO * G * L * B
    cpt.export_dataset(str(ref), ds, format="netcdf")
    mine, theirs = read_capytaine(out), read_capytaine(ref)
    mass = RHO * L * B * T
    rao_mine, rao_ref = _heave_rao(mine, mass), _heave_rao(theirs, mass)
    assert np.max(np.abs(rao_mine / rao_ref - 1)) < 0.02


def test_half_mesh_with_its_symmetry_plane(tmp_path):
    """The half y >= 0 of the hull (quads, as a Gmsh file) with the plane xOz declared
    gives the whole hull's coefficients: the same panels, mirrored, to the solver's
    round-off (1e-8 relative; capytaine's triangles differ between its symmetric and full
    solves by 1e-4, so the check is on quads)."""
    box = _quad_box()
    faces = np.asarray(box.faces)
    keep = box.vertices[faces].mean(axis=1)[:, 1] > 0
    half, whole = tmp_path / "half.msh", tmp_path / "whole.msh"
    for path, f in ((half, faces[keep]), (whole, faces)):
        meshio.write(path, meshio.Mesh(box.vertices, [("quad", f)]), file_format="gmsh")
    options = make.MakeOptions(omega=OMEGA, lid=False)
    with pytest.raises(make.MeshError, match=r"open edge.*declare its symmetry \(xOz\)"):
        make.make_database(half, tmp_path / "half.nc", options, progress=False)
    sym = make.MakeOptions(omega=OMEGA, lid=False, symmetry="xOz")
    make.make_database(half, tmp_path / "half.nc", sym, progress=False)
    make.make_database(whole, tmp_path / "whole.nc", options, progress=False)
    a, b = read_capytaine(tmp_path / "half.nc"), read_capytaine(tmp_path / "whole.nc")
    assert np.allclose(a.added_mass, b.added_mass, rtol=1e-8)
    assert np.allclose(a.radiation_damping, b.radiation_damping, rtol=1e-8)
    assert np.allclose(a.excitation_force, b.excitation_force, rtol=1e-8)
    assert a.hydrostatic_stiffness == pytest.approx(b.hydrostatic_stiffness, rel=1e-12)


def test_an_interrupted_run_goes_on(box_stl, tmp_path, monkeypatch):
    """Ctrl-C after two frequencies keeps them; the next run solves only the others and
    writes the same database as an uninterrupted run; other options solve everything."""
    options = make.MakeOptions(omega=OMEGA)
    whole = tmp_path / "whole.nc"
    make.make_database(box_stl, whole, options, progress=False)
    calls = []
    real = make.solve_frequency

    def counted(*args, **kwargs):
        calls.append(args[2])
        if len(calls) == 3 and interrupt:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(make, "solve_frequency", counted)
    out = tmp_path / "db.nc"
    interrupt = True
    with pytest.raises(KeyboardInterrupt):
        make.make_database(box_stl, out, options, progress=False)
    parts = tmp_path / "db.nc.parts"
    assert sorted(p.name for p in parts.glob("omega_*.nc")) == ["omega_0.nc", "omega_1.nc"]
    assert not out.exists()
    interrupt, calls[:] = False, []
    summary = make.make_database(box_stl, out, options, progress=False)
    assert calls == [OMEGA[2], OMEGA[3], math.inf]
    assert summary["resumed"] == 2 and summary["solved"] == 3
    a, b = read_capytaine(out), read_capytaine(whole)
    for name in ("added_mass", "radiation_damping", "excitation_force"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # parts of other options are never reused
    interrupt, calls[:] = True, []
    with pytest.raises(KeyboardInterrupt):
        make.make_database(box_stl, out, options, progress=False)
    interrupt, calls[:] = False, []
    make.make_database(box_stl, out, make.MakeOptions(omega=OMEGA, rho=1000.0), progress=False)
    assert len(calls) == len(OMEGA) + 1


@pytest.mark.parametrize(
    "defect, expected",
    [
        ("inward", r"normals point into the hull \(displaced volume -2880 m\^3"),
        ("dry", r"no panel below the waterline z = 0 \(the mesh spans z = 4 to 12 m\)"),
        ("hole", r"3 open edge\(s\) below the waterline"),
        ("garbage", r"cannot be read as a mesh"),
    ],
)
def test_a_bad_mesh_is_one_line(defect, expected, box_stl, tmp_path, capsys):
    import re

    raw = meshio.read(box_stl)
    points, tri = raw.points, raw.cells_dict["triangle"]
    path = tmp_path / f"{defect}.stl"
    if defect == "inward":
        meshio.write(path, meshio.Mesh(points, [("triangle", tri[:, ::-1])]))
    elif defect == "dry":
        meshio.write(path, meshio.Mesh(points + [0, 0, 10], [("triangle", tri)]))
    elif defect == "hole":
        deep = np.flatnonzero(points[tri].mean(axis=1)[:, 2] < -3)[0]
        meshio.write(path, meshio.Mesh(points, [("triangle", np.delete(tri, deep, axis=0))]))
    else:
        path.write_text("solid hull\n facet normal nonsense\n")
    rc = main(
        ["hydro", "make", str(path), "--out", str(tmp_path / "db.nc"), "--omega", "0.3:1.2:0.3"]
    )
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert len(err.splitlines()) == 1 and err.startswith(f"floatover: error: {path}: ")
    assert re.search(expected, err), err
    assert not (tmp_path / "db.nc").exists()


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--omega", "1:0.5:0.1"], "--omega: expected finite START <= STOP and STEP > 0"),
        (["--omega", "0.1,0.2"], "omega: 2 frequencies; expected at least 4"),
        (["--headings", "180,nan"], "--headings: expected finite angles"),
        (["--rotation-center", "0,0"], "--rotation-center: expected 3 finite x,y,z"),
        (["--water-depth", "-5"], "--water-depth: expected a finite number > 0"),
    ],
)
def test_bad_options_are_one_line(args, expected, box_stl, tmp_path, capsys):
    try:
        rc = main(["hydro", "make", str(box_stl), "--out", str(tmp_path / "db.nc"), *args])
    except SystemExit as exc:  # a usage error, from argparse
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc in (1, 2) and len(err.splitlines()) == 1
    assert expected in err, err


def test_a_lid_mesh_above_the_waterline_is_one_line(box_stl, tmp_path, capsys):
    """The hull's own mesh given as its lid reaches z = +2 m: refused before any solve."""
    rc = main(
        ["hydro", "make", str(box_stl), "--out", str(tmp_path / "db.nc"), "--omega",
         "0.3:1.2:0.3", "--lid-mesh", str(box_stl)]
    )  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1
    assert f"{box_stl}: 384 lid panels at z = -6 to 2 m; expected panels between" in err, err
    assert not (tmp_path / "db.nc").exists()


HULLS = Path(__file__).resolve().parents[2] / "examples" / "hulls"


@pytest.mark.slow
def test_hydro_make_reproduces_the_shipped_hemisphere(tmp_path):
    """The shipped hemisphere's panels as files (a quarter of the hull and of the lid,
    ``examples/hulls/make_hemisphere.py``) with their two symmetry planes: ``hydro make``
    solves what ``make_databases`` solves with axial symmetry, so the database is the
    shipped one to round-off: 1e-12 of each coefficient's largest value (measured 6e-16; the
    two symmetric solvers differ in the order of their sums, the file holds the mesh to 16
    digits). About 3 minutes."""
    out = tmp_path / "hemisphere.nc"
    rc = main(
        ["hydro", "make", str(HULLS / "hemisphere.msh"), "--symmetry", "xOz,yOz",
         "--lid-mesh", str(HULLS / "hemisphere_lid.msh"), "--omega", "0.02:5.02:0.1",
         "--out", str(out), "--json"]
    )  # fmt: skip
    assert rc == 0
    got = read_capytaine(out)
    ref = read_capytaine(Path(make.__file__).resolve().parents[1] / "data" / "hemisphere.nc")
    # the grid parsed from the command line is np.arange's to round-off (2e-16)
    np.testing.assert_allclose(got.omega, ref.omega, rtol=1e-15)
    for name in ("added_mass", "radiation_damping", "excitation_force"):
        a, b = np.asarray(getattr(got, name)), np.asarray(getattr(ref, name))
        assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max(), name
    assert abs(got.added_mass_inf / ref.added_mass_inf - 1) < 1e-12
    assert abs(got.hydrostatic_stiffness / ref.hydrostatic_stiffness - 1) < 1e-12


def test_two_symmetry_planes_and_no_matrices_kept(tmp_path):
    """The quarter x >= 0, y >= 0 of the box with the planes xOz and yOz declared gives the
    whole box's coefficients (1e-8 relative, as one plane does above), and no frequency's
    influence matrices outlive it: capytaine 3.0 caches the expanded matrices of a mesh with
    two planes per frequency (0.55 GB each on the hemisphere), which the solve releases."""
    from capytaine.tools.block_circulant_matrices import NestedBlockCirculantMatrix

    box = _quad_box()
    faces = np.asarray(box.faces)
    centres = box.vertices[faces].mean(axis=1)
    keep = (centres[:, 0] > 0) & (centres[:, 1] > 0)
    quarter, whole = tmp_path / "quarter.msh", tmp_path / "whole.msh"
    for path, f in ((quarter, faces[keep]), (whole, faces)):
        meshio.write(path, meshio.Mesh(box.vertices, [("quad", f)]), file_format="gmsh")
    sym = make.MakeOptions(omega=OMEGA, lid=False, symmetry="xOz,yOz")
    make.make_database(quarter, tmp_path / "quarter.nc", sym, progress=False)
    assert NestedBlockCirculantMatrix.to_BlockCirculantMatrix.cache_info().currsize == 0
    make.make_database(whole, tmp_path / "whole.nc", make.MakeOptions(omega=OMEGA, lid=False))
    a, b = read_capytaine(tmp_path / "quarter.nc"), read_capytaine(tmp_path / "whole.nc")
    assert np.allclose(a.added_mass, b.added_mass, rtol=1e-8)
    assert np.allclose(a.radiation_damping, b.radiation_damping, rtol=1e-8)
    assert np.allclose(a.excitation_force, b.excitation_force, rtol=1e-8)
