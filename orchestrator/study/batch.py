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
from floatover_fmu.files import atomic_write, check_writable, read_csv, write_csv
from floatover_fmu.recording import read_recording
from orchestrator.master.defaults import DEFAULT_TOLERANCE
from orchestrator.scenario.schema import ScenarioError, id_problem, read_frame, validate_rows
from orchestrator.study.columns import write_columns

RESULT_COLUMNS = [
    "status",
    "motion",
    "period_m",
    "impacts_n",
    "max_lmu_force",
    "max_lmu_leg",
    "max_dsu_force",
    "max_dsu_name",
    # six DOFs (docs/six_dof.md; empty otherwise)
    "max_lmu_horizontal_force",
    "max_lmu_horizontal_leg",
    "max_fender_force",
    "max_fender_name",
    "max_penetration",
    "max_impact_velocity",
    "impact_count",
    "impacts_per_hour",
    "heave_std",
    "heave_velocity_std",
    "deck_heave_std",
    "deck_heave_velocity_std",
    "lost_energy_fraction",
    # the mating operation's key figures (docs/mating.md; empty for a snapshot run)
    "t_start",
    "t_first_contact",
    "first_contact_leg",
    "v_first_contact",
    "n_recontacts",
    "hold_impacts",
    "t_transfer_10",
    "t_transfer_90",
    "transfer_duration",
    "t_separation",
    "separated",
    "min_hold_clearance",
    "max_draft_change",
    "wall_time_s",
    "error",
]


#: where the pool's bookkeeping counts each distinct warning (no scenario id is a tuple)
_WARNINGS = ("warnings",)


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
    hydro = recording.meta.get("hydro")
    if hydro:
        from floatover_fmu.hydro.cache import database_sha256

        out.update(hydro_database=str(hydro), hydro_sha256=database_sha256(hydro))
    return out


def write_recording(path: Path, recording, row, mode):
    """Time series and events of one run as NetCDF, with the scenario and provenance,
    written atomically."""
    attrs = _provenance(mode, recording)
    atomic_write(path, lambda tmp: recording.to_netcdf(tmp, row, attrs))


#: record samples per wave period of a batch's regular-wave run: the panels' phase
#: portraits smooth and their force peaks within 0.5 % of the exact ones (an irregular
#: sea keeps the solver's default, 64 per Tp: its records are long, and its peaks are the
#: events' exact ones)
REGULAR_RECORD_STEPS = 256


def record_steps(row) -> int:
    """The record's samples per period of a batch row."""
    return REGULAR_RECORD_STEPS if (row.get("sea") or "regular") == "regular" else 64


def run_one(
    row: dict,
    mode: str,
    out_dir: str,
    tolerance: float = DEFAULT_TOLERANCE,
    plot: bool = False,
    records: bool = True,
    input_hash: str = "",
) -> dict:
    """Run one scenario and write its files (and, with ``plot``, its panels figure, drawn
    here so that the workers draw in parallel; without ``records``, its result alone, no
    NetCDF record); never raises for a scenario's own failure."""

    out = Path(out_dir)
    sid = str(row["scenario_id"])
    t0 = time.perf_counter()
    result = {"status": "ok", "error": ""}
    # in flight: a worker that dies leaves this behind, and only the scenarios it names are
    # charged with the death (the others of the pool had not started)
    running = out / "runs" / RUNNING.format(sid)
    running.write_text(str(os.getpid()))
    _IN_FLIGHT.add(running)
    try:
        import warnings

        from orchestrator.scenario.run import run_scenario

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rec, summary = run_scenario(
                row, mode=mode, tolerance=tolerance, steps_per_period=record_steps(row)
            )
        # said once by the batch for all its scenarios, not once per worker
        result["warnings"] = sorted({str(w.message) for w in caught})
        nc = out / "runs" / f"{sid}.nc"
        result["record"] = records
        try:
            if records:
                write_recording(nc, rec, row, mode)
        except Exception as exc:  # noqa: BLE001 - a full disk, a quota: the run is rerun
            hint = (
                "" if isinstance(exc, OSError) else "; is the disk full, or a file size limit met?"
            )
            raise _WriteFailure(f"{nc}: cannot be written ({exc}{hint})") from None
        result.update({k: summary[k] for k in RESULT_COLUMNS if k in summary})
        # per leg, and the first run of a label run again to confirm it
        result.update(
            {k: summary[k] for k in ("lmu", "dsu", "fender", "confirmed") if k in summary}
        )
    except _WriteFailure as exc:
        result.update(status="failed", error=str(exc), retry=True)
    except Exception as exc:  # noqa: BLE001 - a failed scenario is a result, not a crash
        result.update(status="failed", error=" ".join(f"{type(exc).__name__}: {exc}".split()))
    result["wall_time_s"] = round(time.perf_counter() - t0, 3)
    if plot and result["status"] == "ok":
        try:
            from orchestrator.study.plotting import plot_run

            plot_run(rec, summary, out / "figures")
        except Exception:  # noqa: BLE001, S110 - the figure is drawn again by plot_batch
            pass
    record = {**row, **result, "input_hash": input_hash}
    _write_record(out / "runs" / f"{sid}.json", record)
    running.unlink(missing_ok=True)
    _IN_FLIGHT.discard(running)
    return record


