"""Scenario CSV files: schema, validation of a whole file, and one run per row.

The columns and their units are documented in ``scenarios/README.md``; empty cells
take the defaults listed there (Table 1 of the paper). A file is validated as a
whole and every problem is reported at once, by row, scenario id and column.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from floatover_fmu.errors import ProblemsError
from floatover_fmu.models.scenario import SYSTEMS


class ScenarioError(ProblemsError):
    """A scenario file has problems; ``problems`` lists every one of them."""


@dataclass(frozen=True)
class Column:
    """One scenario column: kind (``str``, ``float``, ``int``), bounds, strictness, unit."""

    kind: str = "float"
    minimum: float | None = None
    strict: bool = False
    required_for: tuple = ()
    unit: str = ""
    maximum: float | None = None  # a bound past which a value is a mistake, not a case


NUM = Column
COLUMNS = {
    "scenario_id": Column("str", required_for=SYSTEMS),
    "system": Column("str", required_for=SYSTEMS),
    "hydro": Column("str"),
    "wave_height": NUM(minimum=0.0, unit="m", maximum=50.0),
    "wave_period": NUM(minimum=0.0, strict=True, unit="s"),
    "wave_phase": NUM(unit="rad"),
    "force_amplitude": NUM(minimum=0.0, required_for=("andreaus",), unit="N", maximum=1e12),
    "added_mass_inf": NUM(minimum=0.0, unit="kg", maximum=1e12),
    "m_barge": NUM(minimum=0.0, strict=True, unit="kg", maximum=1e12),
    "m_deck": NUM(minimum=0.0, strict=True, unit="kg", maximum=1e12),
    "k_hydrostatic": NUM(minimum=0.0, unit="N/m", maximum=1e15),
    "k_lmu": NUM(minimum=0.0, unit="N/m", maximum=1e15),
    "b_lmu": NUM(minimum=0.0, unit="N s/m", maximum=1e15),
    "gap": NUM(minimum=0.0, unit="m", maximum=100.0),
    "k_dsu": NUM(minimum=0.0, strict=True, unit="N/m", maximum=1e15),
    "dsu_damping_ratio": NUM(minimum=0.0, unit="-", maximum=10.0),
    "k_mooring": NUM(minimum=0.0, unit="N/m", maximum=1e15),
    "c_mooring": NUM(minimum=0.0, unit="N s/m", maximum=1e15),
    "z0": NUM(unit="m", minimum=-100.0, maximum=100.0),
    "v0": NUM(unit="m/s", minimum=-100.0, maximum=100.0),
    "n_periods": Column("int", minimum=1, unit="-"),
    "transient_periods": Column("int", minimum=0, unit="-"),
    "ssm_order": Column("int", minimum=1, unit="-", maximum=40),
    "ssd": Column("str"),
    "cutoff": NUM(minimum=0.0, strict=True, unit="rad/s"),
    "mass": NUM(minimum=0.0, strict=True, unit="kg", maximum=1e12),
    "k1": NUM(minimum=0.0, unit="N/m"),
    "k2": NUM(minimum=0.0, unit="N/m"),
    "b1": NUM(minimum=0.0, unit="N s/m"),
    "b2": NUM(minimum=0.0, unit="N s/m"),
    "delta": NUM(unit="m"),
    "omega": NUM(minimum=0.0, strict=True, required_for=("andreaus",), unit="rad/s"),
    # irregular seas (floatover_fmu.models.sea, docs/irregular_seas.md)
    "sea": Column("str"),
    "hs": NUM(minimum=0.0, unit="m", maximum=30.0),
    "tp": NUM(minimum=0.0, strict=True, unit="s", maximum=100.0),
    "gamma": NUM(minimum=1.0, unit="-", maximum=20.0),
    "seed": Column("int", minimum=0, unit="-"),
    "n_components": Column("int", minimum=1, unit="-", maximum=100000),
    "omega_min": NUM(minimum=0.0, strict=True, unit="rad/s"),
    "omega_max": NUM(minimum=0.0, strict=True, unit="rad/s"),
    "wave_file": Column("str"),
    "hs_swell": NUM(minimum=0.0, unit="m", maximum=30.0),
    "tp_swell": NUM(minimum=0.0, strict=True, unit="s", maximum=100.0),
    "gamma_swell": NUM(minimum=1.0, unit="-", maximum=20.0),
    "wave_heading": NUM(minimum=-360.0, maximum=360.0, unit="deg"),
    "duration": NUM(minimum=0.0, strict=True, unit="s"),
    "transient": NUM(minimum=0.0, unit="s"),
    # heave, roll and pitch; LMUs and DSUs at their positions (docs/heave_roll_pitch.md)
    "dofs": Column("str"),
    "legs_file": Column("str"),
    "dsu_file": Column("str"),
    "roll_damping_ratio": NUM(minimum=0.0, unit="-", maximum=1.0),
    "deck_length": NUM(minimum=0.0, strict=True, unit="m", maximum=1000.0),
    "deck_width": NUM(minimum=0.0, strict=True, unit="m", maximum=1000.0),
    **{
        f"{axis}_cog_{body}": NUM(unit="m", minimum=-500.0, maximum=500.0)
        for body in ("barge", "deck")
        for axis in ("x", "y", "z")
    },
    **{
        f"r_{dof}_{body}": NUM(minimum=0.0, unit="m", maximum=500.0)
        for body in ("barge", "deck")
        for dof in ("roll", "pitch")
    },
}
#: the columns of a positioned scenario (several LMUs and DSUs)
LAYOUT_COLUMNS = ("dofs", "legs_file", "dsu_file")
FLOATING = ("one_body", "two_body")


#: a scenario id names its result files: letters, digits, ".", "_" and "-", no leading dot
ID_PATTERN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")


def id_problem(sid: str) -> str | None:
    """Why ``sid`` cannot be a scenario id (it becomes a file name), or None."""
    if len(sid) > 200:
        return f"{sid[:20]!r}...: is {len(sid)} characters long (at most 200)"
    if not ID_PATTERN.fullmatch(sid) or ".." in sid:
        return (
            f"{sid!r} is not a safe name: use letters, digits, '.', '_' and '-', "
            "not starting with '.' and without '..'"
        )
    return None


def _empty(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value)) or value == ""


def _check_value(name, spec, raw):
    """(value, problem) for one cell."""
    if spec.kind == "str":
        return str(raw).strip(), None
    try:
        value = float(raw)
    except (TypeError, ValueError):
        return None, f"{raw!r} is not a number"
    if not math.isfinite(value):
        return None, f"{raw!r} must be finite"
    if spec.kind == "int":
        if value != int(value):
            return None, f"{raw!r} must be a whole number"
        value = int(value)
    unit = f" {spec.unit}" if spec.unit and spec.unit != "-" else ""
    if spec.minimum is not None:
        if spec.strict and not value > spec.minimum:
            return None, f"{raw!r} must be > {spec.minimum:g}{unit}"
        if not spec.strict and value < spec.minimum:
            return None, f"{raw!r} must be >= {spec.minimum:g}{unit}"
    if spec.maximum is not None and value > spec.maximum:
        return None, f"{raw!r} must be <= {spec.maximum:g}{unit}"
    return value, None


def validate(frame: pd.DataFrame, path="<scenarios>"):
    """Rows as dicts (empty cells None) and the list of every problem found.

    Each problem is a string; :func:`validate_rows` also says which row it belongs to."""
    rows, tagged = validate_rows(frame, path)
    return rows, [msg for _, msg in tagged]


def validate_rows(frame: pd.DataFrame, path="<scenarios>"):
    """Rows as dicts and ``(row index or None, message)`` for every problem found."""
    problems, rows = [], []

    def problem(i, message):
        problems.append((i, message))

    for c in (c for c in frame.columns if c not in COLUMNS):
        problem(
            None,
            f"column {c!r}: unknown column (expected one of {', '.join(COLUMNS)}; "
            "see scenarios/README.md)",
        )
    for col in ("scenario_id", "system"):
        if col not in frame.columns:
            problem(None, f"column {col!r}: missing (every scenario needs it)")
    seen, wheres = {}, []
    lines = frame.attrs.get("lines") or [i + 2 for i in range(len(frame))]
    for i, record in enumerate(frame.to_dict("records")):
        line = lines[i]
        sid = record.get("scenario_id")
        where = f"row {line} " + ("(no scenario_id)" if _empty(sid) else f"(scenario_id={sid})")
        row = {}
        for name, raw in record.items():
            if name not in COLUMNS or _empty(raw):
                row[name] = None
                continue
            value, issue = _check_value(name, COLUMNS[name], raw)
            if issue:
                problem(i, f"{where}, column {name!r}: {issue}")
                value = raw  # kept as given, for the record of an invalid row
            row[name] = value
        if not _empty(sid):
            issue = id_problem(str(sid))
            if issue:
                problem(i, f"{where}, column 'scenario_id': {issue}")
        system = row.get("system")
        if system is not None and system not in SYSTEMS:
            problem(i, f"{where}, column 'system': {system!r} is not one of {', '.join(SYSTEMS)}")
        elif system is not None:
            for name, spec in COLUMNS.items():
                if system in spec.required_for and _empty(record.get(name)):
                    missing = "" if name in frame.columns else " (column missing)"
                    problem(i, f"{where}, column {name!r}: required for system={system}{missing}")
            for issue in _sea_problems(row, system, path):
                problem(i, f"{where}, {issue}")
            for issue in _layout_problems(row, system, path):
                problem(i, f"{where}, {issue}")
        if sid is not None and not _empty(sid):
            if sid in seen:
                problem(i, f"{where}, column 'scenario_id': duplicate of row {seen[sid]}")
            seen.setdefault(sid, line)
        rows.append(row)
        wheres.append(where)
    flagged = {i for i, _ in problems if i is not None}
    if not any(i is None for i, _ in problems):
        _check_waves(rows, wheres, flagged, problem)
    problems.sort(key=lambda p: -1 if p[0] is None else p[0])  # by row, as the file reads
    return rows, problems


def _sea_problems(row, system, path):
    """What is wrong with a row's wave: a regular wave's columns, or an irregular sea's
    (its file resolved relative to the scenario file, in place)."""
    from floatover_fmu.models.sea import FILE_SEAS, SEAS

    sea = row.get("sea") or "regular"
    if sea not in SEAS:
        yield f"column 'sea': {sea!r} is not one of {', '.join(SEAS)}"
        return
    if sea == "regular":
        if system in FLOATING:
            if row.get("wave_period") is None:
                yield "column 'wave_period': required for system=" + system
            if row.get("wave_height") is None and row.get("force_amplitude") is None:
                yield "give wave_height or force_amplitude"
        return
    if system not in FLOATING:
        yield f"column 'sea': sea={sea} needs a floating system (one_body or two_body)"
        return
    for name in ("wave_height", "wave_period", "force_amplitude"):
        if row.get(name) is not None:
            yield f"column {name!r}: a regular-wave column; sea={sea} takes hs, tp (and the sea's columns)"
    if sea in ("jonswap", "pierson_moskowitz"):
        for name in ("hs", "tp"):
            if row.get(name) is None:
                yield f"column {name!r}: required for sea={sea}"
    if sea in FILE_SEAS:
        if row.get("wave_file") is None:
            yield f"column 'wave_file': required for sea={sea}"
        else:
            wave_file = Path(row["wave_file"])
            if not wave_file.is_absolute():
                wave_file = Path(path).parent / wave_file
            row["wave_file"] = str(wave_file)
            if not wave_file.is_file():
                yield f"column 'wave_file': {wave_file}: no such file"
    elif row.get("wave_file") is not None:
        yield f"column 'wave_file': only for sea={', '.join(FILE_SEAS)}"
    if (row.get("hs_swell") is None) != (row.get("tp_swell") is None):
        yield "columns 'hs_swell', 'tp_swell': a swell needs both"
    elif row.get("hs_swell") is not None and sea not in (
        "jonswap",
        "pierson_moskowitz",
        "spectrum_file",
    ):
        yield f"column 'hs_swell': a swell is added to a spectral sea, not to sea={sea}"
    lo, hi = row.get("omega_min"), row.get("omega_max")
    if lo is not None and hi is not None and not lo < hi:
        yield f"columns 'omega_min', 'omega_max': {lo:g} >= {hi:g} rad/s; expected omega_min < omega_max"
    tp, duration = row.get("tp"), row.get("duration")
    if tp is not None and duration is not None and duration < 10 * tp:
        yield f"column 'duration': {duration:g} s is shorter than 10 tp = {10 * tp:g} s"


def _layout_problems(row, system, path):
    """What is wrong with a row's DOFs and layout files (resolved relative to the scenario
    file, in place)."""
    from floatover_fmu.models.rigid import DOF_SETS

    dofs = row.get("dofs") or "heave"
    if dofs not in DOF_SETS:
        yield f"column 'dofs': {dofs!r} is not one of {', '.join(DOF_SETS)}"
    positioned = dofs != "heave" or any(row.get(c) is not None for c in LAYOUT_COLUMNS[1:])
    if positioned and system not in FLOATING:
        yield f"columns {', '.join(LAYOUT_COLUMNS)}: for one_body and two_body, not {system}"
        return
    if row.get("dsu_file") is not None and system != "two_body":
        yield "column 'dsu_file': DSUs carry the deck of system=two_body only"
    for column in LAYOUT_COLUMNS[1:]:
        if row.get(column) is None:
            continue
        file = Path(row[column])
        if not file.is_absolute():
            file = Path(path).parent / file
        row[column] = str(file)
        if not file.is_file():
            yield f"column {column!r}: {file}: no such file"


def _check_layout(row):
    """Build a positioned row's layout as its run will (files, plan, DSUs, heading, the
    wave's range): the problem, or None."""
    import warnings

    from floatover_fmu.errors import FloatoverError
    from floatover_fmu.models.layout import LayoutError, check
    from floatover_fmu.models.scenario import Scenario

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check(Scenario.from_row(row))
    except LayoutError as exc:
        return f"column {exc.column or 'legs_file'!r}: {exc}"
    except FloatoverError as exc:
        return f"column 'sea': {exc}"
    return None


