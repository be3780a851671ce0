"""``floatover report DIR``: one self-contained HTML file to hand over.

A batch, statistics or operability folder becomes ``DIR/report.html``: the inputs (the
scenario rows or the study file), the basis (each hydro database with its sha256, the
mass properties, the radiation fit's report, the elements and their layout, the seas and,
for a study, TR, the level, alpha and gamma), the results per scenario and per element
with a unit in every header, the figures (PNG, embedded), the provenance (version, FMU
hashes, the commands that made the folder) and what the model does not include. The page
is rendered by jinja2 from ``templates/report.html.j2``; it needs no network and no
script to be read.
"""

from __future__ import annotations

import base64
import json
import math
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from floatover_fmu.errors import FloatoverError
from floatover_fmu.files import atomic_write, read_csv
from orchestrator.study.columns import describe

TEMPLATES = Path(__file__).resolve().parent / "templates"
#: what the model does not include: one file, listed in the README and shown in the report
LIMITATIONS = TEMPLATES / "limitations.md"
#: the commands that made a folder, one line each (written by the CLI)
COMMANDS = "commands.txt"
#: figures embedded at most: a batch of a thousand runs keeps its report readable
MAX_FIGURES = 60
#: summary columns the results table leaves out (the label's parts, the run's bookkeeping,
#: the statistics' and the operation's secondary figures): every other result column is shown
HIDDEN_RESULTS = (
    "period_m",
    "impacts_n",
    "impacts_per_hour",
    "heave_velocity_std",
    "deck_heave_std",
    "deck_heave_velocity_std",
    "lost_energy_fraction",
    "t_start",
    "first_contact_leg",
    "hold_impacts",
    "t_transfer_10",
    "t_transfer_90",
    "separated",
    "min_hold_clearance",
    "max_draft_change",
    "wall_time_s",
    "error",
)
#: the scenario columns that define a hull's basis (rows sharing them share a database,
#: a radiation fit and mass properties)
HULL_COLUMNS = (
    "system",
    "hydro",
    "dofs",
    "m_barge",
    "m_deck",
    "mass",
    "added_mass_inf",
    "k_hydrostatic",
    "ssm_order",
    "cutoff",
    "roll_damping_ratio",
    *(f"{a}_cog_{b}" for b in ("barge", "deck") for a in "xyz"),
    *(f"r_{a}_{b}" for b in ("barge", "deck") for a in ("roll", "pitch", "yaw")),
)
#: sea columns shown in the seas table
SEA_COLUMNS = (
    "sea",
    "wave_height",
    "wave_period",
    "hs",
    "tp",
    "gamma",
    "wave_heading",
    "hs_swell",
    "tp_swell",
    "seed",
    "n_components",
    "duration",
    "n_periods",
)


class ReportError(FloatoverError, ValueError):
    """A folder cannot be reported (the message names the folder and what it lacks)."""


def log_command(directory, argv, scenario_file=None) -> None:
    """Append a command (``argv``, the words after ``floatover``) to ``DIR/commands.txt``:
    the time, the command and the scenario file it read, tab-separated (the report's
    provenance, and how it finds the rows' files again)."""
    line = " ".join(shlex.quote(str(a)) for a in ["floatover", *argv])
    stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    source = str(Path(scenario_file).resolve()) if scenario_file else ""
    try:
        with open(Path(directory) / COMMANDS, "a") as f:
            f.write(f"{stamp}\t{line}\t{source}\n")
    except OSError:
        pass  # provenance is a courtesy: a read-only folder still gets its results


def _commands(directory: Path) -> list[tuple[str, str, str]]:
    log = directory / COMMANDS
    if not log.is_file():
        return []
    out = []
    for line in log.read_text().splitlines():
        parts = line.split("\t")
        if len(parts) == 3:
            out.append(tuple(parts))
    return out


# -- tables ---------------------------------------------------------------------------
def header(name: str) -> str:
    """A column's header with its unit: ``max_lmu_force [N]``."""
    try:
        unit = describe(name)[0]
    except KeyError:
        unit = "?"
    return f"{name} [{unit or '-'}]"


