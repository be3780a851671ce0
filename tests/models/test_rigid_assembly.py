"""The one-body system's barge and deck are one rigid assembly (floatover_fmu.models.rigid.
assembly): its mass matrix against a kinetic-energy computation of point masses, and the
heave-roll-pitch fixture rows against an independent integration of the assembled
equations (scipy DOP853 restarted at every contact change)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floatover_fmu.models import layout, rigid
from floatover_fmu.models.scenario import Scenario
from orchestrator.scenario.results import summarize

DOF3 = rigid.DOF_SETS["heave_roll_pitch"]


def _points(body):
    """Six point masses with the body's mass, centre of gravity, radii of gyration and no
    product of inertia: m/4 at (+-a, 0, 0) and (0, +-b, 0) about the centre, m/4 shared by
    (0, 0, +-c), with a = sqrt(2) r_pitch, b = sqrt(2) r_roll and c = 0 (I_xx = m b^2 / 2,
    I_yy = m a^2 / 2)."""
    a, b = np.sqrt(2) * body.r_pitch, np.sqrt(2) * body.r_roll
    offsets = [(a, 0, 0), (-a, 0, 0), (0, b, 0), (0, -b, 0)]
    cog = np.asarray(body.cog, float)
    return [(body.mass / 4, cog + np.asarray(o, float)) for o in offsets]


def _kinetic_mass_matrix(bodies):
    """The mass matrix of rigidly joined point masses from their kinetic energy, in
    (heave of the origin's vertical, roll, pitch) with the common centre of gravity held
    still horizontally: a point p moves by (theta (z_p - z_G), -phi (z_p - z_G),
    z + y_p phi - x_p theta). A computation that shares nothing with rigid.assembly."""
    points = [p for b in bodies for p in _points(b)]
    total = sum(m for m, _ in points)
    z_g = sum(m * r[2] for m, r in points) / total
    mm = np.zeros((3, 3))
    for m, (x, y, z) in points:
        jac = np.array([[0.0, 0.0, z - z_g], [0.0, -(z - z_g), 0.0], [1.0, y, -x]])
        mm += m * jac.T @ jac
    return mm


def test_assembly_mass_matrix_equals_the_point_mass_kinetic_energy():
    """Two blocks off the centreline, off midships and at different heights: the assembly's
    mass matrix (parallel-axis terms included, the product of inertia from the plan offsets)
    equals the kinetic-energy one of point masses to 1e-12 of its largest entry (round-off
    of sums of products of order 1e3)."""
    blocks = [
        rigid.MassBody(3.0, (1.0, 2.0, -1.0), 0.5, 0.7),
        rigid.MassBody(5.0, (-2.0, 0.5, 3.0), 1.2, 0.3),
    ]
    whole = rigid.assembly(blocks)
    assert whole.mass == 8.0
    np.testing.assert_allclose(whole.cog, [(3 - 10) / 8, (6 + 2.5) / 8, (-3 + 15) / 8], rtol=1e-15)
    # by hand about the common centre of gravity (x_G, y_G, z_G) = (-0.875, 1.0625, 1.5)
    d1, d2 = np.array([1.875, 0.9375, -2.5]), np.array([-1.125, -0.5625, 1.5])
    i44 = 3 * (0.25 + d1[1] ** 2 + d1[2] ** 2) + 5 * (1.44 + d2[1] ** 2 + d2[2] ** 2)
    i55 = 3 * (0.49 + d1[0] ** 2 + d1[2] ** 2) + 5 * (0.09 + d2[0] ** 2 + d2[2] ** 2)
    assert whole.mass * whole.r_roll**2 == pytest.approx(i44, rel=1e-14)
    assert whole.mass * whole.r_pitch**2 == pytest.approx(i55, rel=1e-14)
    assert whole.product_xy == pytest.approx(3 * d1[0] * d1[1] + 5 * d2[0] * d2[1], rel=1e-14)
    want = _kinetic_mass_matrix(blocks)
    got = whole.mass_matrix(DOF3)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    # the sum of the parts' own matrices misses the heights' lever: 3 * 5 / 8 * 4^2 = 30
    parts = blocks[0].mass_matrix(DOF3) + blocks[1].mass_matrix(DOF3)
    assert got[1, 1] - parts[1, 1] == pytest.approx(30.0, rel=1e-12)
    assert got[2, 2] - parts[2, 2] == pytest.approx(30.0, rel=1e-12)
    assert rigid.assembly([blocks[0]]) is blocks[0]


def test_shipped_one_body_inertia_is_the_assembly_about_the_common_centre():
    """The shipped barge (4.59e7 kg at z = -2 m) and deck (2.02e7 kg at z = 25 m): the
    roll inertia about the common centre of gravity (z_G = 6.25 m) is 3.006e10 kg m^2, of
    which mu dz^2 = 1.023e10 is the lever between the two (mu the reduced mass)."""
    sc = Scenario(system="one_body", dofs="heave_roll_pitch", wave_height=1.5, wave_period=10.0)
    barge, deck = layout.bodies(sc)
    whole = rigid.assembly([barge, deck])
    mu = barge.mass * deck.mass / (barge.mass + deck.mass)
    lever = mu * (deck.cog[2] - barge.cog[2]) ** 2
    own = barge.mass * barge.r_roll**2 + deck.mass * deck.r_roll**2
    assert whole.cog[2] == pytest.approx((4.59e7 * -2 + 2.02e7 * 25) / 6.61e7, rel=1e-14)
    assert whole.mass * whole.r_roll**2 == pytest.approx(own + lever, rel=1e-14)
    assert whole.mass * whole.r_roll**2 == pytest.approx(3.006e10, rel=1e-3)
    assert lever == pytest.approx(1.023e10, rel=1e-3)


# -- the fixture's one-body rows against DOP853 ----------------------------------------------
def _independent_rhs(sc):
    """The one-body heave-roll-pitch equations assembled here from their parts: the mass
    matrix of the point masses' kinetic energy, the database's A(inf) and buoyancy, gravity
    ``-g sum m_i z_i`` on roll and pitch, the fitted radiation model, the viscous roll
    damping, the wave force and one LMU per leg, eq. (11) at the leg."""
    hull, db, _, _ = layout.hull(sc)
    barge, deck = layout.bodies(sc)
    exc, _ = layout.excitation(sc, db, DOF3, 2 * np.pi / sc.period)
    legs = layout.legs(sc)
    rad = hull.radiation
    mass = _kinetic_mass_matrix([barge, deck]) + hull.added_mass_inf
    inv = np.linalg.inv(mass)
    stiffness = hull.buoyancy.copy()
    weight_moment = -db.g * (barge.mass * barge.cog[2] + deck.mass * deck.cog[2])
    stiffness[1, 1] += weight_moment
    stiffness[2, 2] += weight_moment
    damping = rad.D + hull.viscous
    coef = np.array([exc.coefficients(d) for d in range(3)])
    rows = np.array([[1.0, leg.y, -leg.x] for leg in legs])
    k = np.array([leg.k_lmu for leg in legs])
    b = np.array([leg.b_lmu for leg in legs])
    gap = np.array([leg.gap for leg in legs])

    def rhs(t, x, closed):
        q, qd, xi = x[:3], x[3:6], x[6:]
        w, wd = rows @ q, rows @ qd
        f = np.where(closed, -k * (w + gap) - b * wd, 0.0)
        force = coef @ exc.states(t) + rows.T @ f - stiffness @ q - damping @ qd - rad.C @ xi
        return np.concatenate([qd, inv @ force, rad.A @ xi + rad.B @ qd])

    return rhs, rows, gap, k, b, 6 + rad.order


def _dop853_peaks(sc, t_start, t_end):
    """Per leg, the impacts after ``t_start`` and the largest force of the closures that
    start after it, by DOP853 (rtol 1e-12) from rest, restarted at every gap's zero."""
    rhs, rows, gap, k, b, n = _independent_rhs(sc)
    legs = len(gap)
    events = []
    for i in range(legs):

        def g(t, x, closed, i=i):
            return rows[i] @ x[:3] + gap[i]

        g.terminal = True
        events.append(g)
    count, peak = np.zeros(legs, int), np.zeros(legs)
    opened_at = np.full(legs, np.nan)  # the start of each leg's current closure

    def closure_peak(sol, t0, t1, i):
        tt = np.linspace(t0, t1, 401)
        y = sol(tt)
        f = -k[i] * (rows[i] @ y[:3] + gap[i]) - b[i] * (rows[i] @ y[3:6])
        j = int(np.argmax(f))
        if 0 < j < len(f) - 1:
            c = np.polyfit(tt[j - 1 : j + 2] - tt[j], f[j - 1 : j + 2], 2)
            if c[0] < 0:
                return c[2] - c[1] ** 2 / (4 * c[0])
        return f[j]

    def step_off(t, x, closed, before):
        """1e-7 s past a crossing in the new mode, then each leg's mode from its gap's sign
        (the run starts at rest on every leg's switching surface)."""
        y = solve_ivp(
            rhs, (t, t + 1e-7), x, method="DOP853", rtol=1e-12, atol=1e-14, args=(closed,)
        ).y[:, -1]
        now = rows @ y[:3] + gap < 0
        for i in np.flatnonzero(now & ~before):
            opened_at[i] = t
            count[i] += t >= t_start
        return t + 1e-7, y, now

    t, x, closed = step_off(0.0, np.zeros(n), np.zeros(legs, bool), np.zeros(legs, bool))
    while t < t_end - 1e-12:
        sol = solve_ivp(
            rhs,
            (t, t_end),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            events=events,
            args=(closed.copy(),),
            dense_output=True,
        )
        fired = [i for i, te in enumerate(sol.t_events) if len(te)]
        t_new = min((sol.t_events[i][0] for i in fired), default=sol.t[-1])
        for i in np.flatnonzero(closed):
            if opened_at[i] >= t_start:
                peak[i] = max(peak[i], closure_peak(sol.sol, t, t_new, i))
        if sol.status != 1 or not fired:
            break
        i = min(fired, key=lambda i: sol.t_events[i][0])
        new = closed.copy()
        new[i] = not new[i]
        t, x, closed = step_off(t_new, sol.sol(t_new), new, closed)
    return count, peak


@pytest.mark.parametrize("heading", [135.0, pytest.param(120.0, marks=pytest.mark.slow)])
def test_one_body_rows_equal_an_independent_integration(heading):
    """The fixture rows one_h135 (P2-I8) and one_h120 (P2-I11) (H = 1.5 m, T = 10 s, 40
    periods of transient and 20 analysed; the periodic ones of the quartering headings, since
    a non-periodic row amplifies round-off): each leg's impact count and peak force over the
    analysed periods equal
    DOP853's on equations assembled independently (above) to 1e-6 relative: the exact
    solver's events are located to 1e-9 s and DOP853 runs at rtol 1e-12, so what is left is
    the peak's parabolic refinement on DOP853's dense output (~1e-8)."""
    sc = Scenario(
        system="one_body",
        dofs="heave_roll_pitch",
        wave_height=1.5,
        wave_period=10.0,
        wave_heading=heading,
        n_periods=20,
        transient_periods=40,
        scenario_id=f"one_h{heading:g}",
    )
    from floatover_fmu.models.reference import run_reference

    rec = run_reference(sc)
    s = summarize(rec, sc.scenario_id)
    t_start, t_end = float(rec.series.index[0]), float(rec.series.index[-1])
    count, peak = _dop853_peaks(sc, t_start, t_end)
    for i, leg in enumerate(s["lmu"]):
        assert leg["impact_count"] == count[i] > 0, leg["name"]
        assert leg["max_force"] == pytest.approx(peak[i], rel=1e-6), leg["name"]
