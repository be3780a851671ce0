"""The cost of confirming a marginal label: the paper's one-body case at T = 25 s (a point
of the Fig. 10 sweep), 800 transient and 40 analysed periods, co-simulated at the default
tolerance; its label is within 10x of the coupling error, so ``run_scenario`` runs it again
at 1/100 of the tolerance from the first run's units' states RESTART_PERIODS before the
end of its transient.

    python benchmarks/bench_confirm.py [--transient 800]

Prints one JSON object: the first run's and the confirmation's wall times (the
confirmation timed as the whole ``run_scenario`` less the first run, measured alone), their
ratio, the labels and margins, and the monolithic label. A first run whose label is not
marginal is confirmed all the same (``forced``), so that the confirmation's cost is measured.
"""

import argparse
import json
import time
import warnings

from orchestrator.scenario.run import run_scenario


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transient", type=int, default=800)
    args = parser.parse_args()
    row = {
        "scenario_id": "one_T25",
        "system": "one_body",
        "wave_height": 1.5,
        "wave_period": 25.0,
        "n_periods": 40,
        "transient_periods": args.transient,
    }
    _, mono = run_scenario(row)
    t0 = time.perf_counter()
    _, first = run_scenario(row, mode="coupled", confirm=False)
    t_first = time.perf_counter() - t0
    from orchestrator.scenario import results

    forced = not results.marginal(first.get("label_margin"))
    real, calls = results.marginal, []
    if forced:  # the first call (the first run's label) says marginal, the later ones ask
        results.marginal = lambda m: not calls.append(m) and len(calls) == 1 or real(m)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            rec, confirmed = run_scenario(row, mode="coupled")
    finally:
        results.marginal = real
    t_both = time.perf_counter() - t0
    out = {
        "case": f"one_body, T = 25 s, {args.transient} transient and 40 analysed periods",
        "monolithic_motion": mono["motion"],
        "first": {
            "wall_s": round(t_first, 1),
            "motion": first["motion"],
            "label_margin": first.get("label_margin"),
        },
        "confirmed": confirmed.get("confirmed") is not None,
        "forced": forced,
    }
    if out["confirmed"]:
        out["confirmation"] = {
            "wall_s": round(t_both - t_first, 1),
            "tolerance": rec.meta["tolerance"],
            "restarted_at_s": confirmed["confirmed"].get("restarted_at"),
            "motion": confirmed["motion"],
            "label_margin": confirmed.get("label_margin"),
            "accepted_steps": rec.meta["accepted_steps"],
        }
        out["confirmation_over_first"] = round((t_both - t_first) / t_first, 2)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
