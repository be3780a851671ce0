"""The FMUs as other tools see them: validation, simulation, rollback, instances, errors."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from floatover_fmu.build import SLAVES
from floatover_fmu.models.defaults import DSUS, LEGS
from floatover_fmu.slaves.base import format_layout
from orchestrator.master.slave import Slave, UnitError

ROOT = Path(__file__).resolve().parents[2]

#: every FMU floatover builds
UNITS = list(SLAVES)
ONE_BODY_MASS = 4.59e7 + 2.02e7


@pytest.mark.parametrize("name", UNITS)
def test_fmpy_validate(fmu_dir, name):
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


@pytest.mark.parametrize("name", UNITS)
def test_generation_tool_names_floatover_and_pythonfmu(fmu_dir, name):
    """The model description's generationTool names what made the FMU: floatover (its
    version: the unit and the loader that is the binary) and the pythonfmu that exported
    it, as ``floatover V (pythonfmu W)``."""
    from importlib.metadata import version

    from fmpy import read_model_description

    import floatover_fmu

    tool = read_model_description(str(fmu_dir / f"{name}.fmu")).generationTool
    assert tool == f"floatover {floatover_fmu.__version__} (pythonfmu {version('pythonfmu')})"


def test_manifest(fmu_dir):
    manifest = json.loads((fmu_dir / "manifest.json").read_text())
    assert set(manifest["fmus"]) == set(UNITS)
    barge = {v["name"]: v for v in manifest["fmus"]["Barge"]["variables"]}
    assert barge["z"]["causality"] == "output" and barge["F_deck"]["causality"] == "input"
    assert len(manifest["fmus"]["Barge"]["sha256"]) == 64


def _amplitude(result, period, periods=5):
    t, z = result["time"], result["z"]
    keep = t > t[-1] - periods * period - 1e-9
    return np.sqrt(2 * np.mean(z[keep][:-1] ** 2))


@pytest.mark.parametrize("period", [10.0, 20.0])
def test_barge_rao_in_fmpy(fmu_dir, period):
    """The Barge alone in regular waves (no deck force) run by fmpy.simulate_fmu reaches the
    monolithic model's steady amplitude, which is within 1 % of the RAO (Fig. 9 test);
    here it is compared to the RAO directly at the same 1 %, with the force the unit reads
    (the force between the database's frequencies has its own test against direct solves,
    tests/hydro/test_offgrid.py)."""
    from scipy.interpolate import CubicSpline

    from floatover_fmu.hydro import load_database
    from floatover_fmu.models.excitation import excitation_per_unit_amplitude

    res = simulate_fmu(
        str(fmu_dir / "Barge.fmu"),
        stop_time=150 * period,
        step_size=period / 50,
        output_interval=period / 50,
        output=["z"],
        start_values={"wave_period": period, "wave_height": 1.0, "mass": ONE_BODY_MASS},
    )
    db = load_database("barge")
    w = 2 * np.pi / period
    a_w, b_w = (
        CubicSpline(db.omega, db.added_mass)(w),
        CubicSpline(db.omega, db.radiation_damping)(w),
    )
    force = excitation_per_unit_amplitude(db, w)[0] * 0.5
    rao = force / abs(db.hydrostatic_stiffness - w**2 * (ONE_BODY_MASS + a_w) + 1j * w * b_w)
    assert _amplitude(res, period) == pytest.approx(rao, rel=0.01)


def test_barge_independent_of_step(fmu_dir):
    """Each step is an exact matrix exponential, so communication steps of 0.01 s and 0.1 s
    give the same heave at common times up to round-off; the issue's bound is 1e-6."""
    runs = [
        simulate_fmu(
            str(fmu_dir / "Barge.fmu"),
            stop_time=200.0,
            step_size=h,
            output_interval=1.0,
            output=["z"],
            start_values={"wave_period": 10.0, "wave_height": 1.0},
        )
        for h in (0.01, 0.1)
    ]
    a, b = runs
    assert np.array_equal(a["time"], b["time"])
    assert np.max(np.abs(a["z"] - b["z"])) <= 1e-6 * np.max(np.abs(a["z"]))


def _drive(slave, inputs, outputs, t0, n, h):
    """n steps with inputs that vary in time, returning the outputs after each step."""
    rows = []
    for k in range(n):
        t = t0 + k * h
        slave.set({name: f(t) for name, f in inputs.items()})
        slave.do_step(t, h)
        rows.append(slave.get_real([slave.vr(o) for o in outputs]))
    return np.array(rows)