def _check_waves(rows, wheres, flagged, problem):
    """A regular wave's frequency must lie in its hydro database's range (the excitation is
    never extrapolated). Reads each database and fit a row uses, as its run will."""
    from floatover_fmu.errors import FloatoverError
    from floatover_fmu.models.assembly import radiation
    from floatover_fmu.models.defaults import HYDRO

    for i, row in enumerate(rows):
        if i in flagged or row.get("system") not in FLOATING:
            continue
        if (row.get("dofs") or "heave") != "heave" or any(
            row.get(c) is not None for c in LAYOUT_COLUMNS[1:]
        ):
            issue = _check_layout(row)
            if issue:
                problem(i, f"{wheres[i]}, {issue}")
                continue
            if (row.get("dofs") or "heave") != "heave":
                continue
        irregular = (row.get("sea") or "regular") != "regular"
        if not irregular and (
            row.get("force_amplitude") is not None or row.get("wave_period") is None
        ):
            continue
        hydro = row.get("hydro") or HYDRO
        try:
            db, _ = radiation(hydro, row.get("ssm_order"), row.get("cutoff"))
        except FloatoverError as exc:
            problem(i, f"{wheres[i]}, column 'hydro': {exc}")
            continue
        if irregular:
            issue = _sea_realisation_problem(db, row)
            if issue:
                problem(i, f"{wheres[i]}, {issue}")
            continue
        period = row["wave_period"]
        lo, hi = float(db.omega[0]), float(db.omega[-1])
        if not lo * (1 - 1e-12) <= 2 * math.pi / period <= hi * (1 + 1e-12):
            problem(
                i,
                f"{wheres[i]}, column 'wave_period': {period:g} s is outside the range of "
                f"{db.source}: {2 * math.pi / hi:.4g} to {2 * math.pi / lo:.4g} s "
                f"(omega {lo:g} to {hi:g} rad/s)",
            )


