"""The wave excitation between a database's frequencies.

A long hull's excitation turns fast in phase with frequency: the incident wave reaches its
parts at different times, and the force on them adds with the phase ``k (x cos beta + y
sin beta)`` of each. On the shipped 198 m barge in head seas the heave force turns 50 to
100 deg between database frequencies (0.05 rad/s apart) at periods under 10 s, and its
magnitude goes through the minima of a long hull's force; interpolated linearly in
magnitude and phase it was off by up to 8 % half-way between them.

:func:`interpolate` removes the travel phase first: for each DOF (and heading) the shift
``s`` [m] that makes ``Y(omega) = X(omega) exp(-i k(omega) s)`` turn least between the
database's frequencies (the sum of ``|Y_j+1 - Y_j|^2``, over shifts whose phase step stays
under pi at the top frequency), with the deep-water wave number ``k = omega^2 / g``; then
interpolates ``Y`` by a cubic spline (not-a-knot ends, as scipy's ``CubicSpline``), in its
real and imaginary parts (smooth where the magnitude and phase are not: through a minimum
of the magnitude the phase jumps), and puts the travel phase back. At the database's
frequencies it returns the data. The spline is written here (a few lines of numpy: one
small linear solve) rather than taken from ``scipy.interpolate``, whose import would cost
every run that reads a cached fit; it equals ``CubicSpline`` to round-off (a test holds
it there). The cubic through the four nearest frequencies alone was worse: 1.6 % off in
heave at T = 6 s, against the spline's 0.5 %.
"""

from __future__ import annotations

import numpy as np

#: shifts tried per metre of the largest one (a 0.25 m resolution)
_PER_METRE = 4.0


def travel_shift(omega, x, g) -> float:
    """The shift s [m] of least turning of ``x exp(-i omega^2 s / g)`` over ``omega``."""
    omega = np.asarray(omega, float)
    x = np.asarray(x, complex)
    if omega.size < 3 or not np.any(x):
        return 0.0
    k = omega**2 / g
    largest = np.pi / np.max(np.diff(k))  # the phase step at the top stays under pi
    n = int(min(2 * largest * _PER_METRE, 20_000)) | 1
    shifts = np.linspace(-largest, largest, n)
    turned = np.empty(n)
    for start in range(0, n, 1024):  # (block, omega) at a time: bounded memory
        s = shifts[start : start + 1024]
        y = x[None, :] * np.exp(-1j * np.outer(s, k))
        turned[start : start + 1024] = np.sum(np.abs(np.diff(y, axis=1)) ** 2, axis=1)
    return float(shifts[int(np.argmin(turned))])


def spline(grid, y, omega):
    """The not-a-knot cubic spline of the (complex) values ``y`` at ``grid`` (at least 4
    strictly increasing points), at ``omega``: the second derivatives M solve the
    tridiagonal continuity equations, with the third derivative continuous at the second
    and the last-but-one points."""
    n = grid.size
    h = np.diff(grid)
    a = np.zeros((n, n))
    rhs = np.zeros(n, complex)
    slope = np.diff(y) / h
    for i in range(1, n - 1):
        a[i, i - 1 : i + 2] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6.0 * (slope[i] - slope[i - 1])
    a[0, :3] = h[1], -(h[0] + h[1]), h[0]
    a[-1, -3:] = h[-1], -(h[-2] + h[-1]), h[-2]
    m = np.linalg.solve(a, rhs)
    i = np.clip(np.searchsorted(grid, omega, side="right") - 1, 0, n - 2)
    hi, left, right = h[i], omega - grid[i], grid[i + 1] - omega
    return (
        m[i] * right**3 / (6 * hi)
        + m[i + 1] * left**3 / (6 * hi)
        + (y[i] / hi - m[i] * hi / 6) * right
        + (y[i + 1] / hi - m[i + 1] * hi / 6) * left
    )


def interpolate(omega_grid, x_grid, omega, g) -> np.ndarray:
    """``X(omega)`` from ``x_grid`` (n_omega, ...) complex at ``omega_grid`` [rad/s]: each
    column (a DOF, a heading) with its own travel shift (:func:`travel_shift`). ``omega``
    must lie within the grid (the callers refuse anything else)."""
    grid = np.asarray(omega_grid, float)
    data = np.asarray(x_grid, complex)
    omega = np.atleast_1d(np.asarray(omega, float))
    flat = data.reshape(grid.size, -1)
    out = np.empty((omega.size, flat.shape[1]), complex)
    k_grid, k = grid**2 / g, omega**2 / g
    for j in range(flat.shape[1]):
        s = travel_shift(grid, flat[:, j], g)
        y = flat[:, j] * np.exp(-1j * k_grid * s)
        if grid.size >= 4:
            value = spline(grid, y, omega)
        else:
            value = np.interp(omega, grid, y.real) + 1j * np.interp(omega, grid, y.imag)
        out[:, j] = value * np.exp(1j * k * s)
    # at the database's own frequencies: the data, not the round-off of the shift
    at = np.searchsorted(grid, omega)
    exact = (at < grid.size) & np.isclose(
        grid[np.minimum(at, grid.size - 1)], omega, rtol=0, atol=1e-12
    )
    out[exact] = flat[at[exact]]
    return out.reshape((omega.size, *data.shape[1:]))