#: a step-by-step drive of every unit, by case: a unit's name, or ``Unit[dofs]`` for a unit
#: in another DOF set than its default (with its layout: :data:`CASE_PARAMETERS`)
CASES = {
    "Barge": ({"F_deck": lambda t: 1e6 * np.sin(0.3 * t)}, ["z", "v", "F_radiation"]),
    "Deck": (
        {"z_barge": lambda t: 0.2 * np.sin(0.4 * t), "v_barge": lambda t: 0.08 * np.cos(0.4 * t)},
        ["z_deck", "v_deck", "F_dsu", "F_lmu", "gap_indicator"],
    ),
    "Mooring": ({"z": lambda t: 0.3 * np.sin(t), "v": lambda t: 0.3 * np.cos(t)}, ["F_mooring"]),
    "Barge[heave_roll_pitch]": (
        {"F_heave_1": lambda t: 1e6 * np.sin(0.3 * t), "M_roll_2": lambda t: 3e7 * np.cos(0.5 * t)},
        ["z", "phi", "theta", "v", "phi_rate", "theta_rate"],
    ),
    "Deck[heave_roll_pitch]": (
        {
            "z_barge": lambda t: 0.2 * np.sin(0.4 * t),
            "v_barge": lambda t: 0.08 * np.cos(0.4 * t),
            "phi_barge": lambda t: 0.004 * np.sin(0.6 * t),
            "phi_rate_barge": lambda t: 0.0024 * np.cos(0.6 * t),
        },
        ["z_deck", "phi_deck", "F_heave", "M_roll", "F_lmu_1", "gap_indicator_2", "F_dsu_3"],
    ),
    "LMUContact": (
        {
            "z_carrier": lambda t: 0.1 * np.sin(t),
            "phi_carrier": lambda t: 0.002 * np.cos(t),
            "v_carrier": lambda t: 0.1 * np.cos(t),
        },
        ["F_lmu", "M_roll", "M_pitch", "gap_indicator", "gap_rate"],
    ),
    "Fender": (
        {
            "sway_carrier": lambda t: 0.6 * np.sin(t),
            "psi_carrier": lambda t: 0.002 * np.cos(t),
            "sway_rate_carrier": lambda t: 0.6 * np.cos(t),
        },
        ["F_fender", "F_sway", "M_yaw", "gap_indicator", "gap_rate"],
    ),
    "MatingDeck": (
        {
            "z_barge": lambda t: 0.2 * np.sin(0.4 * t),
            "v_barge": lambda t: 0.08 * np.cos(0.4 * t),
            "stroke": lambda t: 0.05 * t,
            "stroke_rate": lambda t: 0.05,
        },
        ["z_deck", "F_heave", "F_heave_rate", "F_lmu_1", "F_dsu_2", "gap_indicator_dsu_3"],
    ),
    "Jacking": ({}, ["stroke", "stroke_rate"]),
}
CASE_PARAMETERS = {
    "Barge[heave_roll_pitch]": {"dofs": "heave_roll_pitch"},
    "Deck[heave_roll_pitch]": {
        "dofs": "heave_roll_pitch",
        "legs": format_layout(LEGS),
        "dsus": format_layout(DSUS),
    },
}


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("serialize", [False, True])
def test_rollback_is_bit_identical(fmu_dir, name, serialize):
    """step -> get state -> N steps -> set state -> the same N steps: bit-identical outputs,
    directly and through serialize/deserialize."""
    inputs, outputs = CASES[name]
    unit = name.split("[")[0]
    with Slave(fmu_dir / f"{unit}.fmu", f"{unit.lower()}_rb", CASE_PARAMETERS.get(name)) as s:
        s.initialize()
        _drive(s, inputs, outputs, 0.0, 7, 0.25)
        state = s.get_state()
        if serialize:
            data = s.serialize_state(state)
            s.free_state(state)
        first = _drive(s, inputs, outputs, 1.75, 40, 0.25)
        if serialize:
            state = s.deserialize_state(data)
        s.set_state(state)
        second = _drive(s, inputs, outputs, 1.75, 40, 0.25)
        s.free_state(state)
    assert np.array_equal(first, second)
    assert np.ptp(first[:, 0]) > 0  # the outputs did move


