"""Fuzz: the command line on generated bad input answers in one line, in bounded time and
memory, and writes only where it was told to.

Hypothesis generates scenario CSVs, legs files, wave files (spectrum, components,
elevation), study TOMLs, ``.ssd`` files and NetCDF hydro databases, with wrong types,
extremes, NaN, inf, empty and huge fields. Each case runs ``floatover`` in a forked child
(the package imported once, so a case costs its own work only) under a memory limit and
a timeout. Whatever the input, the child must

* exit 0 (the input happened to be good), 1 (bad input) or 2 (a bad command line);
* on a non-zero exit, print exactly one ``floatover: error:`` line and no traceback;
* end within :data:`TIMEOUT` seconds, within :data:`MEMORY` bytes of address space;
* write nothing in its folder but the ``--out`` it was given.

The default profile runs 47 cases (about 90 s on two cores); the ``slow`` profile the
same strategies with ten times as many (``pytest -m slow``). Columns
that set the amount of work (``n_periods``, ``duration``, ``n_components``, ``seeds``) get
small values or invalid ones: a valid request for a week of simulated time is long work,
not a failure.
"""

import contextlib
import multiprocessing
import os
import re
import resource
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from orchestrator.cli import main  # imported once: each forked case starts warm

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 120.0
MEMORY = 8 << 30

# -- running one case ---------------------------------------------------------------------


