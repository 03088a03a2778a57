"""The cone opening program behind ``max_margin`` (docs/design.md §5), assembled once per layout.

Contact ``i`` (rate ``p_i``, offset ``c_i`` [rad]) is opened at level ``s`` to the half-angle
``beta_i(s) = clip(alpha_i - c_i - p_i s, 0, pi/2)``; every atom's cone row is written
``fn sin(beta) - g(tau) cos(beta) >= rho t``, so one sparsity pattern serves every level
from the closed cone to the half-space and only numbers change between solves.  After the
forces comes one slack ``t`` [rad]: idle (``rho = 0``) in feasibility, bisection and the
final least-norm solve; the first-order model of "the row still holds at level ``s + t``"
in the fast method's trials.

Max-t trials are solved in forces divided by the load scale, the other programs in N (with
``t``'s box stated in units of the load scale); every method takes and returns forces in N.
Two persistent solvers: trials and feasibility problems, and the least-norm QP.  The
details and the reasons for these choices: docs/design.md §26.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from ..backends import Backend, PersistentSolver, RawResult
from ..conic import Cone, ConicProgram, ProgramBuilder
from ..dual_newton import DualNewton
from ..errors import InputError
from ..layout import Layout
from ..verify import load_scale

HALF_PI = 0.5 * math.pi
NEWTON_LEAST_NORM = True
"""Whether :meth:`OpeningProgram.least_norm` tries the certified dual Newton method first."""
POLISH_TRIALS = False
"""Whether the level trials' answers get the backend's active-set polish (the final
least-norm solve always does; docs/design.md §26)."""
DECIDED = frozenset({"optimal", "infeasible", "unbounded"})
"""Statuses of a trial that decide it; an unpolished trial with any other is re-solved polished."""
T_FLOOR = 1.0
"""Lower bound of the slack variable ``t`` [rad] (keeps the max-t program bounded below)."""


@dataclass(frozen=True)
class AtomCone:
    """Cross-section of one atom's cone.

    ``kind`` ``soc`` (``g = ||M tau||``) or ``poly`` (``g = max_j M_j·tau``); ``tau_idx`` are the
    indices in ``x`` of ``tau``, ``fn_idx`` of ``fn``; ``M`` has shape ``(r, len(tau_idx))``.
    """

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
        """``g_r(tau)`` of every cone row (``soc``: one value) [N]."""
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
        twist = a.mu / a.torsion if a.torsion is not None else 0.0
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
            M = np.vstack(
                [
                    np.column_stack([c, np.full(len(c), twist)]),
                    np.column_stack([c, np.full(len(c), -twist)]),
                ]
            )
        else:
            M = np.vstack(
                [np.column_stack([c, np.zeros(len(c))]), [[0.0, 0.0, twist], [0.0, 0.0, -twist]]]
            )
        out.append(AtomCone("poly", o + 2, tau, M))
    return out


class Measure(NamedTuple):
    """What the level searches need of one distribution (:meth:`OpeningProgram.measure`).

    Attributes
    ----------
    g
        Gauge ``g(tau)`` per atom [N], shape ``(atoms,)``.
    rows
        Gauge of every cone row [N] (``soc``: one per atom).
    fn
        Normal force per atom [N].
    tiny
        Atoms whose force is below ``1e-9`` of the load scale (their angle is meaningless).
    """

    g: np.ndarray
    rows: np.ndarray
    fn: np.ndarray
    tiny: np.ndarray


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
        Solver route; two persistent solvers are kept (trials and feasibility problems, the
        least-norm problem).
    opening
        Rates and offsets per contact.
    """

    def __init__(self, layout: Layout, backend: Backend, opening: Opening) -> None:
        self.layout = layout
        self.backend = backend
        self.alpha = np.array([c.alpha for c in layout.contacts])
        self.cones = atom_cones(layout)
        self.atom_contact = np.asarray(layout.atom_contact)
        self.set_opening(opening)
        self.nv = layout.nx + 1
        self.t_idx = layout.nx
        self.solves = 0
        self.solve_time_s = 0.0
        self.scale = load_scale(layout)
        self._assemble()
        # persistent solver of trials and feasibility problems
        self._lp: PersistentSolver | None = None
        self._lp_max: bool | None = None  # whether its q is -e_t
        self._qp: PersistentSolver | None = None  # persistent solver of the least-norm problem
        self._beta_memo: tuple | None = None
        self._ls: tuple[np.ndarray, ...] | None = None  # W⁻¹Gᵀ, (GW⁻¹Gᵀ)⁻¹ (once)
        self._newton: DualNewton | bool | None = None  # (False: does not apply)
        self._newton_y = np.zeros((6, 6))
        self.newton_solves = 0  # least-norm points found by the dual Newton method
        self.tolerance: float | None = None  # the solver's gap tolerance (None: its default)

    def set_layout(self, layout: Layout) -> None:
        """Use the same contacts under another applied wrench (``layout.with_wrench``).

        Only ``b`` of the equilibrium rows (``rows["equilibrium"]``: ``G x = -w``) and the
        load scale change; the assembled matrix and the persistent solver are kept.
        """
        if layout.G is not self.layout.G and not (
            layout.G.shape == self.layout.G.shape and np.array_equal(layout.G, self.layout.G)
        ):
            raise InputError(
                "layout", "set_layout needs the same contacts (build a new OpeningProgram)"
            )
        self.layout = layout
        self.scale = load_scale(layout)
        self._b[self.rows["equilibrium"]] = -np.asarray(layout.w, dtype=float)

    def set_opening(self, opening: Opening) -> None:
        """Use other rates and offsets (the program's structure does not change)."""
        if opening is getattr(self, "opening", None):
            return
        self.opening = opening
        self.s_max = opening.s_max(self.alpha)
        self._rate = opening.rate[self.atom_contact]  # per atom
        self._room0 = (self.alpha - opening.offset)[self.atom_contact]  # [rad]
        self._rated = self._rate > 0
        self._inv_rate = np.divide(
            1.0, self._rate, out=np.zeros_like(self._rate), where=self._rated
        )
        self.all_open = bool(self._rated.all())  # every cone moves with s

    # ----- assembly -----------------------------------------------------------------------
    def _assemble(self) -> None:
        """Entries ``A[row, col] = base * factor[fac]``, in CSC order.

        The factor vector is ``[1, sin(beta_k) (atoms), cos(beta_k) (atoms), rho_r (rows)]``.
        """
        lay, nv, t = self.layout, self.nv, self.t_idx
        builder = ProgramBuilder(nv)
        lay.add_equilibrium(builder)
        lay.add_bounds(builder)
        lay.add_linear_constraints(builder)
        S, static_b, static_cones = builder.stacked_sparse()
        self.rows = builder.named_rows()  # the static rows come first in the program
        n_zero = sum(c.dim for c in static_cones if c.kind == "zero")
        n_lin = S.shape[0]
        S_coo = S.tocoo()
        sr, sc = S_coo.row.astype(int), S_coo.col.astype(int)
        rows, cols, base, fac = [sr], [sc], [S_coo.data], [np.zeros(len(sr), dtype=int)]

        def put(r: npt.ArrayLike, c: npt.ArrayLike, v: npt.ArrayLike, f: npt.ArrayLike) -> None:
            rows.append(np.asarray(r, dtype=int))
            cols.append(np.asarray(c, dtype=int))
            base.append(np.asarray(v, dtype=float))
            fac.append(np.asarray(f, dtype=int))

        cones = self.cones
        n_atoms = len(cones)
        SIN, COS, RHO = 1, 1 + n_atoms, 1 + 2 * n_atoms
        fn_idx = np.array([c.fn_idx for c in cones], dtype=int)
        # fn >= 0 per atom, then cap - t >= 0 and t + T_FLOOR >= 0
        r = n_lin + np.arange(n_atoms)
        put(r, fn_idx, -np.ones(n_atoms), np.zeros(n_atoms))
        self._cap_row = n_lin + n_atoms
        put([self._cap_row, self._cap_row + 1], [t, t], [1.0, -1.0], [0, 0])
        r0 = self._cap_row + 2
        b_extra = [np.zeros(n_atoms), [0.0, T_FLOOR]]
        soc = cones and cones[0].kind == "soc"
        row_atom, gm_rows = [], []
        self.rho_rows: list[tuple[int, int]] = []  # (atom, row within it) per rho entry
        cone_list = [Cone("zero", n_zero)]
        n_rho = 0
        if not soc:  # polyhedral rows (nonneg): -(fn sin - M tau cos - rho t) + s = 0
            for k, cone in enumerate(cones):
                for j, Mj in enumerate(cone.M):
                    self.rho_rows.append((k, j))
                    nz = np.flatnonzero(Mj)
                    put(
                        np.full(2 + len(nz), r0),
                        np.concatenate([[cone.fn_idx, t], cone.tau_idx[nz]]),
                        np.concatenate([[-1.0, 1.0], Mj[nz]]),
                        np.concatenate([[SIN + k, RHO + n_rho], np.full(len(nz), COS + k)]),
                    )
                    r0 += 1
                    n_rho += 1
                    row_atom.append(k)
                    gm_rows.append((cone.tau_idx, Mj))
            cone_list.append(Cone("nonneg", r0 - n_zero))
        else:  # second-order cones: (fn sin - rho t, cos M tau) in SOC
            cone_list.append(Cone("nonneg", r0 - n_zero))
            for k, cone in enumerate(cones):
                self.rho_rows.append((k, 0))
                put([r0, r0], [cone.fn_idx, t], [-1.0, 1.0], [SIN + k, RHO + k])
                nzr, nzc = np.nonzero(cone.M)
                put(r0 + 1 + nzr, cone.tau_idx[nzc], -cone.M[nzr, nzc], np.full(len(nzr), COS + k))
                cone_list.append(Cone("soc", 1 + cone.M.shape[0]))
                r0 += 1 + cone.M.shape[0]
                n_rho += 1
                row_atom += [k] * cone.M.shape[0]
                gm_rows += [(cone.tau_idx, Mi) for Mi in cone.M]
        R, C = np.concatenate(rows), np.concatenate(cols)
        order = np.lexsort((R, C))
        self._rows, self._cols = R[order], C[order]
        self._base = np.concatenate(base)[order]
        self._fac = np.concatenate(fac)[order]
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(C, minlength=nv))])
        self._m = r0
        self._n_lin = n_lin  # rows whose b is a force [N, N·m]: divided by the scale
        self._b = np.concatenate([static_b, *b_extra, np.zeros(r0 - n_lin - n_atoms - 2)])
        self._cones = cone_list
        self._factors = np.ones(RHO + n_rho)
        self._n_atoms = n_atoms
        self._soc = bool(soc)
        # objective: q = -e_t (max-t trials) or 0; P = diag over x (zero but least-norm)
        self._q_max = np.zeros(nv)
        self._q_max[t] = -1.0
        self._q_zero = np.zeros(nv)
        self._P_norm = 2.0 * lay.weight_diagonal()
        # stacked gauge rows: v = Gm @ x, every atom's rows contiguous
        g_r, g_c, g_v = [], [], []
        for i, (idx, Mi) in enumerate(gm_rows):
            g_r.append(np.full(len(idx), i))
            g_c.append(np.asarray(idx, dtype=int))
            g_v.append(np.asarray(Mi, dtype=float))
        self._Gm = sp.csr_matrix(
            (
                np.concatenate(g_v) if g_v else np.zeros(0),
                (
                    np.concatenate(g_r) if g_r else np.zeros(0, int),
                    np.concatenate(g_c) if g_c else np.zeros(0, int),
                ),
            ),
            shape=(len(gm_rows), lay.nx),
        )
        self._row_atom = np.array(row_atom, dtype=int)
        self._row_start = np.searchsorted(self._row_atom, np.arange(n_atoms))
        self._fn_idx = fn_idx
        self._atom_start = np.asarray(lay.offsets, dtype=int)
        self._tau_flat = np.concatenate([c.tau_idx for c in cones]).astype(int)
        self._tau_atom = np.repeat(np.arange(n_atoms), [len(c.tau_idx) for c in cones])
        self._x_atom = np.repeat(np.arange(n_atoms), np.diff(np.append(self._atom_start, lay.nx)))

    def betas(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Half-angles per atom at level ``s`` [rad] and whether each moves with ``s``.

        The last level's arrays are kept (a trial asks for them several times); read-only.
        """
        return self._angles(s)[:2]

    def _angles(
        self, s: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(beta, moving, sin beta, cos beta, rate * moving)`` per atom at level ``s``.

        The last level's arrays are kept; read-only.
        """
        op = self.opening
        memo = self._beta_memo
        if memo is not None and memo[0] == s and memo[1] is op:
            return memo[2]
        raw = self._room0 - self._rate * s
        moving = (raw > 0.0) & (raw < HALF_PI) & self._rated
        beta = raw.clip(0.0, HALF_PI)
        out = (beta, moving, np.sin(beta), np.cos(beta), self._rate * moving)
        self._beta_memo = (s, op, out)
        return out

    def _values(self, s: float, rho: np.ndarray | None, scaled: bool) -> np.ndarray:
        """Nonzero values of ``A`` at level ``s`` with rates ``rho`` [N/rad] (CSC order)."""
        _, _, sin, cos, _ = self._angles(s)
        f = self._factors
        n = self._n_atoms
        f[1 : 1 + n] = sin
        f[1 + n : 1 + 2 * n] = cos
        f[1 + 2 * n :] = 0.0 if rho is None else rho / (self.scale if scaled else 1.0)
        return self._base * f[self._fac]

    def _rhs(self, cap: float, scaled: bool) -> np.ndarray:
        b = self._b.copy()
        if scaled:
            b[: self._n_lin] /= self.scale
            b[self._cap_row] = cap
        else:  # t idle: its box in units of the load scale (see Units)
            b[self._cap_row] = cap * self.scale
            b[self._cap_row + 1] = T_FLOOR * self.scale
        return b

    def program(
        self,
        s: float,
        rho: np.ndarray | None = None,
        cap: float = 1.0,
        maximise_t: bool = False,
        quadratic: bool = False,
    ) -> ConicProgram:
        """The program at level ``s``; ``quadratic``: the least-norm objective.

        See the module docstring for ``rho`` [N/rad] and ``cap``.  Max-t programs are in forces
        divided by the load scale (see Units), the others in N.
        """
        scaled = maximise_t
        A = sp.csc_matrix(
            (self._values(s, rho, scaled), self._rows, self._indptr), shape=(self._m, self.nv)
        )
        nx = self.layout.nx
        if quadratic:
            P = sp.csc_matrix(
                (self._P_norm.copy(), np.arange(nx), np.concatenate([np.arange(nx + 1), [nx]])),
                shape=(self.nv, self.nv),
            )
        else:
            P = sp.csc_matrix((self.nv, self.nv))
        q = (self._q_max if maximise_t else self._q_zero).copy()
        return ConicProgram(
            P,
            q,
            A,
            self._rhs(cap, scaled),
            list(self._cones),
            rows=dict(self.rows),
            tolerance=self.tolerance,
        )

    # ----- solving ------------------------------------------------------------------------
    def solve(
        self,
        s: float,
        rho: np.ndarray | None = None,
        cap: float = 1.0,
        maximise_t: bool = False,
        quadratic: bool = False,
    ) -> RawResult:
        """Solve at level ``s`` with a persistent solver (arguments as :meth:`program`).

        The answer's ``x`` is in N.
        """
        scaled = maximise_t
        solver = self._qp if quadratic else self._lp
        if solver is None:
            solver = self.backend.persistent(self.program(s, rho, cap, maximise_t, quadratic))
            # trials and feasibility verdicts are checked independently of the solver
            # (contains, level_of, t < 0 at full accuracy): they need no polish
            solver.polish = quadratic or POLISH_TRIALS
        else:
            kwargs = {"A": self._values(s, rho, scaled), "b": self._rhs(cap, scaled)}
            if not quadratic and maximise_t != self._lp_max:
                kwargs["q"] = self._q_max if maximise_t else self._q_zero
            solver.update_values(**kwargs)
        if quadratic:
            self._qp = solver
        else:
            self._lp, self._lp_max = solver, maximise_t
        raw = solver.solve()
        self.solves += 1
        self.solve_time_s += raw.solve_time_s
        if not solver.polish and raw.status not in DECIDED:
            # an undecided unpolished trial (e.g. AlmostSolved at tight tolerances): the
            # polish of the same answer may still decide it, as it did before trials ran bare
            solver.polish = True
            try:
                raw = solver.solve()
            finally:
                solver.polish = quadratic or POLISH_TRIALS
            self.solves += 1
            self.solve_time_s += raw.solve_time_s
        if raw.x is not None and scaled:
            raw.x = raw.x.copy()
            raw.x[: self.layout.nx] *= self.scale
        return raw

    def least_norm(self, s: float) -> RawResult:
        """Least ``Σ weight_i ||f_i||²`` among the distributions at level ``s``.

        Where every cone of level ``s`` is a proper exact cone of point atoms with no
        bounds or linear limits, first by the dual Newton method
        (:class:`~forcedist.dual_newton.DualNewton`), whose answer is taken only when its
        KKT certificate holds (equilibrium, dual cones, complementarity); else, and when
        it does not certify, by the persistent QP solver (docs/design.md §26).
        """
        if NEWTON_LEAST_NORM:
            raw = self._newton_least_norm(s)
            if raw is not None:
                return raw
        return self.solve(s, quadratic=True)

    def _newton_least_norm(self, s: float) -> RawResult | None:
        """The certified dual Newton least-norm point at level ``s``, or ``None``."""
        if self._newton is None:
            self._newton = DualNewton.of(self.layout) or False
            lay = self.layout
            GW = lay.G / lay.weight_diagonal()
            self._newton_y = 2.0 * np.linalg.pinv(np.asarray(GW @ lay.G.T))
        if not isinstance(self._newton, DualNewton):
            return None
        beta = self._angles(s)[0]
        if not bool(np.all((beta > 1e-6) & (beta < HALF_PI - 1e-6))):
            return None  # a closed cone or a half-space: not a proper cone
        start = time.perf_counter()
        dn = self._newton.with_mu(np.tan(beta))
        w = np.asarray(self.layout.w, dtype=float)
        res = dn.solve_one(w, self._newton_y @ w)  # (certified, or None)
        if res is None:
            return None
        self.solves += 1  # (a program solved, by the dual Newton method)
        self.newton_solves += 1
        x = np.concatenate([res.x, [0.0]])  # t idle (rho = 0) at 0, inside its box
        return RawResult(
            "optimal",
            x,
            float(x[: self.layout.nx] @ (0.5 * self._P_norm * x[: self.layout.nx])),
            time.perf_counter() - start,
            message="dual Newton (KKT certified)",
        )

    def slope(self, raw: RawResult, s: float, ref: np.ndarray | Measure) -> float | None:
        """``dT/dL`` at ``L = s`` of the max-t program just solved; ``None`` without duals.

        From the duals of ``raw`` (with the rates of the distribution ``ref`` taken at ``L``) by the
        envelope theorem: ``dT/dL = -zᵀ (dA/dL v - db/dL)`` [-].
        """
        if raw.z is None or raw.x is None:
            return None
        m = ref if isinstance(ref, Measure) else self.measure(ref)
        _, _, sin, cos, p = self._angles(s)
        n = self._n_atoms
        # sums of z_row A_row,col x_col per factor: the sin/cos entries act on forces [N]
        # (1/scale in the solved units), the rho entries on t
        agg = np.bincount(
            self._fac,
            raw.z[self._rows] * self._base * raw.x[self._cols],
            minlength=len(self._factors),
        )
        k = slice(None) if self._soc else self._row_atom
        sig = m.fn[k] * sin[k] - m.rows * cos[k]  # sigma_r of the reference [N]
        dA_v = (
            agg[1 + n : 1 + 2 * n] @ (p * sin)
            - agg[1 : 1 + n] @ (p * cos)
            + agg[1 + 2 * n :] @ (p[k] ** 2 * sig)
        ) / self.scale
        capped = self.s_max - s > 0.0  # then cap = s_max - s + room: db/dL = -1
        return -(float(dA_v) + (raw.z[self._cap_row] if capped else 0.0))

    # ----- measures of a distribution ------------------------------------------------------
    def measure(self, x: np.ndarray) -> Measure:
        """Gauges, normal forces and negligible atoms of the distribution ``x`` [N].

        Every verdict, level and rate of a trial is computed from this one pass over ``x``.
        """
        x = x[: self.layout.nx]
        v = self._Gm @ x
        if self._soc:
            g = np.sqrt(np.bincount(self._row_atom, v * v, minlength=self._n_atoms))
            rows = g
        else:
            g, rows = np.maximum.reduceat(v, self._row_start), v
        tiny = np.add.reduceat(x * x, self._atom_start) <= (1e-9 * self.scale) ** 2
        return Measure(g, rows, x[self._fn_idx], tiny)

    def atom_angles(self, x: np.ndarray) -> np.ndarray:
        """Cone angle ``atan2(g, fn)`` of every atom [rad]; NaN for negligible forces."""
        m = self.measure(x)
        theta = np.arctan2(m.g, m.fn)
        theta[m.tiny] = np.nan
        return theta

    def level_of(self, x: np.ndarray | Measure) -> float:
        """Largest level ``s <= s_max`` whose opened cones contain ``x`` [rad]."""
        m = x if isinstance(x, Measure) else self.measure(x)
        levels = (self._room0 - np.arctan2(m.g, m.fn)) * self._inv_rate
        return float(levels.min(where=self._rated & ~m.tiny, initial=self.s_max))

    def contains(self, x: np.ndarray | Measure, s: float, tol: float) -> bool:
        """Whether every atom of ``x`` lies in its cone of level ``s`` to ``tol`` [N]."""
        m = x if isinstance(x, Measure) else self.measure(x)
        beta, _, sin, cos, _ = self._angles(s)
        if (m.fn < -tol).any():
            return False
        return bool(((m.g * cos - m.fn * sin <= tol) | (beta >= HALF_PI)).all())

    def uniform_rho(self, s: float) -> np.ndarray:
        """``rho_r = p_i * load scale / atoms`` on the moving rows (no iterate needed)."""
        per_atom = self._angles(s)[4] * (self.scale / max(self._n_atoms, 1))
        return per_atom if self._soc else per_atom[self._row_atom]

    def rho(self, x: np.ndarray | Measure, s: float) -> np.ndarray:
        """``-d sigma_r / d s`` of every cone row at ``x`` and level ``s`` [N/rad]."""
        m = x if isinstance(x, Measure) else self.measure(x)
        _, _, sin, cos, rate = self._angles(s)
        if self._soc:
            return rate * (m.fn * cos + m.rows * sin)
        k = self._row_atom
        return rate[k] * (m.fn[k] * cos[k] + m.rows * sin[k])

    def project(self, x: np.ndarray, s: float) -> np.ndarray:
        """``x`` [N] with the solver's round-off removed from the cones of level ``s``.

        Atoms whose force is below ``1e-9`` of the load scale are noise (their angle is
        meaningless) and become exact zeros (margin ``alpha``), as do atoms pulling
        (``fn <= 0``) in a cone narrower than the half-space; an atom left outside its opened
        cone by round-off has its tangential part scaled down radially onto the cone (a
        change of the order of the solver tolerance, visible in ``Solution.residual``).
        """
        x = x[: self.layout.nx].copy()
        m = self.measure(x)
        beta, _, sin, cos, _ = self._angles(s)
        narrow = beta < HALF_PI
        zero = m.tiny | (narrow & (m.fn <= 0.0))
        limit = np.where(narrow, sin, 1.0) * m.fn
        over = narrow & ~zero & (m.g * cos > limit)
        if over.any():
            factor = np.ones(self._n_atoms)
            factor[over] = limit[over] / (m.g[over] * cos[over])
            x[self._tau_flat] *= factor[self._tau_atom]
        if zero.any():
            x[zero[self._x_atom]] = 0.0
        return x

    def least_squares_start(self, x0: np.ndarray | None = None) -> tuple[float, np.ndarray] | None:
        """The equilibrium nearest ``x0`` (default 0) in the weighted norm, with its level [rad].

        ``x = x0 - W⁻¹Gᵀ(GW⁻¹Gᵀ)⁻¹(G x0 + w)`` (cones and bounds ignored), if every atom pushes
        (``fn > 0``); else ``None``.
        """
        lay = self.layout
        if self._ls is None:
            GW = lay.G / lay.weight_diagonal()
            try:
                self._ls = (GW.T, np.linalg.inv(GW @ lay.G.T))
            except np.linalg.LinAlgError:
                self._ls = ()
        if not self._ls:
            return None
        GWt, inv = self._ls
        r = lay.w if x0 is None else lay.G @ x0[: lay.nx] + lay.w
        x = -(GWt @ (inv @ r))
        if x0 is not None:
            x += x0[: lay.nx]
        if (x[self._fn_idx] <= 0.0).any():
            return None
        return self.level_of(x), x
