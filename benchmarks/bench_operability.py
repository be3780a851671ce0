"""Operability study speed.

    python benchmarks/bench_operability.py [--jobs 2]

Prints one JSON object:
* ``default_study``: the embedded two-body study (29 Tp x 6 Hs, 10 seeds of 1 hour at Tp =
  8 s and longer in proportion to Tp, exact scaling: 290 realisations) on ``--jobs`` local
  processes: wall time;
* ``gap_0.05``: 8 Tp x 6 Hs with a 0.05 m LMU gap, 5 seeds of 30 minutes, every cell
  simulated and the allowable Hs then searched in Hs to 1 % (the realisations and simulated
  seconds are counted from the study's output): wall time on 1 and on ``--jobs`` processes,
  and the speed-up.

Each study runs from an empty output folder, with a warm radiation-fit cache, figures
included.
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

GAP_STUDY = """
seeds = 5
duration = 1800.0
transient = 300.0
[base]
system = "two_body"
sea = "jonswap"
gap = 0.05
[grid]
tp = [8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0]
hs = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
[exposure]
tpop = 2.0
tc = 1.0
[limits]
lmu_force = 3.0e7
dsu_force = 4.0e7
impact_velocity = 0.08
"""


def _run(args, out):
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "orchestrator.cli",
            "operability",
            *args,
            "--out",
            str(out),
            "--quiet",
        ],
        check=True,
        cwd=out.parent,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": str(HERE)},
    )
    wall = time.perf_counter() - t0
    import pandas as pd

    summary = pd.read_csv(out / "summary.csv")
    return wall, len(summary), float(summary["duration"].sum() + summary["transient"].sum())


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_operability_"))
    study = work / "gap.toml"
    study.write_text(GAP_STUDY)
    default, n_default, _ = _run(["--jobs", str(args.jobs)], work / "default")
    one, n_gap, simulated = _run([str(study), "--jobs", "1"], work / "gap1")
    many, _, _ = _run([str(study), "--jobs", str(args.jobs)], work / f"gap{args.jobs}")
    print(
        json.dumps(
            {
                "default_study": {
                    "realisations": n_default,
                    "jobs": args.jobs,
                    "wall_s": round(default, 1),
                    "target_wall_s": 600,
                },
                "gap_0.05": {
                    "realisations": n_gap,
                    "simulated_s": simulated,
                    "wall_s_1_job": round(one, 1),
                    f"wall_s_{args.jobs}_jobs": round(many, 1),
                    "speed_up": round(one / many, 2),
                    "target_speed_up": 1.8,
                    "target_wall_s": 600,
                },
            },
            indent=2,
        )
    )
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
