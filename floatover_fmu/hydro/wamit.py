"""WAMIT ``.1`` (added mass and damping) and ``.3`` (excitation) files: heave alone
(:func:`read_wamit`), or heave, roll and pitch with the ``.hst`` restoring
(:func:`read_wamit_dofs`).

WAMIT writes nondimensional coefficients (WAMIT User Manual, section 4):

* ``.1``: ``PER I J Abar [Bbar]`` with ``A = rho L^3 Abar`` and
  ``B = rho L^3 omega Bbar`` for translational modes (I, J <= 3).
  ``PER = 0`` is zero period (infinite frequency, A(inf)) and ``PER = -1``
  infinite period (zero frequency); both have no damping column.
* ``.3``: ``PER BETA I |X| phase Re Im`` with ``X = rho g L^2 Xbar`` per unit
  wave amplitude for translational modes, phase in degrees.

``PER`` is the wave period [s] (the WAMIT default ``IPERIN = 1``); ``L`` is
WAMIT's ``ULEN``. WAMIT's time convention is ``exp(+i omega t)`` and
capytaine's is ``exp(-i omega t)``, so the complex excitation is conjugated on
reading to keep the capytaine convention throughout the package.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floatover_fmu.errors import DatabaseError
from floatover_fmu.hydro.database import HydroDatabase, MultiDofDatabase

HEAVE = 3


def _unique(seen: dict, key, number: int, path: Path, what: str):
    """DatabaseError when ``key`` was read before (a period given twice would otherwise
    keep its last value silently)."""
    if key in seen:
        raise DatabaseError(
            f"{path}: line {number}: {what} is given again (first on line {seen[key]}); "
            "expected each once"
        )
    seen[key] = number


def _rows(path: Path, n_fields: int, optional_fields: int, names: str):
    """Yield (line number, floats) of a whitespace table; DatabaseError on a bad line."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise DatabaseError(f"{path}: cannot be read ({exc.strerror})") from None
    for number, line in enumerate(text.splitlines(), start=1):
        parts = line.split()
        if not parts:
            continue
        try:
            values = [float(p.replace("D", "E").replace("d", "e")) for p in parts]
        except ValueError:
            raise DatabaseError(
                f"{path}: line {number}: expected numbers ({names}), got {line.strip()!r}"
            ) from None
        if len(values) not in (n_fields, n_fields - optional_fields):
            raise DatabaseError(
                f"{path}: line {number}: expected {n_fields} fields ({names}), "
                f"got {len(values)}: {line.strip()!r} (truncated line?)"
            )
        yield number, values


def read_wamit(
    path_1: str | Path,
    path_3: str | Path | None = None,
    *,
    rho: float = 1025.0,
    g: float = 9.81,
    ulen: float = 1.0,
    name: str | None = None,
) -> HydroDatabase:
    """Read heave added mass, damping and excitation from WAMIT output files.

    Parameters
    ----------
    path_1 : path
        The ``.1`` file.
    path_3 : path, optional
        The ``.3`` file; by default the ``.1`` file's sibling with suffix ``.3``
        when it exists. Only the first wave heading is read. The heave restoring K33 is
        read from the ``.hst`` sibling when it exists (``I J Cbar``, ``C = rho g L^2 Cbar``).
        A period given twice in a file is refused.
    rho : float
        Water density used to dimensionalise [kg/m^3].
    g : float
        Gravity [m/s^2].
    ulen : float
        WAMIT's length scale ``ULEN`` [m].
    """
    path_1 = Path(path_1)
    if not path_1.exists():
        raise DatabaseError(f"{path_1}: no such WAMIT .1 file")
    if path_3 is None and path_1.with_suffix(".3").exists():
        path_3 = path_1.with_suffix(".3")
    radiation, a_inf, seen = {}, None, {}
    for number, (per, i, j, *coef) in _rows(path_1, 5, 1, "PER I J Abar Bbar"):
        if (int(i), int(j)) != (HEAVE, HEAVE):
            continue
        _unique(seen, (per,), number, path_1, f"period {per:g} s of heave (3, 3)")
        if per == 0.0:
            a_inf = rho * ulen**3 * coef[0]
        elif per > 0:
            if len(coef) != 2:
                raise DatabaseError(
                    f"{path_1}: line {number}: expected 5 fields "
                    "(PER I J Abar Bbar) at a finite period, got 4"
                )
            omega = 2 * np.pi / per
            radiation[omega] = (rho * ulen**3 * coef[0], rho * ulen**3 * omega * coef[1])
    if len(radiation) < 4:
        raise DatabaseError(
            f"{path_1}: has {len(radiation)} finite-period heave (3, 3) rows, expected at least 4"
        )
    omega = np.array(sorted(radiation))
    added = np.array([radiation[w][0] for w in omega])
    damping = np.array([radiation[w][1] for w in omega])
    excitation = None
    if path_3 is not None:
        excitation = _read_3(Path(path_3), omega, rho, g, ulen)
    k33 = None
    path_hst = path_1.with_suffix(".hst")
    if path_hst.exists():
        for _, (i, j, c) in _rows(path_hst, 3, 0, "I J Cbar"):
            if (int(i), int(j)) == (HEAVE, HEAVE):
                k33 = rho * g * ulen**2 * c
    return HydroDatabase(
        omega=omega,
        added_mass=added,
        radiation_damping=damping,
        excitation_force=excitation,
        added_mass_inf=a_inf,
        hydrostatic_stiffness=k33,
        rho=rho,
        g=g,
        name=name or path_1.stem,
        source=str(path_1),
    )


