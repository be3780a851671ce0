"""The exact solver of several contacts on the physical states
(:class:`~floatover_fmu.models.superposed.SuperposedContactSystem`) against the one that
carries the waves' forcing states in its state
(:class:`~floatover_fmu.models.multicontact.MultiContactSystem`): two implementations of
the same exact solution, the first superposing each contact set's particular solutions,
the second propagating the augmented generator's exponential."""

import numpy as np
import pytest

from floatover_fmu.models import layout, rigid
from floatover_fmu.models.multicontact import MultiContactSystem
from floatover_fmu.models.reference import build_system
from floatover_fmu.models.scenario import Scenario
from floatover_fmu.models.superposed import SuperposedContactSystem


def _both(sc, duration, h):
    """The run of ``sc`` by both solvers: ``{kind: (traj, events)}``."""
    out = {}
    for superposed in (False, True):
        system, _, _ = build_system(sc)
        kind = SuperposedContactSystem if superposed else MultiContactSystem
        system = kind(system.generator, system.gap_rows, system.excitation, system.names,
                      system.contact_names)  # fmt: skip
        system.layout, system.e_force = build_system(sc)[0].layout, None
        x0 = np.zeros(system.n)
        x0[system.layout.impact] = 0.05  # clear of the LMUs (at rest they touch: g = 0)
        traj = system.simulate(x0, duration, h)
        _, events, _ = layout.record(system, traj, duration)
        out[superposed] = (traj, events)
    return out


def _fenders(tmp_path):
    rows = ["name,x,y,z,gap,k_fender,b_fender"]
    for name, x, y in (("FA1", 30.0, 22.62), ("FB1", -30.0, 22.62)):
        rows.append(f"{name},{x},{y},0,0.05,5e6,2e5")
        rows.append(f"{name}s,{x},{-y},0,0.05,5e6,2e5")
    path = tmp_path / "fenders.csv"
    path.write_text("\n".join(rows) + "\n")
    return str(path)


@pytest.mark.parametrize(
    "case",
    [
        dict(system="one_body", dofs="heave_roll_pitch", wave_heading=135.0),
        dict(system="two_body", dofs="heave_roll_pitch", wave_heading=150.0),
        dict(system="one_body", dofs="six_dof", wave_heading=135.0, fenders=True, duration=12.0),
    ],
    ids=["one_body_hrp", "two_body_hrp", "six_dof_fenders"],
)
def test_the_superposed_solver_equals_the_augmented_one(case, tmp_path):
    """A JONSWAP sea of 40 components, 150 s from rest clear of the LMUs: the same events
    (contact, kind), their instants within 2e-9 s (twice the time tolerance: each solver
    lands within it of the exact crossing), the records within 1e-9 of each state's range
    and each closure's peak force and penetration within 1e-9 of the largest. The two
    differ in arithmetic, and the contacts amplify round-off: in six DOFs, with the cones
    sliding in their clearances and the fenders closing, the event instants part by 1e-15
    s at first and, on two machines of the same kind with their own BLAS kernels, by
    2e-10 s or 1.5e-8 s at 20 s (4e-7 s at 43 s): that case runs 12 s, where they part by
    1.2e-9 s at most and the records by 3e-10."""
    case = dict(case)
    extra = {"fenders_file": _fenders(tmp_path)} if case.pop("fenders", False) else {}
    duration = case.pop("duration", 150.0)
    sc = Scenario(**case, **extra, sea="jonswap", hs=2.0, tp=10.0, n_components=40,
                  duration=duration, transient=0.0, seed=3, scenario_id="s")  # fmt: skip
    runs = _both(sc, duration, 0.1)
    (ta, ea), (tb, eb) = runs[False], runs[True]
    assert len(ea) > 20, "the case should close contacts"
    assert type(build_system(sc)[0]) is SuperposedContactSystem  # the default for 40
    ea = ea.sort_values(["leg", "t"], kind="stable").reset_index(drop=True)
    eb = eb.sort_values(["leg", "t"], kind="stable").reset_index(drop=True)
    assert ea.leg.tolist() == eb.leg.tolist() and ea.kind.tolist() == eb.kind.tolist()
    assert np.abs(ea.t.to_numpy() - eb.t.to_numpy()).max() < 2e-9
    span = np.ptp(ta.x, axis=0) + 1e-300
    assert (np.abs(ta.x - tb.x).max(axis=0) / span).max() < 1e-9
    np.testing.assert_array_equal(ta.mode, tb.mode)
    for col in ("peak_force", "peak_penetration"):
        a, b = ea[col].to_numpy(), eb[col].to_numpy()
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        assert np.nanmax(np.abs(a - b)) < 1e-9 * np.nanmax(np.abs(a)), col


