"""The barge in six degrees of freedom (docs/six_dof.md): the database against the
heave-roll-pitch one, the mass matrix's reduction to heave, roll and pitch, the linear
response against the frequency-domain solve, the exact solver with LMUs, cone stops and
fenders against DOP853 on the contact laws written out here, the port-starboard mirror,
and bad input."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floatover_fmu.hydro.multidof import read_multidof
from floatover_fmu.models import layout, rigid
from floatover_fmu.models.piecewise import contact_peaks
from floatover_fmu.models.reference import build_system, run_reference
from floatover_fmu.models.scenario import Scenario

SIX = rigid.DOF_SETS["six_dof"]
DOF3 = rigid.DOF_SETS["heave_roll_pitch"]


def _six(**kw):
    row = {"system": "one_body", "dofs": "six_dof", "wave_height": 1.5, "wave_period": 10.0}
    return Scenario(**{**row, **kw})


# -- the database -------------------------------------------------------------------------
def test_the_six_dof_database_holds_the_three_dof_one():
    """barge_6dof and barge_3dof are solved on the same mesh and frequencies: the heave,
    roll and pitch block of A, B and the excitation at 90 to 180 deg agree to 1e-10 of
    their largest entry (the BEM's linear solve of the same panels, in another order)."""
    six = read_multidof("barge_6dof", dofs=SIX)
    hrp = read_multidof("barge_3dof")
    np.testing.assert_array_equal(six.omega, hrp.omega)
    for name in ("added_mass", "radiation_damping"):
        a, b = getattr(six, name)[:, :3, :3], getattr(hrp, name)
        assert np.abs(a - b).max() < 1e-10 * np.abs(b).max(), name
    at = [int(np.flatnonzero(np.isclose(six.headings, h))[0]) for h in hrp.headings]
    a, b = six.excitation_force[:, at, :3], hrp.excitation_force
    assert np.abs(a - b).max() < 1e-10 * np.abs(b).max()
    np.testing.assert_allclose(six.headings, np.arange(0.0, 181.0, 15.0), rtol=0, atol=1e-9)
    # the hull is port-starboard symmetric: no coupling between the symmetric DOFs (heave,
    # pitch, surge) and the antisymmetric ones (roll, sway, yaw), no antisymmetric force in
    # head or following seas (1e-12 of the largest: round-off of the panel sums)
    sym, anti = [0, 2, 3], [1, 4, 5]
    for name in ("added_mass", "radiation_damping"):
        m = getattr(six, name)
        assert np.abs(m[:, sym][:, :, anti]).max() < 1e-12 * np.abs(m).max(), name
    x = six.excitation_force
    for h in (0.0, 180.0):
        i = int(np.flatnonzero(np.isclose(six.headings, h))[0])
        assert np.abs(x[:, i][:, anti]).max() < 1e-12 * np.abs(x).max()
    assert six.symmetric_y and six.waterline.shape[1] == 2


def test_headings_beyond_180_are_the_mirror_images():
    """A heading beta in 180 to 360 deg reads 360 - beta with sway, roll and yaw negated; a
    heading the database does not hold names the nearest two."""
    db = read_multidof("barge_6dof", dofs=SIX)
    i, signs = db.heading_source(225.0)
    assert db.headings[i] == pytest.approx(135.0)
    assert signs.tolist() == [1.0, -1.0, 1.0, 1.0, -1.0, -1.0]  # H R P Su Sw Y
    np.testing.assert_array_equal(db.excitation_at(225.0), db.excitation_force[:, i, :] * signs)
    j, signs = db.heading_source(-45.0)  # -45 = 315 deg: the mirror of 45
    assert db.headings[j] == pytest.approx(45.0) and signs[4] == -1.0
    with pytest.raises(Exception, match=r"the nearest: 90 and 105 deg"):
        db.heading_source(100.0)
    with pytest.raises(Exception, match=r"the nearest: 255 and 270 deg"):
        db.heading_source(260.0)


def test_the_six_dof_fit_is_refitted_in_the_band_and_stays_passive():
    """No order of the kernel's fit up to 40 meets the 2 % target on the 36 entries (its
    best 5.6 %); the model refitted in the band does better (3.1 %), keeps the entries the
    hull's symmetry zeroes at zero (1e-10 of the largest: measured 9e-14) and is passive
    on a dense grid to 1e-8 of each DOF's scale (the feedthrough is set on the fit's own
    grid; between its points the eigenvalue dipped 1.2e-9 below 0). The three-DOF fit
    meets the target by the kernel alone and is not refitted."""
    from floatover_fmu.hydro.cache import cached_matrix_fit

    _, fit = cached_matrix_fit("barge_6dof", dofs=SIX)
    rep = fit.report
    kernel = [r.worst for r in fit.table if not r.refit_in_band and r.stable]
    assert rep.refit_in_band and rep.stable and rep.passive
    assert min(kernel) >= 0.02 and rep.worst < min(kernel)
    w = np.linspace(1e-3, 20.0, 4000)
    s = np.sqrt(np.abs(np.diagonal(fit.h, axis1=1, axis2=2)).max(axis=0))
    k = fit.model.frequency_response(w) / np.outer(s, s)
    zero = np.array([p.zero for p in rep.pairs]).reshape(6, 6)
    assert zero.any() and np.abs(k[:, zero]).max() < 1e-10 * np.abs(k).max()
    herm = k + np.conj(np.swapaxes(k, 1, 2))
    assert np.linalg.eigvalsh(herm).min() >= -1e-8
    three = cached_matrix_fit("barge_3dof")[1]
    assert not three.report.refit_in_band and three.report.worst < 0.02


# -- mass --------------------------------------------------------------------------------------
def test_the_six_dof_mass_matrix_reduces_to_the_three_dof_one():
    """With surge and sway free (eliminated: the Schur complement of their block) and yaw
    held, the assembly's 6x6 rigid-body matrix is the heave-roll-pitch mass matrix to 1e-12
    of its largest entry."""
    blocks = [
        rigid.MassBody(3e7, (2.0, 1.0, -3.0), 12.0, 40.0, r_yaw=41.0),
        rigid.MassBody(2e7, (-5.0, -0.5, 25.0), 20.0, 25.0, r_yaw=30.0),
    ]
    whole = rigid.assembly(blocks)
    full = whole.mass_matrix(SIX)
    keep, free = [0, 1, 2], [3, 4]
    schur = full[np.ix_(keep, keep)] - full[np.ix_(keep, free)] @ np.linalg.solve(
        full[np.ix_(free, free)], full[np.ix_(free, keep)]
    )
    expected = whole.mass_matrix(DOF3)
    assert np.abs(schur - expected).max() < 1e-12 * np.abs(expected).max()
    # symmetric, positive definite, and the yaw inertia by the parallel-axis theorem
    np.testing.assert_allclose(full, full.T, rtol=0, atol=1e-9 * np.abs(full).max())
    assert np.linalg.eigvalsh(full).min() > 0
    cog = np.asarray(whole.cog)
    i_zz = sum(
        b.mass * (b.r_yaw**2 + (b.cog[0] - cog[0]) ** 2 + (b.cog[1] - cog[1]) ** 2) for b in blocks
    )
    assert whole.mass * whole.yaw_radius**2 == pytest.approx(i_zz, rel=1e-12)


# -- the linear response -------------------------------------------------------------------
def _free(heading, omega):
    """The one-body barge on its moorings, nothing else: LMUs and cones of zero stiffness
    (their rows stay, with no force) and the fenders far away."""
    return _six(wave_period=2 * np.pi / omega, wave_heading=heading, k_lmu=0.0, gap=50.0)


def _fitted_rao(system, omega):
    """The assembled model's response of its six DOFs per unit wave amplitude at omega."""
    a, n, exc = system.physical(0), system.n, system.excitation
    e = system.generator(0)[:n, n : n + 2]  # the cos and sin forcing states' columns
    phasor = (e[:, 0] - 1j * e[:, 1]) / exc.amplitude[0]
    return np.linalg.solve(1j * omega * np.eye(n) - a, phasor)[:6]


def _database_rao(sc, omega, heading):
    """(-w^2 (M + A(w)) - i w (B(w) + B_visc) + K + K_moor)^-1 X(w) at a database frequency
    (capytaine's exp(-i w t)), the heading mirrored by hand for beta > 180 deg."""
    hull, db, _, _ = layout.hull(sc)
    whole = rigid.assembly(layout.bodies(sc))
    k = (
        hull.buoyancy
        + whole.gravity_stiffness(SIX, db.g)
        + rigid.mooring_terms(layout.moorings(sc), SIX)[0]
    )
    i = int(np.argmin(np.abs(db.omega - omega)))
    assert db.omega[i] == pytest.approx(omega)
    if heading > 180:
        j = int(np.flatnonzero(np.isclose(db.headings, 360 - heading))[0])
        x = db.excitation_force[i, j] * np.array([1, -1, 1, 1, -1, -1])
    else:
        x = db.excitation_force[i, int(np.flatnonzero(np.isclose(db.headings, heading))[0])]
    lhs = (
        -(omega**2) * (whole.mass_matrix(SIX) + db.added_mass[i])
        - 1j * omega * (db.radiation_damping[i] + hull.viscous)
        + k
    )
    return np.linalg.solve(lhs, x)


def test_the_linear_response_equals_the_frequency_domain_solve():
    """The free moored barge's RAOs from the assembled state-space model against the
    direct frequency-domain solve on the database (its A, B and X at that frequency):
    within 2 %, or within 1 % of the DOF's largest over the headings at that frequency
    where the RAO is below 1 % of it; headings 0, 135 and 270 deg (a mirrored one) at the
    database's frequencies nearest T = 6, 10 and 20 s. The 2 % is the radiation fit's
    target (``AUTO_ORDER_TOLERANCE``): the kernel fitted at every order up to 40 misses
    it (5.6 %, roll in beam seas at 1.02 rad/s 3.4 % off), the model refitted in the band
    meets it (docs/six_dof.md)."""
    report = layout.hull(_free(0.0, 0.62))[2].report
    assert report.refit_in_band and report.passive and report.stable
    for omega in (1.02, 0.62, 0.32):
        fitted, data = {}, {}
        for heading in (0.0, 135.0, 270.0):
            sc = _free(heading, omega)
            system, _, _ = build_system(sc)
            fitted[heading] = np.abs(_fitted_rao(system, omega))
            data[heading] = np.abs(_database_rao(sc, omega, heading))
        largest = np.max(list(data.values()), axis=0)
        for heading, d in data.items():
            f = fitted[heading]
            for j in range(6):
                if d[j] < 0.01 * largest[j]:
                    assert abs(f[j] - d[j]) < 0.01 * largest[j], (omega, heading, SIX[j])
                else:
                    assert f[j] == pytest.approx(d[j], rel=0.02), (omega, heading, SIX[j])


def test_the_hull_is_damped_at_five_percent_of_each_moored_mode():
    """Surge, sway and yaw: B = 2 zeta omega_n (M + A(omega_n)) with omega_n the moored
    natural frequency, zeta 0.05; the natural periods as derived."""
    sc = _six()
    hull, db, _, derived = layout.hull(sc)
    whole = rigid.assembly(layout.bodies(sc))
    mass = whole.mass_matrix(SIX)
    k = rigid.mooring_terms(layout.moorings(sc), SIX)[0]
    for name in ("surge", "sway", "yaw"):
        i = SIX.index(name.capitalize())
        w = 2 * np.pi / derived[f"{name}_natural_period"]
        a = np.interp(w, db.omega, db.added_mass[:, i, i])
        assert w**2 * (mass[i, i] + a) == pytest.approx(k[i, i], rel=1e-9)
        assert hull.viscous[i, i] == pytest.approx(2 * 0.05 * w * (mass[i, i] + a), rel=1e-9)


# -- contacts: the exact solver against DOP853 -------------------------------------------
def _contact_laws(lay):
    """The generalised contact force on the body at physical state x, from each element's
    law written out: an LMU ``-k g - b g'`` while g < 0; a cone side the receptacle's
    clearance ``c + s max(h, 0) - d u`` (h the leg's vertical gap), ``-k`` times it while
    negative, along its gradient; a fender ``-k g - b g'`` while g < 0."""
    dofs, n = lay.dofs, len(lay.dofs)
    legs = lay.legs
    j_leg = np.array([rigid.point_row(dofs, leg.x, leg.y) for leg in legs])
    gap_leg = np.array([leg.gap for leg in legs])
    k_leg, b_leg = np.array([leg.k_lmu for leg in legs]), np.array([leg.b_lmu for leg in legs])
    sleeves = [s for s in lay.stops if not s.funnel]  # a sleeve and its funnel: one law
    names = [leg.name for leg in legs]
    of = np.array([names.index(s.leg) for s in sleeves])
    across = np.array(
        [-s.direction * rigid.point_rows(dofs, s.x, s.y, s.z)[s.axis] for s in sleeves]
    )
    clearance = np.array([s.clearance for s in sleeves])
    slope, k_stop = np.array([s.slope for s in sleeves]), np.array([s.k for s in sleeves])
    fenders = lay.fenders
    j_f = np.array([-f.side * rigid.point_rows(dofs, f.x, f.y, f.z)[1] for f in fenders])
    gap_f = np.array([f.gap for f in fenders])
    k_f, b_f = np.array([f.k_fender for f in fenders]), np.array([f.b_fender for f in fenders])

    def forces(x):
        q, qd = x[:n], x[n : 2 * n]
        g, rate = j_leg @ q + gap_leg, j_leg @ qd
        on = g < 0
        f = -j_leg[on].T @ (k_leg[on] * g[on] + b_leg[on] * rate[on])
        h = g[of]
        gs = clearance + slope * np.maximum(h, 0.0) + across @ q
        grad = across + (slope * (h > 0))[:, None] * j_leg[of]
        on = gs < 0
        f -= grad[on].T @ (k_stop[on] * gs[on])
        g, rate = j_f @ q + gap_f, j_f @ qd
        on = g < 0
        return f - j_f[on].T @ (k_f[on] * g[on] + b_f[on] * rate[on])

    return forces


def _horizontal_laws(lay):
    """Each leg's horizontal LMU force along x and y (``lmu_force_x_<leg>``, ...) at the
    states x (n, samples), from the cone law written out: each side's receptacle
    clearance ``c + s max(h, 0) - d u``, ``d k`` times it while negative."""
    dofs, n = lay.dofs, len(lay.dofs)
    legs = {leg.name: leg for leg in lay.legs}
    sleeves = [s for s in lay.stops if not s.funnel]

    def forces(x):
        q = x[:n]
        out = {}
        for s in sleeves:
            leg = legs[s.leg]
            h = rigid.point_row(dofs, leg.x, leg.y) @ q + leg.gap
            u = rigid.point_rows(dofs, s.x, s.y, s.z)[s.axis] @ q
            g = s.clearance + s.slope * np.maximum(h, 0.0) - s.direction * u
            key = f"lmu_force_{'xy'[s.axis]}_{s.leg}"
            out[key] = out.get(key, 0.0) + np.where(g < 0, s.direction * s.k * g, 0.0)
        return out

    return forces


def _dop853(system, x0, t_end):
    """DOP853 (rtol 1e-12) on the free mode plus :func:`_contact_forces`, restarted at every
    gap's zero: the events ``(t, contact)`` and each segment's dense solution."""
    n, exc, k = system.n, system.excitation, system.excitation.n_states
    free = system.generator(0)
    into = system.force_input
    contact_forces = _contact_laws(system.layout)

    def rhs(t, x):
        wt = exc.omega * t + exc.phase
        forcing = np.empty(k)
        forcing[0:-1:2], forcing[1:-1:2], forcing[-1] = np.cos(wt), np.sin(wt), 1.0
        return free[:n, :n] @ x + free[:n, n:] @ forcing + into @ contact_forces(x)

    rows, offsets = system.gap_rows[:, :n], system.gap_rows[:, -1]
    gaps = []
    for i in range(system.n_contacts):

        def g(t, x, i=i):
            return rows[i] @ x + offsets[i]

        g.terminal = True
        gaps.append(g)
    t, x = 0.0, np.asarray(x0, float)
    events, segments = [], []
    while t < t_end - 1e-12:
        sol = solve_ivp(
            rhs, (t, t_end), x, method="DOP853", rtol=1e-12, atol=1e-14, events=gaps,
            dense_output=True,
        )  # fmt: skip
        fired = [i for i, te in enumerate(sol.t_events) if len(te)]
        if sol.status == 1 and fired:
            i = min(fired, key=lambda i: sol.t_events[i][0])
            t_new = sol.t_events[i][0]
            segments.append((t, t_new, sol.sol))
            # the gaps that cross with it (cones at the same height and y: the same row)
            at = rows @ sol.y_events[i][0] + offsets
            events += [(t_new, c) for c in np.flatnonzero(np.abs(at) <= 1e-12 + abs(at[i]))]
            # off the gap's zero (1e-7 s on) before the events are watched again
            step = solve_ivp(
                rhs, (t_new, t_new + 1e-7), sol.y_events[i][0], method="DOP853", rtol=1e-12,
                atol=1e-14, dense_output=True,
            )  # fmt: skip
            segments.append((t_new, t_new + 1e-7, step.sol))
            t, x = step.t[-1], step.y[:, -1]
        else:
            segments.append((t, sol.t[-1], sol.sol))
            t, x = sol.t[-1], sol.y[:, -1]
    return events, segments


def _fenders_file(tmp_path, gap):
    rows = ["name,x,y,z,gap,k_fender,b_fender"]
    rows += [f"{n},{x},{y},0,{gap},5e6,2e5" for n, x, y in (
        ("FA1", 30, 22.62), ("FA2", 30, -22.62), ("FB1", -30, 24.01), ("FB2", -30, -24.01),
    )]  # fmt: skip
    path = tmp_path / "fenders.csv"
    path.write_text("\n".join(rows) + "\n")
    return str(path)


@pytest.mark.parametrize("heading", [180.0, 135.0])
def test_lmus_cones_and_fenders_against_dop853(tmp_path, heading):
    """One body in six DOFs with four LMUs, their cones (sleeve and funnel) and four damped
    fenders 0.1 m off, a regular wave (H = 1.5 m, T = 10 s), 20 s (about 150 events at
    135 deg; the two integrations differ by 1e-10 s at the first events, and a contact
    sequence this busy amplifies that, to 1e-6 s by 40 s): the same events in the
    same order, their instants within 1e-6 s of DOP853's; each LMU's and fender's closure
    peak force within 1e-6 of DOP853's dense maximum (a parabola through the fine grid's
    top three points); each leg's largest horizontal LMU force along x and along y (the
    exact maxima over its cone sides' closures, a sleeve that engages as its leg closes
    included) within 1e-6 of DOP853's; the recorded horizontal LMU and fender forces
    equal DOP853's states run through the laws, to 1e-6 of their largest."""
    sc = _six(wave_heading=heading, fenders_file=_fenders_file(tmp_path, 0.1))
    system, period, _ = build_system(sc)
    lay = system.layout
    x0 = np.zeros(system.n)
    x0[0], x0[system.names.index("sway_rate")] = 0.05, 0.1  # drifting to port
    t_end = 20.0
    traj = system.simulate(x0, t_end, period / 64)
    events, segments = _dop853(system, x0, t_end)
    assert [e.contact for e in traj.events] == [i for _, i in events]
    assert np.max(np.abs(np.array([e.t for e in traj.events]) - [t for t, _ in events])) < 1e-6
    names = [c.name for c in lay.contacts]
    kinds = {type(lay.contacts[e.contact]).__name__ for e in traj.events}
    assert kinds == {"Leg", "ConeStop", "Fender"}
    pairs = [
        lay.leg_rows(system.n, i) if i < len(lay.legs) else lay.contact_rows(system.n, i)
        for i in range(len(names))
    ]
    rows, offsets = zip(*pairs, strict=True)
    peaks = contact_peaks(system, traj, rows, offsets, t_end)
    checked = 0
    for k, e in enumerate(traj.events):
        c = lay.contacts[e.contact]
        if e.direction < 0 or isinstance(c, rigid.ConeStop):
            continue
        end = next(
            (f.t for f in traj.events[k + 1 :] if f.contact == e.contact and f.direction < 0), t_end
        )
        best = -np.inf
        for t0, t1, sol in segments:
            if t1 <= e.t or t0 >= end:
                continue
            tt = np.linspace(max(t0, e.t), min(t1, end), 801)
            f = rows[e.contact][0] @ sol(tt) + offsets[e.contact][0]
            j = int(np.argmax(f))
            if 0 < j < len(f) - 1:
                p = np.polyfit(tt[j - 1 : j + 2] - tt[j], f[j - 1 : j + 2], 2)
                best = max(best, p[2] - p[1] ** 2 / (4 * p[0]) if p[0] < 0 else f[j])
            else:
                best = max(best, f[j])
        assert peaks[k, 0] == pytest.approx(best, rel=1e-6), c.name
        checked += 1
    assert checked >= 10
    # each leg's horizontal peak along x and y (its cone sides' closures, a sleeve that
    # engages as its leg closes included) against DOP853's state through the cone law
    series, _, meta = layout.record(system, traj, t_end)
    horizontal = _horizontal_laws(lay)
    dop = {}
    for t0, t1, sol in segments:
        tt = np.linspace(t0, t1, 801)
        for key, f in horizontal(sol(tt)).items():
            f = np.abs(f)
            j = int(np.argmax(f))
            best = f[j]
            if 0 < j < len(f) - 1 and f[j - 1] > 0 and f[j + 1] > 0:
                p = np.polyfit(tt[j - 1 : j + 2] - tt[j], f[j - 1 : j + 2], 2)
                best = max(best, p[2] - p[1] ** 2 / (4 * p[0]) if p[0] < 0 else best)
            dop[key] = max(dop.get(key, 0.0), best)
    closed = {key for key, value in dop.items() if value > 0}
    assert closed and closed == set(meta["peaks"]), heading
    for key in closed:
        assert meta["peaks"][key] == pytest.approx(dop[key], rel=1e-6), key
    # the recorded series against DOP853's state through the laws, on the record's grid
    t = series.index.to_numpy()
    dense = np.empty((len(t), system.n))
    for t0, t1, sol in segments:
        inside = (t >= t0) & (t <= t1)
        if inside.any():
            dense[inside] = sol(t[inside]).T
    lay_series = layout._horizontal_series(lay, dense, traj.mode.astype(np.int64))
    for name, values in lay_series.items():
        scale = max(np.abs(values).max(), 1.0)
        assert np.abs(series[name].to_numpy() - values).max() < 1e-6 * scale, name


def test_the_cones_conserve_energy():
    """No wave, no damping, no radiation memory: the barge dropped 0.3 m onto its LMUs and
    0.2 m off the cones' axes swings for 120 s with the cones closing and opening; its
    energy (kinetic plus every spring's, the cones' as ``k g^2 / 2`` of their clearance)
    stays what it was to 1e-6 (the cones' force is continuous where a leg closes: a
    stiffness switched on at a deflection would add or take energy there)."""
    sc = _six(
        wave_height=0.0,
        b_lmu=0.0,
        roll_damping_ratio=0.0,
        surge_damping_ratio=0.0,
        sway_damping_ratio=0.0,
        yaw_damping_ratio=0.0,
    )
    hull, db, _, _ = layout.hull(sc)
    bodies = list(layout.bodies(sc))
    whole = rigid.assembly(bodies)
    k_moor, f_moor = rigid.mooring_terms(layout.moorings(sc), SIX)
    # the restoring made symmetric (its roll-yaw and pitch-yaw terms vanish only with the
    # centre of gravity over the centre of buoyancy): a potential
    total = hull.buoyancy + whole.gravity_stiffness(SIX, db.g) + k_moor
    stiffness = (total + total.T) / 2
    a_inf = (hull.added_mass_inf + hull.added_mass_inf.T) / 2  # the BEM gives it symmetric to 6e-5
    still = rigid.Hull(
        hull.dofs,
        a_inf,
        hull.buoyancy - (total - total.T) / 2,
        type(hull.radiation)(
            np.zeros((1, 1)), np.zeros((1, 6)), np.zeros((6, 1)), np.zeros((6, 6))
        ),
        np.zeros((6, 6)),
    )
    from floatover_fmu.models.excitation import WaveExcitation

    system = rigid.one_body(
        still, bodies, layout.legs(sc), WaveExcitation([], [], [], np.zeros((0, 6))), g=db.g,
        moorings=layout.moorings(sc), fenders=layout.fenders(sc),
    )  # fmt: skip
    lay = system.layout
    n = 6
    x0 = np.zeros(system.n)
    x0[0], x0[SIX.index("Surge")], x0[SIX.index("Sway")] = 0.3, 0.2, -0.2
    traj = system.simulate(x0, 120.0, 0.05)
    assert sum(isinstance(lay.contacts[e.contact], rigid.ConeStop) for e in traj.events) >= 10
    mass = whole.mass_matrix(SIX) + a_inf

    def energy(x):
        q, v = x[:n], x[n : 2 * n]
        e = 0.5 * v @ mass @ v + 0.5 * q @ stiffness @ q - f_moor @ q
        for leg in lay.legs:
            g = rigid.point_row(SIX, leg.x, leg.y) @ q + leg.gap
            e += 0.5 * leg.k_lmu * min(g, 0.0) ** 2
        heights = {leg.name: rigid.point_row(SIX, leg.x, leg.y) @ q + leg.gap for leg in lay.legs}
        for s in lay.stops:
            if not s.funnel:
                u = rigid.point_rows(SIX, s.x, s.y, s.z)[s.axis] @ q
                g = s.clearance + s.slope * max(heights[s.leg], 0.0) - s.direction * u
                e += 0.5 * s.k * min(g, 0.0) ** 2
        for f in lay.fenders:
            g = f.gap - f.side * rigid.point_rows(SIX, f.x, f.y, f.z)[1] @ q
            e += 0.5 * f.k_fender * min(g, 0.0) ** 2
        return e

    e = np.array([energy(x) for x in traj.x])
    assert np.abs(e - e[0]).max() < 1e-6 * e[0]


# -- the mirror ------------------------------------------------------------------------------
def test_a_mirrored_heading_mirrors_the_run():
    """135 and 225 deg on the port-starboard symmetric barge and layout, from rest, 20 s
    (47 events): sway, roll and yaw change sign, surge, heave and pitch do not, to 1e-9 of
    each DOF's largest; the legs that close (their mirrors in the other run) trade their
    peaks to 1e-9 relative. The events are located to 1e-12 s here (measured: 5e-12 and 3e-12); at the default 1e-9 s
    the location error, which this contact sequence amplifies (e-fold in about 4 s), makes
    the two runs differ by 1e-9 within 15 s."""
    out = {}
    for heading in (135.0, 225.0):
        system, period, _ = build_system(_six(wave_heading=heading))
        traj = system.simulate(np.zeros(system.n), 20.0, period / 64, time_tol=1e-12)
        out[heading] = layout.record(system, traj, 20.0)[:2]
    (a, ea), (b, eb) = out[135.0], out[225.0]
    for name, sign in (
        ("z", 1), ("phi", -1), ("theta", 1), ("surge", 1), ("sway", -1), ("psi", -1),
    ):  # fmt: skip
        scale = np.abs(a[name]).max()
        assert scale > 0
        assert np.abs(a[name] - sign * b[name]).max() < 1e-9 * scale, name
    assert len(ea) == len(eb) >= 40
    mirror = {"A1": "A2", "A2": "A1", "B1": "B2", "B2": "B1"}
    closed_a = set(ea[ea.kind == "penetration"].leg)
    assert {mirror[leg] for leg in closed_a} == set(eb[eb.kind == "penetration"].leg)
    assert len(closed_a) >= 2
    for leg in closed_a:
        pa = ea[(ea.leg == leg) & (ea.kind == "penetration")].peak_force.max()
        pb = eb[(eb.leg == mirror[leg]) & (eb.kind == "penetration")].peak_force.max()
        assert pa == pytest.approx(pb, rel=1e-9), leg


def test_a_six_dof_record_has_units_everywhere():
    """The record as written to runs/ID.nc: every variable has its unit and a long name."""
    rec = run_reference(_six(system="two_body", n_periods=2, transient_periods=0))
    ds = rec.to_dataset(rec.meta["scenario"])
    assert {"surge", "psi_rate_deck", "lmu_force_x_A1", "fender_force_FA1"} <= set(ds.variables)
    assert {"mooring_tension_M1"} <= set(ds.variables)
    unnamed = [v for v in ds.variables if ds[v].attrs.get("long_name") in (None, v)]
    assert not unnamed
    assert ds["fender_force_FA1"].attrs["units"] == "N" and ds["psi"].attrs["units"] == "rad"


# -- bad input ---------------------------------------------------------------------------------
def test_bad_six_dof_inputs_are_one_line_each(tmp_path, capsys):
    """A fender with a negative gap, a fender off the hull, a mooring line of zero length,
    moorings that leave sway free, a fenders file for heave-roll-pitch, a heading between
    the database's and a mating operation in six DOFs: one line each naming row and column
    (and the file); exit 1."""
    from orchestrator.cli import main

    (tmp_path / "negative.csv").write_text(
        "name,x,y,z,gap,k_fender,b_fender\nF1,30,22.62,0,-0.5,5e6,0\n"
    )
    (tmp_path / "outside.csv").write_text(
        "name,x,y,z,gap,k_fender,b_fender\nF1,30,40,0,0.5,5e6,0\n"
    )
    (tmp_path / "zero.csv").write_text(
        "name,x,y,z,azimuth,k,pretension,length\nM1,95,20,0,45,5e5,1e6,0\n"
    )
    (tmp_path / "surge_only.csv").write_text(
        "name,x,y,z,azimuth,k,pretension,length\nM1,95,0,0,0,5e5,0,500\nM2,-95,0,0,180,5e5,0,500\n"
    )
    rows = [
        "scenario_id,system,dofs,wave_height,wave_period,wave_heading,fenders_file,mooring_file"
        ",operation",
        "negative,one_body,six_dof,1.5,10,135,negative.csv,,",
        "outside,one_body,six_dof,1.5,10,135,outside.csv,,",
        "zero,one_body,six_dof,1.5,10,135,,zero.csv,",
        "surge_only,one_body,six_dof,1.5,10,135,,surge_only.csv,",
        "hrp,one_body,heave_roll_pitch,1.5,10,135,negative.csv,,",
        "heading,one_body,six_dof,1.5,10,200,,,",
        "mating,two_body,six_dof,1.5,10,180,,,mating",
        "good,one_body,six_dof,1.5,10,225,,,",
    ]
    csv = tmp_path / "s.csv"
    csv.write_text("\n".join(rows) + "\n")
    assert main(["batch", str(csv), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()

    def line(sid):
        found = [x for x in lines if f"scenario_id={sid})" in x]
        assert len(found) == 1, (sid, err)
        return found[0]

    assert "row 2, column 'gap': -0.5 must be >= 0" in line("negative")
    assert "negative.csv" in line("negative")
    assert "column 'fenders_file'" in line("outside") and "outside the hull" in line("outside")
    assert "row 2, column 'length': 0 must be > 0" in line("zero") and "zero.csv" in line("zero")
    assert "column 'mooring_file'" in line("surge_only")
    assert "no restoring in sway, yaw" in line("surge_only")
    assert "column 'fenders_file'" in line("hrp") and "dofs=six_dof only" in line("hrp")
    assert "column 'wave_heading'" in line("heading") and "195 and 210 deg" in line("heading")
    assert "column 'dofs': six_dof; the mating operation" in line("mating")
    assert not any("scenario_id=good" in x for x in lines)


def test_a_mirrored_heading_mirrors_an_irregular_sea():
    """The same JONSWAP realisation (seed 3, 20 components, Hs 1.5 m, Tp 10 s) at 45 and
    315 deg, from rest: heave and surge equal, sway and roll opposite, to 1e-8 of each
    DOF's largest over the first 20 s (the difference starts at 1e-14 and grows as in
    the regular sea: 8e-10 at 20 s, 5e-8 at 40 s)."""
    recs = {}
    for heading in (45.0, 315.0):
        sc = _six(
            sea="jonswap", hs=1.5, tp=10.0, duration=100.0, transient=0.0,
            wave_heading=heading, seed=3, n_components=20, wave_height=None, wave_period=None,
        )  # fmt: skip
        recs[heading] = run_reference(sc)
    a, b = recs[45.0].series.loc[:20.0], recs[315.0].series.loc[:20.0]
    for name, sign in (("z", 1), ("surge", 1), ("sway", -1), ("phi", -1), ("psi", -1)):
        scale = np.abs(a[name]).max()
        assert scale > 0
        assert np.abs(a[name] - sign * b[name]).max() < 1e-8 * scale, name


def test_a_batch_lists_every_element_of_every_run(tmp_path):
    """``elements.csv``: one row per scenario and element (4 LMUs and 4 fenders of a
    one-body run, and 6 DSUs more for a two-body one), equal to each run's record; the
    largest fender force and horizontal LMU force of ``summary.csv`` are their maxima."""
    import json

    import pandas as pd

    from orchestrator.cli import main

    csv = tmp_path / "six.csv"
    csv.write_text(
        "scenario_id,system,dofs,wave_height,wave_period,wave_heading,n_periods,"
        "transient_periods\na,one_body,six_dof,1.5,10,90,4,4\nb,two_body,six_dof,1.5,10,270,4,4\n"
    )
    out = tmp_path / "out"
    assert main(["batch", str(csv), "--out", str(out), "--jobs", "1"]) == 0
    table = pd.read_csv(out / "elements.csv")
    summary = pd.read_csv(out / "summary.csv").set_index("scenario_id")
    counts = table.groupby(["scenario_id", "element"]).size().to_dict()
    assert counts == {("a", "lmu"): 4, ("a", "fender"): 4, ("b", "lmu"): 4, ("b", "dsu"): 6,
                      ("b", "fender"): 4}  # fmt: skip
    for sid in ("a", "b"):
        record = json.loads((out / "runs" / f"{sid}.json").read_text())
        mine = table[table.scenario_id == sid].set_index(["element", "name"])
        for kind in ("lmu", "dsu", "fender"):
            for item in record.get(kind) or ():
                row = mine.loc[(kind, item["name"])]
                assert row["max_force"] == pytest.approx(item["max_force"], rel=1e-12)
                assert (row["x"], row["y"]) == (item["x"], item["y"])
        fenders = mine.loc["fender"]
        assert summary.loc[sid, "max_fender_force"] == pytest.approx(fenders.max_force.max())
        assert summary.loc[sid, "max_fender_name"] == fenders.max_force.idxmax()
        legs = mine.loc["lmu"]
        widest = max(legs.max_force_x.max(), legs.max_force_y.max())
        assert summary.loc[sid, "max_lmu_horizontal_force"] == pytest.approx(widest)


def test_the_recorded_cone_forces_follow_the_receptacle_with_a_leg_gap():
    """Legs 0.2 m above their LMUs: each recorded horizontal LMU force equals the cone law
    written out at the recorded states, ``direction k g`` with ``g = c + s max(h, 0) -
    direction u`` while negative (h the leg's vertical gap), to 1e-9 of its largest."""
    system, period, _ = build_system(_six(wave_heading=135.0, wave_height=3.0, gap=0.2))
    lay = system.layout
    traj = system.simulate(np.zeros(system.n), 60.0, period / 64)
    series = layout.record(system, traj, 60.0)[0]
    q = traj.x[:, :6]
    height = {leg.name: q @ rigid.point_row(SIX, leg.x, leg.y) + leg.gap for leg in lay.legs}
    expected = {name: np.zeros(len(q)) for name in series.columns if name[:11] == "lmu_force_x"}
    expected.update({n.replace("_x_", "_y_"): np.zeros(len(q)) for n in list(expected)})
    for s in lay.stops:
        if s.funnel:
            continue
        u = q @ rigid.point_rows(SIX, s.x, s.y, s.z)[s.axis]
        g = s.clearance + s.slope * np.maximum(height[s.leg], 0.0) - s.direction * u
        expected[f"lmu_force_{'xy'[s.axis]}_{s.leg}"] += s.direction * s.k * np.minimum(g, 0.0)
    engaged_above = 0
    for name, values in expected.items():
        scale = np.abs(values).max()
        assert scale > 0, name
        assert np.abs(series[name].to_numpy() - values).max() < 1e-9 * scale, name
        engaged_above += int(np.count_nonzero(values[height[name[-2:]] > 0]))
    assert engaged_above > 0  # the funnel acted above an LMU
