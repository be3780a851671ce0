"""One scenario from Python: build a Scenario, run it with the exact solver and as a
co-simulation of the FMUs, write and read the run file with xarray, and plot it.

    python examples/one_scenario.py [--out DIR]

The paper's two-body system at H = 1.5 m, T = 22 s (the Fig. 14 case): prints both
modes' largest LMU and DSU forces and their relative difference as one JSON object, and
writes DIR/two_body_T22.nc and DIR/two_body_T22.png (default DIR: results/example_one_scenario).
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import xarray as xr  # noqa: E402

from floatover_fmu.models.scenario import Scenario  # noqa: E402
from orchestrator.scenario.run import run_scenario  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/example_one_scenario")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # every input is a typed field; an impossible value raises one clear ParameterError
    sc = Scenario(
        system="two_body",
        scenario_id="two_body_T22",
        wave_height=1.5,
        wave_period=22.0,
        n_periods=10,
        transient_periods=40,
    )
    exact, exact_summary = run_scenario(sc)  # the exact piecewise-linear solver
    coupled, coupled_summary = run_scenario(sc, mode="coupled")  # the FMUs and the master

    path = out / f"{sc.scenario_id}.nc"
    exact.to_netcdf(path, {"scenario_id": sc.scenario_id})
    with xr.open_dataset(path) as ds:  # units and long names on every variable
        t = ds["t"].to_numpy()
        fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        top.plot(t, ds["z"], label="barge, exact")
        top.plot(t, ds["z_deck"], label="deck, exact")
        top.plot(coupled.series.index, coupled.series["z_deck"], "--", label="deck, co-simulated")
        top.set_ylabel(f"heave [{ds['z'].attrs['units']}]")
        top.legend(fontsize=8)
        bottom.plot(t, ds["lmu_force"] / 1e6)
        bottom.set_ylabel("LMU force [MN]")
        bottom.set_xlabel(f"time [{ds['t'].attrs['units']}]")
        top.set_title(f"two body, H 1.5 m, T 22 s: {exact_summary['motion']}")
        fig.tight_layout()
        fig.savefig(out / f"{sc.scenario_id}.png", dpi=120)
        plt.close(fig)

    result = {"motion": exact_summary["motion"], "motion_coupled": coupled_summary["motion"]}
    for key in ("max_lmu_force", "max_dsu_force"):
        a, b = exact_summary[key], coupled_summary[key]
        result.update({key: a, f"{key}_coupled": b, f"{key}_difference": abs(b - a) / a})
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
