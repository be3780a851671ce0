"""The mating operation (:mod:`floatover_fmu.models.mating`) against what it must equal.

* At rest the DSUs carry the deck's weight and the LMUs nothing, to round-off.
* In calm water, a jacking ramp with the LMUs out of reach moves the deck down with the
  jacks once the start-up transient has died out: the exact ramp response.
* A slow ramp's load share follows the quasi-static solution of docs/mating.md.
* A ramp stopped at a fixed gap in a regular wave, held 200 wave periods, is today's
  snapshot run (:func:`~floatover_fmu.models.rigid.two_body`) with the static loads added.
* An independent integration: the same equations written here from the laws, integrated
  by scipy's DOP853 with the contacts as events (restarted at each), and the ballast's
  mass varying continuously.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floatover_fmu.models import layout, mating, rigid
from floatover_fmu.models.defaults import TABLE1
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.rigid import Leg, MassBody, point_row
from floatover_fmu.models.scenario import Scenario

G = 9.81


def heave_model(lowering, *, gap=0.05, wave_height=0.0, period=10.0, b_lmu=0.0, k_lmu=None):
    """The paper's two-body system (one DSU, one LMU at the reference point) with
    unilateral DSUs, a lowering, and the LMU ``gap`` above the deck's cone."""
    sc = Scenario("two_body", wave_height=wave_height, wave_period=period, dofs="heave")
    hull, db, _, _ = layout.hull(sc)
    barge, deck = layout.bodies(sc)
    supports = layout.supports(sc)
    (leg,) = layout.legs(sc)
    leg = Leg(leg.name, leg.x, leg.y, gap, k_lmu or leg.k_lmu, b_lmu)
    if wave_height:
        exc, _ = layout.excitation(sc, db, hull.dofs, 2 * np.pi / period)
    else:
        exc = WaveExcitation.none()
    return mating.Mating(
        hull, MassBody(barge.mass), MassBody(deck.mass), supports, [leg], exc, lowering, g=db.g
    )


def hrp_model(lowering, *, gap=0.05, wave_height=0.0, period=10.0, heading=150.0):
    """The shipped heave-roll-pitch layout: six DSUs, four legs."""
    sc = Scenario(
        "two_body",
        wave_height=wave_height,
        wave_period=period,
        dofs="heave_roll_pitch",
        wave_heading=heading,
        gap=gap,
    )
    hull, db, _, _ = layout.hull(sc)
    barge, deck = layout.bodies(sc)
    if wave_height:
        exc, _ = layout.excitation(sc, db, hull.dofs, 2 * np.pi / period)
    else:
        exc = WaveExcitation([], [], [], np.zeros((0, 3)))
    return mating.Mating(
        hull, barge, deck, layout.supports(sc), layout.legs(sc), exc, lowering, g=db.g
    )


def forces(model, run):
    """Each contact's total force [N] on the record (legs, then DSUs)."""
    traj = run.trajectory
    g, rate = mating._gaps(model, traj.t, traj.x)
    k, b = model.stiffness_damping()
    closed = rigid.closed(g, rate)
    return np.where(closed, -k * g - b * rate, 0.0)


@pytest.mark.parametrize("build", [heave_model, hrp_model], ids=["heave", "heave_roll_pitch"])
def test_at_rest_the_dsus_carry_the_deck_and_the_lmus_nothing(build):
    model = build(mating.Lowering("jacking", 0.0))
    weight = model.deck.mass * model.g
    # the preloads carry the weight and its moments (a rigid deck on springs)
    j = np.array([point_row(model.hull.dofs, s.x, s.y) for s in model.supports])
    np.testing.assert_allclose(
        j.T @ model.preload,
        weight * point_row(model.hull.dofs, *model.deck.cog[:2]),
        rtol=1e-14,
        atol=1e-14 * weight,
    )
    run = mating.simulate(model, 200.0, 0.1)
    # round-off: the bodies stay within 1e-12 m (rad, m/s, rad/s) of the equilibrium they
    # start in (the radiation states, of other units, are left out)
    motion = [i for i, name in enumerate(model.names) if not name.startswith("xi")]
    assert np.abs(run.trajectory.x[:, motion]).max() < 1e-12
    f = forces(model, run)
    n_legs = len(model.legs)
    assert np.all(f[:, :n_legs] == 0.0)
    np.testing.assert_allclose(f[:, n_legs:].sum(axis=1), weight, rtol=1e-12)
    assert not run.trajectory.events


