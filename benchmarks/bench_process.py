"""What a user pays for a monolithic run: whole processes, start-up and figures included.

    python benchmarks/bench_process.py [--repeat 5] [--against OTHER_TREE] [--jobs 2]

Prints one JSON object:

* ``simulate_2000_periods``: wall time [s] of ``floatover simulate`` on a one-body row
  (T = 22 s, h = 1.5 m, 2000 wave periods, no transient), a whole process each time, with
  a warm radiation-fit cache (one untimed run first);
* ``campaign_fig10``: wall time [s] of the main job (``floatover batch``, the embedded
  Fig. 10 campaign) with figures and with ``--no-plot``;
* ``fit_cache``: the radiation-fit cache's counts in the main job's process, for a batch
  on an empty cache and for the same batch again (``fitted`` is a miss, ``disk`` and
  ``memory`` are hits).

With ``--against OTHER_TREE`` (a source checkout, for example a ``git worktree`` of an
older commit) every timing is also taken with that tree on ``PYTHONPATH``, interleaved
with this one, and ``ratio`` gives this tree's minimum over the other's. Minima over the
repeats are the figures to compare: the machine's noise only ever adds time. The processes
may write bytecode (``__pycache__``), as an installed package has it.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
LONG_RUN = (
    "scenario_id,system,wave_height,wave_period,n_periods,transient_periods\n"
    "T22,one_body,1.5,22,2000,0\n"
)

FIT_CACHE = """
import json, sys, tempfile
from floatover_fmu.hydro import cache
from floatover_fmu.models import assembly
from orchestrator.study.batch import run_batch
from orchestrator.cli import DEFAULT_CAMPAIGN
from pathlib import Path
csv = Path(sys.argv[1]) / "orchestrator" / "study" / "campaigns" / DEFAULT_CAMPAIGN
out = {}
for name in ("empty_cache", "again"):
    for key in cache.STATS:
        cache.STATS[key] = 0
    cache._memory.clear()
    assembly.radiation.cache_clear()
    run_batch(csv, Path(tempfile.mkdtemp()) / name, jobs=int(sys.argv[2]), progress=False)
    out[name] = dict(cache.STATS)
print(json.dumps(out))
"""


def _timed(tree, cache, args, cwd):
    env = {**os.environ, "PYTHONPATH": str(tree), "XDG_CACHE_HOME": str(cache)}
    # as an installed package is used: with its compiled bytecode (written by the first run)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", *args],
        cwd=cwd,
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return time.perf_counter() - t0


def _stats(times):
    return {"min_s": round(min(times), 3), "median_s": round(sorted(times)[len(times) // 2], 3)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--against", type=Path, help="another source tree to compare with")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    trees = {"this": HERE}
    if args.against:
        trees["against"] = args.against.resolve()
    work = Path(tempfile.mkdtemp(prefix="bench_process_"))
    (work / "long.csv").write_text(LONG_RUN)
    caches = {name: work / f"cache_{name}" for name in trees}
    simulate = ["simulate", "long.csv", "--id", "T22"]
    for name, tree in trees.items():  # warm each tree's fit cache (and the OS file cache)
        _timed(tree, caches[name], simulate, work)
    times = {name: {"simulate": [], "campaign": [], "campaign_no_plot": []} for name in trees}
    for i in range(args.repeat):
        for name, tree in trees.items():
            t = times[name]
            t["simulate"].append(_timed(tree, caches[name], simulate, work))
            batch = ["batch", "--quiet", "--jobs", str(args.jobs)]
            out = work / f"out_{name}_{i}"
            t["campaign"].append(_timed(tree, caches[name], [*batch, "--out", str(out)], work))
            out = work / f"out_{name}_{i}_no_plot"
            t["campaign_no_plot"].append(
                _timed(tree, caches[name], [*batch, "--no-plot", "--out", str(out)], work)
            )
            shutil.rmtree(work / f"out_{name}_{i}")
            shutil.rmtree(out)
    result = {
        "repeat": args.repeat,
        "jobs": args.jobs,
        "trees": {name: str(tree) for name, tree in trees.items()},
        "simulate_2000_periods": {n: _stats(t["simulate"]) for n, t in times.items()},
        "campaign_fig10": {
            n: {"figures": _stats(t["campaign"]), "no_plot": _stats(t["campaign_no_plot"])}
            for n, t in times.items()
        },
    }
    if args.against:
        this, other = times["this"], times["against"]
        result["ratio"] = {
            key: round(min(this[key]) / min(other[key]), 3)
            for key in ("simulate", "campaign", "campaign_no_plot")
        }
    env = {**os.environ, "PYTHONPATH": str(HERE), "XDG_CACHE_HOME": str(work / "cache_stats")}
    stats = subprocess.run(
        [sys.executable, "-c", FIT_CACHE, str(HERE), str(args.jobs)],
        env=env,
        cwd=work,
        check=True,
        capture_output=True,
        text=True,
    )
    result["fit_cache"] = json.loads(stats.stdout.strip().splitlines()[-1])
    shutil.rmtree(work)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
