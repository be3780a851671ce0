"""Heave, roll and pitch with LMUs and DSUs at their positions (floatover_fmu.models.rigid,
.layout, .multicontact): reduction to the paper's heave model, RAOs against the fitted
model and the database, free roll decay, the exact solver against DOP853, symmetry."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floatover_fmu.hydro.cache import cached_matrix_fit
from floatover_fmu.models import layout, rigid
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.piecewise import contact_peaks
from floatover_fmu.models.reference import build_system, run_reference
from floatover_fmu.models.scenario import Scenario
from orchestrator.scenario.results import summarize

DOF3 = rigid.DOF_SETS["heave_roll_pitch"]


def _legs_file(tmp_path, rows, name="legs.csv"):
    path = tmp_path / name
    lines = ["name,x,y,gap,k_lmu,b_lmu"] + [",".join(map(str, r)) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _dsu_file(tmp_path, rows, name="dsus.csv"):
    path = tmp_path / name
    lines = ["name,x,y,k_dsu,dsu_damping_ratio"] + [",".join(map(str, r)) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


# -- reduction to heave --------------------------------------------------------------------
@pytest.mark.parametrize("system", ["one_body", "two_body"])
def test_locked_roll_and_pitch_reproduce_the_heave_model(tmp_path, system):
    """dofs=heave with one leg (and one DSU) at the origin uses the heave database and fit
    and gives the paper's model: the same label, events to 1e-9 s and peaks to 1e-9
    relative (round-off of a different but equivalent assembly of the same matrices)."""
    base = Scenario(
        system=system, wave_height=1.5, wave_period=22.0, n_periods=16, transient_periods=40
    )
    extra = {"legs_file": _legs_file(tmp_path, [("L", 0, 0, 0, 6.5e8, 0)])}
    if system == "two_body":
        extra["dsu_file"] = _dsu_file(tmp_path, [("D", 0, 0, 3.97e9, 0.05)])
    lumped, positioned = run_reference(base), run_reference(dataclasses.replace(base, **extra))
    a, b = summarize(lumped, "a"), summarize(positioned, "b")
    assert a["motion"] == b["motion"] and a["impact_count"] == b["impact_count"] > 0
    np.testing.assert_allclose(positioned.events["t"], lumped.events["t"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        positioned.events["peak_force"].dropna(), lumped.events["peak_force"].dropna(), rtol=1e-9
    )
    assert b["max_lmu_force"] == pytest.approx(a["max_lmu_force"], rel=1e-9)
    if system == "two_body":
        assert b["max_dsu_force"] == pytest.approx(a["max_dsu_force"], rel=1e-9)


def test_four_equal_legs_in_heave_share_the_lumped_lmu(tmp_path):
    """Four legs with a quarter of the stiffness each, heave only: they close and open
    together (simultaneous events) and each carries a quarter of the lumped force."""
    base = Scenario(system="one_body", wave_height=1.5, wave_period=13.0, n_periods=10)
    legs = [
        (f"L{i}", x, y, 0, 6.5e8 / 4, 0)
        for i, (x, y) in enumerate([(30, 30), (30, -30), (-30, 30), (-30, -30)])
    ]
    four = run_reference(dataclasses.replace(base, legs_file=_legs_file(tmp_path, legs)))
    lumped = run_reference(base)
    np.testing.assert_allclose(
        four.series["lmu_force"], lumped.series["lmu_force"], rtol=1e-9, atol=1e-3
    )
    for i in range(4):
        ev = four.events[four.events["leg"] == f"L{i}"]
        np.testing.assert_allclose(ev["t"], lumped.events["t"], atol=1e-9)
        np.testing.assert_allclose(
            ev["peak_force"].dropna(), lumped.events["peak_force"].dropna() / 4, rtol=1e-9
        )


# -- the radiation fit -----------------------------------------------------------------------
def test_matrix_fit_reports_every_pair_and_is_passive():
    """The shipped barge's 3 x 3 fit: every non-zero entry within 2 % (the automatic order's
    target), roll uncoupled from heave and pitch by the hull's symmetry, and
    K(jw) + K(jw)^H positive semi-definite on a dense grid."""
    db, fit = cached_matrix_fit("barge_3dof")
    rep = fit.report
    assert rep.stable and rep.passive and rep.worst < 0.02
    zero = {(p.influenced, p.radiating) for p in rep.pairs if p.zero}
    assert zero == {("Heave", "Roll"), ("Roll", "Heave"), ("Roll", "Pitch"), ("Pitch", "Roll")}
    w = np.linspace(1e-3, 20.0, 4000)
    k = fit.model.frequency_response(w)
    s = np.sqrt(np.abs(np.diagonal(fit.h, axis1=1, axis2=2)).max(axis=0))
    herm = (k + np.conj(np.swapaxes(k, 1, 2))) / np.outer(s, s)
    assert np.linalg.eigvalsh(herm).min() >= -1e-9


# -- RAOs ----------------------------------------------------------------------------------
def _free_scenario(heading, period, **kw):
    """The one-body barge with its legs' LMUs of zero stiffness: a free body."""
    return Scenario(
        system="one_body",
        dofs="heave_roll_pitch",
        wave_height=2.0,
        wave_period=period,
        wave_heading=heading,
        k_lmu=0.0,
        **kw,
    )