def test_a_jacking_ramp_in_calm_water_is_the_exact_ramp_response():
    """With the LMU out of reach, the exact response to the stroke ``s = r (t - t_s)`` is,
    once the start-up transient has died out, the particular solution: the deck goes
    down with the jacks (``z_D = -s``), the DSU's compression and the barge unchanged."""
    rate = 0.2 / 60  # 0.2 m/min
    model = heave_model(mating.Lowering("jacking", rate, start=10.0), gap=10.0)
    run = mating.simulate(model, 1210.0, 0.1)
    traj = run.trajectory
    late = traj.t >= 610.0  # 600 s after the start: the barge's heave transient decays
    z_deck = traj.x[late, model.names.index("z_deck")]
    stroke = rate * (traj.t[late] - 10.0)
    # 1e-6 of the stroke: the transient's remainder (about 1e-7 at 600 s) and round-off
    np.testing.assert_allclose(-z_deck, stroke, rtol=1e-6)
    np.testing.assert_allclose(traj.x[late, model.names.index("z")], 0.0, atol=1e-6 * stroke[0])


def quasi_static_share(model, stroke):
    """The LMU's share of the deck's weight at a jack stroke [m], quasi-static (heave, one
    DSU and one LMU in series with the barge's waterplane; docs/mating.md)."""
    (leg,) = model.legs
    (dsu,) = model.supports
    compliance = 1 / dsu.k_dsu + 1 / model.hull.buoyancy[0, 0] + 1 / leg.k_lmu
    weight = model.deck.mass * model.g
    return np.clip((stroke - leg.gap) / compliance / weight, 0.0, 1.0)


def test_a_slow_ramp_follows_the_quasi_static_load_share():
    rate = 0.01 / 60  # 1 cm/min: a transfer over about four hours
    model = heave_model(mating.Lowering("jacking", rate, start=0.0), gap=0.05, b_lmu=2e7)
    run = mating.simulate(model, 16000.0, 0.5)
    traj = run.trajectory
    f = forces(model, run)
    weight = model.deck.mass * model.g
    share = f[:, 0] / weight
    expected = quasi_static_share(model, rate * traj.t)
    transfer = (expected > 0.1) & (expected < 0.9)
    assert transfer.sum() > 1000
    # 1e-3: the dynamic part of a ramp this slow (the first contact's ringing, damped by
    # the LMU's damper, and the rate terms b r of the dampers)
    assert np.abs(share[transfer] - expected[transfer]).max() < 1e-3


def test_a_ramp_held_at_a_fixed_gap_is_the_snapshot_run_with_the_static_loads():
    """Jacks lower the deck 0.2 m in 60 s to 0.05 m above the LMU, then hold it for 210
    periods of a 2 m, 10 s wave: the deck strikes the LMU every period. Today's snapshot
    run of the same system at that gap (bilateral DSUs, dynamic forces) is the same
    periodic motion: the DSU never lifts off, and the static loads are the deck's weight
    on the DSU and nothing on the LMU."""
    period, gap, stroke = 10.0, 0.05, 0.2
    h = period / 64
    low = mating.Lowering("jacking", stroke / 60.0, start=0.0, duration=60.0)
    model = heave_model(low, gap=gap + stroke, wave_height=2.0, period=period)
    run = mating.simulate(model, 2160.0, h)
    f = forces(model, run)
    (leg,) = model.legs
    held = Leg(leg.name, leg.x, leg.y, gap, leg.k_lmu, leg.b_lmu)
    snapshot = rigid.two_body(
        model.hull, model.barge, model.deck, model.supports, [held], model.wave, g=model.g
    )
    traj = snapshot.simulate(np.zeros(len(snapshot.names)), 2160.0, h)
    series, _, _ = layout.record(snapshot, traj, 2160.0)
    np.testing.assert_array_equal(traj.t, run.trajectory.t)
    last = traj.t >= 2160.0 - 20 * period
    weight = model.deck.mass * model.g
    assert f[:, 1].min() > 0.5 * weight  # the DSU stays closed
    assert (series["lmu_force"].values[last] > 0).any()  # the LMU is struck

    def close(a, b):  # the dynamic parts, 1e-6 of their range (round-off is about 1e-11)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * np.abs(b).max())

    names = run.model.names
    for name in ("z", "v", "z_deck", "v_deck"):
        offset = -stroke if name == "z_deck" else 0.0
        close(run.trajectory.x[last, names.index(name)] - offset, series[name].values[last])
    close(f[last, 0], series["lmu_force"].values[last])
    # the snapshot's DSU force is eq. (16)'s, on the barge: the deck's weight less it
    close(weight - f[last, 1], series["dsu_force"].values[last])


