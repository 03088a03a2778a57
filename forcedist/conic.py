"""The backend-neutral conic program every solver route receives.

Standard form (Clarabel's)::

    minimise    ½ xᵀ P x + qᵀ x
    subject to  A x + s = b,   s ∈ K = K_1 × … × K_m

with cones ``zero`` (``s = 0``), ``nonneg`` (``s >= 0``), ``soc`` (``s_0 >= ||s_1:||``)
and ``pow3`` (3-D power cone ``s_0^a s_1^(1-a) >= |s_2|``, parameter ``a``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import scipy.sparse as sp

CONE_KINDS = ("zero", "nonneg", "soc", "pow3")


@dataclass(frozen=True)
class Cone:
    """One cone of the product ``K``: ``kind``, dimension ``dim``, power ``alpha`` (pow3)."""

    kind: str
    dim: int
    alpha: float = 0.0


@dataclass(frozen=True)
class VariableBlock:
    """A named run of a program's variables (:class:`ProgramLayout`).

    Attributes
    ----------
    name
        What the variables belong to, e.g. a contact's name, ``"pad[2]"`` (vertex 2 of a
        surface) or ``"t"`` (an auxiliary variable).
    start
        Index of the first variable in ``x``.
    coordinates
        The name of each variable, e.g. ``("ft1", "ft2", "fn")`` or with ``"m"``.
    units
        The unit of each variable, e.g. ``("N", "N", "N", "N·m")``.
    frame
        World columns ``(t1, t2, n)`` of a contact atom's local frame, shape ``(3, 3)``
        (world force ``= frame @ x[start : start + 3]``), or ``None``.
    position
        Where a contact atom's force acts [m], shape ``(3,)``, or ``None``.
    """

    name: str
    start: int
    coordinates: tuple[str, ...]
    units: tuple[str, ...]
    frame: np.ndarray | None = None
    position: np.ndarray | None = None

    @property
    def stop(self) -> int:
        """Index one past the block's last variable in ``x``."""
        return self.start + len(self.coordinates)

    @property
    def slice(self) -> slice:
        """Where the block lies in ``x``."""
        return slice(self.start, self.stop)


@dataclass(frozen=True)
class ProgramLayout:
    """What a program's variables mean: its :class:`VariableBlock` s in ``x`` order.

    Attributes
    ----------
    blocks
        The named blocks; together they cover ``x`` from 0 without gaps.
    notes
        Further facts a reader needs (e.g. a shift ``x = d + x_ref``).
    """

    blocks: tuple[VariableBlock, ...]
    notes: tuple[str, ...] = ()

    def block(self, name: str) -> VariableBlock:
        """The block called ``name`` (``KeyError`` if there is none)."""
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(name)

    def owner(self, index: int) -> tuple[VariableBlock, str]:
        """The block of variable ``index`` and the variable's coordinate name."""
        for b in self.blocks:
            if b.start <= index < b.stop:
                return b, b.coordinates[index - b.start]
        raise IndexError(index)


