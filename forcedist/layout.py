"""The fixed structure of a distribution problem: atoms, variable layout, maps and rows.

Decision variables are the stacked *local* coordinates ``x`` of every atom
(``(ft1, ft2, fn)`` [N], plus ``m`` [N·m] for a soft finger), so that friction cones are
constant rows and only the grasp map ``G`` (6, nx) depends on positions and normals.
Objectives (``forcedist.distribution.objectives``) add their own variables after ``x``.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp

from . import _validate as v
from .cones import ConeSpec, cone_rows
from .conic import ProgramBuilder, _cone
from .contacts import Atom, Contact, new_atom
from .errors import InputError


@dataclass(frozen=True)
class LinearForceConstraint:
    """Linear limits on the contact forces: ``lower <= C @ F.ravel() <= upper``.

    ``F`` is the ``(n, 3)`` array of aggregate world contact forces [N] (row ``i`` the
    force of contact ``i``), so ``C`` has shape ``(r, 3n)``.  Robots use it for joint
    effort limits (docs/design.md §7); infinite entries of ``lower``/``upper`` are absent sides.

    Parameters
    ----------
    C
        Shape ``(r, 3n)``.
    lower, upper
        Shape ``(r,)``, in the units of ``C @ F`` (e.g. [N·m] for joint torques).
    labels
        Name of each row, for reports (e.g. the joint names).
    """

    C: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        C = np.atleast_2d(v.real_array("constraints.C", self.C, "a matrix of numbers"))
        if C.ndim != 2:
            raise InputError("constraints.C", f"must be a matrix, got shape {C.shape}", C)
        r = C.shape[0]
        v.count("constraints.C", r, v.MAX_CONSTRAINT_ROWS, "rows")
        if not np.all(np.isfinite(C)):
            raise InputError("constraints.C", "must be finite", C)
        v.magnitude("constraints.C", C)
        bounds = []
        for key, raw, bad in (("lower", self.lower, math.inf), ("upper", self.upper, -math.inf)):
            b = v.real_array(f"constraints.{key}", raw, f"{r} numbers").reshape(-1)
            if b.shape != (r,):
                raise InputError(
                    f"constraints.{key}", f"must have shape ({r},), got {b.shape}", raw
                )
            if np.any(np.isnan(b)):
                raise InputError(f"constraints.{key}", "must not be nan (inf means no bound)", raw)
            if np.any(b == bad):
                raise InputError(f"constraints.{key}", f"must not be {bad}", raw)
            v.magnitude(f"constraints.{key}", b)
            bounds.append(b)
        lo, hi = bounds
        if np.any(lo > hi):
            raise InputError("constraints.lower", "must be <= upper", lo)
        if isinstance(self.labels, str) or not isinstance(self.labels, (list, tuple)):
            raise InputError("constraints.labels", "must be a list of strings", self.labels)
        labels = tuple(v.text(f"constraints.labels[{i}]", s) for i, s in enumerate(self.labels))
        if labels and len(labels) != r:
            raise InputError("constraints.labels", f"must have {r} entries", labels)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "labels", labels)


class ContactProblem(Protocol):
    """What a :class:`Layout` reads of a problem (a distribution problem has all of it)."""

    @property
    def contacts(self) -> tuple[Contact, ...]:
        """The contacts, in order."""
        ...

    @property
    def cone(self) -> ConeSpec:
        """Exact or pyramid friction cones."""
        ...

    @property
    def constraints(self) -> tuple[LinearForceConstraint, ...]:
        """Extra linear limits on the contact forces."""
        ...

    @property
    def reference_point(self) -> np.ndarray:
        """``o`` [m] that the wrench and ``G`` refer to, shape ``(3,)``."""
        ...

    @property
    def wrench(self) -> np.ndarray:
        """Applied wrench ``w`` about ``o`` [N, N·m], shape ``(6,)``."""
        ...

    @property
    def robot(self) -> Any:
        """The robot stance the problem was built from, or ``None``."""
        ...

    def replace(self, **changes: Any) -> ContactProblem:
        """A copy with some fields changed (min_friction's normalised recession problem)."""
        ...


@dataclass(frozen=True)
class ContactForces:
    """Aggregate contact results in world coordinates.

    Attributes
    ----------
    forces
        Force of each contact [N], shape ``(n, 3)`` (surfaces: the total).
    moments
        Moment of each contact about its own ``position`` [N·m], shape ``(n, 3)``
        (zero for a point; ``m n`` for a soft finger; the polygon's total for a surface).
    """

    forces: np.ndarray
    moments: np.ndarray


_F64 = np.dtype(np.float64)


class Layout:
    """Variable layout and linear maps of one distribution problem.

    Every map is sparse (``scipy.sparse`` CSR), so a layout's memory and build time grow
    linearly with the contacts (docs/design.md §30).

    Parameters
    ----------
    problem
        The problem (its contacts, wrench and cone are read once).

    Attributes
    ----------
    atoms
        All atoms, contact order.
    offsets
        Start index of each atom in ``x``.
    atom_contact
        Index of the contact each atom belongs to.
    nx
        Length of ``x``.
    G
        Grasp map about ``o``, shape ``(6, nx)``.
    w
        Applied wrench about ``o``, shape ``(6,)``.
    force_matrix, moment_matrix
        Sparse ``(3n, nx)``: row ``3 i + j`` gives component ``j`` of contact ``i``'s
        world force [N] (moment about its own position [N·m]) from ``x``.
    normal_matrix
        Sparse ``(n, nx)``: each contact's total normal force ``fn`` [N] from ``x``.
    """

    def __init__(self, problem: ContactProblem, wrench: np.ndarray | None = None) -> None:
        self.problem = problem
        self.contacts = problem.contacts
        plain = Contact.atoms  # (a point contact's one atom, made here without the call)
        if all(type(c).atoms is plain for c in self.contacts):
            self.atoms: list[Atom] = [new_atom(c.position, c.frame, c.mu) for c in self.contacts]
            self.atom_contact: list[int] = list(range(len(self.atoms)))
            one_each = True
        else:
            per = [c.atoms() for c in self.contacts]
            self.atoms = [a for own in per for a in own]
            counts = [len(own) for own in per]
            one_each = counts.count(1) == len(counts)  # (one atom per contact)
            self.atom_contact = (
                list(range(len(per)))
                if one_each
                else np.repeat(np.arange(len(per)), counts).tolist()
            )
        na = len(self.atoms)
        soft_list = [a.torsion is not None for a in self.atoms]
        soft = np.array(soft_list, dtype=bool)
        sizes = soft.astype(int) + 3  # (Atom.size: 3, or 4 with a torsion)
        self.offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        self.nx = int(sizes.sum())
        self.reference_point = problem.reference_point
        self.w = problem.wrench if wrench is None else np.asarray(wrench, dtype=float)
        self.cone = problem.cone
        n = len(self.contacts)
        frames = np.array([a.frame for a in self.atoms], dtype=float).reshape(na, 3, 3)
        at = [a.position for a in self.atoms]
        pos = np.array(at, dtype=float).reshape(na, 3)
        own = [c.position for c in self.contacts]
        if one_each and all(map(operator.is_, at, own)):
            centres = pos  # (one atom per contact, at its contact's own position array)
        else:
            centres = np.array(own, dtype=float).reshape(n, 3)
        self._frames, self._positions, self._soft = frames, pos, soft
        off = self.offsets
        # grasp map: [R; [p - o]x R] per atom, [0; n] for torsion
        rG = _cross_frames(pos - self.reference_point, frames)  # (na, 3, 3)
        # one point atom per contact: x = (f_1, ...) (not only as many atoms as contacts: a
        # contact type of no atoms beside one of two has those too)
        points = one_each and self.nx == 3 * na
        if points:  # every column is an atom's: the blocks side by side
            G = np.empty((6, self.nx))
            G[:3] = frames.transpose(1, 0, 2).reshape(3, self.nx)
            G[3:] = rG.transpose(1, 0, 2).reshape(3, self.nx)
            cols = np.arange(self.nx).reshape(na, 3)
        else:
            G = np.zeros((6, self.nx))
            cols = off[:, None] + np.arange(3)[None, :]  # (na, 3)
            G[:3, cols] = frames.transpose(1, 0, 2)
            G[3:, cols] = rG.transpose(1, 0, 2)
            if soft.any():
                G[3:, off[soft] + 3] = frames[soft, :, 2].T
        self.G = G
        # sparse aggregate maps (row 3 i + j: component j of contact i)
        ccols = np.broadcast_to(cols[:, None, :], (na, 3, 3))
        self._centres, self._ccols = centres, ccols
        self._rows: np.ndarray | None = None  # (their rows: made on first use)
        if points:  # three entries per row, in row and column order: the CSR arrays directly
            self.force_matrix = sp.csr_matrix(
                (
                    np.ascontiguousarray(frames.ravel(), dtype=float),
                    ccols.ravel().astype(np.int32),
                    np.arange(0, 9 * na + 1, 3, dtype=np.int32),
                ),
                shape=(3 * n, self.nx),
            )
        else:
            self.force_matrix = self._aggregate_csr(frames.ravel())
        self._dense: dict[str, np.ndarray] = {}

    def _aggregate_csr(self, values: np.ndarray, extra: tuple | None = None) -> sp.csr_matrix:
        """The CSR ``(3n, nx)`` map with ``values`` at the per-atom 3 x 3 blocks (atom order).

        Built directly in CSR (no triplet conversion): the entries of row ``3 i + j`` are
        those of contact ``i``'s atoms, in atom order, which is column order.  ``extra``:
        further triplets ``(rows, cols, values)`` (a soft finger's torsion column).
        """
        if self._rows is None:
            ac = np.asarray(self.atom_contact, dtype=int)
            self._rows = (3 * ac[:, None, None] + np.arange(3)[None, :, None]) * np.ones(
                (1, 1, 3), int
            )
        r, c = self._rows.ravel(), self._ccols.ravel()
        if extra is not None:
            r, c = np.concatenate([r, extra[0]]), np.concatenate([c, extra[1]])
            values = np.concatenate([values, extra[2]])
        ordered = r.size < 2 or bool((r[1:] >= r[:-1]).all())
        if not ordered or (extra is not None and r.size):
            order = np.lexsort((c, r))
            r, c, values = r[order], c[order], values[order]
        shape = (3 * len(self.contacts), self.nx)
        indptr = np.zeros(shape[0] + 1, dtype=np.int32)
        np.cumsum(np.bincount(r, minlength=shape[0]), out=indptr[1:])
        return sp.csr_matrix(
            (np.ascontiguousarray(values, dtype=float), c.astype(np.int32), indptr), shape=shape
        )

    @functools.cached_property
    def moment_matrix(self) -> sp.csr_matrix:
        """Sparse ``(3n, nx)``: each contact's moment about its own position [N·m] (lazy)."""
        ac = np.asarray(self.atom_contact, dtype=int)
        frames, soft, off = self._frames, self._soft, self.offsets
        rM = _cross_frames(self._positions - self._centres[ac], frames)
        extra = None
        if soft.any():
            k = np.flatnonzero(soft)
            extra = (
                (3 * ac[k][:, None] + np.arange(3)[None, :]).ravel(),
                np.repeat(off[k] + 3, 3),
                frames[k, :, 2].ravel(),
            )
        return self._aggregate_csr(rM.ravel(), extra)

    @functools.cached_property
    def atom_mu(self) -> np.ndarray:
        """Each atom's own friction coefficient, shape ``(na,)`` (read only; made once)."""
        mu = np.array([a.mu for a in self.atoms], dtype=float)
        mu.flags.writeable = False
        return mu

    @functools.cached_property
    def normal_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Each contact's ``(fn_min, fn_max)`` [N], shapes ``(n,)`` (read only; made once)."""
        lo = np.array([c.fn_min for c in self.contacts], dtype=float)
        hi = np.array([c.fn_max for c in self.contacts], dtype=float)
        lo.flags.writeable = False
        hi.flags.writeable = False
        return lo, hi

    @functools.cached_property
    def normal_matrix(self) -> sp.csr_matrix:
        """Sparse ``(n, nx)``: each contact's total normal force ``fn`` [N] (lazy)."""
        # direct CSR: contact i's atoms are consecutive, in column order
        na = len(self.atoms)
        indptr = np.zeros(self.n + 1, dtype=np.int32)
        np.cumsum(
            np.bincount(np.asarray(self.atom_contact, dtype=np.intp), minlength=self.n),
            out=indptr[1:],
        )
        return sp.csr_matrix(
            (np.ones(na), (self.offsets + 2).astype(np.int32), indptr), shape=(self.n, self.nx)
        )

    @property
    def force_map(self) -> np.ndarray:
        """Dense aggregate force map, shape ``(n, 3, nx)`` (O(n²): small problems only)."""
        if "force" not in self._dense:
            self._dense["force"] = self.force_matrix.toarray().reshape(self.n, 3, self.nx)
        return self._dense["force"]

    @property
    def moment_map(self) -> np.ndarray:
        """Dense aggregate moment map, shape ``(n, 3, nx)`` (O(n²): small problems only)."""
        if "moment" not in self._dense:
            self._dense["moment"] = self.moment_matrix.toarray().reshape(self.n, 3, self.nx)
        return self._dense["moment"]

    @property
    def normal_map(self) -> np.ndarray:
        """Dense total normal force map, shape ``(n, nx)`` (O(n²): small problems only)."""
        if "normal" not in self._dense:
            self._dense["normal"] = self.normal_matrix.toarray()
        return self._dense["normal"]

    def with_wrench(self, wrench: np.ndarray) -> Layout:
        """The same layout under another applied wrench (about the same ``o``)."""
        other = Layout.__new__(Layout)  # a shallow copy (copy.copy costs 10x more)
        d = self.__dict__.copy()
        ok = type(wrench) is np.ndarray and wrench.dtype is _F64
        d["w"] = wrench if ok else np.asarray(wrench, dtype=float)
        other.__dict__ = d
        return other

    @property
    def n(self) -> int:
        """Number of contacts."""
        return len(self.contacts)

    def local(self, k: int, x: np.ndarray) -> np.ndarray:
        """Local coordinates of atom ``k`` in ``x``."""
        o = self.offsets[k]
        return x[o : o + self.atoms[k].size]

    def aggregate(self, x: np.ndarray) -> ContactForces:
        """World force and moment of every contact from the local coordinates ``x``."""
        x = x[: self.nx]
        n = self.n
        return ContactForces(
            (self.force_matrix @ x).reshape(n, 3), (self.moment_matrix @ x).reshape(n, 3)
        )

    def residual(self, x: np.ndarray) -> float:
        """Equilibrium residual ``||G x + w||`` [N, N·m mixed]."""
        return float(np.linalg.norm(self.G @ x[: self.nx] + self.w))

    # ----- constraint rows ---------------------------------------------------------------
    def add_equilibrium(self, builder: ProgramBuilder, wrench: np.ndarray | None = None) -> None:
        """Rows ``G x = -w``."""
        r, c = np.nonzero(self.G)
        builder.add_triplets(
            "zero", r, c, self.G[r, c], -(self.w if wrench is None else wrench), name="equilibrium"
        )

    def add_cones(
        self,
        builder: ProgramBuilder,
        mu: Sequence[float] | np.ndarray | None = None,
        cone: ConeSpec | None = None,
    ) -> None:
        """Every atom's friction cone; ``mu`` per *contact* overrides the contacts' own.

        The rows of all atoms enter as one triplet block per cone kind, in atom order (the
        order of one :func:`~forcedist.cones.add_cone` per atom).
        """
        spec = cone or self.cone
        na = len(self.atoms)
        if mu is None:
            mus = self.atom_mu.tolist()
        else:
            mu_c = np.asarray(mu, dtype=float)
            mus = mu_c[np.asarray(self.atom_contact, dtype=int)].tolist() if na else []
        keys = list(zip(mus, [a.torsion for a in self.atoms], strict=True))
        # atoms grouped by their (mu, torsion): one cached triplet pattern per group
        groups: dict[tuple, Any] = {}
        if na and keys.count(keys[0]) == na:  # (one group: every atom alike)
            groups[keys[0]] = np.arange(na)
        else:
            for k, key in enumerate(keys):
                groups.setdefault(key, []).append(k)
        height = {kind: np.zeros(na, dtype=int) for kind in ("zero", "nonneg", "soc")}
        patterns = {}
        for key, members in groups.items():
            pattern = _cone_triplets(float(key[0]), key[1], spec)
            patterns[key] = pattern
            idx = np.asarray(members, dtype=int)
            for kind, _, h in pattern:
                height[kind][idx] += h
        start = {kind: np.cumsum(h) - h for kind, h in height.items()}
        parts: dict[str, tuple[list, list, list]] = {}
        for key, members in groups.items():
            idx = np.asarray(members, dtype=int)
            base = {kind: start[kind][idx].copy() for kind in start}
            off = self.offsets[idx]
            for kind, (rr, cc, vv), h in patterns[key]:
                R, C, V = parts.setdefault(kind, ([], [], []))
                R.append((base[kind][:, None] + rr[None, :]).ravel())
                C.append((off[:, None] + cc[None, :]).ravel())
                V.append(np.broadcast_to(vv, (idx.size, vv.size)).ravel())
                base[kind] += h  # a second block of the same kind follows the first
        for kind in ("zero", "nonneg", "soc"):
            if kind not in parts:
                continue
            R, C, V = parts[kind]
            total = int(height[kind].sum())
            merged = _soc_dims(patterns, keys) if kind == "soc" else [total]
            builder.add_in_cone_triplets(
                kind,
                np.concatenate(R),
                np.concatenate(C),
                np.concatenate(V),
                np.zeros(total),
                merged,
            )

    def add_bounds(self, builder: ProgramBuilder) -> None:
        """Rows ``fn_min <= fn <= fn_max`` on each contact's total normal force.

        Per contact in order: its lower row (``fn_min > 0``), then its upper row (finite
        ``fn_max``).
        """
        lo, hi = self.normal_bounds
        has_lo, has_hi = lo > 0.0, np.isfinite(hi)
        if not (has_lo.any() or has_hi.any()):
            return
        N = self.normal_matrix
        row_of: list[tuple[int, float, float]] = []  # (contact, sign, b)
        for i in range(self.n):
            if has_lo[i]:
                row_of.append((i, 1.0, -lo[i]))
            if has_hi[i]:
                row_of.append((i, -1.0, hi[i]))
        idx = np.array([r[0] for r in row_of], dtype=int)
        sign = np.array([r[1] for r in row_of])
        _add_in_cone(builder, "nonneg", sp.diags(sign) @ N[idx], np.array([r[2] for r in row_of]))

    def add_linear_constraints(self, builder: ProgramBuilder) -> None:
        """The problem's :class:`LinearForceConstraint` rows."""
        if not self.problem.constraints:
            return
        F = self.force_matrix  # vec(F) = F @ x
        for con in self.problem.constraints:
            M = sp.csr_matrix(sp.csr_matrix(con.C) @ F)
            lo = np.flatnonzero(np.isfinite(con.lower))
            hi = np.flatnonzero(np.isfinite(con.upper))
            if lo.size:
                _add_in_cone(builder, "nonneg", M[lo], -con.lower[lo])
            if hi.size:
                _add_in_cone(builder, "nonneg", -M[hi], con.upper[hi])

    def add_admissible(
        self,
        builder: ProgramBuilder,
        mu: Sequence[float] | np.ndarray | None = None,
        cone: ConeSpec | None = None,
    ) -> None:
        """Equilibrium, cones, bounds and linear limits: the admissible distributions."""
        self.add_equilibrium(builder)
        self.add_cones(builder, mu, cone)
        self.add_bounds(builder)
        self.add_linear_constraints(builder)

    def point_admissible(self) -> tuple[sp.csc_matrix, np.ndarray, list, dict[str, slice]] | None:
        """:meth:`add_admissible`'s ``(A, b, cones, rows)``, written column by column.

        What :meth:`ProgramBuilder.build` assembles from them, or ``None`` where this does
        not apply.  It applies to point atoms (three coordinates each) whose cones are one
        second-order cone of three rows with one entry per coordinate (exact cones,
        ``0 < mu < inf``), with no ``fn`` bound and no linear limit.  Column ``j`` then holds
        ``G``'s non-zero entries (rows 0 to 5) and its atom's one cone entry: the triplets'
        sorted CSC, entry for entry (tested against the builder).
        """
        na = len(self.atoms)
        if (
            not na
            or self.nx != 3 * na
            or self.cone.type != "exact"
            or self.problem.constraints
            or bool(self._soft.any())
        ):
            return None
        lo, hi = self.normal_bounds
        if (lo > 0.0).any() or np.isfinite(hi).any():
            return None
        mus = self.atom_mu.tolist()
        spec = self.cone
        cone_row = np.empty(self.nx, dtype=np.int64)
        cone_val = np.empty(self.nx)
        first = mus[0]
        groups = {first: None} if mus.count(first) == na else {m: None for m in mus}
        base = 6 + 3 * np.arange(na)
        for mu in groups:
            pattern = _cone_triplets(float(mu), None, spec)
            if len(pattern) != 1 or pattern[0][0] != "soc" or pattern[0][2] != 3:
                return None
            rr, cc, vv = pattern[0][1]
            if sorted(cc.tolist()) != [0, 1, 2] or not (vv != 0.0).all():
                return None
            idx = np.arange(na) if len(groups) == 1 else np.flatnonzero(self.atom_mu == mu)
            for r, c, value in zip(rr.tolist(), cc.tolist(), (-vv).tolist(), strict=True):
                cone_row[3 * idx + c] = base[idx] + r
                cone_val[3 * idx + c] = value  # (add_in_cone_triplets' -D entry)
        G = self.G
        keep = np.empty((self.nx, 7), dtype=bool)
        keep[:, :6] = G.T != 0.0
        keep[:, 6] = True
        rows = np.empty((self.nx, 7), dtype=np.int64)
        rows[:, :6] = np.arange(6)
        rows[:, 6] = cone_row
        vals = np.empty((self.nx, 7))
        vals[:, :6] = G.T
        vals[:, 6] = cone_val
        m = 6 + 3 * na
        big = max(m, self.nx, int(keep.sum())) >= np.iinfo(np.int32).max
        itype = np.int64 if big else np.int32
        indptr = np.zeros(self.nx + 1, dtype=itype)
        np.cumsum(keep.sum(axis=1), out=indptr[1:])
        data: Any = (vals[keep], rows[keep].astype(itype), indptr)
        A = sp.csc_matrix(data, shape=(m, self.nx))
        b = np.concatenate([-self.w, np.zeros(3 * na)])
        soc = _cone("soc", 3, 0.0)
        return A, b, [_cone("zero", 6, 0.0)] + [soc] * na, {"equilibrium": slice(0, 6)}

    def has_upper_bounds(self) -> bool:
        """True when some contact has a finite ``fn_max``."""
        return any(np.isfinite(c.fn_max) for c in self.contacts)

    def weight_diagonal(self) -> np.ndarray:
        """Diagonal of ``W`` in ``Σ weight_i ||f_i||²`` over ``x``, shape ``(nx,)``.

        Soft-finger torsion enters as ``weight (m / gamma)²`` [N²]; surface contacts
        contribute the sum over their vertex forces (which makes the answer unique).
        """
        kept = self.__dict__.get("_weight_diagonal")  # (it depends on the contacts alone)
        if kept is not None:
            return kept.copy()
        weights = np.array([c.weight for c in self.contacts], dtype=float)
        wgt = weights[np.asarray(self.atom_contact, dtype=int)] if self.atoms else np.zeros(0)
        d = np.zeros(self.nx)
        off = np.asarray(self.offsets, dtype=int)
        for j in range(3):
            d[off + j] = wgt
        soft = self._soft
        if soft.any():
            gamma = np.array([a.torsion for a in self.atoms if a.torsion is not None], dtype=float)
            d[off[soft] + 3] = wgt[soft] / gamma**2
        self.__dict__["_weight_diagonal"] = d
        return d.copy()

    def world_to_local(self, forces: np.ndarray) -> np.ndarray:
        """Local ``x`` of given contact forces (n, 3) [N]; surfaces split evenly over vertices."""
        x = np.zeros(self.nx)
        counts = np.bincount(self.atom_contact, minlength=self.n)
        for k, a in enumerate(self.atoms):
            ci = self.atom_contact[k]
            o = self.offsets[k]
            x[o : o + 3] = a.frame.T @ forces[ci] / counts[ci]
        return x


def _soc_dims(patterns: dict, keys: list) -> list[int]:
    """The second-order cone dimensions in atom order (each atom's blocks in its order)."""
    per_key = {
        key: [h for kind, _, h in pattern if kind == "soc"] for key, pattern in patterns.items()
    }
    if len(per_key) == 1:  # (every atom alike)
        return next(iter(per_key.values())) * len(keys)
    return [h for key in keys for h in per_key[key]]


def _add_in_cone(builder: ProgramBuilder, kind: str, D: Any, d: np.ndarray) -> None:
    """``D x + d ∈ K`` with ``D`` a sparse map on the first columns (``x``) of ``builder``."""
    coo = sp.coo_matrix(D)
    builder.add_in_cone_triplets(kind, coo.row, coo.col, coo.data, d)


def _cross_frames(r: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """``[r_k]x R_k`` for every atom, shape ``(na, 3, 3)`` (``r`` (na, 3))."""
    out = np.empty_like(frames)
    r0, r1, r2 = r[:, 0:1], r[:, 1:2], r[:, 2:3]  # (na, 1): broadcast over the 3 columns
    f0, f1, f2 = frames[:, 0, :], frames[:, 1, :], frames[:, 2, :]
    out[:, 0, :] = r1 * f2 - r2 * f1
    out[:, 1, :] = r2 * f0 - r0 * f2
    out[:, 2, :] = r0 * f1 - r1 * f0
    return out


@functools.lru_cache(maxsize=1024)
def _cone_triplets_cached(
    mu: float, torsion: float | None, spec: ConeSpec
) -> tuple[tuple[str, tuple[np.ndarray, np.ndarray, np.ndarray], int], ...]:
    out = []
    for rows in cone_rows(mu, torsion, spec):
        r, c = np.nonzero(rows.D)
        out.append((rows.kind, (r, c, rows.D[r, c]), rows.D.shape[0]))
    return tuple(out)


def _cone_triplets(
    mu: float, torsion: float | None, spec: ConeSpec
) -> tuple[tuple[str, tuple[np.ndarray, np.ndarray, np.ndarray], int], ...]:
    """The rows of one atom's cone (:func:`~forcedist.cones.cone_rows`) as triplets."""
    return _cone_triplets_cached(mu, torsion, spec)


def linear_rows(layout: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stacked linear constraint rows on ``x``: ``(M, lower, upper)``, ``M`` (r, nx)."""
    cons = layout.problem.constraints
    if not cons:
        return np.zeros((0, layout.nx)), np.zeros(0), np.zeros(0)
    Ft = layout.force_matrix.T.tocsr()
    return (
        np.vstack([np.asarray(Ft @ c.C.T).T for c in cons]),
        np.concatenate([c.lower for c in cons]),
        np.concatenate([c.upper for c in cons]),
    )
