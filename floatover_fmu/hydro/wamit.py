"""WAMIT ``.1`` (added mass and damping) and ``.3`` (excitation) files, heave only.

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
from floatover_fmu.hydro.database import HydroDatabase

HEAVE = 3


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
        when it exists. Only the first wave heading is read.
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
    radiation, a_inf = {}, None
    for number, (per, i, j, *coef) in _rows(path_1, 5, 1, "PER I J Abar Bbar"):
        if (int(i), int(j)) != (HEAVE, HEAVE):
            continue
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
    return HydroDatabase(
        omega=omega,
        added_mass=added,
        radiation_damping=damping,
        excitation_force=excitation,
        added_mass_inf=a_inf,
        rho=rho,
        g=g,
        name=name or path_1.stem,
        source=str(path_1),
    )


def _read_3(path, omega, rho, g, ulen):
    force, beta0 = {}, None
    for _, (per, beta, i, _mod, _pha, re, im) in _rows(path, 7, 0, "PER BETA I Mod Pha Re Im"):
        if int(i) != HEAVE or per <= 0:
            continue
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
    """Write ``stem.1`` and ``stem.3`` in WAMIT's format (heave only); return their paths.

    The inverse of :func:`read_wamit`, for exchanging data with WAMIT users.
    """
    stem = Path(stem)
    p1, p3 = stem.with_suffix(".1"), stem.with_suffix(".3")
    lines = []
    if db.added_mass_inf is not None:
        lines.append(
            f"{0.0:14.6E} {HEAVE:5d} {HEAVE:5d} {db.added_mass_inf / (db.rho * ulen**3):14.6E}"
        )
    for w, a, b in sorted(
        zip(db.omega, db.added_mass, db.radiation_damping, strict=False), reverse=True
    ):
        per = 2 * np.pi / w
        lines.append(
            f"{per:14.6E} {HEAVE:5d} {HEAVE:5d} {a / (db.rho * ulen**3):14.6E} "
            f"{b / (db.rho * ulen**3 * w):14.6E}"
        )
    p1.write_text("\n".join(lines) + "\n")
    lines = []
    if db.excitation_force is not None:
        for w, x in sorted(zip(db.omega, db.excitation_force, strict=False), reverse=True):
            xbar = np.conj(x) / (db.rho * db.g * ulen**2)
            lines.append(
                f"{2 * np.pi / w:14.6E} {0.0:14.6E} {HEAVE:5d} {abs(xbar):14.6E} "
                f"{np.degrees(np.angle(xbar)):14.6E} {xbar.real:14.6E} {xbar.imag:14.6E}"
            )
    p3.write_text("\n".join(lines) + "\n")
    return p1, p3
