"""Operability studies: exact scaling against the whole grid, the gap that breaks it, cells
without contact, bad study files, interruption and Dask, scatter diagrams."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.cli import main
from orchestrator.study.operability import (
    StudyError,
    allowable,
    cell_statistics,
    parse_allowable,
    read_study,
    run_study,
)

pytestmark = pytest.mark.filterwarnings("ignore:sea=jonswap")

STUDY = """{top}
seeds = {seeds}
duration = 600.0
transient = 100.0
scaling = {scaling}

[base]
system = "one_body"
gap = {gap}
n_components = 60

[grid]
tp = [10.0, 12.0]
hs = [0.5, 1.0, 1.5, 2.0]

[exposure]
tpop = 1.0
tc = 0.5
alpha = 0.8

[limits]
lmu_force = {lmu}
impact_velocity = {velocity}
"""


def _study(
    tmp_path,
    name="study.toml",
    *,
    seeds=3,
    scaling="true",
    gap=0.0,
    lmu=3.0e7,
    velocity=0.08,
    extra="",
    top="",
):
    path = tmp_path / name
    path.write_text(
        STUDY.format(top=top, seeds=seeds, scaling=scaling, gap=gap, lmu=lmu, velocity=velocity)
        + extra
    )
    return path


def _value(text):
    return parse_allowable(text)[0]


def test_exact_scaling_equals_the_whole_grid(tmp_path):
    """With gap = 0 the responses scale with Hs at a fixed seed: the allowable Hs from one
    simulated Hs per Tp, scaled, equals the one interpolated on the fully simulated grid.
    Utilisation is then linear in Hs, so linear interpolation adds no error: the two agree
    to the fits' round-off (1e-9)."""
    scaled = run_study(
        read_study(_study(tmp_path, "a.toml")), tmp_path / "a", plot=False, progress=False
    )
    full = run_study(
        read_study(_study(tmp_path, "b.toml", scaling="false", top="hs_tolerance = 0")),
        tmp_path / "b",
        plot=False,
        progress=False,
    )
    assert scaled["exact_scaling"] and not full["exact_scaling"]
    assert scaled["realisations"] == 2 * 3 and full["realisations"] == 2 * 4 * 3
    a = pd.read_csv(tmp_path / "a" / "operability.csv")
    b = pd.read_csv(tmp_path / "b" / "operability.csv")
    assert list(a["method"]) == ["exact scaling"] * 2
    assert list(b["method"]) == ["grid interpolation"] * 2
    for col in ("allowable_hs", "allowable_hs_lo", "allowable_hs_hi"):
        np.testing.assert_allclose(
            [_value(v) for v in a[col]], [_value(v) for v in b[col]], rtol=1e-9
        )
    assert list(a["governing"]) == list(b["governing"])
    # every allowable Hs of this study lies inside the grid, so neither is a bound
    assert not any(str(v)[:1] in "<>" for v in b["allowable_hs"])
    ca = pd.read_csv(tmp_path / "a" / "cells.csv")
    cb = pd.read_csv(tmp_path / "b" / "cells.csv")
    np.testing.assert_allclose(ca["mpm"], cb["mpm"], rtol=1e-9)
    np.testing.assert_allclose(ca["p_exceed"], cb["p_exceed"], rtol=1e-6, atol=1e-12)


def test_a_gap_breaks_the_scaling_and_the_grid_is_used(tmp_path):
    """With a 0.1 m gap the response does not scale with Hs: the study simulates every cell,
    and its allowable Hs differs from what scaling one Hs would have given."""
    study = read_study(_study(tmp_path, gap=0.1, top="hs_tolerance = 0"))
    assert not study.exact_scaling and not study.root_finding
    result = run_study(study, tmp_path / "g", plot=False, progress=False)
    assert result["realisations"] == 2 * 4 * 3
    table = pd.read_csv(tmp_path / "g" / "operability.csv")
    assert list(table["method"]) == ["grid interpolation"] * 2
    cells = pd.read_csv(tmp_path / "g" / "cells.csv")
    # what scaling the largest Hs would claim: utilisation proportional to Hs
    summary = pd.read_csv(tmp_path / "g" / "summary.csv")
    forced = type(study)(**{**study.__dict__, "scaling": True, "base": {**study.base, "gap": 0.0}})
    top = summary[np.isclose(summary["hs"], 2.0)]
    pretend = allowable(forced, cell_statistics(forced, top))
    grid = [_value(v) for v in table["allowable_hs"]]
    claimed = [_value(v) for v in pretend["allowable_hs"]]
    assert max(abs(g / c - 1) for g, c in zip(grid, claimed, strict=True)) > 0.02
    # the utilisation of a criterion is not proportional to Hs on the grid
    u = cells[(cells["tp"] == 12.0) & (cells["criterion"] == "lmu_force")]["utilisation"]
    ratios = u.to_numpy() / np.array([0.5, 1.0, 1.5, 2.0])
    assert np.ptp(ratios[ratios > 0]) > 0.05 * ratios.max()


