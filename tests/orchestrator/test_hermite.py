"""Inputs that come with their derivatives: the units' cubic Hermite steps, the force
rates the decks output, the master's reading of the declarations, its error estimate and
its secant-accelerated iteration, the recurrence that predicts the first guess's miss, and
the event location on the indicator's cubic."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floatover_fmu.models.defaults import DSUS, LEGS, MASS_3DOF, TABLE1
from floatover_fmu.models.rigid import DOF_SETS, Leg, MassBody, Support
from floatover_fmu.models.units import RigidDeckUnit, _ChainStepper
from orchestrator.master.algorithm import EventLocatingAlgorithm, _Defects, _hermite_root, _Secant
from orchestrator.master.coupling import Coupling
from orchestrator.master.execution import Execution
from orchestrator.master.observers import EventRecorder, TimeSeriesRecorder
from orchestrator.master.slave import Slave, hermite_inputs
from orchestrator.master.system import read_ssd
from orchestrator.scenario.coupled import scenario_parameters, system_files


def _cubic(q0, v0, q1, v1, h):
    """The cubic Hermite on [0, h] and its first two derivatives, as functions of tau."""
    a2 = (3 * (q1 - q0) / h - 2 * v0 - v1) / h
    a3 = (2 * (q0 - q1) / h + v0 + v1) / h**2
    return (
        lambda t: q0 + v0 * t + a2 * t**2 + a3 * t**3,
        lambda t: v0 + 2 * a2 * t + 3 * a3 * t**2,
        lambda t: 2 * a2 + 6 * a3 * t,
    )


def test_chain_stepper_is_exact_for_cubic_inputs():
    """One step of X' = M X + E [q, q'] with each q the cubic through its ends equals an
    independent integration of the same equation (DOP853, rtol 1e-12) to 1e-9 of the state:
    the matrix exponential of the chain-augmented system is exact for cubic inputs. Two
    inputs, a stable 4-state M, a step long enough (h = 0.7 s) for the cubic to bend."""
    rng = np.random.default_rng(3)
    m = rng.normal(size=(4, 4)) - 3 * np.eye(4)
    e = rng.normal(size=(4, 4))
    x0 = rng.normal(size=4)
    h = 0.7
    ends = np.array([0.3, -1.1, 2.0, 0.4, -0.5, 1.3, 0.8, -2.2])  # q0 (2), v0, q1, v1
    q0, v0, q1, v1 = ends.reshape(4, 2)
    curves = [_cubic(q0[i], v0[i], q1[i], v1[i], h) for i in range(2)]

    def rhs(t, x):
        q = np.array([c[0](t) for c in curves])
        v = np.array([c[1](t) for c in curves])
        return m @ x + e @ np.r_[q, v]

    ref = solve_ivp(rhs, (0, h), x0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    got = _ChainStepper(m, e, 2).step(x0, h, ends)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def _deck_unit():
    """The heave Deck's unit: one DSU and one LMU at the reference point."""
    return RigidDeckUnit(
        MassBody(TABLE1["m_deck"]),
        [Support("DSU", 0.0, 0.0, TABLE1["k_dsu"], TABLE1["dsu_damping_ratio"])],
        [Leg("LMU", 0.0, 0.0, 0.05, TABLE1["k_lmu"], 0.0)],
        ("Heave",),
        (0.01, -0.02),
    )


def test_deck_force_rate_is_the_derivative_of_its_force():
    """After a step on a cubic barge motion, the Deck's F_dsu_rate equals the time
    derivative of F_dsu at the end of the step, by central differences of two steps
    1e-5 s shorter and longer on the same cubic (truncation ~1e-10 of the rate; asserted
    to 1e-6). The barge's acceleration in it is the cubic's own, exact for a cubic."""
    h, d = 0.08, 1e-5
    z, v, _ = _cubic(0.02, 0.15, 0.035, 0.2, h)

    def force_after(length):
        unit = _deck_unit()
        unit.step(length, (z(0), v(0)), ((z(length) - z(0)) / length, (v(length) - v(0)) / length))
        return unit, unit.generalised_dsu_force([z(length)], [v(length)])[0]

    unit, _ = force_after(h)
    rate = unit.generalised_dsu_force_rate([z(h)], [v(h)])[0]
    fd = (force_after(h + d)[1] - force_after(h - d)[1]) / (2 * d)
    assert rate == pytest.approx(fd, rel=1e-6)


def _rigid_deck():
    dofs = DOF_SETS["heave_roll_pitch"]
    deck = MassBody(
        TABLE1["m_deck"],
        (MASS_3DOF["x_cog_deck"], MASS_3DOF["y_cog_deck"], MASS_3DOF["z_cog_deck"]),
        MASS_3DOF["r_roll_deck"],
        MASS_3DOF["r_pitch_deck"],
    )
    # the legs 0.5 m clear, so the contact set stays as it starts (a step holds it)
    legs = [Leg(name, x, y, 0.5, k, b) for name, x, y, _, k, b in LEGS]
    return RigidDeckUnit(deck, [Support(*row) for row in DSUS], legs, dofs)


