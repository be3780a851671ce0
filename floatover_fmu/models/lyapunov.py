"""Largest Lyapunov exponent of a forced piecewise-linear system (Benettin's method).

A reference and a perturbed trajectory are advanced together one forcing period at
a time with the exact solver; after each period the separation (in the physical
states, each scaled by its range over the reference orbit) is measured and the
perturbed state is pulled back along it to the initial distance ``d0``. The
exponent is the mean of ``log(d / d0)`` per unit time. Positive values indicate
chaos; for a stable periodic orbit the estimate is negative.

Reference: Benettin, G., Galgani, L., Giorgilli, A., Strelcyn, J.-M. (1980).
Lyapunov characteristic exponents for smooth dynamical systems. Meccanica 15.
"""

from __future__ import annotations

import numpy as np

from floatover_fmu.models.piecewise import PiecewiseLinearSystem


def largest_lyapunov(
    system: PiecewiseLinearSystem,
    x0,
    period: float,
    h: float,
    *,
    periods: int = 300,
    transient: int = 50,
    d0: float = 1e-8,
) -> float:
    """Estimate of the largest Lyapunov exponent [1/s] from ``x0``.

    The physical state's first two entries (displacement, velocity) define the scale of
    the separation; the others are scaled by the same norm.
    """
    n_steps = int(round(period / h))
    step_time = n_steps * h
    traj = system.simulate(x0, transient * step_time, h)
    x = traj.x[-1].copy()
    scale = np.maximum(np.ptp(traj.x[len(traj.x) // 2 :], axis=0), 1e-12)
    rng = np.random.default_rng(0)
    u = rng.normal(size=x.size)
    u /= np.linalg.norm(u)
    y = x + d0 * scale * u
    t = transient * step_time
    total = 0.0
    for _ in range(periods):
        xa = system.simulate(x, t + step_time, h, t0=t).x[-1]
        ya = system.simulate(y, t + step_time, h, t0=t).x[-1]
        sep = (ya - xa) / scale
        d = np.linalg.norm(sep)
        if d == 0.0:
            return -np.inf
        total += np.log(d / d0)
        x, y = xa, xa + d0 * scale * sep / d
        t += step_time
    return total / (periods * step_time)
