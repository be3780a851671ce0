"""Every kind of figure the project draws, checked for what can be checked without eyes:
each axes with data has both axis labels with a unit in brackets, no two labels, titles,
annotations or legends overlap, annotations stay inside their axes, the title names the
system and the sea, and the force peaks drawn equal the exact per-contact peaks within
0.5 % (the bound the issue sets for a figure an engineer reads values from)."""

import itertools
import warnings

import numpy as np
import pandas as pd
import pytest

import orchestrator.study.plotting as plotting
from orchestrator.study.batch import plot_batch, run_batch

pytestmark = pytest.mark.filterwarnings("ignore:sea=jonswap")

REGULAR = """scenario_id,system,wave_height,wave_period,n_periods,transient_periods
T10,one_body,1.5,10,6,100
T25,one_body,1.5,25,6,100
two22,two_body,1.5,22,6,100
"""
POSITIONED = """scenario_id,system,dofs,wave_height,wave_period,wave_heading,n_periods,transient_periods
one_h150,one_body,heave_roll_pitch,1.5,10,150,6,20
one_h165,one_body,heave_roll_pitch,1.5,10,165,6,20
two_h135,two_body,heave_roll_pitch,1.5,10,135,6,20
six_h90,one_body,six_dof,1.5,10,90,6,20
"""
OTHER = """scenario_id,system,hydro,mass,z0,v0,sea,hs,tp,seed,n_components,duration,transient,wave_period,n_periods
decay,free_decay,hemisphere,17174.0,0.1,0.0,,,,,,,,1.0,20
sea1,one_body,,,,,jonswap,1.5,12,1,60,600,100,,
sea2,one_body,,,,,jonswap,1.5,12,2,60,600,100,,
"""


def _texts(fig):
    """``(kind, bbox, axes)`` of every label, title, annotation and legend of a figure."""
    renderer = fig.canvas.get_renderer()
    out = [
        (f"suptitle {t.get_text()!r}", t.get_window_extent(renderer), None)
        for t in fig.texts
        if t.get_text()
    ]
    for ax in fig.axes:
        for kind, t in (
            ("title", ax.title),
            ("xlabel", ax.xaxis.label),
            ("ylabel", ax.yaxis.label),
        ):
            if t.get_text() and t.get_visible():
                out.append((kind, t.get_window_extent(renderer), ax))
        for t in ax.texts:
            if t.get_text() and t.get_visible():
                out.append((f"annotation {t.get_text()!r}", t.get_window_extent(renderer), ax))
        if ax.get_legend() is not None:
            out.append(("legend", ax.get_legend().get_window_extent(renderer), ax))
    return out


def figure_problems(fig) -> list[str]:
    fig.canvas.draw()
    problems = []
    for ax in fig.axes:
        has_data = any(len(np.atleast_1d(line.get_xdata())) for line in ax.lines) or any(
            len(c.get_offsets()) for c in ax.collections if hasattr(c, "get_offsets")
        )
        if not has_data or not ax.get_visible() or getattr(ax, "_colorbar", None) is not None:
            continue
        for which, label in (("x", ax.get_xlabel()), ("y", ax.get_ylabel())):
            axis = ax.xaxis if which == "x" else ax.yaxis
            if not any(t.get_visible() and t.get_text() for t in axis.get_ticklabels()):
                continue  # a shared axis shown on its neighbour, labelled there
            if "[" not in label or "]" not in label:
                problems.append(f"axes {ax.get_title()!r}: {which} label {label!r} has no unit")
    texts = _texts(fig)
    for (k1, b1, a1), (k2, b2, _) in itertools.combinations(texts, 2):
        if b1.overlaps(b2):
            problems.append(f"{k1} and {k2} overlap ({a1 and a1.get_title()!r})")
    for kind, box, ax in texts:
        if kind.startswith("annotation"):
            frame = ax.get_window_extent()
            if (
                box.x0 < frame.x0 - 1
                or box.x1 > frame.x1 + 1
                or box.y0 < frame.y0 - 1
                or box.y1 > frame.y1 + 1
            ):
                problems.append(f"an annotation leaves its axes {ax.get_title()!r}")
    return problems


