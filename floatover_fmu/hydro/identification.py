"""Radiation state-space model: Kung's realization, then balanced truncation.

The convolution ``mu(t) = int_0^t h(t - tau) v(tau) dtau`` of the Cummins
equation (eq. 1) is replaced by eq. (6),

    z' = A z + B v,    mu = C z + D v,

whose transfer function ``K(jw) = C (jw - A)^-1 B + D`` approximates
``B(w) + j w (A(w) - A(inf))``.

The route is the one of the paper (MATLAB ``imp2ss`` then ``balmr``):

1. Kung's SVD of the Hankel matrix of the samples ``h(k dt)`` gives a
   discrete realization ``h(k dt) = C_d A_d^k B_d`` (:func:`kung`).
2. The discrete model is taken to continuous time by impulse invariance,
   ``A = logm(A_d) / dt``, ``B = B_d``, ``C = C_d``, so that the continuous
   impulse response passes through the samples exactly. ``imp2ss`` uses the
   bilinear transform instead, which warps frequencies by ``tan(w dt/2)``; the
   matrix logarithm has no such error.
3. Square-root balanced truncation to order r (:func:`balanced_truncation`).

Every fit is reported with its accuracy (:class:`FitReport`); a non-passive
fit is made passive by the smallest feedthrough ``D`` that makes
``Re K(jw) >= 0``, and the report says so.

References
----------
Kung, S.Y. (1978). A new identification and model reduction algorithm via
singular value decompositions. 12th Asilomar Conference on Circuits, Systems
and Computers, 705-714.
Kristiansen, E., Egeland, O. (2003). Frequency-dependent added mass in models
for controller design for wave motion damping. IFAC MCMC 2003.
Perez, T., Fossen, T.I. (2008). Time- vs. frequency-domain identification of
parametric radiation force models for marine structures at zero speed.
Modeling, Identification and Control 29(1), 1-19.
Moore, B.C. (1981). Principal component analysis in linear systems. IEEE
Trans. Automatic Control 26(1), 17-32.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import linalg

from floatover_fmu.errors import IdentificationError
from floatover_fmu.hydro.database import HydroDatabase
from floatover_fmu.hydro.irf import (
    ImpulseResponse,
    default_time_grid,
    estimate_added_mass_inf,
    impulse_response,
)
from floatover_fmu.statespace import StateSpace

#: an automatic fit takes the lowest order whose B and A errors are both below this
AUTO_ORDER_TOLERANCE = 0.02
#: the largest order tried with the output matrix refitted in the band, for a matrix
#: kernel no order up to ``max_order`` fits within the tolerance
REFIT_MAX_ORDER = 55
#: the weight of the model's own response outside the data's band in that refit
REFIT_ANCHOR = 0.3


def kung(h, dt, order):
    """Kung's realization of order ``order`` from impulse-response samples.

    Parameters
    ----------
    h : ndarray
        ``h(k dt)`` for k = 0, 1, ... [N/m/s].
    dt : float
        Sampling interval [s].
    order : int
        Realization order (at most half the number of samples).

    Returns
    -------
    A_d, B_d, C_d : ndarray
        With ``h(k dt) ~= C_d A_d^k B_d``.
    singular_values : ndarray
        Hankel singular values of the samples.
    """
    h = np.asarray(h, float)
    m = len(h) // 2
    if not 1 <= order <= m:
        raise IdentificationError(f"order={order} must be between 1 and {m} for {len(h)} samples")
    hankel = linalg.hankel(h[:m], h[m - 1 : 2 * m - 1])
    u, s, vt = linalg.svd(hankel)
    root = np.sqrt(s[:order])
    obs = u[:, :order] * root
    ctrb = root[:, None] * vt[:order]
    a_d = linalg.lstsq(obs[:-1], obs[1:])[0]
    return a_d, ctrb[:, :1], obs[:1, :], s


def to_continuous(a_d, b_d, c_d, dt):
    """Impulse-invariant continuous model: ``A = logm(A_d)/dt``; IdentificationError if none."""
    lam = np.linalg.eigvals(a_d)
    if np.any(np.abs(lam) >= 1.0):
        raise IdentificationError(
            f"discrete realization has {int(np.sum(np.abs(lam) >= 1))} unstable poles"
        )
    if np.any((np.abs(lam.imag) < 1e-12) & (lam.real <= 0)):
        raise IdentificationError(
            "discrete realization has a pole on the negative real axis (no real matrix logarithm)"
        )
    a = linalg.logm(a_d)
    return np.real(a) / dt, np.asarray(b_d, float), np.asarray(c_d, float)


def balanced_truncation(a, b, c, order):
    """Square-root balanced truncation of a stable system to ``order`` states.

    Returns the reduced ``(A, B, C)`` and the Hankel singular values of the full
    system.
    """
    wc = linalg.solve_continuous_lyapunov(a, -b @ b.T)
    wo = linalg.solve_continuous_lyapunov(a.T, -c.T @ c)

    def sqrt_factor(w):
        lam, vec = linalg.eigh(0.5 * (w + w.T))
        return vec * np.sqrt(np.clip(lam, 0.0, None))

    zc, zo = sqrt_factor(wc), sqrt_factor(wo)
    u, hsv, vt = linalg.svd(zo.T @ zc)
    if order > np.sum(hsv > hsv[0] * 1e-14):
        raise IdentificationError(f"order={order} exceeds the numerical rank of the system")
    scale = 1.0 / np.sqrt(hsv[:order])
    t_right = zc @ vt[:order].T * scale
    t_left = (u[:, :order] * scale).T @ zo.T
    return t_left @ a @ t_right, t_left @ b, c @ t_right, hsv


@dataclass
class FitReport:
    """Accuracy of one radiation model against its database.

    ``B_max_rel_err`` is ``max |B_model - B_data|`` over the data frequencies up to
    the cut-off, divided by ``max B_data`` there; ``A_max_rel_err`` is
    ``max |A_model - A_data|`` divided by ``max |A_data - A(inf)|`` (the part
    of the added mass that the model represents). ``irf_r2`` is the coefficient
    of determination of the model's impulse response on the IRF samples.
    """

    order: int
    irf_r2: float
    B_max_rel_err: float
    A_max_rel_err: float
    stable: bool
    passive: bool
    passivity_enforced: bool
    feedthrough_added: float
    poles: list
    A_inf: float
    A_inf_source: str
    hydrostatic_stiffness: float | None
    cutoff: float
    tail_exponent: float
    dt: float
    n_samples: int
    kung_order: int
    notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["poles"] = [[float(p.real), float(p.imag)] for p in self.poles]
        return d


@dataclass(frozen=True)
class RadiationFit:
    """A fitted radiation model, its IRF and its report; ``table`` has one report per order tried."""

    model: StateSpace
    irf: ImpulseResponse
    report: FitReport
    table: list
    database: HydroDatabase


def _passivity_grid(cutoff, poles):
    """Where Re K(jw) is checked: w = 0, a log grid over eight decades, a fine linear grid
    over the data, and a dense grid across each resonance |Im p| +- 5 |Re p|."""
    around = [
        np.linspace(max(0.0, abs(p.imag) - 5 * abs(p.real)), abs(p.imag) + 5 * abs(p.real), 200)
        for p in poles
    ]
    return np.unique(
        np.concatenate(
            [
                [0.0],
                np.geomspace(1e-5 * cutoff, 1e3 * cutoff, 3000),
                np.linspace(0, 3 * cutoff, 3000),
                *around,
            ]
        )
    )


def _evaluate(model, irf, db, a_inf, cutoff, kung_order, a_inf_source):
    keep = db.omega <= cutoff * (1 + 1e-12)
    w, b_data, a_data = db.omega[keep], db.radiation_damping[keep], db.added_mass[keep]
    k = model.frequency_response(w)
    b_err = np.max(np.abs(k.real - b_data)) / np.max(np.abs(b_data))
    a_err = np.max(np.abs(a_inf + k.imag / w - a_data)) / np.max(np.abs(a_data - a_inf))
    h_model = model.impulse(irf.t)
    r2 = 1.0 - np.sum((irf.h - h_model) ** 2) / np.sum((irf.h - irf.h.mean()) ** 2)
    poles = model.poles
    re_min = float(np.min(model.frequency_response(_passivity_grid(cutoff, poles)).real))
    return FitReport(
        order=model.order,
        irf_r2=float(r2),
        B_max_rel_err=float(b_err),
        A_max_rel_err=float(a_err),
        stable=bool(np.all(poles.real < 0)),
        passive=re_min >= 0,
        passivity_enforced=False,
        feedthrough_added=0.0,
        poles=sorted(poles, key=lambda p: (p.real, p.imag)),
        A_inf=float(a_inf),
        A_inf_source=a_inf_source,
        hydrostatic_stiffness=db.hydrostatic_stiffness,
        cutoff=float(cutoff),
        tail_exponent=irf.tail.p,
        dt=irf.dt,
        n_samples=len(irf.t),
        kung_order=kung_order,
    ), re_min


def _enforce_passivity(model, report, re_min, irf, db, cutoff):
    """Add the feedthrough ``D = -min Re K`` and re-evaluate; say what changed."""
    d = -re_min * (1 + 1e-6)
    passive = StateSpace(model.A, model.B, model.C, model.D + d)
    new, _ = _evaluate(
        passive, irf, db, report.A_inf, cutoff, report.kung_order, report.A_inf_source
    )
    new.passivity_enforced, new.feedthrough_added = True, float(d)
    new.passive = True
    peak = float(np.max(db.radiation_damping))
    new.notes.append(
        f"min Re K(jw) was {re_min:.4g} N s/m ({re_min / peak:.2%} of peak B); "
        f"feedthrough D = {d:.4g} N s/m added, B error {report.B_max_rel_err:.4f} "
        f"-> {new.B_max_rel_err:.4f}"
    )
    return passive, new


def _one_blas_thread(fit):
    """``fit`` run with BLAS on one thread: a fit is then the same to the last bit whoever
    makes it first (a run, a test, the command line; the fit cache keeps the first), where
    the threads' order of summation moved it by 1e-13, and a three-hour heave-roll-pitch
    sea, sensitive to its near-grazing contacts, by 9 impacts of 6,700."""

    @functools.wraps(fit)
    def pinned(*args, **kwargs):
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fit(*args, **kwargs)

    return pinned


@_one_blas_thread
def fit_radiation(
    db: HydroDatabase,
    order: int | None = None,
    cutoff: float | None = None,
    *,
    max_order: int = 10,
    tolerance: float = AUTO_ORDER_TOLERANCE,
    added_mass_inf: float | None = None,
    nyquist_factor: float = 6.0,
    max_samples: int = 400,
) -> RadiationFit:
    """Identify the radiation state-space model of a heave database.

    Parameters
    ----------
    db : HydroDatabase
        Frequency-domain data.
    order : int, optional
        Model order; by default the lowest order up to ``max_order`` whose
        ``B_max_rel_err`` and ``A_max_rel_err`` are below ``tolerance`` (else the
        order with the smallest of the larger of the two).
    cutoff : float, optional
        s of eq. (5) [rad/s]; default ``db.default_cutoff``.
    max_order : int
        Highest order the automatic choice tries.
    tolerance : float
        Frequency-domain error the automatic choice accepts.
    added_mass_inf : float, optional
        A(inf) [kg] overriding the database's (see eq. 3a); when neither is
        given it is estimated from eq. (3a).
    """
    cutoff = db.default_cutoff if cutoff is None else float(cutoff)
    db.check_damping(cutoff)
    t = default_time_grid(
        db.omega,
        db.radiation_damping,
        cutoff,
        nyquist_factor=nyquist_factor,
        max_samples=max_samples,
    )
    irf = impulse_response(db.omega, db.radiation_damping, t, cutoff)
    if added_mass_inf is not None:
        a_inf, source = float(added_mass_inf), "override"
    elif db.added_mass_inf is not None:
        a_inf, source = db.added_mass_inf, "database"
    else:
        a_inf, source = estimate_added_mass_inf(db.omega, db.added_mass, irf, cutoff), "eq. (3a)"
    orders = [order] if order is not None else list(range(1, max_order + 1))
    top = max(orders)
    # Kung at a high order, continuous by logm, then balanced truncation to each order
    kung_order = min(len(t) // 2, max(40, 3 * top))
    while True:
        try:
            a_d, b_d, c_d, _ = kung(irf.h, irf.dt, kung_order)
            a, b, c = to_continuous(a_d, b_d, c_d, irf.dt)
            break
        except IdentificationError as exc:
            kung_order -= 1
            if kung_order < top:
                raise IdentificationError(
                    f"{db.source}: no stable realization of order >= {top}"
                    f" from the impulse response ({exc})"
                ) from None
    table, fits = [], []
    for r in orders:
        ar, br, cr, _ = balanced_truncation(a, b, c, r)
        model = StateSpace(ar, br, cr, 0.0)
        report, re_min = _evaluate(model, irf, db, a_inf, cutoff, kung_order, source)
        if not report.passive and report.stable:
            model, report = _enforce_passivity(model, report, re_min, irf, db, cutoff)
        table.append(report)
        fits.append(model)
    if order is not None:
        pick = 0
    else:
        ok = [
            i
            for i, rep in enumerate(table)
            if rep.stable and max(rep.B_max_rel_err, rep.A_max_rel_err) < tolerance
        ]
        stable = [i for i, rep in enumerate(table) if rep.stable] or [0]
        pick = (
            ok[0]
            if ok
            else min(stable, key=lambda i: max(table[i].B_max_rel_err, table[i].A_max_rel_err))
        )
    if not table[pick].stable:
        raise IdentificationError(f"{db.source}: the order-{table[pick].order} model is unstable")
    rep = table[pick]
    if max(rep.B_max_rel_err, rep.A_max_rel_err) >= tolerance:
        rep.notes.append(
            f"misses the {tolerance:.0%} target: B error {rep.B_max_rel_err:.1%}, A error "
            f"{rep.A_max_rel_err:.1%} at order {rep.order} (check the cut-off, A(inf) and "
            "the order)"
        )
    return RadiationFit(fits[pick], irf, rep, table, db)


# -- several DOFs: the kernel matrix --------------------------------------------------------
def kung_block(h, order):
    """Kung's realization of a matrix impulse response ``h`` (N, n, n): the block Hankel
    matrix of the samples, its SVD, and ``h_k ~= C_d A_d^k B_d``. Returns
    ``(A_d, B_d, C_d, singular_values)``."""
    h = np.asarray(h, float)
    n_t, p, m_in = h.shape
    m = n_t // 2
    if not 1 <= order <= m * min(p, m_in):
        raise IdentificationError(f"order={order} is out of range for {n_t} samples")
    # block (r, c) = h[r + c]: rows r*p..., columns c*m_in...
    idx = np.add.outer(np.arange(m), np.arange(m))  # (m, m)
    hankel = h[idx].transpose(0, 2, 1, 3).reshape(m * p, m * m_in)
    u, s, vt = linalg.svd(hankel, full_matrices=False)
    root = np.sqrt(s[:order])
    obs = u[:, :order] * root
    ctrb = root[:, None] * vt[:order]
    a_d = linalg.lstsq(obs[:-p], obs[p:])[0]
    return a_d, ctrb[:, :m_in], obs[:p, :], s


@dataclass
class PairFit:
    """The fit of one kernel entry K_ij: errors of B_ij and of A_ij - A_ij(inf) over the
    data up to the cut-off, relative to ``scale`` (the entry's own peak on the diagonal,
    ``sqrt(peak B_ii peak B_jj)`` off it); ``zero`` when the entry vanishes in the data
    (a symmetry)."""

    influenced: str
    radiating: str
    B_max_rel_err: float
    A_max_rel_err: float
    irf_r2: float
    zero: bool


@dataclass
class MatrixFitReport:
    """Accuracy of a radiation model with several inputs and outputs, entry by entry."""

    order: int
    dofs: list
    pairs: list
    stable: bool
    passive: bool
    passivity_enforced: bool
    min_eigenvalue: float
    feedthrough_added: list
    cutoff: float
    dt: float
    n_samples: int
    kung_order: int
    notes: list = field(default_factory=list)
    #: whether the output matrix was refitted in the data's band (:func:`_refine_in_band`)
    refit_in_band: bool = False

    @property
    def worst(self) -> float:
        """The largest B or A error over the non-zero entries."""
        errs = [max(p.B_max_rel_err, p.A_max_rel_err) for p in self.pairs if not p.zero]
        return max(errs) if errs else 0.0

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class MatrixFit:
    """A fitted radiation model of several DOFs: ``model`` maps the velocities to the
    convolution forces (the radiation force is ``-y``), ``h`` the kernel samples at ``t``."""

    model: StateSpace
    t: np.ndarray
    h: np.ndarray
    report: MatrixFitReport
    table: list
    database: object


def _pair_kernel(omega, damping, t, cutoff):
    """h_ij(t) by eq. (5): a power-law tail of the entry's sign where B_ij keeps one sign
    near the cut-off, no tail where it changes sign there."""
    from floatover_fmu.hydro.irf import Tail, fit_tail

    near = (omega <= cutoff * (1 + 1e-12)) & (omega >= 0.7 * cutoff)
    b = damping[near]
    sign = 1.0 if np.all(b > 0) else (-1.0 if np.all(b < 0) else 0.0)
    if sign:
        tail = fit_tail(omega, sign * damping, cutoff)
        return sign * impulse_response(omega, sign * damping, t, cutoff, tail=tail).h
    no_tail = Tail(cutoff=float(cutoff), beta=0.0, p=2.0, fit_band=(float(cutoff),) * 2)
    return impulse_response(omega, damping, t, cutoff, tail=no_tail).h


def _matrix_passivity(model, cutoff, scale):
    """min over the passivity grid of the eigenvalues of S^-1 (K + K^H) S^-1 / 2."""
    w = _passivity_grid(cutoff, model.poles)
    k = model.frequency_response(w) / np.outer(scale, scale)
    return float(np.min(np.linalg.eigvalsh(0.5 * (k + np.conj(np.swapaxes(k, 1, 2))))))


def _entry_scales(db, keep):
    """Each kernel entry's B and A - A(inf) scales over the data ``keep``: the entry's own
    peak on the diagonal, ``sqrt(peak_ii peak_jj)`` off it (the diagonal's ``sqrt(p p)`` is
    ``p`` exactly)."""
    n = db.n_dofs
    peak_b = np.array([np.max(np.abs(db.radiation_damping[keep, i, i])) for i in range(n)])
    peak_a = np.array(
        [np.max(np.abs(db.added_mass[keep, i, i] - db.added_mass_inf[i, i])) for i in range(n)]
    )
    return np.sqrt(np.outer(peak_b, peak_b)), np.sqrt(np.outer(peak_a, peak_a))


def _evaluate_matrix(model, t, h, db, cutoff, scale, zero, kung_order):
    keep = db.omega <= cutoff * (1 + 1e-12)
    w = db.omega[keep]
    k = model.frequency_response(w)
    h_model = model.impulse(t)
    b_scale, a_scale = _entry_scales(db, keep)
    pairs = []
    for i, di in enumerate(db.dofs):
        for j, dj in enumerate(db.dofs):
            b_data, a_data = db.radiation_damping[keep, i, j], db.added_mass[keep, i, j]
            a_inf = db.added_mass_inf[i, j]
            b_err = np.max(np.abs(k[:, i, j].real - b_data)) / b_scale[i, j]
            a_err = np.max(np.abs(a_inf + k[:, i, j].imag / w - a_data)) / a_scale[i, j]
            hij = h[:, i, j]
            ss = np.sum((hij - hij.mean()) ** 2)
            r2 = 1.0 - np.sum((hij - h_model[:, i, j]) ** 2) / ss if ss > 0 else 1.0
            pairs.append(PairFit(di, dj, float(b_err), float(a_err), float(r2), bool(zero[i, j])))
    lam_min = _matrix_passivity(model, cutoff, scale)
    return MatrixFitReport(
        order=model.order,
        dofs=list(db.dofs),
        pairs=pairs,
        stable=bool(np.all(model.poles.real < 0)),
        passive=lam_min >= 0,
        passivity_enforced=False,
        min_eigenvalue=lam_min,
        feedthrough_added=[0.0] * db.n_dofs,
        cutoff=float(cutoff),
        dt=float(t[1] - t[0]),
        n_samples=len(t),
        kung_order=kung_order,
    )


def _refine_in_band(model, db, cutoff, anchor):
    """The model with its output matrix C refitted (A, B and D kept) by linear least
    squares to the database's ``K(jw) = B(w) + j w (A(w) - A(inf))``, every entry (those
    a symmetry zeroes held at 0), each entry's B and A - A(inf) errors relative to the
    report's scales.

    In the data's band the target is the not-a-knot spline of the data through its
    frequencies, at 20 points a step (so that no lightly damped mode of the model hides
    between two of them); below the lowest frequency and above the cut-off, where the
    database says nothing, the model's own response (the eq. (5) kernel's), with weight
    ``anchor``. The eq. (5) kernel is made from B(w) alone, on the database's grid and
    with a tail beyond the cut-off; its A(w) follows by Kramers-Kronig and can miss the
    database's A(w) where A(w) - A(inf) is small (the shipped barge's sway at 1 rad/s:
    12 % of it), which is what a frequency-domain solve and an RAO use."""
    from floatover_fmu.hydro.interpolation import spline

    keep = db.omega <= cutoff * (1 + 1e-12)
    grid = db.omega[keep]
    n, r = db.n_dofs, model.order
    a_inf = db.added_mass_inf
    data = db.radiation_damping[keep] + 1j * grid[:, None, None] * (db.added_mass[keep] - a_inf)
    w = np.linspace(grid[0], grid[-1], 20 * len(grid))
    target = np.stack(
        [spline(grid, col, w) for col in data.reshape(len(grid), -1).T], axis=1
    ).reshape(len(w), n, n)
    b_scale, a_scale = _entry_scales(db, keep)
    outside = np.concatenate(
        [
            np.geomspace(1e-3 * w.min(), w.min(), 20, endpoint=False),
            np.geomspace(1.02 * cutoff, 30 * cutoff, 60),
        ]
    )

    def columns(omega):  # (jw I - A)^-1 B, whose product with C is K(jw) - D
        pencil = 1j * omega[:, None, None] * np.eye(r) - model.A
        return np.linalg.solve(pencil, np.broadcast_to(model.B, (omega.size, r, n)))

    g_in, g_out = columns(w), columns(outside)
    own = model.C @ g_out + model.D
    c = model.C.copy()
    for i in range(n):
        rows, rhs = [], []
        for j in range(n):  # the entries a symmetry zeroes too: held at their zero
            for g, k, omega, weight in ((g_in, target, w, 1.0), (g_out, own, outside, anchor)):
                sb, sa = weight / b_scale[i, j], weight / (a_scale[i, j] * omega)
                rows += [sb * g[:, :, j].real, sa[:, None] * g[:, :, j].imag]
                rhs += [sb * (k[:, i, j].real - model.D[i, j]), sa * k[:, i, j].imag]
        c[i] = linalg.lstsq(np.vstack(rows), np.concatenate(rhs))[0]
    return StateSpace(model.A, model.B, c, model.D)


@_one_blas_thread
def fit_radiation_matrix(
    db,
    order: int | None = None,
    cutoff: float | None = None,
    *,
    max_order: int = 40,
    tolerance: float = AUTO_ORDER_TOLERANCE,
    max_samples: int = 400,
    refit_max_order: int = REFIT_MAX_ORDER,
) -> MatrixFit:
    """Identify the radiation model of a :class:`~floatover_fmu.hydro.multidof.MultiDofDatabase`.

    Every entry's kernel h_ij(t) comes from eq. (5); the matrix is realised by Kung's
    block-Hankel SVD on kernels scaled by ``s_i = sqrt(max |h_ii|)`` (so that DOFs of
    different units weigh alike), taken to continuous time by the matrix logarithm and
    reduced by balanced truncation. The order is the lowest up to ``max_order`` whose
    entries all fit within ``tolerance``. Passivity is the sign of the eigenvalues of
    ``K(jw) + K(jw)^H``; a non-passive fit gets the smallest feedthrough ``D = d S^2`` (a
    multiple of each DOF's own scale) that makes them >= 0.

    Where no order meets ``tolerance`` (an automatic order only), the fit is tried again
    from the best order up to ``refit_max_order`` with each model's output matrix refitted
    in the data's band (:func:`_refine_in_band`), and the best of both is kept by its worst
    entry error; the report says which (``refit_in_band``). A fit that meets the tolerance
    by the kernel alone is the kernel's fit, unchanged.
    """
    cutoff = db.default_cutoff if cutoff is None else float(cutoff)
    n = db.n_dofs
    diag_grids = [
        default_time_grid(db.omega, db.radiation_damping[:, i, i], cutoff, max_samples=max_samples)
        for i in range(n)
    ]
    dt = min(g[1] - g[0] for g in diag_grids)
    t_end = max(g[-1] for g in diag_grids)
    t = np.arange(int(min(max_samples, np.ceil(t_end / dt) + 1))) * dt
    peak = np.array([np.max(np.abs(db.radiation_damping[:, i, i])) for i in range(n)])
    zero = np.zeros((n, n), bool)
    h = np.zeros((len(t), n, n))
    for i in range(n):
        for j in range(n):
            bij = db.radiation_damping[:, i, j]
            if i != j and np.max(np.abs(bij)) < 1e-6 * np.sqrt(peak[i] * peak[j]):
                zero[i, j] = True  # a symmetry of the hull: no coupling to fit
                continue
            h[:, i, j] = _pair_kernel(db.omega, bij, t, cutoff)
    h = 0.5 * (h + h.transpose(0, 2, 1))  # B is symmetric; so is its kernel
    scale = np.sqrt(np.max(np.abs(np.diagonal(h, axis1=1, axis2=2)), axis=0))
    kernel = (t, h, db, cutoff, scale, zero)
    orders = [order] if order is not None else list(range(1, max_order + 1))
    table, fits = _fit_orders(kernel, orders, tolerance, stop=order is None, refit=False)
    pick = _pick(table, tolerance)
    if pick is None:
        raise IdentificationError(
            f"{db.source}: no stable radiation model up to order {max(orders)}"
        )
    if order is None and table[pick].worst >= tolerance and refit_max_order > table[pick].order:
        more, models = _fit_orders(
            kernel,
            range(table[pick].order, refit_max_order + 1),
            tolerance,
            stop=True,
            refit=True,
        )
        table, fits = table + more, fits + models
        pick = _pick(table, tolerance)
    rep = table[pick]
    if rep.worst >= tolerance:
        rep.notes.append(
            f"misses the {tolerance:.0%} target: worst entry error {rep.worst:.1%} at order "
            f"{rep.order}"
        )
    return MatrixFit(fits[pick], t, h, rep, table, db)


def _pick(table, tolerance):
    """The index of the first stable report within ``tolerance``, else of the stable one
    with the least worst error; None if none is stable."""
    stable = [i for i, rep in enumerate(table) if rep.stable]
    ok = [i for i in stable if table[i].worst < tolerance]
    if ok:
        return ok[0]
    return min(stable, key=lambda i: table[i].worst) if stable else None


def _fit_orders(kernel, orders, tolerance, *, stop, refit):
    """The reports and models of the orders ``orders`` (up to the first within
    ``tolerance`` if ``stop``), from one Kung realisation of the scaled kernel (of order
    ``max(60, 3 * the largest)``, lowered while it is unstable), reduced by balanced
    truncation, each refitted in the band if ``refit``, made passive."""
    t, h, db, cutoff, scale, zero = kernel
    n = db.n_dofs
    hs = h / np.outer(scale, scale)
    orders = list(orders)
    top = max(orders)
    kung_order = min(len(t) // 2 * n, max(60, 3 * top))
    while True:
        try:
            a_d, b_d, c_d, _ = kung_block(hs, kung_order)
            a, b, c = to_continuous(a_d, b_d, c_d, t[1] - t[0])
            break
        except IdentificationError as exc:
            kung_order -= 1
            if kung_order < top:
                raise IdentificationError(
                    f"{db.source}: no stable realization of order >= {top} ({exc})"
                ) from None
    table, fits = [], []
    s_mat = np.diag(scale)
    for r in orders:
        try:
            ar, br, cr, _ = balanced_truncation(a, b, c, r)
        except IdentificationError:
            break
        model = StateSpace(ar, br @ s_mat, s_mat @ cr, np.zeros((n, n)))
        if refit:
            model = _refine_in_band(model, db, cutoff, REFIT_ANCHOR)
        report = _evaluate_matrix(model, t, h, db, cutoff, scale, zero, kung_order)
        report.refit_in_band = refit
        if not report.passive and report.stable:
            d = -report.min_eigenvalue * (1 + 1e-6)
            model = StateSpace(model.A, model.B, model.C, d * s_mat @ s_mat)
            new = _evaluate_matrix(model, t, h, db, cutoff, scale, zero, kung_order)
            new.passivity_enforced, new.passive, new.refit_in_band = True, True, refit
            new.feedthrough_added = [float(x) for x in d * scale**2]
            new.notes.append(
                f"min eigenvalue of (K + K^H)/2 was {report.min_eigenvalue:.3g} of each DOF's "
                f"scale; feedthrough D = {d:.3g} S^2 added, worst error {report.worst:.4f} -> "
                f"{new.worst:.4f}"
            )
            report = new
        table.append(report)
        fits.append(model)
        if stop and report.stable and report.worst < tolerance:
            break
    return table, fits