def test_a_closure_of_many_cycles_has_its_highest_peak():
    """An interval of 40 s in one contact set (every leg closed: some 23 cycles of its
    fastest oscillation): the exact maximum of a leg's force and penetration is the best
    of 200,000 evenly spaced values of the same solution (within 1e-9 of the range below,
    1e-6 above: the grid's own spacing). 64 samples over the whole interval, refined, gave
    a peak 0.84 % low here."""
    sc = Scenario(system="one_body", dofs="heave_roll_pitch", wave_heading=135.0,
                  sea="jonswap", hs=2.0, tp=10.0, n_components=40, duration=50.0,
                  transient=0.0, seed=3, scenario_id="s")  # fmt: skip
    system, _, _ = build_system(sc)
    system.simulate(np.zeros(system.n), 1.0, 0.1)  # prepares the solver's tables
    lay = system.layout
    mask = system.all_closed()
    rows, offsets = lay.contact_rows(system.n, 0)
    x0 = np.zeros(system.n)
    x0[lay.impact] = -0.05  # every leg pressed in
    got = system.maxima(x0[None], np.array([7.5]), np.array([40.0]), mask, rows)[0]
    # the same solution on a fine grid: the contact set's modal form and particular part
    m = system._mode(mask)
    t = 7.5 + np.linspace(0.0, 40.0, 200_001)
    rotor = np.exp(np.multiply.outer(t, 1j * system.omega))
    u = m.vinv @ (x0 - m.particular(rotor[:1])[0])
    x = (np.exp(np.multiply.outer(t - 7.5, m.lam)) * u) @ m.vec.T
    values = x.real @ rows.T + m.particular(rotor) @ rows.T
    fine = values.max(axis=0)
    span = np.ptp(values, axis=0)
    assert np.all(got >= fine - 1e-9 * span) and np.all(got <= fine + 1e-6 * span)
    assert rigid.SUPERPOSED_MIN_COMPONENTS < sc.n_components


@pytest.mark.parametrize("dofs", ["heave", "heave_roll_pitch", "six_dof"])
def test_the_compiled_loops_give_the_numpy_numbers(dofs, tmp_path):
    """The grid and event loops compiled with numba (:mod:`floatover_fmu.models.kernels`)
    against the same loops in numpy, the fallback without numba, in both superposed
    solvers (heave's two modes, and a contact set per mask): 60 s of a 40-component
    sea (10 s in six DOFs with cones and fenders, which amplify round-off fastest),
    recorded from 2 s at every third point, the time tolerance at 1e-12 s: the same
    events at instants within 1e-12 s, records within 1e-12 of each state's range (the
    two sum in other orders). At the default tolerance, 1e-9 s, the instants part by up
    to that tolerance (the root search stops on either side of it)."""
    pytest.importorskip("numba")
    from floatover_fmu.models import kernels

    assert kernels.compiled() is not None
    extra = {"fenders_file": _fenders(tmp_path)} if dofs == "six_dof" else {}
    duration = 10.0 if dofs == "six_dof" else 60.0
    heading = 180.0 if dofs == "heave" else 135.0  # the heave database's one heading
    sc = Scenario(system="one_body", dofs=dofs, wave_heading=heading, **extra, sea="jonswap",
                  hs=2.0, tp=10.0, n_components=40, duration=duration, transient=0.0, seed=3,
                  scenario_id="s")  # fmt: skip
    runs = []
    for compiled in (True, False):
        system, _, _ = build_system(sc)
        system.compiled = compiled
        x0 = np.zeros(system.n)
        x0[system.layout.impact] = 0.05
        runs.append(
            system.simulate(x0, duration, 0.1, record_from=2.0, record_every=3, time_tol=1e-12)
        )
    a, b = runs
    assert len(a.events) > 10 and len(a.events) == len(b.events)
    assert [(e.contact, e.direction) for e in a.events] == [
        (e.contact, e.direction) for e in b.events
    ]
    assert max(abs(e.t - f.t) for e, f in zip(a.events, b.events, strict=True)) < 1e-12
    np.testing.assert_array_equal(a.mode, b.mode)
    np.testing.assert_array_equal(a.t, b.t)
    span = np.ptp(a.x, axis=0) + 1e-300
    assert (np.abs(a.x - b.x).max(axis=0) / span).max() < 1e-12