@pytest.mark.parametrize("name", CASES)
def test_every_variable_read_at_once_equals_each_read_alone(fmu_dir, name):
    """A host that reads every Real variable of a unit in one call, as libcosim's observers
    do, gets what it gets reading each alone, in every DOF set: the variables of the DOFs a
    unit does not move in (0, an indicator 1000 m) and of its unused slots included."""
    from fmpy import read_model_description

    inputs, _ = CASES[name]
    unit = name.split("[")[0]
    md = read_model_description(str(fmu_dir / f"{unit}.fmu"))
    reals = [v.name for v in md.modelVariables if v.type == "Real"]
    with Slave(fmu_dir / f"{unit}.fmu", f"{unit.lower()}_all", CASE_PARAMETERS.get(name)) as s:
        s.initialize()
        _drive(s, inputs, [reals[0]], 0.0, 5, 0.25)
        together = s.get_real([s.vr(n) for n in reals])
        alone = [s.get_real([s.vr(n)])[0] for n in reals]
    assert together == alone
    assert all(np.isfinite(together))


def test_many_instances_in_one_process(fmu_dir):
    """Three instances of every unit, all alive together, stepping independently: instances
    with equal parameters give equal results, different parameters differ."""
    slaves = []
    try:
        for name in UNITS:
            for i in range(3):
                params = {"wave_period": 10.0 + i} if name == "Barge" else {}
                slaves.append(Slave(fmu_dir / f"{name}.fmu", f"{name}{i}", params))
        for s in slaves:
            s.initialize()
        for k in range(20):
            for s in slaves:
                s.do_step(k * 0.5, 0.5)
        barges = [s for s in slaves if s.name in ("Barge0", "Barge1", "Barge2")]
        z = [s.get(["z"])["z"] for s in barges]
        assert len(set(z)) == 3
        twin = Slave(fmu_dir / "Barge.fmu", "twin", {"wave_period": 10.0})
        slaves.append(twin)
        twin.initialize()
        for k in range(20):
            twin.do_step(k * 0.5, 0.5)
        assert twin.get(["z"])["z"] == z[0]
    finally:
        for s in slaves:
            s.close()


def test_an_instance_after_a_freed_one(fmu_dir, tmp_path):
    """A host frees an instance before it initialized (its folder is removed with it),
    then runs a new one: the new instance imports, inside its initialization, modules the
    first never imported (the radiation fit's), and finds them in its own folder. In a
    fresh process, so that nothing was imported before, with an empty fit cache, so that the
    fitting code is imported too."""
    code = (
        "from orchestrator.master.slave import Slave\n"
        f"path = {str(fmu_dir / 'Barge.fmu')!r}\n"
        "Slave(path, 'first').close()\n"
        "s = Slave(path, 'second')\n"
        "s.initialize()\n"
        "s.do_step(0.0, 0.5)\n"
        "print(s.get(['z'])['z'])\n"
        "s.close()\n"
    )
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert np.isfinite(float(proc.stdout.split()[-1]))


BAD = [
    ("Barge", {"mass": -1.0}, "parameter mass=-1.0 must be > 0"),
    ("Barge", {"k_hydrostatic": float("nan")}, "parameter k_hydrostatic=nan must be finite"),
    ("Barge", {"hydro": "/nonexistent/db.nc"}, "parameter hydro='/nonexistent/db.nc'"),
    ("Deck", {"legs": "A1,30,30,0"}, "parameter legs: entry 1 'A1,30,30,0': expected 6 fields"),
    (
        "Deck",
        {"dofs": "heave_roll_pitch", "dsus": "D1,0,0,1e9,0.05;D2,10,0,1e9,0.05"},
        "parameter dsus='D1,0,0,1e9,0.05;D2,10,0,1e9,0.05': 2 DSUs; expected 3 to 8 in "
        "dofs=heave_roll_pitch",
    ),
    ("Deck", {"dofs": "surge"}, "parameter dofs='surge': expected one of heave, "),
    (
        "Barge",
        {"dofs": "heave_roll_pitch", "added_mass_inf_from_database": False},
        "parameter added_mass_inf_from_database=false: the database's value is replaced in "
        "heave only",
    ),
    (
        "Barge",
        {"dofs": "heave_roll_pitch", "wave_heading": 100.0},
        "parameter wave_heading=100.0: 100 deg: barge_3dof.nc holds",
    ),
    # the parameter table's bounds of the scenario column of the same name and unit
    ("Barge", {"wave_height": 60.0}, "parameter wave_height=60.0 must be <= 50"),
    ("Deck", {"z0": -150.0}, "parameter z0=-150.0 must be >= -100"),
    ("MatingDeck", {"legs": "A1,0,0,0.1,1e8"}, "parameter legs: entry 1 'A1,0,0,0.1,1e8'"),
]


