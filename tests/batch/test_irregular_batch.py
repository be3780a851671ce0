"""Irregular seas in batches: bad input in the whole-file validation, seeds that give the
same record everywhere, the statistics command, and extreme statistics on synthetic data."""

import math

import numpy as np
import pytest
from scipy.stats import gumbel_r, weibull_min

from orchestrator.cli import main
from orchestrator.scenario.schema import ScenarioError, read_scenarios
from orchestrator.study.batch import read_recording, run_batch
from orchestrator.study.extremes import fit_gumbel, fit_weibull_tail, gumbel_mle

HEADER = "scenario_id,system,sea,hs,tp,gamma,seed,n_components,duration,transient,wave_file\n"


def _csv(tmp_path, *rows, name="sea.csv"):
    path = tmp_path / name
    path.write_text(HEADER + "\n".join(rows) + "\n")
    return path


def test_bad_sea_input_is_reported_row_by_row(tmp_path):
    (tmp_path / "bad_spectrum.csv").write_text("omega,S\n0.5,0.1\n0.6,oops\n")
    path = _csv(
        tmp_path,
        "no_hs,one_body,jonswap,,12,,1,,3600,0,",
        "no_tp,one_body,jonswap,1.5,,,1,,3600,0,",
        "low_gamma,one_body,jonswap,1.5,12,0.8,1,,3600,0,",
        "no_components,one_body,jonswap,1.5,12,,1,0,3600,0,",
        "no_file,one_body,spectrum_file,,,,1,,3600,0,missing.csv",
        "bad_file,one_body,spectrum_file,,,,1,,3600,0,bad_spectrum.csv",
        "outside,one_body,jonswap,1.5,3,,1,,3600,0,",
        "short,one_body,jonswap,1.5,12,,1,,100,0,",
    )
    with pytest.raises(ScenarioError) as err:
        read_scenarios(path)
    problems = err.value.problems
    expected = {
        "no_hs": "column 'hs': required for sea=jonswap",
        "no_tp": "column 'tp': required for sea=jonswap",
        "low_gamma": "column 'gamma': '0.8' must be >= 1",
        "no_components": "column 'n_components': '0' must be >= 1",
        "no_file": "missing.csv: no such file",
        "bad_file": "line 3 column S: 'oops' is not a number",
        "outside": "of the wave energy lies outside the band",
        "short": "column 'duration': 100 s is shorter than 10 tp = 120 s",
    }
    assert len(problems) == len(expected), problems
    for sid, text in expected.items():
        assert any(f"scenario_id={sid})" in p and text in p for p in problems), (sid, problems)


