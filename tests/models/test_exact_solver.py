"""The exact piecewise-linear solver against closed forms and an independent integrator."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floatover_fmu.models import systems
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.reference import build_system, run_reference


def test_undamped_andreaus_conserves_energy():
    """b1 = b2 = 0, F = 0: the energy x'^2/2 + k1 x^2/2 + k2 (x - delta)_+^2/2 is a constant of
    motion. The solver propagates each mode exactly (round-off ~1e-15 a step) and lands on
    each contact to 1e-9 s, where the energy is continuous, so the drift over 1000 contacts
    stays at round-off; 1e-9 relative is the issue's bound."""
    p = systems.Andreaus(b1=0.0, b2=0.0)
    system = systems.andreaus(p, WaveExcitation.harmonic_force(0.0, 1.0))
    traj = system.simulate([2.0, 0.0], 1700.0, 0.05)
    assert len(traj.events) >= 1000
    x, v = traj.x[:, 0], traj.x[:, 1]
    energy = (
        0.5 * p.mass * v**2 + 0.5 * p.k1 * x**2 + 0.5 * p.k2 * np.clip(x - p.delta, 0, None) ** 2
    )
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-9
    # every event lies on the obstacle to within the time tolerance times the velocity
    assert max(abs(e.state[0] - p.delta) / abs(e.state[1]) for e in traj.events) < 1e-9


def test_free_oscillation_closed_form():
    """Without contact the damped, forced oscillator has a closed-form solution; the exact
    solver matches it to round-off at a step of a third of the natural period."""
    m, k, c, f, w = 2.0, 8.0, 0.4, 1.5, 1.3
    p = systems.Andreaus(mass=m, k1=k, b1=c, k2=0.0, b2=0.0, delta=1e9)
    traj = systems.andreaus(p, WaveExcitation.harmonic_force(f, w)).simulate([0.3, -0.2], 60.0, 0.7)
    # particular solution X sin(wt - phi) plus the homogeneous part fitted to x0, v0
    zeta, wn = c / (2 * np.sqrt(k * m)), np.sqrt(k / m)
    wd = wn * np.sqrt(1 - zeta**2)
    amp = f / np.hypot(k - m * w**2, c * w)
    phi = np.arctan2(c * w, k - m * w**2)
    xp0, vp0 = -amp * np.sin(phi), amp * w * np.cos(phi)
    a0, b0 = 0.3 - xp0, (-0.2 - vp0 + zeta * wn * (0.3 - xp0)) / wd
    t = traj.t
    x = amp * np.sin(w * t - phi) + np.exp(-zeta * wn * t) * (
        a0 * np.cos(wd * t) + b0 * np.sin(wd * t)
    )
    np.testing.assert_allclose(traj.x[:, 0], x, atol=1e-12)


def _rhs_factory(system):
    """The right-hand side of each mode with the wave force from the excitation's own
    cos/sin (not the solver's forcing states)."""
    n, exc = system.n, system.excitation
    a = [system.physical(m) for m in (0, 1)]
    forcing = [g[:n, n:-1] for g in system.generators]
    const = [g[:n, -1] for g in system.generators]
    row, offset = system.gap_row[:n], system.gap_row[-1]

    def rhs(t, x, contact):
        m = 1 if contact else 0
        wt = exc.omega * t + exc.phase
        harmonic = np.empty(2 * exc.n_components)
        harmonic[0::2], harmonic[1::2] = np.cos(wt), np.sin(wt)
        return a[m] @ x + forcing[m] @ harmonic + const[m]

    def gap(t, x, contact=None):
        return row @ x + offset

    return rhs, gap


def solve_ivp_reference(system, x0, t_end):
    """An independent integrator: DOP853 at rtol 1e-12 with terminal events at g = 0."""
    rhs, gap = _rhs_factory(system)
    gap.terminal = True
    t, x, contact, events = 0.0, np.asarray(x0, float), gap(0.0, x0) < 0, []
    while t < t_end:
        sol = solve_ivp(
            rhs, (t, t_end), x, method="DOP853", rtol=1e-12, atol=1e-14, events=gap, args=(contact,)
        )
        t, x = sol.t[-1], sol.y[:, -1]
        if sol.status == 1:
            t, x = sol.t_events[0][0], sol.y_events[0][0]
            events.append((t, x.copy()))
            contact = not contact
            # step off the switching surface in the new mode
            sol2 = solve_ivp(
                rhs, (t, t + 1e-7), x, method="DOP853", rtol=1e-12, atol=1e-14, args=(contact,)
            )
            t, x = sol2.t[-1], sol2.y[:, -1]
    return events