def _sea_realisation_problem(db, row):
    """Realise a row's sea as its run will (spectra, files, band and heading); the problem,
    or None."""
    import warnings

    from floatover_fmu.errors import FloatoverError
    from floatover_fmu.models.assembly import sea_state
    from floatover_fmu.models.scenario import Scenario

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sea_state(db, Scenario.from_row(row))
    except FloatoverError as exc:
        text = str(exc)
        column = next(
            (
                c
                for c in ("wave_heading", "wave_file", "n_components", "omega_min")
                if text.startswith(c)
            ),
            "sea",
        )
        if text.startswith(column):
            return f"column {column!r}: {text[len(column) :].lstrip('=: ')}"
        return f"column 'sea': {text}"
    return None


def read_frame(path) -> pd.DataFrame:
    """The CSV as strings (empty cells None); ScenarioError if it cannot be read as a table.

    Lines starting with ``#`` (and anything after a ``#``) are comments; blank lines are
    skipped. Every data row must have as many fields as the header, and every column a
    unique name. ``frame.attrs["lines"]`` holds each row's line number in the file."""
    path = Path(path)
    if path.is_dir():
        raise ScenarioError(path, ["is a folder; expected a scenario CSV file"])
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ScenarioError(path, ["no such file"]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            path, [f"is not UTF-8 text ({exc.reason} at byte {exc.start})"]
        ) from None
    except OSError as exc:
        raise ScenarioError(path, [f"cannot be read ({exc.strerror})"]) from None
    numbered = [
        (no, line.split("#", 1)[0])
        for no, line in enumerate(text.splitlines(), 1)
        if line.split("#", 1)[0].strip()
    ]
    if not numbered:
        raise ScenarioError(
            path, ["is empty; expected a header line of column names (see scenarios/README.md)"]
        )
    try:
        table = list(csv.reader([line for _, line in numbered], skipinitialspace=True))
    except csv.Error as exc:
        raise ScenarioError(path, [f"cannot be read as CSV ({exc})"]) from None
    header = [name.strip() for name in table[0]]
    head_line = numbered[0][0]
    problems = []
    first = {}
    for i, name in enumerate(header, 1):
        if not name:
            problems.append(f"line {head_line}: column {i} of the header has no name")
        elif name in first:
            problems.append(
                f"line {head_line}: column {name!r} appears twice (columns {first[name]} and {i})"
            )
        first.setdefault(name, i)
    for (no, _), fields in zip(numbered[1:], table[1:], strict=True):
        if len(fields) != len(header):
            problems.append(
                f"line {no}: {len(fields)} fields, but the header (line {head_line}) has "
                f"{len(header)} columns"
            )
    if problems:
        raise ScenarioError(path, problems)
    if len(table) == 1:
        raise ScenarioError(path, [f"has a header (line {head_line}) but no scenario rows"])
    cells = [[f.strip() or None for f in fields] for fields in table[1:]]
    frame = pd.DataFrame(cells, columns=header, dtype=object)
    frame.attrs["lines"] = [no for no, _ in numbered[1:]]
    return frame


def read_scenarios(path) -> list[dict]:
    """Read and validate a scenario CSV; ScenarioError lists every problem."""
    rows, problems = validate(read_frame(path), path)
    if problems:
        raise ScenarioError(path, problems)
    return rows


def find(rows, scenario_id, path="<scenarios>"):
    for row in rows:
        if str(row["scenario_id"]) == str(scenario_id):
            return row
    raise ScenarioError(
        path,
        [f"no scenario_id={scenario_id!r} (have {', '.join(str(r['scenario_id']) for r in rows)})"],
    )