@pytest.fixture
def drawn(monkeypatch):
    """The figures saved while the test runs, each checked as it is saved."""
    saved = []
    original = plotting.save_figure

    def check_and_save(fig, path, **kwargs):
        saved.append((path, _Figure(fig), figure_problems(fig), _force_peak(fig)))
        return original(fig, path, **kwargs)

    monkeypatch.setattr(plotting, "save_figure", check_and_save)
    return saved


class _Axes:
    """What a test reads of one axes, taken when its figure is saved (a batch reuses one
    panels figure for every run)."""

    def __init__(self, ax):
        self.title, self.xlabel = ax.get_title(), ax.get_xlabel()
        self.xlim = ax.get_xlim()
        legend = ax.get_legend()
        self.legend_title = legend.get_title().get_text() if legend is not None else None
        self.patches = [type(p).__name__ for p in ax.patches]
        self.lines = [
            (
                line.get_label(),
                np.asarray(line.get_xdata(), float),
                np.asarray(line.get_ydata(), float),
            )
            for line in ax.lines
        ]


class _Figure:
    def __init__(self, fig):
        self.title = " ".join(t.get_text() for t in fig.texts)
        self.axes = [_Axes(a) for a in fig.axes]

    def ax(self, title):
        return next(a for a in self.axes if a.title == title)


def _force_peak(fig):
    """The largest value drawn in a panels figure's force axes [MN] (None elsewhere)."""
    for ax in fig.axes:
        if ax.get_title() == "mating force":
            return max(
                float(np.nanmax(line.get_ydata())) for line in ax.lines if len(line.get_ydata())
            )
    return None


def _assert_clean(saved):
    assert saved
    bad = {str(path): problems for path, _, problems, _ in saved if problems}
    assert not bad, bad


def _batch(tmp_path, name, text):
    (tmp_path / f"{name}.csv").write_text(text)
    out = tmp_path / name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = run_batch(tmp_path / f"{name}.csv", out, progress=False, plot=False)
    assert (summary["status"] == "ok").all(), summary["error"].tolist()
    return out, summary


def test_regular_wave_panels_and_the_bifurcation_diagram(tmp_path, drawn):
    out, summary = _batch(tmp_path, "regular", REGULAR)
    plot_batch(out, jobs=1)
    _assert_clean(drawn)
    peaks = {str(p.stem): peak for p, _, _, peak in drawn if peak is not None}
    for _, row in summary.iterrows():
        # periodic motions: the shown periods hold the largest contact of the record
        assert peaks[row["scenario_id"]] * 1e6 == pytest.approx(row["max_lmu_force"], rel=5e-3)
    fig = next(f for p, f, _, _ in drawn if p.name == "T25.png")
    title = fig.title
    assert "one body" in title and "H = 1.5 m" in title and "T = 25 s" in title
    # the impact map shows a marker at phase 0 whole: the axis starts before 0
    impact = fig.ax("impact map")
    assert impact.xlim[0] < 0 < 25 < impact.xlim[1]
    bif = next(f for p, f, _, _ in drawn if p.name.startswith("bifurcation"))
    assert bif.axes[0].xlabel == "wave period T [s]"


