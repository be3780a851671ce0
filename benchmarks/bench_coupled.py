"""Co-simulation speed and convergence.

    python benchmarks/bench_coupled.py [--periods 50] [--tolerance 1e-3]

Prints one JSON object:
* ``two_body_T22``: the two-body system (Table 1, h = 1.5 m, T = 22 s) over ``--periods``
  wave periods (the last 10 analysed) co-simulated by the event-locating master at the
  default tolerance: simulated seconds per wall-clock second (the whole run: loading the
  FMUs, fitting the radiation model, stepping, recording), steps and iterations, the
  monolithic solver's time on the same case and the ratio, and the acceptance figures
  against the monolithic solution (labels, peak LMU and DSU forces, penetration instants);
* ``recording_cost``: the coupled run with its analysed periods recorded at T/512 (the
  default) and at T/128: wall time and steps;
* ``convergence``: one-body and two-body heave error against the exact solution (relative
  to the heave amplitude) for coupling tolerances 1e-3 .. 1e-6 over two wave periods.
"""

import argparse
import json
import time

import numpy as np

from floatover_fmu.models.reference import run_reference
from orchestrator.coupled import DEFAULT_TOLERANCE, run_coupled
from orchestrator.results import summarize


def speed(periods, tolerance, analysed=10):
    """The last ``analysed`` of ``periods`` wave periods are classified and compared."""
    row = {
        "scenario_id": "bench",
        "system": "two_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": analysed,
        "transient_periods": periods - analysed,
    }
    t0 = time.perf_counter()
    mono = run_reference(row, steps_per_period=512)
    t_mono = time.perf_counter() - t0
    t0 = time.perf_counter()
    co = run_coupled(row, tolerance=tolerance)
    t_co = time.perf_counter() - t0
    sm, sc = summarize(mono), summarize(co)
    sim = periods * 22.0
    t_m = mono.events["t"][mono.events["kind"] == "penetration"].to_numpy()
    t_c = co.events["t"][co.events["kind"] == "penetration"].to_numpy()
    return {
        "simulated_s": sim,
        "tolerance": tolerance,
        "coupled_wall_s": round(t_co, 2),
        "coupled_sim_s_per_wall_s": round(sim / t_co, 1),
        "target_sim_s_per_wall_s": 100,
        "monolithic_wall_s": round(t_mono, 3),
        "ratio_coupled_to_monolithic": round(t_co / t_mono, 1),
        "accepted_steps": co.meta["accepted_steps"],
        "iterations": co.meta["iterations"],
        "rejected_error": co.meta["rejected_error"],
        "rejected_event": co.meta["rejected_event"],
        "motion": [sm["motion"], sc["motion"]],
        "lmu_peak_rel_diff": sc["max_lmu_force"] / sm["max_lmu_force"] - 1,
        "dsu_peak_rel_diff": sc["max_dsu_force"] / sm["max_dsu_force"] - 1,
        "impact_instants_max_diff_over_T": (
            float(np.max(np.abs(t_c - t_m))) / 22.0 if len(t_c) == len(t_m) else None
        ),
        "impacts": [len(t_m), len(t_c)],
    }


def recording_cost(repeat=3):
    """What the T/512 record of the analysed periods costs against T/128: two-body, T = 22 s,
    40 transient and 10 analysed periods, minimum wall time of ``repeat`` interleaved runs."""
    row = {
        "scenario_id": "rec",
        "system": "two_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": 10,
        "transient_periods": 40,
    }
    times, steps = {128: [], 512: []}, {}
    for _ in range(repeat):
        for per_period in times:
            t0 = time.perf_counter()
            co = run_coupled(row, records_per_period=per_period)
            times[per_period].append(time.perf_counter() - t0)
            steps[per_period] = co.meta["accepted_steps"]
    return {
        f"records_per_period_{k}": {"wall_s": round(min(v), 3), "accepted_steps": steps[k]}
        for k, v in times.items()
    } | {"ratio_512_to_128": round(min(times[512]) / min(times[128]), 3)}


def convergence():
    table = {}
    for system in ("one_body", "two_body"):
        row = {
            "scenario_id": "conv",
            "system": system,
            "wave_period": 22.0,
            "wave_height": 1.5,
            "n_periods": 2,
            "transient_periods": 0,
        }
        mono = run_reference(row, steps_per_period=128)
        col = "z"
        rows = []
        for tol in (1e-3, 1e-4, 1e-5, 1e-6):
            t0 = time.perf_counter()
            co = run_coupled(row, tolerance=tol)
            ref = mono.series[col].reindex(co.series.index)
            err = float(np.max(np.abs(co.series[col] - ref)) / np.max(np.abs(ref)))
            rows.append(
                {
                    "tolerance": tol,
                    "heave_error": err,
                    "steps": co.meta["accepted_steps"],
                    "wall_s": round(time.perf_counter() - t0, 2),
                }
            )
        table[system] = rows
    return table


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--periods", type=int, default=50)
    parser.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE)
    args = parser.parse_args()
    print(
        json.dumps(
            {
                "two_body_T22": speed(args.periods, args.tolerance),
                "recording_cost": recording_cost(),
                "convergence": convergence(),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