def test_without_numba_the_loops_stay_in_numpy():
    """``FLOATOVER_NO_NUMBA=1`` (as on a machine without numba): no compiled loops, numba
    not imported, and a heave-roll-pitch sea of many components still runs (its numpy
    loops)."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from floatover_fmu.models import kernels\n"
        "from floatover_fmu.models.reference import build_system\n"
        "from floatover_fmu.models.scenario import Scenario\n"
        "assert kernels.compiled() is None\n"
        "sc = Scenario(system='one_body', dofs='heave_roll_pitch', wave_heading=135.0,\n"
        "              sea='jonswap', hs=2.0, tp=10.0, n_components=40, duration=20.0,\n"
        "              transient=0.0, seed=3, scenario_id='s')\n"
        "system, _, _ = build_system(sc)\n"
        "traj = system.simulate(np.zeros(system.n), 20.0, 0.1)\n"
        "assert 'numba' not in sys.modules and len(traj.events) > 0\n"
        "print('ok')\n"
    )
    env = {**__import__("os").environ, "FLOATOVER_NO_NUMBA": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_a_contact_set_it_cannot_superpose_hands_the_run_to_the_augmented_solver(monkeypatch):
    """A contact set without the blocks or a regular A (here: every closed set, made so)
    met mid-run: the whole run is the augmented solver's, and so are its peaks."""
    from floatover_fmu.models import superposed

    sc = Scenario(system="one_body", dofs="heave_roll_pitch", wave_heading=135.0,
                  sea="jonswap", hs=2.0, tp=10.0, n_components=40, duration=60.0,
                  transient=0.0, seed=3, scenario_id="s")  # fmt: skip
    reference = _both(sc, 60.0, 0.1)[False]
    real = superposed._SuperposedContactMode.__init__

    def refuse(self, m, gap_rows, h, mask, *args):
        if mask:
            raise superposed._NotSuperposable
        real(self, m, gap_rows, h, mask, *args)

    monkeypatch.setattr(superposed._SuperposedContactMode, "__init__", refuse)
    traj, events = _both(sc, 60.0, 0.1)[True]
    assert len(traj.events) == len(reference[0].events) > 10
    np.testing.assert_array_equal(traj.x, reference[0].x)
    np.testing.assert_array_equal(events.peak_force.to_numpy(), reference[1].peak_force.to_numpy())


def test_a_run_handed_over_mid_way_never_reports_going_back(monkeypatch):
    """The hand-over to the augmented solver after the bar has moved (a contact set it
    cannot superpose first met past 110 s of a 250 s run, progress every 128 steps): the
    augmented run starts from t0 again, reporting at 102.4 s, 204.8 s and the end, and
    the times heard only grow, to the end."""
    from floatover_fmu.models import piecewise, superposed

    monkeypatch.setattr(piecewise, "PROGRESS_STEPS", 128)
    sc = Scenario(system="one_body", dofs="heave_roll_pitch", wave_heading=135.0,
                  sea="jonswap", hs=2.0, tp=10.0, n_components=40, duration=250.0,
                  transient=0.0, seed=3, scenario_id="s")  # fmt: skip
    heard = []
    real = superposed._SuperposedContactMode.__init__

    def refuse_late(self, m, gap_rows, h, mask, *args):
        if mask and heard and heard[-1] > 110.0:
            raise superposed._NotSuperposable
        real(self, m, gap_rows, h, mask, *args)

    monkeypatch.setattr(superposed._SuperposedContactMode, "__init__", refuse_late)
    system = build_system(sc)[0]
    x0 = np.zeros(system.n)
    x0[system.layout.impact] = 0.05
    system.simulate(x0, 250.0, 0.1, progress=heard.append)
    assert system._augmented_run, "a contact set should be met after 110 s"
    assert heard[0] < 110.0 < max(heard) and heard[-1] == pytest.approx(250.0)
    assert np.all(np.diff(heard) > 0), heard
