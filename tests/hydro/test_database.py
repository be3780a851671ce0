"""The shipped databases against known physics, and the loader against bad files."""

import numpy as np
import pytest
import xarray as xr

from floatover_fmu.errors import DatabaseError
from floatover_fmu.hydro import fit_radiation, load_database
from floatover_fmu.hydro.database import SHIPPED
from floatover_fmu.hydro.wamit import read_wamit, write_wamit

# Hulme (1982), heaving hemisphere: ka -> (A / (rho V), B / (rho V omega))
HULME = {0.1: (0.8627, 0.1816), 0.5: (0.5861, 0.3391), 1.0: (0.4284, 0.2484), 2.0: (0.3884, 0.1031)}
RADIUS = 2.0


def test_hemisphere_against_hulme(hemisphere):
    """Added mass within 1 % and damping within 2 % of Hulme for ka <= 2 (the issue's
    acceptance; the BEM mesh of 3200 panels is converged to ~0.2 % / ~1 %). The
    coefficients are read at Hulme's ka by cubic interpolation in omega: the data step of
    0.1 rad/s makes the interpolation error < 0.05 %."""
    from scipy.interpolate import CubicSpline

    db = hemisphere
    rho_v = db.rho * 2.0 / 3.0 * np.pi * RADIUS**3
    a_spline = CubicSpline(db.omega, db.added_mass)
    b_spline = CubicSpline(db.omega, db.radiation_damping / db.omega)
    for ka, (a_ref, b_ref) in HULME.items():
        w = np.sqrt(ka * db.g / RADIUS)
        assert a_spline(w) / rho_v == pytest.approx(a_ref, rel=0.01), ka
        assert b_spline(w) / rho_v == pytest.approx(b_ref, rel=0.02), ka
    # A(inf) / (rho V) = 0.5 exactly for a hemisphere
    assert db.added_mass_inf / rho_v == pytest.approx(0.5, rel=0.01)
    # heave hydrostatic stiffness rho g pi a^2 (the waterplane is a 3200-panel polygon)
    assert db.hydrostatic_stiffness == pytest.approx(db.rho * db.g * np.pi * RADIUS**2, rel=2e-3)


def test_barge_database_physics(barge):
    """The barge prism: K33 = rho g Awp to the mesh's exactness (a wall-sided prism's
    waterplane is represented exactly by the panels), A(inf) ten times Table 1's printed
    1.95e7 kg (see the docs), damping vanishing at low frequency and positive where the mesh
    is converged (below 1.5 rad/s; above it the data dip negative, which is why the cut-off
    is 1.3 rad/s), and the long-wave limit of the excitation force."""
    waterplane = 198.0 * 0.5 * (51.2 + 42.06)
    assert barge.hydrostatic_stiffness == pytest.approx(1025 * 9.81 * waterplane, rel=1e-6)
    assert barge.hydrostatic_stiffness == pytest.approx(9.37e7, rel=0.02)  # Table 1
    assert 1.8e8 < barge.added_mass_inf < 2.1e8
    assert np.all(barge.radiation_damping[barge.omega < 1.5] > 0)
    assert barge.default_cutoff == 1.3
    assert barge.radiation_damping[0] < 1e-3 * barge.radiation_damping.max()
    assert barge.excitation_force is not None
    # long waves: excitation tends to the hydrostatic force K33 per metre of amplitude
    assert abs(barge.excitation_force[0]) == pytest.approx(barge.hydrostatic_stiffness, rel=0.01)


def test_missing_file_names_it(tmp_path):
    path = tmp_path / "nothing.nc"
    with pytest.raises(DatabaseError, match="nothing.nc: no such hydrodynamic database"):
        load_database(path)


@pytest.fixture
def hemisphere_dataset():
    return xr.open_dataset(SHIPPED["hemisphere"]).load()


def test_dataset_without_damping(tmp_path, hemisphere_dataset):
    path = tmp_path / "no_damping.nc"
    hemisphere_dataset.drop_vars("radiation_damping").to_netcdf(path)
    with pytest.raises(DatabaseError, match="no_damping.nc: has no variable 'radiation_damping'"):
        load_database(path)


def test_non_monotone_frequencies(tmp_path, hemisphere_dataset):
    ds = hemisphere_dataset
    omega = ds.omega.values.copy()
    omega[[3, 4]] = omega[[4, 3]]
    path = tmp_path / "shuffled.nc"
    ds.assign_coords(omega=omega).to_netcdf(path)
    with pytest.raises(
        DatabaseError,
        match=r"shuffled.nc: variable 'omega' must be strictly "
        r"increasing, but omega\[4\]=0.32 follows omega\[3\]=0.42",
    ):
        load_database(path)


def test_negative_damping_is_rejected_below_the_cutoff(tmp_path, hemisphere_dataset):
    ds = hemisphere_dataset.copy(deep=True)
    ds["radiation_damping"][10] = -ds["radiation_damping"][10]
    path = tmp_path / "negative.nc"
    ds.to_netcdf(path)
    db = load_database(path)  # allowed in the file: unconverged data above a cut-off is common
    with pytest.raises(
        DatabaseError,
        match=r"negative.nc: variable 'radiation_damping' must be "
        r">= 0 up to the cut-off 5.02 rad/s, got -[0-9.]+ "
        r"N s/m at omega=1.02 rad/s",
    ):
        fit_radiation(db)
    fit_radiation(db, cutoff=0.9)  # below the bad point it fits


