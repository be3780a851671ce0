"""Speed of the exact monolithic solver.

    python benchmarks/bench_monolithic.py [--jobs 2]

Prints one JSON object:
* ``one_body_T22``: simulated seconds per wall-clock second of the one-body barge at
  T = 22 s, h = 1.5 m, over 300 wave periods on one core (the solver loop alone, and the
  whole run with recording and forces; the radiation fit is done once beforehand);
* ``fig10_sweep``: wall time of the Fig. 10 sweep (T = 4..26 s, 300 analysed periods after
  100 transient periods each, classification included) on ``--jobs`` processes.
"""

import argparse
import json
import time
from multiprocessing import Pool

import numpy as np

from floatover_fmu.models.reference import build_system, run_reference


def one_body(repeat=5):
    row = {"system": "one_body", "wave_period": 22.0, "wave_height": 1.5, "n_periods": 300}
    system, period, _ = build_system(row)
    h = period / 64
    x0 = np.zeros(system.n)
    loop, full = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        system.simulate(x0, 300 * period, h)
        loop.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        run_reference(row)
        full.append(time.perf_counter() - t0)
    sim = 300 * period
    return {
        "simulated_s": sim,
        "solver_wall_s": min(loop),
        "solver_sim_s_per_wall_s": round(sim / min(loop)),
        "run_wall_s": min(full),
        "run_sim_s_per_wall_s": round(sim / min(full)),
        "target_sim_s_per_wall_s": 20000,
    }


def _sweep_case(period):
    from orchestrator.scenario.motion import classify

    rec = run_reference(
        {
            "system": "one_body",
            "wave_period": float(period),
            "wave_height": 1.5,
            "n_periods": 300,
            "transient_periods": 100,
        }
    )
    return period, classify(rec.series, rec.events, rec.period).label


def sweep(jobs):
    t0 = time.perf_counter()
    with Pool(jobs) as pool:
        labels = dict(pool.map(_sweep_case, range(4, 27)))
    return {
        "jobs": jobs,
        "wall_s": round(time.perf_counter() - t0, 2),
        "target_s": 15.0,
        "labels": labels,
    }


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    print(json.dumps({"one_body_T22": one_body(), "fig10_sweep": sweep(args.jobs)}, indent=2))


if __name__ == "__main__":
    main()