def test_one_body_against_solve_ivp():
    """One-body barge, T = 13 s, h = 1.5 m (Table 1): the exact solver and DOP853 at rtol 1e-12
    agree on every impact instant to 1e-6 s and on the peak LMU force of each contact to 1e-6
    relative over ten periods (the issue's acceptance)."""
    system, period, _ = build_system(
        {"system": "one_body", "wave_period": 13.0, "wave_height": 1.5}
    )
    x0 = np.zeros(system.n)
    x0[0] = 0.05  # start clear of the LMU (at z = 0 = -gap both would start on the surface)
    t_end = 10 * period
    traj = system.simulate(x0, t_end, period / 64)
    ref = solve_ivp_reference(system, x0, t_end)
    assert len(ref) == len(traj.events) >= 15
    t_exact = np.array([e.t for e in traj.events])
    t_ref = np.array([e[0] for e in ref])
    assert np.max(np.abs(t_exact - t_ref)) < 1e-6
    # peak LMU force in each contact, from a fine resampling of both solutions
    k_lmu = 6.5e8
    peaks_exact, peaks_ref = [], []
    rhs, _ = _rhs_factory(system)
    for (ta, xa), (tb, _) in zip(ref[0::2], ref[1::2], strict=False):
        fine = np.linspace(ta, tb, 400)
        sol = solve_ivp(
            rhs, (ta, tb), xa, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=fine, args=(True,)
        )
        peaks_ref.append(k_lmu * np.max(-sol.y[0]))
        sub = system.simulate(traj.events[len(peaks_exact) * 2].state, tb, (tb - ta) / 399, t0=ta)
        peaks_exact.append(k_lmu * np.max(-sub.x[:, 0]))
    np.testing.assert_allclose(peaks_exact, peaks_ref, rtol=1e-6)


@pytest.mark.parametrize("kind", ["one_body", "two_body"])
def test_homogeneity_in_wave_height(kind):
    """gap = 0 and linear contact laws: the system is positively homogeneous, so doubling the
    wave height from rest doubles every displacement and force and leaves every impact
    instant unchanged (Fig. 12). Exact to round-off: 1e-9 relative."""
    runs = [
        run_reference(
            {
                "system": kind,
                "wave_period": 22.0,
                "wave_height": hw,
                "n_periods": 5,
                "transient_periods": 0,
            }
        )
        for hw in (1.0, 2.5)
    ]
    a, b = runs
    assert len(a.events) == len(b.events) > 0
    np.testing.assert_allclose(b.events["t"], a.events["t"], rtol=0, atol=1e-9 * 22)
    np.testing.assert_allclose(
        b.events["v"], 2.5 * a.events["v"], rtol=1e-9, atol=1e-9 * abs(b.events["v"]).max()
    )
    for col in ("z_impact", "lmu_force"):
        scale = np.abs(b.series[col]).max()
        np.testing.assert_allclose(b.series[col], 2.5 * a.series[col], rtol=0, atol=1e-9 * scale)


def test_contact_peaks_do_not_depend_on_the_grid():
    """Peak mating force and penetration come from each contact's exact solution, so a
    recording grid of T/64 and of T/1024 give the same values to round-off (1e-9), while the
    largest grid sample of T/64 falls short of the peak."""
    row = {
        "system": "one_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": 3,
        "transient_periods": 50,
    }
    coarse, fine = (run_reference(row, steps_per_period=n) for n in (64, 1024))
    for col in ("peak_force", "peak_penetration"):
        a, b = coarse.events[col].dropna(), fine.events[col].dropna()
        np.testing.assert_allclose(a.to_numpy(), b.to_numpy(), rtol=1e-9)
    assert coarse.series["lmu_force"].max() < coarse.events["peak_force"].max() * (1 - 1e-4)
    # and the peak force is K_LMU times the peak penetration (b_lmu = 0)
    np.testing.assert_allclose(
        coarse.events["peak_force"].dropna(),
        6.5e8 * coarse.events["peak_penetration"].dropna(),
        rtol=1e-12,
    )


