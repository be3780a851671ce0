"""Co-simulation speed and convergence.

    python benchmarks/bench_coupled.py [--periods 50] [--tolerance 1e-3]
    python benchmarks/bench_coupled.py --against OTHER_TREE [--repeat 5] [--case one_body_hrp]

With ``--against``, only the two-body case at T = 22 s over ``--periods`` periods (or,
``--case one_body_hrp``, the one-body heave-roll-pitch system with four LMUContact units
at T = 10 s in head seas; ``--case two_body_hrp``, the two-body one at 135 deg), timed as
``two_body_T22`` below times it (the monolithic run first, then the whole coupled run:
loading the FMUs, stepping, recording), by this tree and by another one (a ``git
worktree`` of an earlier commit) in separate processes, interleaved ``--repeat`` times
after one warm-up each (FMUs built, radiation fit cached); prints the minima, their ratio
and each tree's steps. Otherwise prints one
JSON object:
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
from orchestrator.scenario.coupled import DEFAULT_TOLERANCE, run_coupled
from orchestrator.scenario.results import summarize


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


def profile_breakdown(periods=20):
    """Where a coupled run's time goes (two-body, T = 22 s, ``periods`` periods, under
    cProfile, so every figure is inflated alike): the FMI calls by kind (their time
    includes the unit's own work inside the FMU), the units' arithmetic, the master's own
    arithmetic, and the calls per accepted step; and the floor of one FMI call, a
    one-variable fmi2GetReal through ctypes into the pythonfmu slave."""
    import cProfile
    import pstats

    row = {
        "scenario_id": "prof",
        "system": "two_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": 5,
        "transient_periods": periods - 5,
    }
    run_coupled({**row, "n_periods": 1, "transient_periods": 0})  # FMUs built and fitted
    prof = cProfile.Profile()
    prof.enable()
    co = run_coupled(row)
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values())
    steps = co.meta["accepted_steps"]

    def cum(file_part, name):
        hits = [v for (f, _, n), v in stats.items() if file_part in f and n == name]
        return sum(v[3] for v in hits), sum(v[1] for v in hits)

    out = {"accepted_steps": steps, "profiled_s": round(total, 2)}
    for name in ("do_step", "set", "get", "get_state", "set_state", "free_state"):
        t, n = cum("orchestrator/master/slave.py", name)
        out[f"fmi_{name}"] = {"s": round(t, 2), "calls_per_step": round(n / steps, 2)}
    units = sum(
        v[3] for (f, _, n), v in stats.items() if f.endswith("models/units.py") and n == "step"
    )
    out["units_step_inside_fmus_s"] = round(units, 2)
    master = sum(
        v[2]
        for (f, _, _), v in stats.items()
        if "orchestrator/master/algorithm.py" in f or "orchestrator/master/coupling.py" in f
    )
    out["master_own_s"] = round(master, 2)
    # the floor: one fmi2GetReal of one variable
    from orchestrator.master.slave import Slave
    from orchestrator.scenario.coupled import system_files

    slave = Slave(system_files()["two_body"].parent / "Barge.fmu", "floor")
    slave.initialize(0.0)
    vr = [slave.vr("z")]
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        slave.get_real(vr)
    out["floor_one_get_real_us"] = round(1e6 * (time.perf_counter() - t0) / n, 2)
    slave.close()
    return out


def recording_cost(repeat=3):
    """What the record costs: T/128, T/256 (the default) and T/512 record times over the
    whole run: two-body, T = 22 s, 40 transient and 10 analysed periods, minimum wall time
    of ``repeat`` interleaved runs."""
    row = {
        "scenario_id": "rec",
        "system": "two_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": 10,
        "transient_periods": 40,
    }
    times, steps = {128: [], 256: [], 512: []}, {}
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


_SPEED = """
import json, sys, time
from floatover_fmu.models.reference import run_reference
from orchestrator.scenario.coupled import run_coupled
row = dict(scenario_id="bench", system="two_body", wave_period=22.0, wave_height=1.5,
           n_periods=10, transient_periods=int(sys.argv[1]) - 10)
try:  # a tree from before one runner ran every system
    from orchestrator.scenario.positioned import run_positioned
except ImportError:
    run_positioned = run_coupled
if sys.argv[2] == "one_body_hrp":  # four LMUContact units on a Barge, head seas
    run_coupled = run_positioned
    row.update(system="one_body", dofs="heave_roll_pitch", wave_period=10.0,
               wave_heading=180.0)
if sys.argv[2] == "two_body_hrp":  # Barge and Deck, quartering seas
    run_coupled = run_positioned
    row.update(dofs="heave_roll_pitch", wave_period=10.0, wave_heading=135.0)
run_reference(row, steps_per_period=512)  # as speed() does: the libraries loaded first
t0 = time.perf_counter()
co = run_coupled(row)
print(json.dumps({"wall_s": time.perf_counter() - t0, "steps": co.meta["accepted_steps"],
                  "iterations": co.meta["iterations"]}))
"""


#: the cases of --against: the two-body heave system, and the one-body heave-roll-pitch one
CASES = {
    "two_body": "two_body, T = 22 s",
    "one_body_hrp": "one_body heave-roll-pitch, four LMUContact units, T = 10 s, 180 deg",
    "two_body_hrp": "two_body heave-roll-pitch, Barge + Deck, T = 10 s, 135 deg",
}


def against(other, periods, repeat, case="two_body"):
    """This tree against ``other`` on ``case`` (:data:`CASES`; the two-body T = 22 s case
    by default): minima of interleaved whole runs (each its own process, BLAS on one
    thread, FMUs in a folder per tree)."""
    import os
    import tempfile
    from pathlib import Path

    from _processes import run_json

    here = Path(__file__).resolve().parents[1]
    work = Path(tempfile.mkdtemp(prefix="bench_coupled_"))
    trees = {"this": here, "other": Path(other).resolve()}

    def run(name):
        env = {
            **os.environ,
            "PYTHONPATH": str(trees[name]),
            "OPENBLAS_NUM_THREADS": "1",
            "FLOATOVER_FMU_DIR": str(work / name),
        }
        return run_json(_SPEED, [periods, case], env=env, cwd=work)

    for name in trees:  # warm-up: FMUs built, radiation fit cached
        run(name)
    walls = {name: [] for name in trees}
    last = {}
    for _ in range(repeat):
        for name in trees:
            last[name] = run(name)
            walls[name].append(last[name]["wall_s"])
    out = {
        "case": f"{CASES[case]}, {periods} periods, default tolerance",
        "other": str(trees["other"]),
        "repeat": repeat,
    }
    for name in trees:
        out[name] = {
            "min_wall_s": round(min(walls[name]), 3),
            "walls_s": [round(w, 3) for w in walls[name]],
            "accepted_steps": last[name]["steps"],
            "iterations": last[name]["iterations"],
        }
    out["speed_up_this_over_other"] = round(min(walls["other"]) / min(walls["this"]), 3)
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--periods", type=int, default=50)
    parser.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE)
    parser.add_argument("--against", help="another source tree to compare the speed with")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--case", choices=list(CASES), default="two_body", help="with --against")
    args = parser.parse_args()
    if args.against:
        print(json.dumps(against(args.against, args.periods, args.repeat, args.case), indent=2))
        return
    print(
        json.dumps(
            {
                "two_body_T22": speed(args.periods, args.tolerance),
                "profile": profile_breakdown(),
                "recording_cost": recording_cost(),
                "convergence": convergence(),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
