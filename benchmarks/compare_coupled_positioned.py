"""Every row of a heave-roll-pitch scenario file run monolithic (the exact solver) and
coupled (the FMUs through the master, default tolerance), compared per leg and per DSU.

    python benchmarks/compare_coupled_positioned.py [scenarios/heave_roll_pitch.csv]

Prints one JSON object: per row, both labels, the largest relative difference of the
per-leg peak LMU forces and of the per-DSU peak forces, whether every leg's impact count is
the same, and the wall time of each mode; then the worst difference over the periodic rows
and over all.
"""

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _rel(a, b):
    return abs(a - b) / abs(b) if b else abs(a)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    sys.path.insert(0, str(ROOT))
    from orchestrator.cli import _run_row
    from orchestrator.scenario.schema import read_scenarios

    csv = Path(argv[0]) if argv else ROOT / "scenarios" / "heave_roll_pitch.csv"
    rows, worst = {}, {"periodic": 0.0, "all": 0.0}
    for row in read_scenarios(csv):
        t0 = time.perf_counter()
        _, mono = _run_row(row)
        t1 = time.perf_counter()
        _, co = _run_row(row, mode="coupled")
        t2 = time.perf_counter()
        pairs = list(zip(mono["lmu"], co["lmu"], strict=True))
        lmu = max(_rel(c["max_force"], m["max_force"]) for m, c in pairs)
        dsu = max(
            (
                _rel(c["max_force"], m["max_force"])
                for m, c in zip(mono.get("dsu", []), co.get("dsu", []), strict=True)
            ),
            default=0.0,
        )
        rows[row["scenario_id"]] = {
            "monolithic": mono["motion"],
            "coupled": co["motion"],
            "lmu_peak_rel": lmu,
            "dsu_peak_rel": dsu,
            "same_counts": all(m["impact_count"] == c["impact_count"] for m, c in pairs),
            "wall_s": [round(t1 - t0, 2), round(t2 - t1, 2)],
        }
        worst["all"] = max(worst["all"], lmu, dsu)
        if mono["motion"] != "non-periodic":
            worst["periodic"] = max(worst["periodic"], lmu, dsu)
    print(json.dumps({"rows": rows, "worst": worst}, indent=1))


if __name__ == "__main__":
    main()
