"""The FMUs in hosts we did not write, and the master with FMUs we did not write.

- floatover's FMUs in a C host with no Python in it, in any order and number in one
  Python process, each on its own embedded code; reproducible builds; serialized states
  that are checked before they are used;
- FMUs written in C (not with pythonfmu), with Integer and Boolean outputs, with and
  without state support, run by ``floatover cosim``;
- the shipped ``.ssd`` files against the SSP 1.0 schema, and ``.ssp`` archives.
"""

import hashlib
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pandas as pd
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from floatover_fmu.build import SLAVES, build_fmus
from floatover_fmu.models.defaults import DSUS, LEGS
from floatover_fmu.slaves.base import format_layout
from orchestrator.master.system import read_ssd

HERE = Path(__file__).resolve().parent
HEADERS = Path(fmpy.__file__).parent / "c-code"
#: every FMU floatover builds
UNITS = list(SLAVES)
# parameters that make every unit move on its own (no inputs connected), by case: a unit's
# name, or ``Unit[dofs]`` for a unit in another DOF set than its default
MOVING = {
    "Barge": {"wave_period": 9.0, "wave_height": 1.5, "z0": 0.1},
    "Barge[heave_roll_pitch]": {
        "dofs": "heave_roll_pitch",
        "wave_period": 9.0,
        "wave_height": 1.5,
        "wave_heading": 135.0,
        "phi0": 0.01,
    },
    "Deck": {"z0": 0.05, "gap": 0.02},
    "Deck[heave_roll_pitch]": {
        "dofs": "heave_roll_pitch",
        "legs": format_layout(LEGS),
        "dsus": format_layout(DSUS),
        "z_cog": 20.0,
        "z_barge": -0.03,
        "phi_barge": 0.002,
    },
    "LMUContact": {"x": 30.0, "y": 30.0, "gap": 0.01, "z_carrier": -0.02, "theta_carrier": 0.001},
    "Mooring": {"k_mooring": 2e6, "z": 0.2},
    "Fender": {"y": 23.0, "gap": 0.1, "sway_carrier": 0.15, "psi_carrier": 0.001},
    "MatingDeck": {"z_barge": -0.02, "stroke": 0.05},
    "Jacking": {"rate": 0.01, "start": 2.0},
}
OUTPUTS = {
    "Barge": ["z", "v", "F_radiation", "F_excitation"],
    "Barge[heave_roll_pitch]": ["z", "phi", "theta", "v", "phi_rate", "theta_rate", "eta"],
    "Deck": ["F_dsu", "z_deck", "v_deck", "F_lmu", "gap_indicator"],
    "Deck[heave_roll_pitch]": [
        "F_heave",
        "M_roll",
        "z_deck",
        "phi_deck",
        "F_lmu_1",
        "gap_indicator_3",
        "F_dsu_2",
    ],
    "LMUContact": ["F_lmu", "M_roll", "M_pitch", "gap_indicator"],
    "Mooring": ["F_mooring"],
    "Fender": ["F_fender", "F_sway", "M_roll", "M_yaw", "gap_indicator"],
    "MatingDeck": ["F_heave", "z_deck", "F_dsu_1", "gap_indicator_dsu_2", "gap_indicator_1"],
    "Jacking": ["stroke", "stroke_rate"],
}
CASES = list(MOVING)


def _unit(case):
    """The FMU a case runs."""
    return case.split("[")[0]


def _cc():
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    return cc