@dataclass
class ConicProgram:
    """A conic program in standard form.

    Attributes
    ----------
    P
        Upper-triangular CSC matrix, shape ``(nv, nv)``.
    q
        Shape ``(nv,)``.
    A
        CSC matrix, shape ``(m, nv)``.
    b
        Shape ``(m,)``.
    cones
        The cones in row order; their dimensions sum to ``m``.
    tolerance
        Requested relative optimality gap, or ``None`` for the backend's default (1e-10).
        Programs whose answer is read in flat directions of the objective (a force error
        grows like the square root of the gap) ask for more, e.g. 1e-13.
    rows
        Named row blocks of ``A`` and ``b`` (and of the duals ``z``): name -> slice, e.g.
        ``rows["equilibrium"]``, the rows ``G x = -w`` of a distribution program.  Code
        finds rows by name, never by position.
    scale
        The natural magnitude of the program's right-hand side in its own units (e.g. the
        load [N]), or ``None``: read from the zero-cone rows of ``b``.  Set where ``b`` no
        longer shows it (:meth:`shifted`); the equilibration of :mod:`forcedist.scaling`
        uses it.
    """

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: list[Cone]
    tolerance: float | None = None
    scale: float | None = None
    rows: dict[str, slice] = field(default_factory=dict)
    layout: ProgramLayout | None = None

    @property
    def num_vars(self) -> int:
        """Number of variables ``nv`` (the length of ``q``)."""
        return self.q.shape[0]

    def cone_rows(self) -> list[tuple[Cone, slice]]:
        """Every cone with the rows of ``A``, ``b`` (and ``z``) it holds, in row order."""
        out = []
        row = 0
        for c in self.cones:
            out.append((c, slice(row, row + c.dim)))
            row += c.dim
        return out

    def describe(self) -> str:
        """The program in words.

        Size, the variable blocks (with :attr:`layout`), the named row blocks and every cone
        with the rows it holds and the variables its rows touch.
        """
        m, nv = self.A.shape
        lines = [
            f"minimise ½ xᵀPx + qᵀx  s.t.  A x + s = b, s ∈ K;  {nv} variables, "
            f"{m} rows, {len(self.cones)} cones"
        ]
        if self.layout is not None:
            lines.append("variables:")
            for b in self.layout.blocks:
                coords = ", ".join(
                    f"{c} [{u}]" for c, u in zip(b.coordinates, b.units, strict=True)
                )
                lines.append(f"  x[{b.start}:{b.stop}]  {b.name}: {coords}")
            lines.extend(f"  {note}" for note in self.layout.notes)
        if self.rows:
            lines.append("named rows:")
            lines.extend(f"  {name}: rows {r.start}:{r.stop}" for name, r in self.rows.items())
        lines.append("cones:")
        A = sp.csr_matrix(self.A)
        for c, r in self.cone_rows():
            cols = np.unique(A[r].indices)
            touched = self._touched(cols)
            kind = f"pow3(alpha={c.alpha:g})" if c.kind == "pow3" else c.kind
            lines.append(f"  rows {r.start}:{r.stop}  {kind}({c.dim}) on {touched}")
        return "\n".join(lines)

    def _touched(self, cols: np.ndarray) -> str:
        if self.layout is None:
            return f"{len(cols)} variables"
        names: list[str] = []
        for j in cols:
            try:
                name = self.layout.owner(int(j))[0].name
            except IndexError:
                name = f"x[{j}]"
            if name not in names:
                names.append(name)
        return ", ".join(names) if len(names) <= 6 else f"{len(names)} blocks"

    def shifted(self, x0: np.ndarray) -> ConicProgram:
        """The same program in the variable ``d = x - x0`` (``x0`` may be shorter than x).

        Used where the answer is expected near ``x0``: interior-point tolerances then
        apply to ``d`` instead of to an objective dominated by ``||x0||²``.
        """
        full = np.zeros(self.num_vars)
        full[: len(x0)] = x0
        P_full = self.P + sp.triu(self.P, k=1).T
        zero = sum(c.dim for c in self.cones if c.kind == "zero")  # zero rows come first
        magnitudes = [
            float(np.abs(self.b[:zero]).max()) if zero else 0.0,
            float(np.abs(full).max()) if full.size else 0.0,
            self.scale or 0.0,
        ]
        return ConicProgram(
            self.P,
            self.q + P_full @ full,
            self.A,
            self.b - self.A @ full,
            self.cones,
            self.tolerance,
            max(magnitudes) or None,
            dict(self.rows),
        )

    def is_qp(self) -> bool:
        """True when only zero and non-negative cones occur (a QP or LP)."""
        return all(c.kind in ("zero", "nonneg") for c in self.cones)


