"""Batch speed-up on local processes, and coupled vs monolithic labels of the Fig. 10 sweep.

    python benchmarks/bench_batch.py            # speed-up of the Fig. 10 sweep, jobs 2 vs 1
    python benchmarks/bench_batch.py --coupled  # also the coupled sweep (slow: minutes)

Prints one JSON object. The speed-up is measured on the embedded Fig. 10 campaign
(T = 4..26 s, 200 transient + 30 analysed periods each) in monolithic mode; the coupled
comparison runs the same periods with 40 transient periods (both modes alike) and
reports the labels that differ.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import pandas as pd

from orchestrator.study.batch import run_batch

CAMPAIGN = (
    Path(__file__).resolve().parents[1]
    / "orchestrator"
    / "campaigns"
    / ("fig10_one_body_period_sweep.csv")
)


def timed_batch(csv, jobs, mode="monolithic"):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = run_batch(csv, Path(tmp) / "out", jobs=jobs, mode=mode, progress=False)
        return time.perf_counter() - t0, summary


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--coupled", action="store_true")
    args = parser.parse_args()
    t1, s1 = timed_batch(CAMPAIGN, 1)
    t2, s2 = timed_batch(CAMPAIGN, 2)
    out = {
        "fig10_monolithic": {
            "jobs1_s": round(t1, 2),
            "jobs2_s": round(t2, 2),
            "speedup": round(t1 / t2, 2),
            "target_speedup": 1.7,
            "labels_equal": list(s1["motion"]) == list(s2["motion"]),
        }
    }
    if args.coupled:
        frame = pd.read_csv(CAMPAIGN)
        frame["transient_periods"] = 40
        frame["n_periods"] = 3
        with tempfile.TemporaryDirectory() as tmp:
            csv = Path(tmp) / "fig10_short.csv"
            frame.to_csv(csv, index=False)
            tm, sm = timed_batch(csv, 2)
            tc, sc = timed_batch(csv, 2, mode="coupled")
        diff = [
            (r, a, b)
            for r, a, b in zip(sm["scenario_id"], sm["motion"], sc["motion"], strict=True)
            if a != b
        ]
        out["fig10_coupled_vs_monolithic"] = {
            "monolithic_s": round(tm, 1),
            "coupled_s": round(tc, 1),
            "labels": dict(
                zip(sm["scenario_id"], zip(sm["motion"], sc["motion"], strict=True), strict=True)
            ),
            "differing": diff,
        }
    print(json.dumps(out, indent=2, default=str))


if __name__ == "__main__":
    main()