#: this worker's in-flight markers (one at a time)
_IN_FLIGHT = set()


def _stopped(signum, frame):
    """A worker's SIGTERM: the pool stops the others this way when one of them died, and
    Ctrl-C stops them all. The scenario it was running is not the cause: its marker goes
    (so only the dead worker's scenario is charged), then the signal ends the process as
    it would have."""
    import signal

    for marker in list(_IN_FLIGHT):
        marker.unlink(missing_ok=True)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGTERM)


class _WriteFailure(Exception):
    """A result that could not be written: the scenario is run again on ``--resume``."""


#: the marker of a scenario a worker is running (removed when its result is written)
RUNNING = ".{}.running"


def _write_record(path, record):
    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(record, default=str)))


def input_hash(row: dict, mode: str, tolerance: float) -> str:
    """sha256 of what a result depends on: the validated row, the mode and its options, the
    package version and the content of every file the row names (its hydro database, its
    system file). A result is reused by ``--resume`` only while this is unchanged."""
    import hashlib

    from floatover_fmu import __version__
    from floatover_fmu.hydro.cache import database_sha256
    from floatover_fmu.hydro.database import resolve
    from floatover_fmu.hydro.multidof import resolve_multidof
    from floatover_fmu.models.defaults import HYDRO

    options = {"mode": mode, "steps_per_period": record_steps(row), "version": __version__}
    if mode == "coupled":
        # a marginal label is run again (orchestrator.scenario.run.run_scenario): results made
        # before that was so are not reused
        options.update(tolerance=float(tolerance), confirm=True)
    files = {}
    if row.get("system") in ("one_body", "two_body", "free_decay"):
        try:
            files["hydro"] = database_sha256(resolve(row.get("hydro") or HYDRO))
        except (FloatoverError, OSError):
            files["hydro"] = "<unreadable>"  # the run reports it
    if row.get("dofs") in ("heave_roll_pitch", "six_dof"):
        from floatover_fmu.models.layout import hydro_name

        key = "hydro_3dof" if row["dofs"] == "heave_roll_pitch" else "hydro_6dof"
        try:
            files[key] = database_sha256(resolve_multidof(hydro_name(row)))
        except (FloatoverError, OSError):
            files[key] = "<unreadable>"
    for column in ("wave_file", "legs_file", "dsu_file", "fenders_file", "mooring_file"):
        if row.get(column):
            try:
                files[column] = hashlib.sha256(Path(row[column]).read_bytes()).hexdigest()
            except OSError:
                files[column] = "<unreadable>"
    if mode == "coupled" and row.get("ssd"):
        try:
            files["ssd"] = hashlib.sha256(Path(row["ssd"]).read_bytes()).hexdigest()
        except OSError:
            files["ssd"] = "<unreadable>"
        # and the units it names beside it (an edited vendor FMU is a new result)
        from orchestrator.master.system import SystemFileError, read_ssd

        try:
            sources = [c.source for c in read_ssd(row["ssd"]).components.values()]
        except SystemFileError:
            sources = []  # the run reports it
        for source in sources:
            if source.is_file():
                files[f"fmu:{source.name}"] = hashlib.sha256(source.read_bytes()).hexdigest()
    text = json.dumps([row, options, files], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _readable_recording(path: Path) -> bool:
    """Whether a run's NetCDF file opens and holds its time series (a truncated file does
    not open)."""
    try:
        import netCDF4

        with netCDF4.Dataset(path) as ds:
            return "t" in ds.variables or "t" in ds.dimensions
    except Exception:  # noqa: BLE001 - any file that does not open is rerun
        return False


def _reusable(runs: Path, key: str, expected: str, records: bool = True) -> str:
    """'reuse', or why a stored result cannot be reused: 'missing', 'unreadable', 'changed'
    (a successful run without its record, when records are asked for, is unreadable)."""
    path = runs / f"{key}.json"
    if not path.exists():
        return "missing"
    try:
        record = json.loads(path.read_text())
        if not isinstance(record, dict) or "status" not in record:
            return "unreadable"
    except (OSError, ValueError):
        return "unreadable"
    if record.get("input_hash") != expected:
        return "changed"
    if record.get("retry"):  # failed for want of a worker or of disk space, not by itself
        return "retry"
    if record["status"] == "ok" and records and not _readable_recording(runs / f"{key}.nc"):
        return "unreadable"
    return "reuse"


def write_summary(out: Path, rows: list[dict], keys: list[str]):
    """summary.csv: every input column, then the result columns, one row per CSV row
    (``keys`` name each row's result file)."""
    from orchestrator.scenario.schema import COLUMNS

    records = []
    for key in keys:
        path = out / "runs" / f"{key}.json"
        try:
            records.append(json.loads(path.read_text()))
        except (OSError, ValueError):
            continue  # not there yet, or being replaced
    inputs = [c for c in (rows[0].keys() if rows else []) if c not in RESULT_COLUMNS]
    frame = pd.DataFrame(records, columns=inputs + RESULT_COLUMNS)
    integers = [c for c in inputs if c in COLUMNS and COLUMNS[c].kind == "int"]
    for c in [*integers, "period_m", "impacts_n"]:
        as_int = pd.to_numeric(frame[c], errors="coerce")
        whole = as_int.isna() | (as_int == as_int.round())
        if whole.all() and frame[c].isna().equals(as_int.isna()):
            frame[c] = as_int.astype("Int64")  # whole numbers stay whole, with empty cells
    write_csv(out / "summary.csv", frame, index=False)
    write_csv(out / "elements.csv", elements_table(records), index=False)
    write_columns(out)
    return frame


#: elements.csv: one row per scenario and element (each LMU, DSU and fender of a
#: positioned run), with its position and figures [m, N, -, m/s]; the horizontal LMU
#: forces in six DOFs
ELEMENT_COLUMNS = [
    "scenario_id",
    "element",
    "name",
    "x",
    "y",
    "max_force",
    "impact_count",
    "max_impact_velocity",
    "max_force_x",
    "max_force_y",
]


def elements_table(records) -> pd.DataFrame:
    """The per-element rows of run records (their ``lmu``, ``dsu`` and ``fender`` lists)."""
    rows = [
        {"scenario_id": record.get("scenario_id"), "element": kind, **item}
        for record in records
        for kind in ("lmu", "dsu", "fender")
        for item in record.get(kind) or ()
    ]
    table = pd.DataFrame(rows, columns=ELEMENT_COLUMNS)
    table["impact_count"] = pd.to_numeric(table["impact_count"]).astype("Int64")  # DSUs: empty
    return table


def _one_thread():
    """Worker initializer: one BLAS thread per worker; the pool is the parallelism (tiny
    matrices gain nothing from threads, and 2 workers x 2 threads on 2 cores thrash)."""
    import signal

    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    # Ctrl-C is the main process's: it stops the workers itself, and keeps what they wrote;
    # SIGTERM (how it stops them) ends a worker at once, whatever the command line
    # installed, and takes away its in-flight marker (it did not die by itself)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stopped)


def _executor(jobs, scheduler, mode):
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise BatchError(
                "--scheduler needs dask.distributed (pip install 'floatover[dask]')"
            ) from None
        if "://" not in scheduler or not scheduler.rsplit(":", 1)[-1].isdigit():
            raise BatchError(
                f"--scheduler {scheduler}: expected a Dask scheduler address "
                "tcp://host:port (for example tcp://127.0.0.1:8786)"
            )
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, ValueError, TypeError) as exc:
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
        from orchestrator.study.plotting import _plt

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
    records=True,
) -> pd.DataFrame:
    """Run every scenario of ``csv`` into ``out``; return the summary table. With ``plot``,
    each worker draws the panels of the scenarios it ran (see :func:`plot_batch`); without
    ``records``, no run's NetCDF record is written (the results, ``runs/ID.json`` and
    ``summary.csv``, are all a campaign's statistics need)."""
    from tqdm import tqdm

    out = Path(out)
    check_writable(out, "--out", folder=True)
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
            f"--out {out}: already holds results; use --resume to complete them or choose "
            "another --out"
        )
    # an invalid row's result is filed under its line number: its id may be missing or taken
    lines = frame.attrs.get("lines") or [i + 2 for i in range(len(rows))]
    # "+" is in no scenario id (orchestrator.scenario.schema.ID_PATTERN): no collision
    keys = [
        f"invalid+row{lines[i]}" if i in bad else str(r["scenario_id"]) for i, r in enumerate(rows)
    ]
    hashes = ["" if i in bad else input_hash(r, mode, tolerance) for i, r in enumerate(rows)]
    if mode == "monolithic" and not scheduler:
        _warm([r for i, r in enumerate(rows) if i not in bad], plot)
    elif mode == "coupled" and not scheduler:
        from orchestrator.scenario.coupled import system_files

        system_files()  # build the FMUs once here rather than in every worker
    executor = _executor(jobs, scheduler, mode)  # a bad address fails before anything is written
    runs.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)  # held while this function runs (closed with its frame)
    _remove_partial_files(out)
    for i, messages in bad.items():
        record = {**rows[i], "status": "failed", "error": "invalid: " + "; ".join(messages)}
        _write_record(runs / f"{keys[i]}.json", record)
    state = {"reuse": 0, "missing": 0, "unreadable": 0, "changed": 0, "retry": 0}
    todo = []
    for i, r in enumerate(rows):
        if i in bad:
            continue
        verdict = _reusable(runs, keys[i], hashes[i], records) if resume else "missing"
        state[verdict] += 1
        if verdict != "reuse":
            for suffix in (".json", ".nc"):  # never shown, never reused: it is rerun
                (runs / f"{keys[i]}{suffix}").unlink(missing_ok=True)
            todo.append((r, hashes[i]))
    done = len(rows) - len(todo)
    bar = tqdm(total=len(rows), initial=done, unit="scenario", disable=not progress, desc="batch")
    deaths = {None: len(bad)}  # per scenario id: worker deaths; None: the failed count shown
    bar.set_postfix(failed=len(bad))
    try:
        while todo:
            todo = _run_pool(
                todo,
                mode,
                out,
                (tolerance, plot, records),
                executor,
                deaths,
                bar,
                lambda: write_summary(out, rows, keys),
            )
            if todo:
                executor = _executor(jobs, scheduler, mode)
    except KeyboardInterrupt:
        bar.close()
        summary = write_summary(out, rows, keys)
        kept = int(summary["status"].notna().sum())
        raise BatchInterrupted(
            f"kept {kept} of {len(rows)} results in {out} (summary.csv); --resume runs the rest"
        ) from None
    finally:
        bar.close()
    for message, count in deaths.get(_WARNINGS, {}).items():
        import warnings

        warnings.warn(f"{message} ({count} of {len(rows)} scenarios)", stacklevel=2)
    summary = write_summary(out, rows, keys)
    lock.close()
    summary.attrs["resume"] = {
        "reused": state["reuse"],
        "rerun_changed": state["changed"],
        "rerun_unreadable": state["unreadable"],
        "rerun_environment": state["retry"],
        "run": state["missing"],
    }
    return summary


