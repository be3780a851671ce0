"""Speed of six-DOF runs: a regular wave and an irregular sea, with the contact modes built.

    python benchmarks/bench_six_dof.py [--repeat 3] [--components 20]

Prints one JSON object with the minima over ``--repeat`` runs (after a warm-up run, so the
6x6 radiation fit comes from its cache): the one-body barge with the default LMUs, cones,
fenders and moorings, at 135 deg, (a) H = 1.5 m, T = 10 s over 30 periods and (b) a
JONSWAP sea (Hs 1.5 m, Tp 10 s, ``--components`` components) over 100 s: wall time,
simulated seconds per wall-clock second, the contact sets visited and the distinct
generators among them (contact sets whose cones are closed but not engaged share one).
"""

import argparse
import json
import time

import numpy as np

from floatover_fmu.models.reference import build_system

REGULAR = {"wave_height": 1.5, "wave_period": 10.0}


def _case(components):
    base = {"system": "one_body", "dofs": "six_dof", "wave_heading": 135.0}
    irregular = {"sea": "jonswap", "hs": 1.5, "tp": 10.0, "duration": 100.0, "transient": 0.0}
    return {
        "regular": ({**base, **REGULAR}, 300.0),
        "irregular": ({**base, **irregular, "seed": 3, "n_components": components}, 100.0),
    }


def _run(row, t_end):
    t0 = time.perf_counter()
    system, period, _ = build_system(row)
    system.simulate(np.zeros(system.n), t_end, period / 64)
    wall = time.perf_counter() - t0
    if getattr(system, "_sup", None):  # the superposed solver: its contact sets
        return wall, len(system._sup), len(system._by_generator)
    modes = system._modes
    unique = len({id(getattr(m, "core", m)) for m in modes.values()})
    return wall, len(modes), unique


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--components", type=int, default=20)
    args = parser.parse_args(argv)
    out = {}
    for name, (row, t_end) in _case(args.components).items():
        _run(row, 10.0)  # the fit, cached
        runs = [_run(row, t_end) for _ in range(args.repeat)]
        wall = min(r[0] for r in runs)
        out[name] = {
            "simulated_s": t_end,
            "wall_s": round(wall, 3),
            "simulated_per_wall": round(t_end / wall, 2),
            "contact_sets": runs[0][1],
            "distinct_generators_built": runs[0][2],
        }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