# -- an independent integration -------------------------------------------------------------
def dop853(rhs, t, t_end, y, events, args, max_step):
    """One stretch of the references' integration, from t to the first event or t_end:
    DOP853 at rtol 1e-11, with dense output."""
    return solve_ivp(
        rhs,
        (t, t_end),
        y,
        method="DOP853",
        rtol=1e-11,
        atol=1e-13,
        max_step=max_step,
        events=events,
        args=args,
        dense_output=True,
    )


def reference(model, t_end, *, t_eval, max_step=0.05):
    """The operation's equations written from the laws, integrated by DOP853 from the
    initial equilibrium with each contact's gap as an event (the integration restarted in
    the new contact set at each), the ballast's mass varying continuously. Returns the
    times and directions of the LMU's and DSUs' events, and each contact's force at
    ``t_eval``."""
    hull, dofs, n = model.hull, model.hull.dofs, model.hull.n
    rad, low = hull.radiation, model.lowering
    r = rad.order
    legs_j = np.array([point_row(dofs, leg.x, leg.y) for leg in model.legs])
    dsu_j = np.array([point_row(dofs, s.x, s.y) for s in model.supports])
    k_leg = np.array([leg.k_lmu for leg in model.legs])
    b_leg = np.array([leg.b_lmu for leg in model.legs])
    k_dsu = np.array([s.k_dsu for s in model.supports])
    b_dsu = rigid.support_damping(model.supports, model.deck.mass)
    gap_leg = np.array([leg.gap for leg in model.legs])
    preload = model.preload
    weight_j = point_row(dofs, *low.at[:2])
    inv_d = np.linalg.inv(model.deck.mass_matrix(dofs))
    k_d = model.deck.gravity_stiffness(dofs, model.g)
    n_legs = len(model.legs)

    def lowered(t):
        tau = min(max(t - low.start, 0.0), low.duration)
        moving = low.start <= t < low.start + low.duration
        return low.rate * tau, (low.rate if moving else 0.0)

    def contacts(t, y):
        q, qd = y[:n], y[n : 2 * n]
        qD, qdD = y[2 * n + r : 3 * n + r], y[3 * n + r :]
        s, s_rate = lowered(t) if low.method == "jacking" else (0.0, 0.0)
        g = np.r_[legs_j @ qD + gap_leg, dsu_j @ (qD - q) - preload / k_dsu + s]
        rate = np.r_[legs_j @ qdD, dsu_j @ (qdD - qd) + s_rate]
        return g, rate

    def rhs(t, y, closed):
        q, qd, xi = y[:n], y[n : 2 * n], y[2 * n : 2 * n + r]
        qD, qdD = y[2 * n + r : 3 * n + r], y[3 * n + r :]
        g, rate = contacts(t, y)
        force = np.where(closed, -np.r_[k_leg, k_dsu] * g - np.r_[b_leg, b_dsu] * rate, 0.0)
        deck = dsu_j.T @ (force[n_legs:] - preload) + legs_j.T @ force[:n_legs]
        barge = model.barge
        water = lowered(t)[0] if low.method == "ballast" else 0.0
        if water > 0:
            barge = rigid.assembly([barge, MassBody(water, tuple(low.at))])
        inertia = barge.mass_matrix(dofs) + hull.added_mass_inf
        stiffness = hull.buoyancy + barge.gravity_stiffness(dofs, model.g)
        wave = np.array([model.wave.force(t, d) for d in range(n)]).reshape(n)
        radiation = rad.C @ xi + rad.D @ qd
        f_barge = (
            wave
            - stiffness @ q
            - hull.viscous @ qd
            - radiation
            - dsu_j.T @ (force[n_legs:] - preload)
            - model.g * water * weight_j
        )
        return np.r_[
            qd,
            np.linalg.solve(inertia, f_barge),
            rad.A @ xi + rad.B @ qd,
            qdD,
            inv_d @ (deck - k_d @ qD),
        ]

    def event(i, closed):
        def crossing(t, y, closed):
            return contacts(t, y)[0][i]

        crossing.terminal = True
        crossing.direction = 1.0 if closed else -1.0  # opening, or closing
        return crossing

    y = np.zeros(4 * n + r)
    t = 0.0
    closed = contacts(t, y)[0] < 0
    found, out_t, out_f = [], [], []
    while t < t_end:
        sol = dop853(
            rhs,
            t,
            t_end,
            y,
            [event(i, c) for i, c in enumerate(closed)],
            (closed.copy(),),
            max_step,
        )
        t_stop = sol.t[-1]
        mine = t_eval[(t_eval >= t) & (t_eval <= t_stop)]
        if mine.size:
            ys = sol.sol(mine)
            q, qd = ys[:n], ys[n : 2 * n]
            qD, qdD = ys[2 * n + r : 3 * n + r], ys[3 * n + r :]
            s = np.array([lowered(tt) for tt in mine]).T if low.method == "jacking" else 0
            g = np.vstack(
                [legs_j @ qD + gap_leg[:, None], dsu_j @ (qD - q) - (preload / k_dsu)[:, None]]
            )
            rate = np.vstack([legs_j @ qdD, dsu_j @ (qdD - qd)])
            if low.method == "jacking":
                g[n_legs:] += s[0]
                rate[n_legs:] += s[1]
            k = np.r_[k_leg, k_dsu][:, None]
            b = np.r_[b_leg, b_dsu][:, None]
            out_f.append(np.where(closed[:, None], -k * g - b * rate, 0.0).T)
            out_t.append(mine)
        if sol.status != 1:
            break
        t_hit, i = min((float(te[0]), i) for i, te in enumerate(sol.t_events) if te.size)
        y = sol.sol(t_hit)
        closed[i] = not closed[i]
        found.append((t_hit, i, +1 if closed[i] else -1))
        t = t_hit
        t_eval = t_eval[t_eval > t_hit]
    return found, np.concatenate(out_t), np.vstack(out_f)


