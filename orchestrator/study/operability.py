"""Operability: the allowable sea states of a float-over from LMU, DSU and impact limits.

A study (a TOML file, ``docs/operability.md``) names a base scenario, a grid of sea states
(Hs by Tp, and optionally gamma, heading and a swell), the seeds and duration of each
realisation, the exposure (the reference period TR = TPOP + TC of DNV-ST-N001) and the
limits. Every realisation is a row of an ordinary batch (``DIR/scenarios.csv``, run by
:func:`orchestrator.study.batch.run_batch` on local processes or Dask, resumable); each cell's
most probable maximum over TR comes from :mod:`orchestrator.study.extremes`; the
allowable Hs of a Tp column is the largest Hs whose every criterion's MPM (or level) is
within its limit.

Exact scaling: with no gap, linear contact laws, a sea of one spectral shape (no swell) and
the system starting from rest, the system is positively homogeneous (not in six DOFs: the
fenders' gaps, the cones' clearances and the moorings' pretension are lengths and forces
of their own): every response scales
with Hs at a fixed seed (the realisation's frequencies and phases do not depend on Hs, its
amplitudes are proportional to it). Then one Hs per column is simulated and the others
scaled; the allowable Hs is exact (utilisation is proportional to Hs), inside or outside
the grid. Otherwise the whole grid is simulated, then the crossing of utilisation 1 is
searched in Hs between the grid values that bracket it (:func:`next_hs`, rounds of batches
with the same seeds) until it is bracketed within ``hs_tolerance`` (1 % of Hs by default);
an allowable Hs outside the grid is written as a bound (``> 3``, ``< 0.5``).
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from floatover_fmu.errors import FloatoverError, ProblemsError
from floatover_fmu.files import atomic_write, write_csv
from orchestrator.study.columns import write_columns
from orchestrator.study.extremes import (
    QUANTITIES,
    SIX_DOF_QUANTITIES,
    group_statistics,
    parse_allowable,
)
from orchestrator.study.stats import MAXIMUM_COLUMN, governing_element

DEFAULT_STUDY = Path(__file__).resolve().parent / "campaigns" / "two_body_operability.toml"
#: optional grid keys beside hs and tp, in the order they name a column
#: the most seeds per cell, and realisations per study (each is a row held in memory and a
#: run of minutes: beyond them a study file is a mistake, or several studies)
MAX_SEEDS = 100_000
MAX_RUNS = 1_000_000
COLUMN_KEYS = ("tp", "gamma", "wave_heading", "hs_swell", "tp_swell", "gamma_swell")
#: ``gamma = "dnv"``: each cell's JONSWAP gamma from its Hs and Tp (DNV-RP-C205 3.5.5.5)
DNV = "dnv"
UNITS = QUANTITIES


class StudyError(ProblemsError):
    """A study file has problems; ``problems`` lists every one of them."""


@dataclass(frozen=True)
class Study:
    """A validated study (units in ``docs/operability.md``)."""

    path: Path
    base: dict
    grid: dict  # key -> list of values; hs and tp always
    seeds: int
    duration: float
    transient: float
    reference_period: float
    limits: dict
    #: the forecast factor: a number, or ``((hs, alpha), ...)`` interpolated in Hs
    alpha: float | tuple | None = None
    first_seed: int = 1
    scatter: pd.DataFrame | None = None
    scaling: bool = True
    #: the value checked against each limit: None for the MPM, or a probability of
    #: non-exceedance in the reference period (0.9: the level exceeded with 10 %)
    level: float | None = None
    #: relative tolerance of the allowable Hs found by root-finding where the responses do
    #: not scale with Hs (0: the grid, interpolated)
    hs_tolerance: float = 0.01
    #: ``(lo, hi, tp_ref)``: the realised band as omega Tp [rad], the same at every Tp, and
    #: the Tp [s] whose realisations last ``duration`` (the others in proportion to Tp): a
    #: seed's sea at one Tp is then its sea at another stretched in time, the same waves;
    #: None: each row's own band and the study's duration
    stretched_band: tuple | None = None

    @property
    def alpha_text(self) -> str:
        """The forecast factor in words (:func:`alpha_label`), "no alpha" without one."""
        return "no alpha" if self.alpha is None else alpha_label(self.alpha)

    @property
    def method_text(self) -> str:
        """How the study finds its answers, in words."""
        if self.exact_scaling:
            return "exact scaling from one Hs per Tp"
        if self.root_finding:
            return f"the grid simulated, then searched in Hs to {100 * self.hs_tolerance:g} %"
        return "every cell simulated"

    @property
    def embedded(self) -> bool:
        """Whether this is the embedded study (its limits and alpha are examples)."""
        return Path(self.path).resolve() == DEFAULT_STUDY.resolve()

    @property
    def root_finding(self) -> bool:
        """Whether the allowable Hs is searched in Hs (see :func:`next_hs`)."""
        return not self.exact_scaling and self.hs_tolerance > 0

    @property
    def columns(self) -> list[dict]:
        """Every grid column: the values of the keys other than hs, Tp varying slowest."""
        return _product(self.grid)

    @property
    def exact_scaling(self) -> bool:
        """Whether responses scale exactly with Hs (see the module docstring)."""
        b = self.base
        return (
            self.scaling
            and b.get("gamma") != DNV  # gamma changes with Hs: the sea's shape does too
            and float(b.get("gap") or 0.0) == 0.0
            and _legs_without_gap(b)
            and "hs_swell" not in self.grid
            and b.get("hs_swell") is None
            and float(b.get("z0") or 0.0) == 0.0
            and float(b.get("v0") or 0.0) == 0.0
            and (b.get("sea") or "jonswap") in ("jonswap", "pierson_moskowitz")
            # six DOFs: fender gaps, cone clearances and mooring pretensions do not scale
            and b.get("dofs") != "six_dof"
        )


def _legs_without_gap(base) -> bool:
    """Whether every LMU of a legs file closes at zero gap (no file: the row's ``gap``)."""
    if not base.get("legs_file"):
        return True
    from floatover_fmu.models.layout import LEG_COLUMNS, read_table

    try:
        return all(r["gap"] == 0.0 for r in read_table(base["legs_file"], LEG_COLUMNS, "legs"))
    except Exception:  # noqa: BLE001 - the study's validation reports the file
        return False


def _range(text, name, problems):
    """``"START:STOP:STEP"``: the values from START to STOP (included) every STEP."""
    try:
        start, stop, step = (float(v) for v in text.split(":"))
    except ValueError:
        problems.append(f'[grid] {name}: {text!r}: expected a list or "START:STOP:STEP"')
        return []
    if not all(math.isfinite(v) for v in (start, stop, step)) or step <= 0 or stop < start:
        problems.append(f"[grid] {name}: {text!r}: expected finite START <= STOP and STEP > 0")
        return []
    n = math.floor((stop - start) / step + 1e-9)
    if n > MAX_RUNS:
        problems.append(f"[grid] {name}: {text!r} holds {n + 1:,} values")
        return []
    return [round(start + i * step, 12) for i in range(n + 1)]


def _number_list(value, name, problems, *, positive=True):
    if isinstance(value, str):
        value = _range(value, name, problems)
        if not value:
            return []
    values = value if isinstance(value, list) else [value]
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            problems.append(f"[grid] {name}: {v!r} is not a number")
        elif positive and v <= 0:
            problems.append(f"[grid] {name}: {v!r} must be > 0")
        else:
            out.append(float(v))
    if not values:
        problems.append(f"[grid] {name}: the list is empty")
    return sorted(set(out))


def read_study(path) -> Study:
    """Read and validate a study file; StudyError lists every problem at once."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudyError(path, ["no such file"]) from None
    except IsADirectoryError:
        raise StudyError(path, ["is a folder; expected a study TOML file"]) from None
    except UnicodeDecodeError:
        raise StudyError(path, ["is not UTF-8 text"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(path, [f"is not valid TOML ({exc})"]) from None
    problems = []
    known = {
        "base",
        "grid",
        "seeds",
        "first_seed",
        "duration",
        "transient",
        "exposure",
        "limits",
        "scatter",
        "scaling",
        "level",
        "hs_tolerance",
        "common_tp",
    }
    for key in data:
        if key not in known:
            problems.append(f"{key!r}: unknown key (expected {', '.join(sorted(known))})")
    base = _base(data.get("base"), path, problems)
    grid_in = data.get("grid")
    grid = {}
    if not isinstance(grid_in, dict):
        problems.append("[grid]: missing (give hs and tp lists)")
    else:
        for key in grid_in:
            if key not in ("hs", *COLUMN_KEYS):
                problems.append(
                    f"[grid] {key}: unknown key (expected hs, {', '.join(COLUMN_KEYS)})"
                )
        for key in ("hs", "tp"):
            if key not in grid_in:
                problems.append(f"[grid] {key}: missing (a list of values)")
        for key, value in grid_in.items():
            if key in ("hs", *COLUMN_KEYS):
                grid[key] = _number_list(value, key, problems, positive=key != "wave_heading")
    seeds = data.get("seeds", 10)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= MAX_SEEDS:
        problems.append(f"seeds: {seeds!r} must be a whole number from 1 to {MAX_SEEDS:,}")
    first_seed = data.get("first_seed", 1)
    if isinstance(first_seed, bool) or not isinstance(first_seed, int) or first_seed < 0:
        problems.append(f"first_seed: {first_seed!r} must be a whole number >= 0")
    duration = _positive(data, "duration", 3600.0, problems)
    transient = _positive(data, "transient", 300.0, problems, zero=True)
    exposure = data.get("exposure", {})
    reference, alpha = 3 * 3600.0, None
    if not isinstance(exposure, dict):
        problems.append("[exposure]: expected a table with tpop and tc [h]")
    else:
        for key in exposure:
            if key not in ("tpop", "tc", "tc_reason", "alpha"):
                problems.append(
                    f"[exposure] {key}: unknown key (expected tpop, tc, tc_reason, alpha)"
                )
        tpop = _positive(exposure, "tpop", 2.0, problems, where="[exposure] ")
        # TR = TPOP + TC with a contingency: tc = 0 only with the reason written down
        reason = exposure.get("tc_reason")
        if reason is not None and (not isinstance(reason, str) or not reason.strip()):
            problems.append("[exposure] tc_reason: expected a text (why there is no contingency)")
        if exposure.get("tc", 1.0) == 0 and not reason:
            problems.append(
                "[exposure] tc: 0 h leaves TR = TPOP with no contingency; expected tc > 0 [h], "
                'or tc_reason = "..." saying why there is none'
            )
            tc = None
        else:
            tc = _positive(exposure, "tc", 1.0, problems, where="[exposure] ", zero=True)
        if tpop is not None and tc is not None:
            reference = 3600.0 * (tpop + tc)
        if "alpha" in exposure:
            alpha = _alpha(exposure["alpha"], problems)
    limits = {}
    raw = data.get("limits")
    if not isinstance(raw, dict) or not raw:
        problems.append(f"[limits]: give at least one of {', '.join(QUANTITIES)}")
    else:
        for key, value in raw.items():
            if key not in QUANTITIES:
                problems.append(
                    f"[limits] {key}: unknown criterion (expected one of {', '.join(QUANTITIES)})"
                )
            elif (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value <= 0
            ):
                problems.append(f"[limits] {key}: {value!r} must be a number > 0 [{UNITS[key]}]")
            else:
                limits[key] = float(value)
    if base.get("system") == "one_body" and "dsu_force" in limits:
        problems.append(
            '[limits] dsu_force: the one-body system has no DSU (use system = "two_body")'
        )
    for key in SIX_DOF_QUANTITIES:
        if key in limits and base.get("dofs") != "six_dof":
            problems.append(
                f"[limits] {key}: a six-DOF criterion; the base has dofs = "
                f'{base.get("dofs") or "heave"!r} (use dofs = "six_dof")'
            )
    scatter = _scatter(data.get("scatter"), path, problems)
    level = data.get("level", "mpm")
    if level == "mpm":
        level = None
    elif isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level < 1:
        problems.append(
            f'level: {level!r}: expected "mpm" or a probability of non-exceedance in (0, 1)'
        )
        level = None
    else:
        level = float(level)
    hs_tolerance = data.get("hs_tolerance", 0.01)
    if (
        isinstance(hs_tolerance, bool)
        or not isinstance(hs_tolerance, (int, float))
        or not 0 <= hs_tolerance <= 0.5
    ):
        problems.append(
            f"hs_tolerance: {hs_tolerance!r}: expected a fraction of Hs in [0, 0.5] (0: the "
            "grid interpolated, no search)"
        )
        hs_tolerance = 0.01
    scaling = data.get("scaling", True)
    if not isinstance(scaling, bool):
        problems.append(f"scaling: {scaling!r} must be true or false")
    if not problems:
        # the realisations are listed before any runs: bound them (and the study's time)
        count = seeds * len(grid["hs"])  # at most (exact scaling runs one Hs per column)
        for key in COLUMN_KEYS:
            count *= len(grid.get(key, [0]))
        if count > MAX_RUNS:
            problems.append(
                f"[grid] and seeds: up to {count:,} realisations, more than the {MAX_RUNS:,} a study "
                "may hold; split it into several studies"
            )
    if not problems and duration is not None:
        if duration < 10 * max(grid["tp"]):
            problems.append(
                f"duration: {duration:g} s is shorter than 10 tp = {10 * max(grid['tp']):g} s"
            )
    common_tp = data.get("common_tp", True)
    if not isinstance(common_tp, bool):
        problems.append(f"common_tp: {common_tp!r} must be true or false")
    band = None
    if not problems and common_tp:
        band = stretched_band(base, grid)
    if not problems:
        problems += _check_rows(path, base, grid, duration, transient, band)
    if problems:
        raise StudyError(path, problems)
    return Study(
        path,
        base,
        grid,
        seeds,
        duration,
        transient,
        reference,
        limits,
        alpha,
        first_seed,
        scatter,
        scaling,
        level,
        float(hs_tolerance),
        band,
    )


def _alpha(value, problems):
    """``alpha``: one number in (0, 1], or a table ``[[hs, alpha], ...]`` over Hs [m]
    (increasing Hs; linear between its rows, the end values beyond them)."""

    def fraction(v):
        return not isinstance(v, bool) and isinstance(v, (int, float)) and 0 < v <= 1

    if fraction(value):
        return float(value)
    if not isinstance(value, list) or not value:
        problems.append(
            f"[exposure] alpha: {value!r}: expected a number in (0, 1] or a table "
            "[[hs, alpha], ...]"
        )
        return None
    rows = []
    for i, row in enumerate(value, start=1):
        ok = (
            isinstance(row, list)
            and len(row) == 2
            and not isinstance(row[0], bool)
            and isinstance(row[0], (int, float))
            and math.isfinite(row[0])
            and row[0] > 0
            and fraction(row[1])
        )
        if not ok:
            problems.append(
                f"[exposure] alpha row {i}: {row!r}: expected [hs > 0 m, alpha in (0, 1]]"
            )
            return None
        if rows and row[0] <= rows[-1][0]:
            problems.append(
                f"[exposure] alpha row {i}: hs {row[0]!r} m does not follow {rows[-1][0]!r} m "
                "(expected increasing hs)"
            )
            return None
        rows.append((float(row[0]), float(row[1])))
    return tuple(rows)


def alpha_at(alpha, hs) -> float:
    """The forecast factor at ``hs`` [m] of a study's ``alpha`` (a number or a table)."""
    if isinstance(alpha, tuple):
        h, a = np.array(alpha).T
        return float(np.interp(hs, h, a))
    return float(alpha)


def alpha_label(alpha) -> str:
    """``alpha = 0.8``, or ``alpha(Hs) from a table of N rows``."""
    if isinstance(alpha, tuple):
        lo = min(a for _, a in alpha)
        hi = max(a for _, a in alpha)
        return f"alpha(Hs) {lo:g} to {hi:g}, table"
    return f"alpha = {alpha:g}"


def _positive(table, key, default, problems, *, where="", zero=False):
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        problems.append(f"{where}{key}: {value!r} is not a number")
        return None
    if value < 0 or (value == 0 and not zero):
        problems.append(f"{where}{key}: {value!r} must be {'>= 0' if zero else '> 0'}")
        return None
    return float(value)


def _base(raw, path, problems) -> dict:
    """The base scenario: inline keys, or a row of a scenario CSV (``scenarios``, ``id``)."""
    from orchestrator.scenario.schema import COLUMNS, find, read_scenarios

    if raw is None:
        problems.append("[base]: missing (inline scenario columns, or scenarios and id)")
        return {}
    if not isinstance(raw, dict):
        problems.append("[base]: expected a table")
        return {}
    if "scenarios" in raw:
        csv = Path(raw["scenarios"])
        csv = csv if csv.is_absolute() else path.parent / csv
        if "id" not in raw:
            problems.append("[base] id: the scenario_id of the row in scenarios")
            return {}
        try:
            row = dict(find(read_scenarios(csv), raw["id"], csv))
        except FloatoverError as exc:
            problems.append(f"[base]: {exc}")
            return {}
        return {k: v for k, v in row.items() if v is not None and k != "scenario_id"}
    out = {}
    for key, value in raw.items():
        if key not in COLUMNS or key == "scenario_id":
            problems.append(f"[base] {key}: not a scenario column (see scenarios/README.md)")
            continue
        out[key] = value
    if isinstance(out.get("gamma"), str) and out["gamma"] != DNV:
        problems.append(f'[base] gamma: {out["gamma"]!r}: expected a number >= 1 or "{DNV}"')
    if "wave_file" in out:
        f = Path(out["wave_file"])
        out["wave_file"] = str(f if f.is_absolute() else path.parent / f)
    if "system" not in out:
        problems.append("[base] system: missing (one_body or two_body)")
    return out


def _scatter(raw, path, problems):
    if raw is None:
        return None
    if not isinstance(raw, dict) or "file" not in raw:
        problems.append("[scatter] file: the scatter diagram CSV (columns hs, tp, occurrence)")
        return None
    csv = Path(raw["file"])
    csv = csv if csv.is_absolute() else path.parent / csv
    try:
        frame = pd.read_csv(csv, comment="#")
    except (OSError, ValueError) as exc:
        problems.append(f"[scatter] file {csv}: cannot be read ({exc})")
        return None
    missing = [c for c in ("hs", "tp", "occurrence") if c not in frame.columns]
    if missing:
        problems.append(
            f"[scatter] file {csv}: no column {', '.join(missing)} (expected hs, tp, occurrence)"
        )
        return None
    for c in ("hs", "tp", "occurrence"):
        values = pd.to_numeric(frame[c], errors="coerce")
        bad = values.isna() | ~np.isfinite(values)
        if bad.any():
            line = int(np.flatnonzero(bad.to_numpy())[0]) + 2
            problems.append(
                f"[scatter] file {csv} line {line} column {c}: {frame[c].iloc[line - 2]!r} is not a number"
            )
            return None
        frame[c] = values
    if (frame["occurrence"] < 0).any():
        problems.append(f"[scatter] file {csv}: column occurrence must be >= 0")
        return None
    if not frame["occurrence"].sum() > 0:
        problems.append(
            f"[scatter] file {csv}: the occurrences sum to {frame['occurrence'].sum():g}; expected a positive total"
        )
        return None
    return frame


def _check_rows(path, base, grid, duration, transient, band=None) -> list[str]:
    """Validate the study's scenarios as a scenario file would be (the base at the grid's
    corners: each Tp with the largest Hs), naming the study."""
    from orchestrator.scenario.schema import validate_rows

    rows = []
    for column in _product(grid):
        rows.append(_row(base, {**column, "hs": max(grid["hs"])}, 1, duration, transient, band))
    frame = pd.DataFrame(rows, dtype=object)
    _, problems = validate_rows(frame, path)
    out = []
    for _, message in problems:
        message = (
            message.split(", ", 1)[1] if message.startswith("row ") and ", " in message else message
        )
        out.append(f"[base] with the grid: {message}")
    return sorted(set(out))


def _product(grid):
    keys = [k for k in COLUMN_KEYS if k in grid]
    return [dict(zip(keys, v, strict=True)) for v in itertools.product(*(grid[k] for k in keys))]


def _database_range(base) -> tuple[float, float]:
    """The frequency range [rad/s] of the base scenario's hydro database."""
    positioned = (base.get("dofs") or "heave") != "heave" or any(
        base.get(k) for k in ("legs_file", "dsu_file")
    )
    if positioned:
        from floatover_fmu.hydro.multidof import read_multidof
        from floatover_fmu.models.layout import hydro_name

        omega = read_multidof(hydro_name(base)).omega
    else:
        from floatover_fmu.hydro.load import load_database

        omega = load_database(base.get("hydro") or "barge").omega
    return float(omega[0]), float(omega[-1])


def stretched_band(base, grid) -> tuple | None:
    """The band ``(lo, hi)`` as omega Tp [rad] that every Tp of the grid realises, with the
    grid's smallest Tp (whose realisations last the study's duration), or None
    where it does not apply (a sea other than JONSWAP or Pierson-Moskowitz, a swell, a band
    given in the base). It is the intersection over the grid's Tp of each Tp's own band (the
    99.9 % band of the spectrum at the largest Hs, clipped to the database's range) in
    omega Tp: a self-similar spectrum's band is one interval in omega Tp, so what is clipped
    is the clipping of the grid's extreme Tp, the same fraction of the energy at every Tp."""
    from floatover_fmu.models.sea import spectral_sea

    sea = base.get("sea") or "jonswap"
    if (
        sea not in ("jonswap", "pierson_moskowitz")
        or "hs_swell" in grid
        or base.get("hs_swell") is not None
        or base.get("omega_min") is not None
        or base.get("omega_max") is not None
    ):
        return None
    try:
        db_lo, db_hi = _database_range(base)
    except FloatoverError:
        return None  # the study's validation names the database
    lo, hi = 0.0, math.inf
    gammas = grid.get("gamma", [base.get("gamma", 3.3)])
    for tp in grid["tp"]:
        for gamma in gammas:
            g = 1.0 if gamma == DNV else float(gamma)  # a band of the widest shape
            a, b = spectral_sea(sea, max(grid["hs"]), tp, g).band()
            lo, hi = max(lo, max(a, db_lo) * tp), min(hi, min(b, db_hi) * tp)
    return (lo, hi, min(grid["tp"])) if lo < hi else None


def _row(base, cell, seed, duration, transient, band=None) -> dict:
    row = {
        "sea": "jonswap",
        **base,
        **cell,
        "seed": seed,
        "duration": duration,
        "transient": transient,
    }
    if band is not None:  # the same components in omega Tp, the same waves, at every Tp
        row["omega_min"], row["omega_max"] = band[0] / row["tp"], band[1] / row["tp"]
        stretch = row["tp"] / band[2]
        row["duration"], row["transient"] = duration * stretch, transient * stretch
    if row.get("gamma") == DNV:  # DNV-RP-C205's gamma of the cell's Hs and Tp
        from floatover_fmu.models.sea import dnv_gamma

        row["gamma"] = dnv_gamma(row["hs"], row["tp"])
    row["scenario_id"] = cell_id(cell) + f"_s{seed}"
    for key in ("wave_height", "wave_period", "n_periods", "transient_periods"):
        row.pop(key, None)
    return row


def cell_id(cell) -> str:
    """``tp12_hs1.5``: a cell's keys and values as a safe name."""
    names = {"wave_heading": "dir", "hs_swell": "hss", "tp_swell": "tps", "gamma_swell": "gs"}
    parts = [f"{names.get(k, k)}{v:g}" for k, v in cell.items() if k != "hs"]
    if "hs" in cell:
        parts.append(f"hs{cell['hs']:g}")
    return "_".join(parts)


# -- the study's scenarios ----------------------------------------------------------------
def scenario_rows(study: Study) -> list[dict]:
    """Every realisation the study simulates: with exact scaling one Hs per column (the
    largest), else the whole grid; the same seeds in every cell (common random numbers)."""
    hs_values = [max(study.grid["hs"])] if study.exact_scaling else study.grid["hs"]
    return [
        row for column in study.columns for hs in hs_values for row in _seed_rows(study, column, hs)
    ]


def _seed_rows(study: Study, column, hs) -> list[dict]:
    """The rows of one cell: the column at ``hs`` with each of the study's seeds."""
    return [
        _row(
            study.base,
            {**column, "hs": hs},
            study.first_seed + k,
            study.duration,
            study.transient,
            study.stretched_band,
        )
        for k in range(study.seeds)
    ]


def _in_column(frame, column):
    """The rows of ``frame`` (realisations or cells) in one grid column."""
    sel = np.ones(len(frame), bool)
    for key, value in column.items():
        sel &= np.isclose(pd.to_numeric(frame[key]).to_numpy(float), value)
    return frame[sel]


def write_scenarios(study: Study, path) -> Path:
    """The study's realisations as a scenario CSV (written atomically)."""
    return _write_rows(scenario_rows(study), path)


def _write_rows(rows, path) -> Path:
    frame = pd.DataFrame(rows)
    cols = ["scenario_id"] + [c for c in frame.columns if c != "scenario_id"]
    atomic_write(path, lambda tmp: frame[cols].to_csv(tmp, index=False, float_format="%.17g"))
    return Path(path)


# -- cells and the allowable Hs ---------------------------------------------------------
def cell_statistics(study: Study, summary: pd.DataFrame) -> pd.DataFrame:
    """cells.csv: per grid cell and criterion the MPM over TR with its bounds, the
    probability of exceeding the limit, the value checked (the MPM, or the study's level of
    non-exceedance probability) and the utilisation value / limit with its bounds."""
    ok = summary[summary["status"] == "ok"]
    failed = summary[summary["status"] != "ok"]
    if len(failed):
        sid = failed["scenario_id"].iloc[0]
        raise StudyError(study.path, [f"realisation {sid} failed: {failed['error'].iloc[0]}"])
    records = []
    for column in study.columns:
        sims = _in_column(ok, column)
        simulated = sorted({round(float(h), 9) for h in pd.to_numeric(sims["hs"])})
        for hs in study.grid["hs"] if study.exact_scaling else simulated:
            if study.exact_scaling:
                ref = max(study.grid["hs"])
                rows, factor, method = sims, hs / ref, f"scaled from hs = {ref:g} m"
            else:
                rows = sims[np.isclose(pd.to_numeric(sims["hs"]).to_numpy(float), hs)]
                factor, method = 1.0, "simulated"
            for q, limit in study.limits.items():
                maxima = pd.to_numeric(rows[MAXIMUM_COLUMN[q]], errors="coerce").fillna(0.0)
                maxima = maxima.to_numpy(float) * factor
                stats = group_statistics(
                    maxima,
                    np.array([]),
                    rows["duration"].to_numpy(float),
                    study.reference_period,
                    limit=limit,
                    level=study.level,
                )
                value, lo, hi = (
                    (stats["mpm"], stats["mpm_lo"], stats["mpm_hi"])
                    if study.level is None
                    else (stats["level_value"], stats["level_lo"], stats["level_hi"])
                )
                records.append(
                    {
                        **column,
                        "hs": hs,
                        "criterion": q,
                        "element": governing_element(rows, q, maxima),
                        "n_seeds": len(rows),
                        "n_with_contact": int(np.count_nonzero(maxima > 0)),
                        "mpm": stats["mpm"],
                        "mpm_lo": stats["mpm_lo"],
                        "mpm_hi": stats["mpm_hi"],
                        "limit": limit,
                        "level": "mpm" if study.level is None else study.level,
                        "value": value,
                        "p_exceed": stats["p_exceed"],
                        "utilisation": value / limit,
                        "utilisation_lo": lo / limit,
                        "utilisation_hi": hi / limit,
                        "flag": stats["flag"],
                        "method": method,
                    }
                )
    return pd.DataFrame(records)


def _crossing(hs, u):
    """The Hs where a utilisation curve first exceeds 1, linear between grid points:
    ``(value, bound)`` with bound ``""``, ``">"`` (all within) or ``"<"`` (none)."""
    hs, u = np.asarray(hs, float), np.asarray(u, float)
    u = np.where(np.isnan(u), np.inf, u)  # no estimate: not allowed
    over = np.flatnonzero(u > 1.0)
    if not over.size:
        return float(hs[-1]), ">"
    i = int(over[0])
    if i == 0:
        return float(hs[0]), "<"
    h0, h1, u0, u1 = hs[i - 1], hs[i], u[i - 1], u[i]
    if not np.isfinite(u1):
        return float(h0), ""
    return float(h0 + (1.0 - u0) / (u1 - u0) * (h1 - h0)), ""


def allowable(study: Study, cells: pd.DataFrame) -> pd.DataFrame:
    """operability.csv: per grid column the allowable Hs, its bounds and the governing
    criterion (and the forecast limit alpha x Hs when alpha is given)."""
    records = []
    keys = [k for k in COLUMN_KEYS if k in study.grid]
    for column in study.columns:
        c = _in_column(cells, column)
        record = dict(column)
        if study.exact_scaling:
            # utilisation is proportional to Hs: U(hs) = u_ref hs / hs_ref, exactly
            ref = max(study.grid["hs"])
            at = c[np.isclose(c["hs"], ref)].set_index("criterion")
            values = {}
            for col, name in (
                ("utilisation", ""),
                ("utilisation_hi", "_lo"),
                ("utilisation_lo", "_hi"),
            ):
                u = at[col]
                if u.isna().all():  # a bound with too few contacts (one seed): unknown
                    values[name] = (math.nan, "")
                    continue
                worst = u.idxmax()
                values[name] = (ref / u[worst] if u[worst] > 0 else math.inf, worst)
            value, governing = values[""]
            record.update(
                allowable_hs=_fmt(value),
                allowable_hs_lo=_fmt(values["_lo"][0]),
                allowable_hs_hi=_fmt(values["_hi"][0]),
                governing=governing,
                governing_element=at["element"].get(governing, "") if governing else "",
                **{
                    f"allowable_hs_{q}": _fmt(ref / u if u > 0 else math.inf)
                    for q, u in at["utilisation"].dropna().items()
                },
                method="exact scaling",
            )
            numeric = value
        else:
            hs = sorted(c["hs"].unique())
            result = {}
            for col in ("utilisation", "utilisation_hi", "utilisation_lo"):
                table = c.pivot(index="hs", columns="criterion", values=col).reindex(hs)
                worst = table.max(axis=1)
                result[col] = (*_crossing(hs, worst.to_numpy()), table)
            value, bound, table = result["utilisation"]
            numeric = value
            # the governing criterion: the highest utilisation at the allowable Hs
            at = {q: float(np.interp(value, hs, table[q].fillna(np.inf).to_numpy())) for q in table}
            governing = max(at, key=at.get)
            mine = c[c["criterion"] == governing]
            nearest = mine.iloc[int(np.argmin(np.abs(mine["hs"].to_numpy(float) - value)))]
            record.update(
                allowable_hs=_fmt(value, bound),
                allowable_hs_lo=_fmt(*result["utilisation_hi"][:2]),
                allowable_hs_hi=_fmt(*result["utilisation_lo"][:2]),
                governing=governing,
                governing_element=nearest["element"],
                **{f"allowable_hs_{q}": _fmt(*_crossing(hs, table[q].to_numpy())) for q in table},
                method=_search_method(study, hs, table.max(axis=1).to_numpy()),
            )
        if study.alpha is not None:
            bound = (
                parse_allowable(record["allowable_hs"])[1]
                if record["allowable_hs"] != "inf"
                else ""
            )
            factor = alpha_at(study.alpha, numeric) if math.isfinite(numeric) else math.nan
            record["alpha"] = factor
            record["forecast_limit"] = _fmt(factor * numeric, bound)
        record["_value"] = numeric
        records.append(record)
    frame = pd.DataFrame(records)
    return frame[[*keys, *[c for c in frame.columns if c not in keys]]]


#: the most rounds of the search in Hs (each one batch of every unfinished column's seeds)
MAX_ROUNDS = 8


def next_hs(hs, u, tolerance) -> list[float]:
    """The Hs values to simulate next in one column: ``hs`` sorted, ``u`` the largest
    utilisation at each (NaN: no estimate, taken as over). Empty when the crossing U = 1 is
    bracketed within ``tolerance`` (relative to the lower end), or lies outside the values
    (above or below the range searched, said as a bound).

    The secant of the bracket's ends in log U over log Hs (in U where the lower end has no
    contact) gives s; two points s -+ 0.45 tolerance s (kept inside
    the bracket) are simulated together, so that a smooth utilisation brackets the root
    within the tolerance in one round and any other shrinks the bracket."""
    hs, u = np.asarray(hs, float), np.asarray(u, float)
    u = np.where(np.isnan(u), np.inf, u)
    over = np.flatnonzero(u > 1.0)
    if not over.size or over[0] == 0:
        return []
    i = int(over[0])
    h0, h1, u0, u1 = hs[i - 1], hs[i], u[i - 1], u[i]
    if h1 - h0 <= tolerance * h0:
        return []
    if not np.isfinite(u1):
        s = 0.5 * (h0 + h1)
    elif u0 > 0:  # the secant in log U over log Hs: exact for a power law U = a Hs^p
        s = h0 * (h1 / h0) ** (-math.log(u0) / math.log(u1 / u0))
    else:  # no contact at h0: the secant in U
        s = h0 + (1.0 - u0) / (u1 - u0) * (h1 - h0)
    half = 0.45 * tolerance * s  # the pair spans 0.9 tolerance: a bracket within it
    inner = 0.05 * (h1 - h0)
    points = [min(max(p, h0 + inner), h1 - inner) for p in (s - half, s + half)]
    return sorted({round(p, 4) for p in points} - {round(h, 4) for h in hs})


def _search_method(study, hs, u) -> str:
    if not study.root_finding:
        return "grid interpolation"
    if next_hs(hs, u, study.hs_tolerance):
        return f"root-finding, not converged in {MAX_ROUNDS} rounds ({len(hs)} Hs)"
    return f"root-finding to {100 * study.hs_tolerance:g} % ({len(hs)} Hs)"


def _fmt(value, bound=""):
    if math.isnan(value):
        return ""
    if math.isinf(value):
        return "inf"
    text = f"{value:.4g}"
    return f"{bound} {text}" if bound else text


def _widths(values) -> float:
    """A scatter axis's bin width: the smallest spacing of its centres (0 for one)."""
    steps = np.diff(np.unique(np.asarray(values, float)))
    return float(steps.min()) if steps.size else 0.0


def scatter_operability(study: Study, table: pd.DataFrame) -> tuple[float, pd.DataFrame]:
    """The percentage of the scatter diagram's occurrence that is operable. The limit is
    the forecast limit (alpha applied) where the study has an alpha, else the allowable Hs,
    linear in Tp between the grid's columns (a bound counts as its value). A bin counts by
    its full extent: its centres give the widths (the smallest spacing of each axis), and it
    is operable when its Tp extent lies inside the grid's Tp range and its upper Hs edge is
    at most the lowest limit over its Tp extent. Uses the first column of each Tp when other
    grid keys vary."""
    scatter = study.scatter.copy()
    per_tp = table.drop_duplicates("tp").sort_values("tp")
    tps = per_tp["tp"].to_numpy(float)
    column = "forecast_limit" if "forecast_limit" in per_tp else "allowable_hs"
    limit = np.array([parse_allowable(v)[0] if v != "inf" else np.inf for v in per_tp[column]])
    limit = np.where(np.isinf(limit), 1e9, limit)
    dh, dtp = _widths(scatter["hs"]), _widths(scatter["tp"])
    lo, hi = scatter["tp"] - dtp / 2, scatter["tp"] + dtp / 2
    inside = (lo >= tps.min() - 1e-9) & (hi <= tps.max() + 1e-9)
    lowest = []
    for a, b in zip(lo, hi, strict=True):  # piecewise linear: its least at an end or a node
        points = np.concatenate([[a, b], tps[(tps > a) & (tps < b)]])
        lowest.append(float(np.interp(points, tps, limit).min()))
    scatter["hs_upper"] = scatter["hs"] + dh / 2
    scatter["limit_hs"] = np.where(inside, lowest, np.nan)
    scatter["limit_from"] = column
    scatter["operable"] = inside & (scatter["hs_upper"] <= scatter["limit_hs"] + 1e-12)
    percent = (
        100.0 * scatter.loc[scatter["operable"], "occurrence"].sum() / scatter["occurrence"].sum()
    )
    return float(percent), scatter


# -- the whole study ----------------------------------------------------------------------
def run_study(
    study: Study,
    out,
    *,
    jobs=1,
    scheduler=None,
    resume=False,
    plot=True,
    progress=True,
    keep_records=False,
) -> dict:
    """Run a study into ``out``: the realisations as a batch, then cells.csv,
    operability.csv, the figure and study.json. Returns study.json's content. The
    realisations stream: each leaves its summary row, ``runs/ID.json`` and its rows of
    ``elements.csv``, and no NetCDF record unless ``keep_records`` (a study reads the
    maxima only; ``floatover stats`` on the folder needs the records)."""
    from orchestrator.study.batch import run_batch

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = scenario_rows(study)
    csv = _write_rows(rows, out / "scenarios.csv")

    def realised(resume):
        """The study's realisations so far, as a batch (resumed: only the new ones run)."""
        summary = run_batch(
            csv,
            out,
            jobs=jobs,
            scheduler=scheduler,
            resume=resume,
            progress=progress,
            records=keep_records,
        )
        return summary, cell_statistics(study, summary)

    summary, cells = realised(resume)
    for _ in range(MAX_ROUNDS if study.root_finding else 0):
        added = []
        for column in study.columns:
            worst = _in_column(cells, column).groupby("hs")["utilisation"].max()
            for hs in next_hs(worst.index, worst.to_numpy(), study.hs_tolerance):
                added += _seed_rows(study, column, hs)
        if not added:
            break
        rows += added  # the rounds are a function of the results: a resumed study repeats them
        _write_rows(rows, csv)
        summary, cells = realised(True)
    write_csv(out / "cells.csv", cells, index=False)
    table = allowable(study, cells)
    write_csv(out / "operability.csv", table.drop(columns="_value"), index=False)
    result = {
        "study": str(study.path),
        "realisations": len(summary),
        "exact_scaling": study.exact_scaling,
        "reference_period_s": study.reference_period,
        "limits": study.limits,
        "allowable_hs": dict(
            zip(table["tp"].map(lambda v: f"{v:g}"), table["allowable_hs"], strict=False)
        ),
    }
    if study.scatter is not None:
        percent, bins = scatter_operability(study, table)
        write_csv(out / "scatter_operability.csv", bins, index=False)
        result["operable_percent"] = percent
    if plot:
        from orchestrator.study.plotting import plot_operability

        result["figure"] = str(plot_operability(study, cells, table, out / "operability.png"))
    atomic_write(out / "study.json", lambda tmp: Path(tmp).write_text(json.dumps(result, indent=2)))
    write_columns(out)
    return result