def _read_3(path, omega, rho, g, ulen):
    force, beta0, seen = {}, None, {}
    for number, (per, beta, i, _mod, _pha, re, im) in _rows(path, 7, 0, "PER BETA I Mod Pha Re Im"):
        if int(i) != HEAVE or per <= 0:
            continue
        _unique(seen, (per, beta), number, path, f"period {per:g} s at heading {beta:g} deg")
        beta0 = beta if beta0 is None else beta0
        if beta == beta0:
            force[2 * np.pi / per] = rho * g * ulen**2 * (re - 1j * im)
    missing = [w for w in omega if not any(np.isclose(w, k, rtol=1e-9) for k in force)]
    if missing:
        raise DatabaseError(
            f"{path}: has no heave excitation at period "
            f"{2 * np.pi / missing[0]:.6g} s, which the .1 file has"
        )
    keys = np.array(sorted(force))
    return np.array([force[keys[np.argmin(abs(keys - w))]] for w in omega])


def write_wamit(db: HydroDatabase, stem: str | Path, *, ulen: float = 1.0) -> tuple[Path, Path]:
    """Write ``stem.1`` and ``stem.3`` in WAMIT's format (heave only), and ``stem.hst``
    beside them when the database has its K33; return the paths of the ``.1`` and ``.3``.
    Numbers have 17 significant digits, so that a database written and read back is the
    same to round-off.

    The inverse of :func:`read_wamit`, for exchanging data with WAMIT users.
    """
    stem = Path(stem)
    p1, p3, ph = stem.with_suffix(".1"), stem.with_suffix(".3"), stem.with_suffix(".hst")
    scale = db.rho * ulen**3
    lines = []
    if db.added_mass_inf is not None:
        lines.append(f"{0.0:24.16E} {HEAVE:5d} {HEAVE:5d} {db.added_mass_inf / scale:24.16E}")
    for w, a, b in sorted(
        zip(db.omega, db.added_mass, db.radiation_damping, strict=False), reverse=True
    ):
        per = 2 * np.pi / w
        lines.append(
            f"{per:24.16E} {HEAVE:5d} {HEAVE:5d} {a / scale:24.16E} {b / (scale * w):24.16E}"
        )
    p1.write_text("\n".join(lines) + "\n")
    lines = []
    if db.excitation_force is not None:
        for w, x in sorted(zip(db.omega, db.excitation_force, strict=False), reverse=True):
            xbar = np.conj(x) / (db.rho * db.g * ulen**2)
            lines.append(
                f"{2 * np.pi / w:24.16E} {0.0:24.16E} {HEAVE:5d} {abs(xbar):24.16E} "
                f"{np.degrees(np.angle(xbar)):24.16E} {xbar.real:24.16E} {xbar.imag:24.16E}"
            )
    p3.write_text("\n".join(lines) + "\n")
    if db.hydrostatic_stiffness is not None:
        c = float(db.hydrostatic_stiffness) / (db.rho * db.g * ulen**2)
        ph.write_text(f"{HEAVE:5d} {HEAVE:5d} {c:24.16E}\n")
    return p1, p3


