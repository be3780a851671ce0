"""One three-hour irregular sea state with the exact solver: solver time and peak memory.

    python benchmarks/bench_sea_state.py [--repeat 5] [--against OTHER_TREE]

A JONSWAP realisation (Hs 1.5 m, Tp 12 s, 200 components, seed 1, 10,800 s after 300 s of
transient) on the one-body and the two-body system, in heave (180 deg) and in heave, roll
and pitch with the four default LMUs (135 deg). Each run is its own process (BLAS on one
thread), after a warm-up run that fills the radiation-fit cache. Prints one JSON object:
per case the minimum over ``--repeat`` runs of the solver's ``wall_time_s`` and of the
process's peak RSS [MB], the impact count and the largest LMU force. With ``--against``,
the same cases from another source tree, interleaved run by run, and the speed-ups and
memory ratios of this tree over it.
"""

import argparse
import json
import os
import tempfile
from pathlib import Path

from _processes import run_json

HERE = Path(__file__).resolve().parents[1]
CASES = {
    "one_body_heave": ("one_body", "heave", 180.0),
    "one_body_hrp_135": ("one_body", "heave_roll_pitch", 135.0),
    "two_body_heave": ("two_body", "heave", 180.0),
    "two_body_hrp_135": ("two_body", "heave_roll_pitch", 135.0),
}

_RUN = """
import json, resource, sys
from orchestrator.scenario.run import run_scenario
from floatover_fmu.models.scenario import Scenario
system, dofs, heading = sys.argv[1], sys.argv[2], float(sys.argv[3])
sc = Scenario(system=system, dofs=dofs, sea="jonswap", hs=1.5, tp=12.0, wave_heading=heading,
              n_components=200, duration=10800.0, transient=300.0, seed=1, scenario_id="s")
_, summary = run_scenario(sc)
print(json.dumps({"wall_s": summary["wall_time_s"], "impacts": summary["impact_count"],
                  "max_lmu_force": summary["max_lmu_force"],
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _run(tree, case, work):
    env = {**os.environ, "PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1"}
    return run_json(_RUN, CASES[case], env=env, cwd=work)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--against", help="another source tree, run interleaved")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated")
    args = parser.parse_args(argv)
    trees = {"this": HERE}
    if args.against:
        trees["other"] = Path(args.against).resolve()
    cases = args.cases.split(",")
    work = Path(tempfile.mkdtemp(prefix="bench_sea_state_"))
    out = {"repeat": args.repeat, **({"other": str(trees["other"])} if args.against else {})}
    for case in cases:
        runs = {name: [] for name in trees}
        for tree in trees.values():  # warm-up: the radiation fit cached
            _run(tree, case, work)
        for _ in range(args.repeat):
            for name, tree in trees.items():
                runs[name].append(_run(tree, case, work))
        result = {}
        for name, rs in runs.items():
            result[name] = {
                "min_solver_wall_s": round(min(r["wall_s"] for r in rs), 3),
                "min_peak_rss_mb": round(min(r["rss_mb"] for r in rs), 1),
                "impact_count": rs[-1]["impacts"],
                "max_lmu_force": rs[-1]["max_lmu_force"],
            }
        if args.against:
            this, other = result["this"], result["other"]
            result["speed_up"] = round(other["min_solver_wall_s"] / this["min_solver_wall_s"], 2)
            result["rss_ratio"] = round(this["min_peak_rss_mb"] / other["min_peak_rss_mb"], 3)
            result["max_lmu_force_rel_diff"] = abs(
                this["max_lmu_force"] / other["max_lmu_force"] - 1
            )
        out[case] = result
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
