"""Cone opening programs and the three level searches behind ``max_margin`` (DESIGN §5).

The opened cone
---------------
Contact ``i`` (rate ``p_i >= 0``, offset ``c_i`` [rad]) has at level ``s`` the half-angle

    beta_i(s) = clip(alpha_i - c_i - p_i s, 0, pi/2)      [rad]

(weighted mode: ``c_i = 0``; lexicographic mode fixes earlier levels through ``c_i`` with
``p_i = 0``).  Every atom of the contact must lie in the cone of half-angle ``beta_i``:
``g(tau) cos(beta) <= fn sin(beta)``, where ``tau`` are the atom's tangential coordinates
and ``g`` the gauge of the cone's cross-section:

- exact point cone: ``g = ||f_t||``; exact soft finger: ``g = sqrt(||f_t||² + (mu m/gamma)²)``,
  the tangential magnitude of :func:`forcedist.solution.contact_metrics` — i.e. the cone of
  friction coefficient ``mu_s = tan(beta)`` with torsion radius ``gamma mu_s / mu``;
- pyramids: ``g = max_j a_j·tau``, the facet rows of :func:`forcedist.cones.cone_rows`
  for ``mu_s = tan(beta)`` (soft fingers with torsion radius ``gamma mu_s / mu``),
  multiplied through by ``cos(beta)``.

Written with ``sin(beta)``/``cos(beta)`` instead of ``tan(beta)``, the rows keep one sparsity
pattern from the closed cone (``beta = 0``, ``f_t = 0``) to the half-space
(``beta = pi/2``), so the program is assembled once and only its numbers are updated
between solves (Clarabel updates them in place).  ``fn >= 0`` is always a row.

For an inner pyramid the opened pyramid lies inside the exact cone of ``mu_s``, so a
distribution at level ``s`` has exact-cone margins ``m_i >= p_i s``; with an outer pyramid the
level only bounds the *pyramid* angle (the exact-cone margin can be lower by up to
``atan(mu_s / cos(pi/k)) - atan(mu_s)``).

The slack variable ``t``
------------------------
The program has one variable after ``x``: ``t`` [rad] with ``-1 <= t <= cap``.  Each cone row
``r`` of an atom reads ``sigma_r(x; s) >= rho_r t`` with ``sigma_r = fn sin(beta) - g_r(tau)
cos(beta)``.  With ``rho = 0`` (feasibility, bisection, incremental, final least-norm
solve) ``t`` is idle.  The fast method uses ``rho_r = p_i (fn cos(beta) + g_r sin(beta))``
evaluated at the best distribution so far: ``-rho_r`` is ``d sigma_r / d s``, so
``sigma_r >= rho_r t`` is the first-order model of "row ``r`` still holds at level ``s + t``"
(see :mod:`forcedist.margin` for the method and its convergence).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .backends import Backend, RawResult
from .conic import Cone, ConicProgram, ProgramBuilder
from .errors import InputError
from .layout import Layout

HALF_PI = 0.5 * math.pi
FEAS_TOL = 1e-9
"""Cone tolerance of a feasibility verdict, relative to the load scale [-]."""
GAIN_TOL = 1e-9
"""Predicted gain [rad] below which the fast method has converged to the solver accuracy."""
WARM_TRIES = 3
"""Warm-started fast method: trials from the start level before falling back to ``s_lo``."""
T_FLOOR = 1.0
"""Lower bound of the slack variable ``t`` [rad] (keeps the max-t program bounded below)."""


@dataclass(frozen=True)
class AtomCone:
    """Cross-section of one atom's cone: ``kind`` ``soc`` (``g = ||M tau||``) or ``poly``
    (``g = max_j M_j·tau``); ``tau_idx`` are the indices in ``x`` of ``tau``, ``fn_idx`` of
    ``fn``; ``M`` has shape ``(r, len(tau_idx))``."""

    kind: str
    fn_idx: int
    tau_idx: np.ndarray
    M: np.ndarray

    def gauge(self, x: np.ndarray) -> float:
        """``g(tau)`` [N] of the atom in ``x``."""
        tau = x[self.tau_idx]
        if self.kind == "soc":
            return float(np.linalg.norm(self.M @ tau))
        return float(np.max(self.M @ tau))

    def row_gauges(self, x: np.ndarray) -> np.ndarray:
        """``g_r(tau)`` of every row (``soc``: one value)."""
        if self.kind == "soc":
            return np.array([self.gauge(x)])
        return self.M @ x[self.tau_idx]


def _facets(k: int) -> np.ndarray:
    phi = 2.0 * math.pi * (np.arange(k) + 0.5) / k
    return np.column_stack([np.cos(phi), np.sin(phi)])


def atom_cones(layout: Layout) -> list[AtomCone]:
    """The cross-section of every atom's cone (exact or pyramid, see module docstring)."""
    spec = layout.cone
    out = []
    for k, a in enumerate(layout.atoms):
        o = int(layout.offsets[k])
        soft = a.torsion is not None
        tau = np.array([o, o + 1, o + 3] if soft else [o, o + 1])
        twist = a.mu / a.torsion if soft else 0.0
        if spec.type == "exact":
            M = np.diag([1.0, 1.0, twist]) if soft else np.eye(2)
            out.append(AtomCone("soc", o + 2, tau, M))
            continue
        c = _facets(spec.facets)
        inner = spec.approximation == "inner"
        if inner:
            c = c / math.cos(math.pi / spec.facets)
        if not soft:
            M = c
        elif inner:
            M = np.vstack([np.column_stack([c, np.full(len(c), twist)]),
                           np.column_stack([c, np.full(len(c), -twist)])])
        else:
            M = np.vstack([np.column_stack([c, np.zeros(len(c))]),
                           [[0.0, 0.0, twist], [0.0, 0.0, -twist]]])
        out.append(AtomCone("poly", o + 2, tau, M))
    return out