def _fitted_rao(system, omega):
    """The fitted model's response of (z, phi, theta) per unit wave amplitude at omega."""
    a = system.physical(0)
    exc = system.excitation
    n = system.n
    gen = system.generator(0)
    e = gen[:n, n : n + 2]  # the columns of the cos and sin forcing states of one component
    # forcing = e @ [cos, sin] = Re(e @ [1, -i] exp(i w t)) for amplitude a_k: unit amplitude
    phasor = (e[:, 0] - 1j * e[:, 1]) / exc.amplitude[0]
    x = np.linalg.solve(1j * omega * np.eye(n) - a, phasor)
    return x[:3]


def _database_rao(db, sc, omega, heading):
    """(-w^2 (M + A(w)) - i w (B(w) + B_visc) + K)^-1 X(w) on the database's frequencies
    (capytaine's exp(-i w t) convention), M the rigid assembly's mass matrix (the unit test
    of rigid.assembly checks it by hand)."""
    hull, _, _, _ = layout.hull(sc)
    whole = rigid.assembly(layout.bodies(sc))
    mass = whole.mass_matrix(DOF3)
    k = hull.buoyancy + whole.gravity_stiffness(DOF3, db.g)
    i = int(np.argmin(np.abs(db.omega - omega)))
    assert db.omega[i] == pytest.approx(omega)
    x = db.excitation_force[i, db.heading_index(heading)]
    lhs = (
        -(omega**2) * (mass + db.added_mass[i])
        - 1j * omega * (db.radiation_damping[i] + hull.viscous)
        + k
    )
    return np.linalg.solve(lhs, x)


# the database's frequencies nearest T = 6, 10, 14 and 20 s
RAO_OMEGAS = (1.02, 0.62, 0.47, 0.32)
HEADINGS = (180.0, 135.0, 90.0)


def test_time_domain_amplitudes_equal_the_fitted_response():
    """A free run's steady heave, roll and pitch amplitudes (Fourier coefficients over whole
    periods after 60 periods of transient) equal the fitted model's own frequency response
    within 0.5 %, at T = 10 s and the three headings (the exact solver has no step error;
    the transient's decay, exp(-zeta w 60 T), is what is left)."""
    for heading in HEADINGS:
        sc = dataclasses.replace(
            _free_scenario(heading, 2 * np.pi / 0.62), n_periods=8, transient_periods=60
        )
        rec = run_reference(sc)
        system, _, _ = build_system(sc)
        rao = _fitted_rao(system, 0.62)
        t = rec.series.index.to_numpy()[:-1]
        for j, name in enumerate(("z", "phi", "theta")):
            y = rec.series[name].to_numpy()[:-1]
            measured = 2 * np.mean(y * np.exp(-1j * 0.62 * t))
            expected = abs(rao[j]) * sc.wave_height / 2
            floor = 1e-3 * max(abs(_fitted_rao(system, 0.62)[j]) for _ in [0]) * sc.wave_height / 2
            if expected > floor:
                assert abs(measured) == pytest.approx(expected, rel=5e-3), (heading, name)


