"""The radiation-fit cache: each distinct model is fitted once, then read back.

A fit (eq. 5 plus Kung's realization and balanced truncation) costs far more than the run
that uses it, and a batch or a study uses the same few models many times. A cached entry
is keyed by

* the sha256 of the database's content (the file, and a WAMIT ``.3`` and ``.hst`` sibling),
* every fit option (order, cut-off, and the fixed options of :func:`fit_radiation`),
* the sha256 of the fitting code itself, so a changed algorithm never reads an old fit.

Entries live in memory within a process and on disk in ``cache_dir() / "fits"`` (beside
the built FMUs, ``$XDG_CACHE_HOME/floatover``). An entry is one ``.npz`` file of plain
arrays, a JSON header and the sha256 of both (no pickle: the FMUs' embedded copies of this
package read the same entries), written to a temporary file and renamed into place, so a
concurrent reader sees a whole entry or none. A fit entry holds the fit alone (model,
impulse response, reports); the database always comes from its file, or from the reader's
own entry of that file's content in ``databases/`` (:func:`cached_database`). An entry
that cannot be read (truncated, corrupt, or edited in place so that its content no longer
matches its sha256) is refitted with a warning and replaced.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np

FORMAT = 1
# the options fit_radiation is called with besides order and cut-off (its defaults)
FIXED_OPTIONS = {"max_order": 10, "nyquist_factor": 6.0, "max_samples": 400}
# the code a fit depends on: any change to it is a different fit
_CODE = ("database.py", "irf.py", "identification.py", "wamit.py", "load.py", "multidof.py")

_memory: dict = {}
STATS = {"memory": 0, "disk": 0, "fitted": 0, "refitted_corrupt": 0}


def cache_dir() -> Path:
    """floatover's per-user cache folder: ``$XDG_CACHE_HOME/floatover`` (else
    ``~/.cache/floatover``)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "floatover"


def _sha256(paths) -> str:
    digest = hashlib.sha256()
    for p in paths:  # each file's suffix with its content: which siblings there are counts
        digest.update(Path(p).suffix.encode() + b"\0" + Path(p).read_bytes())
    return digest.hexdigest()


_code_hash = None


def code_hash() -> str:
    """sha256 of the fitting code (this package's hydro modules and the state-space class).

    An FMU embeds this package under its own name; the name is put back before hashing, so
    the FMUs and the installed package share entries when their code is the same."""
    global _code_hash
    if _code_hash is None:
        # this package's folder as the import system now has it: in an FMU, the live
        # instance's copy (a module's __file__ may name a freed instance's folder)
        here = Path(sys.modules[__package__].__path__[0]).resolve()
        package = __name__.split(".")[0].encode()
        digest = hashlib.sha256()
        for p in [here / name for name in _CODE] + [here.parent / "statespace.py"]:
            digest.update(p.read_bytes().replace(package, b"floatover" + b"_fmu"))
        _code_hash = digest.hexdigest()
    return _code_hash


def database_files(path: Path) -> list[Path]:
    """The files a database's content comes from (a WAMIT ``.1`` file and the ``.3`` and
    ``.hst`` siblings that :func:`~floatover_fmu.hydro.wamit.read_wamit` reads with it)."""
    path = Path(path)
    if path.suffix.lower() != ".1":
        return [path]
    return [path] + [s for s in (path.with_suffix(".3"), path.with_suffix(".hst")) if s.exists()]


def database_sha256(path) -> str:
    """sha256 of a database's content (every file of :func:`database_files`)."""
    return _sha256(database_files(Path(path)))