@pytest.mark.parametrize("system_name", ["one_body", "two_body"])
def test_vectorised_peaks_equal_the_per_contact_maximum(system_name):
    """``maxima`` (every contact in one array operation) gives what ``maximum`` (one call per
    contact) gives: the same samples and Newton steps, so equal to round-off (1e-12 relative;
    only the summation order of the modal sums differs)."""
    row = {
        "system": system_name,
        "wave_period": 13.0,
        "wave_height": 1.5,
        "n_periods": 20,
        "transient_periods": 20,
    }
    system, period, _ = build_system(row)
    traj = system.simulate(np.zeros(system.n), 40 * period, period / 64)
    rows = np.zeros((2, system.n))
    rows[0, 0], rows[1, 1] = -1.0, 1.0  # depth below 0 and heave velocity: two functions
    starts = [i for i, e in enumerate(traj.events[:-1]) if e.direction > 0]
    assert len(starts) > 20
    ends = [traj.events[i + 1].t for i in starts]
    got = system.maxima(
        np.array([traj.events[i].state for i in starts]),
        np.array([traj.events[i].t for i in starts]),
        np.array([t - traj.events[i].t for t, i in zip(ends, starts, strict=True)]),
        1,
        rows,
        chunk=7,  # several chunks, one of them partial
    )
    for k, i in enumerate(starts):
        e = traj.events[i]
        for r in range(2):
            want = system.maximum(e.state, e.t, ends[k] - e.t, 1, rows[r])[0]
            assert got[k, r] == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_a_decimated_record_is_the_same_solution(monkeypatch):
    """Keeping every d-th grid point changes the record, not the integration: the states are
    bit for bit the full record's every d-th, and the events are the same. A run whose
    record does not fit in memory is decimated by a factor that keeps the quarter-period
    sections on the grid, and says so."""
    row = {"system": "one_body", "wave_period": 13.0, "wave_height": 1.5, "n_periods": 8}
    system, period, _ = build_system(row)
    h = period / 64
    full = system.simulate(np.zeros(system.n), 8 * period, h, record_from=2 * period)
    part = system.simulate(
        np.zeros(system.n), 8 * period, h, record_from=2 * period, record_every=4
    )
    np.testing.assert_array_equal(part.x, full.x[::4])
    np.testing.assert_array_equal(part.t, full.t[::4])
    np.testing.assert_array_equal(part.mode, full.mode[::4])
    assert [e.t for e in part.events] == [e.t for e in full.events]

    from floatover_fmu import recording

    whole = run_reference(row)
    need = len(whole.series) * (system.n + 8) * 8 * 3
    monkeypatch.setattr(recording, "available_memory", lambda: int(need / 0.25 / 3))
    with pytest.warns(UserWarning, match="keeps every 4th of the 64 steps per period"):
        small = run_reference(row)
    assert len(small.series) == (len(whole.series) - 1) // 4 + 1
    np.testing.assert_array_equal(small.series["z"], whole.series["z"].to_numpy()[::4])
    np.testing.assert_array_equal(small.events["peak_force"], whole.events["peak_force"])
    # four points per period that do not fit either: refused before the run, with the figure
    monkeypatch.setattr(recording, "available_memory", lambda: int(need / 64))
    with pytest.raises(recording.RecordingTooLarge, match=r"n_periods=.*4 per period.*more than"):
        run_reference(row)


@pytest.mark.parametrize(
    "dofs, system", [("six_dof", "one_body"), ("heave_roll_pitch", "two_body")]
)
def test_a_mode_of_many_components_built_from_its_blocks_equals_the_whole_exponential(dofs, system):
    """A contact mode of a 200-component sea built from its generator's blocks (the physical
    states' exponential and eigendecomposition, the waves' known eigenpairs and the
    particular solutions of each) against the exponential and eigendecomposition of the
    whole augmented generator: the transitions over h/4 .. h within 1e-14 of their largest
    entry (measured 5e-16), the modal form propagating a state within 1e-12 of the
    exponential's (both about 1e-13), for the free mode and two contact sets."""
    from scipy.linalg import expm

    from floatover_fmu.models import multicontact
    from floatover_fmu.models.reference import build_system
    from floatover_fmu.models.scenario import Scenario

    sc = Scenario(
        system=system, dofs=dofs, sea="jonswap", hs=1.5, tp=10.0, wave_heading=135.0,
        duration=40.0, transient=0.0, n_components=200, seed=1,
    )  # fmt: skip
    built, _, _ = build_system(sc)
    h = 10.0 / 256
    forcing = built.excitation.n_states
    x0 = np.random.default_rng(1).normal(size=built.gap_rows.shape[1])
    x0[-1] = 1.0
    for mask in (0, 1, 3):
        m = built.generator(mask)
        assert multicontact._structured(m, forcing, h) is not None
        whole = multicontact._ContactMode(m, built.gap_rows, h, mask)
        blocks = multicontact._ContactMode(m, built.gap_rows, h, mask, forcing=forcing)
        assert blocks.modal
        for a, b in zip(whole._powers, blocks._powers, strict=True):
            assert np.abs(a - b).max() < 1e-14 * np.abs(a).max()
        np.testing.assert_allclose(
            blocks.step, whole.step, rtol=0, atol=1e-14 * np.abs(whole.step).max()
        )
        exact = expm(m * 0.7 * h) @ x0
        assert np.abs(blocks.propagate(x0, 0.7 * h) - exact).max() < 1e-12 * np.abs(exact).max()
