"""A small study from Python: a period sweep as a batch, its summary and elements with
pandas, a three-seed irregular sea with its extreme statistics, and the report.

    python examples/small_study.py [--out DIR]

Writes DIR/sweep (the one-body barge at H = 1.5 m, T = 8 to 12 s) and DIR/sea (three
one-hour JONSWAP realisations at Hs = 1.5 m, Tp = 12 s, with stats.csv for a 3-hour
exposure), each with its report.html, and prints the sweep's labels and the sea's most
probable maximum LMU force as one JSON object (default DIR: results/example_small_study).
"""

import argparse
import json
from pathlib import Path

import pandas as pd

from orchestrator.study.batch import run_batch
from orchestrator.study.report import write_report
from orchestrator.study.stats import batch_statistics


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/example_small_study")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # a period sweep: one row per period, the columns of a scenario CSV
    sweep = pd.DataFrame(
        {
            "scenario_id": [f"T{t:02d}" for t in (8, 10, 12)],
            "system": "one_body",
            "wave_height": 1.5,
            "wave_period": [8.0, 10.0, 12.0],
            "n_periods": 20,
            "transient_periods": 100,
        }
    )
    sweep.to_csv(out / "sweep.csv", index=False)
    summary = run_batch(out / "sweep.csv", out / "sweep", progress=False, resume=True)
    elements = pd.read_csv(out / "sweep" / "elements.csv")
    write_report(out / "sweep")

    # an irregular sea: three seeds, their extremes over a 3-hour exposure
    sea = pd.DataFrame(
        {
            "scenario_id": [f"seed{s}" for s in (1, 2, 3)],
            "system": "one_body",
            "sea": "jonswap",
            "hs": 1.5,
            "tp": 12.0,
            "seed": [1, 2, 3],
            "n_components": 100,
            "duration": 3600.0,
            "transient": 200.0,
        }
    )
    sea.to_csv(out / "sea.csv", index=False)
    run_batch(out / "sea.csv", out / "sea", progress=False, resume=True)
    stats = batch_statistics(out / "sea", ["hs", "tp"], exposure=10800.0, progress=False)
    write_report(out / "sea")

    result = {
        "labels": dict(zip(summary["scenario_id"], summary["motion"], strict=True)),
        "max_lmu_force": dict(zip(elements["scenario_id"], elements["max_force"], strict=True)),
        "sea_lmu_force_mpm_3h": float(stats["lmu_force_mpm"].iloc[0]),
        "reports": [str(out / "sweep" / "report.html"), str(out / "sea" / "report.html")],
    }
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