def quad_form_upper(P: Any, x: np.ndarray) -> float:
    """``xᵀ P x`` of the symmetric matrix whose upper triangle is ``P`` (CSC, as stored)."""
    Px = P @ x
    return float(2.0 * (x @ Px) - (P.diagonal() * x) @ x)


def _csc_of_triplets(
    rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]
) -> sp.csc_matrix:
    """The CSC matrix of triplets ``A[rows[j], cols[j]] += vals[j]``, sorted, summed.

    Built directly from one sort and one count per column (no COO conversion); triplets
    that repeat an entry take scipy's summing route.
    """
    order = np.lexsort((rows, cols))  # by column, then row
    r, c = rows[order], cols[order]
    if r.size > 1 and bool(((r[1:] == r[:-1]) & (c[1:] == c[:-1])).any()):
        A = sp.csc_matrix((vals, (rows, cols)), shape=shape)
        A.sum_duplicates()
        A.sort_indices()
        return A
    big = max(shape[0], shape[1], r.size) >= np.iinfo(np.int32).max
    itype = np.int64 if big else np.int32
    indptr = np.zeros(shape[1] + 1, dtype=itype)
    np.cumsum(np.bincount(c, minlength=shape[1]), out=indptr[1:])
    data = cast(Any, (vals[order], r.astype(itype), indptr))
    return sp.csc_matrix(data, shape=shape)


def _upper_csc(P: Any, n: int) -> bool:
    """Whether ``P`` is an (n, n) CSC matrix of sorted, upper-triangular, non-zero entries."""
    if not (isinstance(P, sp.csc_matrix) and P.shape == (n, n) and P.has_sorted_indices):
        return False
    # sorted rows: a column's entries lie on or above the diagonal when its last one does
    ends = P.indptr[1:]
    full = np.flatnonzero(ends > P.indptr[:-1])
    return bool((P.indices[ends[full] - 1] <= full).all() and (P.data != 0.0).all())


def diagonal_csc(d: np.ndarray) -> sp.csc_matrix:
    """The diagonal matrix ``diag(d)`` (n, n) as CSC, its exact zeros not stored.

    Built directly from its index arrays (a diagonal is its own upper triangle).
    """
    d = np.asarray(d, dtype=float).ravel()
    n = d.shape[0]
    keep = np.flatnonzero(d != 0.0).astype(np.int32)
    indptr = np.zeros(n + 1, dtype=np.int32)
    if keep.size:
        np.cumsum(d != 0.0, out=indptr[1:])
    return sp.csc_matrix((d[keep], keep, indptr), shape=(n, n))


@functools.lru_cache(maxsize=256)
def _cone(kind: str, dim: int, alpha: float) -> Cone:
    """A shared (frozen) :class:`Cone`: a program of 10,000 atoms makes 10,000 equal ones."""
    return Cone(kind, dim, alpha)


@dataclass
class _RowBlock:
    """Rows of one or more cones of one kind, as triplets (local row, column, value)."""

    kind: str
    dims: list[int]
    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    b: np.ndarray
    alpha: float = 0.0

    @property
    def height(self) -> int:
        return int(self.b.shape[0])


