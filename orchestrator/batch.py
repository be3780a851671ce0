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
import tempfile
import time
from concurrent.futures import as_completed
from pathlib import Path

import pandas as pd

from floatover_fmu.errors import FloatoverError
from floatover_fmu.recording import read_recording
from orchestrator.algorithm import DEFAULT_TOLERANCE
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


def _atomic_write(path: Path, write):
    """``write(tmp_path)`` then rename onto ``path``: readers never see a partial file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
    _atomic_write(path, lambda tmp: recording.to_netcdf(tmp, row, attrs))


def run_one(row: dict, mode: str, out_dir: str, tolerance: float = DEFAULT_TOLERANCE) -> dict:
    """Run one scenario and write its files; never raises for a scenario's own failure."""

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
    record = {**row, **result}
    _atomic_write(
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
    _atomic_write(out / "summary.csv", lambda tmp: frame.to_csv(tmp, index=False))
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


def _warm(rows):
    """Import the writers and fit each radiation model once in this process, so the forked
    workers inherit them instead of each paying for them."""
    import xarray  # noqa: F401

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
) -> pd.DataFrame:
    """Run every scenario of ``csv`` into ``out``; return the summary table."""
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
        _atomic_write(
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
        _warm(todo)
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
                tolerance,
                jobs,
                scheduler,
                deaths,
                bar,
                lambda: write_summary(out, rows, keys),
            )
    finally:
        bar.close()
    return write_summary(out, rows, keys)


def _run_pool(todo, mode, out, tolerance, jobs, scheduler, deaths, bar, on_result):
    """Run ``todo`` on one executor; return the rows to run again if a worker process died
    (a unit's library can take its process down). A row in flight at two deaths is
    recorded as failed, so a crashing scenario cannot stall the batch."""
    from concurrent.futures.process import BrokenProcessPool

    executor, client = _executor(jobs, scheduler, mode)
    runs = Path(out) / "runs"
    try:
        futures = {executor.submit(run_one, row, mode, str(out), tolerance): row for row in todo}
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
            _atomic_write(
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


def plot_batch(out, sweep=None, panels=True) -> list[Path]:
    """Bifurcation diagrams over the swept column and the Fig. 11 panels per scenario."""
    from orchestrator.plotting import plot_bifurcation, plot_run
    from orchestrator.results import summarize

    out = Path(out)
    summary_path = out / "summary.csv"
    if not summary_path.exists():
        raise BatchError(f"{summary_path}: no batch summary here")
    summary = pd.read_csv(summary_path)
    ok = summary[summary["status"] == "ok"]
    sweep = sweep or sweep_column(ok)
    results, written = [], []
    for _, srow in ok.iterrows():
        path = out / "runs" / f"{srow['scenario_id']}.nc"
        if not path.exists():
            continue
        rec = read_recording(path)
        row = rec.meta["scenario"]
        summ = summarize(rec, row["scenario_id"])
        results.append((row, rec, summ))
        if panels:
            written.append(plot_run(rec, summ, out / "figures"))
    if sweep and results:
        results = [
            r
            for r in results
            if r[0].get(sweep) is not None
            and not (isinstance(r[0][sweep], float) and math.isnan(r[0][sweep]))
        ]
        results.sort(key=lambda r: float(r[0][sweep]))
        written.insert(0, plot_bifurcation(results, sweep, out / f"bifurcation_{sweep}.png"))
    return written
