"""Fit report of a radiation model: JSON summary and the comparison figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floatover_fmu.hydro.identification import RadiationFit


def fit_summary(fit: RadiationFit) -> dict:
    """JSON-ready summary: the chosen fit's report plus one row per order tried."""
    out = fit.report.as_dict()
    out["database"] = fit.database.source
    out["name"] = fit.database.name
    out["normalisation"] = (
        "B_max_rel_err: max|B_model-B_data| / max B_data; A_max_rel_err: "
        "max|A_model-A_data| / max|A_data-A_inf|; over omega <= cutoff"
    )
    out["orders"] = [
        {
            k: r.as_dict()[k]
            for k in (
                "order",
                "irf_r2",
                "B_max_rel_err",
                "A_max_rel_err",
                "stable",
                "passive",
                "passivity_enforced",
            )
        }
        for r in fit.table
    ]
    return out


def plot_fit(fit: RadiationFit, path: str | Path) -> Path:
    """Write a PNG with A(w), B(w) (data against model) and h(t) (eq. 5 against model)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    db, rep, model = fit.database, fit.report, fit.model
    w_plot = np.linspace(db.omega[0], db.omega[-1] * 1.3, 600)
    k = model.frequency_response(w_plot)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 9.5), constrained_layout=True)
    ax = axes[0]
    ax.plot(db.omega, db.added_mass, "o", ms=3, label="BEM data")
    ax.plot(w_plot, rep.A_inf + k.imag / w_plot, "-", label=f"state-space model, order {rep.order}")
    ax.axhline(
        rep.A_inf, color="gray", ls=":", label=f"A(inf) = {rep.A_inf:.4g} kg ({rep.A_inf_source})"
    )
    ax.set(
        xlabel="omega [rad/s]",
        ylabel="A33 [kg]",
        title=f"{db.name}: added mass (max error {rep.A_max_rel_err:.2%})",
    )
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(db.omega, db.radiation_damping, "o", ms=3, label="BEM data")
    tail_w = np.linspace(rep.cutoff, w_plot[-1], 100)
    ax.plot(
        tail_w,
        fit.irf.tail(tail_w),
        "--",
        color="C2",
        label=f"tail beta w^-{rep.tail_exponent:.2f} (eq. 5)",
    )
    ax.plot(w_plot, k.real, "-", color="C1", label="state-space model")
    ax.axvline(rep.cutoff, color="gray", ls=":", label=f"cut-off {rep.cutoff:g} rad/s")
    ax.set(
        xlabel="omega [rad/s]",
        ylabel="B33 [N s/m]",
        title=f"radiation damping (max error {rep.B_max_rel_err:.2%})",
    )
    ax.legend(fontsize=8)
    ax = axes[2]
    t_fine = np.linspace(0, fit.irf.t[-1], 800)
    ax.plot(fit.irf.t, fit.irf.h, "o", ms=3, label="h(t), eq. (5)")
    ax.plot(
        t_fine, model.impulse(t_fine), "-", label=f"model impulse response, R^2 = {rep.irf_r2:.5f}"
    )
    ax.set(xlabel="t [s]", ylabel="h33 [N/m] (N s/m per s)", title="impulse response function")
    ax.legend(fontsize=8)
    from floatover_fmu.files import save_figure

    path = save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path
