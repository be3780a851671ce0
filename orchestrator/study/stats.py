"""``floatover stats``: extreme statistics over the realisations of a batch folder."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from floatover_fmu.errors import FloatoverError
from floatover_fmu.files import read_csv, write_csv
from orchestrator.study.columns import write_columns
from orchestrator.study.extremes import (
    MATING_QUANTITIES,
    PLOT_UNITS,
    QUANTITIES,
    group_statistics,
    realisation_peaks,
)

#: summary.csv column holding each quantity's per-realisation maximum
MAXIMUM_COLUMN = {
    "lmu_force": "max_lmu_force",
    "dsu_force": "max_dsu_force",
    "impact_velocity": "max_impact_velocity",
    "penetration": "max_penetration",
    "lmu_horizontal_force": "max_lmu_horizontal_force",
    "fender_force": "max_fender_force",
}

#: the summary.csv column naming the element (leg, DSU, fender) where a run's maximum of
#: each quantity occurs
ELEMENT_COLUMN = {
    "lmu_force": "max_lmu_leg",
    "dsu_force": "max_dsu_name",
    "lmu_horizontal_force": "max_lmu_horizontal_leg",
    "fender_force": "max_fender_name",
}


def governing_element(rows, quantity, maxima) -> str:
    """The element (leg, DSU, fender) where the quantity's maximum occurs most often among
    the runs of ``rows`` with a contact (``maxima`` > 0), the first by name on a tie; ""
    where the summary names none (the impact velocity)."""
    column = ELEMENT_COLUMN.get(quantity)
    if column is None or column not in rows:
        return ""
    names = rows[column][np.asarray(maxima) > 0].dropna().astype(str)
    names = names[names != ""]
    return str(names.mode().sort_values().iloc[0]) if len(names) else ""


class StatsError(FloatoverError, ValueError):
    """A batch folder cannot give statistics (the message names the file or option)."""


def _label(column, value) -> str:
    from orchestrator.scenario.schema import COLUMNS

    unit = COLUMNS[column].unit if column in COLUMNS else ""
    unit = "" if unit in ("", "-") else f" {unit}"
    return f"{column} = {value:g}{unit}" if isinstance(value, float) else f"{column} = {value}"


def parse_limits(items) -> dict:
    """``["lmu_force=3e7", ...]`` as ``{quantity: value}``; StatsError naming a bad one."""
    limits = {}
    for item in items or []:
        name, _, value = item.partition("=")
        name = name.strip()
        if name not in QUANTITIES:
            raise StatsError(f"--limit {item!r}: {name!r} is not one of {', '.join(QUANTITIES)}")
        try:
            limits[name] = float(value)
        except ValueError:
            raise StatsError(f"--limit {item!r}: {value!r} is not a number") from None
        if not math.isfinite(limits[name]) or limits[name] <= 0:
            raise StatsError(f"--limit {item!r}: the limit must be a finite number > 0")
    return limits


def batch_statistics(
    directory, group_by, *, exposure=10800.0, limits=None, confidence=0.9, progress=True, plot=True
) -> pd.DataFrame:
    """``DIR/stats.csv``: for each group of realisations (rows of ``DIR/summary.csv`` with
    status ok sharing the ``group_by`` columns) the statistics of each quantity
    (:func:`orchestrator.study.extremes.group_statistics`) over an exposure [s]."""
    from floatover_fmu.recording import read_recording

    directory = Path(directory)
    path = directory / "summary.csv"
    if not path.is_file():
        raise StatsError(f"{path}: no such file (expected a folder written by floatover batch)")
    summary = read_csv(path)
    missing = [c for c in group_by if c not in summary.columns]
    if missing:
        raise StatsError(
            f"--group-by {','.join(group_by)}: {path} has no column {', '.join(missing)}"
        )
    ok = summary[summary["status"] == "ok"]
    if "motion" in ok and (ok["motion"] == "mating").any():
        return mating_statistics(
            directory, ok[ok["motion"] == "mating"], group_by, limits=limits, confidence=confidence
        )
    if "motion" in ok:
        ok = ok[ok["motion"] == "irregular"]
    if ok.empty:
        raise StatsError(f"{path}: no irregular-sea run finished (status ok, motion irregular)")
    if "duration" not in ok or ok["duration"].isna().any():
        raise StatsError(f"{path}: column duration is missing or empty")
    limits = limits or {}
    records = []
    groups = list(ok.groupby(list(group_by), dropna=False, sort=True))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(ok), unit="run", desc="statistics")
    try:
        for key, rows in groups:
            key = key if isinstance(key, tuple) else (key,)
            peaks = {q: [] for q in QUANTITIES}
            for sid in rows["scenario_id"].astype(str):
                run = directory / "runs" / f"{sid}.nc"
                if not run.exists():
                    raise StatsError(
                        f"{run}: no such file (a batch run with --no-records, or an "
                        "operability study without --keep-records, keeps no record; the "
                        "statistics of irregular seas read every contact's peak from it: "
                        "run it with its records)"
                    )
                try:
                    rec = read_recording(run)
                except (OSError, ValueError, KeyError) as exc:
                    raise StatsError(f"{run}: cannot be read ({exc})") from None
                for q, values in realisation_peaks(rec).items():
                    peaks[q].append(values)
                if bar is not None:
                    bar.update(1)
            record = dict(zip(group_by, key, strict=True))
            record.update(n_seeds=len(rows), duration=float(rows["duration"].mean()))
            for q in QUANTITIES:
                if MAXIMUM_COLUMN[q] not in rows:
                    continue  # a summary written before the six-DOF columns
                maxima = pd.to_numeric(rows[MAXIMUM_COLUMN[q]], errors="coerce")
                if maxima.isna().all():
                    continue  # the system has no such quantity (no DSU in one body)
                stats = group_statistics(
                    maxima.fillna(0.0).to_numpy(),
                    np.concatenate(peaks[q]) if peaks[q] else np.array([]),
                    rows["duration"].to_numpy(float),
                    exposure,
                    limit=limits.get(q),
                    confidence=confidence,
                )
                record.update({f"{q}_{k}": v for k, v in stats.items()})
                record[f"{q}_element"] = governing_element(rows, q, maxima)
                if plot and not stats["flag"]:
                    from orchestrator.study.plotting import plot_extremes

                    name = "_".join(
                        f"{c}{v:g}" if isinstance(v, float) else f"{c}{v}"
                        for c, v in zip(group_by, key, strict=True)
                    )
                    scale, unit = PLOT_UNITS[q]
                    plot_extremes(
                        ", ".join(_label(c, v) for c, v in zip(group_by, key, strict=True)),
                        np.concatenate(peaks[q]) if peaks[q] else np.array([]),
                        maxima.fillna(0.0).to_numpy(),
                        float(rows["duration"].mean()),
                        exposure,
                        directory / "stats" / f"{name}_{q}.png",
                        quantity=q.replace("_", " ").replace("lmu", "LMU").replace("dsu", "DSU"),
                        scale=scale,
                        unit=unit,
                        limit=limits.get(q),
                    )
            records.append(record)
    finally:
        if bar is not None:
            bar.close()
    frame = pd.DataFrame(records)
    frame.attrs["exposure"] = exposure
    write_csv(directory / "stats.csv", frame, index=False)
    write_columns(directory)
    return frame


#: a --limit's quantity and the key figure it bounds
_MATING_LIMITS = {
    "lmu_force": "max_lmu_force",
    "dsu_force": "max_dsu_force",
    "impact_velocity": "max_impact_velocity",
}


def mating_statistics(directory, ok, group_by, *, limits=None, confidence=0.9) -> pd.DataFrame:
    """``DIR/stats.csv`` of mating operations: for each group of runs (``group_by``
    columns; seeds and start times pooled) and each key figure, the mean and standard
    deviation over the runs, the most probable maximum of one operation (the mode of the
    Gumbel law fitted to the runs' values, with ``confidence`` bounds by a parametric
    bootstrap) and, with a ``--limit``, the probability that one operation exceeds it;
    per leg the same for its largest LMU force (``lmu_force_<leg>_*``); the share of runs
    that separated."""
    import json

    from scipy.stats import gumbel_r

    from orchestrator.study.extremes import fit_gumbel

    directory = Path(directory)
    limits = limits or {}
    records = []
    for key, rows in ok.groupby(list(group_by), dropna=False, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        record = dict(zip(group_by, key, strict=True))
        record["n_runs"] = len(rows)
        values = {
            q: pd.to_numeric(rows[q], errors="coerce").to_numpy(float) for q in MATING_QUANTITIES
        }
        per_leg = {}
        for sid in rows["scenario_id"].astype(str):
            path = directory / "runs" / f"{sid}.json"
            try:
                run = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise StatsError(f"{path}: cannot be read ({exc})") from None
            for leg in run.get("lmu", []):
                per_leg.setdefault(f"lmu_force_{leg['name']}", []).append(float(leg["max_force"]))
        values.update({k: np.array(v) for k, v in per_leg.items()})
        for name, x in values.items():
            x = x[np.isfinite(x)]
            if not x.size:
                continue
            fit = fit_gumbel(x, 1.0, confidence=confidence)
            record.update(
                {
                    f"{name}_mean": float(x.mean()),
                    f"{name}_std": float(x.std(ddof=1)) if x.size > 1 else math.nan,
                    f"{name}_max": float(x.max()),
                    f"{name}_mpm": fit.mpm,
                    f"{name}_mpm_lo": fit.mpm_lo,
                    f"{name}_mpm_hi": fit.mpm_hi,
                }
            )
            for quantity, column in _MATING_LIMITS.items():
                if column == name and quantity in limits:
                    limit = limits[quantity]
                    record[f"{name}_p_exceed"] = (
                        float(gumbel_r.sf(limit, fit.location, fit.scale))
                        if fit.scale > 0
                        else float(np.mean(x > limit))
                    )
        separated = (
            rows["separated"].map(lambda v: str(v).lower() == "true")
            if "separated" in rows
            else None
        )
        record["separated_fraction"] = (
            float(separated.mean()) if separated is not None else math.nan
        )
        records.append(record)
    frame = pd.DataFrame(records)
    write_csv(directory / "stats.csv", frame, index=False)
    write_columns(directory)
    return frame