def fit_key(path: Path, order=None, cutoff=None, *, digest=None) -> str:
    """The cache key of a database file and fit options (``digest``: the file's
    :func:`database_sha256`, when the caller has it)."""
    options = {
        "order": None if order is None else int(order),
        "cutoff": None if cutoff is None else float(cutoff),
        **FIXED_OPTIONS,
    }
    text = json.dumps(
        {
            "format": FORMAT,
            "database": digest or database_sha256(path),
            "options": options,
            "code": code_hash(),
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()


def cached_fit(hydro, order=None, cutoff=None):
    """``(database, fit)`` of a database (shipped name or path) and fit options: from this
    process's memory, else from the disk cache, else fitted and stored."""
    from floatover_fmu.hydro.database import resolve

    path = resolve(hydro)
    digest = database_sha256(path)  # the file read once for both keys
    key = fit_key(path, order, cutoff, digest=digest)
    if key in _memory:
        STATS["memory"] += 1
        return _memory[key]
    db = cached_database(path, digest)
    entry = cache_dir() / "fits" / f"{key}.npz"
    fit = _read_or_none(entry, lambda: read_entry(entry, db))
    if fit is None:
        from floatover_fmu.hydro.identification import fit_radiation

        fit = fit_radiation(db, order=order, cutoff=cutoff, **FIXED_OPTIONS)
        STATS["fitted"] += 1
        _store(entry, lambda tmp: write_entry(tmp, fit))
    result = (db, fit)
    _memory[key] = result
    return result


def cached_database(path: Path, digest=None):
    """The heave database of ``path`` as its reader gives it: from the disk cache when an
    entry of the same content (and reader code) is there, else read and stored.

    A run then needs neither xarray nor netCDF4 (about 2.4 s of a process's start): the
    entry is the reader's arrays of that file, keyed by the file's sha256 and checked
    against its own (:func:`read_database_entry`); it never stands for another file."""
    key = hashlib.sha256(
        json.dumps(
            {"format": FORMAT, "database": digest or database_sha256(path), "code": code_hash()},
            sort_keys=True,
        ).encode()
    ).hexdigest()
    entry = cache_dir() / "databases" / f"{key}.npz"
    db = _read_or_none(entry, lambda: read_database_entry(entry, source=str(path)), count=False)
    if db is None:
        from floatover_fmu.hydro.load import load_database

        db = load_database(path)
        _store(entry, lambda tmp: write_database_entry(tmp, db))
    return db


def _store(entry: Path, write) -> None:
    """Write a cache entry atomically; a read-only cache costs speed, not results."""
    from floatover_fmu.files import atomic_write

    try:
        atomic_write(entry, write)
    except OSError as exc:
        warnings.warn(f"radiation-fit cache {entry.parent} not written ({exc})", stacklevel=3)


def _read_or_none(entry: Path, read, *, count=True):
    """``read()`` of a cache entry, or None when there is none or it does not read (it is
    refitted then, with a warning)."""
    if not entry.exists():
        return None
    try:
        result = read()
    except Exception as exc:  # noqa: BLE001 - any unreadable entry is refitted
        warnings.warn(
            f"radiation-fit cache entry {entry} cannot be read ({type(exc).__name__}: "
            f"{exc}); refitting",
            stacklevel=3,
        )
        STATS["refitted_corrupt"] += 1
        return None
    if count:
        STATS["disk"] += 1
    return result


def _content_sha256(arrays: dict) -> str:
    """sha256 of an entry's arrays: each one's name, dtype, shape and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def _save(path, arrays: dict) -> None:
    """An entry: its arrays and the sha256 of their content."""
    with open(path, "wb") as f:
        np.savez(f, sha256=np.array(_content_sha256(arrays)), **arrays)


def _load(path) -> dict:
    """An entry's arrays, after checking them against its sha256 (an entry edited in place,
    or damaged, raises ValueError and is refitted)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    stored = str(arrays.pop("sha256", ""))
    if stored != _content_sha256(arrays):
        raise ValueError("its content does not match its sha256 (edited or damaged)")
    header = json.loads(str(arrays["header"]))
    if header.get("format") != FORMAT:
        raise ValueError(f"format {header.get('format')!r}, expected {FORMAT}")
    return arrays, header


def _report_dict(report) -> dict:
    d = asdict(report)
    d["poles"] = [[float(p.real), float(p.imag)] for p in report.poles]
    return d


def _report(d):
    from floatover_fmu.hydro.identification import FitReport

    d = dict(d)
    d["poles"] = [complex(re, im) for re, im in d["poles"]]
    return FitReport(**d)


def write_entry(path: Path, fit) -> None:
    """One fit (the model, the impulse response and the reports; no database arrays) as a
    ``.npz`` of arrays, a JSON header and their sha256, written to ``path``."""
    header = {
        "format": FORMAT,
        "tail": {
            "cutoff": fit.irf.tail.cutoff,
            "beta": fit.irf.tail.beta,
            "p": fit.irf.tail.p,
            "fit_band": list(fit.irf.tail.fit_band),
        },
        "report": _report_dict(fit.report),
        "table": [_report_dict(r) for r in fit.table],
    }
    _save(
        path,
        {
            "header": np.array(json.dumps(header)),
            "A": fit.model.A,
            "B": fit.model.B,
            "C": fit.model.C,
            "D": fit.model.D,
            "irf_t": fit.irf.t,
            "irf_h": fit.irf.h,
        },
    )


def read_entry(path: Path, db):
    """The fit of an entry, for the database ``db`` it was keyed by."""
    from floatover_fmu.hydro.identification import RadiationFit
    from floatover_fmu.hydro.irf import ImpulseResponse, Tail
    from floatover_fmu.statespace import StateSpace

    arrays, header = _load(path)
    t = header["tail"]
    irf = ImpulseResponse(
        arrays["irf_t"], arrays["irf_h"], Tail(t["cutoff"], t["beta"], t["p"], tuple(t["fit_band"]))
    )
    model = StateSpace(arrays["A"], arrays["B"], arrays["C"], arrays["D"])
    table = [_report(r) for r in header["table"]]
    return RadiationFit(model, irf, _report(header["report"]), table, db)


def write_database_entry(path: Path, db) -> None:
    """The reader's arrays and scalars of a heave database, with their sha256."""
    header = {
        "format": FORMAT,
        "database": {
            "added_mass_inf": db.added_mass_inf,
            "hydrostatic_stiffness": db.hydrostatic_stiffness,
            "rho": db.rho,
            "g": db.g,
            "name": db.name,
            "recommended_cutoff": db.recommended_cutoff,
            "attrs": json.loads(json.dumps(db.attrs, default=str)),
            "has_excitation": db.excitation_force is not None,
        },
    }
    _save(
        path,
        {
            "header": np.array(json.dumps(header)),
            "omega": db.omega,
            "added_mass": db.added_mass,
            "radiation_damping": db.radiation_damping,
            "excitation_force": (
                np.zeros(0, complex) if db.excitation_force is None else db.excitation_force
            ),
        },
    )


def read_database_entry(path: Path, source: str):
    """The heave database of an entry; ``source`` names the file it was read from."""
    from floatover_fmu.hydro.database import HydroDatabase

    arrays, header = _load(path)
    d = header["database"]
    return HydroDatabase(
        omega=arrays["omega"],
        added_mass=arrays["added_mass"],
        radiation_damping=arrays["radiation_damping"],
        excitation_force=arrays["excitation_force"] if d["has_excitation"] else None,
        added_mass_inf=d["added_mass_inf"],
        hydrostatic_stiffness=d["hydrostatic_stiffness"],
        rho=d["rho"],
        g=d["g"],
        name=d["name"],
        source=source,
        recommended_cutoff=d["recommended_cutoff"],
        attrs=d["attrs"],
    )


# -- radiation models of several DOFs ------------------------------------------------------
def cached_matrix_fit(hydro, order=None, cutoff=None, dofs=None):
    """``(database, fit)`` of a several-DOF database (:mod:`floatover_fmu.hydro.multidof`)
    in ``dofs`` (default heave, roll and pitch): from memory, else the disk cache, else
    fitted by :func:`~floatover_fmu.hydro.identification.fit_radiation_matrix` and stored."""
    from floatover_fmu.hydro.multidof import DOFS, read_multidof, resolve_multidof

    dofs = tuple(DOFS if dofs is None else dofs)
    path = resolve_multidof(hydro)
    key = "mimo-" + fit_key(path, order, cutoff)
    if dofs != DOFS:
        key += "-" + "-".join(d.lower() for d in dofs)
    if key in _memory:
        STATS["memory"] += 1
        return _memory[key]
    db = read_multidof(path, dofs=dofs)
    entry = cache_dir() / "fits" / f"{key}.npz"
    fit = _read_or_none(entry, lambda: _read_matrix_entry(entry, db))
    if fit is None:
        from floatover_fmu.hydro.identification import fit_radiation_matrix

        fit = fit_radiation_matrix(db, order=order, cutoff=cutoff)
        STATS["fitted"] += 1
        header = {
            "format": FORMAT,
            "report": asdict(fit.report),
            "table": [asdict(r) for r in fit.table],
        }
        arrays = {
            "header": np.array(json.dumps(header)),
            "A": fit.model.A,
            "B": fit.model.B,
            "C": fit.model.C,
            "D": fit.model.D,
            "t": fit.t,
            "h": fit.h,
        }
        _store(entry, lambda tmp: _save(tmp, arrays))
    _memory[key] = (db, fit)
    return db, fit


def _read_matrix_entry(path, db):
    from floatover_fmu.hydro.identification import MatrixFit, MatrixFitReport, PairFit
    from floatover_fmu.statespace import StateSpace

    arrays, header = _load(path)

    def report(d):
        d = dict(d)
        d["pairs"] = [PairFit(**p) for p in d["pairs"]]
        return MatrixFitReport(**d)

    model = StateSpace(arrays["A"], arrays["B"], arrays["C"], arrays["D"])
    table = [report(r) for r in header["table"]]
    return MatrixFit(model, arrays["t"], arrays["h"], report(header["report"]), table, db)