def test_cells_without_contact_have_zero_utilisation(tmp_path):
    """A 2 m gap is never closed by these seas: zero utilisation, the cells flagged as having
    too few contacts (no law fitted), and the allowable Hs above the grid."""
    result = run_study(
        read_study(_study(tmp_path, gap=2.0)), tmp_path / "n", plot=False, progress=False
    )
    cells = pd.read_csv(tmp_path / "n" / "cells.csv")
    assert (cells["utilisation"] == 0).all()
    assert (cells["flag"] == "few_contacts").all()
    assert cells["mpm_lo"].isna().all()
    assert all(v.startswith(">") for v in result["allowable_hs"].values())


BAD = {
    "unknown criterion": (
        "[limits]\nlmu_force = 3e7\nbending = 2",
        "[limits] bending: unknown criterion",
    ),
    "zero limit": ("[limits]\nlmu_force = 0", "[limits] lmu_force: 0 must be a number > 0"),
    "negative limit": (
        "[limits]\nlmu_force = -3e7",
        "[limits] lmu_force: -30000000.0 must be a number > 0",
    ),
    "empty grid": ("[grid]\ntp = []\nhs = [1.0]", "[grid] tp: the list is empty"),
    "no seeds": ("seeds = 0", "seeds: 0 must be a whole number from 1 to 100,000"),
    "six-DOF criterion in heave": (
        "[limits]\nlmu_force = 3e7\nfender_force = 2e6",
        "[limits] fender_force: a six-DOF criterion; the base has dofs = 'heave'",
    ),
    "bad base": (
        '[base]\nsystem = "one_body"\ngamma = 0.5',
        "[base] with the grid: column 'gamma': 0.5 must be >= 1",
    ),
}


def _bad_study(tmp_path, replace):
    """The test study with one table or key replaced."""
    text = STUDY.format(top="", seeds=3, scaling="true", gap=0.0, lmu=3e7, velocity=0.08)
    head = replace.split("\n", 1)[0]
    if head.startswith("["):
        start = text.index(head)
        end = text.find("\n[", start + 1)
        text = text[:start] + replace + "\n" + (text[end:] if end >= 0 else "")
    else:
        key = head.split("=")[0].strip()
        text = "\n".join(
            replace if line.startswith(key + " ") else line for line in text.split("\n")
        )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", list(BAD))