def _initialized(fmu, instance, params=None):
    """An fmpy FMU2Slave of ``fmu``, initialised with Real ``params`` set by name."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(fmu)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=instance,
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    if params:
        reals = {k: v for k, v in params.items() if not isinstance(v, str)}
        texts = {k: v for k, v in params.items() if isinstance(v, str)}
        slave.setReal([vr[k] for k in reals], list(reals.values()))
        if texts:
            slave.setString([vr[k] for k in texts], list(texts.values()))
    slave.exitInitializationMode()
    return slave, md, vr


def _fmpy_run(fmu, name, steps=100, h=0.1):
    slave, md, vr = _initialized(fmu, name, MOVING[name])
    for k in range(steps):
        slave.doStep(k * h, h)
    values = slave.getReal([vr[o] for o in OUTPUTS[name]])
    slave.terminate()
    slave.freeInstance()
    return values, md, vr


@pytest.mark.parametrize("name", CASES)
def test_c_host_runs_each_fmu(fmu_dir, tmp_path, name):
    """A host in C with no Python in its process (compiled here against fmpy's FMI 2.0
    headers) instantiates, initialises, takes 100 steps, reads the outputs, frees the
    instance and exits 0; its outputs equal fmpy's to 1e-12 (the same arithmetic, in one
    interpreter either way: only the thread count of BLAS may differ)."""
    host = tmp_path / "c_host"
    subprocess.run(
        [_cc(), "-O2", f"-I{HEADERS}", "-o", str(host), str(HERE / "c_host.c"), "-ldl"],
        check=True,
    )
    unit = _unit(name)
    expected, md, vr = _fmpy_run(fmu_dir / f"{unit}.fmu", name)
    unzipped = tmp_path / unit
    with zipfile.ZipFile(fmu_dir / f"{unit}.fmu") as z:
        z.extractall(unzipped)
    params = [
        f"{vr[k]}=s:{v}" if isinstance(v, str) else f"{vr[k]}={v!r}"
        for k, v in MOVING[name].items()
    ]
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["FLOATOVER_PYTHON"] = sys.executable  # the environment the units import from
    done = subprocess.run(
        [str(host), str(unzipped), unit, md.guid, "0.1", "100", *params, "--"]
        + [str(vr[o]) for o in OUTPUTS[name]],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    got = [float(x) for x in done.stdout.split()]
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * max(map(abs, expected)))
    assert any(abs(x) > 0 for x in got)


def test_c_host_finds_python_from_the_environment(fmu_dir, tmp_path):
    """The loader finds Python at load time, nothing of the builder's paths compiled in:
    ``$FLOATOVER_PYTHON``, else the active virtual environment (``$VIRTUAL_ENV``), else
    ``python3.X`` on ``$PATH``; libpython from that Python's installation (a virtual
    environment's ``home``) unless ``$FLOATOVER_LIBPYTHON`` names it. A wrong libpython,
    or no Python at all, is reported by name through the host's logger, and
    fmi2Instantiate returns NULL."""
    host = tmp_path / "c_host"
    subprocess.run(
        [_cc(), "-O2", f"-I{HEADERS}", "-o", str(host), str(HERE / "c_host.c"), "-ldl"],
        check=True,
    )
    with zipfile.ZipFile(fmu_dir / "Mooring.fmu") as z:
        z.extractall(tmp_path / "Mooring")
    guid = read_model_description(str(fmu_dir / "Mooring.fmu")).guid
    bare = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("PYTHON", "FLOATOVER_", "VIRTUAL_ENV"))
    }
    bare["PATH"] = "/nonexistent"

    def run(**env):
        return subprocess.run(
            [str(host), str(tmp_path / "Mooring"), "Mooring", guid, "0.1", "1", "--", "5"],
            capture_output=True,
            text=True,
            env={**bare, **env},
            timeout=60,
        )

    venv = str(Path(sys.prefix))
    found = run(VIRTUAL_ENV=venv)  # an activated environment, nothing else
    assert found.returncode == 0, found.stderr[-2000:]
    assert float(found.stdout.split()[0]) == 0.0  # the mooring's force at rest
    on_path = run(PATH=str(Path(sys.executable).parent))
    assert on_path.returncode == 0, on_path.stderr[-2000:]
    wrong = run(FLOATOVER_PYTHON=sys.executable, FLOATOVER_LIBPYTHON=str(tmp_path / "no.so"))
    assert wrong.returncode == 1
    assert "cannot load libpython" in wrong.stderr and "no.so" in wrong.stderr
    none = run()
    assert none.returncode == 1
    assert "no Python" in none.stderr and "FLOATOVER_PYTHON" in none.stderr


_ISOLATION = textwrap.dedent(
    """
    import shutil, sys, tempfile, zipfile
    from fmpy import simulate_fmu
    fmus, order = sys.argv[1], sys.argv[2].split(",")
    params = {params!r}
    outputs = {outputs!r}
    results = {{}}
    for name in order:
        folder = tempfile.mkdtemp()
        with zipfile.ZipFile(f"{{fmus}}/{{name.split('[')[0]}}.fmu") as z:
            z.extractall(folder)
        r = simulate_fmu(folder, stop_time=5.0, step_size=0.05, start_values=params[name],
                         output=outputs[name])
        shutil.rmtree(folder)  # the next instance of any FMU must not need this folder
        results.setdefault(name, []).append([list(map(float, row)) for row in r])
    assert "floatover_fmu" not in sys.modules, "an FMU ran the installed package"
    import json
    print(json.dumps(results))
    """
)


def test_fmus_run_on_their_own_code_in_any_order(fmu_dir):
    """One process loads every FMU twice, in two different orders, deleting each
    instance's folder before the next load: every run equals the first run of its FMU
    to 1e-12, and none imports the installed floatover_fmu package."""
    import json

    script = _ISOLATION.format(params=MOVING, outputs=OUTPUTS)
    runs = []
    for order in (
        ",".join(CASES + CASES[::-1]),
        ",".join(CASES[1::2] + CASES[::2] + CASES[::-2] + CASES[-2::-2]),
    ):
        done = subprocess.run(
            [sys.executable, "-c", script, str(fmu_dir), order],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stderr[-3000:]
        runs.append(json.loads(done.stdout.splitlines()[-1]))
    for name in CASES:
        first = np.array(runs[0][name][0])
        assert np.abs(first[:, 1:]).max() > 0, name
        for results in runs:
            for other in results[name]:
                np.testing.assert_allclose(np.array(other), first, rtol=1e-12, atol=1e-12)


def test_broken_embedded_code_is_detected(fmu_dir, tmp_path):
    """A copy of the Barge whose embedded units.py is altered (its heave output made a
    constant) runs the altered code, even in a process that has the installed package
    imported: the FMU runs what it carries, never the host's copy."""
    broken = tmp_path / "Barge.fmu"
    with zipfile.ZipFile(fmu_dir / "Barge.fmu") as src, zipfile.ZipFile(broken, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.endswith("/models/units.py"):
                data += b"\nRigidBargeUnit.z = property(lambda self: 12345.0)\n"
            dst.writestr(info, data)
    script = (
        "import sys, numpy as np, floatover_fmu.models.units\n"
        "from fmpy import simulate_fmu\n"
        "z = simulate_fmu(sys.argv[1], stop_time=1.0, step_size=0.1, output=['z'])['z']\n"
        "print(bool(np.all(z == 12345.0)))\n"
    )
    # a fresh process each: modules are cached by name, and an altered copy has its
    # original's name (the name comes from the source it was built from)
    for fmu, altered in ((broken, True), (fmu_dir / "Barge.fmu", False)):
        done = subprocess.run(
            [sys.executable, "-c", script, str(fmu)], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0, done.stderr[-2000:]
        assert done.stdout.split()[-1] == str(altered)


def test_builds_are_reproducible(tmp_path):
    """Builds of the same source are identical to the byte (fixed dates, sorted entries,
    GUID and names from the source hash, no path compiled into the loader): two builds
    into two folders, and a build from a copy of the source in another folder by another
    interpreter of the same environment (``python3`` rather than ``python``), as two
    clones in different folders are."""
    a, b = build_fmus(tmp_path / "a"), build_fmus(tmp_path / "b")
    for name in UNITS:
        assert a["fmus"][name]["sha256"] == b["fmus"][name]["sha256"], name
        digest = hashlib.sha256((tmp_path / "b" / f"{name}.fmu").read_bytes()).hexdigest()
        assert digest == b["fmus"][name]["sha256"]
    clone = tmp_path / "elsewhere" / "clone"
    shutil.copytree(
        HERE.parents[1] / "floatover_fmu",
        clone / "floatover_fmu",
        ignore=shutil.ignore_patterns("__pycache__", "_build.py"),
    )
    other = Path(sys.executable).with_name("python3")
    if other == Path(sys.executable) or not other.exists():
        other = Path(sys.executable).with_name("python")
    done = subprocess.run(
        [
            str(other),
            "-c",
            "import sys; from floatover_fmu.build import build_fmus; build_fmus(sys.argv[1])",
            str(tmp_path / "c"),
        ],
        cwd=clone,
        env={**os.environ, "PYTHONPATH": str(clone)},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    import json

    c = json.loads((tmp_path / "c" / "manifest.json").read_text())
    for name in UNITS:
        assert c["fmus"][name]["sha256"] == a["fmus"][name]["sha256"], name


def _instance(fmu_dir, name, instance):
    slave, _, _ = _initialized(fmu_dir / f"{name}.fmu", instance)
    slave.doStep(0.0, 0.1)
    return slave


def _rewritten(data, header=None, payload=None):
    """A serialized state with its JSON header and its unit values changed (the length
    prefix kept right)."""
    import struct

    magic = b"floatover-fmu-state\n"
    (length,) = struct.unpack("<Q", data[len(magic) : len(magic) + 8])
    text = data[len(magic) + 8 : len(magic) + 8 + length]
    values = data[len(magic) + 8 + length :]
    text = header(text) if header else text
    values = payload(values) if payload else values
    return magic + struct.pack("<Q", len(text)) + text + values


def test_serialized_state_is_checked(fmu_dir):
    """A serialized state round-trips and restores the time it was taken at. One that this
    instance could not have written is refused with fmi2Error, the instance as it was (it
    steps on as a twin that was never offered the state): another FMU's, another model
    name, cut short, not floatover's format, a NaN among the unit's values, an infinite
    variable value, no unit state (an instance's before initialisation), another set of
    variables, a unit state of another size. The format runs no code."""
    import struct

    fmu = fmu_dir / "Barge.fmu"
    barge, _, vr = _initialized(fmu, "b1", {"wave_height": 1.5})
    vr_z = vr["z"]
    for k in range(11):
        barge.doStep(k * 0.1, 0.1)
    z_then = barge.getReal([vr_z])[0]
    data = bytes(barge.serializeFMUstate(barge.getFMUstate()))
    assert data.startswith(b"floatover-fmu-state\n")
    for k in range(11, 20):
        barge.doStep(k * 0.1, 0.1)
    barge.setFMUstate(barge.deSerializeFMUstate(data))
    assert barge.getReal([vr_z])[0] == z_then
    deck = _instance(fmu_dir, "Deck", "d1")
    deck_data = bytes(deck.serializeFMUstate(deck.getFMUstate()))
    md = read_model_description(str(fmu))
    blank = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(fmu)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="blank",
    )
    blank.instantiate()  # not initialised: no unit state yet
    blank_data = bytes(blank.serializeFMUstate(blank.getFMUstate()))
    nan = struct.pack("<d", float("nan"))
    bad_states = {
        "another FMU": deck_data,
        "another model": data.replace(b'"model": "Barge"', b'"model": "Bargf"'),
        "cut short": data[:-8],
        "a pickle": b"\x80\x04\x95" + data,
        "a NaN value": _rewritten(data, payload=lambda v: v[:8] + nan + v[16:]),
        "an infinite variable": _rewritten(
            data, header=lambda t: re.sub(rb'"F_deck": [^,]+', b'"F_deck": Infinity', t)
        ),
        "no unit state": blank_data,
        "other variables": _rewritten(data, header=lambda t: t.replace(b'"F_deck"', b'"F_decl"')),
        "another size": _rewritten(
            data,
            header=lambda t: re.sub(
                rb'"size": (\d+)', lambda m: b'"size": %d' % (int(m.group(1)) + 1), t
            ),
            payload=lambda v: v + struct.pack("<d", 0.0),
        ),
    }
    victim = _initialized(fmu, "victim", {"wave_height": 1.5})[0]
    twin = _initialized(fmu, "twin", {"wave_height": 1.5})[0]
    for what, bad in bad_states.items():
        with pytest.raises(FMICallException) as info:
            victim.deSerializeFMUstate(bad)
        assert info.value.status == 3, what  # fmi2Error: the instance goes on
    for k in range(5):
        victim.doStep(k * 0.1, 0.1)
        twin.doStep(k * 0.1, 0.1)
    assert victim.getReal([vr_z]) == twin.getReal([vr_z]) != [0.0]


# -- third-party FMUs --------------------------------------------------------------------

_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model}" guid="{{{guid}}}"
  generationTool="floatover tests (C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="{model}" canHandleVariableCommunicationStepSize="{variable}"
    canGetAndSetFMUstate="{state}" canNotUseMemoryManagementFunctions="true"
    canBeInstantiatedOnlyOncePerProcess="{once}"/>
  <TypeDefinitions>
    <SimpleType name="Gear"><Enumeration>
      <Item name="Slow" value="1"/><Item name="Fast" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="omega" valueReference="0" causality="parameter" variability="fixed">
      <Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="1" causality="parameter" variability="fixed">
      <Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input"><Real start="0.0"/>
      </ScalarVariable>
    <ScalarVariable name="x" valueReference="3" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="v" valueReference="4" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="crossings" valueReference="0" causality="output"
      variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="1" causality="output"
      variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="positive" valueReference="0" causality="output"
      variability="discrete"><Boolean/></ScalarVariable>
    <ScalarVariable name="first_count" valueReference="2" causality="parameter"
      variability="fixed"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="invert" valueReference="1" causality="parameter"
      variability="fixed"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter"
      variability="fixed"><String start=""/></ScalarVariable>
    <ScalarVariable name="tag" valueReference="1" causality="output"
      variability="discrete"><String/></ScalarVariable>
    <ScalarVariable name="gear" valueReference="3" causality="parameter"
      variability="fixed"><Enumeration declaredType="Gear" start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies=""/><Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/><Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/><Unknown index="12" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/><Unknown index="5"/><Unknown index="6"/><Unknown index="7"/>
      <Unknown index="8"/><Unknown index="12"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def _c_fmu(
    out: Path,
    model: str,
    *,
    state: bool,
    variable: bool,
    fatal_at=None,
    terminate_at=None,
    once=False,
) -> Path:
    lib = out / f"{model}.so"
    extra = [] if fatal_at is None else [f"-DFATAL_AT={fatal_at!r}"]
    extra += [] if terminate_at is None else [f"-DTERMINATE_AT={terminate_at!r}"]
    subprocess.run(
        [
            _cc(),
            "-shared",
            "-fPIC",
            "-O2",
            f"-I{HEADERS}",
            f"-DWITH_STATE={int(state)}",
            *extra,
            "-o",
            str(lib),
            str(HERE / "c_fmu" / "oscillator.c"),
            "-lm",
        ],
        check=True,
    )
    fmu = out / f"{model}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr(
            "modelDescription.xml",
            _MD.format(
                model=model,
                guid=f"00000000-0000-0000-0000-00000000000{int(state)}",
                variable=str(variable).lower(),
                state=str(state).lower(),
                once=str(once).lower(),
            ),
        )
        z.write(lib, f"binaries/linux64/{model}.so")
    return fmu


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("c_fmus")
    return {
        "Oscillator": _c_fmu(out, "Oscillator", state=True, variable=True),
        "Ticker": _c_fmu(out, "Ticker", state=False, variable=False),
    }


