"""A mating campaign: 20 seeds by 8 start times of a 30-minute jacking operation.

    python benchmarks/bench_mating_study.py [--jobs 2] [--plot]

Runs ``floatover batch scenarios/mating_study.csv`` (JONSWAP Hs 1.5 m, Tp 10 s, 200
components, heave; the lowering started after a hold of 200 to 900 s, 1,800 s of
lowering at 0.1 m/min) and ``floatover stats`` over it, each as the command line runs
them (their own processes, the batch with ``--no-records``), into a temporary folder.
Prints one JSON object: the wall times of both [s], the runs, the time per run, the
folder's size [MB], and the statistics' MPM of the largest LMU force of one operation
with its bounds [N].
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parents[1]
STUDY = HERE / "scenarios" / "mating_study.csv"


def timed(args):
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], check=True, cwd=HERE)
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--plot", action="store_true", help="with the batch's figures")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study"
        batch = [
            "batch",
            str(STUDY),
            "--out",
            str(out),
            "--jobs",
            str(args.jobs),
            "--quiet",
            "--no-records",  # a campaign's statistics read the results alone
        ]
        batch_s = timed(batch + ([] if args.plot else ["--no-plot"]))
        stats_s = timed(["stats", str(out), "--group-by", "hs,tp", "--quiet"])
        summary = pd.read_csv(out / "summary.csv")
        stats = pd.read_csv(out / "stats.csv").iloc[0]
        runs = int((summary["status"] == "ok").sum())
        print(
            json.dumps(
                {
                    "runs": runs,
                    "failed": int(len(summary) - runs),
                    "jobs": args.jobs,
                    "figures": args.plot,
                    "batch_s": round(batch_s, 1),
                    "stats_s": round(stats_s, 1),
                    "batch_s_per_run": round(batch_s / max(runs, 1), 3),
                    "folder_mb": round(
                        sum(f.stat().st_size for f in out.rglob("*") if f.is_file()) / 2**20, 1
                    ),
                    "separated_fraction": float(stats["separated_fraction"]),
                    "max_lmu_force_mpm": float(stats["max_lmu_force_mpm"]),
                    "max_lmu_force_mpm_bounds": [
                        float(stats["max_lmu_force_mpm_lo"]),
                        float(stats["max_lmu_force_mpm_hi"]),
                    ],
                    "v_first_contact_mpm": float(stats["v_first_contact_mpm"]),
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