def test_wamit_round_trip(tmp_path, hemisphere):
    """write_wamit then read_wamit gives back the data to WAMIT's printed precision
    (7 significant digits, so 1e-6 relative)."""
    p1, p3 = write_wamit(hemisphere, tmp_path / "hemi", ulen=2.0)
    back = read_wamit(p1, ulen=2.0)  # picks the .3 sibling up by itself
    assert back.added_mass_inf == pytest.approx(hemisphere.added_mass_inf, rel=1e-6)
    np.testing.assert_allclose(back.omega, hemisphere.omega, rtol=1e-6)
    np.testing.assert_allclose(back.added_mass, hemisphere.added_mass, rtol=1e-6)
    np.testing.assert_allclose(
        back.radiation_damping,
        hemisphere.radiation_damping,
        rtol=1e-6,
        atol=1e-6 * hemisphere.radiation_damping.max(),
    )
    np.testing.assert_allclose(
        back.excitation_force,
        hemisphere.excitation_force,
        rtol=1e-6,
        atol=1e-6 * abs(hemisphere.excitation_force).max(),
    )


def test_wamit_nondimensionalisation(tmp_path):
    """A hand-written .1 line with ULEN = 1: A = rho Abar, B = rho omega Bbar."""
    (tmp_path / "one.1").write_text(
        "0.0 3 3 2.0\n"
        + "".join(
            f"{2 * np.pi / w} 3 3 1.5 0.25\n{2 * np.pi / w} 1 1 9 9\n" for w in (0.5, 1.0, 2.0, 4.0)
        )
    )
    db = read_wamit(tmp_path / "one.1", rho=1000.0)
    assert db.added_mass_inf == 2000.0
    np.testing.assert_allclose(db.omega, [0.5, 1.0, 2.0, 4.0])
    np.testing.assert_allclose(db.added_mass, 1500.0)
    np.testing.assert_allclose(db.radiation_damping, 250.0 * db.omega)
    assert db.excitation_force is None


def test_wamit_truncated_line(tmp_path, hemisphere):
    p1, _ = write_wamit(hemisphere, tmp_path / "cut")
    lines = p1.read_text().splitlines()
    lines[5] = " ".join(lines[5].split()[:3])
    p1.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DatabaseError,
        match=r"cut.1: line 6: expected 5 fields \(PER I J Abar "
        r"Bbar\), got 3",
    ):
        load_database(p1)


def test_coefficients_keep_capytaines_dimensions(barge, tmp_path):
    """The loaded database keeps capytaine's dimensions and names (for more DOFs later);
    its heave entries are the arrays the models read. A WAMIT file gives the same layout."""
    ds = barge.coefficients
    assert set(ds["added_mass"].dims) == {"omega", "radiating_dof", "influenced_dof"}
    assert set(ds["excitation_force"].dims) == {"omega", "wave_direction", "influenced_dof"}
    heave = ds["added_mass"].sel(radiating_dof="Heave", influenced_dof="Heave").to_numpy()
    np.testing.assert_array_equal(heave, barge.added_mass)
    x = ds["excitation_force"].isel(wave_direction=0).sel(influenced_dof="Heave").to_numpy()
    np.testing.assert_array_equal(x, barge.excitation_force)
    path_1, _ = write_wamit(barge, tmp_path / "b")
    wamit = read_wamit(path_1).coefficients
    assert set(wamit["radiation_damping"].dims) == {"omega", "radiating_dof", "influenced_dof"}


def test_wamit_heave_roll_pitch_round_trip(tmp_path):
    """barge_3dof through WAMIT's .1/.3/.hst format (ULEN = 3 m: every dimensional factor of
    a rotational mode used) and back: the same coefficients, excitation at every heading and
    restoring, to the round-off of the 17 digits written and of the period's 2 pi / omega
    (1e-14 relative)."""
    from floatover_fmu.hydro.multidof import read_multidof
    from floatover_fmu.hydro.wamit import read_wamit_dofs, write_wamit_dofs

    db = read_multidof("barge_3dof")
    write_wamit_dofs(db, tmp_path / "barge", ulen=3.0)
    back = read_wamit_dofs(tmp_path / "barge.1", ulen=3.0)
    np.testing.assert_allclose(back.omega, db.omega, rtol=1e-14)
    scale = np.abs(db.added_mass).max()
    np.testing.assert_allclose(back.added_mass, db.added_mass, rtol=1e-14, atol=1e-15 * scale)
    np.testing.assert_allclose(
        back.radiation_damping, db.radiation_damping, rtol=1e-14, atol=1e-15 * scale
    )
    np.testing.assert_allclose(
        back.added_mass_inf, db.added_mass_inf, rtol=1e-14, atol=1e-15 * scale
    )
    x = np.abs(db.excitation_force).max()
    np.testing.assert_allclose(
        back.excitation_force, db.excitation_force, rtol=1e-14, atol=1e-15 * x
    )
    np.testing.assert_allclose(back.headings, db.headings)
    k = np.abs(db.hydrostatic_stiffness).max()
    np.testing.assert_allclose(back.hydrostatic_stiffness, db.hydrostatic_stiffness, atol=1e-15 * k)
    # a WAMIT database runs as the hydro of a scenario, through the same reader
    assert read_multidof(tmp_path / "barge.1").dofs == ("Heave", "Roll", "Pitch")
