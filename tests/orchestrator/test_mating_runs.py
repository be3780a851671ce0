"""The mating operation as a scenario: the shipped rows through the command line, its key
figures against the quasi-static solution, its record in a batch, and bad inputs."""

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from floatover_fmu.models.defaults import TABLE1
from orchestrator.cli import main

G = 9.81


def simulate(capsys, csv, sid):
    assert main(["simulate", str(csv), "--id", sid, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def regular(tmp_path_factory):
    return "scenarios/mating_regular.csv"


def test_a_jacking_operation_goes_through_its_phases_in_order(capsys, regular):
    s = simulate(capsys, regular, "jack_heave_H1_T10")
    assert s["motion"] == "mating" and s["separated"] is True
    order = ["t_start", "t_first_contact", "t_transfer_10", "t_transfer_90", "t_separation"]
    times = [s[k] for k in order]
    assert times == sorted(times) and times[-1] <= s["t_end"]
    assert s["hold_impacts"] == 0 and s["min_hold_clearance"] > 0
    weight = TABLE1["m_deck"] * G
    # the deck's weight passes from the DSU to the LMU: each carries it once, plus the wave
    # and the ringing of the re-contacts (a few percent)
    assert weight < s["max_lmu_force"] < 1.05 * weight
    assert weight < s["max_dsu_force"] < 1.05 * weight
    # the quasi-static transfer (docs/mating.md): the share grows with the stroke s as
    # (s - gap) / (W C), C the DSU, waterplane and LMU compliances in series, so 10 % to
    # 90 % takes 0.8 W C / rate; the wave moves the first and last crossings (5 % here)
    compliance = 1 / TABLE1["k_dsu"] + 1 / 92837508.885 + 1 / TABLE1["k_lmu"]
    quasi_static = 0.8 * weight * compliance / (0.1 / 60)
    assert abs(s["transfer_duration"] / quasi_static - 1) < 0.1


def test_a_lighter_deck_carries_its_own_weight(capsys, regular):
    s = simulate(capsys, regular, "jack_heave_light_deck")
    weight = 1.5e7 * G
    assert weight < s["max_lmu_force"] < 1.05 * weight
    assert s["separated"] is True


def test_per_leg_totals_in_heave_roll_and_pitch(capsys, regular):
    s = simulate(capsys, regular, "jack_hrp_H1_T10_h150")
    assert [leg["name"] for leg in s["lmu"]] == ["A1", "A2", "B1", "B2"]
    assert len(s["dsu"]) == 6
    weight = TABLE1["m_deck"] * G
    # four legs share the deck's weight, the wave from 150 deg loading some more
    assert sum(leg["max_force"] for leg in s["lmu"]) > weight
    assert all(0.2 * weight < leg["max_force"] < 0.35 * weight for leg in s["lmu"])
    assert s["separated"] is True


def test_a_batch_records_the_operation_with_units(tmp_path):
    rows = open("scenarios/mating_regular.csv").read().splitlines()
    csv = tmp_path / "mating.csv"
    csv.write_text("\n".join([rows[0], rows[1], rows[4]]) + "\n")
    out = tmp_path / "out"
    assert main(["batch", str(csv), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    summary = open(out / "summary.csv").read().splitlines()
    header = summary[0].split(",")
    assert {"t_first_contact", "transfer_duration", "separated", "n_recontacts"} <= set(header)
    assert len(summary) == 3
    with xr.open_dataset(out / "runs" / "jack_hrp_H1_T10_h150.nc") as ds:
        for name, unit in (
            ("lmu_force_A1", "N"),
            ("lmu_gap_A1", "m"),
            ("dsu_force_D1", "N"),
            ("dsu_gap_D6", "m"),
            ("lmu_share", "1"),
            ("stroke", "m"),
            ("phi", "rad"),
        ):
            assert ds[name].attrs["units"] == unit
            assert ds[name].attrs["long_name"] != name
        # at the start the DSUs carry the deck's weight, the LMUs nothing
        start = ds.isel(t=0)
        dsus = sum(float(start[f"dsu_force_D{i}"]) for i in range(1, 7))
        np.testing.assert_allclose(dsus, TABLE1["m_deck"] * G, rtol=1e-12)
        assert float(start["lmu_force"]) == 0.0
    assert (out / "figures" / "jack_hrp_H1_T10_h150.png").exists()


BAD = """scenario_id,system,operation,lowering,sea,hs,tp,wave_height,wave_period,gap,jacking_rate,ballast_rate,start,end_clearance,lowering_duration
negative,two_body,mating,jacking,,,,1.0,10,0.1,-0.1,,time,0.1,3600
mixed,two_body,mating,jacking,,,,1.0,10,0.1,0.1,50,time,0.1,3600
one,one_body,mating,,,,,1.0,10,0.1,,,,,
phase,two_body,mating,jacking,jonswap,1.0,10,,,0.1,0.1,,phase,0.1,3600
"""


def test_bad_operation_columns_are_named(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text(BAD)
    assert main(["simulate", str(path), "--id", "negative"]) == 1
    err = capsys.readouterr().err
    assert "4 problems" in err
    assert "column 'jacking_rate': '-0.1' must be >= 0 m/min" in err
    assert "column 'ballast_rate': for lowering=ballast" in err
    assert "column 'operation': mating is for system=two_body" in err
    assert "column 'start': 'phase' needs a regular wave" in err
    assert "Traceback" not in err


def test_an_end_clearance_out_of_reach_is_refused(tmp_path, capsys):
    path = tmp_path / "short.csv"
    path.write_text(
        "scenario_id,system,operation,wave_height,wave_period,gap,jacking_rate,end_clearance,"
        "lowering_duration\nshort,two_body,mating,1.0,10,0.1,0.01,0.1,3600\n"
    )
    assert main(["simulate", str(path), "--id", "short"]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "end_clearance" in err and "never reached" in err and "Traceback" not in err


def test_an_elastomer_curve_carries_the_deck(capsys, regular):
    """The shipped stiffening elastomer (``scenarios/lmu_elastomer.csv``, 0.05 m at 15 MN
    to 0.30 m at 240 MN): the LMU takes the deck's weight at the deflection the curve
    gives for it, and its largest total is the weight and the wave's share."""
    s = simulate(capsys, regular, "jack_heave_elastomer")
    weight = TABLE1["m_deck"] * G
    assert weight < s["max_lmu_force"] < 1.05 * weight
    # the curve's deflection at the weight: 0.25 m + (W - 175 MN) / 1.3e9 N/m
    deflection = 0.25 + (weight - 1.75e8) / 1.3e9
    assert abs(s["max_penetration"] / deflection - 1) < 0.05
    assert s["separated"] is True


def test_a_curve_is_for_the_mating_operation_and_must_be_readable(tmp_path, capsys):
    (tmp_path / "soft.csv").write_text("deflection,force\n0.05,1e7\n0.1,0.5e7\n")
    path = tmp_path / "rows.csv"
    path.write_text(
        "scenario_id,system,operation,wave_height,wave_period,lmu_curve\n"
        "snap,two_body,snapshot,1.0,10,soft.csv\n"
        "soft,two_body,mating,1.0,10,soft.csv\n"
        "none,two_body,mating,1.0,10,missing.csv\n"
    )
    assert main(["simulate", str(path), "--id", "soft"]) == 1
    err = capsys.readouterr().err
    assert "3 problems" in err
    assert "row 2 (scenario_id=snap), column 'lmu_curve': for operation=mating" in err
    assert "row 3 (scenario_id=soft), column 'lmu_curve': " in err and "negative slope" in err
    assert "row 4 (scenario_id=none), column 'lmu_curve': " in err and "no such file" in err


def test_stats_over_start_times(tmp_path, capsys, columns_described):
    """Four start times of the regular-wave operation, batched without records, and
    ``floatover stats`` over them: one group, the figures of one operation (the lumped
    LMU's own columns equal the largest over the legs), the MPM among the runs' values, and
    the chance of exceeding a limit falling as the limit rises. Resumed with records, every
    run is run again for its record."""
    head = "scenario_id,system,operation,wave_height,wave_period,gap,jacking_rate,hold,start,end_clearance,lowering_duration\n"
    rows = "".join(
        f"h{hold},two_body,mating,1.0,10,0.1,0.1,{hold},time,0.1,3600\n"
        for hold in (200, 203, 206, 208)
    )
    csv = tmp_path / "starts.csv"
    csv.write_text(head + rows)
    out = tmp_path / "out"
    batch = ["batch", str(csv), "--out", str(out), "--jobs", "1", "--quiet", "--no-plot"]
    assert main([*batch, "--no-records"]) == 0
    assert not list((out / "runs").glob("*.nc")) and len(list((out / "runs").glob("*.json"))) == 4
    limits = ["--limit", "lmu_force=2.0e8"]
    assert main(["stats", str(out), "--group-by", "wave_height", "--quiet", *limits]) == 0
    assert "1 groups of mating operations, 4 runs" in capsys.readouterr().out
    stats = pd.read_csv(out / "stats.csv").iloc[0]
    summary = pd.read_csv(out / "summary.csv")
    values = summary["max_lmu_force"]
    assert stats["n_runs"] == 4 and stats["separated_fraction"] == 1.0
    # (the CSV files' text round-trips a value to within a unit in the last place)
    assert stats["max_lmu_force_max"] == pytest.approx(values.max(), rel=1e-15)
    assert values.min() <= stats["max_lmu_force_mpm"] <= values.max()
    assert (
        stats["max_lmu_force_mpm_lo"] <= stats["max_lmu_force_mpm"] <= stats["max_lmu_force_mpm_hi"]
    )
    # the leg's values come from the runs' JSON, the maxima from summary.csv: equal to a
    # unit in the last place, which the spread (1/200 of the mean) and the fit make 1e-13
    for q in ("mean", "std", "max", "mpm"):
        assert stats[f"lmu_force_LMU_{q}"] == pytest.approx(stats[f"max_lmu_force_{q}"], rel=1e-12)
    units = columns_described(out).set_index("name")["unit"]
    assert units["lmu_force_LMU_mpm"] == "N" and units["transfer_duration_mean"] == "s"
    low = stats["max_lmu_force_p_exceed"]
    assert (
        main(
            [
                "stats",
                str(out),
                "--group-by",
                "wave_height",
                "--quiet",
                "--limit",
                "lmu_force=2.02e8",
            ]
        )
        == 0
    )
    high = pd.read_csv(out / "stats.csv").iloc[0]["max_lmu_force_p_exceed"]
    assert 0 <= high < low <= 1
    assert main([*batch, "--no-records", "--resume"]) == 0
    assert "resume: 4 reused" in capsys.readouterr().out
    assert main([*batch, "--resume"]) == 0
    assert "0 reused" in capsys.readouterr().out
    assert len(list((out / "runs").glob("*.nc"))) == 4


def test_an_end_clearance_not_reached_in_time_is_a_result(capsys, tmp_path):
    """In calm water the jacks lower to 0.01 mm past where the DSUs are 0.05 m clear
    quasi-statically, at the end of lowering_duration; the dynamic response lags the
    quasi-static one (the barge rises as it is unloaded, with its own inertia and damping:
    0.045 mm at 0.1 m/min, measured), so the clearance is not reached in time: a result
    that says so (separated false, the run to its end), not an error."""
    weight = TABLE1["m_deck"] * G
    compliance = 1 / TABLE1["k_dsu"] + 1 / 92837508.885 + 1 / TABLE1["k_lmu"]
    gap, clearance, rate = 0.1, 0.05, 0.1 / 60
    hold = 10.0
    duration = (clearance + 1e-5 + gap + weight * compliance) / rate
    path = tmp_path / "late.csv"
    path.write_text(
        "scenario_id,system,operation,wave_height,wave_period,gap,jacking_rate,hold,"
        "end_clearance,lowering_duration\n"
        f"late,two_body,mating,0.0,10,{gap},0.1,{hold},{clearance},{duration}\n"
    )
    s = simulate(capsys, path, "late")
    assert s["separated"] is False
    assert s["t_end"] == pytest.approx(hold + duration, abs=0.1)
    assert s["t_separation"] is not None  # the DSU did open, not by the end clearance