@pytest.mark.parametrize("fmu, params, message", BAD)
def test_bad_parameter_fails_initialization(fmu_dir, fmu, params, message):
    """A bad parameter makes fmi2ExitInitializationMode fail; the error names the parameter
    and its value, and the host process survives. (pythonfmu reports any Python exception
    as fmi2Fatal; after a Fatal no other call may be made, so each case runs in a fresh
    process.)"""
    code = (
        "import sys\nfrom math import nan\nfrom orchestrator.master.slave import Slave, UnitError\n"
        f"s = Slave({str(fmu_dir / f'{fmu}.fmu')!r}, 'bad', {params!r})\n"
        "try:\n    s.initialize()\nexcept UnitError as e:\n    print(e)\n    sys.exit(3)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 3, proc.stderr
    assert "unit 'bad': fmi2ExitInitializationMode failed" in proc.stdout
    assert message in proc.stdout


def test_unit_error_type():
    assert issubclass(UnitError, RuntimeError)


def test_readme_documents_every_variable(fmu_dir):
    """fmus/README.md is the contract other tools connect to: it must list every variable of
    every FMU, with its causality."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "fmus" / "README.md").read_text()
    manifest = json.loads((fmu_dir / "manifest.json").read_text())
    for name, entry in manifest["fmus"].items():
        section = text.split(f"## {name}\n", 1)[1].split("\n## ", 1)[0]
        for v in entry["variables"]:
            assert f"| `{v['name']}` | {v['causality']} |" in section, (name, v["name"])


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"force_amplitude": 1e6, "force_from_wave": False},
        {"wave_components": "0.5,1.0,0.3;0.7,0.5,1.0"},
    ],
    ids=["regular", "force", "components"],
)
def test_barge_outputs_in_one_read_equal_each_alone(params):
    """The Barge answers a read of its outputs with one product of the state (the radiation
    and wave forces and the elevation are linear in it): each value equals the output read
    alone and the unit's own formula (-(C xi + D v), the forcing row, sum a_k cos(omega_k t
    + p_k)) to 1e-14 of its size, after steps that moved the state."""
    from floatover_fmu.slaves.floatover_barge import Barge

    barge = Barge(instance_name="b", resources=str(ROOT), visible=False)
    for name, value in params.items():
        setattr(barge, name, value)
    barge.setup_experiment(0.0, None, None)
    barge.exit_initialization_mode()
    for _ in range(5):
        barge.do_step(0.0, 0.37)
    vr = {v.name: v.value_reference for v in barge.vars.values()}
    together = barge.get_real([vr[n] for n in Barge.OUTPUTS])
    alone = [barge.get_real([vr[n]])[0] for n in Barge.OUTPUTS]
    unit = barge.unit
    eta = barge._elevation.elevation(unit.time) if barge._elevation is not None else 0.0
    own = [unit.z, unit.v, unit.radiation_force(), unit.excitation_force(0), float(eta)]
    assert together == alone
    force = max(abs(x) for x in own[2:4])  # the size of a force here; of eta: 1 m
    for k, (got, want) in enumerate(zip(together, own, strict=True)):
        assert abs(got - want) <= 1e-14 * max(abs(want), 1.0 if k == 4 else force), k


def test_the_units_defaults_are_the_shipped_databases():
    """The FMUs' real defaults of the values taken from the database unless switched off
    (no -1 or 0 stands for "the database's" or "automatic"): each equals what the shipped
    database and its fit give (the force: |F_exc| H / 2 of the default wave, to the 7
    digits it is written with)."""
    from floatover_fmu.hydro.cache import cached_fit, cached_matrix_fit
    from floatover_fmu.models.defaults import BARGE_DATABASE, WAVE

    db, fit = cached_fit("barge")
    assert BARGE_DATABASE["added_mass_inf"] == db.added_mass_inf
    assert BARGE_DATABASE["k_hydrostatic"] == db.hydrostatic_stiffness
    assert BARGE_DATABASE["ssm_order"] == fit.report.order
    assert (BARGE_DATABASE["omega_min"], BARGE_DATABASE["omega_max"]) == (
        db.omega[0],
        db.omega[-1],
    )
    from floatover_fmu.models.assembly import wave

    omega = 2 * np.pi / WAVE["wave_period"]
    excitation = wave(db, omega=omega, wave_height=WAVE["wave_height"], wave_phase=0.0)
    force = float(np.abs(excitation.phasors())[0])
    assert BARGE_DATABASE["force_amplitude"] == pytest.approx(force, rel=5e-7)
    assert BARGE_DATABASE["ssm_order_3dof"] == cached_matrix_fit("barge_3dof")[1].report.order


def test_no_parameter_is_a_sentinel(fmu_dir):
    """Every Real parameter of every unit starts inside the range it accepts: a negative
    start (the old "-1: from the database") or a zero order is gone, each replaced by its
    real default and a Boolean switch."""
    from fmpy import read_model_description

    for fmu in sorted(fmu_dir.glob("*.fmu")):
        md = read_model_description(str(fmu))
        names = {v.name for v in md.modelVariables}
        for v in md.modelVariables:
            if v.causality != "parameter" or v.type != "Real":
                continue
            assert not (v.name.endswith("order") and float(v.start) == 0.0), (fmu.name, v.name)
            negative_ok = (
                v.name in {"wave_phase", "wave_heading", "z0", "v0"}
                or any(
                    v.name.startswith(p) for p in ("x_", "y_", "z_", "product", "roll0", "pitch0")
                )
                or v.name.endswith(("_cog", "0"))
            )
            assert negative_ok or float(v.start) >= 0.0, (fmu.name, v.name, v.start)
        for switch in ("added_mass_inf_from_database", "k_hydrostatic_from_database"):
            if "added_mass_inf" in names:
                assert switch in names, (fmu.name, switch)


def test_a_switched_off_database_value_is_used(tmp_path):
    """added_mass_inf given in a scenario (the unit's switch off): the coupled run equals the
    monolithic one with that A33(inf), and differs from the database's."""
    from orchestrator.cli import _run_row
    from orchestrator.scenario.schema import read_scenarios

    csv = tmp_path / "a.csv"
    csv.write_text(
        "scenario_id,system,wave_height,wave_period,n_periods,transient_periods,added_mass_inf\n"
        "given,one_body,1.5,10,3,20,5e7\ndatabase,one_body,1.5,10,3,20,\n"
    )
    rows = {r["scenario_id"]: r for r in read_scenarios(csv)}
    mono = {k: _run_row(r)[1]["max_lmu_force"] for k, r in rows.items()}
    coupled = _run_row(rows["given"], mode="coupled")[1]["max_lmu_force"]
    assert coupled == pytest.approx(mono["given"], rel=5e-4)  # the coupling's error
    assert abs(mono["given"] / mono["database"] - 1) > 1e-2


@pytest.mark.parametrize("name", UNITS)
def test_bounded_parameters_declare_their_minimum(fmu_dir, name):
    """Every parameter the unit checks at initialisation to be >= 0 or > 0 (or an integer
    with a least value) declares that bound as ``min`` in its model description (FMI's
    ``min`` is inclusive, so a positive one says 0), its start within it; and a unit with
    such parameters has some (the Barge: its mass, A33(inf), K33, the wave height)."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    declared = {v.name: v for v in md.modelVariables if v.min is not None}
    for v in declared.values():
        assert v.causality == "parameter" and float(v.start) >= float(v.min), v.name
    if name == "Barge":
        assert {"mass", "added_mass_inf", "k_hydrostatic", "wave_height"} <= set(declared)
        assert declared["mass"].min == "0" and declared["n_components"].min == "1"
    if name == "Deck":
        assert {"m_deck", "k_dsu", "dsu_damping_ratio", "k_lmu", "b_lmu", "gap"} <= set(declared)
        # the parameter table's bounds where the unit has none of its own
        assert declared["z0"].min == "-100.0" and declared["z0"].max == "100.0"
    for v in md.modelVariables:  # a declared maximum holds the start
        if v.max is not None:
            assert v.causality == "parameter" and float(v.start) <= float(v.max), v.name
    if name == "Barge":
        maxima = {v.name: v.max for v in md.modelVariables if v.max is not None}
        assert maxima["wave_height"] == "50.0" and maxima["n_components"] == "100000"


@pytest.mark.parametrize("name", UNITS)
def test_variables_declare_their_nominal_size(fmu_dir, name):
    """A Real parameter of the parameter table with a default that is not 0 declares that
    default's size as ``nominal``; every coupling input and output in a unit of
    ``NOMINAL`` (m, N, N m, rad and their rates) declares that size, the default wave's
    on the shipped barge, the force the master's own scale takes for it (4.3e7 N, 0.47 m
    of heave at K33): each > 0 as FMI requires, and nothing else declares one."""
    from fmpy import read_model_description

    from floatover_fmu.models.defaults import NOMINAL
    from floatover_fmu.models.parameters import BY_NAME

    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    seen = 0
    for v in md.modelVariables:
        if v.type != "Real":
            assert v.nominal is None, v.name
            continue
        p = BY_NAME.get(v.name)
        if (
            v.causality == "parameter"
            and p is not None
            and v.unit == (None if p.unit == "-" else p.unit)
        ):
            want = abs(p.default) if isinstance(p.default, float) and p.default else None
        elif v.causality in ("input", "output"):
            want = NOMINAL.get(v.unit)
        else:
            want = None
        got = None if v.nominal is None else float(v.nominal)
        assert got == want, (v.name, got, want)
        seen += got is not None
    assert seen > 0
    if name == "Deck":
        nominal = {v.name: float(v.nominal) for v in md.modelVariables if v.nominal}
        assert nominal["k_dsu"] == 3.97e9 and nominal["F_dsu"] == pytest.approx(4.319313e7)
        assert nominal["z_barge"] == pytest.approx(4.319313e7 / 92837508.885)


def _instance(fmu_dir, name, tmp_path, *, initialise=True):
    """An fmpy instance of a unit, initialised at t = 0, and its value references."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmu = fmu_dir / f"{name}.fmu"
    md = read_model_description(fmu)
    unzipped = extract(fmu, unzipdir=tmp_path / name)
    s = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name.lower(),
    )
    s.instantiate()
    if initialise:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def test_an_input_reads_back_what_the_host_set(fmu_dir, tmp_path):
    """The Deck moves its Hermite inputs along their rates over a step (its outputs are
    those at the step's end without the host setting them), on its own copy: reading an
    input answers what the host set."""
    s, vr = _instance(fmu_dir, "Deck", tmp_path)
    try:
        s.setReal([vr["z_barge"], vr["dz_barge"]], [0.0, 1.0])
        s.doStep(0.0, 0.1)
        assert s.getReal([vr["z_barge"]]) == [0.0]
        # the outputs are those of the barge at the step's end, 0.1 m up: its DSU pushes
        # the deck up, as the same step with the end value set does
        pushed = s.getReal([vr["F_dsu"]])[0]
        s.setReal([vr["z_barge"], vr["dz_barge"]], [0.1, 0.0])
        assert s.getReal([vr["z_barge"]]) == [0.1]
        assert s.getReal([vr["F_dsu"]])[0] == pushed
    finally:
        s.terminate()
        s.freeInstance()


