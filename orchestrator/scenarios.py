"""Scenario CSV files: schema, validation of a whole file, and one run per row.

The columns and their units are documented in ``scenarios/README.md``; empty cells
take the defaults listed there (Table 1 of the paper). A file is validated as a
whole and every problem is reported at once, by row, scenario id and column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from floatover_fmu.errors import FloatoverError
from floatover_fmu.models.scenario import SYSTEMS


class ScenarioError(FloatoverError, ValueError):
    """A scenario file has problems; ``problems`` lists every one of them."""

    def __init__(self, path, problems):
        self.path, self.problems = str(path), list(problems)
        head = f"{self.path}: {len(self.problems)} problem(s)"
        super().__init__(head + "".join(f"\n  {p}" for p in self.problems))


@dataclass(frozen=True)
class Column:
    """One scenario column: kind (``str``, ``float``, ``int``), lower bound, strictness."""

    kind: str = "float"
    minimum: float | None = None
    strict: bool = False
    required_for: tuple = ()
    unit: str = ""


NUM = Column
COLUMNS = {
    "scenario_id": Column("str", required_for=SYSTEMS),
    "system": Column("str", required_for=SYSTEMS),
    "hydro": Column("str"),
    "wave_height": NUM(minimum=0.0, unit="m"),
    "wave_period": NUM(minimum=0.0, strict=True, required_for=("one_body", "two_body"), unit="s"),
    "wave_phase": NUM(unit="rad"),
    "force_amplitude": NUM(minimum=0.0, required_for=("andreaus",), unit="N"),
    "added_mass_inf": NUM(minimum=0.0, unit="kg"),
    "m_barge": NUM(minimum=0.0, strict=True, unit="kg"),
    "m_deck": NUM(minimum=0.0, strict=True, unit="kg"),
    "k_hydrostatic": NUM(minimum=0.0, unit="N/m"),
    "k_lmu": NUM(minimum=0.0, unit="N/m"),
    "b_lmu": NUM(minimum=0.0, unit="N s/m"),
    "gap": NUM(minimum=0.0, unit="m"),
    "k_dsu": NUM(minimum=0.0, strict=True, unit="N/m"),
    "dsu_damping_ratio": NUM(minimum=0.0, unit="-"),
    "k_mooring": NUM(minimum=0.0, unit="N/m"),
    "c_mooring": NUM(minimum=0.0, unit="N s/m"),
    "z0": NUM(unit="m"),
    "v0": NUM(unit="m/s"),
    "n_periods": Column("int", minimum=1, unit="-"),
    "transient_periods": Column("int", minimum=0, unit="-"),
    "ssm_order": Column("int", minimum=1, unit="-"),
    "ssd": Column("str"),
    "cutoff": NUM(minimum=0.0, strict=True, unit="rad/s"),
    "mass": NUM(minimum=0.0, strict=True, unit="kg"),
    "k1": NUM(minimum=0.0, unit="N/m"),
    "k2": NUM(minimum=0.0, unit="N/m"),
    "b1": NUM(minimum=0.0, unit="N s/m"),
    "b2": NUM(minimum=0.0, unit="N s/m"),
    "delta": NUM(unit="m"),
    "omega": NUM(minimum=0.0, strict=True, required_for=("andreaus",), unit="rad/s"),
}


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
    if spec.minimum is not None:
        if spec.strict and not value > spec.minimum:
            return None, f"{raw!r} must be > {spec.minimum:g}"
        if not spec.strict and value < spec.minimum:
            return None, f"{raw!r} must be >= {spec.minimum:g}"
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
    seen = {}
    for i, record in enumerate(frame.to_dict("records")):
        line = i + 2  # the header is line 1
        sid = record.get("scenario_id")
        where = f"row {line} (scenario_id={sid})"
        row = {}
        for name, raw in record.items():
            if name not in COLUMNS or _empty(raw):
                row[name] = None
                continue
            value, issue = _check_value(name, COLUMNS[name], raw)
            if issue:
                problem(i, f"{where}, column {name!r}: {issue}")
            row[name] = value
        system = row.get("system")
        if system is not None and system not in SYSTEMS:
            problem(i, f"{where}, column 'system': {system!r} is not one of {', '.join(SYSTEMS)}")
        elif system is not None:
            for name, spec in COLUMNS.items():
                if system in spec.required_for and _empty(record.get(name)):
                    missing = "" if name in frame.columns else " (column missing)"
                    problem(i, f"{where}, column {name!r}: required for system={system}{missing}")
            if (
                system in ("one_body", "two_body")
                and _empty(record.get("wave_height"))
                and _empty(record.get("force_amplitude"))
            ):
                problem(i, f"{where}: give wave_height or force_amplitude")
        if sid is not None and not _empty(sid):
            if sid in seen:
                problem(i, f"{where}, column 'scenario_id': duplicate of row {seen[sid]}")
            seen.setdefault(sid, line)
        rows.append(row)
    return rows, problems


def read_frame(path) -> pd.DataFrame:
    """The CSV as strings (empty cells None); ScenarioError if it cannot be read."""
    path = Path(path)
    try:
        frame = pd.read_csv(
            path, dtype=str, keep_default_na=False, comment="#", skipinitialspace=True
        )
    except FileNotFoundError:
        raise ScenarioError(path, ["no such file"]) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ScenarioError(path, [f"cannot be read as CSV ({exc})"]) from None
    return frame.replace("", None)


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