def test_rigid_deck_outputs_and_their_rates():
    """The Deck's one-call outputs equal the unit's separate methods (to round-off), and
    the generalised force's rate equals the derivative of the generalised force at the end
    of a step on cubic barge motions (central differences as above, 1e-6)."""
    h, d = 0.08, 1e-5
    q0, v0 = np.array([0.02, 0.004, -0.001]), np.array([0.15, -0.01, 0.003])
    q1, v1 = np.array([0.035, 0.003, -0.0008]), np.array([0.2, -0.012, 0.002])
    curves = [_cubic(q0[i], v0[i], q1[i], v1[i], h) for i in range(3)]

    def motion(t):
        return np.array([c[0](t) for c in curves]), np.array([c[1](t) for c in curves])

    def after(length):
        unit = _rigid_deck()
        q, v = motion(length)
        unit.step(length, np.r_[q0, v0], np.r_[(q - q0) / length, (v - v0) / length])
        return unit, q, v

    unit, q, v = after(h)
    out = unit.outputs(q, v)
    np.testing.assert_allclose(out["generalised"], unit.generalised_dsu_force(q, v), rtol=1e-12)
    np.testing.assert_allclose(out["dsu"], unit.dsu_forces(q, v), rtol=1e-12)
    np.testing.assert_allclose(out["force"], unit.leg_forces(), rtol=1e-12)
    np.testing.assert_allclose(
        out["generalised_rate"], unit.generalised_dsu_force_rate(q, v), rtol=1e-12
    )
    plus, minus = after(h + d), after(h - d)
    fd = (
        plus[0].generalised_dsu_force(plus[1], plus[2])
        - minus[0].generalised_dsu_force(minus[1], minus[2])
    ) / (2 * d)
    np.testing.assert_allclose(out["generalised_rate"], fd, rtol=1e-6)


def test_hermite_root():
    """The root of a cubic from its end values and slopes, to 1e-12: p(s) = (s - 0.3)
    (s^2 + 1) and a root near an end, p(s) = (s - 0.999)(2 - s)."""
    for p, dp, root in (
        (lambda s: (s - 0.3) * (s * s + 1), lambda s: 3 * s * s - 0.6 * s + 1, 0.3),
        (lambda s: (s - 0.999) * (2 - s), lambda s: 2.999 - 2 * s, 0.999),
    ):
        assert _hermite_root(p(0), dp(0), p(1), dp(1)) == pytest.approx(root, abs=1e-12)


def test_secant_model_finds_the_fixed_point_of_an_affine_pass():
    """A pass that is affine, G(g) = J g + c, as a Gauss-Seidel pass of linear units is
    (here a contraction of spectral radius 0.61): iterated with the secant model, the guess
    reaches the fixed point to 1e-10 within 8 passes, where plain iteration is still 1e-3
    off (0.61^8 = 0.02 of the start)."""
    jac = np.array([[0.6, 0.25], [-0.3, 0.5]])
    c = np.array([1.0, -2.0])
    fixed = np.linalg.solve(np.eye(2) - jac, c)

    def run(accelerate, passes=8):
        model, g, last = _Secant(2), np.zeros(2), None
        for _ in range(passes):
            e = jac @ g + c
            if not accelerate:
                g = e
                continue
            if last is not None:
                model = model.updated(g - last[0], e - last[1])
            last = g, e
            g = g + np.array(model.correction(list(e - g)))
        return np.max(np.abs(g - fixed)) / np.max(np.abs(fixed))

    assert run(True) < 1e-10
    assert run(False) > 1e-3


def test_master_reads_the_hermite_pairs(fmu_dir):
    """The shipped two-body systems couple the barge's motion into the deck and the DSUs'
    force into the barge as Hermite pairs (every link is in a pair); the one-body system's
    LMU force is a line."""
    files = system_files(fmu_dir)
    for name, pairs in (
        ("two_body", {("z", "z_barge"): ("v", "v_barge"), ("F_dsu", "F_hermite"): None}),
        ("two_body_hrp", {("z", "z_barge"): ("v", "v_barge")}),
        ("one_body", {}),
    ):
        system = read_ssd(files[name])
        slaves = {c.name: Slave(c.source, f"{name}_{c.name}") for c in system.components.values()}
        try:
            coupling = Coupling(system, slaves)
            found = {
                (coupling.links[i][1], coupling.links[i][3]): (
                    coupling.links[j][1],
                    coupling.links[j][3],
                )
                for i, j in coupling.hermite
            }
        finally:
            for s in slaves.values():
                s.close()
        for key, rate in pairs.items():
            assert key in found, (name, key)
            if rate is not None:
                assert found[key] == rate
        if name == "one_body":
            assert found == {} and len(coupling.line) == coupling.n
        if name == "two_body":
            assert found[("F_dsu", "F_hermite")] == ("F_dsu_rate", "F_hermite_rate")
            assert coupling.line == []
        if name == "two_body_hrp":
            assert len(found) == 6 and coupling.line == []