@dataclass
class ProgramBuilder:
    """Collects constraint blocks and assembles a :class:`ConicProgram` in cone order.

    Rows are reordered so that all ``zero`` rows come first, then ``nonneg``, then each
    ``soc`` and ``pow3`` block in the order added (solvers expect grouped cones).  Every
    block is kept as sparse triplets and the matrix is assembled once (:meth:`build`), so
    a program's memory and build time grow with its nonzeros (docs/design.md §30).
    """

    num_vars: int
    _blocks: list[_RowBlock] = field(default_factory=list)
    _names: dict[int, str] = field(default_factory=dict)

    def add(
        self,
        kind: str,
        A: Any,
        b: np.ndarray,
        alpha: float = 0.0,
        name: str | None = None,
    ) -> None:
        """Add rows ``A x + s = b`` with ``s`` in one cone of ``kind``.

        ``A`` has shape ``(r, num_vars)``, dense or sparse.  For ``zero`` and ``nonneg`` the
        rows may be merged with others of the same kind; ``soc`` and ``pow3`` form one cone
        each.  ``name`` tags the block: the program's :attr:`ConicProgram.rows` then says
        where its rows ended up (one block per name).
        """
        b = np.atleast_1d(np.asarray(b, dtype=float))
        rows: np.ndarray
        cols: np.ndarray
        if sp.issparse(A):
            coo = sp.coo_matrix(cast(Any, A))
            shape = coo.shape
            rows, cols, vals = coo.row, coo.col, coo.data
        else:
            D = np.atleast_2d(np.asarray(A, dtype=float))
            shape = D.shape
            rows, cols = np.nonzero(D)
            vals = D[rows, cols]
        if shape != (b.shape[0], self.num_vars):
            raise ValueError(f"block shape {shape} does not match b {b.shape} / {self.num_vars}")
        self.add_triplets(kind, rows, cols, vals, b, [b.shape[0]], alpha, name)

    def add_triplets(
        self,
        kind: str,
        rows: np.ndarray,
        cols: np.ndarray,
        vals: np.ndarray,
        b: np.ndarray,
        dims: list[int] | None = None,
        alpha: float = 0.0,
        name: str | None = None,
    ) -> None:
        """Add rows ``A x + s = b`` given as triplets ``A[rows[j], cols[j]] += vals[j]``.

        ``rows`` count from 0 within the block, ``b`` has one entry per row.  ``dims`` splits
        the rows into consecutive cones of ``kind`` (default: one cone), so that many
        second-order cones enter in one call.  Exact zeros among ``vals`` are dropped.
        """
        if kind not in CONE_KINDS:
            raise ValueError(f"unknown cone kind {kind!r}; valid: {CONE_KINDS}")
        b = np.atleast_1d(np.asarray(b, dtype=float))
        rows = np.asarray(rows, dtype=np.int64).ravel()
        cols = np.asarray(cols, dtype=np.int64).ravel()
        vals = np.asarray(vals, dtype=float).ravel()
        if not rows.shape == cols.shape == vals.shape:
            raise ValueError("rows, cols and vals must have the same length")
        m = b.shape[0]
        dims = [m] if dims is None else [int(d) for d in dims]
        if sum(dims) != m:
            raise ValueError(f"cone dimensions {sum(dims)} do not match b {b.shape}")
        if rows.size and (rows.min() < 0 or rows.max() >= m):
            raise ValueError("a row index lies outside the block")
        if cols.size and (cols.min() < 0 or cols.max() >= self.num_vars):
            raise ValueError("a column index lies outside the program's variables")
        if m == 0:
            return
        keep = vals != 0.0
        if not keep.all():
            rows, cols, vals = rows[keep], cols[keep], vals[keep]
        if name is not None:
            if name in self._names.values():
                raise ValueError(f"a row block named {name!r} was added already")
            self._names[len(self._blocks)] = name
        self._blocks.append(_RowBlock(kind, dims, rows, cols, vals, b, alpha))

    def add_in_cone(self, kind: str, D: Any, d: np.ndarray | None = None) -> None:
        """Add the constraint ``D x + d ∈ K`` (so ``A = -D``, ``b = d``)."""
        M: Any = -cast(Any, D) if sp.issparse(D) else -np.atleast_2d(np.asarray(D))
        rows = M.shape[0]
        self.add(kind, M, np.zeros(rows) if d is None else d)

    def add_in_cone_triplets(
        self,
        kind: str,
        rows: np.ndarray,
        cols: np.ndarray,
        vals: np.ndarray,
        d: np.ndarray,
        dims: list[int] | None = None,
    ) -> None:
        """:meth:`add_in_cone` with ``D`` given as triplets (see :meth:`add_triplets`)."""
        self.add_triplets(kind, rows, cols, -np.asarray(vals, dtype=float), d, dims)

    def _cones(self) -> list[Cone]:
        cones: list[Cone] = []
        for _, blk in self._order():
            if blk.kind not in ("zero", "nonneg"):  # one shared Cone per distinct dimension
                shared = {dim: _cone(blk.kind, dim, blk.alpha) for dim in set(blk.dims)}
                cones += [shared[dim] for dim in blk.dims]
                continue
            for dim in blk.dims:
                if cones and cones[-1].kind == blk.kind:
                    cones[-1] = Cone(blk.kind, cones[-1].dim + dim)
                else:
                    cones.append(_cone(blk.kind, dim, blk.alpha))
        return cones

    def stacked_sparse(self) -> tuple[sp.csc_matrix, np.ndarray, list[Cone]]:
        """The rows in cone order as ``(A, b, cones)``, ``A`` a CSC matrix (m, num_vars)."""
        blocks = self._order()
        start = 0
        R, C, V, B = [], [], [], []
        for _, blk in blocks:
            R.append(blk.rows + start)
            C.append(blk.cols)
            V.append(blk.vals)
            B.append(blk.b)
            start += blk.height
        if blocks:
            A = _csc_of_triplets(
                np.concatenate(R), np.concatenate(C), np.concatenate(V), (start, self.num_vars)
            )
            b = np.concatenate(B)
        else:
            A = sp.csc_matrix((0, self.num_vars))
            b = np.zeros(0)
        return A, b, self._cones()

    def stacked(self) -> tuple[np.ndarray, np.ndarray, list[Cone]]:
        """The rows in cone order as dense ``(A, b, cones)``, ``A`` (m, num_vars).

        For small programs and tests; :meth:`stacked_sparse` is what :meth:`build` uses.
        """
        A, b, cones = self.stacked_sparse()
        return A.toarray(), b, cones

    def build(
        self, P: np.ndarray | sp.spmatrix | None, q: np.ndarray, tolerance: float | None = None
    ) -> ConicProgram:
        """Assemble the program with objective ``½ xᵀPx + qᵀx``.

        ``P`` dense, sparse, or ``None`` (zero); ``tolerance``: see :class:`ConicProgram`.
        """
        A, b, cones = self.stacked_sparse()
        if P is None:
            P_csc = sp.csc_matrix((self.num_vars, self.num_vars))
        elif isinstance(P, np.ndarray):
            P_csc = sp.csc_matrix(np.triu(P))  # dense: cheaper than a sparse triu
        elif (
            isinstance(P, sp.dia_matrix)
            and P.shape[0] == P.shape[1] == self.num_vars
            and (np.all(np.asarray(P.offsets) == 0))
        ):
            P_csc = diagonal_csc(np.asarray(P.data, dtype=float).sum(axis=0)[: self.num_vars])
        elif _upper_csc(P, self.num_vars):
            P_csc = cast(sp.csc_matrix, P)  # (already its own upper triangle: diagonal_csc's)
        else:
            P_csc = sp.triu(P, format="csc")
            P_csc.eliminate_zeros()
        return ConicProgram(
            P_csc,
            np.asarray(q, dtype=float),
            A,
            b,
            cones,
            tolerance,
            rows=self.named_rows(),
        )

    def named_rows(self) -> dict[str, slice]:
        """Where each named block lies among the rows of :meth:`stacked` (name -> slice)."""
        out: dict[str, slice] = {}
        start = 0
        for i, blk in self._order():
            if i in self._names:
                out[self._names[i]] = slice(start, start + blk.height)
            start += blk.height
        return out

    def _order(self) -> list[tuple[int, _RowBlock]]:
        order = {"zero": 0, "nonneg": 1, "soc": 2, "pow3": 2}
        return sorted(enumerate(self._blocks), key=lambda t: (order[t[1].kind], t[0]))
