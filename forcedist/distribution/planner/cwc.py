"""Contact wrench cones of a stance by double description (docs/design.md §36).

The cone (or, with normal-force bounds, the polyhedron) of applied wrenches ``w`` about
the reference point that an admissible distribution balances, ``G f = -w``, with pyramid
friction cones.  The span form is ``-G`` applied to every atom's pyramid edges; the face
form ``A w <= b`` (plus ``E w = 0`` for a lower-dimensional cone) is computed from it by
pycddlib's floating-point double description (extra ``cwc``), redundant rows removed.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ... import _validate as v
from ..._optional import optional_import
from ...cones import ConeSpec, cone_generators
from ...contacts import Atom
from ...errors import InputError, LimitExceededError, SolverError
from ...solution import json_safe
from ...wrench import atom_wrench_matrix, shift_wrench
from ..problem import DistributionProblem
from .faces import INSIDE_RTOL, outside_generator, restore_dropped

MAX_BOUNDED_CONTACTS = 3
"""Most contacts with normal-force bounds (``fn_min > 0`` or finite ``fn_max``) whose
polytope is computed: its vertex count grows like ``(k + 1)^n``."""

MAX_POLYTOPE_POINTS = 5_000
"""Most candidate vertices of one Minkowski-sum step of the bounded polytope, and most
generators of the force cone of a stance with linear force constraints."""

MAX_PROJECTED_VARIABLES = 36
"""Most force variables (three per atom, four for a soft finger) of a stance with linear
force constraints, whose force set is enumerated in that space before its projection."""


@dataclass(frozen=True)
class WrenchCone:
    """The resistible applied wrenches of a stance, in span and face form.

    Attributes
    ----------
    face
        Rows ``A`` (k, 6), unit norm: ``A w <= face_offset`` for every resistible ``w``
        [N, N·m] about :attr:`reference_point`.
    face_offset
        ``b`` (k,) [N·m-mixed]; zero for a cone.
    face_equalities
        Orthonormal rows ``E`` (e, 6) with ``E w = 0`` (``e = 0``: a full-dimensional set).
    span
        Generators (rays) ``(m, 6)`` of the recession cone, unit norm.
    vertices
        Vertices ``(v, 6)`` of a bounded set (``w = Σ λ_j v_j + Σ μ_r span_r``,
        ``Σ λ = 1``); ``(0, 6)`` for a cone (its only vertex is the origin).
    reference_point
        ``o`` [m], shape ``(3,)``.
    facets, approximation
        The pyramid used for every atom.
    exact
        True when the problem's own cone is this pyramid (the set is exact); False when
        it approximates exact cones (see :attr:`gap`).
    gap
        For an approximation of exact cones: the largest distance of a unit generator of
        the outer CWC from the inner CWC, moments in units of :attr:`length` [-]; else
        ``None``.
    length
        The length scale [m] that makes forces and moments comparable in :attr:`gap`.
    constraint_rows
        Rows of homogeneous linear force constraints projected with the contacts' cones
        (0: none; the set is then the sum of the contacts' cones or polytopes).
    """

    face: np.ndarray
    face_offset: np.ndarray
    face_equalities: np.ndarray
    span: np.ndarray
    vertices: np.ndarray
    reference_point: np.ndarray
    facets: int
    approximation: str
    exact: bool
    gap: float | None = None
    length: float = 1.0
    constraint_rows: int = 0
    counterpart: WrenchCone | None = field(default=None, repr=False, compare=False)

    @property
    def bounded(self) -> bool:
        """True for a polyhedron ``A w <= b`` with vertices (normal-force bounds)."""
        return len(self.vertices) > 0

    @property
    def dimension(self) -> int:
        """Dimension of the set's affine hull (``6 - e`` for a cone)."""
        return 6 - len(self.face_equalities)

    @property
    def headline(self) -> str:
        """One line: what the set is, its face and generator counts."""
        kind = "polytope" if self.bounded else "cone"
        what = "exact" if self.exact else f"{self.approximation} approximation"
        gap = "" if self.gap is None else f", gap {self.gap:.3g} to the other approximation"
        n = self.constraint_rows
        rows = f", {n} linear constraint row{'s' if n > 1 else ''}" if n else ""
        return (
            f"{self.dimension}-D contact wrench {kind}: {len(self.face)} faces, "
            f"{len(self.face_equalities)} equalities, {len(self.span)} rays, "
            f"{len(self.vertices)} vertices ({self.facets}-facet pyramids, {what}{gap}{rows})"
        )

    def contains(self, wrench: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether ``w`` [N, N·m] (about :attr:`reference_point`) is in the set.

        ``tol`` is relative to ``||w||`` and the offsets (an absolute floor of 1e-12).
        """
        w = np.asarray(wrench, dtype=float)
        scale = max(
            float(np.linalg.norm(w)), float(np.abs(self.face_offset).max(initial=0.0)), 1e-12
        )
        eq = self.face_equalities @ w
        return bool(
            np.all(self.face @ w <= self.face_offset + tol * scale)
            and np.all(np.abs(eq) <= tol * scale)
        )

    def at(self, point: np.ndarray) -> WrenchCone:
        """The same set with wrenches taken about another point ``point`` [m].

        A wrench about ``o`` is ``T w`` about ``o'`` (:func:`forcedist.wrench.shift_wrench`),
        so faces become ``A T⁻¹`` and generators ``T g``.
        """
        new = v.vector("point", point)
        o = self.reference_point
        T = np.column_stack([shift_wrench(e, o, new) for e in np.eye(6)])
        T_inv = np.column_stack([shift_wrench(e, new, o) for e in np.eye(6)])
        face, offset = _unit_rows(self.face @ T_inv, self.face_offset)
        eq = _orthonormal_rows(self.face_equalities @ T_inv)
        return replace(
            self,
            face=face,
            face_offset=offset,
            face_equalities=eq,
            span=_unit_rows(self.span @ T.T)[0],
            vertices=self.vertices @ T.T,
            reference_point=new,
            counterpart=None if self.counterpart is None else self.counterpart.at(new),
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of the set.

        Keys ``face``, ``face_offset``, ``face_equalities``, ``span``, ``vertices``,
        ``reference_point``, ``facets``, ``approximation``, ``exact``, ``gap``,
        ``constraint_rows``, ``headline``.
        """
        return json_safe(
            {
                "headline": self.headline,
                "face": self.face,
                "face_offset": self.face_offset,
                "face_equalities": self.face_equalities,
                "span": self.span,
                "vertices": self.vertices,
                "reference_point": self.reference_point,
                "facets": self.facets,
                "approximation": self.approximation,
                "exact": self.exact,
                "gap": self.gap,
                "constraint_rows": self.constraint_rows,
            }
        )


def wrench_cone(
    problem: DistributionProblem,
    facets: int | None = None,
    approximation: str | None = None,
) -> WrenchCone:
    """The contact wrench cone (or polytope) of a distribution problem's stance.

    Parameters
    ----------
    problem
        A distribution problem; its contacts, bounds and reference point are used, its
        load and objective are not.
    facets
        Pyramid facets ``k`` per atom (default: the problem's ``cone.facets``).
    approximation
        ``"inner"`` or ``"outer"`` pyramid (default: the problem's).  For a problem with
        exact cones both are computed and :attr:`WrenchCone.gap` compares them.

    Returns
    -------
    WrenchCone
        ``A w <= b``, ``E w = 0`` exactly where some admissible pyramid distribution
        balances ``w``: ``G f = -w``.  With homogeneous linear force constraints
        (:class:`forcedist.LinearForceConstraint` with every finite bound 0) the rows couple
        the contacts, so the cone is no sum of contact cones: the force cone's face form
        (every atom's pyramid faces and the rows) is enumerated by cdd into rays, which
        ``-G`` maps to wrenches, and their cone's face form is computed as without rows.

    Raises
    ------
    InputError
        ``problem`` is not a distribution problem; or it has linear force constraints that
        are not homogeneous (a finite non-zero bound, named ``constraints[j].lower`` /
        ``.upper``) or come with normal-force bounds (the set would be a projected
        polyhedron, not offered), or cdd fails on that force cone or its check.
    SolverError
        Without linear force constraints: cdd's floating point fails on the stance's
        wrench cone or polytope, or its faces miss a generator (message starts
        ``contacts:``; normal-force bounds many orders of magnitude apart).
    LimitExceededError
        More than :data:`MAX_BOUNDED_CONTACTS` contacts have normal-force bounds, or a
        stance with linear force constraints has more than :data:`MAX_PROJECTED_VARIABLES`
        force variables or more than :data:`MAX_POLYTOPE_POINTS` force-cone generators.
    MissingExtraError
        pycddlib (extra ``cwc``) is not installed.
    """
    if not isinstance(problem, DistributionProblem):
        raise InputError("problem", "wrench_cone takes a distribution problem", problem)
    spec = ConeSpec(
        "pyramid",
        problem.cone.facets if facets is None else facets,
        problem.cone.approximation if approximation is None else approximation,
    )
    bounded = [c.name for c in problem.contacts if c.fn_min > 0 or math.isfinite(c.fn_max)]
    if problem.constraints:
        _check_homogeneous(problem, bounded)
    if len(bounded) > MAX_BOUNDED_CONTACTS:
        raise LimitExceededError(
            "contacts",
            f"the wrench polytope of normal-force bounds is offered for at most "
            f"{MAX_BOUNDED_CONTACTS} bounded contacts (its vertex count grows like "
            f"(k+1)^n); {len(bounded)} have fn_min > 0 or a finite fn_max",
            bounded,
        )
    exact = problem.cone.type == "pyramid" and (
        problem.cone.facets,
        problem.cone.approximation,
    ) == (
        spec.facets,
        spec.approximation,
    )
    length = _length_scale(problem)
    compute = _compute_projected if problem.constraints else _compute
    cwc = compute(problem, spec, exact, length)
    if problem.cone.type == "exact":
        other_spec = ConeSpec(
            "pyramid", spec.facets, "outer" if spec.approximation == "inner" else "inner"
        )
        other = compute(problem, other_spec, False, length)
        inner, outer = (cwc, other) if spec.approximation == "inner" else (other, cwc)
        gap = approximation_gap(inner, outer)
        cwc = replace(cwc, gap=gap, counterpart=replace(other, gap=gap))
    return cwc


def approximation_gap(inner: WrenchCone, outer: WrenchCone) -> float:
    """Largest distance of ``outer``'s generators from the ``inner`` set [-].

    In the scaled wrench space (moments divided by :attr:`WrenchCone.length`): for a cone,
    of each unit ray of ``outer`` from the cone of ``inner``; for a polytope, of each
    vertex of ``outer`` from ``inner``, relative to the largest vertex norm.  Distances are
    non-negative least-squares fits (scipy's ``nnls``; a polytope's convex-combination
    row is weighted 1e4).
    """
    from scipy.optimize import nnls

    s = np.r_[np.ones(3), np.full(3, 1.0 / inner.length)]
    rays = inner.span * s
    if not outer.bounded:
        worst = 0.0
        for g in outer.span * s:
            _, dist = nnls(rays.T, g / np.linalg.norm(g))
            worst = max(worst, float(dist))
        return worst
    verts = inner.vertices * s
    size = max(float(np.linalg.norm(outer.vertices * s, axis=1).max()), 1e-300)
    heavy = 1e4
    basis = np.vstack(
        [
            np.hstack([verts.T / size, rays.T]),
            np.r_[np.full(len(verts), heavy), np.zeros(len(rays))][None, :],
        ]
    )
    worst = 0.0
    for p in outer.vertices * s:
        _, dist = nnls(basis, np.r_[p / size, heavy])
        worst = max(worst, float(dist))
    return worst


# ----- computation ---------------------------------------------------------------------------
def atom_rays(atom: Atom, spec: ConeSpec) -> tuple[np.ndarray, np.ndarray]:
    """Generators of one atom's pyramid in local coordinates: ``(edges, lines)``.

    ``edges`` (r, size) have normal component ``fn = 1``; ``lines`` (l, size) have
    ``fn = 0`` and are rays in both signs (only ``mu = inf``: the tangents).
    ``mu = 0``: the normal only (with its torsion for a soft finger).
    """
    e = np.eye(atom.size)
    if 0.0 < atom.mu < math.inf:
        return cone_generators(atom.mu, atom.torsion, spec), np.zeros((0, atom.size))
    edges = e[[2]]
    if atom.torsion is not None:
        edges = np.vstack([e[2] + atom.torsion * e[3], e[2] - atom.torsion * e[3]])
    lines = np.vstack([e[0], -e[0], e[1], -e[1]]) if math.isinf(atom.mu) else e[[]]
    return edges, lines


def contact_generators(
    problem: DistributionProblem, spec: ConeSpec
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per contact, the applied-wrench generators ``-G_k g`` of its atoms' pyramids.

    Each entry is ``(edges, lines)``, rows (r, 6) and (l, 6): edges carry a unit normal
    force, lines none (see :func:`atom_rays`).
    """
    o = problem.reference_point
    out = []
    for c in problem.contacts:
        edges, lines = [], []
        for a in c.atoms():
            M = -atom_wrench_matrix(a, o)
            ea, la = atom_rays(a, spec)
            edges.append(ea @ M.T)
            lines.append(la @ M.T)
        out.append((np.vstack(edges), np.vstack(lines)))
    return out


def _length_scale(problem: DistributionProblem) -> float:
    """The stance's size [m]: its atoms' largest distance from ``o`` or extent (1 if none).

    Relative to the stance, with no floor, so that the moments reach cdd at the forces' size
    at any length scale.
    """
    pts = np.array([a.position for a in problem.atoms()])
    spread = float(np.linalg.norm(pts - problem.reference_point, axis=1).max(initial=0.0))
    size = max(spread, float(np.ptp(pts, axis=0).max(initial=0.0)))
    return size if size > 0.0 and math.isfinite(size) else 1.0


def _compute(
    problem: DistributionProblem, spec: ConeSpec, exact: bool, length: float
) -> WrenchCone:
    with optional_import("cdd", "contact wrench cones"):
        import cdd
    s = np.r_[np.ones(3), np.full(3, 1.0 / length)]  # moments in units of the length scale
    force = _force_scale(problem)
    per_contact = contact_generators(problem, spec)
    points = np.zeros((1, 6))
    rays: list[np.ndarray] = []
    try:
        for c, (edges, lines) in zip(problem.contacts, per_contact, strict=True):
            gs = edges * s  # scaled space, each edge carries fn = 1 [N]
            if len(lines):
                rays.append(_unit_rows(lines * s)[0])
            lo, hi = c.fn_min / force, c.fn_max / force  # bounds in units of ``force``
            if math.isinf(hi):
                rays.append(_unit_rows(gs)[0])
            if lo == 0.0 and math.isinf(hi):
                continue
            cands = [gs * lo] if lo > 0.0 else [np.zeros((1, 6))]
            if math.isfinite(hi):
                cands.append(gs * hi)
            pts_c = np.vstack(cands)
            if len(points) * len(pts_c) > MAX_POLYTOPE_POINTS:
                raise LimitExceededError(
                    "contacts",
                    f"the wrench polytope step would have {len(points) * len(pts_c)} "
                    f"candidate vertices (limit {MAX_POLYTOPE_POINTS})",
                    c.name,
                )
            points = (points[:, None, :] + pts_c[None, :, :]).reshape(-1, 6)
            points = _prune_points(cdd, points, rays)
        R = np.vstack(rays) if rays else np.zeros((0, 6))
        return _from_generators(cdd, problem, spec, exact, length, points, R, force)
    except RuntimeError as err:  # cdd's own error (a plain RuntimeError), or its faces' check
        if type(err) not in (RuntimeError, _CddCheckError):
            raise  # (NotImplementedError, RecursionError: not cdd's)
        raise SolverError(
            f"contacts: cdd's floating-point double description of the wrench set failed "
            f"({err}); normal-force bounds many orders of magnitude apart are beyond it"
        ) from err


def _force_scale(problem: DistributionProblem) -> float:
    """The power of two nearest the largest finite normal-force bound [N] (1 without one).

    The bounded polytope's vertices reach cdd in units of it, next to its unit rays, so that
    loads of any magnitude meet cdd's floating point at about 1; a power of two keeps the
    scaling exact.
    """
    bounds = [b for c in problem.contacts for b in (c.fn_min, c.fn_max) if 0.0 < b < math.inf]
    return 2.0 ** round(math.log2(max(bounds))) if bounds else 1.0


def _check_homogeneous(problem: DistributionProblem, bounded: list[str]) -> None:
    """Refuse linear force constraints unless the force set stays a cone.

    Offered: rows whose finite bounds are all 0 (``C F <= 0``, ``C F >= 0``, ``C F = 0``),
    no normal-force bounds, at most :data:`MAX_PROJECTED_VARIABLES` force variables.
    """
    for j, con in enumerate(problem.constraints):
        for key, side in (("lower", con.lower), ("upper", con.upper)):
            bad = np.isfinite(side) & (side != 0.0)
            if bad.any():
                raise InputError(
                    f"constraints[{j}].{key}",
                    "a linear force constraint with a non-zero bound makes the resistible "
                    "set a polyhedron, whose projection wrench_cone does not offer: cdd's "
                    "floating-point double description is not reliable on such projected "
                    "sets (on robot effort limits it reports numerical inconsistency); "
                    "homogeneous rows (every finite bound 0) give a cone and are offered",
                    side[bad].tolist(),
                )
    if bounded:
        raise InputError(
            "contacts",
            "normal-force bounds (fn_min > 0 or a finite fn_max) together with linear force "
            "constraints make a projected polyhedron, which wrench_cone does not offer "
            "(homogeneous constraints alone give a cone and are offered)",
            bounded,
        )
    nvar = sum(a.size for a in problem.atoms())
    if nvar > MAX_PROJECTED_VARIABLES:
        raise LimitExceededError(
            "constraints",
            "the wrench cone of a stance with linear force constraints is a projection of "
            f"the force cone, offered for at most {MAX_PROJECTED_VARIABLES} force variables "
            f"(three per point, four per soft finger, three per surface vertex); {nvar} here",
            nvar,
        )


def _compute_projected(
    problem: DistributionProblem, spec: ConeSpec, exact: bool, length: float
) -> WrenchCone:
    """The cone of a stance with homogeneous linear force constraints, by projection.

    The force cone ``{x : x_k ∈ K_k, M x >= 0 / <= 0}`` in the local coordinates ``x`` of
    :class:`forcedist.layout.Layout` is given to cdd in face form (each atom's pyramid faces
    from cdd on the atom's own edges; rows of unit norm), its rays and lines are mapped by
    ``-G`` to applied wrenches, and :func:`_from_generators` gives the face form of their
    cone.  Gate: every mapped ray satisfies the faces (to 1e-9 of its norm) and equalities;
    a cdd error or a failed gate is an ``InputError`` naming ``constraints``.
    """
    with optional_import("cdd", "contact wrench cones"):
        import cdd
    from ...layout import Layout, linear_rows

    layout = Layout(problem)
    nx = layout.nx
    rows: list[np.ndarray] = []  # [b, a]: b + a·x >= 0
    for k, a in enumerate(layout.atoms):
        o = int(layout.offsets[k])
        for face in _atom_faces(cdd, a, spec):
            r = np.zeros(nx + 1)
            r[1 + o : 1 + o + a.size] = face
            rows.append(r)
    M, c_lo, c_hi = linear_rows(layout)  # every finite bound is 0 (_check_homogeneous)
    for j in range(len(M)):
        size = float(np.linalg.norm(M[j]))
        if size == 0.0:
            continue
        if math.isfinite(c_lo[j]):
            rows.append(np.r_[0.0, M[j]] / size)
        if math.isfinite(c_hi[j]):
            rows.append(np.r_[0.0, -M[j]] / size)
    try:
        H = cdd.matrix_from_array(np.array(rows).tolist(), rep_type=cdd.RepType.INEQUALITY)
        gens = cdd.copy_generators(cdd.polyhedron_from_matrix(H))
    except RuntimeError as err:  # cdd's floating point: refuse rather than guess
        raise InputError(
            "constraints",
            f"cdd's double description of the force cone failed ({err})",
            len(problem.constraints),
        ) from err
    garr = np.array(gens.array, dtype=float).reshape(-1, nx + 1)
    if len(garr) > MAX_POLYTOPE_POINTS:
        raise LimitExceededError(
            "constraints",
            f"the force cone of the linear force constraints has {len(garr)} generators "
            f"(limit {MAX_POLYTOPE_POINTS})",
            len(problem.constraints),
        )
    s = np.r_[np.ones(3), np.full(3, 1.0 / length)]
    G = layout.G
    is_ray = garr[:, 0] == 0.0  # (the one vertex of a cone: its apex, the origin)
    is_line = np.zeros(len(garr), dtype=bool)
    is_line[sorted(gens.lin_set)] = True
    ray_x = np.vstack([garr[is_ray & ~is_line, 1:], garr[is_line, 1:], -garr[is_line, 1:]])
    R = -(_unit_rows(ray_x)[0] @ G.T) * s  # internal forces (G r = 0) map to nothing
    R = R[np.linalg.norm(R, axis=1) > 1e-12 * max(float(np.linalg.norm(G * s[:, None], 2)), 1e-300)]
    R = _unit_rows(R)[0] if len(R) else np.zeros((0, 6))
    try:
        cwc = _from_generators(cdd, problem, spec, exact, length, np.zeros((1, 6)), R)
    except RuntimeError as err:
        raise InputError(
            "constraints",
            f"cdd's double description of the projected cone failed ({err})",
            len(problem.constraints),
        ) from err
    # the gate: every force generator's wrench satisfies the faces and equalities
    rays = _unit_rows(R / s)[0]  # in the problem's units
    worst = float(np.max(cwc.face @ rays.T, initial=0.0)) if len(rays) else 0.0
    off = float(np.abs(cwc.face_equalities @ rays.T).max(initial=0.0)) if len(rays) else 0.0
    if max(worst, off) > 1e-9:
        raise InputError(
            "constraints",
            f"the projected cone fails its check: a generator violates a face by {worst:.1e} "
            f"(equalities {off:.1e}); cdd's floating point is not reliable here",
            len(problem.constraints),
        )
    return replace(cwc, constraint_rows=len(M))


def _atom_faces(cdd: Any, atom: Atom, spec: ConeSpec) -> np.ndarray:
    """Rows ``a`` (f, size), unit norm, with ``a·x_k >= 0`` exactly on the atom's pyramid."""
    edges, lines = atom_rays(atom, spec)
    V = np.vstack(
        [
            np.column_stack([np.zeros(len(edges)), edges]),
            np.column_stack([np.zeros(len(lines)), lines]),
        ]
    )
    V = np.vstack([np.r_[1.0, np.zeros(atom.size)], V])  # the apex as the one vertex
    mat = cdd.matrix_from_array(V.tolist(), rep_type=cdd.RepType.GENERATOR)
    H = cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat))
    arr = np.array(H.array, dtype=float).reshape(-1, atom.size + 1)
    faces = [arr[i, 1:] for i in range(len(arr)) if i not in H.lin_set]
    for i in sorted(H.lin_set):  # an implicit equality (mu = 0: no tangential force)
        faces += [arr[i, 1:], -arr[i, 1:]]
    F = np.array([f for f in faces if np.linalg.norm(f) > 0])
    return _unit_rows(F)[0]


def _from_generators(
    cdd: Any,
    problem: DistributionProblem,
    spec: ConeSpec,
    exact: bool,
    length: float,
    points: np.ndarray,
    R: np.ndarray,
    force: float = 1.0,
) -> WrenchCone:
    """The face form of ``conv(points) + cone(R)`` (scaled space, moments / ``length``).

    ``points`` in units of ``force`` [N] (rays are directions: any unit).  Raises
    :class:`_CddCheckError` (a ``RuntimeError``, as cdd's own failures) where cdd's faces
    do not hold every generator it was given, to :data:`CDD_CHECK_RTOL` of their sizes.
    """
    s = np.r_[np.ones(3), np.full(3, 1.0 / length)]
    bounded = not (len(points) == 1 and np.all(points == 0.0))
    if not bounded:
        points = np.zeros((1, 6))
    V = np.vstack(
        [np.column_stack([np.ones(len(points)), points]), np.column_stack([np.zeros(len(R)), R])]
    )
    mat = cdd.matrix_from_array(V.tolist(), rep_type=cdd.RepType.GENERATOR)
    _canonicalize(cdd, mat)
    poly = cdd.polyhedron_from_matrix(mat)
    H = cdd.copy_inequalities(poly)
    before, before_lin = np.array(H.array, dtype=float).reshape(-1, 7), set(H.lin_set)
    _canonicalize(cdd, H)
    arr = np.array(H.array, dtype=float).reshape(-1, 7)
    lin = sorted(H.lin_set)
    ineq = np.array([i for i in range(len(arr)) if i not in H.lin_set], dtype=int)
    # a face the redundancy removal dropped wrongly would leave the set too large
    box = 2.0 * max(1.0, float(np.abs(points).max(initial=0.0)))  # (rays: unit rows)
    arr, ineq = restore_dropped(before, before_lin, arr, ineq, lin, box)
    _check_faces(arr, np.asarray(V, dtype=float), ineq, lin)
    # the other side: the faces' own vertices and rays lie in the set (cdd's double
    # description can lose a face, and then the faces hold wrenches outside it)
    out = outside_generator(cdd, arr, lin, np.asarray(V, dtype=float))
    if out is not None and not out <= INSIDE_RTOL:  # (None: cdd cannot enumerate them)
        raise _CddCheckError(
            f"its faces hold a vertex or ray outside the set by {out:.1e} of its size"
        )
    # cdd rows [b, a]: b + a·w̃ >= 0, i.e. -a·w̃ <= b; in the problem's units w̃ = s * w
    A = -arr[ineq, 1:] * s
    b = arr[ineq, 0] * force
    E = _orthonormal_rows(arr[lin, 1:] * s) if lin else np.zeros((0, 6))
    if len(E):  # faces stated in the cone's own subspace (defined modulo E)
        A = A - (A @ E.T) @ E
    if not bounded:
        b = np.zeros(len(A))
    keep = np.linalg.norm(A, axis=1) > 1e-12
    A, b = _unit_rows(A[keep], b[keep])
    G = cdd.copy_generators(poly)
    garr = np.array(G.array, dtype=float).reshape(-1, 7)
    is_ray = garr[:, 0] == 0.0
    span_rows = [garr[is_ray, 1:] / s]
    for i in sorted(G.lin_set):  # a line: both directions are rays
        span_rows.append(np.vstack([garr[i, 1:], -garr[i, 1:]]) / s)
    span = np.vstack(span_rows) if span_rows else np.zeros((0, 6))
    span = _unit_rows(span[np.linalg.norm(span, axis=1) > 0])[0]
    verts = garr[~is_ray, 1:] / garr[~is_ray, :1] / s * force if bounded else np.zeros((0, 6))
    return WrenchCone(
        face=A,
        face_offset=b,
        face_equalities=E,
        span=span,
        vertices=verts,
        reference_point=np.array(problem.reference_point, dtype=float),
        facets=spec.facets,
        approximation=spec.approximation,
        exact=exact,
        length=length,
    )


CDD_CHECK_RTOL = 1e-9
"""cdd's faces must hold each generator it was given to this fraction of the product of
their sizes (its floating point can lose a face: refused, not trusted)."""


class _CddCheckError(RuntimeError):
    """cdd's face form does not hold one of its generators (see :func:`_check_faces`)."""


def _check_faces(arr: np.ndarray, V: np.ndarray, ineq: np.ndarray, lin: list[int]) -> None:
    """Every generator row ``V`` (``[1, p]`` vertex, ``[0, r]`` ray) meets cdd's rows ``arr``.

    ``[b, a]`` rows: ``b + a·g >= 0`` for the inequalities ``ineq``, ``= 0`` for ``lin``.
    """
    if not len(arr) or not len(V):
        return
    slack = arr @ V.T
    size = np.linalg.norm(arr, axis=1)[:, None] * np.linalg.norm(V, axis=1)[None, :]
    worst = float(np.max(-slack[ineq] / np.maximum(size[ineq], 1e-300), initial=0.0))
    off = float(np.max(np.abs(slack[lin]) / np.maximum(size[lin], 1e-300), initial=0.0))
    if not max(worst, off) <= CDD_CHECK_RTOL:
        raise _CddCheckError(f"its faces miss a generator by {max(worst, off):.1e} of their sizes")


def _prune_points(cdd: Any, points: np.ndarray, rays: list[np.ndarray]) -> np.ndarray:
    """The vertices among ``points`` of ``conv(points) + cone(rays)`` (cdd redundancy)."""
    if len(points) <= 1:
        return points
    R = np.vstack(rays) if rays else np.zeros((0, 6))
    V = np.vstack(
        [np.column_stack([np.ones(len(points)), points]), np.column_stack([np.zeros(len(R)), R])]
    )
    mat = cdd.matrix_from_array(V.tolist(), rep_type=cdd.RepType.GENERATOR)
    try:
        _, _, pos = cdd.matrix_canonicalize(mat)
    except RuntimeError as err:  # cdd's redundancy LPs can cycle: keep every candidate
        if type(err) is not RuntimeError:
            raise
        return points
    kept = [i for i in range(len(points)) if pos[i] is not None]
    return points[kept]


def _canonicalize(cdd: Any, mat: Any) -> None:
    """Remove ``mat``'s redundant rows in place (cdd), as far as its floating point allows.

    Its LPs can cycle: then only the implicit linearities are found, or nothing is done.
    Redundant rows describe the same set (and :func:`_check_faces` checks the faces).
    """
    try:
        cdd.matrix_canonicalize(mat)
    except RuntimeError as err:
        if type(err) is not RuntimeError:  # (cdd raises plain RuntimeErrors only)
            raise
        with contextlib.suppress(RuntimeError):
            cdd.matrix_canonicalize_linearity(mat)


def _unit_rows(A: np.ndarray, b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(A, axis=1)
    norm = np.where(norm > 0, norm, 1.0)
    return A / norm[:, None], (np.zeros(len(A)) if b is None else b / norm)


def _orthonormal_rows(E: np.ndarray) -> np.ndarray:
    if len(E) == 0:
        return np.zeros((0, 6))
    _, sv, vt = np.linalg.svd(E)
    rank = int(np.sum(sv > 1e-10 * max(sv.max(initial=0.0), 1e-300)))
    return vt[:rank]