def _lock(out: Path):
    """An exclusive lock on ``out/.lock`` (an open file; closing it releases the lock);
    BatchError when another batch holds it: two batches on one folder would run every
    scenario twice and take each other's temporary files for results."""
    import fcntl

    f = open(out / ".lock", "a+")  # noqa: SIM115 - held open: it is the lock
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.seek(0)
        holder = f.read().strip() or "another process"
        f.close()
        raise BatchError(
            f"--out {out}: another batch is writing here (pid {holder}); wait for it to "
            "end or choose another --out"
        ) from None
    f.seek(0)
    f.truncate()
    f.write(str(os.getpid()))
    f.flush()
    return f


def _remove_partial_files(out: Path):
    """Remove what a killed writer left: temporary files never renamed into place."""
    for folder in (out, out / "runs", out / "figures"):
        for pattern in (".*.tmp", RUNNING.format("*")):
            for stale in folder.glob(pattern):
                stale.unlink(missing_ok=True)


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during a batch; the message says what was kept."""


def _run_pool(todo, mode, out, options, executor, deaths, bar, on_result):
    """Run ``todo`` (rows and their input hashes) on one executor; return those to run again
    if a worker process died (a unit's library can take its process down). A row in flight
    at two deaths is recorded as failed, so a crashing scenario cannot stall the batch.
    Ctrl-C stops the workers at once: what they finished is kept, the rest is not written."""
    from concurrent.futures.process import BrokenProcessPool

    executor, client = executor
    runs = Path(out) / "runs"
    interrupted = False
    workers = {}  # pid -> process, seen when the pool broke
    try:
        futures = {
            executor.submit(run_one, row, mode, str(out), *options, h): row for row, h in todo
        }
        # the worker processes, seen now: a broken pool may clear its own list before its
        # futures say so
        workers = dict(getattr(executor, "_processes", None) or {})
        for fut in as_completed(futures):
            try:
                record = fut.result()
            except BrokenProcessPool:
                workers.update(getattr(executor, "_processes", None) or {})
                break
            deaths[None] = deaths.get(None, 0) + (record["status"] != "ok")
            for message in record.get("warnings", ()):
                deaths.setdefault(_WARNINGS, {}).setdefault(message, 0)
                deaths[_WARNINGS][message] += 1
            bar.set_postfix(failed=deaths[None])
            bar.update(1)
            on_result()
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if client is not None:
            if interrupted:
                client.cancel(list(getattr(executor, "_futures", [])), force=True)
            executor.shutdown(wait=not interrupted)
            client.close()
        else:
            manager = getattr(executor, "_executor_manager_thread", None)
            if interrupted:  # the workers ignore SIGINT; their writes are atomic
                for proc in list((getattr(executor, "_processes", None) or {}).values()):
                    proc.terminate()
            executor.shutdown(wait=not interrupted, cancel_futures=True)
            if interrupted and manager is not None:
                # the pool's thread ends once its workers have: waited for (bounded), so
                # that the interpreter's exit does not wake it while it closes its pipe
                # (an "Exception ignored ... Bad file descriptor" traceback after the one
                # line that says what was kept)
                manager.join(timeout=10)
    hashes = {r["scenario_id"]: h for r, h in todo}
    left = [r for r, _ in todo if not (runs / f"{r['scenario_id']}.json").exists()]
    in_flight = _culprits(runs, [r["scenario_id"] for r in left], workers)
    _remove_partial_files(Path(out))  # the dead workers' temporary files and markers
    for row in left:
        if row["scenario_id"] not in in_flight:
            continue  # not started when the pool broke: run again, uncharged
        deaths[row["scenario_id"]] = deaths.get(row["scenario_id"], 0) + 1
        if deaths[row["scenario_id"]] >= 2:
            record = {
                **row,
                "status": "failed",
                "error": "the worker process died while running this scenario",
                "input_hash": hashes[row["scenario_id"]],
                "retry": True,
            }
            _write_record(runs / f"{row['scenario_id']}.json", record)
            deaths[None] = deaths.get(None, 0) + 1
            bar.set_postfix(failed=deaths[None])
            bar.update(1)
            on_result()
    return [(r, hashes[r["scenario_id"]]) for r in left if deaths.get(r["scenario_id"], 0) < 2]


def _culprits(runs: Path, ids, workers) -> set:
    """The scenarios a broken pool's dead worker was running: the markers left behind (a
    worker the pool stopped with SIGTERM takes its own away, :func:`_stopped`), and of
    those the ones naming a process that ended by itself, where the pool's processes are
    known; every scenario with a marker when that cannot be told (a process spawned after
    the pool was seen, or a Dask worker)."""
    import signal

    running = {}
    for sid in ids:
        marker = runs / RUNNING.format(sid)
        try:
            running[sid] = int(marker.read_text().strip() or 0)
        except (OSError, ValueError):
            continue
    for proc in workers.values():  # reaped, so that each exit code is known
        proc.join(timeout=10)
    ended = {pid for pid, proc in workers.items() if proc.exitcode not in (None, -signal.SIGTERM)}
    culprits = {sid for sid, pid in running.items() if pid in ended}
    return culprits or set(running)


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
    from orchestrator.scenario.results import summarize
    from orchestrator.study.plotting import plot_run

    rec = read_recording(nc_path)
    # named by its file (a safe id the batch wrote), never by the id the file carries
    return plot_run(rec, summarize(rec, Path(nc_path).stem), fig_dir)


def _positioned(row) -> bool:
    """Whether a run record's row places its LMUs and DSUs (``Scenario.positioned``): its
    per-leg figures exist, where a lumped run's one LMU has none."""
    return bool(row.get("lmu")) and (
        (row.get("dofs") or "heave") != "heave"
        or bool(row.get("legs_file"))
        or bool(row.get("dsu_file"))
    )


