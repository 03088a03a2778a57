"""Active-set Newton refinement of an interior-point answer (docs/design.md §15).

An interior-point method fixes the minimiser of a strictly convex objective only to about
the square root of its duality gap where a constraint is weakly active.  From its primal
``x`` and dual ``z`` the active set is read off (per cone block: inactive, on the
boundary, or at the apex), the KKT equations of the program restricted to it are solved
by Newton's method, and the refined point is kept only if it is a KKT point of the whole
program: every inactive constraint still holds, every multiplier lies in its dual cone,
and the objective is no worse.  Otherwise the solver's own answer stands.

Applies to programs with a quadratic objective and zero, non-negative and second-order
cones (least-norm and tracking QPs and the least-norm phases of sequential objectives);
the program is the equilibrated one of :mod:`forcedist.scaling`, so its data is O(1).
"""

from __future__ import annotations

import contextlib
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from .conic import ConicProgram, quad_form_upper

ACTIVE_TOL = 1e-6
"""A block whose slack (or dual) norm is below this (scaled units) counts as zero."""

KKT_TOL = 1e-12
"""Newton stops when the KKT residual is below this (scaled units)."""

ACCEPT_TOL = 1e-9
"""Slack a refined point may leave on an inactive constraint or a multiplier on its
dual cone (scaled units)."""

GAP_RTOL = 1e-7
"""Complementarity ``Σ |s_k·z_k|`` over the cone blocks a refined point may leave, as a
fraction of ``xᵀPx``.  With stationarity and the held rows met (Newton), it is the
duality gap less the equality residual's part, so the objective is within
``GAP_RTOL xᵀPx`` of the optimum.  Residual tests alone do not bound it: a nearly closed
pyramid (μ = 1e-6) held at its facets meets them within 1e-10 with its normal force still
free, 9e-5 of ``xᵀPx`` (1.7e-4 of the value) from the optimum.  Points Newton leaves at
its round-off floor (residuals near 1e-9, multipliers of hundreds) measure up to 1.2e-8
(docs/design.md §15)."""

OBJECTIVE_SLACK = 1e-6
"""How much higher (relative) than the solver's own objective a refined point may be."""

APEX_RATIO = 1e-3
"""A second-order cone whose slack is small is held at its apex only when its dual is
interior, ``λ_min(z) >= APEX_RATIO λ_max(z)`` (eigenvalues ``z_0 ∓ ||z_1:||``); with
its dual on the boundary too it is on its boundary.  On the central path an apex cone
has ``s ≈ μ z⁻¹`` with ``z`` interior, a boundary cone both ``s`` and ``z`` on their
boundaries; a nearly closed cone (μ = 1e-6) carrying a load has a small slack because its
rows are, and only the dual's shape tells it from an unloaded one."""

MAX_NEWTON = 8

MAX_ROUNDS = 4
"""Active sets tried: the one read from the solver's answer, then (three times at most) that
set without the constraints whose multipliers came out of the wrong sign, or with the cones
held at their apex held on their boundary instead, or, last, only the zero cones held."""

MAX_HALVINGS = 30
"""Step halvings of one damped Newton step before the iteration stops where it is."""

MAX_DENSE = 400
"""Largest Newton system solved densely (LU, least squares for dependent rows); larger
ones are factored sparse (``scipy.sparse.linalg.splu``), so a polish costs about one
interior-point iteration at any size (docs/design.md §30)."""


@dataclass(frozen=True)
class _Cones:
    """Row ranges of a program's cones by kind (vectorised reads of slacks and duals)."""

    zero: np.ndarray  # rows of zero cones
    nonneg: np.ndarray  # rows of non-negative cones
    soc_start: np.ndarray  # first row of each second-order cone
    soc_dim: np.ndarray
    soc_rows: np.ndarray  # every second-order cone row, cone by cone
    soc_seg: np.ndarray  # the cone of each of them
    other: bool  # cones this polish does not handle (pow3)

    @classmethod
    def of(cls, program: ConicProgram) -> _Cones:
        kinds = np.array([c.kind for c in program.cones], dtype=object)
        dims = np.array([c.dim for c in program.cones], dtype=int)
        starts = np.concatenate([[0], np.cumsum(dims)[:-1]]).astype(int)
        row_kind = np.repeat(kinds, dims)  # the kind of every row

        def rows(kind: str) -> np.ndarray:
            return np.flatnonzero(row_kind == kind)

        soc = np.flatnonzero(kinds == "soc")
        soc_dim = dims[soc]
        return cls(
            rows("zero"),
            rows("nonneg"),
            starts[soc],
            soc_dim,
            rows("soc"),
            np.repeat(np.arange(len(soc)), soc_dim).astype(int),
            bool(np.any((kinds != "zero") & (kinds != "nonneg") & (kinds != "soc"))),
        )

    def norms(self, v: np.ndarray) -> np.ndarray:
        """``||v_k||`` over the rows of each second-order cone ``k``."""
        vr = v[self.soc_rows]
        return np.sqrt(np.bincount(self.soc_seg, weights=vr * vr, minlength=len(self.soc_dim)))

    def tail_norms(self, v: np.ndarray) -> np.ndarray:
        """``||v_k,1:||`` of each second-order cone ``k``."""
        vr = np.where(self.soc_rows == self.soc_start[self.soc_seg], 0.0, v[self.soc_rows])
        return np.sqrt(np.bincount(self.soc_seg, weights=vr * vr, minlength=len(self.soc_dim)))


