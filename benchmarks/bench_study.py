"""A heave study of many runs that streams, on local workers: its wall time against the
runs' own solver time, and each worker's memory as the study goes on.

    python benchmarks/bench_study.py [--runs 1000] [--jobs 2]

The study is ``floatover batch --no-records --no-plot`` on ``--runs`` rows of the one-body
barge in a JONSWAP sea (Hs 1.5 m, Tp 12 s, 200 components, 3 hours, 300 s of transient),
one seed each: what a seed campaign of an operability cell is. One row is first run alone
(``floatover simulate``, three times) for its solver time. Prints one JSON object:

* ``single_run_solver_s``: that run's solver time (``wall_time_s``), the least of three,
  and ``single_run_solver_spread_s`` all three (this machine's runs vary by tens of
  percent from minute to minute);
* ``wall_s``: the batch process's whole wall time, start to exit;
* ``ideal_s``: ``runs * single_run_solver_s / jobs``, and ``wall_over_ideal``;
* ``solver_s``: the batch's runs' summed solver time (its ``summary.csv``), and
  ``overhead_share``: the wall time not spent in the solvers, ``1 - solver_s / (jobs *
  wall_s)``;
* ``workers``: per worker process, its resident memory [MB] when a tenth of the runs and
  when all but the last ``jobs`` were done, and their ratio (sampled from ``/proc`` every
  0.2 s: Linux).
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HEADER = "scenario_id,system,sea,hs,tp,gamma,seed,n_components,duration,transient"


def study_csv(path, runs):
    lines = [HEADER] + [
        f"s{seed:05d},one_body,jonswap,1.5,12,3.3,{seed},200,10800,300"
        for seed in range(1, runs + 1)
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def descendants(pid):
    """Every process below ``pid`` (from /proc/PID/task/*/children)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = [int(k) for k in (task / "children").read_text().split()]
            except OSError:
                continue
            out += kids
            todo += kids
    return out


def rss_mb(pid):
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def single_run(tmp):
    row = study_csv(tmp / "one.csv", 1)
    out = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "simulate", str(row), "--id", "s00001"]
        + ["--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)["wall_time_s"]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_study_"))
    singles = [single_run(tmp) for _ in range(3)]
    single = min(singles)
    study = study_csv(tmp / "study.csv", args.runs)
    out = tmp / "out"
    cmd = [sys.executable, "-m", "orchestrator.cli", "batch", str(study), "--out", str(out)]
    cmd += ["--jobs", str(args.jobs), "--no-records", "--no-plot", "--quiet"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    samples = []  # (runs done, {pid: rss})
    runs_dir = out / "runs"
    while proc.poll() is None:
        done = len(list(runs_dir.glob("*.json"))) if runs_dir.exists() else 0
        samples.append((done, {p: rss_mb(p) for p in descendants(proc.pid)}))
        time.sleep(0.2)
    wall = time.perf_counter() - t0
    if proc.returncode:
        sys.exit(f"batch failed: {proc.stderr.read().decode()[-2000:]}")
    with open(out / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    solver = sum(float(r["wall_time_s"]) for r in rows)
    # the workers: the processes seen in most samples
    seen = {}
    for _, rss in samples:
        for p, v in rss.items():
            if v is not None:
                seen[p] = seen.get(p, 0) + 1
    workers = sorted(seen, key=seen.get, reverse=True)[: args.jobs]

    def at(count, pid):
        for done, rss in samples:
            if done >= count and rss.get(pid) is not None:
                return rss[pid]
        return None

    report = {}
    for pid in workers:
        early, late = at(args.runs // 10, pid), at(args.runs - args.jobs, pid)
        report[str(pid)] = {
            "rss_mb_at_tenth": None if early is None else round(early, 1),
            "rss_mb_near_end": None if late is None else round(late, 1),
            "ratio": None if not early or not late else round(late / early, 3),
        }
    ideal = args.runs * single / args.jobs
    print(
        json.dumps(
            {
                "runs": len(rows),
                "jobs": args.jobs,
                "single_run_solver_s": round(single, 3),
                "single_run_solver_spread_s": [round(s, 3) for s in singles],
                "batch_run_solver_mean_s": round(solver / len(rows), 3),
                "wall_s": round(wall, 1),
                "ideal_s": round(ideal, 1),
                "wall_over_ideal": round(wall / ideal, 3),
                "solver_s": round(solver, 1),
                "overhead_share": round(1 - solver / (args.jobs * wall), 3),
                "workers": report,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
