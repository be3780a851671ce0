"""Every shipped scenario, run by the exact solver of this tree and of another one.

    python benchmarks/compare_monolithic.py --against OTHER_TREE

Prints one JSON object: per scenario, whether the time series and the events (times, kinds,
states) are bit for bit the same, and the largest relative difference of the exact contact
peaks; then the counts. It is how a change that should not move a number (a faster solver,
a refactoring) is checked against the commit before it, for example a ``git worktree``.
"""

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]

RUN = """
import glob, pickle, sys
from floatover_fmu.models.reference import run_reference
from orchestrator.scenario.schema import read_scenarios
out = {}
for csv in sorted(glob.glob(sys.argv[1] + "/scenarios/*.csv")):
    try:
        rows = read_scenarios(csv)
    except ValueError:  # columns the other tree does not know: compared by neither
        print("skipped", csv, file=sys.stderr)
        continue
    for row in rows:
        if "coupled" not in csv:
            rec = run_reference(row)
            out[csv.rsplit("/", 1)[-1] + ":" + row["scenario_id"]] = (rec.series, rec.events)
pickle.dump(out, open(sys.argv[2], "wb"))
"""


def _run(tree, path):
    env = {**os.environ, "PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1"}
    # run from the temporary folder: the current folder comes first on sys.path
    subprocess.run(
        [sys.executable, "-c", RUN, str(HERE), str(path)], env=env, check=True, cwd=path.parent
    )
    with open(path, "rb") as f:
        return pickle.load(f)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, required=True, help="another source tree")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="compare_monolithic_"))
    this, other = _run(HERE, work / "this.pkl"), _run(args.against.resolve(), work / "other.pkl")
    peaks = ("peak_force", "peak_penetration")
    cases = {}
    skipped = sorted(set(this) - set(other))
    for key in this:
        if key not in other:
            continue
        (sa, ea), (sb, eb) = this[key], other[key]
        same = sa.equals(sb) and ea.drop(columns=list(peaks)).equals(eb.drop(columns=list(peaks)))
        worst = 0.0
        for col in peaks:
            a, b = ea[col].to_numpy(), eb[col].to_numpy()
            m = ~np.isnan(a) & (a != 0)
            if m.any():
                worst = max(worst, float(np.max(np.abs(a[m] - b[m]) / np.abs(a[m]))))
        cases[key] = {"series_and_events_identical": bool(same), "peak_max_rel_diff": worst}
    print(
        json.dumps(
            {
                "against": str(args.against),
                "scenarios": len(cases),
                "not_in_other": skipped,
                "identical": sum(c["series_and_events_identical"] for c in cases.values()),
                "peak_max_rel_diff": max(c["peak_max_rel_diff"] for c in cases.values()),
                "cases": cases,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
