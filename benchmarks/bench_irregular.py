"""Irregular-sea speed, monolithic and coupled.

    python benchmarks/bench_irregular.py [--repeat 3] [--duration 10800]

Prints one JSON object:
* ``monolithic``: the one-body system (Table 1, gap 0) over ``--duration`` seconds, on one
  core: a regular wave (H = 1.5 m, T = 12 s) and JONSWAP seas (Hs = 1.5 m, Tp = 12 s) of
  50, 100, 200 and 400 components: simulated seconds per wall-clock second and the cost
  per simulated second, the ratio of the 200-component sea's speed to the regular wave's
  (target >= 0.25) and the growth of the cost with the number of components;
* ``coupled``: the two-body system co-simulated over 600 s, regular against a 200-component
  JONSWAP sea: simulated seconds per wall-clock second and their ratio (target >= 0.5).

Each figure is the minimum wall time of ``--repeat`` runs, taken in turn (interleaved), after
one warm-up run that fits the radiation model and builds the FMUs.
"""

import argparse
import json
import os
import time
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from floatover_fmu.models.reference import run_reference  # noqa: E402
from orchestrator.scenario.coupled import run_coupled  # noqa: E402

REGULAR = {"wave_height": 1.5, "wave_period": 12.0}


def _row(system, duration, n_components=None):
    if n_components is None:
        periods = int(round(duration / 12.0))
        return {"system": system, **REGULAR, "n_periods": periods, "transient_periods": 0}
    return {
        "system": system,
        "sea": "jonswap",
        "hs": 1.5,
        "tp": 12.0,
        "seed": 1,
        "n_components": n_components,
        "duration": duration,
        "transient": 0.0,
    }


def _timed(run, row):
    t0 = time.perf_counter()
    run(row)
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=10800.0)
    parser.add_argument("--coupled-duration", type=float, default=600.0)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    cases = {"regular": None, **{f"jonswap_{n}": n for n in (50, 100, 200, 400)}}
    rows = {k: _row("one_body", args.duration, n) for k, n in cases.items()}
    for row in rows.values():
        run_reference(row)  # warm: the fit, the imports
    best = {k: float("inf") for k in rows}
    for _ in range(args.repeat):
        for k, row in rows.items():
            best[k] = min(best[k], _timed(run_reference, row))
    mono = {
        k: {
            "wall_s": round(t, 3),
            "sim_s_per_wall_s": round(args.duration / t, 1),
            "wall_us_per_sim_s": round(1e6 * t / args.duration, 1),
        }
        for k, t in best.items()
    }
    speed = {k: args.duration / t for k, t in best.items()}
    mono["ratio_200_to_regular"] = round(speed["jonswap_200"] / speed["regular"], 3)
    mono["target_ratio"] = 0.25
    mono["cost_400_over_50"] = round(best["jonswap_400"] / best["jonswap_50"], 2)
    co_rows = {
        "regular": _row("two_body", args.coupled_duration),
        "jonswap_200": _row("two_body", args.coupled_duration, 200),
    }
    for row in co_rows.values():
        run_coupled(row)  # warm: the FMUs built and loaded once
    co_best = {k: float("inf") for k in co_rows}
    for _ in range(args.repeat):
        for k, row in co_rows.items():
            co_best[k] = min(co_best[k], _timed(run_coupled, row))
    coupled = {
        k: {"wall_s": round(t, 2), "sim_s_per_wall_s": round(args.coupled_duration / t, 1)}
        for k, t in co_best.items()
    }
    coupled["ratio_irregular_to_regular"] = round(co_best["regular"] / co_best["jonswap_200"], 3)
    coupled["target_ratio"] = 0.5
    print(
        json.dumps({"duration_s": args.duration, "monolithic": mono, "coupled": coupled}, indent=2)
    )


if __name__ == "__main__":
    main()
