"""Cost of one communication step of each FMU through fmpy, and of the unit's own compute.

    python benchmarks/bench_fmus.py [--steps 20000]

For every unit: microseconds per step of setReal(inputs) + doStep + getReal(outputs)
through fmpy's FMU2Slave, of doStep alone, and of the pure-numpy unit step inside it
(``floatover_fmu.models.units``). Prints one JSON object. The Barge's doStep target is
40 us on this machine.
"""

import argparse
import json
import tempfile
import time

import numpy as np

from floatover_fmu.build import build_fmus
from orchestrator.master.slave import Slave

IO = {
    "Barge": (["F_deck", "F_mooring"], ["z", "v"]),
    "Deck": (["z_barge", "v_barge"], ["F_dsu", "gap_indicator"]),
    "LMUContact": (["z_carrier", "v_carrier"], ["F_lmu", "gap_indicator"]),
    "Mooring": (["z", "v"], ["F_mooring"]),
}


def per_step(fn, steps):
    t0 = time.perf_counter()
    for k in range(steps):
        fn(k)
    return (time.perf_counter() - t0) / steps * 1e6


def unit_cost(name, steps):
    from floatover_fmu.models.assembly import heave_hull, radiation
    from floatover_fmu.models.defaults import TABLE1
    from floatover_fmu.models.excitation import WaveExcitation
    from floatover_fmu.models.rigid import Leg, MassBody, Support
    from floatover_fmu.models.units import RigidBargeUnit, RigidDeckUnit

    if name == "Barge":
        db, fit = radiation("barge")
        excitation = WaveExcitation.harmonic_force(4e7, 2 * np.pi / 22)
        unit = RigidBargeUnit(heave_hull(db, fit), [MassBody(4.59e7)], excitation, 2)
    elif name == "Deck":
        t = TABLE1
        support = Support("DSU", 0.0, 0.0, t["k_dsu"], t["dsu_damping_ratio"])
        leg = Leg("LMU", 0.0, 0.0, t["gap"], t["k_lmu"], t["b_lmu"])
        unit = RigidDeckUnit(MassBody(t["m_deck"]), [support], [leg], ("Heave",))
    else:
        return None
    u, du = np.zeros(2), np.zeros(2)
    return per_step(lambda k: unit.step(0.1, u, du), steps)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        build_fmus(tmp)
        for name, (inputs, outputs) in IO.items():
            with Slave(f"{tmp}/{name}.fmu", name.lower()) as s:
                s.initialize()
                fmu = s.fmu
                vin = [s.vr(n) for n in inputs]
                vout = [s.vr(n) for n in outputs]
                values = [0.0] * len(vin)
                full = per_step(
                    lambda k, f=fmu, a=vin, b=vout, v=values: (
                        f.setReal(a, v),
                        f.doStep(k * 0.1, 0.1),
                        f.getReal(b),
                    ),
                    args.steps,
                )
                step_only = per_step(lambda k, f=fmu: f.doStep(k * 0.1, 0.1), args.steps)
            out[name] = {
                "set_do_get_us": round(full, 2),
                "doStep_us": round(step_only, 2),
                "unit_compute_us": (
                    None if (c := unit_cost(name, args.steps)) is None else round(c, 2)
                ),
            }
    out["Barge"]["doStep_target_us"] = 40.0
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
