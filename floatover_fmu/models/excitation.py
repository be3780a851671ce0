"""Wave excitation as a list of components: the one definition of the wave force.

A component k has an angular frequency omega_k [rad/s], an elevation amplitude a_k [m]
and an elevation phase p_k [rad], so that the elevation at the database's origin is

    eta(t) = sum_k a_k cos(omega_k t + p_k),

and a complex excitation per unit amplitude X_ik [N/m] for each degree of freedom i,
in capytaine's exp(-i omega t) convention. The force on DOF i is

    F_i(t) = sum_k a_k |X_ik| cos(omega_k t + p_k - arg X_ik)
           = sum_k a_k (Re X_ik c_k(t) + Im X_ik s_k(t)),

with c_k = cos(omega_k t + p_k) and s_k = sin(omega_k t + p_k). Those two functions of
each component, and a constant 1, are the forcing states of the exact solver
(:func:`floatover_fmu.models.piecewise.augment`): c_k' = -omega_k s_k, s_k' = omega_k c_k.
So the solver stays exact for any number of components, at a cost linear in their number.

The paper's regular wave keeps its convention exactly: ``f sin(omega t + theta)`` with
``f = |X(omega)| H / 2``, the phase of X ignored. It is the one component with
a = H / 2, p = theta and X = i |X| (a force phase of theta - pi/2):
:meth:`WaveExcitation.regular`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from floatover_fmu.errors import ExcitationError, FloatoverError  # noqa: F401 - re-exported


def excitation_per_unit_amplitude(db, omega) -> tuple[np.ndarray, np.ndarray]:
    """|X(omega)| [N/m] and arg X(omega) [rad] of the database's heave excitation per unit
    wave amplitude, in capytaine's exp(-i omega t) convention: the one place X is read.

    Between the database's frequencies X is interpolated with the travel phase removed
    (:func:`floatover_fmu.hydro.interpolation.interpolate`); the magnitude is what the
    paper's regular wave takes (``f = |X| H / 2``). An ExcitationError names the database
    when it holds no excitation.
    """
    from floatover_fmu.hydro.interpolation import interpolate

    if db.excitation_force is None:
        raise ExcitationError(f"{db.source} has no excitation_force; give force_amplitude")
    omega = np.asarray(omega, float)
    lo, hi = float(db.omega[0]), float(db.omega[-1])
    outside = omega[(omega < lo * (1 - 1e-12)) | (omega > hi * (1 + 1e-12))]
    if outside.size:  # the data end there: never extrapolate an excitation
        w = float(outside[0])
        raise ExcitationError(
            f"wave frequency omega = {w:.6g} rad/s (T = {2 * np.pi / w:.6g} s) is outside "
            f"{db.source}'s range {lo:g} to {hi:g} rad/s (T = {2 * np.pi / hi:.4g} to "
            f"{2 * np.pi / lo:.4g} s)"
        )
    x = interpolate(db.omega, np.asarray(db.excitation_force), omega, db.g).reshape(omega.shape)
    return np.abs(x), np.angle(x)


@dataclass(frozen=True)
class WaveExcitation:
    """Wave components and their excitation.

    Attributes
    ----------
    omega : (K,) ndarray
        Angular frequencies [rad/s], > 0.
    amplitude : (K,) ndarray
        Elevation amplitudes a_k [m] (or, for a force given directly, 1).
    phase : (K,) ndarray
        Elevation phases p_k [rad].
    X : (K, n_dof) complex ndarray
        Excitation per unit amplitude of each DOF [N/m] (capytaine's convention).
    """

    omega: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    X: np.ndarray

    def __post_init__(self):
        omega = np.atleast_1d(np.asarray(self.omega, float))
        amplitude = np.atleast_1d(np.asarray(self.amplitude, float))
        phase = np.atleast_1d(np.asarray(self.phase, float))
        x = np.asarray(self.X, complex)
        x = (
            x.reshape(omega.size, -1)
            if omega.size
            else np.zeros((0, x.shape[1] if x.ndim == 2 else 1), complex)
        )
        if not (omega.shape == amplitude.shape == phase.shape):
            raise ExcitationError("omega, amplitude and phase must have one entry per component")
        for name, values in (("omega", omega), ("amplitude", amplitude), ("phase", phase)):
            if not np.all(np.isfinite(values)):
                raise ExcitationError(f"wave component {name}={values.tolist()} must be finite")
        if np.any(omega <= 0):
            raise ExcitationError(f"wave component omega={omega.tolist()} must be > 0 rad/s")
        if np.any(amplitude < 0):
            raise ExcitationError(f"wave component amplitude={amplitude.tolist()} must be >= 0")
        if not np.all(np.isfinite(x)):
            raise ExcitationError("wave component excitation X must be finite")
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "amplitude", amplitude)
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "X", x)

    # -- constructors ---------------------------------------------------------------------
    @classmethod
    def regular(cls, height, omega, phase, x_magnitude) -> WaveExcitation:
        """The paper's regular wave: force ``|X| H / 2 sin(omega t + phase)`` [N]."""
        return cls([omega], [height / 2.0], [phase], [[1j * x_magnitude]])

    @classmethod
    def harmonic_force(cls, amplitude, omega, phase=0.0) -> WaveExcitation:
        """A harmonic force ``amplitude sin(omega t + phase)`` [N] given directly."""
        if not np.isfinite(amplitude) or amplitude < 0:
            raise ExcitationError(f"force_amplitude={amplitude!r} must be finite and >= 0")
        return cls([omega], [1.0], [phase], [[1j * amplitude]])

    @classmethod
    def from_database(cls, db, omega, amplitude, phase) -> WaveExcitation:
        """Components of given elevation (capytaine's convention) on a database's body."""
        omega = np.atleast_1d(np.asarray(omega, float))
        magnitude, angle = excitation_per_unit_amplitude(db, omega)
        return cls(omega, amplitude, phase, (magnitude * np.exp(1j * angle))[:, None])

    @classmethod
    def none(cls) -> WaveExcitation:
        """No wave: no component, only the constant forcing state."""
        return cls([], [], [], np.zeros((0, 1)))

    # -- what the solver and the units read ---------------------------------------------
    @property
    def n_components(self) -> int:
        return self.omega.size

    @property
    def n_states(self) -> int:
        """Forcing states: (c_k, s_k) per component and the constant 1."""
        return 2 * self.omega.size + 1

    def states(self, t) -> np.ndarray:
        """``[c_1, s_1, ..., c_K, s_K, 1]`` at time t [s]."""
        wt = self.omega * t + self.phase
        out = np.empty(self.n_states)
        out[0:-1:2], out[1:-1:2], out[-1] = np.cos(wt), np.sin(wt), 1.0
        return out

    def states_many(self, t) -> np.ndarray:
        """:meth:`states` at each of the times t (N,) [s]: (N, n_states)."""
        wt = np.multiply.outer(np.asarray(t, float), self.omega) + self.phase
        out = np.empty((wt.shape[0], self.n_states))
        out[:, 0:-1:2], out[:, 1:-1:2], out[:, -1] = np.cos(wt), np.sin(wt), 1.0
        return out

    def coefficients(self, dof=0) -> np.ndarray:
        """The row that maps the forcing states to the force on ``dof`` [N]."""
        x = self.X[:, dof]
        row = np.zeros(self.n_states)
        row[0:-1:2] = self.amplitude * x.real
        row[1:-1:2] = self.amplitude * x.imag
        return row

    def generator(self) -> np.ndarray:
        """The forcing states' own block: c_k' = -omega_k s_k, s_k' = omega_k c_k, 1' = 0."""
        n = self.n_states
        m = np.zeros((n, n))
        k = np.arange(self.omega.size)
        m[2 * k, 2 * k + 1] = -self.omega
        m[2 * k + 1, 2 * k] = self.omega
        return m

    def force(self, t, dof=0):
        """F(t) [N] on ``dof`` at times t [s]."""
        t = np.asarray(t, float)
        x = self.X[:, dof]
        arg = np.multiply.outer(t, self.omega) + self.phase - np.angle(x)
        return (np.cos(arg) * (self.amplitude * np.abs(x))).sum(axis=-1) + 0.0 * t

    def phasors(self, dof=0) -> np.ndarray:
        """Complex force amplitudes phi_k [N] with ``F(t) = Re sum_k phi_k exp(i omega_k t)``:
        ``a_k conj(X_k) exp(i p_k)``."""
        return self.amplitude * np.conj(self.X[:, dof]) * np.exp(1j * self.phase)

    def elevation(self, t):
        """eta(t) [m] at the database's origin (for a force given directly, the
        components' amplitudes are not elevations)."""
        t = np.asarray(t, float)
        return np.cos(np.multiply.outer(t, self.omega) + self.phase) @ self.amplitude

    def nominal_force(self, dof=0) -> float:
        """The sum of the components' force amplitudes [N]: a bound of |F(t)|."""
        return float(np.sum(self.amplitude * np.abs(self.X[:, dof])))


@dataclass(frozen=True)
class RampedExcitation:
    """A wave with a ramp: the forcing states of ``wave`` with ``tau = t - start`` [s]
    (``tau' = 1``) inserted before the constant, at ``ramp_index``. A model writes what the
    ramp drives (a jack's stroke, a ballast weight) into its generator's ramp column; the
    exact solver solves the ramp in closed form
    (:class:`~floatover_fmu.models.multicontact.MultiContactSystem`)."""

    wave: WaveExcitation
    start: float

    def __getattr__(self, name):  # omega, amplitude, phase, X, elevation, force, ...
        return getattr(self.wave, name)

    @property
    def n_states(self) -> int:
        return self.wave.n_states + 1

    @property
    def ramp_index(self) -> int:
        """The ramp's index among the forcing states (before the constant)."""
        return self.n_states - 2

    def _insert(self, values, at_ramp):
        return np.insert(values, values.shape[-1] - 1, at_ramp, axis=-1)

    def states(self, t) -> np.ndarray:
        return self._insert(self.wave.states(t), t - self.start)

    def states_many(self, t) -> np.ndarray:
        return self._insert(self.wave.states_many(t), np.asarray(t, float) - self.start)

    def coefficients(self, dof=0) -> np.ndarray:
        return self._insert(self.wave.coefficients(dof), 0.0)

    def generator(self) -> np.ndarray:
        n = self.n_states
        m = np.zeros((n, n))
        m[: n - 2, : n - 2] = self.wave.generator()[:-1, :-1]
        m[n - 2, n - 1] = 1.0  # tau' = 1
        return m


def format_components(omega, amplitude, phase) -> str:
    """``omega,amplitude,phase`` per component, ``;``-separated, at full precision (the
    Barge FMU's ``wave_components`` parameter); :func:`parse_components` reads it."""
    return ";".join(
        f"{float(w)!r},{float(a)!r},{float(p)!r}"
        for w, a, p in zip(np.ravel(omega), np.ravel(amplitude), np.ravel(phase), strict=True)
    )


def parse_components(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(omega, amplitude, phase)`` from ``"w,a,p;w,a,p"``; ExcitationError naming the bad
    entry otherwise."""
    rows = [r for r in (text or "").replace("\n", ";").split(";") if r.strip()]
    if not rows:
        raise ExcitationError("wave_components is empty; expected 'omega,amplitude,phase;...'")
    values = []
    for i, row in enumerate(rows, 1):
        parts = row.split(",")
        try:
            if len(parts) != 3:
                raise ValueError
            values.append([float(p) for p in parts])
        except ValueError:
            raise ExcitationError(
                f"wave_components entry {i} {row.strip()!r}: expected 'omega,amplitude,phase'"
            ) from None
    omega, amplitude, phase = np.array(values).T
    return omega, amplitude, phase
