"""The allowable Hs between the default study's Tp columns against separate studies there.

    python benchmarks/compare_operability_between.py [--jobs 2] [--tp 9.25,11.25,12.75]

Runs the embedded operability study (``orchestrator/study/campaigns/two_body_operability.toml``)
and, for each ``--tp``, the same study with that one Tp column (the same base, seeds,
exposure and limits: common random numbers). Prints one JSON object: the default study's
wall time and columns, and per Tp the allowable Hs read from the default study's table
(linear in Tp between its columns, as docs/operability.md states), the separate study's, and
their difference in percent.
"""

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.study.extremes import parse_allowable  # noqa: E402
from orchestrator.study.operability import DEFAULT_STUDY, read_study, run_study  # noqa: E402


def _allowable(result):
    return {float(tp): parse_allowable(v)[0] for tp, v in result["allowable_hs"].items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--tp", default="9.25,11.25,12.75")
    args = parser.parse_args(argv)
    study = read_study(DEFAULT_STUDY)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        default = run_study(study, Path(tmp) / "default", jobs=args.jobs, progress=False)
        wall = time.perf_counter() - t0
        table = _allowable(default)
        tps = np.array(sorted(table))
        hs = np.array([table[t] for t in tps])
        out = {
            "default_study": {
                "wall_s": round(wall, 1),
                "realisations": default["realisations"],
                "tp_columns": len(tps),
                "tp_step_s": float(np.diff(tps).max()),
            },
            "between": {},
        }
        for tp in (float(v) for v in args.tp.split(",")):
            one = dataclasses.replace(study, grid={**study.grid, "tp": [tp]})
            separate = _allowable(
                run_study(one, Path(tmp) / f"tp{tp:g}", jobs=args.jobs, plot=False, progress=False)
            )[tp]
            read = float(np.interp(tp, tps, hs))
            out["between"][f"{tp:g}"] = {
                "default_study_interpolated_m": round(read, 4),
                "separate_study_m": round(separate, 4),
                "difference_percent": round(100 * (read / separate - 1), 2),
            }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