def test_fitted_raos_equal_the_database_raos():
    """The fitted model's RAOs against the frequency-domain ones of the database (its
    A(w), B(w), X(w), the same mass, restoring and viscous roll damping): within 2 %, 5 %
    within +-5 % of the roll or pitch natural period; an RAO below 1 % of its largest over
    the headings is compared absolutely against that 1 %. T = 6, 10, 14, 20 s (the
    database's nearest frequencies), headings 180, 135 and 90 deg."""
    db, _ = cached_matrix_fit("barge_3dof")
    derived = layout.hull(_free_scenario(180.0, 10.0))[3]
    natural = [derived["roll_natural_period"], derived["pitch_natural_period"]]
    for omega in RAO_OMEGAS:
        fitted, data = {}, {}
        for heading in HEADINGS:
            sc = _free_scenario(heading, 2 * np.pi / omega)
            system, _, _ = build_system(sc)
            # the regular wave's phase convention rotates every DOF alike: compare magnitudes
            fitted[heading] = np.abs(_fitted_rao(system, omega))
            data[heading] = np.abs(_database_rao(db, sc, omega, heading))
        largest = np.max([data[h] for h in HEADINGS], axis=0)
        period = 2 * np.pi / omega
        steep = any(abs(period / tn - 1) <= 0.05 for tn in natural)
        for heading in HEADINGS:
            for j in range(3):
                f, d = fitted[heading][j], data[heading][j]
                if d < 0.01 * largest[j]:
                    assert abs(f - d) < 0.01 * largest[j], (omega, heading, j)
                else:
                    assert f == pytest.approx(d, rel=0.05 if steep else 0.02), (omega, heading, j)


def test_fitted_raos_equal_direct_solves_between_frequencies():
    """Between the database's frequencies: the fitted model's RAOs (the time-domain model's
    steady response, the test above) against the frequency-domain RAOs of direct capytaine
    solves there (A, B and X at the exact frequency: tests/fixtures/offgrid_excitation.json,
    the six of its frequencies half-way between the database's below the radiation fit's
    cut-off, 1.3 rad/s: T = 5.7 to 14 s; above it the fitted model is not meant to follow
    A and B), with the bounds of the test above (2 %, 5 % within 5 % of a natural period,
    1 % of the largest over the headings where an RAO is small)."""
    import json
    from pathlib import Path

    fixture = json.loads(
        (Path(__file__).resolve().parents[1] / "fixtures" / "offgrid_excitation.json").read_text()
    )
    derived = layout.hull(_free_scenario(180.0, 10.0))[3]
    natural = [derived["roll_natural_period"], derived["pitch_natural_period"]]
    headings = fixture["headings"]
    cutoff = cached_matrix_fit("barge_3dof")[0].recommended_cutoff
    for omega, solved in zip(fixture["omega"], fixture["solutions"], strict=True):
        if omega > cutoff:
            continue
        x = np.array(solved["excitation_re"]) + 1j * np.array(solved["excitation_im"])
        added, damping = np.array(solved["added_mass"]), np.array(solved["radiation_damping"])
        fitted, direct = {}, {}
        for h, heading in enumerate(headings):
            sc = _free_scenario(heading, 2 * np.pi / omega)
            system, _, _ = build_system(sc)
            fitted[heading] = np.abs(_fitted_rao(system, omega))
            hull, _, _, _ = layout.hull(sc)
            whole = rigid.assembly(layout.bodies(sc))
            k = hull.buoyancy + whole.gravity_stiffness(DOF3, 9.81)
            lhs = (
                -(omega**2) * (whole.mass_matrix(DOF3) + added)
                - 1j * omega * (damping + hull.viscous)
                + k
            )
            direct[heading] = np.abs(np.linalg.solve(lhs, x[h]))
        largest = np.max([direct[h] for h in headings], axis=0)
        steep = any(abs(2 * np.pi / omega / tn - 1) <= 0.05 for tn in natural)
        for heading in headings:
            for j in range(3):
                f, d = fitted[heading][j], direct[heading][j]
                if d < 0.01 * largest[j]:
                    assert abs(f - d) < 0.01 * largest[j], (omega, heading, j)
                else:
                    assert f == pytest.approx(d, rel=0.05 if steep else 0.02), (omega, heading, j)