@pytest.mark.parametrize("name, parameter", [("Barge", "mass"), ("Deck", "k_dsu")])
@pytest.mark.skipif(sys.platform != "linux", reason="the loader is the Linux binary")
def test_a_fixed_parameter_is_refused_after_initialisation(fmu_dir, tmp_path, name, parameter):
    from fmpy.fmi1 import FMICallException

    s, vr = _instance(fmu_dir, name, tmp_path)
    try:
        before = s.getReal([vr[parameter]])
        with pytest.raises(FMICallException) as info:
            s.setReal([vr[parameter]], [2 * before[0]])
        assert info.value.status == 3  # fmi2Error: the instance goes on
        assert s.getReal([vr[parameter]]) == before
        s.doStep(0.0, 0.1)  # and steps as before
    finally:
        s.terminate()
        s.freeInstance()


@pytest.mark.skipif(sys.platform != "linux", reason="the loader is the Linux binary")
def test_a_callers_mistake_is_an_error_and_the_instance_goes_on(fmu_dir, tmp_path):
    """An unknown value reference, a value of the wrong type, a value set on an output and a
    step before initialisation get fmi2Error from the loader, the unit never called
    (pythonfmu answered fmi2Fatal, having freed the unit: the next call, or the process's
    garbage collection, crashed). The instance then runs as one that was never wronged,
    bit for bit."""
    from fmpy.fmi1 import FMICallException

    def run(s, vr):
        s.setReal([vr["F_deck"], vr["dF_deck"]], [1e6, 0.0])
        out = []
        for k in range(5):
            s.doStep(0.1 * k, 0.1)
            out.append(s.getReal([vr["z"], vr["v"], vr["F_radiation"]]))
        return np.array(out)

    clean, vr = _instance(fmu_dir, "Barge", tmp_path / "clean")
    try:
        expected = run(clean, vr)
    finally:
        clean.terminate()
        clean.freeInstance()
    s, vr = _instance(fmu_dir, "Barge", tmp_path / "wronged", initialise=False)
    try:
        with pytest.raises(FMICallException) as info:
            s.doStep(0.0, 0.1)  # before initialisation
        assert info.value.status == 3
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        for call in (
            lambda: s.getReal([100000]),  # no such variable
            lambda: s.getInteger([vr["z"]]),  # z is a Real
            lambda: s.setReal([vr["z"]], [1.0]),  # an output
            lambda: s.setReal([vr["mass"]], [1.0]),  # fixed, after initialisation
            lambda: s.setString([vr["hydro"]], ["other"]),  # fixed too
        ):
            with pytest.raises(FMICallException) as info:
                call()
            assert info.value.status == 3  # fmi2Error
        assert s.getReal([vr["mass"]]) == [4.59e7]
        np.testing.assert_array_equal(run(s, vr), expected)
    finally:
        s.terminate()
        s.freeInstance()