def compare(model, t_end, h, *, sample=2e-3, max_step=0.05):
    """The exact solution and the reference: equal event counts, event times within 1e-3
    s, and each contact's largest force within 1e-4 of the largest."""
    run = mating.simulate(model, t_end, h)
    # the reference's forces every 2 ms: its sampled peaks within 1e-5 of the exact ones
    t_eval = np.arange(0.0, t_end, sample)
    found, t_ref, f_ref = reference(model, t_end, t_eval=t_eval, max_step=max_step)
    events = run.trajectory.events
    assert len(events) == len(found) and events
    for e, (t_ref_e, i, direction) in zip(events, found, strict=True):
        assert (e.contact, e.direction) == (i, direction)
        assert abs(e.t - t_ref_e) < 1e-3
    peaks = mating.element_peaks(run)
    # the reference's largest forces on its samples and at its events
    ref_peaks = f_ref.max(axis=0)
    scale = np.abs(peaks).max()
    np.testing.assert_allclose(ref_peaks, peaks, rtol=0, atol=1e-4 * scale)
    return run, found, peaks


def test_jacking_in_a_regular_wave_equals_an_independent_integration():
    low = mating.Lowering("jacking", 0.3 / 60, start=30.0)
    model = heave_model(low, gap=0.1, wave_height=1.0, period=9.0, b_lmu=1e6)
    run, found, peaks = compare(model, 200.0, 9.0 / 64, max_step=0.1)
    kinds = {(i, d) for _, i, d in found}
    assert (0, +1) in kinds and (0, -1) in kinds  # the LMU struck and left


def test_ballast_with_its_mass_held_by_segments_equals_a_continuous_mass_integration():
    """20 t/s of water into the barge from 20 s: 5.6e6 kg by 300 s, 2 % of the barge's
    heave inertia. The exact solver holds the water's mass at its mid-segment value over
    segments of 2 s (``Lowering.segment``); the reference varies it continuously. Measured:
    event times within 1e-3 s at 5 s segments, 1.2e-5 s at 1 s."""
    low = mating.Lowering("ballast", 2e4, start=20.0, segment=2.0)
    model = heave_model(low, gap=0.05, wave_height=1.0, period=9.0, b_lmu=1e6)
    run, found, _ = compare(model, 300.0, 9.0 / 64)
    assert (0, +1) in {(i, d) for _, i, d in found}