# -- free decay ----------------------------------------------------------------------------
def test_roll_free_decay_period_equals_the_hydrostatic_one():
    """From phi = 0.02 rad in calm water, the roll zero-crossing period equals
    2 pi / w_n with K44 = w_n^2 (I44 + A44(w_n)) within 1 %, the hull's potential damping
    alone (zeta = 0.028 here; it lengthens the period by 1/sqrt(1 - zeta^2) and the memory
    of the radiation force by some more: 0.26 % in all). With the default viscous damping
    on top (zeta = 0.078 in all) the decay's period is 1.2 % longer than the undamped one,
    so the viscous part is off here."""
    sc = dataclasses.replace(_free_scenario(180.0, 10.0), roll_damping_ratio=0.0)
    hull, db, _, derived = layout.hull(sc)
    bodies = list(layout.bodies(sc))
    legs = [rigid.Leg("far", 0.0, 0.0, 100.0, 0.0, 0.0)]
    calm = WaveExcitation([], [], [], np.zeros((0, 3)))
    system = rigid.one_body(hull, bodies, legs, calm, g=db.g)
    x0 = np.zeros(system.n)
    x0[system.names.index("phi")] = 0.02
    h = 0.05
    traj = system.simulate(x0, 120.0, h)
    phi = traj.x[:, system.names.index("phi")]
    down = np.flatnonzero((phi[:-1] > 0) & (phi[1:] <= 0))
    crossings = traj.t[down] + h * phi[down] / (phi[down] - phi[down + 1])
    period = np.mean(np.diff(crossings))
    assert len(crossings) >= 5
    assert period == pytest.approx(derived["roll_natural_period"], rel=0.01)


# -- the exact solver against DOP853 ---------------------------------------------------------
def _dop853(system, x0, t_end):
    """DOP853 (rtol 1e-12) on each contact set, restarted at every gap's zero: events
    ``(t, leg)`` and the dense solutions of the segments."""
    n, exc, k = system.n, system.excitation, system.excitation.n_states

    def rhs(t, x, mask):
        gen = system.generator(mask)
        wt = exc.omega * t + exc.phase
        forcing = np.empty(k)
        forcing[0:-1:2], forcing[1:-1:2], forcing[-1] = np.cos(wt), np.sin(wt), 1.0
        return gen[:n, :n] @ x + gen[:n, n:] @ forcing

    rows, offsets = system.gap_rows[:, :n], system.gap_rows[:, -1]
    gaps = []
    for i in range(system.n_contacts):

        def g(t, x, mask, i=i):
            return rows[i] @ x + offsets[i]

        g.terminal = True
        gaps.append(g)
    t, x, mask = 0.0, np.asarray(x0, float), system.mode_of(np.r_[x0, exc.states(0.0)])
    events, segments = [], []
    while t < t_end - 1e-12:
        sol = solve_ivp(
            rhs,
            (t, t_end),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            events=gaps,
            args=(mask,),
            dense_output=True,
        )
        fired = [i for i, te in enumerate(sol.t_events) if len(te)]
        if sol.status == 1 and fired:
            i = min(fired, key=lambda i: sol.t_events[i][0])
            t_new, x_new = sol.t_events[i][0], sol.y_events[i][0]
            segments.append((t, t_new, sol.sol, mask))
            events.append((t_new, i))
            mask ^= 1 << i
            step = solve_ivp(
                rhs,
                (t_new, t_new + 1e-7),
                x_new,
                method="DOP853",
                rtol=1e-12,
                atol=1e-14,
                args=(mask,),
            )
            segments.append((t_new, t_new + 1e-7, None, mask))
            t, x = step.t[-1], step.y[:, -1]
        else:
            segments.append((t, sol.t[-1], sol.sol, mask))
            t, x = sol.t[-1], sol.y[:, -1]
    return events, segments


