"""A scenario's LMUs and DSUs at their positions: files, checks, the system and its record.

A scenario is *positioned* (``Scenario.positioned``) when it has ``dofs =
heave_roll_pitch`` or names a ``legs_file`` or a ``dsu_file``. Its system is built by
:mod:`floatover_fmu.models.rigid` with one contact per leg:

* ``legs_file``: a CSV with columns ``name, x, y, gap, k_lmu, b_lmu`` (m, m, m, N/m, N s/m),
  one row per LMU; without one, the four legs of ``defaults.LEGS``, each with a quarter of
  the scenario's ``k_lmu`` and ``b_lmu`` and the scenario's ``gap``;
* ``dsu_file``: a CSV with columns ``name, x, y, k_dsu, dsu_damping_ratio``; without one,
  the six DSUs of ``defaults.DSUS``, each with a sixth of the scenario's ``k_dsu`` and its
  ``dsu_damping_ratio``.

With ``dofs = heave`` roll and pitch are locked: the heave database and fit of the paper,
the legs' positions irrelevant, each leg its own switching surface. With
``heave_roll_pitch`` the hydrodynamics come from a several-DOF database (``barge_3dof``
for the shipped barge) and its fit by :func:`~floatover_fmu.hydro.identification.fit_radiation_matrix`.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pandas as pd

from floatover_fmu.errors import FloatoverError, ParameterError
from floatover_fmu.models import rigid
from floatover_fmu.models.defaults import (
    DSUS,
    FENDERS,
    HYDRO,
    HYDRO_3DOF,
    HYDRO_6DOF,
    LEG_HORIZONTAL,
    LEGS,
    MOORING_LINES,
    TABLE1,
)
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.parameters import BY_NAME
from floatover_fmu.models.rigid import DOF_SETS, Fender, Leg, MassBody, MooringLine, Support
from floatover_fmu.recording import frame

LEG_COLUMNS = ("name", "x", "y", "gap", "k_lmu", "b_lmu")
#: a legs file's optional columns, for six DOFs: the cone's height and its horizontal
#: stiffness per axis with the clearance (absent: 0)
LEG_HORIZONTAL_COLUMNS = ("z", "k_x", "k_y", "clearance_x", "clearance_y", "cone_slope")
DSU_COLUMNS = ("name", "x", "y", "k_dsu", "dsu_damping_ratio")
FENDER_COLUMNS = ("name", "x", "y", "z", "gap", "k_fender", "b_fender")
MOORING_COLUMNS = ("name", "x", "y", "z", "azimuth", "k", "pretension", "length")
#: the bounds of each file column: (minimum, strict, maximum), the scenario column's of the
#: parameter table (positions as the centres of gravity; a DSU's stiffness above 0)
_BOUNDS = {
    "x": (-500.0, False, 500.0),
    "y": (-500.0, False, 500.0),
    "z": (-100.0, False, 200.0),
    "k_x": (0.0, False, BY_NAME["k_lmu"].maximum),
    "k_y": (0.0, False, BY_NAME["k_lmu"].maximum),
    "clearance_x": (0.0, False, 10.0),
    "clearance_y": (0.0, False, 10.0),
    "cone_slope": (0.0, False, 100.0),
    "gap_fender": (0.0, False, 50.0),
    "k_fender": (0.0, True, 1e12),
    "b_fender": (0.0, False, 1e12),
    "azimuth": (-360.0, False, 360.0),
    "k": (0.0, False, 1e12),
    "pretension": (0.0, False, 1e10),
    "length": (0.0, True, 1e5),
    **{
        c: (BY_NAME[c].minimum, BY_NAME[c].strict, BY_NAME[c].maximum)
        for c in ("gap", "k_lmu", "b_lmu", "dsu_damping_ratio")
    },
    "k_dsu": (0.0, True, BY_NAME["k_dsu"].maximum),
}


class LayoutError(ParameterError):
    """A legs or DSU file, or the layout they make, is wrong (the message names the file,
    row, column and value); ``column`` is the scenario column it belongs to."""


def hydro_name(sc) -> str:
    """The several-DOF database of a heave-roll-pitch or six-DOF scenario: ``barge_3dof`` or
    ``barge_6dof`` for the shipped barge (``hydro`` empty or a shipped barge's), else
    ``hydro`` itself."""
    get = sc.get if isinstance(sc, dict) else lambda k: getattr(sc, k, None)
    hydro = get("hydro") or HYDRO
    if hydro in (HYDRO, HYDRO_3DOF, HYDRO_6DOF):
        return HYDRO_6DOF if get("dofs") == "six_dof" else HYDRO_3DOF
    return hydro


def read_table(path, columns, what, column=None, optional=(), bounds=None):
    """The rows of a legs, DSU, fender or mooring file as dicts, checked: the header (the
    ``columns``, and any of the ``optional`` ones), a name per row (unique) and finite
    numbers within bounds (``bounds`` renames a column's bounds entry). LayoutError naming
    file, row and column."""
    bounds = bounds or {}
    path = Path(path)
    if path.exists() and not path.is_file():
        raise LayoutError(f"{path}: is not a regular file (expected a {what} CSV file)", column)
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            lines = [r for r in csv.reader(f)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise LayoutError(f"{path}: cannot be read as a {what} file ({exc})", column) from None
    lines = [r for r in lines if any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not lines:
        raise LayoutError(
            f"{path}: empty; expected a {what} file with columns {', '.join(columns)}"
        )
    header = [c.strip() for c in lines[0]]
    missing = [c for c in columns if c not in header]
    unknown = [c for c in header if c not in columns and c not in optional]
    if missing or unknown:
        parts = []
        if missing:
            parts.append(f"missing column(s) {', '.join(missing)}")
        if unknown:
            parts.append(f"unknown column(s) {', '.join(unknown)}")
        also = f" (and optionally {', '.join(optional)})" if optional else ""
        raise LayoutError(
            f"{path}: {'; '.join(parts)}; expected the columns {', '.join(columns)}{also}"
        )
    if len(lines) < 2:
        raise LayoutError(f"{path}: no {what} rows after the header", column)
    rows, seen, problems = [], {}, []
    for number, cells in enumerate(lines[1:], start=2):
        if len(cells) != len(header):
            problems.append(f"row {number}: {len(cells)} cells, expected {len(header)}")
            continue
        record = dict(zip(header, (c.strip() for c in cells), strict=True))
        name = record["name"]
        if not name:
            problems.append(f"row {number}, column 'name': empty")
        elif name in seen:
            problems.append(f"row {number}, column 'name': {name!r} repeats row {seen[name]}")
        seen.setdefault(name, number)
        row = {"name": name}
        for col in (*columns[1:], *(c for c in optional if c in header)):
            raw = record[col]
            try:
                value = float(raw)
            except ValueError:
                problems.append(f"row {number}, column {col!r}: {raw!r} is not a number")
                continue
            low, strict, high = _BOUNDS[bounds.get(col, col)]
            if not math.isfinite(value):
                problems.append(f"row {number}, column {col!r}: {raw} must be finite")
            elif low is not None and (value <= low if strict else value < low):
                problems.append(
                    f"row {number}, column {col!r}: {raw} must be {'>' if strict else '>='} {low:g}"
                )
            elif high is not None and value > high:
                problems.append(f"row {number}, column {col!r}: {raw} must be <= {high:g}")
            row[col] = value
        rows.append(row)
    if problems:
        raise LayoutError(f"{path}: " + "; ".join(problems), column)
    return rows


#: the names of the paper's one LMU and one DSU, at the reference point
LUMPED_LEG, LUMPED_DSU = "LMU", "DSU"


def legs(sc) -> tuple:
    """The scenario's LMUs (:class:`~floatover_fmu.models.rigid.Leg`): the paper's one LMU
    at the reference point for a scenario that is not positioned."""
    if not sc.positioned:
        return (Leg(LUMPED_LEG, 0.0, 0.0, sc.gap, sc.k_lmu, sc.b_lmu),)
    six = sc.dofs == "six_dof"
    if sc.legs_file is None:
        scale = sc.k_lmu / TABLE1["k_lmu"] if TABLE1["k_lmu"] else 1.0
        # the cones' horizontal stiffness scales with k_lmu as the vertical one does
        horizontal = dict(LEG_HORIZONTAL) if six else {}
        for axis in ("k_x", "k_y") if six else ():
            horizontal[axis] *= scale
        return tuple(
            Leg(name, x, y, sc.gap, k * scale, sc.b_lmu / len(LEGS), **horizontal)
            for name, x, y, _, k, _ in LEGS
        )
    rows = read_table(
        sc.legs_file, LEG_COLUMNS, "legs", "legs_file", optional=LEG_HORIZONTAL_COLUMNS
    )
    return tuple(
        Leg(
            r["name"],
            r["x"],
            r["y"],
            r["gap"],
            r["k_lmu"],
            r["b_lmu"],
            **{c: r[c] for c in LEG_HORIZONTAL_COLUMNS if c in r},
        )
        for r in rows
    )


def fenders(sc) -> tuple:
    """The scenario's sway fenders (:class:`~floatover_fmu.models.rigid.Fender`): in six
    DOFs, its ``fenders_file`` or the four of ``defaults.FENDERS``; none otherwise."""
    if sc.dofs != "six_dof":
        return ()
    if sc.fenders_file is None:
        return tuple(Fender(*row) for row in FENDERS)
    rows = read_table(
        sc.fenders_file, FENDER_COLUMNS, "fenders", "fenders_file", bounds={"gap": "gap_fender"}
    )
    out = []
    for number, r in enumerate(rows, start=2):
        if r["y"] == 0:
            raise LayoutError(
                f"{sc.fenders_file}: row {number}, column 'y': 0 m; a fender lies on the hull's "
                "port (y > 0) or starboard (y < 0) side",
                "fenders_file",
            )
        out.append(Fender(*(r[c] for c in FENDER_COLUMNS)))
    return tuple(out)


def moorings(sc) -> tuple:
    """The scenario's mooring lines (:class:`~floatover_fmu.models.rigid.MooringLine`): in
    six DOFs, its ``mooring_file`` or the four of ``defaults.MOORING_LINES``."""
    if sc.dofs != "six_dof":
        return ()
    if sc.mooring_file is None:
        return tuple(MooringLine(*row) for row in MOORING_LINES)
    rows = read_table(sc.mooring_file, MOORING_COLUMNS, "mooring", "mooring_file")
    return tuple(MooringLine(*(r[c] for c in MOORING_COLUMNS)) for r in rows)


def _check_fenders(sc, items, db):
    """Each fender on the hull: inside or on its waterline outline, within 1 % of the beam
    (when the database holds the outline)."""
    outline = getattr(db, "waterline", None)
    if outline is None or not items:
        return
    from matplotlib.path import Path as Polygon

    beam = float(np.ptp(outline[:, 1]))
    polygon = Polygon(outline)
    source = sc.fenders_file or "the default fenders"
    for f in items:
        if not polygon.contains_point(
            (f.x, f.y), radius=0.01 * beam
        ) and not polygon.contains_point((f.x, f.y), radius=-0.01 * beam):
            xs = np.asarray(outline[:, 0])
            raise LayoutError(
                f"{source}: fender {f.name!r} at x={f.x:g}, y={f.y:g} m is outside the hull "
                f"(its waterline spans x = {xs.min():g} to {xs.max():g} m, beam {beam:g} m): a "
                "fender lies on the hull's side",
                "fenders_file",
            )


def supports(sc) -> tuple:
    """The scenario's DSUs (:class:`~floatover_fmu.models.rigid.Support`): the paper's one
    DSU at the reference point for a scenario that is not positioned."""
    if not sc.positioned:
        return (Support(LUMPED_DSU, 0.0, 0.0, sc.k_dsu, sc.dsu_damping_ratio),)
    if sc.dsu_file is None:
        return tuple(
            Support(name, x, y, sc.k_dsu / len(DSUS), sc.dsu_damping_ratio)
            for name, x, y, _, _ in DSUS
        )
    return tuple(
        Support(r["name"], r["x"], r["y"], r["k_dsu"], r["dsu_damping_ratio"])
        for r in read_table(sc.dsu_file, DSU_COLUMNS, "DSU", "dsu_file")
    )


def _check_plan(sc, items, what, column):
    half_l, half_w = sc.deck_length / 2, sc.deck_width / 2
    for item in items:
        if abs(item.x) > half_l or abs(item.y) > half_w:
            source = getattr(sc, column) or "the default layout"
            raise LayoutError(
                f"{source}: {what} {item.name!r} at x={item.x:g}, y={item.y:g} m is outside the "
                f"deck's plan (|x| <= deck_length/2 = {half_l:g} m, |y| <= deck_width/2 = "
                f"{half_w:g} m)",
                column,
            )


def _check_supports(sc, items, dofs):
    if sc.system != "two_body" or len(dofs) == 1:
        return
    rows = np.array([rigid.point_row(dofs, s.x, s.y) for s in items])
    source = sc.dsu_file or "the default layout"
    if len(items) < 3 or np.linalg.matrix_rank(rows, tol=1e-9 * np.abs(rows).max()) < 3:
        raise LayoutError(
            f"{source}: {len(items)} DSU(s){' on one line' if len(items) >= 3 else ''}; a deck "
            "with roll and pitch needs at least 3 DSUs not on one line",
            "dsu_file",
        )


def bodies(sc):
    """``(barge, deck)`` mass bodies of a scenario."""
    barge = MassBody(
        float(sc.m_barge),
        (sc.x_cog_barge, sc.y_cog_barge, sc.z_cog_barge),
        sc.r_roll_barge,
        sc.r_pitch_barge,
        r_yaw=sc.r_yaw_barge,
    )
    deck = MassBody(
        float(sc.m_deck),
        (sc.x_cog_deck, sc.y_cog_deck, sc.z_cog_deck),
        sc.r_roll_deck,
        sc.r_pitch_deck,
        r_yaw=sc.r_yaw_deck,
    )
    return barge, deck


def _dofs(sc):
    if sc.dofs not in DOF_SETS:
        raise LayoutError(f"{sc.dofs!r} is not one of {', '.join(DOF_SETS)}", "dofs")
    return DOF_SETS[sc.dofs]


def hull(sc):
    """``(Hull, database, fit, derived)``: heave alone from the heave database and its fit
    (the paper's), heave-roll-pitch from a several-DOF database and its matrix fit, with
    the viscous roll damping."""
    from floatover_fmu.models.assembly import heave_hull, radiation

    dofs = _dofs(sc)
    if dofs == ("Heave",):
        db, fit = radiation(sc.hydro, sc.ssm_order, sc.cutoff)
        h = heave_hull(db, fit, sc.added_mass_inf, sc.k_hydrostatic)
        a_inf, k33 = float(h.added_mass_inf[0, 0]), float(h.buoyancy[0, 0])
        return (
            h,
            db,
            fit,
            {"added_mass_inf": a_inf, "k_hydrostatic": k33, "ssm_order": fit.report.order},
        )
    from floatover_fmu.hydro.cache import cached_matrix_fit

    six = rigid.is_six(dofs)
    db, fit = cached_matrix_fit(hydro_name(sc), sc.ssm_order, sc.cutoff, dofs=dofs)
    a_inf = db.added_mass_inf.copy()
    buoyancy = db.hydrostatic_stiffness.copy()
    if sc.added_mass_inf is not None:
        a_inf[0, 0] = float(sc.added_mass_inf)
    if sc.k_hydrostatic is not None:
        buoyancy[0, 0] = float(sc.k_hydrostatic)
    # the roll mode of barge and deck together (the one-body system's body; the two-body
    # system's DSUs are stiff enough to move the deck with the barge in roll)
    whole = rigid.assembly(bodies(sc))
    mass = whole.mass_matrix(dofs)
    restoring = buoyancy + whole.gravity_stiffness(dofs, db.g)
    if six:  # surge, sway and yaw restored by the moorings alone
        restoring = restoring + rigid.mooring_terms(moorings(sc), dofs)[0]
        # roll as in heave-roll-pitch (surge and sway free there: the same damping value)
        hrp = [dofs.index(d) for d in DOF_SETS["heave_roll_pitch"]]
        roll_mass = whole.mass_matrix(DOF_SETS["heave_roll_pitch"])
        roll_restoring = restoring[np.ix_(hrp, hrp)]
    else:
        roll_mass, roll_restoring = mass, restoring
    r = dofs.index("Roll")

    def added(i):
        return lambda w: float(np.interp(w, db.omega, db.added_mass[:, i, i]))

    b44 = rigid.roll_damping(sc.roll_damping_ratio, roll_restoring[1, 1], roll_mass[1, 1], added(r))
    viscous = np.zeros((len(dofs), len(dofs)))
    viscous[r, r] = b44
    total = whole.mass
    derived = {
        "ssm_order": fit.report.order,
        "radiation_fit_worst_error": fit.report.worst,
        "roll_damping": b44,
        "gm_roll": restoring[r, r] / (total * db.g),
        "gm_pitch": restoring[2, 2] / (total * db.g),
    }
    for i, name in ((1, "roll"), (2, "pitch")):
        w = rigid.natural_frequency(restoring[i, i], mass[i, i], added(i), start=0.5)
        derived[f"{name}_natural_period"] = None if w is None else 2 * np.pi / w
    if six:
        # surge, sway and yaw: a fraction of critical of each moored mode (docs/six_dof.md)
        for name in ("surge", "sway", "yaw"):
            i = dofs.index(name.capitalize())
            ratio = getattr(sc, f"{name}_damping_ratio")
            viscous[i, i] = rigid.roll_damping(ratio, restoring[i, i], mass[i, i], added(i))
            w = rigid.natural_frequency(
                restoring[i, i], mass[i, i], added(i), start=np.sqrt(restoring[i, i] / mass[i, i])
            )
            derived[f"{name}_damping"] = float(viscous[i, i])
            derived[f"{name}_natural_period"] = None if w is None else 2 * np.pi / w
    return rigid.Hull(dofs, a_inf, buoyancy, fit.model, viscous), db, fit, derived


def _check_resolution(db, heading, omega, amplitude):
    """Warn when the excitation at ``omega`` is interpolated more than 1 % off, relative to
    each DOF's largest force over the database's headings
    (:func:`floatover_fmu.hydro.interpolation.check_resolution`)."""
    from floatover_fmu.hydro.interpolation import check_resolution

    check_resolution(
        db.source,
        db.omega,
        db.excitation_at(heading),
        omega,
        db.g,
        heading=heading,
        dofs=db.dofs,
        amplitude=amplitude,
        scale=np.abs(db.excitation_force).max(axis=(0, 1)),
    )


def excitation(sc, db, dofs, omega):
    """``(excitation, realisation or None)``. A regular wave keeps the paper's convention for
    heave (``|X3| H/2 sin(omega t + wave_phase)``), and roll and pitch their phases relative
    to heave; an irregular sea is realised as in the heave path, each component with its
    excitation at the scenario's heading."""
    from floatover_fmu.models.assembly import scenario_wave, sea_state

    if dofs == ("Heave",):  # both check the heading (the column wave_heading)
        if sc.irregular:
            return sea_state(db, sc)
        return scenario_wave(db, sc, omega), None
    db.heading_index(sc.wave_heading)  # ParameterError for the column wave_heading
    if sc.irregular:
        from floatover_fmu.models.sea import realisation

        real = realisation(sc, (float(db.omega[0]), float(db.omega[-1])))
        x = db.excitation(real.omega, sc.wave_heading)
        _check_resolution(db, sc.wave_heading, real.omega, real.amplitude)
        return WaveExcitation(real.omega, real.amplitude, real.phase, x), real
    if sc.force_amplitude is not None or sc.components:
        raise LayoutError(
            f"dofs={sc.dofs} takes a wave (wave_height, wave_period, wave_heading), "
            "not force_amplitude or components",
            "force_amplitude",
        )
    x = db.excitation([omega], sc.wave_heading)
    _check_resolution(db, sc.wave_heading, [omega], None)
    x = x * (1j * np.exp(-1j * np.angle(x[0, 0])))
    return WaveExcitation([omega], [sc.wave_height / 2.0], [sc.wave_phase], x), None


def check(sc):
    """Every check of :func:`build` that needs no radiation fit: the DOFs, the files, the
    plan, the DSUs, the heading and the wave's frequency range. LayoutError otherwise."""
    dofs = _dofs(sc)
    if sc.system not in ("one_body", "two_body"):
        raise LayoutError(
            f"dofs, legs_file and dsu_file are for one_body and two_body, not {sc.system}",
            "system",
        )
    for column in ("fenders_file", "mooring_file"):
        if getattr(sc, column) is not None and not rigid.is_six(dofs):
            raise LayoutError(f"for dofs=six_dof only, not dofs={sc.dofs}", column)
    _check_plan(sc, legs(sc), "leg", "legs_file")
    if sc.system == "two_body":
        the_supports = supports(sc)
        _check_plan(sc, the_supports, "DSU", "dsu_file")
        _check_supports(sc, the_supports, dofs)
    if dofs == ("Heave",):
        from floatover_fmu.hydro.load import load_database
        from floatover_fmu.models.assembly import heading_problem

        problem = heading_problem(load_database(sc.hydro), sc.wave_heading)
        if problem:
            raise LayoutError(
                f"{problem} (dofs=heave_roll_pitch reads barge_3dof's headings)", "wave_heading"
            )
        return
    from floatover_fmu.hydro.multidof import read_multidof

    try:
        db = read_multidof(hydro_name(sc), dofs=dofs)
    except FloatoverError as exc:
        raise LayoutError(str(exc), "hydro") from None
    if rigid.is_six(dofs):
        _check_fenders(sc, fenders(sc), db)
        # the free barge's restoring, that the moorings must complete (rigid.check_restoring)
        barge = rigid.assembly(bodies(sc)) if sc.system == "one_body" else bodies(sc)[0]
        restoring = (
            db.hydrostatic_stiffness
            + barge.gravity_stiffness(dofs, db.g)
            + rigid.mooring_terms(moorings(sc), dofs)[0]
        )
        rigid.check_restoring(restoring, dofs, "the barge")
    if sc.irregular:
        excitation(sc, db, dofs, 1.0)
        return
    if sc.wave_period is None:
        raise LayoutError("required for a regular wave", "wave_period")
    try:
        excitation(sc, db, dofs, 2 * np.pi / sc.wave_period)
    except ParameterError:
        raise
    except FloatoverError as exc:  # the excitation outside the database's frequencies
        raise LayoutError(str(exc), "wave_period") from None


def build(sc):
    """The system of a one-body, two-body or free-decay scenario (the paper's lumped systems
    and the positioned ones alike), its period [s] and derived quantities."""
    period = sc.period
    omega = 2 * np.pi / period
    dofs = _dofs(sc)
    lumped = not sc.positioned
    if sc.system == "free_decay" and lumped:
        the_hull, db, _fit, derived = hull(sc)
        derived.update(omega=omega, hydro=db.source, force_amplitude=0.0)
        calm = WaveExcitation.none()
        body = [MassBody(sc.body_mass)]
        return rigid.one_body(the_hull, body, [], calm, g=db.g, lumped=True), period, derived
    if sc.system not in ("one_body", "two_body"):
        raise LayoutError(
            f"dofs, legs_file and dsu_file are for one_body and two_body, not {sc.system}",
            "system",
        )
    the_legs = legs(sc)
    _check_plan(sc, the_legs, "leg", "legs_file")
    the_hull, db, _fit, derived = hull(sc)
    exc, real = excitation(sc, db, dofs, omega)
    derived.update(omega=omega, hydro=db.source, force_amplitude=exc.nominal_force())
    if real is not None:
        derived.update(
            realisation=real,
            lost_energy_fraction=real.lost_energy_fraction,
            n_components=exc.n_components,
            hs=real.hs,
        )
    g = db.g
    horizontal = {}
    if rigid.is_six(dofs):
        the_fenders = fenders(sc)
        _check_fenders(sc, the_fenders, db)
        horizontal = {"fenders": the_fenders, "moorings": moorings(sc)}
    if getattr(db, "waterline", None) is not None:  # for the plan view
        derived["waterline"] = np.asarray(db.waterline).tolist()
    if sc.system == "one_body":
        if dofs == ("Heave",):
            body = [MassBody(sc.body_mass)]
        else:
            body = list(bodies(sc))
        system = rigid.one_body(the_hull, body, the_legs, exc, g=g, lumped=lumped, **horizontal)
    else:
        the_supports = supports(sc)
        _check_plan(sc, the_supports, "DSU", "dsu_file")
        _check_supports(sc, the_supports, dofs)
        barge, deck = bodies(sc)
        if dofs == ("Heave",):
            barge, deck = MassBody(barge.mass), MassBody(deck.mass)
        system = rigid.two_body(
            the_hull,
            barge,
            deck,
            the_supports,
            the_legs,
            exc,
            k_mooring=sc.k_mooring or 0.0,
            c_mooring=sc.c_mooring or 0.0,
            g=g,
            lumped=lumped,
            **horizontal,
        )
        derived["b_dsu"] = float(system.layout.deck[1].sum())  # eq. (14), all DSUs together
    return system, period, derived


def record(system, traj, t_end, real=None):
    """``(series, events, tables)`` of a run: the states, each leg's force and penetration
    (``lmu_force_<name>``, ``penetration_<name>``), each DSU's force (``dsu_force_<name>``),
    the totals ``lmu_force`` and ``dsu_force``, and the events with their leg and exact
    peaks; ``tables`` lists the legs and DSUs with their positions. A lumped system (the
    paper's) has the totals only, and no tables."""
    from floatover_fmu.models.piecewise import contact_peaks

    lay = system.layout
    each = not lay.lumped
    x = traj.x
    # every column as an array first, then one frame (a column at a time costs more)
    data = {name: x[:, i] for i, name in enumerate(system.names)}
    if real is not None:
        data["eta"] = real.elevation(traj.t)
    n = len(lay.dofs)
    data["z_impact"] = x[:, lay.impact]
    data["v_impact"] = x[:, lay.impact + n]
    mode = traj.mode.astype(np.int64)
    closed_any = (mode & ((1 << len(lay.legs)) - 1)) != 0  # an LMU's vertical contact
    data["contact"] = closed_any
    total = np.zeros(len(traj.t))
    deepest = np.full(len(traj.t), -np.inf)
    for i, leg in enumerate(lay.legs):
        w, rate = lay.leg_motion(x, i)
        closed = (mode >> i & 1).astype(bool)
        force = np.where(closed, leg.force(w, rate), 0.0)
        depth = np.where(closed, leg.penetration(w), 0.0)
        if each:
            data[f"lmu_force_{leg.name}"], data[f"penetration_{leg.name}"] = force, depth
        total += force
        deepest = np.maximum(deepest, depth)
    data["lmu_force"] = total
    data["penetration"] = np.where(closed_any, deepest, 0.0)
    if lay.deck is not None:
        forces = lay.dsu_forces(x)
        for j, s in enumerate(lay.supports if each else ()):
            data[f"dsu_force_{s.name}"] = forces[:, j]
        data["dsu_force"] = forces.sum(axis=1)
    if lay.stops or lay.fenders:
        data.update(_horizontal_series(lay, x, mode))
    series = frame(data, pd.Index(traj.t, name="t"))
    del data
    ev = traj.events
    contacts = lay.contacts
    if contacts:
        pairs = [lay.contact_rows(system.n, i) for i in range(len(contacts))]
        acts = (lambda mask: rigid.engaged(contacts, mask)) if lay.stops else None
        peaks = contact_peaks(system, traj, *zip(*pairs, strict=True), t_end, engaged=acts)
    else:  # a free decay
        peaks = np.zeros((0, 2))
    # each event's contact: its gap's motion and rate, all events at once (for a leg the
    # vertical position and rate of its point)
    n_states = len(system.names)
    states = np.array([e.state for e in ev]).reshape(len(ev), n_states)
    which = np.array([e.contact for e in ev], dtype=np.int64)
    rows_j = np.array([c.row(lay.dofs) for c in contacts]).reshape(len(contacts), n)
    starts = np.array([lay.contact_start(i) for i in range(len(contacts))], dtype=np.int64)
    j = rows_j[which]
    at = (starts[which][:, None] + np.arange(n)).reshape(len(ev), n)
    z = np.einsum("ij,ij->i", np.take_along_axis(states, at, 1), j)
    v = np.einsum("ij,ij->i", np.take_along_axis(states, at + n, 1), j)
    n_legs, n_stops = len(lay.legs), len(lay.stops)
    horizontal = which >= n_legs
    # a fender's or cone's motion outwards, along its side (the gap closes as it grows)
    z, v = np.where(horizontal, -z, z), np.where(horizontal, -v, v)
    kinds = {0: ("penetration", "separation"), 1: ("cone_contact", "cone_release")}
    kinds[2] = ("fender_contact", "fender_release")
    family = np.where(which < n_legs, 0, np.where(which < n_legs + n_stops, 1, 2))
    columns = {
        "t": [e.t for e in ev],
        "kind": [kinds[f][0 if e.direction > 0 else 1] for f, e in zip(family, ev, strict=True)],
        "z": z,
        "v": v,
        "leg": [contacts[e.contact].name for e in ev],
        "peak_force": peaks[:, 0] if len(ev) else [],
        "peak_penetration": peaks[:, 1] if len(ev) else [],
    }
    if not each:
        del columns["leg"]
    events = pd.DataFrame(columns)
    extra = tables(lay) if each else {}
    if n_stops and len(ev):  # a cone's event where its part acts (sleeve or funnel)
        extra["peaks"] = _cone_peaks(lay, which, peaks[:, 0])
        acts = rigid.acting(contacts, [e.mode for e in ev])
        events = events[acts[which, np.arange(len(ev))]].reset_index(drop=True)
    return series, events, extra


def _cone_peaks(lay, which, peak) -> dict:
    """Each leg's largest horizontal LMU force along x and y over its cone sides' closures
    (``lmu_force_x_<leg>``, ``lmu_force_y_<leg>`` [N]), exact: every closure's maxima over
    the contact sets its part acts in, those of closures that open while their part does
    not act included (a sleeve that closes while its leg is open acts from the instant the
    leg closes, with no event of its own; its row leaves the event table, its peak stays
    here)."""
    out = {}
    for i, stop in enumerate(lay.stops, start=len(lay.legs)):
        mine = peak[which == i]
        mine = mine[np.isfinite(mine)]
        if mine.size:
            key = f"lmu_force_{'xy'[stop.axis]}_{stop.leg}"
            out[key] = max(out.get(key, 0.0), float(mine.max()))
    return out


def _horizontal_series(lay, x, mode) -> dict:
    """Six DOFs: each leg's horizontal LMU force on the body along x and y
    (``lmu_force_x_<leg>``, ``lmu_force_y_<leg>`` [N], its cone stops' while engaged),
    each fender's compression force (``fender_force_<name>`` [N], positive while it
    pushes the hull inboard) and each mooring line's tension (``mooring_tension_<name>``)."""
    out = {}
    contacts, n_legs = lay.contacts, len(lay.legs)
    on = rigid.acting(contacts, mode)
    for leg in lay.legs:
        if any(s.leg == leg.name for s in lay.stops):
            out[f"lmu_force_x_{leg.name}"] = np.zeros(len(mode))
            out[f"lmu_force_y_{leg.name}"] = np.zeros(len(mode))
    for i, stop in enumerate(lay.stops, start=n_legs):
        g = lay.contact_motion(x, i)[0] + stop.gap  # a funnel's gap counts its leg's
        out[f"lmu_force_{'xy'[stop.axis]}_{stop.leg}"] += np.where(
            on[i], stop.direction * stop.k * g, 0.0
        )
    for i, f in enumerate(lay.fenders, start=n_legs + len(lay.stops)):
        w, rate = lay.contact_motion(x, i)
        out[f"fender_force_{f.name}"] = np.where(
            on[i], -f.k_fender * (w + f.gap) - f.b_fender * rate, 0.0
        )
    out.update(mooring_tensions(lay.moorings, lay.dofs, x[:, : len(lay.dofs)]))
    return out


def mooring_tensions(lines, dofs, q) -> dict:
    """Each mooring line's tension ``mooring_tension_<name>`` [N] at the positions ``q``
    (rows over ``dofs``): its pretension less its stiffness times the fairlead's motion
    along the line."""
    out = {}
    for line in lines:
        u = q @ rigid.point_rows(dofs, line.x, line.y, line.z).T
        out[f"mooring_tension_{line.name}"] = line.pretension - line.k * (u @ line.direction)
    return out


def tables(lay) -> dict:
    """A layout's legs, DSUs and DOFs as the recording's metadata (plain lists of dicts);
    in six DOFs also the legs' cones, the fenders and the mooring lines."""
    out = _tables(lay)
    # a mating model (floatover_fmu.models.mating.Mating) has legs and DSUs only
    if getattr(lay, "stops", ()) or getattr(lay, "fenders", ()) or getattr(lay, "moorings", ()):
        extra = ("z", "k_x", "k_y", "clearance_x", "clearance_y", "cone_slope")
        for row, leg in zip(out["legs"], lay.legs, strict=True):
            row.update({c: getattr(leg, c) for c in extra})
        out["fenders"] = [{c: getattr(f, c) for c in FENDER_COLUMNS} for f in lay.fenders]
        out["moorings"] = [{c: getattr(m, c) for c in MOORING_COLUMNS} for m in lay.moorings]
    return out


def _tables(lay) -> dict:
    return {
        "legs": [
            {
                "name": leg.name,
                "x": leg.x,
                "y": leg.y,
                "gap": leg.gap,
                "k_lmu": leg.k_lmu,
                "b_lmu": leg.b_lmu,
            }
            for leg in lay.legs
        ],
        "dsus": [
            {
                "name": s.name,
                "x": s.x,
                "y": s.y,
                "k_dsu": s.k_dsu,
                "dsu_damping_ratio": s.damping_ratio,
            }
            for s in lay.supports
        ],
        "dofs": list(lay.dofs),
    }