def test_bad_study_files_are_reported(tmp_path, case, capsys):
    replace, message = BAD[case]
    path = _bad_study(tmp_path, replace)
    with pytest.raises(StudyError, match=message.replace("[", r"\[").replace("]", r"\]")):
        read_study(path)
    assert main(["operability", str(path), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and str(path) in err


def test_every_problem_of_a_study_at_once(tmp_path):
    path = tmp_path / "many.toml"
    path.write_text("seeds = -1\n[base]\nsystem = 'one_body'\n[grid]\nhs = []\n[limits]\nfoo = 1\n")
    with pytest.raises(StudyError) as err:
        read_study(path)
    text = str(err.value)
    for part in ("seeds: -1", "[grid] tp: missing", "[grid] hs: the list is empty", "[limits] foo"):
        assert part in text


def test_scatter_diagram_percentage(tmp_path, columns_described):
    """Bins (Hs every 0.5 m, Tp every 0.5 s) count by their full extent against the
    forecast limit (alpha 0.8 applied, linear between the grid's columns): operable when the
    Tp extent is inside the grid and the upper Hs edge is within the lowest limit over it;
    the percentage is of the total occurrence."""
    (tmp_path / "scatter.csv").write_text(
        "hs,tp,occurrence\n0.25,10.5,10\n0.25,11,20\n0.75,11.5,30\n3.25,11,40\n0.25,10,7\n"
        "0.25,30,5\n"
    )
    path = _study(tmp_path, extra='\n[scatter]\nfile = "scatter.csv"\n')
    result = run_study(read_study(path), tmp_path / "s", plot=False, progress=False)
    bins = pd.read_csv(tmp_path / "s" / "scatter_operability.csv")
    table = pd.read_csv(tmp_path / "s" / "operability.csv").set_index("tp")
    limit = {tp: _value(v) for tp, v in table["forecast_limit"].items()}
    assert all(
        limit[tp] == pytest.approx(0.8 * _value(v), rel=1e-3)
        for tp, v in table["allowable_hs"].items()
    )
    expected = []
    for _, b in bins.iterrows():
        if b["tp"] - 0.25 < 10 or b["tp"] + 0.25 > 12:
            expected.append(False)  # the bin reaches outside the Tp grid
        else:
            ends = np.interp([b["tp"] - 0.25, b["tp"] + 0.25], [10, 12], [limit[10.0], limit[12.0]])
            expected.append(b["hs"] + 0.25 <= ends.min())
    assert list(bins["operable"]) == expected
    assert expected[:2] == [True, True] and not any(expected[2:])  # both kinds are met
    total = 112
    share = sum(o for o, e in zip(bins["occurrence"], expected, strict=True) if e) / total
    assert result["operable_percent"] == pytest.approx(100 * share)
    units = columns_described(tmp_path / "s").set_index("name")["unit"]
    assert units["allowable_hs"] == "m" and units["forecast_limit"] == "m"
    assert units["hs_upper"] == "m" and units["limit_from"] == "-"


def test_scatter_that_sums_to_zero_is_refused(tmp_path):
    (tmp_path / "scatter.csv").write_text("hs,tp,occurrence\n0.5,10,0\n1.0,12,0\n")
    path = _study(tmp_path, extra='\n[scatter]\nfile = "scatter.csv"\n')
    with pytest.raises(StudyError, match="occurrences sum to 0; expected a positive total"):
        read_study(path)


def test_killed_study_resumes_to_the_same_answer(tmp_path):
    """SIGKILL in the middle of a study, then --resume: the same operability.csv as an
    uninterrupted run."""
    path = _study(tmp_path, scaling="false", seeds=2)
    clean = tmp_path / "clean"
    assert (
        main(["operability", str(path), "--out", str(clean), "--quiet", "--jobs", "2", "--no-plot"])
        == 0
    )
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "orchestrator.cli",
            "operability",
            str(path),
            "--out",
            str(out),
            "--quiet",
            "--jobs",
            "1",
            "--no-plot",
        ],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "runs").glob("*.json"))) < 4:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list((out / "runs").glob("*.json")))
    assert 4 <= done < 16, done  # killed in the middle
    assert (
        main(["operability", str(path), "--out", str(out), "--quiet", "--resume", "--no-plot"]) == 0
    )
    assert (out / "operability.csv").read_text() == (clean / "operability.csv").read_text()