def test_four_legs_against_dop853():
    """Four LMUs, a quartering regular wave (135 deg, H = 1.5 m, T = 10 s), 200 s: every
    leg's impact instants within 1e-6 s of DOP853's and every closure's peak force within
    1e-6 of the peak of DOP853's dense output (refined by a parabola on a fine grid)."""
    sc = Scenario(
        system="one_body",
        dofs="heave_roll_pitch",
        wave_height=1.5,
        wave_period=10.0,
        wave_heading=135.0,
    )
    system, period, _ = build_system(sc)
    x0 = np.zeros(system.n)
    x0[0] = 0.05  # clear of the LMUs
    t_end = 200.0
    traj = system.simulate(x0, t_end, period / 64)
    events, segments = _dop853(system, x0, t_end)
    assert len(events) == len(traj.events) >= 40
    assert [e.contact for e in traj.events] == [i for _, i in events]
    t_exact = np.array([e.t for e in traj.events])
    assert np.max(np.abs(t_exact - np.array([t for t, _ in events]))) < 1e-6
    lay = system.layout
    rows, offsets = zip(*(lay.leg_rows(system.n, i) for i in range(4)), strict=True)
    peaks = contact_peaks(system, traj, rows, offsets, t_end)
    n_checked = 0
    for k, e in enumerate(traj.events):
        if e.direction < 0:
            continue
        end = next(
            (f.t for f in traj.events[k + 1 :] if f.contact == e.contact and f.direction < 0), t_end
        )
        best = -np.inf
        for t0, t1, sol, mask in segments:
            if sol is None or t1 <= e.t or t0 >= end or not mask >> e.contact & 1:
                continue
            tt = np.linspace(max(t0, e.t), min(t1, end), 801)
            f = rows[e.contact][0] @ sol(tt) + offsets[e.contact][0]
            j = int(np.argmax(f))
            if 0 < j < len(f) - 1:
                c = np.polyfit(tt[j - 1 : j + 2] - tt[j], f[j - 1 : j + 2], 2)
                best = max(best, c[2] - c[1] ** 2 / (4 * c[0]) if c[0] < 0 else f[j])
            else:
                best = max(best, f[j])
        assert peaks[k, 0] == pytest.approx(best, rel=1e-6)
        n_checked += 1
    assert n_checked >= 20


# -- symmetry --------------------------------------------------------------------------------
def test_head_seas_load_port_and_starboard_alike_and_beam_seas_do_not():
    """A layout symmetric about the centreline: in head seas (180 deg) port and starboard
    legs carry the same peaks to 1e-9 relative; in beam seas (90 deg) they differ."""
    peaks = {}
    for heading in (180.0, 90.0):
        sc = Scenario(
            system="one_body",
            dofs="heave_roll_pitch",
            wave_height=1.5,
            wave_period=10.0,
            wave_heading=heading,
            n_periods=10,
            transient_periods=30,
        )
        s = summarize(run_reference(sc), "sym")
        peaks[heading] = {leg["name"]: leg["max_force"] for leg in s["lmu"]}
    head, beam = peaks[180.0], peaks[90.0]
    assert head["A1"] > 0 and head["B1"] > 0
    assert head["A1"] == pytest.approx(head["A2"], rel=1e-9)
    assert head["B1"] == pytest.approx(head["B2"], rel=1e-9)
    assert abs(beam["A1"] / beam["A2"] - 1) > 0.02