def test_a_deck_in_free_flight_off_its_dsu_equals_an_independent_integration():
    """Jacks dropping at 1 m/s for 0.3 s outrun the deck: it leaves its DSU, falls freely
    (a mode with no restoring in heave, no modal form: solved on the exponential), lands
    on the LMU and on the DSU again, and bounces."""
    low = mating.Lowering("jacking", 1.0, start=1.0, duration=0.3)
    model = heave_model(low, gap=0.2, b_lmu=1e6)
    run, found, _ = compare(model, 20.0, 0.01, sample=1e-3, max_step=0.01)
    assert 0 in [e.mode for e in run.trajectory.events]  # every contact open: free flight


def test_jacking_in_heave_roll_and_pitch_equals_an_independent_integration():
    """The shipped layout (six DSUs, four legs) in a 1.5 m, 9 s wave from 150 deg: the legs
    strike from the start, the jacks lower at 0.5 m/min from 20 s."""
    low = mating.Lowering("jacking", 0.5 / 60, start=20.0)
    model = hrp_model(low, gap=0.05, wave_height=1.5, period=9.0, heading=150.0)
    run, found, _ = compare(model, 80.0, 9.0 / 64, max_step=0.1)
    assert {i for _, i, _ in found} >= set(range(len(model.legs)))


# -- LMU elastomers as force-deflection curves ----------------------------------------------
def curve_model(curve, lowering, **kw):
    """:func:`heave_model` with the LMU's law given by ``curve``."""
    model = heave_model(lowering, **kw)
    legs = [s for leg in model.legs for s in curve.segments(leg)]
    return mating.Mating(
        model.hull,
        model.barge,
        model.deck,
        model.supports,
        legs,
        model.wave,
        lowering,
        g=model.g,
    )


def test_the_linear_lmu_is_the_one_point_curve():
    low = mating.Lowering("jacking", 0.3 / 60, start=30.0)
    plain = heave_model(low, gap=0.1, wave_height=1.0, period=9.0, b_lmu=1e6)
    (leg,) = plain.legs
    curve = mating.Curve((0.2,), (0.2 * leg.k_lmu,))
    one = curve_model(curve, low, gap=0.1, wave_height=1.0, period=9.0, b_lmu=1e6)
    a, b = mating.simulate(plain, 200.0, 9.0 / 64), mating.simulate(one, 200.0, 9.0 / 64)
    np.testing.assert_array_equal(a.trajectory.x, b.trajectory.x)
    np.testing.assert_array_equal(mating.element_peaks(a), mating.element_peaks(b))


def curve_reference(model, curve, t_end, *, t_eval, max_step=0.05):
    """The heave system (one DSU, one LMU) with the LMU's curve evaluated as a curve (not
    as springs), integrated by DOP853 with the DSU's gap and each of the curve's
    breakpoints as events. Returns the events (time, contact: 0 the LMU, 1 the DSU, the
    LMU's segment after it) and the LMU's and the DSU's forces at ``t_eval``."""
    hull, low = model.hull, model.lowering
    rad, r = hull.radiation, hull.radiation.order
    (dsu,) = model.supports
    leg = model.legs[0]
    b_dsu = float(rigid.support_damping(model.supports, model.deck.mass)[0])
    k_dsu, p = dsu.k_dsu, float(model.preload[0])
    m_b = model.barge.mass + float(hull.added_mass_inf[0, 0])
    m_d = model.deck.mass
    # the penetrations where the law changes (past the last point its last slope goes on)
    breaks = np.r_[0.0, curve.deflection[:-1]]
    damping = np.asarray(
        curve.damping if curve.damping is not None else [leg.b_lmu] * len(curve.deflection)
    )

    def stroke(t):
        moving = low.start <= t < low.start + low.duration
        return low.rate * min(max(t - low.start, 0.0), low.duration), (low.rate if moving else 0.0)

    def lmu(y, segment):  # the curve's force while in segment (0: open)
        depth, rate = -(y[2 + r] + leg.gap), -y[3 + r]
        if segment == 0:
            return 0.0
        b = damping[min(segment, len(damping)) - 1]
        return float(curve.force_at(depth)) + b * rate

    def dsu_gap(t, y):
        s, s_rate = stroke(t)
        return y[2 + r] - y[0] - p / k_dsu + s, y[3 + r] - y[1] + s_rate

    def rhs(t, y, segment, closed):
        z, v, xi, vd = y[0], y[1], y[2 : 2 + r], y[3 + r]
        g, rate = dsu_gap(t, y)
        f_dsu = -k_dsu * g - b_dsu * rate if closed else 0.0
        wave = float(model.wave.force(t, 0)) if model.wave.n_components else 0.0
        f_b = wave - hull.buoyancy[0, 0] * z - (rad.C @ xi)[0] - rad.D[0, 0] * v - (f_dsu - p)
        return np.r_[
            v, f_b / m_b, rad.A @ xi + rad.B[:, 0] * v, vd, (f_dsu - p + lmu(y, segment)) / m_d
        ]

    def events(segment, closed):
        out = []
        for j, level in enumerate(breaks):  # the penetration crossing each breakpoint

            def crossing(t, y, *_, level=level):
                return -(y[2 + r] + leg.gap) - level

            crossing.terminal = True
            crossing.direction = 1.0 if j >= segment else -1.0  # deeper, or back
            if j in (segment - 1, segment):
                out.append((("lmu", j), crossing))

        def dsu_event(t, y, *_):
            return dsu_gap(t, y)[0]

        dsu_event.terminal = True
        dsu_event.direction = 1.0 if closed else -1.0
        out.append((("dsu", 0), dsu_event))
        return out

    y = np.zeros(4 + r)
    t, segment, closed = 0.0, 0, True
    found, out_t, out_f = [], [], []
    while t < t_end:
        evs = events(segment, closed)
        sol = dop853(rhs, t, t_end, y, [e for _, e in evs], (segment, closed), max_step)
        mine = t_eval[(t_eval >= t) & (t_eval <= sol.t[-1])]
        for tt in mine:
            yy = sol.sol(tt)
            g, rate = dsu_gap(tt, yy)
            out_f.append((lmu(yy, segment), -k_dsu * g - b_dsu * rate if closed else 0.0))
            out_t.append(tt)
        if sol.status != 1:
            break
        t_hit, k = min((float(te[0]), k) for k, te in enumerate(sol.t_events) if te.size)
        (kind, j) = evs[k][0]
        y = sol.sol(t_hit)
        if kind == "dsu":
            closed = not closed
            found.append((t_hit, "dsu", closed))
        else:
            segment = j + 1 if j >= segment else j
            found.append((t_hit, "lmu", segment))
        t = t_hit
        t_eval = t_eval[t_eval > t_hit]
    return found, np.array(out_t), np.array(out_f)