def plot_batch(out, sweep=None, panels=True, *, redraw=True, jobs=1) -> list[Path]:
    """Bifurcation diagrams over the swept column and the Fig. 11 panels per scenario.

    Returns every figure of the folder. Panels are drawn on ``jobs`` processes; without
    ``redraw``, only those missing or older than their run (the workers of a batch draw
    theirs as they finish)."""
    from orchestrator.study.plotting import plot_bifurcation

    out = Path(out)
    summary_path = out / "summary.csv"
    if not summary_path.exists():
        raise BatchError(f"{summary_path}: no batch summary here")
    _remove_partial_files(out)
    summary = read_csv(summary_path, dtype={"scenario_id": str})
    ok = summary[summary["status"] == "ok"]
    for sid in ok["scenario_id"].astype(str):
        issue = id_problem(sid)
        if issue:  # an edited summary must not name files outside the folder
            raise BatchError(f"{summary_path}: column 'scenario_id': {issue}")
    runs = [out / "runs" / f"{sid}.nc" for sid in ok["scenario_id"].astype(str)]
    runs = [p for p in runs if p.exists()]
    if not runs:
        raise BatchError(f"{out}: no successful run to plot (see {summary_path})")
    if sweep is not None and sweep not in summary.columns:
        inputs = [c for c in summary.columns if c not in RESULT_COLUMNS]
        raise BatchError(f"--sweep {sweep}: no such column (have {', '.join(inputs)})")
    sweep = sweep or sweep_column(ok)
    if "motion" in ok and ok["motion"].isin(["irregular", "mating"]).all():
        sweep = None  # no motion period: no Poincare points to draw over a sweep
    if "system" in ok and (ok["system"] == "free_decay").all():
        sweep = None  # a decay has no forcing period: its figure is the decay itself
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
        # each run's panels, and its legs figure where it has one (a positioned run)
        written = [
            f
            for p in runs
            for f in (fig_dir / f"{p.stem}.png", fig_dir / f"{p.stem}_legs.png")
            if f.exists()
        ]
    if sweep:
        motions = dict(zip(ok["scenario_id"].astype(str), ok["motion"], strict=True))
        results = []
        for path in runs:
            rec = read_recording(path)
            row = rec.meta["scenario"]
            value = row.get(sweep)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                continue
            if motions[path.stem] == "mating":  # an operation in time has no Poincare map
                continue
            results.append((row, rec, {"motion": motions[path.stem]}))
        systems = sorted({str(r[0].get("system")) for r in results})
        for system in reversed(systems):  # one diagram per system: their labels apart
            mine = sorted(
                (r for r in results if str(r[0].get("system")) == system),
                key=lambda r: float(r[0][sweep]),
            )
            name = (
                f"bifurcation_{sweep}.png"
                if len(systems) == 1
                else f"bifurcation_{sweep}_{system}.png"
            )
            written.insert(0, plot_bifurcation(mine, sweep, out / name))
        records = []
        for sid in ok["scenario_id"].astype(str):
            try:
                records.append(json.loads((out / "runs" / f"{sid}.json").read_text()))
            except (OSError, ValueError):
                continue
        records = [r for r in records if r.get(sweep) is not None and _positioned(r)]
        if records:
            from orchestrator.study.plotting import plot_leg_peaks

            written.insert(1, plot_leg_peaks(records, sweep, out / f"leg_peaks_{sweep}.png"))
    return written