@dataclass
class Opening:
    """Rates and offsets of an opening: ``beta_i(s) = clip(alpha_i - offset_i - rate_i s)``.

    Attributes
    ----------
    rate
        ``p_i >= 0`` per contact [-] (0: the cone does not move with ``s``).
    offset
        ``c_i`` per contact [rad].
    """

    rate: np.ndarray
    offset: np.ndarray

    def s_max(self, alpha: np.ndarray) -> float:
        """Largest meaningful level [rad]: the first moving cone closes there."""
        moving = self.rate > 0
        if not np.any(moving):
            return math.inf
        return float(np.min((alpha[moving] - self.offset[moving]) / self.rate[moving]))


class OpeningProgram:
    """The conic program of the cones opened to a level ``s``, assembled once.

    Parameters
    ----------
    layout
        Variable layout (``x`` first, then ``t``).
    backend
        Solver route; a persistent solver is kept (in-place updates with Clarabel).
    opening
        Rates and offsets per contact.
    """

    def __init__(self, layout: Layout, backend: Backend, opening: Opening) -> None:
        self.layout = layout
        self.backend = backend
        self.opening = opening
        self.alpha = np.array([c.alpha for c in layout.contacts])
        self.s_max = opening.s_max(self.alpha)
        self.cones = atom_cones(layout)
        self.atom_contact = np.asarray(layout.atom_contact)
        self.nv = layout.nx + 1
        self.t_idx = layout.nx
        self.solves = 0
        self.solve_time_s = 0.0
        self.scale = layout.load_scale()
        self._assemble()
        self._persistent = None
        self._persistent_qp = None
        self._beta_memo: tuple | None = None
        self._row_memo: tuple | None = None
        self._q_max: bool | None = None  # maximise_t of the persistent solver's q

    def set_layout(self, layout: Layout) -> None:
        """Use the same contacts under another applied wrench (``layout.with_wrench``).

        Only ``b`` of the equilibrium rows (the first six, ``G x = -w``) and the load scale
        change; the assembled matrix and the persistent solvers are kept.
        """
        if layout.G is not self.layout.G and not (
                layout.G.shape == self.layout.G.shape and np.array_equal(layout.G, self.layout.G)):
            raise InputError("layout", "set_layout needs the same contacts (build a new "
                             "OpeningProgram)")
        self.layout = layout
        self.scale = layout.load_scale()
        self._b[:6] = -np.asarray(layout.w, dtype=float)

    # ----- assembly -----------------------------------------------------------------------
    def _assemble(self) -> None:
        lay, nv, t = self.layout, self.nv, self.t_idx
        rows: list[int] = []
        cols: list[int] = []
        base: list[float] = []
        fac: list[int] = []
        if lay.has_upper_bounds() or any(c.fn_min > 0 for c in lay.contacts) or (
                lay.problem.constraints):
            b = ProgramBuilder(nv)
            lay.add_equilibrium(b)
            lay.add_bounds(b)
            lay.add_linear_constraints(b)
            static = b.build(None, np.zeros(nv))
            S = static.A.tocoo()
            static_b = static.b
            n_zero = sum(c.dim for c in static.cones if c.kind == "zero")
            n_nonneg = sum(c.dim for c in static.cones if c.kind == "nonneg")
        else:  # equilibrium only: G x = -w
            S = sp.coo_matrix(lay.G)
            static_b = -lay.w
            n_zero, n_nonneg = 6, 0
        rows += S.row.tolist()
        cols += S.col.tolist()
        base += S.data.tolist()
        fac += [0] * S.nnz
        rhs = [static_b]
        n_atoms = len(self.cones)
        # factor vector: [1, sin(beta_k) (atoms), cos(beta_k) (atoms), rho_r (rows)]
        SIN, COS = 1, 1 + n_atoms
        rho_start = 1 + 2 * n_atoms
        r = n_zero + n_nonneg
        n_rho = 0
        self._rho_rows: list[tuple[int, int, int]] = []  # (atom, row within atom, rho index)

        def put(row: int, col: int, value: float, f: int) -> None:
            rows.append(row)
            cols.append(col)
            base.append(value)
            fac.append(f)

        # fn >= 0 per atom, then -1 <= t <= cap
        for cone in self.cones:
            put(r, cone.fn_idx, -1.0, 0)
            r += 1
        put(r, t, 1.0, 0)  # cap - t >= 0
        self._cap_row = r
        put(r + 1, t, -1.0, 0)  # t + T_FLOOR >= 0
        r += 2
        extra_rhs = np.zeros(r - n_zero - n_nonneg)
        extra_rhs[-2] = 0.0
        extra_rhs[-1] = T_FLOOR
        rhs.append(extra_rhs)
        # polyhedral rows (nonneg): A = -(sin fn - cos M tau - rho t)
        for k, cone in enumerate(self.cones):
            if cone.kind != "poly":
                continue
            for j, Mj in enumerate(cone.M):
                put(r, cone.fn_idx, -1.0, SIN + k)
                for col, val in zip(cone.tau_idx, Mj, strict=True):
                    if val != 0.0:
                        put(r, int(col), float(val), COS + k)
                put(r, t, 1.0, rho_start + n_rho)
                self._rho_rows.append((k, j, n_rho))
                n_rho += 1
                r += 1
        n_poly_rows = r - n_zero - n_nonneg - len(extra_rhs)
        rhs.append(np.zeros(n_poly_rows))
        cone_list = [Cone("zero", n_zero), Cone("nonneg", r - n_zero)]
        # second-order cones: (sin fn - rho t, cos M tau) in SOC
        for k, cone in enumerate(self.cones):
            if cone.kind != "soc":
                continue
            start = r
            put(r, cone.fn_idx, -1.0, SIN + k)
            put(r, t, 1.0, rho_start + n_rho)
            self._rho_rows.append((k, 0, n_rho))
            n_rho += 1
            r += 1
            for Mi in cone.M:
                for col, val in zip(cone.tau_idx, Mi, strict=True):
                    if val != 0.0:
                        put(r, int(col), -float(val), COS + k)
                r += 1
            cone_list.append(Cone("soc", r - start))
        rhs.append(np.zeros(r - len(np.concatenate(rhs))))
        R = np.array(rows, dtype=int)
        C = np.array(cols, dtype=int)
        self._base = np.array(base, dtype=float)
        self._fac = np.array(fac, dtype=int)
        order = np.lexsort((R, C))
        R, C = R[order], C[order]
        self._base, self._fac = self._base[order], self._fac[order]
        indptr = np.concatenate([[0], np.cumsum(np.bincount(C, minlength=self.nv))])
        self._indices, self._indptr = R.astype(np.int64), indptr.astype(np.int64)
        self._m = r
        self._b = np.concatenate(rhs)
        self._cones = cone_list
        self._factors = np.ones(rho_start + n_rho)
        self._n_atoms = n_atoms
        self._A = sp.csc_matrix((self._base.copy(), self._indices, self._indptr),
                                shape=(self._m, self.nv))
        self._P0 = sp.csc_matrix((self.nv, self.nv))
        # stacked gauge rows: v = Gm @ x, every atom's rows contiguous (one cone kind)
        self._soc = all(c.kind == "soc" for c in self.cones)
        gm_rows = [np.zeros(self.nv)]
        row_atom = []
        for k, cone in enumerate(self.cones):
            for Mi in cone.M:
                g = np.zeros(self.nv)
                g[cone.tau_idx] = Mi
                gm_rows.append(g)
                row_atom.append(k)
        self._Gm = np.array(gm_rows[1:])
        self._row_atom = np.array(row_atom, dtype=int)
        self._row_start = np.searchsorted(self._row_atom, np.arange(n_atoms))
        self._fn_idx = np.array([c.fn_idx for c in self.cones], dtype=int)
        self._atom_start = np.asarray(self.layout.offsets, dtype=int)

    def set_opening(self, opening: Opening) -> None:
        """Use other rates and offsets (the program's structure does not change)."""
        self.opening = opening
        self.s_max = opening.s_max(self.alpha)

    def betas(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Half-angles per atom at level ``s`` [rad] and whether each moves with ``s``
        (the last level's arrays are kept: a trial asks for them several times; read-only)."""
        op = self.opening
        memo = self._beta_memo
        if memo is not None and memo[0] == s and memo[1] is op:
            return memo[2]
        raw = (self.alpha - op.offset - op.rate * s)[self.atom_contact]
        moving = (raw > 0.0) & (raw < HALF_PI) & (op.rate[self.atom_contact] > 0)
        out = (np.clip(raw, 0.0, HALF_PI), moving)
        self._beta_memo = (s, op, out)
        return out

    def program(self, s: float, rho: np.ndarray | None = None, cap: float = 1.0,
                P: sp.csc_matrix | None = None, maximise_t: bool = False) -> ConicProgram:
        """The program at level ``s`` (see the module docstring for ``rho``, ``cap``)."""
        beta, _ = self.betas(s)
        f = self._factors
        n = self._n_atoms
        f[1 : 1 + n] = np.sin(beta)
        f[1 + n : 1 + 2 * n] = np.cos(beta)
        f[1 + 2 * n :] = 0.0 if rho is None else rho
        self._A.data = self._base * f[self._fac]
        b = self._b.copy()
        b[self._cap_row] = cap
        q = np.zeros(self.nv)
        if maximise_t:
            q[self.t_idx] = -1.0
        return ConicProgram(self._P0 if P is None else P, q, self._A, b, list(self._cones))

    # ----- solving ------------------------------------------------------------------------
    def solve(self, s: float, rho: np.ndarray | None = None, cap: float = 1.0,
              maximise_t: bool = False) -> RawResult:
        """Solve at level ``s`` with the persistent solver (no quadratic term)."""
        prog = self.program(s, rho, cap, maximise_t=maximise_t)
        if self._persistent is None:
            self._persistent = self.backend.persistent(prog)
        else:  # q only changes with maximise_t
            self._persistent.update(A=prog.A, b=prog.b,
                                    q=None if maximise_t == self._q_max else prog.q)
        self._q_max = maximise_t
        raw = self._persistent.solve()
        self.solves += 1
        self.solve_time_s += raw.solve_time_s
        return raw

    def least_norm(self, s: float) -> RawResult:
        """Least ``Σ weight_i ||f_i||²`` among the distributions at level ``s`` (a second
        persistent solver: ``P`` is fixed per layout, only ``A`` and ``b`` change)."""
        if self._persistent_qp is None:
            diag = np.zeros(self.nv)
            diag[: self.layout.nx] = 2.0 * self.layout.weight_diagonal()
            prog = self.program(s, P=sp.diags(diag, format="csc"))
            prog.A = prog.A.copy()
            self._persistent_qp = self.backend.persistent(prog)
        else:
            prog = self.program(s)
            self._persistent_qp.update(A=prog.A, b=prog.b, q=prog.q)
        raw = self._persistent_qp.solve()
        self.solves += 1
        self.solve_time_s += raw.solve_time_s
        return raw

    # ----- measures of a distribution ------------------------------------------------------
    def _row_values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gauge of every atom and of every cone row (soc: one per atom) [N] (kept for the
        last ``x``: a trial's verdict, level and next rates all need them)."""
        memo = self._row_memo
        if memo is not None and memo[0].shape == x.shape and np.array_equal(memo[0], x):
            return memo[1]
        v = self._Gm[:, : len(x)] @ x
        if self._soc:
            g = np.sqrt(np.bincount(self._row_atom, v * v, minlength=self._n_atoms))
            out = (g, g)
        else:
            out = (np.maximum.reduceat(v, self._row_start), v)
        self._row_memo = (x.copy(), out)
        return out

    def atom_angles(self, x: np.ndarray) -> np.ndarray:
        """Cone angle ``atan2(g, fn)`` of every atom [rad]; NaN for negligible forces."""
        x = x if len(x) == self.layout.nx else x[: self.layout.nx]
        g, _ = self._row_values(x)
        theta = np.arctan2(g, x[self._fn_idx])
        size = np.sqrt(np.add.reduceat(x * x, self._atom_start))
        theta[size <= 1e-9 * self.scale] = np.nan
        return theta

    def level_of(self, x: np.ndarray) -> float:
        """Largest level ``s <= s_max`` whose opened cones contain ``x`` [rad]."""
        theta = self.atom_angles(x)
        op = self.opening
        rate = op.rate[self.atom_contact]
        room = (self.alpha - op.offset)[self.atom_contact] - theta
        use = (rate > 0) & np.isfinite(theta)
        if not np.any(use):
            return self.s_max
        return float(min(self.s_max, np.min(room[use] / rate[use])))

    def contains(self, x: np.ndarray, s: float, tol: float) -> bool:
        """Whether every atom of ``x`` lies in its cone of level ``s`` to ``tol`` [N]."""
        x = x if len(x) == self.layout.nx else x[: self.layout.nx]
        beta, _ = self.betas(s)
        fn = x[self._fn_idx]
        if np.any(fn < -tol):
            return False
        g, _ = self._row_values(x)
        slack = g * np.cos(beta) - fn * np.sin(beta)
        return bool(np.all((slack <= tol) | (beta >= HALF_PI)))

    def uniform_rho(self, s: float) -> np.ndarray:
        """``rho_r = p_i * load scale / atoms`` on the moving rows (no iterate needed)."""
        _, moving = self.betas(s)
        unit = self.scale / max(self._n_atoms, 1)
        per_atom = self.opening.rate[self.atom_contact] * unit * moving
        return per_atom if self._soc else per_atom[self._row_atom]

    def rho(self, x: np.ndarray, s: float) -> np.ndarray:
        """``-d sigma_r / d s`` of every cone row at ``x`` and level ``s`` [N/rad]."""
        x = x if len(x) == self.layout.nx else x[: self.layout.nx]
        beta, moving = self.betas(s)
        _, rows = self._row_values(x)
        rate = self.opening.rate[self.atom_contact] * moving
        fn = x[self._fn_idx]
        if self._soc:
            return rate * (fn * np.cos(beta) + rows * np.sin(beta))
        k = self._row_atom
        return rate[k] * (fn[k] * np.cos(beta[k]) + rows * np.sin(beta[k]))


# ---------------------------------------------------------------------------------------
@dataclass
class LevelResult:
    """Outcome of a level search.

    Attributes
    ----------
    status
        ``optimal``, ``infeasible`` (not even at ``s_lo``) or ``solver_error``.
    level
        ``s*`` [rad] (a level at which a distribution was found), or ``None``.
    x
        A distribution at ``level`` (local coordinates, length ``nx``), or ``None``.
    history
        ``{"level", "feasible"}`` per solve, in order.
    """

    status: str
    level: float | None = None
    x: np.ndarray | None = None
    history: list[dict] = field(default_factory=list)
    message: str = ""


def _feasible(prog: OpeningProgram, s: float, history: list[dict]) -> tuple[bool | None, RawResult]:
    raw = prog.solve(s)
    ok = {"optimal": True, "infeasible": False}.get(raw.status)
    if ok is None:
        # a pure feasibility problem with a thin interior can defeat the solver; the
        # max-t program always has an interior and its sign decides
        alt = prog.solve(s, rho=prog.uniform_rho(s), cap=max(prog.s_max - s, 0.0),
                         maximise_t=True)
        if alt.status == "optimal":
            raw = alt
            ok = bool(alt.x[prog.t_idx] >= 0.0)
    if ok:
        # a level counts as feasible when the returned distribution is in its cones
        ok = prog.contains(raw.x, s, FEAS_TOL * prog.scale)
    history.append({"level": float(s), "feasible": bool(ok)})
    return ok, raw


def incremental(prog: OpeningProgram, s_lo: float, step: float) -> LevelResult:
    """The paper's procedure: open every cone from closed (``s_max``) in steps of ``step``
    [rad] until a distribution exists; the first feasible level is returned (so
    ``s* - step < level <= s*``).  Below ``s_lo`` the problem is declared infeasible."""
    hist: list[dict] = []
    j = 0
    while True:
        s = prog.s_max - j * step
        if s < s_lo:
            s = s_lo
        ok, raw = _feasible(prog, s, hist)
        if ok is None:
            return LevelResult("solver_error", history=hist, message=f"at s={s}: {raw.message}")
        if ok:
            return LevelResult("optimal", s, raw.x[: prog.layout.nx], hist)
        if s <= s_lo:
            return LevelResult("infeasible", history=hist)
        j += 1


def bisection(prog: OpeningProgram, s_lo: float, tol: float) -> LevelResult:
    """Bisection on ``s`` in ``[s_lo, s_max]`` to a bracket width ``tol`` [rad]; returns the
    feasible end."""
    hist: list[dict] = []
    ok, raw = _feasible(prog, s_lo, hist)
    if ok is None:
        return LevelResult("solver_error", history=hist, message=raw.message)
    if not ok:
        return LevelResult("infeasible", history=hist)
    lo, hi, x = s_lo, prog.s_max, raw.x
    ok, raw = _feasible(prog, hi, hist)
    if ok:
        return LevelResult("optimal", hi, raw.x[: prog.layout.nx], hist)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        ok, raw = _feasible(prog, mid, hist)
        if ok is None:
            # near the boundary the interior is too thin for the solver: stop here
            hist[-1]["feasible"] = False
            break
        if ok:
            lo, x = mid, raw.x
        else:
            hi = mid
    return LevelResult("optimal", lo, x[: prog.layout.nx], hist)


def _reliable(raw: RawResult) -> bool:
    """False for the solvers' reduced-accuracy answers (Clarabel ``AlmostSolved``, cvxpy
    ``optimal_inaccurate``)."""
    word = raw.message.lower()
    return "almost" not in word and "inaccurate" not in word


def _trial(prog: OpeningProgram, s: float, x_ref: np.ndarray | None
           ) -> tuple[bool | None, float, np.ndarray | None, RawResult]:
    """One max-t solve at level ``s``: (feasible?, t, x, raw); ``None``: undecided."""
    rho = prog.uniform_rho(s) if x_ref is None else prog.rho(x_ref, s)
    raw = prog.solve(s, rho=rho, cap=max(prog.s_max - s, 0.0), maximise_t=True)
    feas_tol = FEAS_TOL * prog.scale
    if raw.status == "optimal":
        t = float(raw.x[prog.t_idx])
        x = raw.x[: prog.layout.nx].copy()
        if prog.contains(x, s, feas_tol):  # (a tiny negative t is round-off then)
            return True, max(t, 0.0), x, raw
        if t < 0.0 and _reliable(raw):
            return False, t, x, raw
    elif raw.status == "infeasible":
        return False, -math.inf, None, raw
    # undecided: ask the plain feasibility problem
    alt = prog.solve(s)
    if alt.status == "infeasible":
        return False, -math.inf, None, alt
    if alt.status == "optimal" and prog.contains(alt.x, s, feas_tol):
        return True, 0.0, alt.x[: prog.layout.nx].copy(), alt
    return None, 0.0, None, raw


def fast(prog: OpeningProgram, s_lo: float, tol: float = 1e-8, max_iter: int = 40,
         start: tuple[float, np.ndarray] | None = None) -> LevelResult:
    """Safeguarded Newton iteration on the level (see :mod:`forcedist.margin`).

    Each step solves, at a trial level ``L``, ``max t`` subject to the rows
    ``sigma_r(x; L) >= rho_r t`` with ``rho_r = -d sigma_r/ds`` at the best distribution
    found so far.  A distribution in the cones of ``L`` proves ``L <= s*``; ``t < 0`` (from a
    full-accuracy solve) proves ``F(L)`` empty, ``L > s*``.  ``L + t`` is the first-order
    estimate of ``s*`` and the next trial, kept strictly inside the bracket ``[lo, hi]``
    (else its midpoint).  When the predicted gain is below ``GAIN_TOL`` (the solvers'
    accuracy on ``t``), the trial ``lo + tol`` must be proven infeasible; the search stops
    once ``hi - lo <= tol`` [rad] with ``hi`` proven, and returns ``lo`` with its distribution.

    ``start = (level, x)`` (a warm start, e.g. the previous solve of a
    :class:`~forcedist.Distributor`): the first trials are made at ``level`` and then at
    the Newton estimates from there (rates of ``x``, then of each trial's distribution);
    every verdict is still the exact oracle's, so the proven bracket and the stopping rule
    are those of a cold start.  Without a feasible level in ``WARM_TRIES`` trials the cold
    start at ``s_lo`` follows (the upper end already proven).
    """
    hist: list[dict] = []
    hi, hi_proven = prog.s_max, False
    pending: tuple[float, float, np.ndarray] | None = None  # a feasible trial to process
    if start is not None:
        trial, x_ref = min(max(float(start[0]), s_lo), prog.s_max), start[1]
        for _ in range(WARM_TRIES):
            ok, t, x, raw = _trial(prog, trial, x_ref)
            hist.append({"level": float(trial), "feasible": bool(ok)})
            if ok:
                pending = (trial, t, x)
                break
            if ok is None or trial <= s_lo:
                break
            hi, hi_proven = min(hi, trial), True
            if not trial + t > s_lo:  # (t = -inf: proven by an infeasibility certificate)
                break
            if x is not None:  # rates at the best distribution of this (too high) level
                x_ref = x
            trial = max(s_lo, trial + t)
    if pending is None:
        ok, t, x, raw = _trial(prog, s_lo, None)
        hist.append({"level": float(s_lo), "feasible": bool(ok)})
        if ok is None:
            return LevelResult("solver_error", history=hist, message=raw.message)
        if not ok:
            return LevelResult("infeasible", history=hist)
        x_lo = x
        lo = max(s_lo, prog.level_of(x_lo))
        trial = max(lo, min(s_lo + t, hi))
        if hi_proven and not lo < trial < hi:
            trial = 0.5 * (lo + hi)
    else:
        lo, x_lo = pending[0], pending[2]
    probe = tol
    widths: list[float] = []
    for _ in range(max_iter):
        if pending is None:
            if lo >= prog.s_max - GAIN_TOL:
                return LevelResult("optimal", prog.s_max, x_lo, hist)
            if hi_proven and hi - lo <= tol * (1.0 + 1e-6):
                return LevelResult("optimal", lo, x_lo, hist)
            ok, t, x, raw = _trial(prog, trial, x_lo)
            hist.append({"level": float(trial), "feasible": bool(ok)})
        else:
            (trial, t, x), ok, pending = pending, True, None
        if ok:
            level = max(trial, prog.level_of(x))
            if level >= lo:
                lo, x_lo = level, x
            if trial + t > lo + GAIN_TOL:
                guess, probe = trial + t, tol
            else:  # no gain predicted: prove it at lo + tol (growing if that succeeds)
                guess, probe = lo + probe, 4.0 * probe
        else:
            # infeasible, or undecided by the solver: within round-off of the boundary
            hi, hi_proven = min(hi, trial), True
            guess = trial + t if ok is False else -math.inf
        widths.append(hi - lo)
        slow = hi_proven and len(widths) > 2 and widths[-1] > 0.5 * widths[-3]
        if hi_proven and (slow or not lo < guess < hi - tol):
            guess = 0.5 * (lo + hi)  # Newton too slow or outside the bracket: bisect
            widths.clear()
        elif not lo < guess < hi:
            guess = hi
        trial = min(guess, prog.s_max)
    return LevelResult("optimal", lo, x_lo, hist,
                       message=f"fast method: bracket {hi - lo:.2e} rad after {max_iter} steps")


ALGORITHMS: dict[str, Callable[..., LevelResult]] = {
    "fast": fast, "bisection": bisection, "incremental": incremental}
