"""Equilibration of a conic program before any solver sees it (docs/design.md §Scaling).

A program ``min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`` is solved in the variables
``x = β D x̃`` with the rows multiplied by ``E`` and the objective by ``c``::

    Ã = E A D,   b̃ = E b / β,   P̃ = c β² D P D,   q̃ = c β D q.

``D`` and ``E`` are positive diagonals from a few cone-aware Ruiz passes (``E`` is uniform
within each second-order and power cone, so ``s̃ = E s / β`` stays in ``K``): force rows
and moment rows of a grasp map, torsion and force columns all come to unit size, which is
the "lengths by the contact spread" of the design.  ``β`` is the magnitude of the
equilibrium right-hand side (the load), ``c`` brings the objective data to unit size.  A
load of 1e-3 N and one of 1e6 N then reach the solver as the same numbers, and its
absolute tolerances act as relative ones.  Answers are mapped back exactly:
``x = β D x̃``, ``z = E z̃ / (c β)``, objective ``/ c``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .conic import ConicProgram

RUIZ_PASSES = 8
"""Ruiz passes over rows and columns (each halves the log-spread of the norms)."""

FACTOR_LIMITS = (1e-8, 1e8)
"""Bounds of every diagonal factor of ``D`` and ``E``."""


def _block_ids(program: ConicProgram) -> np.ndarray:
    """Row -> block id: each row of a zero/nonneg cone its own block, each soc/pow3 cone one."""
    ids = np.empty(program.b.shape[0], dtype=np.int64)
    row = 0
    nxt = 0
    for c in program.cones:
        if c.kind in ("zero", "nonneg"):
            ids[row : row + c.dim] = np.arange(nxt, nxt + c.dim)
            nxt += c.dim
        else:
            ids[row : row + c.dim] = nxt
            nxt += 1
        row += c.dim
    return ids


def _zero_rows(program: ConicProgram) -> np.ndarray:
    mask = np.zeros(program.b.shape[0], dtype=bool)
    row = 0
    for c in program.cones:
        if c.kind == "zero":
            mask[row : row + c.dim] = True
        row += c.dim
    return mask


def _colmax(M: sp.csc_matrix) -> np.ndarray:
    A = abs(M).tocsc()
    out = np.zeros(M.shape[1])
    nz = np.diff(A.indptr) > 0
    out[nz] = np.maximum.reduceat(A.data, A.indptr[:-1][nz]) if A.nnz else 0.0
    return out


def _rowmax(M: sp.csc_matrix) -> np.ndarray:
    return _colmax(M.T.tocsc())


@dataclass(frozen=True)
class Scaling:
    """The diagonal scaling of one program structure (see the module docstring).

    Attributes
    ----------
    col
        ``D``, shape ``(nv,)``.
    row
        ``E``, shape ``(m,)``, uniform within every soc/pow3 cone.
    beta
        ``β`` [the program's own units, e.g. N]: the load magnitude.
    cost
        ``c``, the objective multiplier.
    zero_rows
        Rows of the zero cones (their ``b`` sets ``β``), shape ``(m,)`` bool.
    """

    col: np.ndarray
    row: np.ndarray
    beta: float
    cost: float
    zero_rows: np.ndarray

    @classmethod
    def of(cls, program: ConicProgram) -> Scaling:
        """Equilibrate ``program``'s ``A`` and ``P``, then choose ``β`` and ``c``."""
        m, nv = program.A.shape
        blocks = _block_ids(program)
        nblocks = int(blocks.max()) + 1 if m else 0
        D = np.ones(nv)
        E = np.ones(m)
        A = sp.csc_matrix(program.A)
        P = sp.csc_matrix(program.P)
        P = (P + sp.triu(P, k=1).T).tocsc()
        lo, hi = FACTOR_LIMITS
        for _ in range(RUIZ_PASSES):
            As = sp.diags(E) @ A @ sp.diags(D)
            Ps = sp.diags(D) @ P @ sp.diags(D)
            r = _rowmax(As.tocsc()) if m else np.zeros(0)
            if m:
                rb = np.zeros(nblocks)
                np.maximum.at(rb, blocks, r)
                r = rb[blocks]
            cnorm = np.maximum(_colmax(As.tocsc()), _colmax(Ps.tocsc()))
            with np.errstate(divide="ignore"):
                er = np.where(r > 0, 1.0 / np.sqrt(r), 1.0)
                dc = np.where(cnorm > 0, 1.0 / np.sqrt(cnorm), 1.0)
            E = np.clip(E * er, lo, hi)
            D = np.clip(D * dc, lo, hi)
        zero = _zero_rows(program)
        scaling = cls(D, E, 1.0, 1.0, zero)
        beta = scaling._beta(program.b, program.scale)
        cost = _cost(beta**2 * (sp.diags(D) @ P @ sp.diags(D)), beta * D * program.q)
        return dataclasses.replace(scaling, beta=beta, cost=cost)

    def _beta(self, b: np.ndarray, hint: float | None) -> float:
        """The load magnitude: largest scaled ``|b|`` of the zero rows, at least the
        program's stated ``scale`` (else of any row, else 1)."""
        eb = np.abs(self.row * b)
        if hint is not None and hint > 0 and self.zero_rows.any():
            eb_zero = eb[self.zero_rows]
            return max(float(eb_zero.max()), hint * float(self.row[self.zero_rows].max()))
        for rows in (eb[self.zero_rows], eb):
            top = float(rows.max()) if rows.size else 0.0
            if top > 0 and np.isfinite(top):
                return top
        return 1.0

    def with_rhs(self, program: ConicProgram) -> Scaling:
        """The same ``D``, ``E`` with ``β`` (and ``c``) refreshed for ``program``'s data.

        ``c β²`` is kept where ``P ≠ 0``, so that the scaled ``P̃`` stays unchanged; for a
        linear objective ``c`` renormalises ``q̃``.
        """
        beta = self._beta(program.b, program.scale)
        if program.P.nnz:
            cost = self.cost * self.beta**2 / beta**2
        else:
            cost = _cost(None, beta * self.col * program.q)
        return dataclasses.replace(self, beta=beta, cost=cost)

    # ----- data ----------------------------------------------------------------------
    def a_factors(self, A: sp.csc_matrix) -> np.ndarray:
        """Multiplier of each stored nonzero of ``A`` (its CSC order)."""
        cols = np.repeat(np.arange(A.shape[1]), np.diff(A.indptr))
        return self.row[A.indices] * self.col[cols]

    def p_factors(self, P: sp.csc_matrix) -> np.ndarray:
        """Multiplier of each stored nonzero of ``P`` (its CSC order)."""
        cols = np.repeat(np.arange(P.shape[1]), np.diff(P.indptr))
        return self.cost * self.beta**2 * self.col[P.indices] * self.col[cols]

    def b(self, b: np.ndarray) -> np.ndarray:
        return self.row * np.asarray(b, dtype=float) / self.beta

    def q(self, q: np.ndarray) -> np.ndarray:
        return self.cost * self.beta * self.col * np.asarray(q, dtype=float)

    def apply(self, program: ConicProgram) -> ConicProgram:
        """The scaled program (same sparsity, same cones, same requested tolerance)."""
        A = sp.csc_matrix(program.A)
        P = sp.csc_matrix(program.P)
        As = sp.csc_matrix((A.data * self.a_factors(A), A.indices, A.indptr), shape=A.shape)
        Ps = sp.csc_matrix((P.data * self.p_factors(P), P.indices, P.indptr), shape=P.shape)
        return ConicProgram(Ps, self.q(program.q), As, self.b(program.b), program.cones,
                            program.tolerance, 1.0)

    def unscale(self, raw):  # type: ignore[no-untyped-def]
        """A backend result of the scaled program, in the original program's units."""
        x = None if raw.x is None else self.beta * self.col * np.asarray(raw.x)
        z = None if raw.z is None else self.row * np.asarray(raw.z) / (self.cost * self.beta)
        obj = float(raw.objective) / self.cost
        return dataclasses.replace(raw, x=x, z=z, objective=obj)


def _cost(P: sp.spmatrix | None, q: np.ndarray) -> float:
    top = float(np.max(np.abs(q))) if q.size else 0.0
    if P is not None and P.nnz:
        top = max(top, float(abs(P).max()))
    return 1.0 / top if top > 0 and np.isfinite(top) else 1.0
