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
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from .conic import ConicProgram

RUIZ_PASSES = 3
"""Ruiz passes over rows and columns (each halves the log-spread of the norms)."""

FACTOR_LIMITS = (1e-8, 1e8)
"""Bounds of every diagonal factor of ``D`` and ``E``."""

BETA_LIMITS = (1e-150, 1e150)
"""Bounds of ``β``, so that ``β²`` stays a finite float whatever the input."""
FEW_ZERO_ROWS = 24
"""Up to this many zero-cone rows ``β`` is taken on Python floats (a few numpy calls fewer)."""


def _block_ids(program: ConicProgram) -> np.ndarray:
    """Row -> block id: each row of a zero/nonneg cone its own block, each soc/pow3 cone one."""
    dims = np.array([c.dim for c in program.cones], dtype=np.int64)
    single = np.array([c.kind in ("zero", "nonneg") for c in program.cones], dtype=bool)
    first = np.zeros(program.b.shape[0], dtype=np.int64)  # 1 where a block starts
    starts = np.cumsum(dims) - dims
    first[starts[~single]] = 1
    first[np.repeat(single, dims)] = 1
    return np.cumsum(first) - 1


def _zero_rows(program: ConicProgram) -> np.ndarray:
    dims = np.array([c.dim for c in program.cones], dtype=np.int64)
    zero = np.array([c.kind == "zero" for c in program.cones], dtype=bool)
    return np.repeat(zero, dims)


