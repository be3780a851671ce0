"""Scenario CSV files: schema, validation of a whole file, and one run per row.

The columns and their units are documented in ``scenarios/README.md``; empty cells
take the defaults listed there (Table 1 of the paper). A file is validated as a
whole and every problem is reported at once, by row, scenario id and column.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import pandas as pd

from floatover_fmu.errors import ProblemsError
from floatover_fmu.models.parameters import BY_NAME, SYSTEMS, parse


class ScenarioError(ProblemsError):
    """A scenario file has problems; ``problems`` lists every one of them."""


#: the scenario columns: the parameter table (floatover_fmu.models.parameters), by name
COLUMNS = BY_NAME
#: the columns that name files, resolved relative to the scenario file
FILE_COLUMNS = (
    "wave_file",
    "legs_file",
    "dsu_file",
    "lmu_curve",
    "fenders_file",
    "mooring_file",
)
#: the columns of a positioned scenario (several LMUs and DSUs)
LAYOUT_COLUMNS = ("dofs", "legs_file", "dsu_file", "fenders_file", "mooring_file")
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
        row, invalid = {}, set()
        for name, raw in record.items():
            if name not in COLUMNS or _empty(raw):
                row[name] = None
                continue
            value, issue = parse(COLUMNS[name], raw)
            if issue:
                problem(i, f"{where}, column {name!r}: {issue}")
                value = raw  # kept as given, for the record of an invalid row
                invalid.add(name)
            row[name] = value
        if not _empty(sid):
            issue = id_problem(str(sid))
            if issue:
                problem(i, f"{where}, column 'scenario_id': {issue}")
        system = row.get("system")
        if system in SYSTEMS:  # an unknown system is the cell's problem, found above
            for name, spec in COLUMNS.items():
                if system in spec.required_for and _empty(record.get(name)):
                    missing = "" if name in frame.columns else " (column missing)"
                    problem(i, f"{where}, column {name!r}: required for system={system}{missing}")
            # the checks across columns read the valid cells only (an invalid one is
            # reported above, and absent here); they resolve the files' paths in place
            valid = {k: (None if k in invalid else v) for k, v in row.items()}
            given = {k for k, v in row.items() if v is not None}
            for issue in _sea_problems(valid, system, path, given):
                problem(i, f"{where}, {issue}")
            for issue in _layout_problems(valid, system, path):
                problem(i, f"{where}, {issue}")
            for issue in _mating_problems(valid, system, given, path):
                problem(i, f"{where}, {issue}")
            row.update({k: valid[k] for k in FILE_COLUMNS if valid.get(k) is not None})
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


def _resolve(row, column, path) -> str | None:
    """A file column's path made relative to the scenario file ``path`` (in place in
    ``row``), and why it cannot be read, or None."""
    file = Path(row[column])
    if not file.is_absolute():
        file = Path(path).parent / file
    row[column] = str(file)
    return None if file.is_file() else f"column {column!r}: {_file_problem(file)}"


def _file_problem(file: Path) -> str:
    """Why a named file cannot be read: missing, or not a regular file (a folder, a device
    or a FIFO, which would be read without end or wait for ever)."""
    if file.exists():
        return f"{file}: is not a regular file (expected a CSV file)"
    return f"{file}: no such file"


def _sea_problems(row, system, path, given=None):
    """What is wrong with a row's wave: a regular wave's columns, or an irregular sea's
    (its file resolved relative to the scenario file, in place). ``given``: the columns
    whose cells are not empty (a column is required only where its cell is empty)."""
    given = {k for k, v in row.items() if v is not None} if given is None else given
    from floatover_fmu.models.sea import FILE_SEAS, SEAS

    sea = row.get("sea") or "regular"
    if sea not in SEAS:  # the cell's problem, found with the other cells'
        return
    if sea == "regular":
        if system in FLOATING:
            if "wave_period" not in given:
                yield "column 'wave_period': required for system=" + system
            if "wave_height" not in given and "force_amplitude" not in given:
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
            if name not in given:
                yield f"column {name!r}: required for sea={sea}"
    if sea in FILE_SEAS:
        if "wave_file" not in given:
            yield f"column 'wave_file': required for sea={sea}"
        elif issue := _resolve(row, "wave_file", path):
            yield issue
    elif row.get("wave_file") is not None:
        yield f"column 'wave_file': only for sea={', '.join(FILE_SEAS)}"
    if ("hs_swell" in given) != ("tp_swell" in given):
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
    if dofs not in DOF_SETS:  # the cell's problem, found with the other cells'
        return
    positioned = dofs != "heave" or any(row.get(c) is not None for c in LAYOUT_COLUMNS[1:])
    if positioned and system not in FLOATING:
        yield f"columns {', '.join(LAYOUT_COLUMNS)}: for one_body and two_body, not {system}"
        return
    if row.get("dsu_file") is not None and system != "two_body":
        yield "column 'dsu_file': DSUs carry the deck of system=two_body only"
    for column in LAYOUT_COLUMNS[1:]:
        if row.get(column) is not None and (issue := _resolve(row, column, path)):
            yield issue


#: the columns of the mating operation, by what they belong to
MATING_COLUMNS = {
    "jacking": ("jacking_rate", "jacking_stroke"),
    "ballast": ("ballast_rate", "ballast_mass"),
    "start": ("start", "start_window", "start_phase"),
    "run": ("hold", "lowering", "lowering_duration", "end_clearance", "lmu_curve"),
}


def _mating_problems(row, system, given, path):
    """What is wrong with a row's operation: mating is for the two-body system, its
    columns for a mating row, each lowering's columns for that lowering, a start at a
    phase for a regular wave, and the LMU curve's file (resolved relative to the scenario
    file, in place, and read)."""
    operation = row.get("operation") or "snapshot"
    mine = [c for group in MATING_COLUMNS.values() for c in group]
    if operation != "mating":
        for c in mine:
            if c in given:
                yield f"column {c!r}: for operation=mating (this row is a {operation})"
        return
    if system != "two_body":
        yield f"column 'operation': mating is for system=two_body (the deck on its DSUs), not {system}"
        return
    if row.get("dofs") == "six_dof":
        yield (
            "column 'dofs': six_dof; the mating operation is in heave or heave_roll_pitch "
            "(no lowering in six DOFs yet)"
        )
        return
    lowering = row.get("lowering") or "jacking"
    other = "ballast" if lowering == "jacking" else "jacking"
    for c in MATING_COLUMNS[other]:
        if c in given:
            yield f"column {c!r}: for lowering={other} (this row lowers by {lowering})"
    if row.get("start") == "phase" and (row.get("sea") or "regular") != "regular":
        yield "column 'start': 'phase' needs a regular wave; use max_wave or time"
    if row.get("start_window") is not None and row.get("start") != "max_wave":
        yield "column 'start_window': for start=max_wave"
    if row.get("start_phase") is not None and row.get("start") != "phase":
        yield "column 'start_phase': for start=phase"
    if row.get("lmu_curve") is not None:
        from floatover_fmu.errors import ParameterError
        from floatover_fmu.models.mating import read_curve

        issue = _resolve(row, "lmu_curve", path)
        if issue:
            yield issue
        else:
            try:
                read_curve(row["lmu_curve"])
            except ParameterError as exc:
                yield f"column 'lmu_curve': {exc.detail}"


def _check_layout(row):
    """Build a positioned row's layout as its run will (files, plan, DSUs, heading, the
    wave's range): the problem, or None."""
    import warnings

    from floatover_fmu.errors import FloatoverError, ParameterError
    from floatover_fmu.models.layout import check
    from floatover_fmu.models.scenario import Scenario

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check(Scenario.from_row(row))
    except ParameterError as exc:
        return f"column {exc.column or 'legs_file'!r}: {exc.detail}"
    except FloatoverError as exc:
        return f"column 'sea': {exc}"
    return None