@pytest.mark.skipif(sys.platform != "linux", reason="the loader is the Linux binary")
def test_after_a_fatal_the_instance_is_left_alone(fmu_dir, tmp_path):
    """A bad parameter fails the unit's initialisation with an exception, which pythonfmu
    answers with fmi2Fatal having released the unit's objects. Every later call on that
    instance is fmi2Error from the loader and its free frees nothing: the process goes on
    (the next call used to crash it), and a new instance of the same FMU runs."""
    from fmpy.fmi1 import FMICallException

    s, vr = _instance(fmu_dir, "Barge", tmp_path / "broken", initialise=False)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["mass"]], [-1.0])
    with pytest.raises(FMICallException) as info:
        s.exitInitializationMode()
    assert info.value.status == 4  # fmi2Fatal, as pythonfmu answers
    for call in (
        lambda: s.doStep(0.0, 0.1),
        lambda: s.getReal([vr["z"]]),
        lambda: s.setReal([vr["F_deck"]], [1.0]),
    ):
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == 3
    s.freeInstance()
    fresh, vr = _instance(fmu_dir, "Barge", tmp_path / "fresh")
    try:
        fresh.doStep(0.0, 0.1)
        assert np.isfinite(fresh.getReal([vr["z"]])[0])
    finally:
        fresh.terminate()
        fresh.freeInstance()