def test_bad_sea_is_one_line_on_the_command_line(tmp_path, capsys):
    path = _csv(tmp_path, "x,one_body,jonswap,1.5,12,0.5,1,,3600,0,")
    assert main(["simulate", str(path), "--id", "x"]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "column 'gamma'" in err and "Traceback" not in err


def test_a_heading_the_database_does_not_hold_is_refused(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("scenario_id,system,sea,hs,tp,wave_heading\nbeam,one_body,jonswap,1.5,12,90\n")
    with pytest.raises(ScenarioError, match="column 'wave_heading': 90 deg: barge.nc holds"):
        read_scenarios(path)


def test_files_give_their_sea(tmp_path):
    """A components file is run as given; the wave file is found beside the CSV."""
    (tmp_path / "waves.csv").write_text("omega,amplitude,phase\n0.5,0.5,0.0\n0.6,0.3,1.0\n")
    path = _csv(tmp_path, "c,one_body,components_file,,,,,,600,0,waves.csv")
    (row,) = read_scenarios(path)
    from orchestrator.scenario.run import run_scenario

    rec, summary = run_scenario(row)
    assert summary["motion"] == "irregular"
    assert summary["hs"] == pytest.approx(4 * math.sqrt((0.5**2 + 0.3**2) / 2))
    np.testing.assert_allclose(rec.waves["amplitude"], [0.5, 0.3])


def test_seeds_are_the_same_on_processes_and_on_dask(tmp_path):
    """One realisation is bit-identical in local processes and on a Dask LocalCluster;
    another seed gives another record."""
    distributed = pytest.importorskip("distributed")
    path = _csv(
        tmp_path,
        "s1,one_body,jonswap,1.5,12,,1,100,600,100,",
        "s2,one_body,jonswap,1.5,12,,2,100,600,100,",
        "d1,two_body,jonswap,1.5,12,,1,100,600,100,",
    )
    run_batch(path, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run_batch(path, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    for sid in ("s1", "s2", "d1"):
        a = read_recording(tmp_path / "local" / "runs" / f"{sid}.nc")
        b = read_recording(tmp_path / "dask" / "runs" / f"{sid}.nc")
        np.testing.assert_array_equal(a.series.to_numpy(), b.series.to_numpy())
        np.testing.assert_array_equal(a.waves.to_numpy(), b.waves.to_numpy())
    s1 = read_recording(tmp_path / "local" / "runs" / "s1.nc")
    s2 = read_recording(tmp_path / "local" / "runs" / "s2.nc")
    assert not np.allclose(s1.series["z"], s2.series["z"])


def test_stats_command_writes_the_table(tmp_path, columns_described):
    rows = [f"a{s},one_body,jonswap,1.5,12,,{s},100,600,100,,0" for s in range(6)]
    rows += [f"calm{s},one_body,jonswap,0.05,12,,{s},100,600,100,,0.5" for s in range(4)]
    path = tmp_path / "sea.csv"
    path.write_text(HEADER.strip() + ",gap\n" + "\n".join(rows) + "\n")
    out = tmp_path / "out"
    run_batch(path, out, progress=False)
    assert main(["stats", str(out), "--limit", "lmu_force=6e7", "--quiet"]) == 0
    import pandas as pd

    stats = pd.read_csv(out / "stats.csv").set_index("hs")
    assert list(stats["n_seeds"]) == [4, 6]
    for col in ("mean_max", "std_max", "mpm", "mpm_lo", "mpm_hi", "mpm_weibull", "p_exceed"):
        assert f"lmu_force_{col}" in stats.columns
    sea = stats.loc[1.5]
    assert sea["lmu_force_mpm_lo"] <= sea["lmu_force_mpm"] <= sea["lmu_force_mpm_hi"]
    assert 0 <= sea["lmu_force_p_exceed"] <= 1
    # a 3-hour exposure of 600 s records: the MPM is above the mean 600-s maximum
    assert sea["lmu_force_mpm"] > sea["lmu_force_mean_max"]
    # an exceedance figure per quantity of the sea in contact (the calm one has none)
    figures = sorted(p.name for p in (out / "stats").glob("*.png"))
    assert figures == [
        f"hs1.5_tp12_{q}.png" for q in ("impact_velocity", "lmu_force", "penetration")
    ]
    calm = stats.loc[0.05]  # a 5 cm sea never closes a 0.5 m gap: flagged, not fitted
    assert calm["lmu_force_flag"] == "few_contacts"
    assert calm["lmu_force_mpm"] == 0.0 and math.isnan(calm["lmu_force_mpm_lo"])
    # the governing element of the lumped system, and every column described
    assert set(stats["lmu_force_element"].fillna("")) <= {"LMU", ""}
    assert sea["lmu_force_element"] == "LMU"
    units = columns_described(out).set_index("name")["unit"]
    assert units["lmu_force_mpm"] == "N" and units["impact_velocity_mpm"] == "m/s"
    assert units["penetration_mpm_weibull"] == "m" and units["lmu_force_p_exceed"] == "-"


def test_gumbel_bounds_cover_the_true_mpm():
    """Synthetic Gumbel maxima (20 per trial, 1000 trials, a fixed seed): the 90 % bounds
    contain the true MPM u + b ln k in 80-95 % of the trials (the parametric bootstrap of
    a 20-sample MLE is a little narrow, hence not exactly 90 %)."""
    rng = np.random.default_rng(2014)
    u, b, k = 10.0, 2.0, 3.0
    true = u + b * math.log(k)
    hits = 0
    for trial in range(1000):
        fit = fit_gumbel(gumbel_r.rvs(u, b, size=20, random_state=rng), k, seed=trial)
        hits += fit.mpm_lo <= true <= fit.mpm_hi
    assert 0.80 <= hits / 1000 <= 0.95


def test_vectorised_gumbel_mle_is_scipys():
    rng = np.random.default_rng(1)
    samples = gumbel_r.rvs(3.0, 0.5, size=(20, 30), random_state=rng)
    u, b = gumbel_mle(samples)
    for i, row in enumerate(samples):
        su, sb = gumbel_r.fit(row)
        assert u[i] == pytest.approx(su, rel=1e-6) and b[i] == pytest.approx(sb, rel=1e-6)


def test_weibull_tail_recovers_its_parameters():
    """Synthetic Weibull peaks (shape 1.6, scale 2): the tail fit above the 80th percentile
    recovers both within three of its standard errors."""
    rng = np.random.default_rng(7)
    peaks = weibull_min.rvs(1.6, scale=2.0, size=20000, random_state=rng)
    tail = fit_weibull_tail(peaks)
    assert abs(tail.shape - 1.6) < 3 * tail.shape_se
    assert abs(tail.scale - 2.0) < 3 * tail.scale_se
    assert tail.shape_se < 0.1  # 4000 peaks in the tail: a few percent
    # the level exceeded once by N peaks is the Weibull quantile 1 - 1/N
    level = tail.level(1e5)
    exact = weibull_min.ppf(1 - 1e-5, 1.6, scale=2.0)
    assert level == pytest.approx(exact, rel=0.05)


def test_waves_command_writes_the_force_of_each_component(tmp_path, capsys):
    """The components table's force columns give the same force as the solver's
    excitation: F(t) = sum force_amplitude cos(omega t + force_phase)."""
    import pandas as pd

    from floatover_fmu.models.assembly import radiation, sea_state
    from floatover_fmu.models.scenario import Scenario

    path = _csv(tmp_path, "w,one_body,jonswap,1.5,12,,3,80,3600,0,")
    out = tmp_path / "w.csv"
    assert main(["waves", str(path), "--id", "w", "--out", str(out)]) == 0
    table = pd.read_csv(out)
    assert list(table.columns) == [
        "omega",
        "amplitude",
        "phase",
        "force_amplitude_heave",
        "force_phase_heave",
    ]
    assert len(table) == 80
    columns = pd.read_csv(tmp_path / "w_columns.csv").set_index("name")["unit"]
    assert columns.to_dict() == {
        "omega": "rad/s",
        "amplitude": "m",
        "phase": "rad",
        "force_amplitude_heave": "N",
        "force_phase_heave": "rad",
    }
    db, _ = radiation("barge")
    excitation, _ = sea_state(db, Scenario.from_row(read_scenarios(path)[0]))
    t = np.linspace(0, 500, 1001)
    omega, phase = table["omega"].to_numpy(), table["force_phase_heave"].to_numpy()
    force = np.cos(np.multiply.outer(t, omega) + phase)
    np.testing.assert_allclose(
        force @ table["force_amplitude_heave"].to_numpy(),
        excitation.force(t),
        atol=1e-9 * excitation.nominal_force(),
    )
    assert "80 components" in capsys.readouterr().out


def test_resume_reruns_a_row_whose_wave_file_changed(tmp_path):
    waves = tmp_path / "waves.csv"
    waves.write_text("omega,amplitude,phase\n0.5,0.5,0.0\n0.6,0.3,1.0\n")
    path = _csv(tmp_path, "c,one_body,components_file,,,,,,600,0,waves.csv")
    out = tmp_path / "out"
    run_batch(path, out, progress=False)
    first = read_recording(out / "runs" / "c.nc")
    summary = run_batch(path, out, resume=True, progress=False)
    assert summary.attrs["resume"]["reused"] == 1
    waves.write_text("omega,amplitude,phase\n0.5,0.8,0.0\n0.6,0.3,1.0\n")
    summary = run_batch(path, out, resume=True, progress=False)
    assert summary.attrs["resume"]["rerun_changed"] == 1
    again = read_recording(out / "runs" / "c.nc")
    assert again.waves["amplitude"][0] == 0.8 and first.waves["amplitude"][0] == 0.5