def test_dask_cells_equal_local_cells(tmp_path):
    distributed = pytest.importorskip("distributed")
    path = _study(tmp_path, seeds=2)
    run_study(read_study(path), tmp_path / "local", jobs=2, plot=False, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run_study(
            read_study(path),
            tmp_path / "dask",
            scheduler=cluster.scheduler_address,
            plot=False,
            progress=False,
        )
    assert (tmp_path / "local" / "cells.csv").read_text() == (
        tmp_path / "dask" / "cells.csv"
    ).read_text()


def test_the_default_study_validates():
    """The embedded study reads, and scales exactly (Table 1 has no gap)."""
    from orchestrator.study.operability import DEFAULT_STUDY, scenario_rows

    study = read_study(DEFAULT_STUDY)
    assert study.exact_scaling and study.base["system"] == "two_body"
    assert study.grid["tp"] == [8.0 + 0.5 * k for k in range(29)]
    assert len(study.grid["hs"]) == 6 and study.seeds == 10
    assert study.reference_period == 3 * 3600.0
    assert len(scenario_rows(study)) == 29 * 10
    assert study.alpha == ((1.0, 0.70), (2.0, 0.76), (4.0, 0.80))


def test_the_default_study_is_installed_with_the_package():
    """The embedded study ships as package data (a non-editable install has no source
    tree to read it from)."""
    import tomllib

    text = (Path(__file__).resolve().parents[2] / "pyproject.toml").read_text()
    data = tomllib.loads(text)["tool"]["setuptools"]["package-data"]
    assert "*.toml" in data["orchestrator.study.campaigns"]


def test_a_one_cell_study_runs_and_plots(tmp_path):
    """The smallest grid, one Tp and one Hs, with its figure (a 1 x 1 utilisation map)."""
    path = tmp_path / "one.toml"
    path.write_text(
        "seeds = 2\nduration = 600.0\ntransient = 0.0\n[base]\nsystem = 'one_body'\n"
        "n_components = 40\n[grid]\ntp = [12.0]\nhs = [1.0]\n[limits]\nlmu_force = 3e7\n"
    )
    result = run_study(read_study(path), tmp_path / "o", progress=False)
    assert Path(result["figure"]).stat().st_size > 10_000
    assert len(pd.read_csv(tmp_path / "o" / "operability.csv")) == 1


@pytest.mark.parametrize(
    "hs, tp, gamma",
    [
        (4.0, 6.0, 5.0),  # Tp / sqrt(Hs) = 3 <= 3.6
        (1.0, 3.6, 5.0),  # the boundary
        (1.0, 4.2, math.exp(5.75 - 1.15 * 4.2)),  # between 3.6 and 5
        (1.0, 5.0, 1.0),
        (0.5, 12.0, 1.0),  # 17, the shipped study's range
    ],
)
def test_dnv_gamma(hs, tp, gamma):
    """DNV-RP-C205 3.5.5.5: 5, exp(5.75 - 1.15 Tp / sqrt(Hs)), 1; continuous at 3.6 and 5
    to the formula's rounding (exp(1.61) = 5.003, exp(0) = 1)."""
    from floatover_fmu.models.sea import dnv_gamma

    assert dnv_gamma(hs, tp) == pytest.approx(gamma, rel=1e-15)


def test_a_study_with_dnv_gamma_simulates_every_cell_with_its_gamma(tmp_path):
    """gamma = "dnv": each realisation's gamma is that of its Hs and Tp, so the sea's shape
    changes with Hs and exact scaling is off (the whole grid is simulated)."""
    from floatover_fmu.models.sea import dnv_gamma
    from orchestrator.study.operability import read_study, scenario_rows

    path = _study(tmp_path)
    path.write_text(
        path.read_text().replace('system = "one_body"', 'system = "one_body"\ngamma = "dnv"')
    )
    study = read_study(path)
    assert not study.exact_scaling
    rows = scenario_rows(study)
    assert len(rows) == 2 * 4 * 3
    for row in rows:
        assert row["gamma"] == dnv_gamma(row["hs"], row["tp"])
    path.write_text(path.read_text().replace('gamma = "dnv"', 'gamma = "dvn"'))
    with pytest.raises(
        StudyError, match=r'\[base\] gamma: \'dvn\': expected a number >= 1 or "dnv"'
    ):
        read_study(path)


def test_no_contingency_needs_a_reason(tmp_path):
    """TR = TPOP + TC: tc = 0 is refused unless tc_reason says why."""
    from orchestrator.study.operability import read_study

    path = _study(tmp_path)
    path.write_text(path.read_text().replace("tc = 0.5", "tc = 0.0"))
    with pytest.raises(StudyError, match="tc: 0 h leaves TR = TPOP with no contingency"):
        read_study(path)
    path.write_text(
        path.read_text().replace(
            "tc = 0.0", 'tc = 0.0\ntc_reason = "weather-routed, TR covered by the window"'
        )
    )
    assert read_study(path).reference_period == 3600.0


def test_a_level_of_non_exceedance_is_checked_instead_of_the_mpm(tmp_path):
    """level = 0.9: each cell's value is the level its maximum over TR stays below with
    probability 0.9, above the MPM (exceeded with 0.63 for a Gumbel law), so the
    utilisation is higher and the allowable Hs lower; cells.csv says which level."""
    import pandas as pd

    base = _study(tmp_path, "mpm.toml", seeds=4)
    out_mpm = tmp_path / "mpm"
    run_study(read_study(base), out_mpm, progress=False, plot=False)
    level = tmp_path / "level.toml"
    level.write_text("level = 0.9\n" + base.read_text())
    out_level = tmp_path / "level"
    run_study(read_study(level), out_level, progress=False, plot=False)
    a = pd.read_csv(out_mpm / "cells.csv")
    b = pd.read_csv(out_level / "cells.csv")
    assert (a["level"] == "mpm").all() and (b["level"].astype(float) == 0.9).all()
    contact = a["n_with_contact"] > 1
    assert contact.any()
    assert (b["value"][contact] > a["value"][contact]).all()
    assert (b["utilisation"][contact] > a["utilisation"][contact]).all()
    bad = tmp_path / "bad.toml"
    bad.write_text("level = 1.5\n" + base.read_text())
    with pytest.raises(StudyError, match=r'level: 1.5: expected "mpm" or a probability'):
        read_study(bad)


def test_a_study_of_one_seed_has_no_bounds_but_a_value(tmp_path):
    """One seed per cell (a valid study the fuzz test found failing with a traceback): the
    allowable Hs is given, its bounds are unknown (empty cells), the figure is drawn."""
    from orchestrator.cli import main

    study = tmp_path / "one.toml"
    study.write_text(
        'seeds = 1\n[base]\nsystem = "one_body"\nsea = "jonswap"\n[grid]\ntp = [8.0]\n'
        "hs = [1.0]\n[limits]\nlmu_force = 3.0e7\n"
    )
    out = tmp_path / "out"
    assert main(["operability", str(study), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    table = pd.read_csv(out / "operability.csv")
    assert table["allowable_hs"].iloc[0] > 1.0  # the utilisation at Hs 1 m is below 1
    assert table[["allowable_hs_lo", "allowable_hs_hi"]].isna().all(axis=None)
    assert (out / "operability.png").stat().st_size > 0


# -- the allowable Hs searched in Hs ---------------------------------------------------------
def _search(u_of_hs, hs, tolerance=0.01):
    """Run next_hs to the end on a utilisation function; the rounds and the values."""
    from orchestrator.study.operability import MAX_ROUNDS, next_hs

    hs = list(hs)
    for rounds in range(MAX_ROUNDS + 1):
        new = next_hs(sorted(hs), [u_of_hs(h) for h in sorted(hs)], tolerance)
        if not new:
            return rounds, sorted(hs)
        hs += new
    raise AssertionError("no convergence")


CURVES = {
    # a power law: the log-log secant is exact, one round
    "power": (lambda h: (h / 1.2345) ** 2.5, 1),
    # a gap closed at 0.4 m: no contact below, then a power of the excess
    "gap": (lambda h: max(h - 0.4, 0.0) ** 1.7 / (1.2345 - 0.4) ** 1.7, 2),
    # a floor and a steep rise (a DSU's static share with an impact growing on it)
    "floor": (lambda h: 0.3 + 0.7 * (h / 1.2345) ** 6, 2),
    # concave, saturating
    "saturating": (lambda h: math.tanh(h) / math.tanh(1.2345), 2),
}


@pytest.mark.parametrize("name", CURVES)
def test_the_search_brackets_the_crossing_within_the_tolerance(name):
    """Utilisation curves crossing 1 at Hs = 1.2345 m, of four shapes: from the study grid
    0.5 to 3 m the search brackets the crossing within 1 % in the rounds given (one for a
    power law), and the allowable Hs read inside the bracket is within 1 % of 1.2345 m."""
    from orchestrator.study.operability import _crossing

    u, most = CURVES[name]
    rounds, hs = _search(u, [0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    assert rounds <= most, (rounds, hs)
    value, bound = _crossing(hs, [u(h) for h in hs])
    assert bound == "" and abs(value / 1.2345 - 1) < 0.01
    i = next(k for k, h in enumerate(hs) if u(h) > 1)
    assert hs[i] - hs[i - 1] <= 0.01 * hs[i - 1]


def test_the_search_leaves_a_crossing_outside_the_grid_as_a_bound():
    from orchestrator.study.operability import next_hs

    hs = [0.5, 1.0, 1.5]
    assert next_hs(hs, [0.1, 0.2, 0.3], 0.01) == []  # above the range searched
    assert next_hs(hs, [1.1, 2.0, 3.0], 0.01) == []  # below it
    assert next_hs(hs, [0.5, np.nan, 2.0], 0.01) != []  # no estimate counts as over


def test_a_study_with_a_gap_finds_its_allowable_hs_by_search(tmp_path):
    """A 0.1 m gap: the grid's interpolation and the search differ, and the search's answer
    lies in a bracket of simulated Hs within 1 % whose lower end is within every limit and
    upper end is not (the same seeds at every Hs)."""
    study = read_study(_study(tmp_path, gap=0.1))
    assert study.root_finding
    run_study(study, tmp_path / "s", plot=True, progress=False)
    table = pd.read_csv(tmp_path / "s" / "operability.csv")
    cells = pd.read_csv(tmp_path / "s" / "cells.csv")
    assert all(m.startswith("root-finding to 1 %") for m in table["method"])
    for _, row in table.iterrows():
        worst = cells[cells["tp"] == row["tp"]].groupby("hs")["utilisation"].max()
        value = _value(row["allowable_hs"])
        below, above = worst[worst.index <= value], worst[worst.index > value]
        assert below.iloc[-1] <= 1.0 < above.iloc[0]
        assert above.index[0] - below.index[-1] <= 0.01 * below.index[-1]
        assert cells[cells["hs"] == above.index[0]]["n_seeds"].min() == 3
    assert (tmp_path / "s" / "operability.png").exists()


def test_an_alpha_table_gives_the_forecast_limit_at_the_allowable_hs(tmp_path, columns_described):
    """alpha over Hs, linear between its rows and constant beyond them: the forecast limit
    is alpha(Hs_allowable) x Hs_allowable, and a table out of order is one problem."""
    from orchestrator.study.operability import alpha_at

    table = ((1.0, 0.7), (2.0, 0.76), (4.0, 0.8))
    assert alpha_at(table, 0.5) == 0.7 and alpha_at(table, 5.0) == 0.8
    assert alpha_at(table, 1.5) == pytest.approx(0.73, abs=1e-15)
    assert alpha_at(table, 3.0) == pytest.approx(0.78, abs=1e-15)
    path = _study(tmp_path, seeds=2)
    path.write_text(path.read_text().replace("alpha = 0.8", "alpha = [[1.0, 0.7], [2.0, 0.76]]"))
    study = read_study(path)
    run_study(study, tmp_path / "a", plot=False, progress=False)
    rows = pd.read_csv(tmp_path / "a" / "operability.csv")
    for _, row in rows.iterrows():
        hs = _value(row["allowable_hs"])  # written to 4 digits: alpha(hs) to 0.06 x 5e-4 Hs
        assert row["alpha"] == pytest.approx(alpha_at(study.alpha, hs), rel=1e-4)
        assert _value(row["forecast_limit"]) == pytest.approx(row["alpha"] * hs, rel=1e-3)
    columns_described(tmp_path / "a")
    path.write_text(
        path.read_text().replace("[[1.0, 0.7], [2.0, 0.76]]", "[[2.0, 0.7], [1.0, 0.8]]")
    )
    with pytest.raises(StudyError, match=r"alpha row 2: hs 1.0 m does not follow 2.0 m"):
        read_study(path)


def test_a_tp_range_is_the_values_it_names(tmp_path):
    path = _study(tmp_path)
    path.write_text(path.read_text().replace("tp = [10.0, 12.0]", 'tp = "10:12:0.5"'))
    assert read_study(path).grid["tp"] == [10.0, 10.5, 11.0, 11.5, 12.0]
    path.write_text(path.read_text().replace('"10:12:0.5"', '"10:12:-1"'))
    with pytest.raises(StudyError, match=r"\[grid\] tp: '10:12:-1': expected finite START"):
        read_study(path)


HRP_STUDY = """
seeds = 2
duration = 400.0
transient = 100.0

[base]
system = "one_body"
dofs = "heave_roll_pitch"
n_components = 60

[grid]
tp = [10.0]
hs = [1.0, 2.0]
wave_heading = [135.0, 150.0, 180.0]

[exposure]
tpop = 1.0
tc = 0.5

[limits]
lmu_force = 2.0e7
impact_velocity = 0.08
"""


def test_a_heave_roll_pitch_study_over_three_headings(tmp_path):
    """Heave, roll and pitch with four LMUs at three headings: one allowable Hs per Tp and
    heading, each with its governing criterion and, for the LMU force, the leg where it
    occurs (one of the four default legs); the headings load the barge differently."""
    path = tmp_path / "hrp.toml"
    path.write_text(HRP_STUDY)
    study = read_study(path)
    assert study.exact_scaling
    run_study(study, tmp_path / "h", plot=True, progress=False)
    table = pd.read_csv(tmp_path / "h" / "operability.csv", keep_default_na=False)
    assert list(table["wave_heading"]) == [135.0, 150.0, 180.0]
    assert set(table["governing"]) <= {"lmu_force", "impact_velocity"}
    legs = {"A1", "A2", "B1", "B2"}
    for _, row in table.iterrows():
        assert row["governing_element"] in legs or row["governing"] == "impact_velocity"
    values = [_value(v) for v in table["allowable_hs"]]
    assert max(values) / min(values) > 1.05
    cells = pd.read_csv(tmp_path / "h" / "cells.csv", keep_default_na=False)
    lmu = cells[cells["criterion"] == "lmu_force"]
    assert set(lmu["element"]) <= legs and len(lmu) == 3 * 2


SIX_DOF_STUDY = """seeds = 2
duration = 100.0
transient = 10.0
hs_tolerance = 0

[base]
system = "one_body"
dofs = "six_dof"
sea = "jonswap"
wave_heading = 90.0
n_components = 20

[grid]
tp = [10.0]
hs = [0.5, 1.0]

[exposure]
tpop = 2.0
tc = 1.0

[limits]
lmu_force = 6e7
lmu_horizontal_force = 3e7
fender_force = 2e6
"""


def test_a_six_dof_study_checks_horizontal_lmu_and_fender_forces(tmp_path, columns_described):
    """Six DOFs in beam seas with limits on the horizontal LMU force and the fender force:
    no exact scaling (the fenders' gaps, the cones' clearances and the moorings'
    pretension do not scale with Hs: at Hs = 0.5 m no fender touches, where scaling the
    1 m run would give 0.66 of the limit), every cell simulated; each criterion's element
    is a leg or a fender of the layout, and its per-realisation maximum is the largest of
    that element's peaks in elements.csv (one definition)."""
    path = tmp_path / "six.toml"
    path.write_text(SIX_DOF_STUDY)
    study = read_study(path)
    assert not study.exact_scaling
    run_study(study, tmp_path / "s", plot=True, progress=False)
    out = tmp_path / "s"
    cells = pd.read_csv(out / "cells.csv", keep_default_na=False)
    assert set(cells["criterion"]) == {"lmu_force", "lmu_horizontal_force", "fender_force"}
    assert set(cells["method"]) == {"simulated"}
    legs, fenders = {"A1", "A2", "B1", "B2"}, {"FA1", "FA2", "FB1", "FB2", ""}
    assert set(cells[cells["criterion"] == "lmu_horizontal_force"]["element"]) <= legs
    assert set(cells[cells["criterion"] == "fender_force"]["element"]) <= fenders
    summary = pd.read_csv(out / "summary.csv")
    elements = pd.read_csv(out / "elements.csv")
    for _, row in summary.iterrows():
        mine = elements[elements["scenario_id"] == row["scenario_id"]]
        fender = mine[mine["element"] == "fender"]["max_force"].max()
        horizontal = mine[mine["element"] == "lmu"][["max_force_x", "max_force_y"]].max().max()
        assert row["max_fender_force"] == pytest.approx(fender, rel=1e-12, abs=0.0)
        assert row["max_lmu_horizontal_force"] == pytest.approx(horizontal, rel=1e-12)
    low = cells[(cells["hs"] == 0.5) & (cells["criterion"] == "fender_force")]
    assert low["n_with_contact"].iloc[0] == 0 and low["utilisation"].iloc[0] == 0.0
    table = pd.read_csv(out / "operability.csv", keep_default_na=False)
    assert table["governing"].iloc[0] in ("lmu_force", "lmu_horizontal_force", "fender_force")
    assert (out / "operability.png").stat().st_size > 0
    units = columns_described(out).set_index("name")["unit"]
    assert units["allowable_hs_fender_force"] == "m" and units["max_force_x"] == "N"
    # the study streamed: no NetCDF record, and the statistics that need them say so
    assert len(list((out / "runs").glob("*.json"))) == len(summary)
    assert not list((out / "runs").glob("*.nc"))
    assert main(["stats", str(out), "--quiet"]) == 1
