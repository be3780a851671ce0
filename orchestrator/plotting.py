"""Figures from recorded runs: the Fig. 11 panels and Fig. 10/12/13 bifurcation diagrams."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floatover_fmu.files import save_figure
from orchestrator.analysis import impact_map, poincare


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_PANELS = {}


def _panel_axes():
    """This process's one panels figure, its axes labelled once: a batch draws many, and
    making the figure and its axes is a good part of the cost of each."""
    plt = _plt()
    if "fig" not in _PANELS:
        fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
        # a fixed layout: constrained layout costs half of the drawing time of these panels
        fig.subplots_adjust(left=0.085, right=0.985, bottom=0.07, top=0.91, wspace=0.24, hspace=0.3)
        ax[0, 0].set(xlabel="t [s]", ylabel="heave [m]", title="time history")
        ax[0, 1].set(xlabel="t_I mod T [s]", ylabel="velocity at impact [m/s]", title="impact map")
        ax[1, 0].set(xlabel="heave [m]", ylabel="velocity [m/s]", title="Poincare map")
        ax[1, 1].set(xlabel="t [s]", ylabel="force [MN]", title="mating force")
        _PANELS.update(fig=fig, ax=ax)
    fig, ax = _PANELS["fig"], _PANELS["ax"]
    for a in ax.flat:
        for artist in [*a.lines, *a.collections, *a.texts]:
            artist.remove()
        if a.get_legend() is not None:
            a.get_legend().remove()
        a.set_prop_cycle(None)
        a.set_autoscale_on(True)
    return fig, ax


def plot_run(recording, summary: dict, out_dir, *, periods_shown: int = 3) -> Path:
    """Time history, impact map, Poincare map and mating force (the rows of Fig. 11)."""
    s, period = recording.series, recording.period
    shown = s[s.index >= s.index[-1] - periods_shown * period * (summary["period_m"] or 1)]
    fig, ax = _panel_axes()
    fig.suptitle(f"{summary['scenario_id']}: {summary['motion']} (T = {period:.4g} s)")
    a = ax[0, 0]
    a.plot(shown.index, shown["z_impact"], label="impacting body")
    if "z_deck" in s:
        a.plot(shown.index, shown["z"], "--", label="barge")
    a.axhline(0.0, color="gray", lw=0.5)
    imap = impact_map(recording.events, period)
    a = ax[0, 1]
    for kind, marker in (("penetration", "o"), ("separation", "x")):
        sel = imap[imap["kind"] == kind]
        a.plot(sel["phase"] * period, sel["v"], marker, ms=4, label=kind)
    a = ax[1, 0]
    a.plot(s["z_impact"], s["v_impact"], lw=0.4, color="0.6", label="phase trajectory")
    pts = np.asarray(summary["poincare"])
    a.plot(pts[:, 0], pts[:, 1], "o", color="C3", ms=5, label="Poincare (phi = 0.75 T)")
    a = ax[1, 1]
    a.plot(shown.index, shown["lmu_force"] / 1e6, label="LMU mating force")
    if "dsu_force" in s:
        a.plot(shown.index, shown["dsu_force"] / 1e6, label="DSU force")
    for a in ax.flat:
        a.relim()
        a.autoscale_view()
        lo, hi = a.get_ylim()
        a.set_ylim(lo, hi + 0.22 * (hi - lo))  # room for the legend above the data
        a.legend(fontsize=8, loc="upper right", ncols=2)
    ax[0, 1].set_xlim(0, period)
    return save_figure(fig, Path(out_dir) / f"{summary['scenario_id']}.png", dpi=110)


#: how a swept scenario column reads on an axis (its unit is the column's)
NAMES = {
    "wave_period": "wave period T",
    "wave_height": "wave height H",
    "force_amplitude": "force amplitude f",
    "omega": "forcing frequency omega",
    "k_lmu": "LMU stiffness K_LMU",
    "k_dsu": "DSU stiffness K_DSU",
    "dsu_damping_ratio": "DSU damping ratio mu",
    "gap": "LMU gap g",
    "wave_phase": "wave phase theta",
    "m_deck": "deck mass M_D",
}


def axis_label(column: str) -> str:
    """``"wave period T [s]"`` for ``wave_period``: a name and the column's unit."""
    from orchestrator.scenarios import COLUMNS

    unit = COLUMNS[column].unit if column in COLUMNS else ""
    name = NAMES.get(column, column.replace("_", " "))
    return f"{name} [{unit}]" if unit else name


def plot_bifurcation(results, sweep: str, path, *, phase: float = 0.75) -> Path:
    """Impact velocities and Poincare displacements against a swept scenario column.

    ``results`` is a list of ``(row, recording, summary)``.
    """
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.07, top=0.95, hspace=0.08)
    for row, rec, summ in results:
        x = float(row[sweep])
        pen = rec.events[rec.events["kind"] == "penetration"]
        a1.plot(np.full(len(pen), x), pen["v"], ".", color="C0", ms=3)
        pts = poincare(rec.series, rec.period, phase)
        a2.plot(np.full(len(pts), x), pts[:, 0], ".", color="C1", ms=3)
        a2.annotate(
            summ["motion"],
            (x, pts[:, 0].max()),
            fontsize=6,
            rotation=90,
            textcoords="offset points",
            xytext=(0, 6),
            ha="center",
        )
    label = axis_label(sweep)
    a1.set(ylabel="impact velocity [m/s]", title=f"bifurcation diagram over the {label}")
    a2.set(xlabel=label, ylabel=f"Poincare displacement at phi = {phase:g} T [m]")
    path = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
