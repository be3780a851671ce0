"""Time the radiation fit (IRF + Kung + balanced truncation + report) of each shipped database.

    python benchmarks/bench_fit.py [--repeat 5]

Prints one JSON object: per database the median and best wall time of a full automatic fit
and of a fixed-order fit, with the chosen order and its errors.
"""

import argparse
import json
import statistics
import time

from floatover_fmu.hydro import fit_radiation, load_database


def timed(fn, repeat):
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return result, statistics.median(times), min(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    out = {}
    for name in ("hemisphere", "barge"):
        db = load_database(name)
        fit, med, best = timed(lambda db=db: fit_radiation(db), args.repeat)
        _, med5, best5 = timed(lambda db=db: fit_radiation(db, order=5), args.repeat)
        rep = fit.report
        out[name] = {
            "auto_fit_median_s": round(med, 4),
            "auto_fit_best_s": round(best, 4),
            "order5_fit_median_s": round(med5, 4),
            "order5_fit_best_s": round(best5, 4),
            "auto_order": rep.order,
            "B_max_rel_err": round(rep.B_max_rel_err, 5),
            "A_max_rel_err": round(rep.A_max_rel_err, 5),
            "irf_r2": round(rep.irf_r2, 6),
            "target_s": 1.0,
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