def test_declarations_naming_no_input_are_ignored(tmp_path):
    """A pair is taken only when both names are Real inputs of the unit."""

    class V:
        def __init__(self, causality, type_="Real"):
            self.causality, self.type = causality, type_

    variables = {"x": V("input"), "y": V("input"), "z": V("output"), "n": V("input", "Integer")}
    xml = tmp_path / "modelDescription.xml"
    xml.write_text(
        '<fmiModelDescription><VendorAnnotations><Tool name="floatover"><HermiteInputs>'
        '<Input name="x" derivative="y"/><Input name="y" derivative="z"/>'
        '<Input name="x" derivative="n"/><Input name="w" derivative="x"/>'
        '</HermiteInputs></Tool><Tool name="other"><HermiteInputs>'
        '<Input name="y" derivative="x"/></HermiteInputs></Tool></VendorAnnotations>'
        "</fmiModelDescription>"
    )
    assert hermite_inputs(xml, variables) == {"x": "y"}


def test_a_hermite_value_without_its_derivative_is_flagged(tmp_path, fmu_dir):
    """Connecting the Barge's F_hermite without F_hermite_rate is a one-line warning naming
    both inputs (the unit would take the force's derivative as 0)."""
    from orchestrator.master.system import write_ssd

    files = system_files(fmu_dir)
    system = read_ssd(files["two_body"])
    comps = [(c.name, str(c.source), [], c.parameters) for c in system.components.values()]
    conns = [
        (c.start_element, c.start_connector, c.end_element, c.end_connector)
        for c in system.connections
        if c.end_connector != "F_hermite_rate"
    ]
    path = write_ssd(tmp_path / "no_rate.ssd", "no_rate", comps, conns)
    system = read_ssd(path)
    slaves = {c.name: Slave(c.source, f"norate_{c.name}") for c in system.components.values()}
    try:
        with pytest.warns(UserWarning, match=r"Barge\.F_hermite is connected but its derivative"):
            coupling = Coupling(system, slaves)
        assert coupling.hermite == [(0, 1)]  # the barge's motion into the deck still pairs
    finally:
        for s in slaves.values():
            s.close()


def test_a_hermite_port_without_rates_is_held():
    """A host that sets values at communication points only (the d... rates left at 0)
    gets the Hermite port's force held over the step, whatever its derivative input says:
    the same state as the force held on the line port F_deck, bit for bit."""
    from floatover_fmu.slaves.floatover_barge import Barge

    units = []
    for port in ("F_hermite", "F_deck"):
        slave = Barge(instance_name=f"held_{port}", resources=None)
        slave.exit_initialization_mode()
        setattr(slave, port, 3.0e6)
        slave.F_hermite_rate = 4.0e7  # ignored while the rates are 0
        for _ in range(5):
            slave.do_step(0.0, 0.05)
        units.append(slave.unit.state)
    np.testing.assert_array_equal(units[0], units[1])


def test_recurrence_predicts_a_damped_sinusoid():
    """The misses of a step-by-step extrapolation on a mode the steps do not resolve are a
    damped sinusoid of the step number, ``r^n cos(theta n + phi)``, which obeys
    ``m[n+1] = 2 r cos(theta) m[n] - r^2 m[n-1]``: after five misses (four to fit, one to
    test the first prediction on) the next one is predicted to 1e-12 of its size, and
    trusted. Here theta = 1.2 rad per step (the DSU mode at T/256) and r = 0.97."""
    r, theta, phi = 0.97, 1.2, 0.4

    def miss(n):
        return [1e5 * r**n * math.cos(theta * n + phi), -3e6 * r**n * math.sin(theta * n)]

    d = _Defects(85_937_500, 2)
    for n in range(5):
        d.add(miss(n))
    assert d.trusted == [True, True]
    for k in range(2):
        assert d.predicted[k] == pytest.approx(miss(5)[k], rel=1e-12)
    assert d.corrected([1.0, 2.0, 3.0], [0, 2]) == [
        1.0 + d.predicted[0],
        2.0,
        3.0 + d.predicted[1],
    ]