def _cone_groups(program: ConicProgram) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The zero-cone rows (mask ``(m,)``) and the Ruiz blocks' starts and sizes.

    They depend on the cones alone, and are kept for the last few cone lists (by identity,
    with their length and ``m`` checked): a persistent solver's updates and a margin's
    trials pass the same list on (a program's cones are not edited in place).
    """
    cones, m = program.cones, program.b.shape[0]
    for kept in _CONE_GROUPS:
        if kept[0] is cones and kept[1] == len(cones) and kept[2] == m:
            return kept[3], kept[4], kept[5]
    zero, starts = _zero_and_starts(program)
    sizes = np.diff(np.append(starts, m))
    _CONE_GROUPS.insert(0, (cones, len(cones), m, zero, starts, sizes))
    del _CONE_GROUPS[KEPT_PATTERNS:]
    return zero, starts, sizes


_CONE_GROUPS: list[tuple] = []


def _zero_and_starts(program: ConicProgram) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_zero_rows` and the starts of :func:`_block_ids`' blocks, from one pass.

    A block starts at every row of a zero/nonneg cone and at the first row of every
    soc/pow3 cone: the rows where :func:`_block_ids` steps (it is ``cumsum(first) - 1``).
    """
    kd = [(c.kind, c.dim) for c in program.cones]
    dims = np.array([d for _, d in kd], dtype=np.int64)
    single = np.array([k == "zero" or k == "nonneg" for k, _ in kd], dtype=bool)
    zero = np.repeat(np.array([k == "zero" for k, _ in kd], dtype=bool), dims)
    first = np.zeros(program.b.shape[0], dtype=bool)
    first[(np.cumsum(dims) - dims)[~single]] = True
    first[np.repeat(single, dims)] = True
    return zero, np.flatnonzero(first)


@dataclass(frozen=True)
class _Entries:
    """The absolute stored nonzeros of a sparse matrix (column-major) with their groupings.

    The groupings make its row and column maxima one ``reduceat`` each.
    """

    rows: np.ndarray
    cols: np.ndarray
    values: np.ndarray
    col_keys: np.ndarray
    col_starts: np.ndarray
    by_row: np.ndarray
    row_keys: np.ndarray
    row_starts: np.ndarray

    @classmethod
    def of(cls, M: sp.spmatrix, symmetric: bool = False) -> _Entries:
        """The entries of ``M``; ``symmetric``: of the matrix whose upper triangle is ``M``.

        The orderings depend on the sparsity pattern only: they are kept for the last
        patterns seen (compared entry for entry: ``indices`` and ``indptr``), so that a
        program whose values alone changed (a persistent solver's update, a margin level)
        costs one gather.
        """
        C = _csc(M)
        key = (C.shape, C.indices.shape[0], symmetric)
        ind, ptr = C.indices, C.indptr
        for kept in _PATTERNS.get(key, ()):
            # (the key fixes both arrays' lengths: compared entry for entry)
            if bool((kept[0] == ind).all()) and bool((kept[1] == ptr).all()):
                return kept[2].with_values(np.abs(C.data)[kept[3]])
        cols = entry_columns(C)
        rows = C.indices.astype(np.int64)
        take = np.arange(C.data.shape[0])
        if symmetric:
            off = rows != cols
            rows, cols = np.concatenate([rows, cols[off]]), np.concatenate([cols, rows[off]])
            take = np.concatenate([take, take[off]])
        order = np.lexsort((rows, cols))
        take = take[order]
        out = cls._make(rows[order], cols[order], np.abs(C.data)[take])
        same = _PATTERNS.setdefault(key, [])
        same.insert(0, (C.indices.copy(), C.indptr.copy(), out, take))
        del same[KEPT_PATTERNS:]
        while len(_PATTERNS) > KEPT_PATTERNS:
            del _PATTERNS[next(iter(_PATTERNS))]
        return out

    @classmethod
    def of_symmetric(cls, U: sp.spmatrix) -> _Entries:
        """Both triangles of the symmetric matrix whose upper triangle is ``U``."""
        return cls.of(U, symmetric=True)

    def with_values(self, values: np.ndarray) -> _Entries:
        """The same pattern and groupings with other ``values`` (as ``dataclasses.replace``)."""
        other = _Entries.__new__(_Entries)  # (replace re-runs __init__: slower)
        object.__setattr__(other, "__dict__", {**self.__dict__, "values": values})
        return other

    @classmethod
    def _make(cls, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> _Entries:
        """Entries already in column-major order (by column, then row)."""
        by_row = np.argsort(rows, kind="stable")
        ck, cs = _groups(cols)
        rk, rs = _groups(rows[by_row])
        return cls(rows, cols, values, ck, cs, by_row, rk, rs)

    def col_max(self, vals: np.ndarray, size: int) -> np.ndarray:
        """Largest of ``vals`` (one per entry, column-major order) in each column."""
        out = np.zeros(size)
        if vals.size:
            out[self.col_keys] = np.maximum.reduceat(vals, self.col_starts)
        return out

    def row_max(self, vals: np.ndarray, size: int) -> np.ndarray:
        """Largest of ``vals`` in each row."""
        out = np.zeros(size)
        if vals.size:
            out[self.row_keys] = np.maximum.reduceat(vals[self.by_row], self.row_starts)
        return out


KEPT_PATTERNS = 16
"""Sparsity patterns whose entry orderings :meth:`_Entries.of` keeps."""
_PATTERNS: dict[tuple, list[tuple]] = {}


def _groups(sorted_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct keys of a sorted array and where each run starts."""
    if not sorted_keys.size:
        return sorted_keys, sorted_keys
    starts = np.flatnonzero(np.concatenate([[True], sorted_keys[1:] != sorted_keys[:-1]]))
    return sorted_keys[starts], starts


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
        """Equilibrate ``program``'s ``A`` and ``P``, then choose ``β`` and ``c``.

        Works on the stored nonzeros only: O(nnz) per pass.
        """
        m, nv = program.A.shape
        A = _Entries.of(program.A)
        P = _Entries.of_symmetric(program.P)
        zero_rows, starts, sizes = _cone_groups(program)
        D = np.ones(nv)
        E = np.ones(m)
        lo, hi = FACTOR_LIMITS
        for _ in range(RUIZ_PASSES):
            a = A.values * E[A.rows] * D[A.cols]
            r = A.row_max(a, m)
            if m:
                r = np.repeat(np.maximum.reduceat(r, starts), sizes)
            c = A.col_max(a, nv)  # (>= 0; with P's column maxima where P stores entries)
            if P.values.size:
                c = np.maximum(c, P.col_max(P.values * D[P.rows] * D[P.cols], nv))
            r[r <= 0] = 1.0
            c[c <= 0] = 1.0
            E = np.minimum(np.maximum(E / np.sqrt(r), lo), hi)
            D = np.minimum(np.maximum(D / np.sqrt(c), lo), hi)
        scaling = cls(D, E, 1.0, 1.0, zero_rows)
        beta = scaling._beta(program.b, program.scale)
        p_top = float((P.values * D[P.rows] * D[P.cols]).max()) * beta**2 if P.values.size else 0.0
        cost = _cost(p_top, beta * D * program.q)
        return scaling._with(beta, cost)

    @classmethod
    def uniform(cls, program: ConicProgram) -> Scaling:
        """Only ``β`` and ``c`` (``D = E = 1``): the second equilibration.

        Tried when the solver stops at reduced accuracy on the Ruiz-scaled program
        (interior-point iterates of a degenerate program depend on the row weights; another
        weighting often reaches full accuracy).
        """
        m, nv = program.A.shape
        scaling = cls(np.ones(nv), np.ones(m), 1.0, 1.0, _zero_rows(program))
        beta = scaling._beta(program.b, program.scale)
        P = _csc(program.P)  # (both triangles hold the same values: the largest is the stored)
        p_top = float(np.abs(P.data).max()) * beta**2 if P.data.size else 0.0
        return dataclasses.replace(scaling, beta=beta, cost=_cost(p_top, beta * program.q))

    def _beta(self, b: np.ndarray, hint: float | None) -> float:
        """The load magnitude: largest scaled ``|b|`` of the zero rows (else of any row, else 1).

        At least ``hint / max D`` where the program states its magnitude, so that variables of
        size ``hint`` reach the solver at size 1 or less.
        """
        terms = self.__dict__.get("_zero_cache")  # (kept by _zero_terms)
        if (
            terms is None
            or terms[0] is not self.row
            or terms[1] is not self.zero_rows
            or terms[2] is not self.col
            or terms[3] != hint
        ):
            terms = self._zero_terms(hint)
        floor, rz = terms[4], terms[6]
        if rz is not None:  # a few zero rows: the same products and maximum on floats
            top = total = 0.0
            for r, value in zip(rz, b[terms[7]].tolist(), strict=True):
                a = abs(r * value)
                total += a
                if a > top:
                    top = a
            if floor > top:
                top = floor
            # (a NaN or infinite product, or an overflowing sum, leaves it to numpy below)
            if total - total == 0.0 and top > 0.0 and top - top == 0.0:
                lo, hi = BETA_LIMITS
                return hi if top > hi else (lo if top < lo else top)
        eb = np.abs(self.row * b)
        biggest = np.maximum.reduce  # (ndarray.max, with its Python wrapper, costs more)
        zero = eb[self.zero_rows]
        top = max(float(biggest(zero)) if zero.size else 0.0, floor)
        if not (top > 0 and math.isfinite(top)):  # no load on the zero rows: any row's
            top = max(float(biggest(eb)) if eb.size else 0.0, floor)
            if not (top > 0 and math.isfinite(top)):
                return 1.0
        return min(max(top, BETA_LIMITS[0]), BETA_LIMITS[1])

    def _zero_terms(self, hint: float | None) -> tuple:
        """What :meth:`_beta` reads per call, kept on this record and its copies.

        Valid while ``row``, ``zero_rows`` and ``col`` are the same objects and ``hint`` the
        same value (:meth:`with_rhs` copies share it).  ``rz``, the zero rows' ``E`` as
        floats, only for at most :data:`FEW_ZERO_ROWS` rows.
        """
        floor = hint / float(self.col.max()) if hint and self.col.size else 0.0
        idx = np.flatnonzero(self.zero_rows)
        rz = self.row[idx].tolist() if 0 < idx.size <= FEW_ZERO_ROWS else None
        # the zero rows as a slice where they are contiguous (a view costs less than take)
        run = idx.size and int(idx[-1]) - int(idx[0]) + 1 == idx.size
        pick = slice(int(idx[0]), int(idx[-1]) + 1) if run else idx
        terms = (self.row, self.zero_rows, self.col, hint, floor, idx, rz, pick)
        object.__setattr__(self, "_zero_cache", terms)  # (not the method's own name)
        return terms

    def with_rhs(self, program: ConicProgram, quadratic: bool | None = None) -> Scaling:
        """The same ``D``, ``E`` with ``β`` (and ``c``) refreshed for ``program``'s data.

        ``c β²`` is kept where ``P ≠ 0``, so that the scaled ``P̃`` stays unchanged; for a
        linear objective ``c`` renormalises ``q̃``.  ``quadratic``: whether ``P`` stores
        any entry, when the caller knows (else read from ``P``).
        """
        beta = self._beta(program.b, program.scale)
        if program.P.nnz if quadratic is None else quadratic:
            cost = self.cost * self.beta**2 / beta**2
        else:
            cost = _cost(0.0, beta * self.col * program.q)
        return self._with(beta, cost)

    def _with(self, beta: float, cost: float) -> Scaling:
        """A copy with another ``β`` and ``c`` (sharing the kept :meth:`_zero_terms`)."""
        other = Scaling.__new__(Scaling)  # (dataclasses.replace re-runs __init__: slower)
        object.__setattr__(other, "__dict__", {**self.__dict__, "beta": beta, "cost": cost})
        return other

    # ----- data ----------------------------------------------------------------------
    def a_factors(self, A: sp.csc_matrix, cols: np.ndarray | None = None) -> np.ndarray:
        """Multiplier of each stored nonzero of ``A`` (its CSC order).

        ``cols``: each nonzero's column (:func:`entry_columns`), when the caller keeps it.
        """
        cols = entry_columns(A) if cols is None else cols
        return self.row[A.indices] * self.col[cols]

    def p_factors(self, P: sp.csc_matrix, cols: np.ndarray | None = None) -> np.ndarray:
        """Multiplier of each stored nonzero of ``P`` (its CSC order; ``cols`` as above)."""
        cols = entry_columns(P) if cols is None else cols
        return self.cost * self.beta**2 * self.col[P.indices] * self.col[cols]

    def b(self, b: np.ndarray) -> np.ndarray:
        """The scaled right-hand side ``E b / β``, shape ``(m,)``."""
        return self.row * np.asarray(b, dtype=float) / self.beta

    def q(self, q: np.ndarray) -> np.ndarray:
        """The scaled linear cost ``c β D q``, shape ``(nv,)``."""
        return self.cost * self.beta * self.col * np.asarray(q, dtype=float)

    def apply(self, program: ConicProgram) -> ConicProgram:
        """The scaled program (same sparsity, same cones, same requested tolerance)."""
        A, P = _csc(program.A), _csc(program.P)
        if (self.row == 1.0).all() and (self.col == 1.0).all():  # (uniform: A times 1.0)
            As = A
            pf: Any = self.cost * self.beta**2  # (p_factors' every entry: c β² 1.0 1.0)
        else:
            As = sp.csc_matrix((A.data * self.a_factors(A), A.indices, A.indptr), shape=A.shape)
            pf = self.p_factors(P)
        Ps = sp.csc_matrix((P.data * pf, P.indices, P.indptr), shape=P.shape)
        return ConicProgram(
            Ps,
            self.q(program.q),
            As,
            self.b(program.b),
            program.cones,
            program.tolerance,
            1.0,
            program.rows,
        )

    def unscale(self, raw):
        """A backend result of the scaled program, in the original program's units."""
        x = None if raw.x is None else self.beta * self.col * np.asarray(raw.x)
        z = None if raw.z is None else self.row * np.asarray(raw.z) / (self.cost * self.beta)
        obj = float(raw.objective) / self.cost
        out = type(raw).__new__(type(raw))  # a copy with the three fields replaced
        out.__dict__ = {**raw.__dict__, "x": x, "z": z, "objective": obj}
        return out


def entry_columns(M: sp.csc_matrix) -> np.ndarray:
    """The column of each stored nonzero of the CSC matrix ``M`` (its pattern alone)."""
    return np.repeat(np.arange(M.shape[1]), np.diff(M.indptr))


def _csc(M: sp.spmatrix) -> sp.csc_matrix:
    """``M`` as a CSC matrix: itself when it is one (only read here), else converted."""
    return M if type(M) is sp.csc_matrix else sp.csc_matrix(M)


def _cost(p_top: float, q: np.ndarray) -> float:
    """``c`` that brings the largest objective entry to 1.

    That entry is ``p_top`` of ``P̃`` before ``c``, or one of ``q̃``.
    """
    top = max(p_top, float(np.max(np.abs(q))) if q.size else 0.0)
    return 1.0 / top if top > 0 and np.isfinite(top) else 1.0
