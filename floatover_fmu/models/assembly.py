"""From inputs to model objects: the one place a scenario's numbers become a body, a wave,
a deck and a contact. The monolithic run (:mod:`floatover_fmu.models.reference`) and the
FMUs (:mod:`floatover_fmu.slaves`) both build their models here.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from floatover_fmu.models.excitation import WaveExcitation, excitation_per_unit_amplitude


@functools.lru_cache(maxsize=16)
def radiation(hydro, order=None, cutoff=None):
    """``(database, fit)`` of a hydro database and fit options: kept in this process, and
    fitted once per database content and options (:mod:`floatover_fmu.hydro.cache`)."""
    from floatover_fmu.hydro.cache import cached_fit

    return cached_fit(hydro, order, cutoff)


def hydrostatic_stiffness(db, k_hydrostatic=None) -> float:
    """K33 [N/m]: ``k_hydrostatic`` when given, else the database's; ParameterError for the
    column ``k_hydrostatic`` when neither is there (a WAMIT ``.1`` without its ``.hst``)."""
    if k_hydrostatic is not None:
        return float(k_hydrostatic)
    if db.hydrostatic_stiffness is None:
        from floatover_fmu.errors import ParameterError

        detail = (
            f"required: {db.source} holds no hydrostatic stiffness (a WAMIT .1 without its "
            ".hst sibling); give K33 [N/m]"
        )
        raise ParameterError(f"k_hydrostatic {detail}", column="k_hydrostatic", detail=detail)
    return float(db.hydrostatic_stiffness)


def heave_hull(db, fit, added_mass_inf=None, k_hydrostatic=None):
    """The hull in heave (a :class:`~floatover_fmu.models.rigid.Hull`): A33(inf) and K33
    from the fit and the database unless given, the radiation model of the fit, no
    viscous damping."""
    from floatover_fmu.models.rigid import Hull
    from floatover_fmu.models.systems import check_value

    a_inf = fit.report.A_inf if added_mass_inf is None else float(added_mass_inf)
    k33 = hydrostatic_stiffness(db, k_hydrostatic)
    check_value("added_mass_inf", a_inf, nonnegative=True)
    check_value("k_hydrostatic", k33, nonnegative=True)
    return Hull(("Heave",), np.array([[a_inf]]), np.array([[k33]]), fit.model, np.zeros((1, 1)))


def wave(db, *, omega, wave_height=0.0, wave_phase=0.0, force_amplitude=None, components=()):
    """The wave excitation: components on the database's body when given, else the paper's
    regular wave (``force_amplitude sin(omega t + wave_phase)``, with the force amplitude
    ``|X(omega)| H / 2`` unless given)."""
    if components:
        w, a, p = (np.array(c, float) for c in zip(*components, strict=True))
        return WaveExcitation.from_database(db, w, a, p)
    if force_amplitude is not None:
        return WaveExcitation.harmonic_force(float(force_amplitude), omega, wave_phase)
    if not wave_height:  # calm water (a free decay): no excitation to read
        return WaveExcitation.regular(0.0, omega, wave_phase, 0.0)
    magnitude, _ = excitation_per_unit_amplitude(db, omega)
    return WaveExcitation.regular(float(wave_height), omega, wave_phase, float(magnitude))


def headings(db) -> list:
    """The wave headings [deg] the database's excitation is read at (capytaine's
    ``wave_direction``; the first one of the file)."""
    ds = db.dataset
    if ds is not None and "wave_direction" in getattr(ds, "coords", {}):
        return [float(np.degrees(np.atleast_1d(ds["wave_direction"].values)[0]))]
    return [180.0]


def heading_problem(db, heading) -> str | None:
    """``"H deg: FILE holds the excitation at ... deg only"`` when the database lacks the
    heading [deg], else None."""
    known = headings(db)
    if any(abs((heading - h + 180.0) % 360.0 - 180.0) < 1e-6 for h in known):
        return None
    return (
        f"{heading:g} deg: {Path(db.source).name} holds the excitation at "
        f"{', '.join(f'{h:g}' for h in known)} deg only"
    )


def check_heading(db, heading):
    """SeaError for the column ``wave_heading`` when the database lacks ``heading`` [deg]."""
    from floatover_fmu.models.sea import SeaError

    problem = heading_problem(db, heading)
    if problem:
        raise SeaError.of("wave_heading", problem)


def _check_resolution(db, heading, omega, amplitude):
    """Warn when the heave excitation at ``omega`` is interpolated more than 1 % off
    (:func:`floatover_fmu.hydro.interpolation.check_resolution`); frequencies outside the
    database are left to the read, which refuses them."""
    from floatover_fmu.hydro.interpolation import check_resolution

    if db.excitation_force is None:
        return
    omega = np.asarray(omega, float)
    inside = (omega >= db.omega[0]) & (omega <= db.omega[-1])
    check_resolution(
        db.source,
        db.omega,
        np.asarray(db.excitation_force),
        omega[inside],
        db.g,
        heading=heading,
        amplitude=None if amplitude is None else np.asarray(amplitude, float)[inside],
    )


def scenario_wave(db, sc, omega):
    """The regular wave (or the components) of a scenario at ``omega`` [rad/s]; a wave
    read from the database takes the excitation of the scenario's heading, SeaError (for
    the column ``wave_heading``) naming the headings it holds when it lacks it."""
    if sc.force_amplitude is None and (sc.wave_height or sc.components):
        check_heading(db, sc.wave_heading)
        if sc.components:
            w, a = (np.array(c, float) for c in list(zip(*sc.components, strict=True))[:2])
        else:
            w, a = np.array([omega], float), None
        _check_resolution(db, sc.wave_heading, w, a)
    return wave(
        db,
        omega=omega,
        wave_height=sc.wave_height,
        wave_phase=sc.wave_phase,
        force_amplitude=sc.force_amplitude,
        components=sc.components,
    )


def sea_state(db, sc):
    """``(excitation, realisation)`` of a scenario's irregular sea on the database's body
    (:mod:`floatover_fmu.models.sea`)."""
    from floatover_fmu.models.sea import realisation

    check_heading(db, sc.wave_heading)
    real = realisation(sc, (float(db.omega[0]), float(db.omega[-1])))
    _check_resolution(db, sc.wave_heading, real.omega, real.amplitude)
    return WaveExcitation.from_database(db, real.omega, real.amplitude, real.phase), real
