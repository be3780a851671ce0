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

:func:`interpolation_error` estimates what the spline misses, from the data alone: the
spline through every second frequency, at the frequencies it skips, is off by ``E``; the
spline's error goes as the fourth power of the step, so at the database's own step it is
about ``E / 16``. Between two frequencies the estimate is the larger of theirs. With the
shipped barge's grid halved (0.1 rad/s), against direct capytaine solves half-way between
its frequencies (the test fixture), it flags 34 of the 37 errors above 1 % and its median
over the error found is 0.98. It assumes the data resolved: where the phase turns by much of
a cycle per step (T = 3.5 s on the shipped grid: 4.5 % found, 0.65 % estimated) it reads
low. :func:`check_resolution` warns, in one
line naming the period and the heading, when it is above 1 % of the force (or of a tenth of
the DOF's largest force, where the force is small).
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


def _shifted(grid, column, g):
    """``(s, Y)``: the travel shift of a column and the column with it removed."""
    s = travel_shift(grid, column, g)
    return s, column * np.exp(-1j * grid**2 / g * s)


def interpolate(omega_grid, x_grid, omega, g) -> np.ndarray:
    """``X(omega)`` from ``x_grid`` (n_omega, ...) complex at ``omega_grid`` [rad/s]: each
    column (a DOF, a heading) with its own travel shift (:func:`travel_shift`). ``omega``
    must lie within the grid (the callers refuse anything else)."""
    grid = np.asarray(omega_grid, float)
    data = np.asarray(x_grid, complex)
    omega = np.atleast_1d(np.asarray(omega, float))
    flat = data.reshape(grid.size, -1)
    out = np.empty((omega.size, flat.shape[1]), complex)
    k = omega**2 / g
    for j in range(flat.shape[1]):
        s, y = _shifted(grid, flat[:, j], g)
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


#: the estimated interpolation error above which a run warns (a fraction of the force)
RESOLUTION_LIMIT = 0.01


def _at_grid(grid, y) -> np.ndarray:
    """The spline's error at each of ``grid``'s points, estimated (see the module)."""
    n = grid.size
    e = np.full(n, np.nan)
    for start in (0, 1):
        keep = np.arange(start, n, 2)
        if keep.size < 4:
            return np.zeros(n)  # too few points to tell: no estimate
        skipped = np.arange(keep[0] + 1, keep[-1], 2)
        e[skipped] = np.abs(spline(grid[keep], y[keep], grid[skipped]) - y[skipped]) / 16.0
    e[0], e[-1] = e[1], e[-2]  # the ends are never skipped: their neighbours' estimates
    return e


def interpolation_error(omega_grid, x_grid, omega, g) -> np.ndarray:
    """The estimated error |X - X_true| of :func:`interpolate` at ``omega``, in the force's
    units, per column (same shape as :func:`interpolate`'s result); zero at the database's
    own frequencies."""
    grid = np.asarray(omega_grid, float)
    data = np.asarray(x_grid, complex)
    omega = np.atleast_1d(np.asarray(omega, float))
    flat = data.reshape(grid.size, -1)
    i = np.clip(np.searchsorted(grid, omega, side="right") - 1, 0, grid.size - 2)
    on_grid = np.isclose(grid[i], omega, rtol=0, atol=1e-12) | np.isclose(
        grid[i + 1], omega, rtol=0, atol=1e-12
    )
    out = np.zeros((omega.size, flat.shape[1]))
    for j in range(flat.shape[1]):
        e = _at_grid(grid, _shifted(grid, flat[:, j], g)[1])
        out[:, j] = np.where(on_grid, 0.0, np.maximum(e[i], e[i + 1]))
    return out.reshape((omega.size, *data.shape[1:]))


def check_resolution(
    source, omega_grid, x_grid, omega, g, *, heading, dofs=("Heave",), amplitude=None, scale=None
) -> float:
    """Warn in one line when the excitation interpolated at ``omega`` [rad/s] is estimated
    more than :data:`RESOLUTION_LIMIT` off, naming the period, the heading [deg] and the
    DOF; returns the largest relative estimate.

    ``x_grid`` is the excitation at the heading, (n_omega,) or (n_omega, n_dof); the error is
    relative to the force at ``omega`` or to a tenth of ``scale`` (the DOF's largest force,
    over the headings; default: over this heading), whichever is larger. With ``amplitude``
    (the components' wave amplitudes) the components below a tenth of the largest are not
    checked: they carry less than 1 % of the sea's energy each."""
    import warnings
    from pathlib import Path

    omega = np.atleast_1d(np.asarray(omega, float))
    data = np.asarray(x_grid, complex).reshape(len(omega_grid), -1)
    if amplitude is not None:
        amplitude = np.abs(np.atleast_1d(np.asarray(amplitude, float)))
        omega = omega[amplitude >= 0.1 * amplitude.max()] if amplitude.size else omega[:0]
    if omega.size == 0:
        return 0.0
    error = interpolation_error(omega_grid, data, omega, g)
    force = np.abs(interpolate(omega_grid, data, omega, g))
    scale = np.abs(data).max(axis=0) if scale is None else np.asarray(scale, float)
    relative = error / np.maximum(np.maximum(force, 0.1 * scale), np.finfo(float).tiny)
    k, j = np.unravel_index(int(np.argmax(relative)), relative.shape)
    worst = float(relative[k, j])
    if worst > RESOLUTION_LIMIT:
        warnings.warn(
            f"{Path(str(source)).name}: the wave force between its frequencies is estimated "
            f"{100 * worst:.2g} % off at T = {2 * np.pi / omega[k]:.4g} s, heading "
            f"{float(heading):g} deg ({dofs[j]}); a database with more frequencies there "
            "(floatover hydro make --omega) brings it down",
            stacklevel=2,  # the caller's line: said once however often it is reached
        )
    return worst
