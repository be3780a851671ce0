"""Figures from recorded runs: the Fig. 11 panels and Fig. 10/12/13 bifurcation diagrams."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.analysis import impact_map, poincare


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_run(recording, summary: dict, out_dir, *, periods_shown: int = 3) -> Path:
    """Time history, impact map, Poincare map and mating force (the rows of Fig. 11)."""
    plt = _plt()
    s, period = recording.series, recording.period
    shown = s[s.index >= s.index[-1] - periods_shown * period * (summary["period_m"] or 1)]
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True)
    title = f"{summary['scenario_id']}: {summary['motion']} (T = {period:.4g} s)"
    fig.suptitle(title)
    a = ax[0, 0]
    a.plot(shown.index, shown["z_impact"], label="impacting body")
    if "z_deck" in s:
        a.plot(shown.index, shown["z"], "--", label="barge")
    a.axhline(0.0, color="gray", lw=0.5)
    a.set(xlabel="t [s]", ylabel="heave [m]", title="time history")
    a.legend(fontsize=8)
    imap = impact_map(recording.events, period)
    a = ax[0, 1]
    for kind, marker in (("penetration", "o"), ("separation", "x")):
        sel = imap[imap["kind"] == kind]
        a.plot(sel["phase"] * period, sel["v"], marker, ms=4, label=kind)
    a.set(
        xlabel="t_I mod T [s]",
        ylabel="velocity at impact [m/s]",
        title="impact map",
        xlim=(0, period),
    )
    a.legend(fontsize=8)
    a = ax[1, 0]
    a.plot(s["z_impact"], s["v_impact"], lw=0.4, color="0.6", label="phase trajectory")
    pts = np.asarray(summary["poincare"])
    a.plot(pts[:, 0], pts[:, 1], "o", color="C3", ms=5, label="Poincare (phi = 0.75 T)")
    a.set(xlabel="heave [m]", ylabel="velocity [m/s]", title="Poincare map")
    a.legend(fontsize=8)
    a = ax[1, 1]
    a.plot(shown.index, shown["lmu_force"] / 1e6, label="LMU mating force")
    if "dsu_force" in s:
        a.plot(shown.index, shown["dsu_force"] / 1e6, label="DSU force")
    a.set(xlabel="t [s]", ylabel="force [MN]", title="mating force")
    a.legend(fontsize=8)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{summary['scenario_id']}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_bifurcation(results, sweep: str, path, *, phase: float = 0.75) -> Path:
    """Impact velocities and Poincare displacements against a swept scenario column.

    ``results`` is a list of ``(row, recording, summary)``.
    """
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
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
    a1.set(ylabel="impact velocity [m/s]", title=f"bifurcation diagram over {sweep}")
    a2.set(xlabel=sweep, ylabel=f"Poincare displacement at phi = {phase:g} T [m]")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