def test_recurrence_is_not_used_once_it_misses():
    """A prediction that comes no closer to the miss than no correction is not trusted: the
    next guess is the extrapolation alone, and the recurrence is fitted again (a sinusoid
    whose misses then stop, as an unresolved mode that has died out)."""
    d = _Defects(1, 1)
    for n in range(5):
        d.add([math.cos(1.2 * n)])
    assert d.trusted == [True]
    d.add([0.0])  # predicted cos(6.0) = 0.96: farther from 0 than 0 is
    assert d.trusted == [False]
    assert d.corrected([5.0], [0]) == [5.0]


def test_predicted_misses_save_passes_and_keep_the_result(fmu_dir):
    """Two bodies, T = 22 s, 8 periods from rest at the default tolerance, with and
    without the predicted misses in the first guess: the same steps, at least 20 % fewer
    passes with them (measured: 25 %; 35 % over 50 periods, where the start counts less),
    and the same solution within what the iteration leaves: each run's accepted iterates
    are within iteration_tol (3e-4 of each signal's scale) of converged, so the peak
    forces agree within 3e-4 (measured 1.5e-6) and the Poincare points (barge heave and
    velocity at each wave period) within the classifier's 1e-3 of their range (measured
    1.3e-4)."""
    row = {"system": "two_body", "wave_period": 22.0, "wave_height": 1.5}
    name, params = scenario_parameters(row)
    system = read_ssd(system_files(fmu_dir)[name])
    results = []
    for predict in (True, False):
        algorithm = EventLocatingAlgorithm(predict_misses=predict)
        rec, ev = TimeSeriesRecorder(), EventRecorder()
        with Execution(system, algorithm, [rec, ev], parameters=params) as ex:
            ex.simulate_until(8 * 22.0, 22.0 / 256)
        results.append((rec.frame(), ev.frame(), algorithm.stats))
    (fa, ea, sa), (fb, eb, sb) = results
    assert sa.accepted == sb.accepted
    assert sa.iterations <= 0.8 * sb.iterations
    assert len(ea) == len(eb) > 0
    at_periods = np.arange(1, 9) * 22.0
    for column in ("Barge.z", "Barge.v"):
        pa, pb = fa[column].reindex(at_periods), fb[column].reindex(at_periods)
        assert np.max(np.abs(pa - pb)) <= 1e-3 * np.ptp(pb)
    for column in ("Deck.F_lmu", "Deck.F_dsu"):
        assert fa[column].abs().max() == pytest.approx(fb[column].abs().max(), rel=3e-4)


def test_advanced_hermite_inputs_hold_their_end_values(fmu_dir):
    """A Deck stepped with rates on its Hermite inputs takes them at the step's end
    afterwards (z_barge + dz_barge h, on its own copy; its model description says
    advanced="true"), so its F_dsu and F_dsu_rate then equal those read after setting the
    end values explicitly (to 1e-13: the end value the unit reaches, z0 + ((z1 - z0) / h)
    h, is z1 to round-off), while reading the inputs answers what was set (FMI 2.0); the
    master reads the declaration and sets the end values of no Deck input after a pass of
    the two-body system, while the Barge's are still written before its step."""
    path = fmu_dir / "Deck.fmu"
    z0, v0, z1, v1, h = 0.012, -0.03, 0.015, 0.02, 0.35
    outputs = ["F_dsu", "F_dsu_rate"]
    read = []
    for explicit in (False, True):
        deck = Slave(path, f"deck_{explicit}")
        try:
            deck.initialize()
            deck.set({"z_barge": z0, "v_barge": v0})
            deck.set({"dz_barge": (z1 - z0) / h, "dv_barge": (v1 - v0) / h})
            deck.do_step(0.0, h)
            if explicit:
                deck.set({"z_barge": z1, "v_barge": v1})
            got = deck.get(["z_barge", "v_barge", *outputs])
            read.append(got)
        finally:
            deck.close()
    advanced, explicit = read
    assert (advanced["z_barge"], advanced["v_barge"]) == (z0, v0)  # as the host set them
    assert (explicit["z_barge"], explicit["v_barge"]) == (z1, v1)
    for name in outputs:
        assert advanced[name] == pytest.approx(explicit[name], rel=1e-13)
    system = read_ssd(system_files(fmu_dir)["two_body"])
    slaves = {c.name: Slave(c.source, f"adv_{c.name}") for c in system.components.values()}
    try:
        # the barge's motion in every DOF: positions and rates, the Hermite pairs
        motion = ("z", "phi", "theta", "surge", "sway", "psi")
        rates = ("v", "phi_rate", "theta_rate", "surge_rate", "sway_rate", "psi_rate")
        assert slaves["Deck"].advanced == {f"{n}_barge" for n in motion + rates}
        coupling = Coupling(system, slaves)
        steps = {step.slave.name: step for step in coupling._sweep}
        assert steps["adv_Deck"].end_values is not None  # held inputs: set after the step
        assert steps["adv_Deck"].after_rates is None  # with rates: nothing to set
    finally:
        for s in slaves.values():
            s.close()