def test_a_three_point_curve_equals_an_independent_integration():
    """A stiffening then softening elastomer (slopes 0.5, 2 and 0.8 of Table 1's k_lmu, with
    its own damping per segment), struck in a regular wave as the jacks lower: the exact
    solver's springs closing in turn against the curve evaluated as a curve."""
    k = TABLE1["k_lmu"]
    curve = mating.Curve((0.02, 0.05, 0.1), (0.01 * k, 0.07 * k, 0.11 * k), (5e5, 2e6, 1e6))
    np.testing.assert_allclose(curve.slopes, [0.5 * k, 2 * k, 0.8 * k])
    low = mating.Lowering("jacking", 0.5 / 60, start=20.0)
    model = curve_model(curve, low, gap=0.05, wave_height=1.0, period=9.0)
    run = mating.simulate(model, 120.0, 9.0 / 64)
    found, t_ref, f_ref = curve_reference(model, curve, 120.0, t_eval=np.arange(0.0, 120.0, 2e-3))
    events = run.trajectory.events
    assert len(events) == len(found) > 5
    assert max(e.mode for e in events) & 0b111 == 0b111  # every segment reached
    for e, (t_ref_e, _, _) in zip(events, found, strict=True):
        assert abs(e.t - t_ref_e) < 1e-3
    peaks = mating.element_peaks(run)
    np.testing.assert_allclose(f_ref.max(axis=0), peaks, rtol=1e-4)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("deflection,force\n0.05,1e6\n0.03,2e6\n", "expected increasing from above 0"),
        ("deflection,force\n0.05,1e6\n0.08,0.5e6\n", "negative slope"),
        (
            "deflection,force\n" + "".join(f"{0.01 * i},{1e6 * i}\n" for i in range(1, 10)),
            "9 points",
        ),
        ("deflection,load\n0.05,1e6\n", "expected deflection,force[,damping]"),
        ("deflection,force\n0.05,lots\n", "row 2, column 'force': 'lots' is not a number"),
    ],
)
def test_a_bad_curve_is_refused_with_its_file_and_row(tmp_path, text, expected):
    path = tmp_path / "curve.csv"
    path.write_text(text)
    with pytest.raises(mating.ParameterError) as info:
        mating.read_curve(path)
    assert info.value.column == "lmu_curve"
    assert expected in str(info.value) and str(path) in str(info.value)