def _text(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        return f"{int(value):,}".replace(",", " ") if abs(int(value)) >= 10_000 else str(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        if v == int(v) and abs(v) < 1e6:
            return f"{int(v)}"
        return f"{v:.4g}"
    return str(value)


@dataclass
class Table:
    """A table of the page: its caption, headers with units and cells (text, and the exact
    value of a number for the reader's tools: ``data-value``)."""

    id: str
    caption: str
    headers: list
    rows: list
    numeric: list = field(default_factory=list)
    note: str = ""
    #: "results" (a unit in every header) or "basis" (a quantity, value, unit list)
    kind: str = "results"


def table(
    frame: pd.DataFrame, id: str, caption: str, note: str = "", units=None, kind="results"
) -> Table:
    """A page table of a frame, with a unit in each header (``units``: a column's unit
    where the result definitions do not hold it)."""
    units = units or {}
    frame = frame.reset_index(drop=True)
    numeric = [
        pd.api.types.is_numeric_dtype(frame[c]) and not pd.api.types.is_bool_dtype(frame[c])
        for c in frame.columns
    ]
    rows = []
    for _, r in frame.iterrows():
        cells = []
        for c, is_number in zip(frame.columns, numeric, strict=True):
            v = r[c]
            exact = repr(float(v)) if is_number and pd.notna(v) else ""
            cells.append({"text": _text(v), "value": exact})
        rows.append(cells)
    if kind == "basis":
        headers = [str(c) for c in frame.columns]
    else:
        headers = [f"{c} [{units[c]}]" if c in units else header(str(c)) for c in frame.columns]
    return Table(id, caption, headers, rows, numeric, note, kind)


def _drop_empty(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.dropna(axis=1, how="all")


# -- the folder ---------------------------------------------------------------------------
def _kinds(directory: Path) -> list[str]:
    kinds = []
    if (directory / "summary.csv").is_file():
        kinds.append("batch")
    if (directory / "stats.csv").is_file():
        kinds.append("statistics")
    if (directory / "operability.csv").is_file() and (directory / "study.json").is_file():
        kinds.append("operability")
    return kinds


def _inputs(summary: pd.DataFrame) -> pd.DataFrame:
    from floatover_fmu.models.parameters import PARAMETERS

    names = {p.name for p in PARAMETERS}
    return _drop_empty(summary[[c for c in summary.columns if c in names]])


def _basis(summary: pd.DataFrame, directory: Path) -> tuple[list[dict], Table | None]:
    """One entry per distinct hull of the rows (database and sha256, mass properties, the
    radiation fit's report), and the table of every row's elements and their layout."""
    from floatover_fmu.hydro.cache import database_sha256
    from floatover_fmu.models import layout
    from floatover_fmu.models.scenario import Scenario
    from orchestrator.scenario.schema import find, read_scenarios

    inputs = _inputs(summary)
    keys = [c for c in HULL_COLUMNS if c in inputs]
    groups = inputs.groupby(keys, dropna=False, sort=False) if keys else [((), inputs)]
    source = _scenario_file(directory)
    rows = read_scenarios(source) if source is not None else None

    def scenario(sid, values):
        if rows is not None:
            return Scenario.from_row(find(rows, sid, source))
        return Scenario.from_row({k: v for k, v in values.items() if pd.notna(v)})

    layouts: dict[str, tuple[list, list]] = {}  # scenarios with equal elements together
    for _, r in inputs.iterrows():
        sid = str(r["scenario_id"])
        try:
            items = _elements(scenario(sid, r))
        except Exception:  # noqa: BLE001, S112 - the hull's entry below says why
            continue
        key = json.dumps(items, sort_keys=True, default=str)
        layouts.setdefault(key, (items, []))[1].append(sid)
    layout_rows = [
        {"scenarios": _names(sids), **item} for items, sids in layouts.values() for item in items
    ]
    elements = (
        table(
            _drop_empty(pd.DataFrame(layout_rows)),
            "layout",
            "Elements and their layout (positions from the origin on the waterline)",
        )
        if layout_rows
        else None
    )
    out = []
    for _, group in groups:
        first = group.iloc[0]
        sid = str(first["scenario_id"])
        entry = {"scenarios": _names(group["scenario_id"]), "tables": []}
        try:
            sc = scenario(sid, first)
        except Exception as exc:  # noqa: BLE001 - the report says why, and goes on
            entry["problem"] = f"the scenario {sid} cannot be rebuilt: {exc}"
            out.append(entry)
            continue
        if sc.system not in ("one_body", "two_body", "free_decay"):
            entry["problem"] = f"{sc.system}: no hydro database (a mechanical oscillator)"
            out.append(entry)
            continue
        try:
            _hull, db, fit, derived = layout.hull(sc)
        except Exception as exc:  # noqa: BLE001
            entry["problem"] = f"the hull of {sid} cannot be built: {exc}"
            out.append(entry)
            continue
        entry["database"] = str(db.source)
        entry["sha256"] = database_sha256(db.source)
        entry["dofs"] = ", ".join(layout.DOF_SETS[sc.dofs])
        entry["tables"] += _fit_tables(fit, len(out))
        mass = _mass_properties(sc, derived)
        entry["tables"].append(
            table(
                mass,
                f"mass-{len(out)}",
                "Mass, hydrostatics and derived properties",
                kind="basis",
            )
        )
        out.append(entry)
    return out, elements


def _names(ids) -> str:
    """Scenario ids as a reader takes them in: all of a few, the first six of many."""
    ids = [str(i) for i in ids]
    return ", ".join(ids) if len(ids) <= 8 else f"{', '.join(ids[:6])} and {len(ids) - 6} more"


def _fit_tables(fit, index) -> list[Table]:
    """The radiation fit's report: the chosen order and its checks, and per kernel entry
    its errors where the fit is of several DOFs."""
    report = fit.report.as_dict()
    worst = getattr(fit.report, "worst", None)
    items = [
        ("order", report.get("order")),
        ("cut-off [rad/s]", report.get("cutoff")),
        ("IRF R²", report.get("irf_r2")),
        ("B max relative error", report.get("B_max_rel_err")),
        ("A max relative error", report.get("A_max_rel_err")),
        ("worst entry's error", worst),
        ("stable", report.get("stable")),
        ("passive", report.get("passive")),
        ("passivity enforced", report.get("passivity_enforced")),
    ]
    items = [(k, _text(v)) for k, v in items if v is not None and not isinstance(v, str)]
    out = [
        table(
            pd.DataFrame({"quantity": [k for k, _ in items], "value": [v for _, v in items]}),
            f"fit-{index}",
            "Radiation state-space fit (Kung realisation, balanced truncation)",
            kind="basis",
        )
    ]
    pairs = [p for p in report.get("pairs") or () if not p.get("zero")]
    if pairs:
        frame = pd.DataFrame(pairs)[
            ["influenced", "radiating", "irf_r2", "B_max_rel_err", "A_max_rel_err"]
        ]
        out.append(
            table(
                frame,
                f"fit-entries-{index}",
                "Radiation fit per kernel entry (errors relative, as in the fit report)",
                units={c: "-" for c in frame.columns},
            )
        )
    return out


def _mass_properties(sc, derived) -> pd.DataFrame:
    names, values, units = [], [], []

    def add(name, value, unit):
        if value is None:
            return
        names.append(name)
        values.append(_text(float(value)) if not isinstance(value, str) else value)
        units.append(unit)

    if sc.system == "two_body":
        add("m_barge", sc.m_barge, "kg")
        add("m_deck", sc.m_deck, "kg")
    else:
        add("mass", sc.body_mass if sc.dofs == "heave" else sc.m_barge + sc.m_deck, "kg")
    add("added_mass_inf (heave)", derived.get("added_mass_inf"), "kg")
    add("k_hydrostatic (heave)", derived.get("k_hydrostatic"), "N/m")
    for key, unit in (
        ("gm_roll", "m"),
        ("gm_pitch", "m"),
        ("roll_damping", "N m s/rad"),
        ("roll_natural_period", "s"),
        ("pitch_natural_period", "s"),
        ("surge_natural_period", "s"),
        ("sway_natural_period", "s"),
        ("yaw_natural_period", "s"),
    ):
        add(key, derived.get(key), unit)
    if sc.dofs != "heave":
        for body in ("barge", "deck"):
            for axis in ("x", "y", "z"):
                add(f"{axis}_cog_{body}", getattr(sc, f"{axis}_cog_{body}"), "m")
            for axis in ("roll", "pitch", "yaw"):
                add(f"r_{axis}_{body}", getattr(sc, f"r_{axis}_{body}", None), "m")
    return pd.DataFrame({"quantity": names, "value": values, "unit": units})


def _elements(sc) -> list[dict]:
    """The scenario's LMUs, DSUs and fenders with their positions and laws."""
    from floatover_fmu.models import layout

    rows = []
    if sc.positioned:
        for leg in layout.legs(sc):
            rows.append(
                {
                    "element": "lmu",
                    "name": leg.name,
                    "x": leg.x,
                    "y": leg.y,
                    "gap": leg.gap,
                    "k_lmu": leg.k_lmu,
                    "b_lmu": leg.b_lmu,
                }
            )
        if sc.system == "two_body":
            for s in layout.supports(sc):
                rows.append(
                    {
                        "element": "dsu",
                        "name": s.name,
                        "x": s.x,
                        "y": s.y,
                        "k_dsu": s.k_dsu,
                        "dsu_damping_ratio": s.damping_ratio,
                    }
                )
        if sc.dofs == "six_dof":
            for f in layout.fenders(sc):
                rows.append({"element": "fender", "name": f.name, "x": f.x, "y": f.y})
    elif sc.system in ("one_body", "two_body"):
        rows.append(
            {
                "element": "lmu",
                "name": "LMU",
                "x": 0.0,
                "y": 0.0,
                "gap": sc.gap,
                "k_lmu": sc.k_lmu,
                "b_lmu": sc.b_lmu,
            }
        )
        if sc.system == "two_body":
            rows.append(
                {
                    "element": "dsu",
                    "name": "DSU",
                    "x": 0.0,
                    "y": 0.0,
                    "k_dsu": sc.k_dsu,
                    "dsu_damping_ratio": sc.dsu_damping_ratio,
                }
            )
    return rows


def _scenario_file(directory: Path) -> Path | None:
    """The scenario CSV a folder was made from: a study's ``scenarios.csv``, else the
    file named by the batch's command in ``commands.txt``."""
    if (directory / "scenarios.csv").is_file():
        return directory / "scenarios.csv"
    for _stamp, _command, source in reversed(_commands(directory)):
        if source and Path(source).is_file():
            return Path(source)
    return None


def _figures(directory: Path) -> tuple[list[dict], int]:
    """The folder's PNG figures, top level first, then stats/ and figures/, embedded."""
    found = []
    for sub in (".", "stats", "figures"):
        found += sorted((directory / sub).glob("*.png"))
    out = []
    for path in found[:MAX_FIGURES]:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        out.append({"name": str(path.relative_to(directory)), "data": data})
    return out, max(len(found) - MAX_FIGURES, 0)


def _provenance(directory: Path) -> dict:
    from orchestrator import __version__

    out = {"version": __version__, "fmus": {}, "databases": set()}
    out["commands"] = [f"{stamp}  {command}" for stamp, command, _ in _commands(directory)]
    runs = directory / "runs"
    modes = set()
    import netCDF4

    for nc in sorted(runs.glob("*.nc"))[:200] if runs.is_dir() else []:
        try:
            with netCDF4.Dataset(nc) as ds:
                attrs = {k: ds.getncattr(k) for k in ds.ncattrs()}
        except Exception:  # noqa: BLE001, S112 - an unreadable record is not provenance
            continue
        modes.add(attrs.get("mode", ""))
        if "fmu_sha256" in attrs:
            out["fmus"].update(json.loads(attrs["fmu_sha256"]))
        if "hydro_database" in attrs:
            out["databases"].add((attrs["hydro_database"], attrs.get("hydro_sha256", "")))
    out["modes"] = ", ".join(sorted(m for m in modes if m)) or "not recorded"
    out["databases"] = sorted(out["databases"])
    return out


def _study(directory: Path) -> dict | None:
    path = directory / "study.json"
    if not path.is_file():
        return None
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ReportError(f"{path}: cannot be read ({exc})") from None
    if not isinstance(result, dict):
        raise ReportError(f"{path}: expected a JSON object, written by floatover operability")
    out = {"result": result, "text": "", "rows": []}
    study_file = Path(result.get("study", ""))
    if study_file.is_file():
        out["text"] = study_file.read_text()
        try:
            from orchestrator.study.operability import read_study

            study = read_study(study_file)
            out["rows"] = [
                ("reference period TR", f"{study.reference_period:g} s"),
                ("level", "most probable maximum" if study.level is None else f"{study.level:g}"),
                ("alpha", study.alpha_text),
                ("gamma", ", ".join(f"{g}" for g in study.grid.get("gamma", [3.3]))),
                ("seeds per cell", str(study.seeds)),
                ("realisation duration", f"{study.duration:g} s"),
                ("method", study.method_text),
                (
                    "limits",
                    ", ".join(
                        f"{k} = {v:g} {describe(k + '_mpm')[0]}" for k, v in study.limits.items()
                    ),
                ),
            ]
        except Exception as exc:  # noqa: BLE001 - the study file changed since the run
            out["rows"] = [("study file", f"cannot be read again: {exc}")]
    return out


def _limitations() -> list[str]:
    items, current = [], []
    for line in LIMITATIONS.read_text().splitlines():
        if line.startswith("- "):
            if current:
                items.append(" ".join(current))
            current = [line[2:].strip()]
        elif line.strip() and current:
            current.append(line.strip())
    if current:
        items.append(" ".join(current))
    return items


def build_context(directory) -> dict:
    """Everything the template shows, read from the folder (ReportError if it holds no
    results)."""
    directory = Path(directory)
    if not directory.is_dir():
        what = "not a folder" if directory.exists() else "no such folder"
        raise ReportError(
            f"{directory}: {what} (expected one written by floatover batch, stats or operability)"
        )
    kinds = _kinds(directory)
    if not kinds:
        raise ReportError(
            f"{directory}: holds no summary.csv, stats.csv or operability.csv (expected a "
            "folder written by floatover batch, stats or operability)"
        )
    ctx = {"title": directory.resolve().name, "kinds": kinds, "tables": {}, "basis": []}
    ctx["study"] = None
    ctx["regular_only"] = False
    ctx["created"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    summary = (
        _table(directory / "summary.csv", ("scenario_id", "status")) if "batch" in kinds else None
    )
    if summary is not None and summary.empty:
        raise ReportError(f"{directory / 'summary.csv'}: no scenario row (no run has finished)")
    if summary is not None:
        inputs = _inputs(summary)
        common = [
            c
            for c in inputs.columns
            if c != "scenario_id" and len(inputs) > 1 and inputs[c].nunique(dropna=False) == 1
        ]
        if common:
            ctx["tables"]["common"] = table(
                pd.DataFrame(
                    {
                        "column": common,
                        "value": [_text(inputs[c].iloc[0]) for c in common],
                        "unit": [describe(c)[0] for c in common],
                    }
                ),
                "common",
                "Inputs common to every row",
                kind="basis",
            )
        ctx["tables"]["inputs"] = table(
            inputs.drop(columns=common),
            "inputs",
            "Scenario rows (the inputs)" + (": the columns that differ" if common else ""),
        )
        sea_columns = [c for c in SEA_COLUMNS if c in inputs]
        irregular = "sea" in inputs and (inputs["sea"].fillna("regular") != "regular").any()
        ctx["regular_only"] = not irregular
        if sea_columns and irregular:  # a regular wave's H and T are in the inputs
            seas = inputs[["scenario_id", *sea_columns]]
            grouped = (
                seas.groupby(sea_columns, dropna=False, sort=False)["scenario_id"]
                .agg(lambda ids: _names(ids))
                .reset_index()
                .rename(columns={"scenario_id": "scenarios"})
            )
            ctx["tables"]["seas"] = table(
                grouped[["scenarios", *sea_columns]], "seas", "Sea definitions"
            )
        from orchestrator.study.batch import RESULT_COLUMNS

        shown = [c for c in RESULT_COLUMNS if c not in HIDDEN_RESULTS]
        keys = [c for c in ("scenario_id", *shown) if c in summary]
        results = _drop_empty(summary[keys])
        ctx["tables"]["results"] = table(
            results,
            "results",
            "Results per scenario (forces are "
            + (
                "totals"
                if "motion" in summary and (summary["motion"] == "mating").any()
                else "dynamic parts about the static loads"
            )
            + ")",
        )
        ok = int((summary["status"] == "ok").sum())
        ctx["counts"] = {"rows": len(summary), "ok": ok, "failed": len(summary) - ok}
        elements_path = directory / "elements.csv"
        if elements_path.is_file():
            elements = _drop_empty(_table(elements_path, ("scenario_id", "element", "name")))
            if len(elements):
                ctx["tables"]["elements"] = table(
                    elements, "elements", "Results per element (each LMU, DSU and fender)"
                )
        ctx["basis"], layout_table = _basis(summary, directory)
        if layout_table is not None:
            ctx["tables"]["layout"] = layout_table
    if "statistics" in kinds:
        stats = _drop_empty(_table(directory / "stats.csv", ()))
        ctx["tables"]["stats"] = table(
            stats, "stats", "Extreme statistics per group of realisations (stats.csv)"
        )
    if "operability" in kinds:
        ctx["tables"]["operability"] = table(
            _drop_empty(
                _table(directory / "operability.csv", ("tp", "allowable_hs"), dtype=str).pipe(
                    _numbers
                )
            ),
            "operability",
            "Allowable significant wave height per column of the grid (operability.csv)",
        )
        cells = directory / "cells.csv"
        if cells.is_file():
            ctx["tables"]["cells"] = table(
                _drop_empty(read_csv(cells)),
                "cells",
                "Utilisation per cell and criterion (cells.csv)",
            )
        ctx["study"] = _study(directory)
    ctx["figures"], ctx["figures_left_out"] = _figures(directory)
    ctx["provenance"] = _provenance(directory)
    ctx["limitations"] = _limitations()
    return ctx


def _table(path: Path, required, **kwargs) -> pd.DataFrame:
    """A results CSV of the folder; ReportError naming the file and what it lacks when it
    cannot be read or has not the columns floatover writes there."""
    try:
        frame = read_csv(path, **kwargs)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ReportError(f"{path}: cannot be read ({' '.join(str(exc).split())})") from None
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise ReportError(
            f"{path}: no column {', '.join(missing)} (expected the file floatover writes there)"
        )
    return frame


def _numbers(frame: pd.DataFrame) -> pd.DataFrame:
    """operability.csv's text cells (``> 3.5``, ``inf``) kept as text, its plain numbers
    as numbers."""
    for c in frame.columns:
        as_number = pd.to_numeric(frame[c], errors="coerce")
        if as_number.notna().sum() == frame[c].notna().sum():
            frame[c] = as_number
    return frame


def write_report(directory) -> Path:
    """Render ``DIR/report.html`` (written atomically); returns its path."""
    import jinja2

    directory = Path(directory)
    ctx = build_context(directory)
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    html = env.get_template("report.html.j2").render(**ctx)
    path = directory / "report.html"
    atomic_write(path, lambda tmp: Path(tmp).write_text(html, encoding="utf-8"))
    return path