def _check_waves(rows, wheres, flagged, problem):
    """A regular wave's frequency must lie in its hydro database's range (the excitation is
    never extrapolated). Reads each database and fit a row uses, as its run will."""
    from floatover_fmu.errors import FloatoverError
    from floatover_fmu.models.assembly import heading_problem, radiation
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
        hydro = row.get("hydro") or HYDRO
        try:
            db, _ = radiation(hydro, row.get("ssm_order"), row.get("cutoff"))
        except FloatoverError as exc:
            problem(i, f"{wheres[i]}, column 'hydro': {exc}")
            continue
        if row.get("k_hydrostatic") is None and db.hydrostatic_stiffness is None:
            problem(
                i,
                f"{wheres[i]}, column 'k_hydrostatic': required: {db.source} holds no "
                "hydrostatic stiffness (a WAMIT .1 without its .hst sibling)",
            )
            continue
        reads_force = irregular or (
            row.get("force_amplitude") is None and bool(row.get("wave_height"))
        )
        if reads_force and db.excitation_force is None:
            problem(
                i,
                f"{wheres[i]}, column 'hydro': {db.source} holds no wave excitation (a WAMIT .1 "
                "without its .3 sibling): put the .3 beside it, or give force_amplitude",
            )
            continue
        if not irregular and (
            row.get("force_amplitude") is not None or row.get("wave_period") is None
        ):
            continue
        if irregular:
            issue = _sea_realisation_problem(db, row)
            if issue:
                problem(i, f"{wheres[i]}, {issue}")
            continue
        heading = row.get("wave_heading")
        problem_text = heading_problem(db, 180.0 if heading is None else heading)
        if problem_text:
            problem(i, f"{wheres[i]}, column 'wave_heading': {problem_text}")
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
        column = getattr(exc, "column", None) or "sea"
        return f"column {column!r}: {getattr(exc, 'detail', exc)}"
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
    try:  # line by line: a cell holds no line break (a quote left open ends with its line)
        table = [next(csv.reader([line], skipinitialspace=True)) for _, line in numbered]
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