# -- heave, roll and pitch -------------------------------------------------------------------
#: WAMIT's mode numbers of the DOFs of a heave-roll-pitch database
MODES = {"Heave": 3, "Roll": 4, "Pitch": 5}


def _rotational(*modes) -> int:
    return sum(1 for m in modes if m >= 4)


def read_wamit_dofs(
    path_1,
    path_3=None,
    path_hst=None,
    *,
    rho: float = 1025.0,
    g: float = 9.81,
    ulen: float = 1.0,
    dofs=("Heave", "Roll", "Pitch"),
):
    """Heave, roll and pitch from WAMIT's ``.1``, ``.3`` and ``.hst`` files (the siblings of
    ``path_1`` by default) as a :class:`~floatover_fmu.hydro.multidof.MultiDofDatabase`.

    Dimensions (WAMIT User Manual, section 4), with k the number of rotational modes among
    (i, j): ``A = rho L^(3+k) Abar``, ``B = rho L^(3+k) omega Bbar``, ``C = rho g L^(2+k)
    Cbar``; ``X_i = rho g L^(2+k_i) Xbar`` per unit amplitude at every heading ``BETA``
    [deg] (WAMIT's heading is the direction of propagation from the x-axis, as capytaine's
    ``wave_direction``). The ``.hst`` restoring must be the buoyancy and waterplane part
    alone, as this package's databases hold it: WAMIT run with the centre of gravity at the
    origin (the gravity terms of the mass distribution are added by the scenario's bodies).
    """
    path_1 = Path(path_1)
    if not path_1.exists():
        raise DatabaseError(f"{path_1}: no such WAMIT .1 file")
    path_3 = Path(path_3) if path_3 else path_1.with_suffix(".3")
    path_hst = Path(path_hst) if path_hst else path_1.with_suffix(".hst")
    for p, what in ((path_3, ".3"), (path_hst, ".hst")):
        if not p.exists():
            names = [d.lower() for d in dofs]
            names = " and ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)
            raise DatabaseError(f"{p}: no such WAMIT {what} file ({names} need it)")
    modes = [MODES[d] for d in dofs]
    index = {m: i for i, m in enumerate(modes)}
    n = len(modes)
    added, damping, a_inf = {}, {}, np.full((n, n), np.nan)
    seen = {}
    for number, (per, i, j, *coef) in _rows(path_1, 5, 1, "PER I J Abar Bbar"):
        i, j = int(i), int(j)
        if i not in index or j not in index:
            continue
        _unique(seen, (per, i, j), number, path_1, f"period {per:g} s of modes ({i}, {j})")
        scale = rho * ulen ** (3 + _rotational(i, j))
        if per == 0.0:
            a_inf[index[i], index[j]] = scale * coef[0]
        elif per > 0:
            if len(coef) != 2:
                raise DatabaseError(
                    f"{path_1}: line {number}: expected 5 fields (PER I J Abar Bbar) at a "
                    "finite period, got 4"
                )
            w = 2 * np.pi / per
            added.setdefault(w, np.zeros((n, n)))[index[i], index[j]] = scale * coef[0]
            damping.setdefault(w, np.zeros((n, n)))[index[i], index[j]] = scale * w * coef[1]
    if len(added) < 4:
        raise DatabaseError(f"{path_1}: has {len(added)} finite periods, expected at least 4")
    if np.isnan(a_inf).any():
        raise DatabaseError(
            f"{path_1}: has no zero-period (A(inf)) rows for every pair of {list(dofs)}"
        )
    omega = np.array(sorted(added))
    force, seen = {}, {}
    for number, (per, beta, i, _mod, _pha, re, im) in _rows(
        path_3, 7, 0, "PER BETA I Mod Pha Re Im"
    ):
        i = int(i)
        if i not in index or per <= 0:
            continue
        _unique(
            seen,
            (per, beta, i),
            number,
            path_3,
            f"period {per:g} s, heading {beta:g} deg, mode {i}",
        )
        w = 2 * np.pi / per
        scale = rho * g * ulen ** (2 + _rotational(i))
        force.setdefault(beta, {}).setdefault(w, np.zeros(n, complex))[index[i]] = scale * (
            re - 1j * im
        )
    headings = np.array(sorted(force))
    excitation = np.zeros((len(omega), len(headings), n), complex)
    for h, beta in enumerate(headings):
        keys = np.array(sorted(force[beta]))
        for k, w in enumerate(omega):
            near = keys[np.argmin(np.abs(keys - w))]
            if not np.isclose(near, w, rtol=1e-9):
                raise DatabaseError(
                    f"{path_3}: has no excitation at period {2 * np.pi / w:.6g} s and heading "
                    f"{beta:g} deg, which the .1 file has"
                )
            excitation[k, h] = force[beta][near]
    stiffness = np.zeros((n, n))
    for _, (i, j, c) in _rows(path_hst, 3, 0, "I J Cbar"):
        i, j = int(i), int(j)
        if i in index and j in index:
            stiffness[index[i], index[j]] = rho * g * ulen ** (2 + _rotational(i, j)) * c
    return MultiDofDatabase(
        omega=omega,
        dofs=tuple(dofs),
        added_mass=np.array([added[w] for w in omega]),
        radiation_damping=np.array([damping[w] for w in omega]),
        added_mass_inf=a_inf,
        excitation_force=excitation,
        headings=headings,
        hydrostatic_stiffness=stiffness,
        disp_volume=np.nan,
        center_of_buoyancy=np.full(3, np.nan),
        rho=rho,
        g=g,
        source=str(path_1),
    )


