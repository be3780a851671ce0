"""Speed of heave, roll and pitch with four LMUs against the heave-only model, same run.

    python benchmarks/bench_heave_roll_pitch.py [--repeat 5] [--periods 50]

Prints one JSON object with the minima over ``--repeat`` interleaved runs (each after a
warm-up run, so the radiation fits and the FMUs come from their caches):

* ``monolithic``: the one-body barge at T = 10 s, H = 1.5 m over ``--periods`` periods,
  heave only (the paper's lumped LMU) and in heave, roll and pitch with the four default
  LMUs in a quartering sea (135 deg): wall time, simulated seconds per wall-clock second and
  the ratio of the speeds (target >= 0.25);
* ``coupled``: the two-body system co-simulated, heave only (Barge + Deck) and in heave,
  roll and pitch (Barge + Deck, four LMUs, six DSUs), over 20 periods: the same
  figures (target >= 1/3), with steps and event rejections.
"""

import argparse
import json
import time

from floatover_fmu.models.reference import run_reference
from floatover_fmu.models.scenario import Scenario


def _case(system, dofs, periods):
    extra = {"dofs": "heave_roll_pitch", "wave_heading": 135.0} if dofs == "hrp" else {}
    return Scenario(
        system=system,
        wave_height=1.5,
        wave_period=10.0,
        n_periods=10,
        transient_periods=periods - 10,
        scenario_id=f"{system}_{dofs}",
        **extra,
    )


def _timed(run):
    t0 = time.perf_counter()
    rec = run()
    return time.perf_counter() - t0, rec


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--periods", type=int, default=50)
    parser.add_argument("--coupled-periods", type=int, default=20)
    args = parser.parse_args(argv)
    from orchestrator.scenario.coupled import run_coupled

    mono = {k: _case("one_body", k, args.periods) for k in ("heave", "hrp")}
    co = {k: _case("two_body", k, args.coupled_periods) for k in ("heave", "hrp")}
    runs = {
        ("monolithic", "heave"): lambda: run_reference(mono["heave"]),
        ("monolithic", "hrp"): lambda: run_reference(mono["hrp"]),
        ("coupled", "heave"): lambda: run_coupled(co["heave"]),
        ("coupled", "hrp"): lambda: run_coupled(co["hrp"]),
    }
    for run in runs.values():  # warm-up: fits and FMUs into their caches
        run()
    best, recs = {}, {}
    for _ in range(args.repeat):
        for key, run in runs.items():
            wall, rec = _timed(run)
            best[key] = min(best.get(key, wall), wall)
            recs[key] = rec
    out = {}
    for mode, periods in (("monolithic", args.periods), ("coupled", args.coupled_periods)):
        sim = periods * 10.0
        entry = {"simulated_s": sim}
        for k in ("heave", "hrp"):
            entry[f"{k}_wall_s"] = round(best[(mode, k)], 4)
            entry[f"{k}_sim_s_per_wall_s"] = round(sim / best[(mode, k)], 1)
            meta = recs[(mode, k)].meta
            if mode == "coupled":
                entry[f"{k}_accepted_steps"] = meta["accepted_steps"]
                entry[f"{k}_rejected_event"] = meta["rejected_event"]
                entry[f"{k}_rejected_error"] = meta["rejected_error"]
        entry["speed_ratio_hrp_to_heave"] = round(best[(mode, "heave")] / best[(mode, "hrp")], 3)
        entry["target_ratio"] = 0.25 if mode == "monolithic" else round(1 / 3, 3)
        out[mode] = entry
    out["repeat"] = args.repeat
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
