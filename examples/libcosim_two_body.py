"""Run the shipped two-body SSP system in OSP libcosim and compare with floatover's master.

    python examples/libcosim_two_body.py [--step 0.005] [--stop 30]

libcosim's fixed-step master holds inputs over a step, has no rollback and no event
location, so with the 4e9 N/m DSU spring its result is first order in the step and the
contact switches are late by up to a step. floatover's event-locating master (waveform
iteration, error control, located impacts) converges to the exact monolithic solution.
Prints the barge and deck heave at the stop time from libcosim, from floatover's master
and from the exact monolithic solver, as one JSON object.
"""

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from floatover_fmu.models.reference import run_reference
from orchestrator.scenario.coupled import run_coupled, system_files


def libcosim_run(ssd, step, stop):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssd), step_size=int(round(step * 1e9)))
    barge = ex.slave_index_from_instance_name("Barge")
    deck = ex.slave_index_from_instance_name("Deck")
    refs_b = {v.name.decode(): v.reference for v in ex.slave_variables(barge)}
    refs_d = {v.name.decode(): v.reference for v in ex.slave_variables(deck)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ex.simulate_until(int(round(stop * 1e9)))
    z = obs.last_real_values(barge, [refs_b["z"]])[0]
    z_deck = obs.last_real_values(deck, [refs_d["z_deck"]])[0]
    return z, z_deck


def compare(step=0.005, stop=30.0, tolerance=1e-5):
    """Heave at ``stop`` from libcosim, floatover's master and the monolithic solver."""
    ssd = system_files()["two_body"]
    # libcosim runs in a process of its own: two masters loading the same pythonfmu
    # binaries into one interpreter have crashed at exit ("corrupted double-linked list")
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        z_lc, zd_lc = pool.submit(libcosim_run, str(ssd), step, stop).result()
    row = {
        "scenario_id": "interop",
        "system": "two_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": 2,
        "transient_periods": 0,
    }
    co = run_coupled(row, tolerance=tolerance, records_per_period=22 * 8)
    mono = run_reference(row, steps_per_period=22 * 8)
    at = lambda s, c: float(s[c].iloc[np.argmin(np.abs(s.index - stop))])  # noqa: E731
    amp = float(np.abs(mono.series["z"]).max())
    out = {
        "stop_time": stop,
        "libcosim_step": step,
        "floatover_tolerance": tolerance,
        "z_monolithic": at(mono.series, "z"),
        "z_floatover": at(co.series, "z"),
        "z_libcosim": z_lc,
        "z_deck_libcosim": zd_lc,
        "heave_amplitude": amp,
    }
    out["libcosim_error_rel_amplitude"] = abs(z_lc - out["z_monolithic"]) / amp
    out["floatover_error_rel_amplitude"] = abs(out["z_floatover"] - out["z_monolithic"]) / amp
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--step", type=float, default=0.005)
    parser.add_argument("--stop", type=float, default=30.0)
    args = parser.parse_args()
    print(json.dumps(compare(args.step, args.stop), indent=2))
