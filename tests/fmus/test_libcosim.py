"""The same FMUs in OSP libcosim (libcosimpy): the Barge gives fmpy's result."""

import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

SCRIPT = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_step_size(int(0.1e9))
idx = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="barge"))
refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
ex.real_initial_value(idx, refs["wave_period"], 10.0)
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
ex.simulate_until(int(100e9))
print(*obs.last_real_values(idx, [refs["z"], refs["v"]]))
"""


def test_barge_in_libcosim_matches_fmpy(fmu_dir):
    """Both masters call fmi2DoStep with the same 0.1 s steps and the unit's step is exact,
    so the heave after 100 s agrees to round-off (1e-12 of the amplitude). Run in its own
    process: libcosim and fmpy each load the FMU's binary."""
    pytest.importorskip("libcosimpy")
    fmu = str(fmu_dir / "Barge.fmu")
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, fmu], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    z_cosim, v_cosim = map(float, proc.stdout.split()[-2:])
    ref = simulate_fmu(
        fmu,
        stop_time=100.0,
        step_size=0.1,
        output_interval=0.1,
        start_values={"wave_period": 10.0},
        output=["z", "v"],
    )
    scale = np.abs(ref["z"]).max()
    assert abs(z_cosim - ref["z"][-1]) < 1e-12 * scale + 1e-15
    assert abs(v_cosim - ref["v"][-1]) < 1e-12 * np.abs(ref["v"]).max() + 1e-15