def test_positioned_panels_legs_and_one_diagram_per_system(tmp_path, drawn):
    out, summary = _batch(tmp_path, "positioned", POSITIONED)
    plot_batch(out, jobs=1)
    _assert_clean(drawn)
    names = sorted(p.name for p, *_ in drawn)
    assert "bifurcation_wave_heading_one_body.png" in names
    assert "bifurcation_wave_heading_two_body.png" in names
    legs = next(f for p, f, *_ in drawn if p.name == "two_h135_legs.png")
    plan = legs.axes[1]
    assert plan.legend_title == "LMU peak"  # the size key
    assert "Polygon" in plan.patches  # the hull at the waterline
    assert "heading 135 deg" in legs.title
    # the force on each leg drawn reaches that leg's exact peak within 0.5 %
    elements = pd.read_csv(out / "elements.csv")
    mine = elements[(elements["scenario_id"] == "two_h135") & (elements["element"] == "lmu")]
    drawn_peak = {label: float(np.max(y)) * 1e6 for label, _, y in legs.axes[0].lines}
    for _, leg in mine.iterrows():
        assert drawn_peak[leg["name"]] == pytest.approx(leg["max_force"], rel=5e-3)


def test_decay_irregular_statistics_and_operability_figures(tmp_path, drawn):
    from orchestrator.study.operability import read_study, run_study
    from orchestrator.study.stats import batch_statistics

    out, _ = _batch(tmp_path, "other", OTHER)
    plot_batch(out, jobs=1)
    decay = next(f for p, f, *_ in drawn if p.name == "decay.png")
    _, t, _ = decay.axes[0].lines[0]
    assert t[0] == 0.0 and t[-1] == pytest.approx(20.0)  # the whole decay, from its start
    sea = next(f for p, f, *_ in drawn if p.name == "sea1.png")
    history = sea.ax("time history around the largest impact")
    assert any(label.startswith("largest impact") for label, _, _ in history.lines)
    assert "one body" in sea.title
    batch_statistics(out, ["hs", "tp"], progress=False, plot=True)
    (tmp_path / "study.toml").write_text(
        'seeds = 2\nduration = 600.0\ntransient = 100.0\n[base]\nsystem = "one_body"\n'
        "n_components = 60\n[grid]\ntp = [10.0, 12.0]\nhs = [1.0, 2.0]\n[exposure]\n"
        "tpop = 1.0\ntc = 0.5\n[limits]\nlmu_force = 3.0e7\n"
    )
    run_study(read_study(tmp_path / "study.toml"), tmp_path / "study", progress=False)
    names = {p.name for p, *_ in drawn}
    assert "operability.png" in names and any(n.startswith("hs1.5_tp12_") for n in names)
    _assert_clean(drawn)


def test_the_fit_figure_labels_the_kernel_in_its_unit(tmp_path, monkeypatch):
    """The radiation fit's figure: a unit on every axis, h(t) of heave in N/m (N s/m of
    damping per second), no overlap."""
    import floatover_fmu.files as files
    from floatover_fmu.hydro.cache import cached_fit
    from floatover_fmu.hydro.report import plot_fit

    seen = []
    original = files.save_figure

    def check_and_save(fig, path, **kwargs):
        seen.append((fig, figure_problems(fig), [a.get_ylabel() for a in fig.axes]))
        return original(fig, path, **kwargs)

    monkeypatch.setattr(files, "save_figure", check_and_save)
    _db, fit = cached_fit("barge")
    assert plot_fit(fit, tmp_path / "fit.png").stat().st_size > 0
    ((_fig, problems, labels),) = seen
    assert problems == []
    assert labels[2].startswith("h33 [N/m]")


def test_the_mating_figure(tmp_path, drawn):
    """A jacking operation's figure (stroke, each element's total force, the gaps)."""
    from floatover_fmu.models.scenario import Scenario
    from orchestrator.scenario.run import run_scenario

    sc = Scenario(
        "two_body",
        scenario_id="jack",
        operation="mating",
        wave_height=1.0,
        wave_period=10,
        gap=0.1,
        jacking_rate=0.1,
        hold=50,
        end_clearance=0.1,
        lowering_duration=3600,
    )
    rec, summary = run_scenario(sc)
    plotting.plot_run(rec, summary, tmp_path)
    _assert_clean(drawn)
    ((path, fig, _, _),) = drawn
    assert "H = 1 m, T = 10 s" in fig.title