_KEPT: dict[str, tuple[Any, Any]] = {}
"""The last program's cone rows and dense matrices, by identity of its cones and matrices:
a persistent solver re-solving new right-hand sides keeps both (no per-call conversion)."""


def _cones_of(program: ConicProgram) -> _Cones:
    kept = _KEPT.get("cones")
    if kept is not None and kept[0] is program.cones:
        return kept[1]
    cones = _Cones.of(program)
    _KEPT["cones"] = (program.cones, cones)  # (holds the list: its id is not reused)
    return cones


def _dense(program: ConicProgram) -> tuple[np.ndarray, np.ndarray]:
    """Dense ``A`` and the full symmetric ``P`` of a small program (read-only, cached)."""
    kept = _KEPT.get("dense")
    if kept is not None and kept[0][0] is program.A and kept[0][1] is program.P:
        return kept[1]
    A = program.A.toarray()
    Pu = program.P.toarray()
    P_d = Pu + np.triu(Pu, k=1).T
    A.flags.writeable = False
    P_d.flags.writeable = False
    _KEPT["dense"] = ((program.A, program.P), (A, P_d))
    return A, P_d


def _active(
    program: ConicProgram, cones: _Cones, s: np.ndarray, z: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Rows held at ``s = 0`` (sorted) and the rows of each cone on its boundary.

    Per cone: a zero cone is held; a non-negative row is held when its slack is at most
    ``max(z, ACTIVE_TOL)``; a second-order cone is free when its dual is below
    ``ACTIVE_TOL`` (and its slack larger), held at its apex when its slack is and its
    dual is interior (:data:`APEX_RATIO`), else on its boundary.
    """
    nn = cones.nonneg
    held = [cones.zero, nn[s[nn] <= np.maximum(z[nn], ACTIVE_TOL)]]
    sn, zn = cones.norms(s), cones.norms(z)
    z0, zt = z[cones.soc_start], cones.tail_norms(z)
    free = (zn <= ACTIVE_TOL) & (sn > zn)
    apex = ~free & (sn <= ACTIVE_TOL) & (zn >= sn) & (z0 - zt >= APEX_RATIO * (z0 + zt))
    boundary = ~free & ~apex
    if apex.any():
        held.append(cones.soc_rows[apex[cones.soc_seg]])
    eq = np.sort(np.concatenate(held)).astype(int)
    socs = [
        np.arange(cones.soc_start[k], cones.soc_start[k] + cones.soc_dim[k])
        for k in np.flatnonzero(boundary)
    ]
    return eq, socs


def polish(
    program: ConicProgram, x: np.ndarray, z: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """A refined ``(x, z)`` of ``program`` from an interior-point answer, or ``None``.

    Parameters
    ----------
    program
        The (equilibrated) program.  Where the active set leaves the answer free (a linear
        objective, dependent rows) the least-squares Newton step is taken, which keeps the
        refined point nearest the solver's.
    x, z
        The solver's primal ``(nv,)`` and cone duals ``(m,)`` (``Px + q + Aᵀz = 0``).
    """
    if x is None or z is None:
        return None
    kernel = PolishKernel.of(program)
    if kernel is not None:
        return kernel.polish(program.b, program.q, x, z)
    cones = _cones_of(program)
    if cones.other:
        return None
    b = program.b
    small = x.shape[0] + program.A.shape[0] <= MAX_DENSE  # small: dense is much faster
    A: np.ndarray | sp.csr_matrix
    if small:
        A_d, P_d = _dense(program)
        A = A_d
    else:
        A_s = sp.csr_matrix(program.A)
        P_s = sp.csr_matrix(program.P + sp.triu(program.P, k=1).T)
        A = A_s
    eq, socs = _active(program, cones, b - A @ x, z)
    for _round in range(MAX_ROUNDS):
        active: _System | _DenseSystem
        if small:
            active = _DenseSystem(
                program, P_d, A_d[eq], b[eq], [A_d[r] for r in socs], [b[r] for r in socs]
            )
        else:
            active = _System.of(program, P_s, A_s, eq, socs)
        found = _newton(active, x, z[eq].copy(), np.array([z[r][0] for r in socs]))
        wrong_rows = np.zeros(len(eq), dtype=bool)
        wrong_socs = np.zeros(len(socs), dtype=bool)
        if found is not None:
            xk, lam, nu = found
            z_new = _duals(active, z, b, eq, socs, xk, lam, nu)
            if _kkt_point(program, cones, xk, z_new, x, A):
                return xk, z_new
            # a constraint read as active from noise-level duals (a degenerate optimum, e.g.
            # a tracking reference on a cone's boundary) gets a multiplier of the wrong sign:
            # release those and solve the smaller active set (docs/design.md §15)
            wrong_rows = np.isin(eq, cones.nonneg) & (lam < -ACCEPT_TOL)
            wrong_socs = nu < -ACCEPT_TOL
        if wrong_rows.any() or wrong_socs.any():
            eq = eq[~wrong_rows]
            socs = [r for r, bad in zip(socs, wrong_socs, strict=True) if not bad]
            continue
        at_apex = np.isin(cones.soc_rows, eq)
        if at_apex.any():  # a cone held at its apex from noise (a lightly loaded atom)
            held = np.unique(cones.soc_seg[at_apex])
            eq = eq[~np.isin(eq, cones.soc_rows)]
            socs = socs + [
                np.arange(cones.soc_start[k], cones.soc_start[k] + cones.soc_dim[k]) for k in held
            ]
        elif socs or len(eq) > len(cones.zero):  # last: every cone free (all duals noise)
            eq, socs = cones.zero, []
        else:
            return None
    return None


def objective(program: ConicProgram, x: np.ndarray) -> float:
    """``½ xᵀPx + qᵀx`` of ``program`` (the kept dense ``P`` of a small program)."""
    kept = _KEPT.get("kernel")
    if kept is not None and kept[0][1] is program.P:
        return kept[1]._objective(program.q, x)
    return 0.5 * quad_form_upper(program.P, x) + float(program.q @ x)


def _newton(
    active: _System | _DenseSystem, x: np.ndarray, lam: np.ndarray, nu: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Damped Newton on the KKT equations of ``active`` from ``(x, lam, nu)``, or ``None``."""
    xk = x.copy()
    state = active.evaluate(xk, lam, nu)
    if state is None:
        return None
    for _ in range(MAX_NEWTON):
        if state.residual <= KKT_TOL:
            break
        step = state.newton_step()
        if step is None:
            return None
        for _halving in range(MAX_HALVINGS):  # damped: the KKT residual must fall
            trial = active.evaluate(xk + step.dx, lam + step.dlam, nu + step.dnu)
            if trial is not None and trial.residual < state.residual:
                break
            step = step.half()
        else:
            break
        xk, lam, nu, state = trial.x, trial.lam, trial.nu, trial
    if state.residual > ACCEPT_TOL:  # round-off may stall Newton a little above KKT_TOL
        return None
    return xk, lam, nu


def _duals(
    active: _System | _DenseSystem,
    z: np.ndarray,
    b: np.ndarray,
    eq: np.ndarray,
    socs: list[np.ndarray],
    xk: np.ndarray,
    lam: np.ndarray,
    nu: np.ndarray,
) -> np.ndarray:
    """The cone duals of the active set's multipliers at ``xk`` (zero off the active set)."""
    z_new = np.zeros_like(z)
    z_new[eq] = lam
    if isinstance(active, _DenseSystem):
        for k, rows in enumerate(socs):
            sk = b[rows] - active.A_soc[k] @ xk
            z_new[rows[0]] = nu[k]
            z_new[rows[1:]] = -nu[k] * sk[1:] / np.linalg.norm(sk[1:])
    elif socs:
        _s_head, s_tail, t = active.slacks(xk)
        heads = np.array([r[0] for r in socs], dtype=int)
        z_new[heads] = nu
        z_new[active.tail_rows] = -nu[active.seg] * s_tail / t[active.seg]
    return z_new


@dataclass(frozen=True)
class _Step:
    dx: np.ndarray
    dlam: np.ndarray
    dnu: np.ndarray

    def half(self) -> _Step:
        return _Step(0.5 * self.dx, 0.5 * self.dlam, 0.5 * self.dnu)


@dataclass(frozen=True)
class _DenseState:
    """The KKT equations of the active set at one point: residual, Hessian, Jacobian."""

    x: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    grad: np.ndarray
    c: np.ndarray
    H: np.ndarray
    J: np.ndarray
    residual: float

    def newton_step(self) -> _Step | None:
        r = self.J.shape[0]
        nv = self.H.shape[0]
        K = np.zeros((nv + r, nv + r))
        K[:nv, :nv] = self.H
        K[:nv, nv:] = self.J.T
        K[nv:, :nv] = self.J
        rhs = -np.concatenate([self.grad, self.c])
        try:
            step = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:  # dependent active rows, or a free direction of an
            step = np.linalg.lstsq(K, rhs, rcond=None)[0]  # LP: the least step
        if not np.all(np.isfinite(step)):
            return None
        nv, ne = self.x.shape[0], self.lam.shape[0]
        # the equality rows are written as b - A x = 0, so their multipliers are -lam
        return _Step(step[:nv], -step[nv : nv + ne], step[nv + ne :])


@dataclass(frozen=True)
class _DenseSystem:
    """The active constraints: equality rows and second-order cones on their boundary.

    Equality rows ``A_eq x = b_eq``; cones with ``c_k(x) = ||s_k,1:|| - s_k,0 = 0``, where
    ``s_k = b_k - A_k x``.
    """

    program: ConicProgram
    P: np.ndarray
    A_eq: np.ndarray
    b_eq: np.ndarray
    A_soc: list[np.ndarray]
    b_soc: list[np.ndarray]

    def evaluate(self, x: np.ndarray, lam: np.ndarray, nu: np.ndarray) -> _DenseState | None:
        grad = self.P @ x + self.program.q + self.A_eq.T @ lam
        H = self.P.copy()
        J_soc = np.zeros((len(self.A_soc), x.shape[0]))
        c_soc = np.zeros(len(self.A_soc))
        for k, (Ak, bk) in enumerate(zip(self.A_soc, self.b_soc, strict=True)):
            sk = bk - Ak @ x
            t = float(np.linalg.norm(sk[1:]))
            if not t > 0.0:
                return None
            u = sk[1:] / t
            J_soc[k] = -Ak[1:].T @ u + Ak[0]
            c_soc[k] = t - sk[0]
            H += nu[k] * (Ak[1:].T @ ((np.eye(len(u)) - np.outer(u, u)) / t) @ Ak[1:])
            grad += nu[k] * J_soc[k]
        c = np.concatenate([self.b_eq - self.A_eq @ x, c_soc])
        residual = max(float(np.abs(grad).max(initial=0.0)), float(np.abs(c).max(initial=0.0)))
        if not np.isfinite(residual):
            return None
        return _DenseState(x, lam, nu, grad, c, H, np.vstack([-self.A_eq, J_soc]), residual)


@dataclass(frozen=True)
class _State:
    """The KKT equations of the active set at one point: residual, Hessian, Jacobian."""

    x: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    grad: np.ndarray
    c: np.ndarray
    H: sp.csr_matrix
    J: sp.csr_matrix
    residual: float

    def newton_step(self) -> _Step | None:
        r = self.J.shape[0]
        nv = self.x.shape[0]
        rhs = -np.concatenate([self.grad, self.c])
        blocks: list[list[Any]] = [[self.H, self.J.T], [self.J, None]]
        K = sp.csc_matrix(sp.bmat(blocks))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", spla.MatrixRankWarning)
                step = spla.splu(K).solve(rhs)
        except (RuntimeError, spla.MatrixRankWarning):  # singular: dependent active rows
            if nv + r > MAX_DENSE:
                return None  # the solver's answer stands
            step = np.linalg.lstsq(K.toarray(), rhs, rcond=None)[0]  # the least step
        if not np.all(np.isfinite(step)):
            return None
        ne = self.lam.shape[0]
        # the equality rows are written as b - A x = 0, so their multipliers are -lam
        return _Step(step[:nv], -step[nv : nv + ne], step[nv + ne :])


@dataclass(frozen=True)
class _System:
    """The active constraints: equality rows and second-order cones on their boundary.

    Equality rows ``A_eq x = b_eq``; cones with ``c_k(x) = ||s_k,1:|| - s_k,0 = 0``, where
    ``s_k = b_k - A_k x``.  Every matrix is sparse: the cones' heads ``A_head`` (one row
    each) and tails ``A_tail`` (the other rows, cone ``seg[j]`` for tail row ``j``).
    """

    program: ConicProgram
    P: sp.csr_matrix
    A_eq: sp.csr_matrix
    b_eq: np.ndarray
    A_head: sp.csr_matrix
    b_head: np.ndarray
    A_tail: sp.csr_matrix
    b_tail: np.ndarray
    seg: np.ndarray
    tail_rows: np.ndarray

    @classmethod
    def of(
        cls,
        program: ConicProgram,
        P: sp.csr_matrix,
        A: sp.csr_matrix,
        eq: np.ndarray,
        socs: list[np.ndarray],
    ) -> _System:
        b = program.b
        heads = np.array([r[0] for r in socs], dtype=int)
        tails = [r[1:] for r in socs]
        tail_rows = np.concatenate(tails) if tails else np.zeros(0, dtype=int)
        seg = np.repeat(np.arange(len(socs)), [len(t) for t in tails]).astype(int)
        return cls(
            program, P, A[eq], b[eq], A[heads], b[heads], A[tail_rows], b[tail_rows], seg, tail_rows
        )

    def slacks(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Heads and tails of the cones' slacks and the tails' norms ``t`` at ``x``."""
        s_head = self.b_head - self.A_head @ x
        s_tail = self.b_tail - self.A_tail @ x
        t = np.sqrt(np.bincount(self.seg, weights=s_tail * s_tail, minlength=len(s_head)))
        return s_head, s_tail, t

    def evaluate(self, x: np.ndarray, lam: np.ndarray, nu: np.ndarray) -> _State | None:
        grad = self.P @ x + self.program.q + self.A_eq.T @ lam
        ns = len(self.b_head)
        H = self.P
        if ns:
            s_head, s_tail, t = self.slacks(x)
            if not np.all(t > 0.0):
                return None
            u = s_tail / t[self.seg]
            U = sp.csr_matrix((u, (self.seg, np.arange(len(u)))), shape=(ns, len(u)))
            UA = sp.csr_matrix(U @ self.A_tail)
            J_soc = sp.csr_matrix(self.A_head - UA)
            c_soc = t - s_head
            # sum_k nu_k A_k,1:ᵀ (I - u_k u_kᵀ) / t_k A_k,1:
            At = self.A_tail
            H = (
                self.P
                + At.T @ sp.diags(nu[self.seg] / t[self.seg]) @ At
                - UA.T @ sp.diags(nu / t) @ UA
            )
            grad = grad + J_soc.T @ nu
        else:
            J_soc = sp.csr_matrix((0, x.shape[0]))
            c_soc = np.zeros(0)
        c = np.concatenate([self.b_eq - self.A_eq @ x, c_soc])
        residual = max(float(np.abs(grad).max(initial=0.0)), float(np.abs(c).max(initial=0.0)))
        if not np.isfinite(residual):
            return None
        J = sp.vstack([-self.A_eq, J_soc], format="csr")
        return _State(x, lam, nu, grad, c, sp.csr_matrix(H), J, residual)


def _kkt_point(
    program: ConicProgram,
    cones: _Cones,
    x: np.ndarray,
    z: np.ndarray,
    x0: np.ndarray,
    A: np.ndarray | sp.csr_matrix,
) -> bool:
    """Primal and dual feasibility of the whole program, and no worse objective."""
    s = program.b - A @ x
    if cones.zero.size and np.abs(s[cones.zero]).max() > ACCEPT_TOL:
        return False
    nn = cones.nonneg
    if nn.size and (s[nn].min() < -ACCEPT_TOL or z[nn].min() < -ACCEPT_TOL):
        return False
    if cones.soc_start.size:
        h = cones.soc_start
        if np.any(cones.tail_norms(s) - s[h] > ACCEPT_TOL):
            return False
        if np.any(cones.tail_norms(z) - z[h] > ACCEPT_TOL):
            return False

    P_d = _dense(program)[1] if isinstance(A, np.ndarray) else None

    def quad(v: np.ndarray) -> float:
        if P_d is not None:  # (the small program's cached dense P: no sparse products)
            return float(v @ (P_d @ v))
        return quad_form_upper(program.P, v)

    def objective(v: np.ndarray) -> float:
        return 0.5 * quad(v) + float(program.q @ v)

    if not _complementary(s, z, nn, cones.soc_rows, cones.soc_seg, quad(x)):
        return False

    # a KKT point of a convex program is its minimiser; the objective test only guards
    # against a gross mistake (the solver's own point may be infeasible by its tolerance
    # and so a little lower)
    before = objective(x0)
    return objective(x) <= before + OBJECTIVE_SLACK * max(1.0, abs(before))


def _complementary(
    s: np.ndarray,
    z: np.ndarray,
    nonneg: np.ndarray,
    soc_rows: np.ndarray,
    soc_seg: np.ndarray,
    xPx: float,
) -> bool:
    """Whether the complementarity is within :data:`GAP_RTOL` of ``xᵀPx``.

    ``Σ |s_k·z_k|`` over the non-negative rows and the second-order cones (``soc_seg``:
    the cone of each row of ``soc_rows``).

    Linear objectives (``xᵀPx = 0``: the level phases of sequential objectives, whose
    minimiser is not unique) are not tested: there the polish only restores feasibility.
    """
    if xPx <= 0.0:
        return True
    comp = float(np.abs(s[nonneg] * z[nonneg]).sum())
    if soc_rows.size:
        comp += float(np.abs(np.bincount(soc_seg, weights=s[soc_rows] * z[soc_rows])).sum())
    return comp <= GAP_RTOL * xPx


# ----- the small dense kernel ---------------------------------------------------------------
MAX_KERNEL_SETS = 64
"""Active sets whose blocks one :class:`PolishKernel` keeps (the oldest dropped beyond)."""


@dataclass(frozen=True)
class _ActiveBlocks:
    """The load-independent blocks of one active set of a :class:`PolishKernel`'s program.

    Rows of ``A`` stacked in one dense matrix ``R`` (held rows ``eq``, then the boundary
    cones' heads, then their tails cone by cone), the boundary tails as ``(nb, d-1, nv)``,
    and the KKT matrix with its constant blocks (``-A_eq`` and its transpose) filled in.
    """

    eq: np.ndarray
    heads: np.ndarray
    tails: np.ndarray  # (nb * (d-1),)
    rows: np.ndarray  # eq, heads, tails
    R: np.ndarray
    A_eq_T: np.ndarray
    A0: np.ndarray
    At: np.ndarray  # (nb * (d-1), nv)
    At3: np.ndarray  # (nb, d-1, nv)
    K: np.ndarray
    nn_pos: np.ndarray  # which entries of eq are non-negative rows


class PolishKernel:
    """:func:`polish` of one small program structure, its load-independent work done once.

    For programs of zero, non-negative and second-order cones (these all of one dimension
    ``d``) with at most :data:`MAX_DENSE` unknowns and rows: dense ``A`` and ``P``, the
    cones' row maps as arrays (the active set is read off with a few vectorised reductions),
    and per active set (keyed by its signature, at most :data:`MAX_KERNEL_SETS`) the
    stacked rows and the KKT matrix's constant blocks; a Newton step assembles only the
    second-order terms into that matrix and takes one LAPACK LU solve.  The same rounds,
    Newton iteration and acceptance test as the general :func:`polish` (docs/design.md
    §30.7): the points agree with it to rounding; where the held rows are dependent (a
    pyramid at its apex) the multipliers are not unique and may differ.

    Use :meth:`of` (``None`` where the program does not fit).
    """

    def __init__(self, program: ConicProgram, cones: _Cones, d: int) -> None:
        A, P = _dense(program)
        self.A, self.P = A, P
        self.cones = cones
        self.nv = A.shape[1]
        self.m = A.shape[0]
        self.d = d
        k = len(cones.soc_start)
        self.k = k
        self.soc = (
            (cones.soc_start[:, None] + np.arange(d)[None, :]) if k else np.zeros((0, d), int)
        )
        self.soc2 = np.concatenate([self.soc, self.soc + self.m])  # rows of s, then of z
        self.soc_seg = np.repeat(np.arange(k), d).astype(int)
        self.zero, self.nonneg = cones.zero, cones.nonneg
        self.sets: dict[bytes, _ActiveBlocks] = {}

    @staticmethod
    def of(program: ConicProgram) -> PolishKernel | None:
        """The kernel of ``program``'s structure, or ``None`` (large, other cones, mixed dims)."""
        kept = _KEPT.get("kernel")
        if kept is not None:
            key = kept[0]
            if key[0] is program.A and key[1] is program.P and key[2] is program.cones:
                return kept[1]
        if program.num_vars + program.A.shape[0] > MAX_DENSE:
            return None
        cones = _cones_of(program)
        dims = np.unique(cones.soc_dim)
        if cones.other or dims.size > 1 or (dims.size and dims[0] < 2):
            return None
        kernel = PolishKernel(program, cones, int(dims[0]) if dims.size else 2)
        _KEPT["kernel"] = ((program.A, program.P, program.cones), kernel)
        return kernel

    def _blocks(self, held: np.ndarray, code: np.ndarray) -> _ActiveBlocks:
        key = held.tobytes() + code.tobytes()
        blk = self.sets.get(key)
        if blk is not None:
            return blk
        soc = self.soc
        eq = np.sort(np.concatenate([self.zero, self.nonneg[held], soc[code == 2].ravel()])).astype(
            int
        )
        bnd = soc[code == 1]
        heads = bnd[:, 0].copy()
        tails = bnd[:, 1:].ravel()
        rows = np.concatenate([eq, heads, tails]).astype(int)
        A = self.A
        R = A[rows]
        nv, ne, nb = self.nv, len(eq), len(heads)
        K = np.zeros((nv + ne + nb, nv + ne + nb))
        K[nv : nv + ne, :nv] = -A[eq]
        K[:nv, nv : nv + ne] = -A[eq].T
        At = A[tails]
        blk = _ActiveBlocks(
            eq,
            heads,
            tails,
            rows,
            R,
            np.ascontiguousarray(A[eq].T),
            A[heads],
            At,
            At.reshape(nb, self.d - 1, nv),
            K,
            np.isin(eq, self.nonneg),
        )
        if len(self.sets) >= MAX_KERNEL_SETS:
            # (another thread may have evicted it first)
            with contextlib.suppress(KeyError, RuntimeError, StopIteration):
                del self.sets[next(iter(self.sets))]
        self.sets[key] = blk
        return blk

    def polish(
        self, b: np.ndarray, q: np.ndarray, x: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """As :func:`polish` of the program with right-hand side ``b`` and cost ``q``."""
        A = self.A
        s = b - A @ x
        nn = self.nonneg
        held = s[nn] <= np.maximum(z[nn], ACTIVE_TOL)
        code = np.zeros(self.k, dtype=np.int8)
        if self.k:
            S, Z = s[self.soc], z[self.soc]
            sn = np.sqrt(np.einsum("ij,ij->i", S, S))
            zn = np.sqrt(np.einsum("ij,ij->i", Z, Z))
            zt = np.sqrt(np.einsum("ij,ij->i", Z[:, 1:], Z[:, 1:]))
            free = (zn <= ACTIVE_TOL) & (sn > zn)
            apex = (
                ~free
                & (sn <= ACTIVE_TOL)
                & (zn >= sn)
                & (Z[:, 0] - zt >= APEX_RATIO * (Z[:, 0] + zt))
            )
            code[~free] = 1
            code[apex] = 2
        obj0 = self._objective(q, x)
        qq = q if q.any() else None
        for _round in range(MAX_ROUNDS):
            blk = self._blocks(held, code)
            found = self._newton(blk, b, qq, x, z[blk.eq], z[blk.heads])
            wrong_rows = np.zeros(len(blk.eq), dtype=bool)
            wrong_socs = np.zeros(len(blk.heads), dtype=bool)
            if found is not None:
                xk, lam, nu, u = found
                zk = np.zeros_like(z)
                zk[blk.eq] = lam
                if len(nu):
                    zk[blk.heads] = nu
                    zk[blk.tails] = (-nu[:, None] * u).ravel()
                if self._kkt_point(b, q, xk, zk, obj0):
                    return xk, zk
                wrong_rows = blk.nn_pos & (lam < -ACCEPT_TOL)
                wrong_socs = nu < -ACCEPT_TOL
            if wrong_rows.any() or wrong_socs.any():
                if wrong_rows.any():  # release them: the smaller active set
                    released = blk.eq[wrong_rows]
                    held = held & ~np.isin(nn, released)
                if wrong_socs.any():
                    bnd = np.flatnonzero(code == 1)
                    code = code.copy()
                    code[bnd[wrong_socs]] = 0
                continue
            if (code == 2).any():  # cones held at their apex from noise: on the boundary
                code = np.where(code == 2, 1, code).astype(np.int8)
            elif (code != 0).any() or held.any():  # last: every cone free
                held = np.zeros_like(held)
                code = np.zeros_like(code)
            else:
                return None
        return None

    def _objective(self, q: np.ndarray, x: np.ndarray) -> float:
        return 0.5 * float(x @ (self.P @ x)) + float(q @ x)

    def _newton(
        self,
        blk: _ActiveBlocks,
        b: np.ndarray,
        q: np.ndarray | None,
        x: np.ndarray,
        lam: np.ndarray,
        nu: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """:func:`_newton` on the blocks ``blk``: ``(x, lam, nu, u)`` or ``None``."""
        b_act = b[blk.rows]
        state = self._evaluate(blk, b_act, q, x, lam, nu)
        if state is None:
            return None
        for _ in range(MAX_NEWTON):
            if state[0] <= KKT_TOL:
                break
            step = self._step(blk, state)
            if step is None:
                return None
            dx, dlam, dnu = step
            xk, lamk, nuk = state[1], state[2], state[3]
            for _halving in range(MAX_HALVINGS):  # damped: the KKT residual must fall
                trial = self._evaluate(blk, b_act, q, xk + dx, lamk + dlam, nuk + dnu)
                if trial is not None and trial[0] < state[0]:
                    break
                dx, dlam, dnu = 0.5 * dx, 0.5 * dlam, 0.5 * dnu
            else:
                break
            state = trial
        if state[0] > ACCEPT_TOL:
            return None
        return state[1], state[2], state[3], state[5]

    def _evaluate(
        self,
        blk: _ActiveBlocks,
        b_act: np.ndarray,
        q: np.ndarray | None,
        x: np.ndarray,
        lam: np.ndarray,
        nu: np.ndarray,
    ) -> tuple | None:
        """``(residual, x, lam, nu, F, u, t, UA, J)`` at a point; ``F`` = (gradient, c)."""
        s = b_act - blk.R @ x
        ne, nb = len(lam), len(nu)
        grad = self.P @ x + blk.A_eq_T @ lam
        if q is not None:
            grad += q
        if nb:
            T = s[ne + nb :].reshape(nb, self.d - 1)
            t = np.hypot(T[:, 0], T[:, 1]) if self.d == 3 else np.sqrt(np.einsum("ij,ij->i", T, T))
            if not t.min() > 0.0:
                return None
            u = T / t[:, None]
            UA = np.matmul(u[:, None, :], blk.At3)[:, 0, :]
            J = blk.A0 - UA
            grad += J.T @ nu
            F = np.concatenate((grad, s[:ne], t - s[ne : ne + nb]))
        else:
            u = t = UA = J = None
            F = np.concatenate((grad, s[:ne]))
        residual = float(np.abs(F).max()) if F.size else 0.0
        if not math.isfinite(residual):
            return None
        return residual, x, lam, nu, F, u, t, UA, J

    def _step(
        self, blk: _ActiveBlocks, state: tuple
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        _res, _x, lam, nu, F, _u, t, UA, J = state
        nv, ne = self.nv, len(lam)
        K = blk.K.copy()
        # a diverging iterate (a cone's tail norm t near 0, a step that overflows) is
        # refused below by finiteness, and no numpy warning reaches the caller
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            if len(nu):
                w = nu / t
                if not np.all(np.isfinite(w)):  # (no step: as one whose norm overflows)
                    return None
                H = self.P + (blk.At.T * np.repeat(w, self.d - 1)) @ blk.At - (UA.T * w) @ UA
                K[:nv, :nv] = H
                K[nv + ne :, :nv] = J
                K[:nv, nv + ne :] = J.T
            else:
                K[:nv, :nv] = self.P
            _lu, _piv, step, info = lapack.dgesv(K, -F)
            if info != 0:  # dependent active rows, or a free direction of an LP: the least step
                step = np.linalg.lstsq(K, -F, rcond=None)[0]
            size = float(step @ step)
        if not math.isfinite(size):  # (an overflow also refuses: conservative)
            return None
        # the equality rows are written as b - A x = 0, so their multipliers are -lam
        return step[:nv], -step[nv : nv + ne], step[nv + ne :]

    def _kkt_point(
        self, b: np.ndarray, q: np.ndarray, x: np.ndarray, z: np.ndarray, obj0: float
    ) -> bool:
        """:func:`_kkt_point` with the kept maps (``obj0``: the solver's objective)."""
        s = b - self.A @ x
        if self.zero.size and np.abs(s[self.zero]).max() > ACCEPT_TOL:
            return False
        nn = self.nonneg
        if nn.size and (s[nn].min() < -ACCEPT_TOL or z[nn].min() < -ACCEPT_TOL):
            return False
        if self.k:  # primal and dual second-order cones, in one pass: rows of [s, z]
            V = np.concatenate((s, z))[self.soc2]
            T = V[:, 1:]
            tn = np.hypot(T[:, 0], T[:, 1]) if self.d == 3 else np.sqrt(np.einsum("ij,ij->i", T, T))
            if (tn - V[:, 0]).max() > ACCEPT_TOL:
                return False
        xPx = float(x @ (self.P @ x))
        if not _complementary(s, z, nn, self.soc.ravel(), self.soc_seg, xPx):
            return False
        return 0.5 * xPx + float(q @ x) <= obj0 + OBJECTIVE_SLACK * max(1.0, abs(obj0))
