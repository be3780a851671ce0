"""Scenario batches on local processes or a Dask cluster, safe against bad rows and interruption.

Every scenario runs in a worker process (pythonfmu units share the host interpreter, so
never threads): local processes by default, or the workers of a Dask distributed cluster
when a scheduler address is given; both are driven through the same
``concurrent.futures`` interface. Each finished scenario writes ``runs/ID.nc`` (time
series and events, with provenance) and ``runs/ID.json`` (its summary row), each
atomically (a temporary file renamed into place), and ``summary.csv`` is rewritten
atomically from all of them after every completion. A rerun with ``resume`` runs only the
scenarios without a ``.json``, so after an interruption the summary holds every scenario
exactly once.
"""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import as_completed
from pathlib import Path

import pandas as pd

from floatover_fmu.errors import FloatoverError
from floatover_fmu.files import atomic_write
from floatover_fmu.recording import read_recording
from orchestrator.defaults import DEFAULT_TOLERANCE
from orchestrator.scenarios import ScenarioError, read_frame, validate_rows

RESULT_COLUMNS = [
    "status",
    "motion",
    "period_m",
    "impacts_n",
    "max_lmu_force",
    "max_dsu_force",
    "max_penetration",
    "max_impact_velocity",
    "wall_time_s",
    "error",
]


class BatchError(FloatoverError, RuntimeError):
    """The batch cannot start (its output folder, its scheduler)."""