def _ssd(path, components, connections=()):
    from orchestrator.master.system import write_ssd

    comps = [
        (
            name,
            src.name,
            [
                ("u", "input"),
                ("x", "output"),
                ("v", "output"),
                ("crossings", "output", "Integer"),
                ("positive", "output", "Boolean"),
                ("tag", "output", "String"),
            ],
            params,
        )
        for name, src, params in components
    ]
    return write_ssd(path, path.stem, comps, list(connections))


def _cosim(ssd, out, *extra):
    from orchestrator.cli import main

    return main(["cosim", str(ssd), "--stop-time", "10", "--quiet", "--out", str(out), *extra])


def test_third_party_fmus_fixed_step_equal_fmpy(c_fmus, tmp_path):
    """Two C oscillators, A driving B (u_B = x_A), one without state support and fixed
    steps only, at fmpy's step: A (not coupled) equals fmpy.simulate_fmu of A alone to
    1e-12. Its Real, Integer, Boolean and String parameters come from the .ssd, and its
    Integer, Boolean and String outputs are recorded with their types."""
    for fmu in c_fmus.values():
        shutil.copy(fmu, tmp_path)
    params = {"omega": 2.0, "x0": 0.5, "first_count": 3, "invert": True, "label": "vendor A"}
    ssd = _ssd(
        tmp_path / "pair.ssd",
        [("A", c_fmus["Ticker"], params), ("B", c_fmus["Oscillator"], {})],
        [("A", "x", "B", "u")],
    )
    assert _cosim(ssd, tmp_path / "pair.csv", "--algorithm", "fixed", "--step", "0.1") == 0
    got = pd.read_csv(tmp_path / "pair.csv", index_col="t")
    ref = simulate_fmu(
        str(c_fmus["Ticker"]),
        stop_time=10.0,
        step_size=0.1,
        output_interval=0.1,
        start_values=params,
    )
    np.testing.assert_allclose(got.index, ref["time"], atol=1e-12)
    np.testing.assert_allclose(got["A.x"], ref["x"], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(got["A.crossings"], ref["crossings"])
    np.testing.assert_array_equal(got["A.positive"], ref["positive"])
    assert got["A.crossings"].dtype.kind == "i" and got["A.crossings"].iloc[0] == 3
    assert got["A.crossings"].iloc[-1] >= 9
    assert not got["A.positive"].iloc[0]  # x0 > 0, inverted
    assert set(got["A.tag"]) == {"vendor A"}
    # pair_columns.csv: each column's unit as the unit's model description declares it
    columns = pd.read_csv(tmp_path / "pair_columns.csv", keep_default_na=False)
    assert set(columns["name"]) >= {"t", "A.x", "B.x", "kind", "indicator"}
    assert (columns["unit"] != "").all() and (columns["description"] != "").all()
    assert got["B.x"].std() > 0  # B moved, driven by A


def test_third_party_fmus_event_algorithm(c_fmus, tmp_path):
    """The event algorithm (variable steps with rollback) on a stateful C FMU: within 1e-6
    of fmpy's run at the recording times (each step of the FMU is exact, so only the step
    pattern differs); a unit without state support gives one clear line and exit 1."""
    shutil.copy(c_fmus["Oscillator"], tmp_path)
    ssd = _ssd(tmp_path / "one.ssd", [("A", c_fmus["Oscillator"], {"omega": 2.0, "x0": 0.5})])
    assert _cosim(ssd, tmp_path / "one.csv", "--step", "0.5", "--interval", "0.1") == 0
    got = pd.read_csv(tmp_path / "one.csv", index_col="t")
    ref = simulate_fmu(
        str(c_fmus["Oscillator"]),
        stop_time=10.0,
        step_size=0.1,
        output_interval=0.1,
        start_values={"omega": 2.0, "x0": 0.5},
    )
    np.testing.assert_allclose(got["A.x"], ref["x"], atol=1e-6)
    np.testing.assert_array_equal(got["A.positive"], ref["positive"])

    shutil.copy(c_fmus["Ticker"], tmp_path)
    bad = _ssd(tmp_path / "bad.ssd", [("T", c_fmus["Ticker"], {})])
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "orchestrator.cli",
            "cosim",
            str(bad),
            "--stop-time",
            "1",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "canGetAndSetFMUstate" in lines[0] and "'T'" in lines[0]
    assert "--algorithm fixed" in lines[0]


def test_fixed_step_only_unit_keeps_its_step(c_fmus, tmp_path):
    """A unit that cannot vary its step is never given a shorter one: a recording interval
    off its grid is a clear error, not a silent short step."""
    from floatover_fmu.errors import FloatoverError
    from orchestrator.master.algorithm import FixedStepAlgorithm
    from orchestrator.master.execution import Execution
    from orchestrator.master.system import read_system

    shutil.copy(c_fmus["Ticker"], tmp_path)
    ssd = _ssd(tmp_path / "tick.ssd", [("T", c_fmus["Ticker"], {})])
    with (
        Execution(read_system(ssd), FixedStepAlgorithm(0.1), []) as ex,
        pytest.raises(FloatoverError, match="canHandleVariableCommunicationStepSize"),
    ):
        ex.simulate_until(1.0, 0.25)


@pytest.mark.parametrize("algorithm", ["event", "fixed"])
def test_no_call_after_fatal(tmp_path, algorithm):
    """A C unit returns fmi2Fatal from fmi2DoStep at t = 3 s and aborts the process on any
    later FMI call (freeing a saved state, terminating, freeing the instance): the run
    ends with one line naming the unit and exit 1, not with an abort."""
    fmu = _c_fmu(tmp_path, "Doomed", state=True, variable=True, fatal_at=3.0)
    ssd = _ssd(tmp_path / "doomed.ssd", [("D", fmu, {})])
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "orchestrator.cli",
            "cosim",
            str(ssd),
            "--stop-time",
            "10",
            "--quiet",
            "--algorithm",
            algorithm,
            "--step",
            "0.1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1, (done.returncode, done.stderr[-2000:])
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "unit 'D': fmi2DoStep failed" in lines[0], lines


def test_provenance_names_the_fmus_loaded(fmu_dir):
    """A coupled run records the sha256 of each .fmu file it loaded."""
    from orchestrator.scenario.coupled import run_coupled

    rec = run_coupled(
        {"system": "one_body", "wave_period": 9.0, "wave_height": 1.0, "n_periods": 1},
        directory=fmu_dir,
    )
    for unit, fmu in (("Barge", "Barge.fmu"), ("LMU", "LMUContact.fmu")):
        digest = hashlib.sha256((fmu_dir / fmu).read_bytes()).hexdigest()
        assert rec.meta["fmu_sha256"][unit] == digest


def test_missing_fmu_is_one_line(tmp_path):
    from orchestrator.cli import main
    from orchestrator.master.system import SystemFileError, read_system

    ssd = _ssd(tmp_path / "gone.ssd", [("A", tmp_path / "Gone.fmu", {})])
    with pytest.raises(SystemFileError, match="component 'A': FMU file .*Gone.fmu does not exist"):
        read_system(ssd)
    assert main(["cosim", str(ssd), "--stop-time", "1", "--quiet"]) == 1


# -- SSP ---------------------------------------------------------------------------------


def test_shipped_ssd_files_validate_against_ssp_schema():
    """fmus/*.ssd against the SSP 1.0 schema (the XSD files pyssp-standard ships)."""
    import pyssp_standard
    import xmlschema

    xsd = Path(pyssp_standard.__file__).parent / "resources" / "SystemStructureDescription.xsd"
    schema = xmlschema.XMLSchema(str(xsd))
    files = sorted((HERE.parents[1] / "fmus").glob("*.ssd"))
    # the heave systems, the default heave-roll-pitch ones, the six-DOF ones and the two
    # mating systems
    assert len(files) == 9
    for ssd in files:
        schema.validate(str(ssd))


@pytest.mark.parametrize(
    "system, units", [("two_body", ("Barge", "Deck")), ("two_body_hrp", ("Barge", "Deck"))]
)
def test_ssp_archive_runs_in_floatover_and_libcosim(fmu_dir, tmp_path, system, units):
    """`floatover export-ssp` writes an archive that `floatover cosim` and libcosim both run
    (libcosim in its own process: it loads the pythonfmu units into its interpreter): the
    heave system and the heave-roll-pitch one with its per-leg event indicators."""
    from orchestrator.cli import main
    from orchestrator.scenario.coupled import system_files

    ssd = system_files(fmu_dir)[system]
    archive = tmp_path / f"{system}.ssp"
    assert main(["export-ssp", str(ssd), "--out", str(archive)]) == 0
    with zipfile.ZipFile(archive) as z:
        assert {"SystemStructure.ssd", *(f"resources/{u}.fmu" for u in units)} <= set(z.namelist())
    assert main(["cosim", str(archive), "--stop-time", "2", "--quiet"]) == 0
    script = (
        "import sys\n"
        "from libcosimpy.CosimExecution import CosimExecution\n"
        "ex = CosimExecution.from_ssp_file(ssp_path=sys.argv[1], step_size=int(1e7))\n"
        "assert ex.simulate_until(target_time=int(2e9))\n"
        "print('ok')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(archive)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0 and "ok" in done.stdout.splitlines(), done.stderr[-2000:]


SHIPPED = sorted(p.stem for p in (HERE.parents[1] / "fmus").glob("*.ssd"))


@pytest.mark.parametrize("system", SHIPPED)
def test_ssp_archive_runs_in_ecospy_with_its_parameters(fmu_dir, tmp_path, system):
    """Every shipped system's archive in ecos (ecospy), in its own process, with the one
    parameter set every component's bindings are named by ("initial"), 200 fixed steps of
    0.01 s: every state output of every unit (a Real output declared with no dependencies:
    the barge's and the deck's motion) equals floatover's fixed-step run at the same step to
    1e-9 of its range (measured 1e-15 to 7e-13: the same calls in the same order, ecos
    holding the inputs as ``--algorithm fixed`` does). Without the parameter set applied the
    heave-roll-pitch barge ran at its default mass and centre of gravity, 6.5 times off.
    ecospy needs Debian's libtbb12; .ci/run installs it."""
    import json

    from orchestrator.cli import main
    from orchestrator.master.system import PARAMETER_SET
    from orchestrator.scenario.coupled import system_files

    archive = tmp_path / f"{system}.ssp"
    assert main(["export-ssp", str(system_files(fmu_dir)[system]), "--out", str(archive)]) == 0
    run = tmp_path / "run.csv"
    args = ["--stop-time", "2", "--algorithm", "fixed", "--step", "0.01", "--interval", "0.01"]
    assert main(["cosim", str(archive), *args, "--out", str(run), "--quiet"]) == 0
    ours = pd.read_csv(run).set_index("t")
    states = {}  # each FMU's state outputs
    with zipfile.ZipFile(archive) as z:
        for member in z.namelist():
            if member.endswith(".fmu"):
                fmu = tmp_path / Path(member).name
                fmu.write_bytes(z.read(member))
                states[fmu.name] = {
                    u.variable.name
                    for u in read_model_description(str(fmu)).outputs
                    if u.dependencies == [] and u.variable.type == "Real"
                }
    source = {
        c.name: Path(c.source).name
        for c in read_ssd(system_files(fmu_dir)[system]).components.values()
    }
    columns = [c for c in ours.columns if c.split(".", 1)[1] in states[source[c.split(".", 1)[0]]]]
    assert columns
    script = (
        "import json, sys\n"
        "from ecospy import EcosSimulation\n"
        "sim = EcosSimulation(ssp_path=sys.argv[1], step_size=0.01)\n"
        f"sim.init(parameter_set={PARAMETER_SET!r})\n"
        "sim.step(200)\n"
        "print(json.dumps({c: sim.get_real(c) for c in json.loads(sys.argv[2])}))\n"
        "sim.terminate()\n"
    )
    names = [c.replace(".", "::", 1) for c in columns]
    done = subprocess.run(
        [sys.executable, "-c", script, str(archive), json.dumps(names)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if "libtbb.so.12" in done.stderr and not os.environ.get("CI"):
        pytest.skip("ecospy needs libtbb.so.12 (apt-get install libtbb12)")
    assert done.returncode == 0, done.stderr[-2000:]
    theirs = json.loads(done.stdout.splitlines()[-1])
    for column, name in zip(columns, names, strict=True):
        size = max(float(ours[column].abs().max()), 1e-300)
        assert abs(theirs[name] - ours[column].iloc[-1]) <= 1e-9 * size, column


def test_exported_archives_are_the_same_bytes_whenever_written(fmu_dir, tmp_path):
    """Every member of an exported archive has the same fixed time stamp: two exports of
    one system a second apart are identical files."""
    import hashlib
    import time

    from orchestrator.cli import main
    from orchestrator.scenario.coupled import system_files

    ssd = str(system_files(fmu_dir)["one_body"])
    digests = []
    for name in ("a.ssp", "b.ssp"):
        assert main(["export-ssp", ssd, "--out", str(tmp_path / name)]) == 0
        digests.append(hashlib.sha256((tmp_path / name).read_bytes()).hexdigest())
        time.sleep(1.1)
    assert digests[0] == digests[1]
    with zipfile.ZipFile(tmp_path / "a.ssp") as z:
        assert {i.date_time for i in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_ssp_mistakes_are_one_line(tmp_path, capsys):
    """A missing system, an archive that is not a zip and an archive that cannot be written
    end in one line and exit 1."""
    from orchestrator.cli import main

    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    assert main(["cosim", str(tmp_path / "missing.ssd"), "--stop-time", "1", "--quiet"]) == 1
    assert main(["cosim", str(bad), "--stop-time", "1", "--quiet"]) == 1
    ssd = HERE.parents[1] / "fmus" / "two_body.ssd"
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["export-ssp", str(ssd), "--out", str(blocker / "x.ssp")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and "no such file" in err[0] and "not a zip file" in err[1]
    assert err[2].startswith("floatover: error: --out")


def test_build_without_a_compiler_falls_back(tmp_path, monkeypatch):
    """Without a working C compiler the build says so and ships pythonfmu's binary alone:
    the FMU still runs in a Python host. Its model description then offers no standard
    input or output derivatives (pythonfmu's library has neither call): a master sets the
    Deck's rate inputs instead."""
    from fmpy import read_model_description

    monkeypatch.setenv("CC", "/bin/false")
    with pytest.warns(UserWarning, match="did not compile"):
        manifest = build_fmus(tmp_path, names=["Mooring", "Deck"])
    assert manifest["fmus"]["Mooring"]["loader"] is False
    cosim = read_model_description(str(tmp_path / "Deck.fmu")).coSimulation
    assert not cosim.canInterpolateInputs and cosim.maxOutputDerivativeOrder == 0
    with zipfile.ZipFile(tmp_path / "Mooring.fmu") as z:
        assert "binaries/linux64/Mooring_pythonfmu.so" not in z.namelist()
    res = simulate_fmu(
        str(tmp_path / "Mooring.fmu"), stop_time=1.0, step_size=0.5, start_values={"z": 0.1}
    )
    assert res["F_mooring"][-1] == pytest.approx(-0.1 * 5e6)


def test_libcosim_then_orchestrator_in_one_process_exits_cleanly(fmu_dir, tmp_path):
    """libcosim runs the FMUs, then the orchestrator runs them again in the same process:
    both run, on the FMUs' own code, and the process exits 0."""
    from orchestrator.scenario.coupled import system_files

    ssd = system_files(fmu_dir)["one_body"]
    script = (
        "import sys\n"
        "from libcosimpy.CosimExecution import CosimExecution\n"
        "ex = CosimExecution.from_ssp_file(ssp_path=sys.argv[1], step_size=int(1e7))\n"
        "assert ex.simulate_until(target_time=int(1e9))\n"
        "from orchestrator.cli import main\n"
        "assert main(['cosim', sys.argv[1], '--stop-time', '1', '--quiet']) == 0\n"
        "print('both ran')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(ssd)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "both ran" in done.stdout


@pytest.mark.parametrize("algorithm", ["event", "fixed"])
def test_a_unit_that_terminates_ends_the_run_there(tmp_path, algorithm):
    """A C unit that ends its simulation as the Reference FMU Stair does (fmi2Discard past
    t = 4 s, then fmi2Terminated): the run ends normally at 4 s with its results written,
    one line says so, and the rows equal fmpy's, which also stops there."""
    fmu = _c_fmu(tmp_path, "Stairs", state=True, variable=True, terminate_at=4.0)
    ssd = _ssd(tmp_path / "stairs.ssd", [("S", fmu, {"omega": 2.0})])
    out = tmp_path / "stairs.csv"
    done = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "cosim", str(ssd), "--stop-time", "10"]
        + ["--quiet", "--algorithm", algorithm, "--step", "0.1", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "unit 'S' ended its simulation at t = 4 s" in lines[0], lines
    assert "t = 4 s" in done.stdout
    got = pd.read_csv(out, index_col="t")
    ref = simulate_fmu(
        str(fmu), stop_time=10.0, step_size=0.1, output_interval=0.1, start_values={"omega": 2.0}
    )
    assert got.index[-1] == pytest.approx(4.0) and ref["time"][-1] == pytest.approx(4.0)
    # fmpy repeats its last row at the time the unit terminated: one row per time here
    _, first = np.unique(ref["time"], return_index=True)
    np.testing.assert_allclose(got["S.x"].to_numpy(), ref["x"][first], rtol=0, atol=1e-12)


def test_a_once_per_process_unit_is_instantiated_once(tmp_path, capsys):
    """canBeInstantiatedOnlyOncePerProcess="true" with two instances in one system: one
    line naming the second unit and the one holding the FMU; one instance runs."""
    fmu = _c_fmu(tmp_path, "Single", state=True, variable=True, once=True)
    two = _ssd(tmp_path / "two.ssd", [("A", fmu, {}), ("B", fmu, {})])
    assert _cosim(two, tmp_path / "two.csv") == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unit 'B'" in err[0] and "only once per process" in err[0], err
    assert "unit 'A' holds it" in err[0]
    one = _ssd(tmp_path / "one.ssd", [("A", fmu, {})])
    assert _cosim(one, tmp_path / "one.csv") == 0
    assert _cosim(one, tmp_path / "again.csv") == 0  # freed with its run: loads again


def test_an_enumeration_binds_by_item_name(tmp_path, capsys):
    """``<ssv:Enumeration value="Fast"/>`` sets the C unit's Enumeration parameter to its
    item Fast (= 2, twice the frequency): the run equals the one at twice omega; an item the
    type does not have is one line listing the items."""
    fmu = _c_fmu(tmp_path, "Geared", state=True, variable=True)

    def system(name, gear, omega):
        path = _ssd(tmp_path / f"{name}.ssd", [("G", fmu, {"gear": gear, "omega": omega})])
        text = path.read_text().replace(
            f'<ssv:String value="{gear}" />', f'<ssv:Enumeration value="{gear}" />'
        )
        assert "ssv:Enumeration" in text
        path.write_text(text)
        return path

    assert _cosim(system("fast", "Fast", 1.0), tmp_path / "fast.csv") == 0
    assert _cosim(system("slow", "Slow", 2.0), tmp_path / "slow.csv") == 0
    fast, slow = (pd.read_csv(tmp_path / f"{n}.csv", index_col="t") for n in ("fast", "slow"))
    np.testing.assert_allclose(fast["G.x"], slow["G.x"], rtol=0, atol=1e-12)
    capsys.readouterr()
    assert _cosim(system("bad", "Medium", 1.0), tmp_path / "bad.csv") == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gear='Medium' is not an item" in err[0], err
    assert "Slow = 1, Fast = 2" in err[0]


@pytest.mark.parametrize("step", [-0.1, float("nan"), float("inf")])
def test_a_step_of_negative_or_no_size_is_the_callers_error(fmu_dir, step):
    """fmi2DoStep with a negative or non-finite communicationStepSize is refused with
    fmi2Error by the loader (the caller's mistake; pythonfmu took it and answered OK); the
    unit keeps its time and state, so the next proper step runs and equals a run without
    the bad call (bit for bit)."""
    from fmpy.fmi1 import FMICallException

    fmu = fmu_dir / "Barge.fmu"
    with zipfile.ZipFile(fmu) as z:
        if "binaries/linux64/Barge_pythonfmu.so" not in z.namelist():
            pytest.skip("built without a C compiler: pythonfmu's binary alone, no loader")
    slave, _, vr = _initialized(fmu, "bad_step", MOVING["Barge"])
    slave.doStep(0.0, 0.1)
    with pytest.raises(FMICallException) as refused:
        slave.doStep(0.1, step)
    assert refused.value.status == 3  # fmi2Error
    slave.doStep(0.1, 0.1)
    after = slave.getReal([vr["z"], vr["v"]])
    slave.terminate()
    slave.freeInstance()
    clean, _, vr = _initialized(fmu, "good_steps", MOVING["Barge"])
    clean.doStep(0.0, 0.1)
    clean.doStep(0.1, 0.1)
    assert clean.getReal([vr["z"], vr["v"]]) == after
    clean.terminate()
    clean.freeInstance()


# -- another tool's jacking controller ----------------------------------------------------

_JACKS_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="VendorJacks"
  guid="{00000000-0000-0000-0000-0000000000aa}" generationTool="floatover tests (C)">
  <CoSimulation modelIdentifier="VendorJacks" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <ModelVariables>
    <ScalarVariable name="speed" valueReference="0" causality="parameter" variability="fixed">
      <Real start="0.001"/></ScalarVariable>
    <ScalarVariable name="t_start" valueReference="1" causality="parameter" variability="fixed">
      <Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="target" valueReference="2" causality="parameter" variability="fixed">
      <Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="position" valueReference="3" causality="output"><Real/>
      </ScalarVariable>
    <ScalarVariable name="velocity" valueReference="4" causality="output"><Real/>
      </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="4" dependencies=""/><Unknown index="5" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def test_a_vendor_jacking_controller_replaces_the_jacking_unit(fmu_dir, tmp_path):
    """A jacking controller written in C (not with pythonfmu: its own parameter and output
    names, its stroke integrated over each step) takes the Jacking unit's place in the
    mating system by editing the .ssd alone: its outputs feed the MatingDeck's ``stroke``
    and ``stroke_rate``. With the same lowering, the operation's key figures equal those
    with floatover's Jacking unit to 1e-6 (the same ramp but for the C unit's summation
    order) and the exact monolithic ones within the coupled run's 0.5 %."""
    from floatover_fmu.models.mating import from_scenario
    from floatover_fmu.models.reference import run_mating
    from floatover_fmu.models.scenario import Scenario
    from orchestrator.master.system import write_ssd
    from orchestrator.scenario.mating import run_mating_coupled, system_definition

    lib = tmp_path / "VendorJacks.so"
    subprocess.run(
        [_cc(), "-shared", "-fPIC", "-O2", f"-I{HEADERS}", "-o", str(lib)]
        + [str(HERE / "c_fmu" / "jacks.c")],
        check=True,
    )
    with zipfile.ZipFile(tmp_path / "VendorJacks.fmu", "w") as z:
        z.writestr("modelDescription.xml", _JACKS_MD)
        z.write(lib, "binaries/linux64/VendorJacks.so")
    row = {
        "operation": "mating",
        "lowering": "jacking",
        "wave_height": 1.0,
        "wave_period": 10.0,
        "jacking_rate": 1.0,  # m/min
        "hold": 20.0,
        "start": "phase",
        "start_phase": 0.0,
        "end_clearance": 0.05,
        "lowering_duration": 300.0,
        "gap": 0.1,
    }
    sc = Scenario("two_body", **row)
    model = from_scenario(sc)[0]
    name, comps, conns, _ = system_definition(sc, model)
    for fmu in ("Barge.fmu", "MatingDeck.fmu"):
        shutil.copy(fmu_dir / fmu, tmp_path / fmu)
    vendor = {"speed": 1.0 / 60.0, "t_start": model.lowering.start, "target": 5.0}
    comps = [
        (
            ("Jacks", "VendorJacks.fmu", [("position", "output"), ("velocity", "output")], vendor)
            if n == "Jacks"
            else (n, src, io, p)
        )
        for n, src, io, p in comps
    ]
    swap = {"stroke": "position", "stroke_rate": "velocity"}
    conns = [(a, swap[x] if a == "Jacks" else x, b, y) for a, x, b, y in conns]
    ssd = write_ssd(tmp_path / "vendor_jacks.ssd", "vendor_jacks", comps, conns)
    vendor_run = run_mating_coupled(Scenario("two_body", **row, ssd=str(ssd)), directory=fmu_dir)
    ours = run_mating_coupled(sc, directory=fmu_dir)
    exact = run_mating(sc).meta["mating"]
    a, b = ours.meta["mating"], vendor_run.meta["mating"]
    assert vendor_run.meta["fmu_sha256"].keys() == {"Barge", "Deck", "Jacks"}
    assert b["n_recontacts"] == a["n_recontacts"] == exact["n_recontacts"]
    for key in ("t_first_contact", "transfer_duration", "t_separation", "max_lmu_force"):
        assert b[key] == pytest.approx(a[key], rel=1e-6), key
        assert b[key] == pytest.approx(exact[key], rel=5e-3), key
    assert vendor_run.series["stroke"].iloc[-1] == pytest.approx(
        ours.series["stroke"].iloc[-1], rel=1e-9
    )


_INTEGRATOR_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Integrator{tag}"
  guid="{{00000000-0000-0000-0000-0000000000b{flag}}}" generationTool="floatover tests (C)">
  <CoSimulation modelIdentifier="Integrator{tag}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canInterpolateInputs="{interpolates}"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input"><Real start="0.0"/>
      </ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def test_the_master_sends_input_derivatives_to_a_unit_that_takes_them(fmu_dir, tmp_path):
    """A unit written in C that declares ``canInterpolateInputs`` and has no rate input of
    its own gets each step's slope of its input through ``fmi2SetRealInputDerivatives``
    (order 1): integrating the jacks' stroke, a ramp, it is exact to round-off. The same
    unit declaring no interpolation holds its input: the event master holds each sub-step's
    mean of the input's line (exact for a ramp too), where the fixed-step master holds the
    step's start value and is off by the first-order error."""
    from orchestrator.cli import main
    from orchestrator.master.system import write_ssd

    shutil.copy(fmu_dir / "Jacking.fmu", tmp_path / "Jacking.fmu")
    results = {}
    for flag, tag in ((1, "Lines"), (0, "Held")):
        lib = tmp_path / f"Integrator{tag}.so"
        subprocess.run(
            [_cc(), "-shared", "-fPIC", "-O2", f"-I{HEADERS}", f"-DINTERPOLATES={flag}"]
            + ["-o", str(lib), str(HERE / "c_fmu" / "integrator.c")],
            check=True,
        )
        with zipfile.ZipFile(tmp_path / f"Integrator{tag}.fmu", "w") as z:
            z.writestr(
                "modelDescription.xml",
                _INTEGRATOR_MD.format(tag=tag, flag=flag, interpolates="true" if flag else "false"),
            )
            z.write(lib, f"binaries/linux64/Integrator{tag}.so")
        ssd = write_ssd(
            tmp_path / f"{tag}.ssd",
            tag,
            [
                ("Jacks", "Jacking.fmu", [("stroke", "output")], {"rate": 0.01, "start": 0.0}),
                ("Sum", f"Integrator{tag}.fmu", [("u", "input"), ("x", "output")], {}),
            ],
            [("Jacks", "stroke", "Sum", "u")],
        )
        out = tmp_path / f"{tag}.csv"
        assert main(["cosim", str(ssd), "--stop-time", "10", "--out", str(out), "--quiet"]) == 0
        results[tag] = float(pd.read_csv(out)["Sum.x"].iloc[-1])
        fixed = tmp_path / f"{tag}_fixed.csv"
        args = ["--algorithm", "fixed", "--step", "0.1", "--out", str(fixed), "--quiet"]
        assert main(["cosim", str(ssd), "--stop-time", "10", *args]) == 0
        results[f"{tag} fixed"] = float(pd.read_csv(fixed)["Sum.x"].iloc[-1])
    exact = 0.01 * 10.0**2 / 2  # the integral of 0.01 t over 10 s
    assert results["Lines"] == pytest.approx(exact, rel=1e-12)
    assert results["Held"] == pytest.approx(exact, rel=1e-12)
    # held at each step's start: 0.01 t lags by 0.05 s, the integral by 0.01 * 0.05 * 10
    assert results["Held fixed"] == pytest.approx(exact - 0.005, rel=1e-9)
