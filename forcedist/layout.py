"""The fixed structure of a distribution problem: atoms, variable layout, maps and rows.

Decision variables are the stacked *local* coordinates ``x`` of every atom
(``(ft1, ft2, fn)`` [N], plus ``m`` [N·m] for a soft finger), so that friction cones are
constant rows and only the grasp map ``G`` (6, nx) depends on positions and normals.
Objectives (``forcedist.objectives``) add their own variables after ``x``.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .cones import ConeSpec, cone_rows
from .conic import ProgramBuilder
from .contacts import Atom
from .problem import DistributionProblem
from .wrench import grasp_map, skew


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


class Layout:
    """Variable layout and linear maps of one distribution problem.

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
    """

    def __init__(self, problem: DistributionProblem, wrench: np.ndarray | None = None) -> None:
        self.problem = problem
        self.contacts = problem.contacts
        self.atoms: list[Atom] = []
        self.atom_contact: list[int] = []
        for i, c in enumerate(self.contacts):
            for a in c.atoms():
                self.atoms.append(a)
                self.atom_contact.append(i)
        sizes = np.array([a.size for a in self.atoms])
        self.offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        self.nx = int(sizes.sum())
        self.reference_point = problem.reference_point
        self.G = grasp_map(self.atoms, self.reference_point)
        self.w = problem.wrench if wrench is None else np.asarray(wrench, dtype=float)
        self.cone = problem.cone
        n = len(self.contacts)
        # aggregate world force / moment maps, shape (n, 3, nx)
        self.force_map = np.zeros((n, 3, self.nx))
        self.moment_map = np.zeros((n, 3, self.nx))
        self.normal_map = np.zeros((n, self.nx))
        for k, (a, ci) in enumerate(zip(self.atoms, self.atom_contact, strict=True)):
            o = self.offsets[k]
            R = a.frame
            self.force_map[ci, :, o : o + 3] = R
            r = a.position - self.contacts[ci].position
            self.moment_map[ci, :, o : o + 3] = skew(r) @ R
            if a.torsion is not None:
                self.moment_map[ci, :, o + 3] = a.normal
            self.normal_map[ci, o + 2] = 1.0

    def with_wrench(self, wrench: np.ndarray) -> Layout:
        """The same layout under another applied wrench (about the same ``o``)."""
        other = copy.copy(self)
        other.w = np.asarray(wrench, dtype=float)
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
        return ContactForces(self.force_map @ x, self.moment_map @ x)

    def residual(self, x: np.ndarray) -> float:
        """Equilibrium residual ``||G x + w||`` [N, N·m mixed]."""
        return float(np.linalg.norm(self.G @ x[: self.nx] + self.w))

    def load_scale(self) -> float:
        """The problem's load scale ``F`` [N], no floor (:func:`forcedist.verify.load_scale`)."""
        from .verify import load_scale

        return load_scale(self)

    def length_scale(self) -> float:
        """The contact spread ``L`` about ``o`` [m] (:func:`forcedist.verify.length_scale`)."""
        from .verify import length_scale

        return length_scale(self)

    # ----- constraint rows ---------------------------------------------------------------
    def add_equilibrium(self, builder: ProgramBuilder, wrench: np.ndarray | None = None) -> None:
        """Rows ``G x = -w``."""
        A = np.zeros((6, builder.num_vars))
        A[:, : self.nx] = self.G
        builder.add("zero", A, -(self.w if wrench is None else wrench))

    def add_cones(
        self,
        builder: ProgramBuilder,
        mu: Sequence[float] | np.ndarray | None = None,
        cone: ConeSpec | None = None,
    ) -> None:
        """Every atom's friction cone; ``mu`` per *contact* overrides the contacts' own."""
        spec = cone or self.cone
        for k, a in enumerate(self.atoms):
            mu_k = a.mu if mu is None else float(mu[self.atom_contact[k]])
            o = self.offsets[k]
            for rows in cone_rows(mu_k, a.torsion, spec):
                D = np.zeros((rows.D.shape[0], builder.num_vars))
                D[:, o : o + a.size] = rows.D
                builder.add_in_cone(rows.kind, D)

    def add_bounds(self, builder: ProgramBuilder) -> None:
        """Rows ``fn_min <= fn <= fn_max`` on each contact's total normal force."""
        for i, c in enumerate(self.contacts):
            e = np.zeros(builder.num_vars)
            e[: self.nx] = self.normal_map[i]
            if c.fn_min > 0.0:
                builder.add_in_cone("nonneg", e[None, :], np.array([-c.fn_min]))
            if np.isfinite(c.fn_max):
                builder.add_in_cone("nonneg", -e[None, :], np.array([c.fn_max]))

    def add_linear_constraints(self, builder: ProgramBuilder) -> None:
        """The problem's :class:`~forcedist.problem.LinearForceConstraint` rows."""
        if not self.problem.constraints:
            return
        F = self.force_map.reshape(3 * self.n, self.nx)  # vec(F) = F_map @ x
        for con in self.problem.constraints:
            M = np.zeros((con.C.shape[0], builder.num_vars))
            M[:, : self.nx] = con.C @ F
            lo = np.isfinite(con.lower)
            hi = np.isfinite(con.upper)
            if lo.any():
                builder.add_in_cone("nonneg", M[lo], -con.lower[lo])
            if hi.any():
                builder.add_in_cone("nonneg", -M[hi], con.upper[hi])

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

    def has_upper_bounds(self) -> bool:
        return any(np.isfinite(c.fn_max) for c in self.contacts)

    def weight_diagonal(self) -> np.ndarray:
        """Diagonal of ``W`` in ``Σ weight_i ||f_i||²`` over ``x``, shape ``(nx,)``.

        Soft-finger torsion enters as ``weight (m / gamma)²`` [N²]; surface contacts
        contribute the sum over their vertex forces (which makes the answer unique).
        """
        d = np.zeros(self.nx)
        for k, a in enumerate(self.atoms):
            o = self.offsets[k]
            wgt = self.contacts[self.atom_contact[k]].weight
            d[o : o + 3] = wgt
            if a.torsion is not None:
                d[o + 3] = wgt / a.torsion**2
        return d

    def world_to_local(self, forces: np.ndarray) -> np.ndarray:
        """Local ``x`` of given contact forces (n, 3) [N]; surfaces split evenly over vertices."""
        x = np.zeros(self.nx)
        counts = np.bincount(self.atom_contact, minlength=self.n)
        for k, a in enumerate(self.atoms):
            ci = self.atom_contact[k]
            o = self.offsets[k]
            x[o : o + 3] = a.frame.T @ forces[ci] / counts[ci]
        return x