def _provenance(mode, recording):
    """Version, mode, date and, for a co-simulation, the sha256 of every FMU it loaded."""
    from orchestrator import __version__

    out = {
        "floatover_version": __version__,
        "mode": mode,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    loaded = recording.meta.get("fmu_sha256")
    if loaded:
        out["fmu_sha256"] = json.dumps(loaded)
    return out


def write_recording(path: Path, recording, row, mode):
    """Time series and events of one run as NetCDF, with the scenario and provenance,
    written atomically."""
    attrs = _provenance(mode, recording)
    atomic_write(path, lambda tmp: recording.to_netcdf(tmp, row, attrs))


def run_one(
    row: dict, mode: str, out_dir: str, tolerance: float = DEFAULT_TOLERANCE, plot: bool = False
) -> dict:
    """Run one scenario and write its files (and, with ``plot``, its panels figure, drawn
    here so that the workers draw in parallel); never raises for a scenario's own failure."""

    out = Path(out_dir)
    sid = str(row["scenario_id"])
    t0 = time.perf_counter()
    result = {"status": "ok", "error": ""}
    try:
        from orchestrator.run import run_scenario

        rec, summary = run_scenario(row, mode=mode, tolerance=tolerance)
        write_recording(out / "runs" / f"{sid}.nc", rec, row, mode)
        result.update({k: summary[k] for k in RESULT_COLUMNS if k in summary})
    except Exception as exc:  # noqa: BLE001 - a failed scenario is a result, not a crash
        result.update(status="failed", error=" ".join(f"{type(exc).__name__}: {exc}".split()))
    result["wall_time_s"] = round(time.perf_counter() - t0, 3)
    if plot and result["status"] == "ok":
        try:
            from orchestrator.plotting import plot_run

            plot_run(rec, summary, out / "figures")
        except Exception:  # noqa: BLE001, S110 - the figure is drawn again by plot_batch
            pass
    record = {**row, **result}
    atomic_write(
        out / "runs" / f"{sid}.json",
        lambda tmp: Path(tmp).write_text(json.dumps(record, default=str)),
    )
    return record


def write_summary(out: Path, rows: list[dict], keys: list[str]):
    """summary.csv: every input column, then the result columns, one row per CSV row
    (``keys`` name each row's result file)."""
    records = []
    for key in keys:
        path = out / "runs" / f"{key}.json"
        if path.exists():
            records.append(json.loads(path.read_text()))
    inputs = [c for c in (rows[0].keys() if rows else []) if c not in RESULT_COLUMNS]
    frame = pd.DataFrame(records, columns=inputs + RESULT_COLUMNS)
    atomic_write(out / "summary.csv", lambda tmp: frame.to_csv(tmp, index=False))
    return frame


def _one_thread():
    """Worker initializer: one BLAS thread per worker; the pool is the parallelism (tiny
    matrices gain nothing from threads, and 2 workers x 2 threads on 2 cores thrash)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def _executor(jobs, scheduler, mode):
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise BatchError(
                "--scheduler needs dask.distributed (pip install 'floatover[dask]')"
            ) from None
        try:
            client = Client(scheduler, timeout=10)
        except OSError as exc:
            raise BatchError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        return client.get_executor(pure=False), client
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one core per scenario; the pool gives parallelism
    # a unit that fails with fmi2Fatal leaves its process unusable: one scenario per fresh
    # (spawned) process when FMUs are involved; the monolithic solver forks cheaply
    per_child = 1 if mode == "coupled" else None
    context = "spawn" if mode == "coupled" else "fork"
    return ProcessPoolExecutor(
        max_workers=jobs,
        mp_context=get_context(context),
        max_tasks_per_child=per_child,
        initializer=_one_thread,
    ), None


def _warm(rows, plot=False):
    """Import the writers (and the plotting library) and fit each radiation model once in
    this process, so the forked workers inherit them instead of each paying for them."""
    import netCDF4  # noqa: F401
    import xarray  # noqa: F401

    if plot:
        from orchestrator.plotting import _plt

        _plt()
    from floatover_fmu.models.reference import warm_radiation

    for row in rows:
        if row.get("system") != "andreaus":
            warm_radiation(row)


def run_batch(
    csv,
    out,
    *,
    mode="monolithic",
    jobs=1,
    scheduler=None,
    resume=False,
    skip_invalid=False,
    tolerance=DEFAULT_TOLERANCE,
    progress=True,
    plot=False,
) -> pd.DataFrame:
    """Run every scenario of ``csv`` into ``out``; return the summary table. With ``plot``,
    each worker draws the panels of the scenarios it ran (see :func:`plot_batch`)."""
    from tqdm import tqdm

    out = Path(out)
    frame = read_frame(csv)
    rows, problems = validate_rows(frame, csv)
    fatal = [m for i, m in problems if i is None]
    bad = {}
    for i, m in problems:
        if i is not None:
            bad.setdefault(i, []).append(m)
    if fatal or (bad and not skip_invalid):
        raise ScenarioError(csv, [m for _, m in problems])
    runs = out / "runs"
    if runs.exists() and any(runs.glob("*.json")) and not resume:
        raise BatchError(
            f"{out} already holds results; use --resume to complete them or choose another --out"
        )
    runs.mkdir(parents=True, exist_ok=True)
    for stale in list(runs.glob(".*.tmp")) + list(out.glob(".*.tmp")):
        stale.unlink()  # left by an interrupted write; the file it was for was never renamed
    # an invalid row's result is filed under its line number: its id may be missing or taken
    keys = [
        f"invalid_row{i + 2}" if i in bad else str(r["scenario_id"]) for i, r in enumerate(rows)
    ]
    for i, messages in bad.items():
        record = {**rows[i], "status": "failed", "error": "invalid: " + "; ".join(messages)}
        atomic_write(
            runs / f"{keys[i]}.json",
            lambda tmp, r=record: Path(tmp).write_text(json.dumps(r, default=str)),
        )
    todo = [
        r
        for i, r in enumerate(rows)
        if i not in bad and not (runs / f"{r['scenario_id']}.json").exists()
    ]
    done = len(rows) - len(todo)
    if mode == "monolithic" and not scheduler:
        _warm(todo, plot)
    elif mode == "coupled" and not scheduler:
        from orchestrator.coupled import system_files

        system_files()  # build the FMUs once here rather than in every worker
    bar = tqdm(total=len(rows), initial=done, unit="scenario", disable=not progress, desc="batch")
    deaths = {None: len(bad)}  # per scenario id: worker deaths; None: the failed count shown
    bar.set_postfix(failed=len(bad))
    try:
        while todo:
            todo = _run_pool(
                todo,
                mode,
                out,
                (tolerance, plot),
                jobs,
                scheduler,
                deaths,
                bar,
                lambda: write_summary(out, rows, keys),
            )
    finally:
        bar.close()
    return write_summary(out, rows, keys)


def _run_pool(todo, mode, out, options, jobs, scheduler, deaths, bar, on_result):
    """Run ``todo`` on one executor; return the rows to run again if a worker process died
    (a unit's library can take its process down). A row in flight at two deaths is
    recorded as failed, so a crashing scenario cannot stall the batch."""
    from concurrent.futures.process import BrokenProcessPool

    executor, client = _executor(jobs, scheduler, mode)
    runs = Path(out) / "runs"
    try:
        futures = {executor.submit(run_one, row, mode, str(out), *options): row for row in todo}
        for fut in as_completed(futures):
            try:
                record = fut.result()
            except BrokenProcessPool:
                break
            deaths[None] = deaths.get(None, 0) + (record["status"] != "ok")
            bar.set_postfix(failed=deaths[None])
            bar.update(1)
            on_result()
    finally:
        if client is None:
            executor.shutdown(wait=True, cancel_futures=True)
        else:
            executor.shutdown(wait=True)
            client.close()
    left = [r for r in todo if not (runs / f"{r['scenario_id']}.json").exists()]
    for row in left:
        deaths[row["scenario_id"]] = deaths.get(row["scenario_id"], 0) + 1
        if deaths[row["scenario_id"]] >= 2:
            record = {
                **row,
                "status": "failed",
                "error": "the worker process died while running this scenario",
            }
            atomic_write(
                runs / f"{row['scenario_id']}.json",
                lambda tmp, r=record: Path(tmp).write_text(json.dumps(r, default=str)),
            )
            deaths[None] = deaths.get(None, 0) + 1
            bar.set_postfix(failed=deaths[None])
            bar.update(1)
            on_result()
    return [r for r in left if deaths[r["scenario_id"]] < 2]


def sweep_column(summary: pd.DataFrame) -> str | None:
    """The input column that varies across the batch (preferring the paper's sweeps)."""
    numeric = []
    for c in summary.columns:
        if c in RESULT_COLUMNS or c == "scenario_id":
            continue
        values = pd.to_numeric(summary[c], errors="coerce").dropna()
        if values.nunique() > 1:
            numeric.append(c)
    for c in ("wave_period", "wave_height", "force_amplitude", "omega"):
        if c in numeric:
            return c
    return numeric[0] if numeric else None


def _draw_panel(nc_path, fig_dir) -> Path:
    """The panels figure of one recorded run (a worker's task)."""
    from orchestrator.plotting import plot_run
    from orchestrator.results import summarize

    rec = read_recording(nc_path)
    return plot_run(rec, summarize(rec, rec.meta["scenario"]["scenario_id"]), fig_dir)


def plot_batch(out, sweep=None, panels=True, *, redraw=True, jobs=1) -> list[Path]:
    """Bifurcation diagrams over the swept column and the Fig. 11 panels per scenario.

    Returns every figure of the folder. Panels are drawn on ``jobs`` processes; without
    ``redraw``, only those missing or older than their run (the workers of a batch draw
    theirs as they finish)."""
    from orchestrator.plotting import plot_bifurcation

    out = Path(out)
    summary_path = out / "summary.csv"
    if not summary_path.exists():
        raise BatchError(f"{summary_path}: no batch summary here")
    summary = pd.read_csv(summary_path, dtype={"scenario_id": str})
    ok = summary[summary["status"] == "ok"]
    runs = [out / "runs" / f"{sid}.nc" for sid in ok["scenario_id"].astype(str)]
    runs = [p for p in runs if p.exists()]
    if not runs:
        raise BatchError(f"{out}: no successful run to plot (see {summary_path})")
    if sweep is not None and sweep not in summary.columns:
        inputs = [c for c in summary.columns if c not in RESULT_COLUMNS]
        raise BatchError(f"--sweep {sweep}: no such column (have {', '.join(inputs)})")
    sweep = sweep or sweep_column(ok)
    written = []
    if panels:
        fig_dir = out / "figures"
        figures = [fig_dir / f"{p.stem}.png" for p in runs]
        todo = [
            p
            for p, f in zip(runs, figures, strict=True)
            if redraw or not f.exists() or f.stat().st_mtime < p.stat().st_mtime
        ]
        if jobs > 1 and len(todo) > 1:
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(min(jobs, len(todo))) as pool:
                list(pool.map(_draw_panel, todo, [fig_dir] * len(todo)))
        else:
            for p in todo:
                _draw_panel(p, fig_dir)
        written = figures
    if sweep:
        motions = dict(zip(ok["scenario_id"].astype(str), ok["motion"], strict=True))
        results = []
        for path in runs:
            rec = read_recording(path)
            row = rec.meta["scenario"]
            value = row.get(sweep)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                continue
            results.append((row, rec, {"motion": motions[path.stem]}))
        if results:
            results.sort(key=lambda r: float(r[0][sweep]))
            written.insert(0, plot_bifurcation(results, sweep, out / f"bifurcation_{sweep}.png"))
    return written