@pytest.mark.skipif(sys.platform != "linux", reason="the loader is the Linux binary")
def test_standard_input_and_output_derivatives(fmu_dir, tmp_path):
    """A host that sends the barge's motion as FMI 2.0 input derivatives (the cubic of the
    heave over the step: orders 1 to 3 of z, 1 and 2 of v) gets from the Deck what a host
    setting the rate inputs to the cubic's ends gets, to the bit; the DSU force's first
    derivative is its ``F_dsu_rate``, whether the host sets the values before or after the
    derivatives (after: the loader sends them with the rates at the step, and a read before
    it sees them); the model description says so
    (``canInterpolateInputs``, ``maxOutputDerivativeOrder``), and what it does not offer
    (order 2 of an output, a derivative of an output or a parameter) is fmi2Error. The
    derivatives hold for the coming step only, after a state is set again too."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException

    md = read_model_description(str(fmu_dir / "Deck.fmu"))
    assert md.coSimulation.canInterpolateInputs
    assert md.coSimulation.maxOutputDerivativeOrder == 1
    rates, (derivs, vr) = (
        _instance(fmu_dir, "Deck", tmp_path / "a")[0],
        _instance(fmu_dir, "Deck", tmp_path / "b"),
    )
    outputs = [vr[n] for n in ("F_dsu", "F_dsu_rate", "z_deck", "v_deck")]
    h, t = 0.05, 0.0
    for k in range(20):
        # the heave's Taylor cubic at t: z = 0.2 sin(0.7 t)
        w = 0.7
        z0, z1 = 0.2 * np.sin(w * t), 0.2 * w * np.cos(w * t)
        z2, z3 = -0.2 * w**2 * np.sin(w * t), -0.2 * w**3 * np.cos(w * t)
        rates.setReal([vr["z_barge"], vr["v_barge"]], [z0, z1])
        rates.setReal(
            [vr["dz_barge"], vr["dv_barge"]],
            [z1 + z2 * h / 2 + z3 * h * h / 6, z2 + z3 * h / 2 + 0.0 * h * h / 6],
        )
        # the values before the derivatives, or after them (the loader then keeps the
        # values for the step's one call into the unit; a read before the step has them)
        if k % 2 == 0:
            derivs.setReal([vr["z_barge"], vr["v_barge"]], [z0, z1])
        derivs.setRealInputDerivatives(
            [vr["z_barge"]] * 3 + [vr["v_barge"]] * 2, [1, 2, 3, 1, 2], [z1, z2, z3, z2, z3]
        )
        if k % 2 == 1:
            derivs.setReal([vr["z_barge"], vr["v_barge"]], [z0, z1])
            if k % 4 == 1:
                assert derivs.getReal([vr["z_barge"], vr["v_barge"]]) == [z0, z1]
        rates.doStep(t, h)
        derivs.doStep(t, h)
        t += h
        assert rates.getReal(outputs) == derivs.getReal(outputs), k
    # derivatives hold for one step: the next, sent none, holds the inputs (the rates set
    # back to 0), and so does a step after a state saved with the rates set is set again
    saved = [s.getFMUstate() for s in (rates, derivs)]
    for again in (False, True):
        if again:
            for s, state in zip((rates, derivs), saved, strict=True):
                s.setFMUstate(state)
        rates.setReal([vr["dz_barge"], vr["dv_barge"]], [0.0, 0.0])
        before = derivs.getReal(outputs)
        for s in (rates, derivs):
            s.doStep(t, h)
        assert rates.getReal(outputs) == derivs.getReal(outputs) != before, again
    t += h
    assert derivs.getRealOutputDerivatives([vr["F_dsu"]], [1]) == derivs.getReal([vr["F_dsu_rate"]])
    for call in (
        lambda: derivs.getRealOutputDerivatives([vr["F_dsu"]], [2]),
        lambda: derivs.getRealOutputDerivatives([vr["z_deck"]], [1]),
        lambda: derivs.setRealInputDerivatives([vr["k_dsu"]], [1], [1.0]),
        lambda: derivs.setRealInputDerivatives([vr["z_barge"]], [4], [1.0]),
    ):
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == 3  # fmi2Error, the instance goes on
    derivs.doStep(t, h)
    for s in (rates, derivs):
        s.terminate()
        s.freeInstance()


SIX_DOF_WORDS = ("surge", "sway", "yaw", "psi")
SIX_DOF_NAMES = {
    "Barge": {"r_yaw", "moorings"},
    "Deck": {"r_yaw", "cones"},
    "LMUContact": {"z", "k_x", "k_y", "clearance_x", "clearance_y", "cone_slope", "F_x", "F_y"},
}


#: the paper's heave units' variables in the order of their value references (0, 1, ...),
#: as the units were before they took every DOF set
HEAVE_VARIABLES = {
    "Barge": (
        "hydro mass added_mass_inf added_mass_inf_from_database k_hydrostatic "
        "k_hydrostatic_from_database ssm_order ssm_order_automatic wave_height wave_period "
        "wave_phase force_amplitude force_from_wave wave_components sea hs tp gamma seed "
        "n_components omega_min omega_max band_from_spectrum wave_file hs_swell tp_swell "
        "gamma_swell wave_heading z0 v0 F_deck F_mooring dF_deck dF_mooring F_hermite "
        "F_hermite_rate dF_hermite dF_hermite_rate z v F_radiation F_excitation eta"
    ).split(),
    "Deck": (
        "m_deck k_dsu dsu_damping_ratio k_lmu b_lmu gap z0 v0 z_barge v_barge dz_barge "
        "dv_barge F_dsu F_dsu_rate z_deck v_deck F_lmu gap_indicator gap_rate"
    ).split(),
    "LMUContact": "k_lmu b_lmu gap z_carrier v_carrier F_lmu gap_indicator gap_rate".split(),
}


@pytest.mark.parametrize("name", sorted(SIX_DOF_NAMES))
def test_heave_then_three_dof_then_six_dof_variables(fmu_dir, name):
    """The units for every DOF set register the paper's heave variables first, with the
    value references its heave units had (pythonfmu numbers them in registration order, and
    a heave host holds them), then the heave, roll and pitch ones, then the six-DOF ones
    (surge, sway and yaw, the cones, the moorings)."""
    manifest = json.loads((fmu_dir / "manifest.json").read_text())
    variables = manifest["fmus"][name]["variables"]
    assert [v["valueReference"] for v in variables] == list(range(len(variables)))
    heave = HEAVE_VARIABLES[name]
    assert [v["name"] for v in variables[: len(heave)]] == heave
    variables = variables[len(heave) :]

    def six(v):
        n = v["name"]
        cone_side = n.startswith(("gap_indicator_", "gap_rate_")) and n.endswith(
            ("_xp", "_xm", "_yp", "_ym")
        )
        cone_force = name == "Deck" and n.startswith(("F_x_", "F_y_"))
        return (
            any(w in n for w in SIX_DOF_WORDS)
            or n in SIX_DOF_NAMES[name]
            or cone_side
            or (cone_force)
        )

    flags = [six(v) for v in variables]
    first = flags.index(True)
    assert not any(flags[:first]) and all(flags[first:]), [
        v["name"] for v, f in zip(variables[first:], flags[first:], strict=True) if not f
    ]
    assert first > 5