# -- bad input ---------------------------------------------------------------------------------
def test_bad_layouts_are_named_by_row_and_column(tmp_path, capsys):
    """A leg outside the deck, fewer than 3 DSUs, a heading the database lacks, a negative
    gap, a malformed legs file: one line each, naming row, column, file and value; exit 1."""
    from orchestrator.cli import main

    outside = _legs_file(tmp_path, [("A", 0, 50, 0, 1e8, 0)], "outside.csv")
    negative = _legs_file(tmp_path, [("A", 0, 10, -0.1, 1e8, 0)], "negative.csv")
    (tmp_path / "malformed.csv").write_text("name,x,y,gap,k_lmu\nA,0,0,0,1e8\n")
    two = _dsu_file(tmp_path, [("D1", 0, 0, 1e9, 0.05), ("D2", 10, 0, 1e9, 0.05)], "two.csv")
    rows = [
        "scenario_id,system,dofs,wave_height,wave_period,wave_heading,legs_file,dsu_file",
        "outside,one_body,heave_roll_pitch,1.5,10,180,outside.csv,",
        "negative,one_body,heave_roll_pitch,1.5,10,180,negative.csv,",
        "malformed,one_body,heave_roll_pitch,1.5,10,180,malformed.csv,",
        "two_dsus,two_body,heave_roll_pitch,1.5,10,180,,two.csv",
        "heading,one_body,heave_roll_pitch,1.5,10,100,,",
        "good,two_body,heave_roll_pitch,1.5,10,135,,",
    ]
    csv = tmp_path / "s.csv"
    csv.write_text("\n".join(rows) + "\n")
    assert main(["batch", str(csv), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "5 problems" in err
    lines = err.splitlines()

    def line(sid):
        return next(x for x in lines if f"scenario_id={sid})" in x)

    assert "column 'legs_file'" in line("outside") and "outside the deck's plan" in line("outside")
    assert "x=0, y=50 m" in line("outside") and str(outside) in line("outside")
    assert "row 2, column 'gap': -0.1 must be >= 0" in line("negative") and negative in line(
        "negative"
    )
    assert "missing column(s) b_lmu" in line("malformed")
    assert "column 'dsu_file'" in line("two_dsus") and "at least 3 DSUs" in line("two_dsus")
    assert two in line("two_dsus")
    assert "column 'wave_heading'" in line(
        "heading"
    ) and "90, 105, 120, 135, 150, 165, 180" in line("heading")
    assert not any("scenario_id=good" in x for x in lines)
    assert "Traceback" not in err


def test_batch_draws_each_legs_peak_over_the_sweep(tmp_path):
    """A positioned batch over the heading writes the per-run legs figures and the per-leg
    peaks over the heading."""
    from orchestrator.study.batch import run_batch

    csv = tmp_path / "h.csv"
    csv.write_text(
        "scenario_id,system,dofs,wave_height,wave_period,wave_heading,n_periods\n"
        "a,two_body,heave_roll_pitch,1.5,10,180,4\nb,two_body,heave_roll_pitch,1.5,10,90,4\n"
    )
    summary = run_batch(csv, tmp_path / "out", plot=True, progress=False)
    # head seas: the bow legs, equal to round-off (either may be named); beam seas: B1
    assert summary["max_lmu_leg"].iloc[0] in ("A1", "A2") and summary["max_lmu_leg"].iloc[1] == "B1"
    from orchestrator.study.batch import plot_batch

    written = plot_batch(tmp_path / "out")
    peaks = tmp_path / "out" / "leg_peaks_wave_heading.png"
    assert peaks in written and peaks.read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "out" / "figures" / "a_legs.png").stat().st_size > 10_000


def test_a_run_does_not_depend_on_the_callers_blas_threads():
    """A heave-roll-pitch run in an irregular sea (600 s, 200 components) gives the same
    records bit for bit whatever BLAS thread count its caller set: run_scenario pins one
    thread, as the command line and the batch workers do. Without the pin, one and two
    threads differ by 4.9e-4 in the records (the threads' order of summation, amplified by
    near-grazing contacts)."""
    from threadpoolctl import threadpool_limits

    from orchestrator.scenario.run import run_scenario

    sc = Scenario(
        system="one_body",
        dofs="heave_roll_pitch",
        sea="jonswap",
        hs=1.5,
        tp=12.0,
        wave_heading=135.0,
        n_components=200,
        duration=600.0,
        transient=100.0,
        seed=1,
        scenario_id="s",
    )
    records = []
    for threads in (1, 2):
        with threadpool_limits(limits=threads, user_api="blas"):
            records.append(run_scenario(sc)[0].series.to_numpy())
    np.testing.assert_array_equal(records[0], records[1])