def write_wamit_dofs(db, stem, *, ulen: float = 1.0):
    """``stem.1``, ``stem.3`` and ``stem.hst`` of a MultiDofDatabase in WAMIT's format (the
    inverse of :func:`read_wamit_dofs`); returns their paths."""
    stem = Path(stem)
    modes = [MODES[d] for d in db.dofs]
    rho, g = db.rho, db.g
    lines = []
    for a, ma in enumerate(modes):
        for b, mb in enumerate(modes):
            s = rho * ulen ** (3 + _rotational(ma, mb))
            lines.append(f"{0.0:24.16E} {ma:5d} {mb:5d} {db.added_mass_inf[a, b] / s:24.16E}")
    for k in np.argsort(db.omega)[::-1]:
        w = db.omega[k]
        for a, ma in enumerate(modes):
            for b, mb in enumerate(modes):
                s = rho * ulen ** (3 + _rotational(ma, mb))
                lines.append(
                    f"{2 * np.pi / w:24.16E} {ma:5d} {mb:5d} {db.added_mass[k, a, b] / s:24.16E} "
                    f"{db.radiation_damping[k, a, b] / (s * w):24.16E}"
                )
    p1 = stem.with_suffix(".1")
    p1.write_text("\n".join(lines) + "\n")
    lines = []
    for k in np.argsort(db.omega)[::-1]:
        for h, beta in enumerate(db.headings):
            for a, ma in enumerate(modes):
                x = np.conj(db.excitation_force[k, h, a]) / (
                    rho * g * ulen ** (2 + _rotational(ma))
                )
                lines.append(
                    f"{2 * np.pi / db.omega[k]:24.16E} {beta:24.16E} {ma:5d} {abs(x):24.16E} "
                    f"{np.degrees(np.angle(x)):24.16E} {x.real:24.16E} {x.imag:24.16E}"
                )
    p3 = stem.with_suffix(".3")
    p3.write_text("\n".join(lines) + "\n")
    lines = []
    for a, ma in enumerate(modes):
        for b, mb in enumerate(modes):
            c = db.hydrostatic_stiffness[a, b] / (rho * g * ulen ** (2 + _rotational(ma, mb)))
            lines.append(f"{ma:5d} {mb:5d} {c:24.16E}")
    ph = stem.with_suffix(".hst")
    ph.write_text("\n".join(lines) + "\n")
    return p1, p3, ph