def _child(argv, cwd, log):
    """In the forked child: limits, the case's folder, stdout and stderr to ``log``."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
    os.chdir(cwd)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    # pytest's capture replaced the streams: write to the file descriptors again
    sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115
    sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115
    try:
        rc = main(list(argv))
    except SystemExit as exc:  # argparse: a bad command line
        rc = exc.code if isinstance(exc.code, int) else 2
    except BaseException:  # noqa: BLE001 - into the log, where the parent finds it
        import traceback

        traceback.print_exc()
        rc = 3
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc if isinstance(rc, int) else 0)


def _snapshot(folder: Path) -> set:
    return {p.relative_to(folder) for p in folder.rglob("*")}


def run_case(folder: Path, argv, inputs: set):
    """Run ``floatover argv`` in ``folder``; check the answer; return (rc, output)."""
    log = folder.parent / f"{folder.name}.log"
    proc = multiprocessing.get_context("fork").Process(target=_child, args=(argv, folder, log))
    proc.start()
    proc.join(TIMEOUT)
    if proc.is_alive():
        proc.kill()
        proc.join()
        pytest.fail(f"floatover {' '.join(argv)}: no answer within {TIMEOUT:g} s")
    text = log.read_text(errors="replace")
    rc = proc.exitcode
    assert rc in (0, 1, 2), f"floatover {' '.join(argv)}: exit {rc}\n{text[-3000:]}"
    assert "Traceback" not in text, text[-3000:]
    if rc != 0:
        # one line (an argparse error names the subcommand: "floatover simulate: error:");
        # a file with several problems says how many on that line, one indented line each
        errors = [line for line in text.splitlines() if re.match(r"floatover( \S+)?: error:", line)]
        assert len(errors) == 1, f"floatover {' '.join(argv)}:\n{text[-3000:]}"
    written = {p for p in _snapshot(folder) - inputs if p.parts and p.parts[0] != "out"}
    assert not written, f"written outside --out: {sorted(map(str, written))}"
    return rc, text


@contextlib.contextmanager
def case_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("case")
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# -- cells ---------------------------------------------------------------------------------
EXTREMES = ["nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "0", "-0", "-1", "1e300"]
_TEXT = st.text(
    alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
    max_size=12,
)
JUNK = st.one_of(
    st.sampled_from(EXTREMES + ["", "abc", "1,5", " 3 ", "0x10", "1e", "True", "=1+1"]),
    _TEXT,
    st.just("9" * 400),
    st.just("x" * 200_000),  # a field past the CSV reader's limit
)
NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**30), 10**30).map(str),
)


def cell(valid):
    """A valid value (given as a strategy) or a bad one."""
    return st.one_of(valid, JUNK, NUMBER)


def small(*values):
    return st.sampled_from([str(v) for v in values])


SCENARIO_COLUMNS = {
    "system": cell(st.sampled_from(["one_body", "two_body", "andreaus", "free_decay"])),
    "wave_height": cell(small(0.5, 1.5, 3.0)),
    "wave_period": cell(small(5, 10, 22)),
    "n_periods": st.one_of(small(2, 3), JUNK),
    "transient_periods": st.one_of(small(0, 5), JUNK),
    "k_lmu": cell(small(6.5e8, 0, 1e15)),
    "gap": cell(small(0, 0.05)),
    "k_dsu": cell(small(3.97e9)),
    "z0": cell(small(0, 0.1)),
    "wave_heading": cell(small(180, 90, 135)),
    "dofs": cell(st.sampled_from(["heave", "heave_roll_pitch"])),
    "hydro": cell(st.sampled_from(["barge", "hemisphere", "barge_3dof", "no_such.nc"])),
    "sea": cell(st.sampled_from(["regular", "jonswap", "pierson_moskowitz"])),
    "hs": cell(small(1.0, 2.0)),
    "tp": cell(small(8, 12)),
    "gamma": cell(small(3.3, 1)),
    "seed": cell(small(1, 2)),
    "n_components": st.one_of(small(20, 50), JUNK),
    "duration": st.one_of(small(120, 200), JUNK),
    "omega_min": cell(small(0.4)),
    "ssm_order": cell(small(2, 6)),
}


@st.composite
def scenario_csv(draw):
    names = draw(
        st.lists(st.sampled_from(sorted(SCENARIO_COLUMNS)), min_size=1, max_size=7, unique=True)
    )
    if draw(st.booleans()):
        names.append(draw(st.sampled_from(["unknown_column", "", "scenario_id"])))
    header = ["scenario_id", *names]
    rows = []
    for k in range(draw(st.integers(1, 3))):
        sid = draw(st.one_of(st.just(f"s{k}"), JUNK))
        cells = [draw(SCENARIO_COLUMNS.get(n, JUNK)) for n in names]
        if draw(st.integers(0, 9)) == 0:
            cells = cells[: max(0, len(cells) - 1)]  # a short row
        rows.append([sid, *cells])
    return header, rows


def _csv_text(header, rows):
    import csv
    import io

    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def _settings(n):
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,  # the same cases in every run: a failure is reproducible
        suppress_health_check=list(HealthCheck),
        database=None,
        # a case is a process of its own: report the failing case as generated, unshrunk
        phases=[Phase.explicit, Phase.generate],
    )


def _profiles(test):
    """The test twice: a quick default profile and a ``slow`` one ten times larger."""
    return pytest.mark.parametrize(
        "scale", [1, pytest.param(10, marks=pytest.mark.slow)], ids=["quick", "long"]
    )(test)


# -- the cases -----------------------------------------------------------------------------
@_profiles
def test_scenario_csvs(tmp_path_factory, scale):
    @_settings(15 * scale)
    @given(case=scenario_csv(), command=st.sampled_from(["simulate", "batch"]))
    def check(case, command):
        header, rows = case
        with case_folder(tmp_path_factory) as folder:
            (folder / "s.csv").write_text(_csv_text(header, rows), encoding="utf-8")
            inputs = _snapshot(folder)
            if command == "simulate":
                run_case(folder, ["simulate", "s.csv", f"--id={rows[0][0]}"], inputs)
            else:
                args = ["batch", "s.csv", "--out", "out", "--no-plot", "--quiet", "--jobs", "1"]
                run_case(folder, args, inputs)

    check()


LEG_COLUMNS = ("name", "x", "y", "gap", "k_lmu", "b_lmu")
WAVE_COLUMNS = {
    "spectrum_file": ("omega", "S"),
    "components_file": ("omega", "amplitude", "phase"),
    "elevation_file": ("t", "eta"),
}


@st.composite
def table(draw, columns, good):
    header = list(columns)
    if draw(st.integers(0, 5)) == 0:
        header = draw(st.permutations(header))[: draw(st.integers(0, len(header)))]
    n = draw(st.integers(0, 6))
    rows = [[draw(st.one_of(good(c, i), JUNK, NUMBER)) for c in header] for i in range(n)]
    if draw(st.integers(0, 5)) == 0:  # a long table of good values
        rows += [[good_value(c, i) for c in header] for i in range(n, n + 2000)]
    return header, rows


def good_value(column, i):
    return {
        "name": f"L{i}",
        "x": "30" if i % 2 else "-30",
        "y": "30" if i % 4 < 2 else "-30",
        "gap": "0",
        "k_lmu": "1.6e8",
        "b_lmu": "0",
        "omega": f"{0.4 + 0.01 * i:g}",
        "S": "0.5",
        "amplitude": "0.1",
        "phase": "0",
        "t": f"{0.5 * i:g}",
        "eta": f"{np.sin(0.3 * i):.6f}",
    }[column]


def _good(column, i):
    return st.just(good_value(column, i))


@_profiles
def test_legs_and_wave_files(tmp_path_factory, scale):
    kinds = st.sampled_from(["legs_file", *WAVE_COLUMNS])

    @_settings(15 * scale)
    @given(kind=kinds, data=st.data())
    def check(kind, data):
        columns = LEG_COLUMNS if kind == "legs_file" else WAVE_COLUMNS[kind]
        header, rows = data.draw(table(columns, _good))
        with case_folder(tmp_path_factory) as folder:
            (folder / "f.csv").write_text(_csv_text(header, rows), encoding="utf-8")
            if kind == "legs_file":
                row = "x,one_body,heave_roll_pitch,1.5,10,180,2,0,f.csv"
                head = "scenario_id,system,dofs,wave_height,wave_period,wave_heading,"
                head += "n_periods,transient_periods,legs_file"
            else:
                head = "scenario_id,system,sea,wave_file,seed,n_components,duration"
                row = f"x,one_body,{kind},f.csv,1,50,120"
            (folder / "s.csv").write_text(f"{head}\n{row}\n")
            run_case(folder, ["simulate", "s.csv", "--id", "x"], _snapshot(folder))

    check()


STUDY_VALUES = {
    "seeds": st.one_of(st.sampled_from(["1", "0", "-3", "100000000", '"x"', "1.5", "true"])),
    "duration": st.sampled_from(["120.0", "0", "-1", "nan", "inf", "1e300", '"long"']),
    "transient": st.sampled_from(["0.0", "-1", "nan", "1e300"]),
    "level": st.sampled_from(['"mpm"', "0.9", "1.5", '"x"', "0"]),
}


@st.composite
def study_toml(draw):
    lines = [f"{k} = {draw(v)}" for k, v in STUDY_VALUES.items() if draw(st.booleans())]
    system = draw(st.sampled_from(['"one_body"', '"x"', "1"]))
    sea = draw(st.sampled_from(['"jonswap"', '"regular"', "nan"]))
    lines += ["[base]", f"system = {system}", f"sea = {sea}"]
    tp = draw(st.sampled_from(["[8.0]", "[]", "[nan]", "[0]", "8", '["a"]', "[1e300]"]))
    hs = draw(st.sampled_from(["[1.0]", "[]", "[-1]", "[inf]", "[1e300]", "1.0"]))
    lines += ["[grid]", f"tp = {tp}", f"hs = {hs}"]
    if draw(st.booleans()):
        lines += ["[exposure]", f"tpop = {draw(st.sampled_from(['2.0', '0', '-1', 'nan']))}"]
    limit = draw(st.sampled_from(["3.0e7", "0", "-1", "nan", '"big"']))
    lines += ["[limits]", f"{draw(st.sampled_from(['lmu_force', 'x']))} = {limit}"]
    if draw(st.integers(0, 4)) == 0:
        lines.insert(draw(st.integers(0, len(lines))), draw(st.sampled_from(["[[", "= 1", "x"])))
    return "\n".join(lines) + "\n"


@_profiles
def test_study_files(tmp_path_factory, scale):
    @_settings(6 * scale)
    @given(text=study_toml())
    def check(text):
        with case_folder(tmp_path_factory) as folder:
            (folder / "study.toml").write_text(text)
            argv = ["operability", "study.toml", "--out", "out", "--jobs", "1", "--quiet"]
            run_case(folder, argv, _snapshot(folder))

    check()


SSD_VALUES = st.one_of(JUNK, st.sampled_from(["66100000.0", "1e400", "-5", "Barge", "LMU"]))


@_profiles
def test_ssd_files(tmp_path_factory, scale):
    original = (ROOT / "fmus" / "one_body.ssd").read_text()
    attributes = sorted(set(re.findall(r' (\w+)="[^"]*"', original)) - {"xmlns:ssc"})

    @_settings(6 * scale)
    @given(
        edits=st.lists(
            st.tuples(st.sampled_from(attributes), SSD_VALUES, st.integers(0, 40)), max_size=3
        ),
        cut=st.one_of(st.none(), st.integers(0, len(original))),
        stop=st.sampled_from(["1", "0", "-1", "nan", "1e300", "abc"]),
    )
    def check(edits, cut, stop):
        text = original
        for name, value, which in edits:
            spots = list(re.finditer(rf' {name}="([^"]*)"', text))
            if spots:
                m = spots[which % len(spots)]
                value = value.replace('"', "&quot;").replace("<", "&lt;").replace("&", "&amp;")
                text = text[: m.start(1)] + value[:1000] + text[m.end(1) :]
        if cut is not None:
            text = text[:cut]
        with case_folder(tmp_path_factory) as folder:
            (folder / "s.ssd").write_text(text, encoding="utf-8")
            argv = ["cosim", "s.ssd", "--stop-time", stop, "--quiet", "--out", "out/r.csv"]
            run_case(folder, argv, _snapshot(folder))

    check()


@_profiles
def test_hydro_databases(tmp_path_factory, scale):
    import xarray as xr

    from floatover_fmu.hydro.database import SHIPPED
    from floatover_fmu.hydro.multidof import SHIPPED_MULTIDOF

    bases = {}
    for name in ("barge", "barge_3dof"):
        with xr.open_dataset({**SHIPPED, **SHIPPED_MULTIDOF}[name]) as ds:
            bases[name] = ds.load()
    variables = ["added_mass", "radiation_damping", "excitation_force", "hydrostatic_stiffness"]

    @_settings(5 * scale)
    @given(
        body=st.sampled_from(sorted(bases)),
        what=st.sampled_from(["scale", "nan", "drop", "attr", "omega", "few"]),
        name=st.sampled_from(variables),
        factor=st.sampled_from([1e200, -1.0, 0.0, 1e-200, 4.0]),
        attr=st.sampled_from(["recommended_cutoff", "rho", "g"]),
        value=st.sampled_from(["abc", "-1", "nan", "1e300", "0"]),
    )
    def check(body, what, name, factor, attr, value):
        ds = bases[body].copy(deep=True)
        if what == "scale":
            ds[name] = ds[name] * factor
        elif what == "nan":
            ds[name] = ds[name].where(ds["omega"] < 1.0)
        elif what == "drop":
            ds = ds.drop_vars(name)
        elif what == "attr":
            ds.attrs[attr] = value
        elif what == "omega":
            ds = ds.assign_coords(omega=ds["omega"].values[::-1].copy())
        else:
            ds = ds.isel(omega=slice(0, int(factor) % 3 + 1))
        with case_folder(tmp_path_factory) as folder:
            ds.to_netcdf(folder / "db.nc")
            dofs = "heave_roll_pitch" if body == "barge_3dof" else "heave"
            (folder / "s.csv").write_text(
                "scenario_id,system,dofs,wave_height,wave_period,n_periods,hydro\n"
                f"x,one_body,{dofs},1.5,10,2,db.nc\n"
            )
            env = os.environ.get("XDG_CACHE_HOME")
            os.environ["XDG_CACHE_HOME"] = str(folder.parent / "fuzz-cache")
            try:
                run_case(folder, ["simulate", "s.csv", "--id", "x"], _snapshot(folder))
            finally:
                if env is None:
                    os.environ.pop("XDG_CACHE_HOME")
                else:
                    os.environ["XDG_CACHE_HOME"] = env

    check()
