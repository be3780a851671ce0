"""Continuous-time linear state-space models with several inputs and outputs.

``x' = A x + B u``, ``y = C x + D u`` with A (r, r), B (r, m), C (p, r), D (p, m). The
radiation model of eq. (6) is one (u = the body's velocities, y = the convolution forces,
the radiation force on the body being ``-y``); heave alone is the 1 x 1 case. Kept apart
from the fitting code (:mod:`floatover_fmu.hydro.identification`) so the models read it
without pulling the fit in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StateSpace:
    """``x' = A x + B u``, ``y = C x + D u``.

    Parameters
    ----------
    A : (r, r) array_like
    B : (r, m) array_like
        A 1-D array is one input.
    C : (p, r) array_like
        A 1-D array is one output.
    D : (p, m) array_like or float
        Feedthrough; a scalar is broadcast.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray | float = 0.0

    def __post_init__(self):
        a = np.atleast_2d(np.asarray(self.A, float))
        b = np.asarray(self.B, float)
        b = b.reshape(a.shape[0], -1) if b.ndim < 2 else b
        c = np.asarray(self.C, float)
        c = c.reshape(-1, a.shape[0]) if c.ndim < 2 else c
        d = np.broadcast_to(np.asarray(self.D, float), (c.shape[0], b.shape[1])).copy()
        if a.shape[0] != a.shape[1] or b.shape[0] != a.shape[0] or c.shape[1] != a.shape[0]:
            raise ValueError(
                f"state-space shapes A {a.shape}, B {b.shape}, C {c.shape} do not fit together"
            )
        for name, value in (("A", a), ("B", b), ("C", c), ("D", d)):
            object.__setattr__(self, name, value)

    @property
    def order(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def _squeeze(self, values):
        return values[:, 0, 0] if self.n_inputs == self.n_outputs == 1 else values

    def frequency_response(self, omega) -> np.ndarray:
        """K(j omega) at the frequencies ``omega`` [rad/s]: (n_omega,) for one input and
        output, else (n_omega, p, m)."""
        omega = np.atleast_1d(np.asarray(omega, float))
        pencil = 1j * omega[:, None, None] * np.eye(self.order) - self.A
        x = np.linalg.solve(pencil, np.broadcast_to(self.B, (omega.size, *self.B.shape)))
        return self._squeeze(self.C @ x + self.D)

    def impulse(self, t) -> np.ndarray:
        """Impulse response ``C exp(A t) B`` at times ``t`` (the D part excluded): (n_t,)
        for one input and output, else (n_t, p, m)."""
        t = np.asarray(t, float)
        lam, vec = np.linalg.eig(self.A)
        left = self.C @ vec  # (p, r)
        right = np.linalg.solve(vec, self.B)  # (r, m)
        modes = np.exp(np.outer(t, lam))  # (n_t, r)
        if self.n_inputs == self.n_outputs == 1:
            return np.real(modes @ (left.ravel() * right.ravel()))
        return np.real(np.einsum("tr,pr,rm->tpm", modes, left, right))
