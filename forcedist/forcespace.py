"""The force space: all equilibrium distributions as an affine set (DESIGN §6).

Every distribution that balances the load is ``x = x_p + N z``: ``x`` the stacked local
atom coordinates (``(ft1, ft2, fn)`` [N], plus the torsional moment ``m`` [N·m] of a soft
finger), ``x_p`` a particular solution (the chosen solution, so that ``z = 0`` *is* the
solution) and ``N`` (nx, k) a basis of the null space of the grasp map ``G``.

Axes of ``z`` [N]
-----------------
- Two or three point or soft-finger contacts: the pairwise **interaction forces**.  Axis
  ``z_ij`` adds ``+z u_ij`` at contact ``i`` and ``-z u_ij`` at contact ``j`` (``u_ij`` the
  unit vector from ``p_i`` to ``p_j``): a squeeze along the line joining them, positive
  when the two contacts press towards each other.  For three point contacts these span
  the null space (``k = 3``).  Soft fingers have more internal freedom (torsion); the
  remaining directions complete the interaction axes orthonormally.
- Otherwise: an orthonormal basis ordered so that ``z1`` is the direction in which the
  margin of the contact with the least margin changes fastest, ``z2`` the same for the
  next contact (orthogonalised), and so on; the rest completes the basis.

Lengths are measured in the metric ``||Δf||² + (Δm / gamma)²``, so every ``z`` is in N.

Regions
-------
Contact ``i``'s admissible region is ``{z : every atom of i lies in its cone}``.  At the
opening level ``s`` [rad] (Hong–Cipra, §5) the cone's half-angle is ``alpha_i - p_i s``
(``s > 0`` closes it, ``s < 0`` opens it further).

- Point contact: ``||f_t|| <= tan(alpha_i - p_i s) fn``.
- Soft finger: ``sqrt(||f_t||² + (mu m / gamma)²) <= tan(alpha_i - p_i s) fn``, i.e. the
  force angle ``theta = atan2(sqrt(||f_t||² + (mu m/gamma)²), fn)`` of the reported margin
  (:func:`forcedist.solution.contact_metrics`) stays below the opened half-angle — the
  same opening as ``max_margin`` (:mod:`forcedist.margin`).  At ``s = 0`` it is the
  contact's real elliptic cone.
- Surface contact: the intersection of the cones of its vertex atoms (its contact wrench
  cone is their sum).  Margins over ``z`` are taken per vertex (the least), which is what
  the cones constrain; the solution's reported margin uses the aggregate force instead.

Pyramid cones (``[cone] type = "pyramid"``) are drawn as the pyramids the solver used:
the rows of :func:`forcedist.cones.cone_rows` with the opened ``mu' = tan(alpha_i - p_i s)``
(soft fingers: torsion radius ``gamma mu'/mu``, as ``max_margin`` opens them).  Margins
and their contours stay the exact force angles that the solution reports.

Region boundaries in a plane (or line) through the solution are traced with a contour of
the angle gap on a grid and every vertex is then moved *exactly* onto the cone surface
(a quadratic in the local coordinates) along the gradient, so the points lie on the cone
to rounding error (:meth:`Slice.boundary`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import contourpy
import numpy as np
import scipy.linalg

from .cones import cone_rows
from .errors import ForcedistError
from .layout import Layout

HALF_ANGLE_MAX = 0.5 * math.pi - 1e-3
"""Largest opened half-angle drawn [rad]; beyond it the cone is nearly a half-space."""


class NoForceSpaceError(ForcedistError):
    """The solution has no force space to draw (no layout, or the load is unbalanceable)."""


@dataclass(frozen=True)
class _AtomInfo:
    offset: int
    size: int
    contact: int
    torsion: float | None
    mu: float


class ForceSpace:
    """The affine set ``x = x_p + N z`` of equilibrium distributions of one problem.

    Parameters
    ----------
    layout
        The problem's :class:`~forcedist.layout.Layout`.
    x_p
        A particular solution of ``G x = -w``, shape ``(nx,)``.
    feasible
        Whether ``x_p`` is an admissible distribution (the chosen solution).

    Attributes
    ----------
    N
        Null-space basis, shape ``(nx, k)``.
    k
        Dimension of the force space.
    axis_labels
        One label per axis of ``z`` (with the unit).
    axis_notes
        What each axis means, in words.
    basis
        ``"interaction"`` or ``"nullspace"``.
    scale
        A force scale [N] (for windows and tolerances).
    """

    def __init__(self, layout: Layout, x_p: np.ndarray, feasible: bool = True) -> None:
        self.layout = layout
        self.contacts = layout.contacts
        self.x_p = np.asarray(x_p, dtype=float)[: layout.nx].copy()
        self.feasible = feasible
        self.atoms = [
            _AtomInfo(int(layout.offsets[j]), a.size, layout.atom_contact[j], a.torsion, a.mu)
            for j, a in enumerate(layout.atoms)
        ]
        metric = np.ones(layout.nx)
        for a in self.atoms:
            if a.torsion is not None:
                metric[a.offset + 3] = 1.0 / a.torsion**2
        self._sqrt_metric = np.sqrt(metric)
        self.alpha = np.array([c.alpha for c in self.contacts])
        self.priority = np.array([c.priority for c in self.contacts])
        self.scale = max(float(np.linalg.norm(self._sqrt_metric * self.x_p)),
                         float(np.linalg.norm(layout.w[:3])), 1e-9)
        self.pyramid = layout.cone.type == "pyramid"
        self._rows_cache: dict[tuple[int, float], np.ndarray] = {}
        self.N, self.basis, self.axis_labels, self.axis_notes = self._make_basis()

    # ----- basis ---------------------------------------------------------------------------
    @property
    def k(self) -> int:
        """Dimension of the force space."""
        return int(self.N.shape[1])

    def _make_basis(self) -> tuple[np.ndarray, str, list[str], list[str]]:
        lay = self.layout
        S = self._sqrt_metric
        null = scipy.linalg.null_space(lay.G / S[None, :], rcond=1e-10)  # scaled coords
        k = null.shape[1]
        if k == 0:
            return np.zeros((lay.nx, 0)), "nullspace", [], []
        names = [c.name for c in self.contacts]
        if 2 <= lay.n <= 3 and all(c.type in ("point", "soft_finger") for c in self.contacts):
            cols, labels, notes = [], [], []
            for i in range(lay.n):
                for j in range(i + 1, lay.n):
                    d = self.contacts[j].position - self.contacts[i].position
                    u = d / np.linalg.norm(d)
                    col = np.zeros(lay.nx)
                    ai, aj = self.atoms[i], self.atoms[j]
                    col[ai.offset : ai.offset + 3] = lay.atoms[i].frame.T @ u
                    col[aj.offset : aj.offset + 3] = -(lay.atoms[j].frame.T @ u)
                    cols.append(col)
                    labels.append(f"z[{names[i]}–{names[j]}] [N]")
                    notes.append(f"squeeze between {names[i]} and {names[j]} along the line "
                                 "joining them (positive: pressing together)")
            inter = np.column_stack(cols)
            in_null = np.linalg.norm(lay.G @ inter) <= 1e-9 * max(1.0, np.abs(lay.G).max())
            if in_null and np.linalg.matrix_rank(inter, tol=1e-9) == len(cols) <= k:
                extra = len(cols)
                if k > extra:
                    M = null.T @ (S[:, None] * inter)  # (k, pairs)
                    comp = null @ scipy.linalg.null_space(M.T)
                    inter = np.column_stack([inter, comp / S[:, None]])
                    for q in range(k - extra):
                        labels.append(f"z{extra + q + 1} [N]")
                        notes.append("completion of the interaction axes (orthonormal; "
                                     "torsional moments measured as m / gamma)")
                return inter, "interaction", labels, notes
        N = null / S[:, None]
        N, labels, notes = self._order_by_margins(N)
        return N, "nullspace", labels, notes

    def _order_by_margins(self, N: np.ndarray) -> tuple[np.ndarray, list[str], list[str]]:
        """Rotate an orthonormal basis so its first axes follow the margin gradients."""
        k = N.shape[1]
        self.N = N  # needed by margins()
        h = 1e-6 * self.scale
        base = self.margins(np.zeros(k))
        grads = np.zeros((self.layout.n, k))
        for q in range(k):
            e = np.zeros(k)
            e[q] = h
            grads[:, q] = (self.margins(e) - self.margins(-e)) / (2 * h)
        order = np.argsort(np.where(np.isfinite(base), base, np.inf), kind="stable")
        Q = np.zeros((k, 0))
        owners: list[int] = []
        for i in order:
            g = grads[i].copy()
            if not np.all(np.isfinite(g)):
                continue
            g -= Q @ (Q.T @ g)
            ng = np.linalg.norm(g)
            if ng > 1e-8 * max(1.0, np.linalg.norm(grads[i])) and ng > 0:
                Q = np.column_stack([Q, g / ng])
                owners.append(int(i))
            if Q.shape[1] == k:
                break
        if Q.shape[1] < k:
            rest = scipy.linalg.null_space(Q.T) if Q.shape[1] else np.eye(k)
            Q = np.column_stack([Q, rest])
        names = [c.name for c in self.contacts]
        labels = [f"z{q + 1} [N]" for q in range(k)]
        notes = [f"steepest change of the margin of {names[owners[q]]}" if q < len(owners)
                 else "null-space direction (orthonormal completion)" for q in range(k)]
        return N @ Q, labels, notes

    # ----- maps ----------------------------------------------------------------------------
    def x(self, z: np.ndarray) -> np.ndarray:
        """Local coordinates ``x_p + N z``, shape ``(..., nx)`` for ``z`` of shape ``(..., k)``."""
        return self.x_p + np.asarray(z, dtype=float) @ self.N.T

    def forces(self, z: np.ndarray) -> np.ndarray:
        """World contact forces [N], shape ``(..., n, 3)`` (surfaces: their total)."""
        return np.einsum("icx,...x->...ic", self.layout.force_map, self.x(z))

    def opened_half_angle(self, i: int, s: float) -> float:
        """Half-angle ``alpha_i - p_i s`` [rad] of contact ``i`` at opening level ``s``."""
        return float(self.alpha[i] - self.priority[i] * s)

    @staticmethod
    def _atom_angle(x: np.ndarray, a: _AtomInfo) -> np.ndarray:
        """Force angle ``atan2(sqrt(ft² + (mu m/gamma)²), fn)`` [rad] of one atom."""
        o = a.offset
        ft2 = x[..., o] ** 2 + x[..., o + 1] ** 2
        if a.torsion is not None:
            ft2 = ft2 + (a.mu * x[..., o + 3] / a.torsion) ** 2
        return np.arctan2(np.sqrt(ft2), x[..., o + 2])

    def facet_rows(self, j: int, half: float) -> np.ndarray:
        """Unit rows ``D`` (r, size) of atom ``j``'s pyramid opened to ``half``: ``D x >= 0``."""
        key = (j, half)
        if key not in self._rows_cache:
            a = self.atoms[j]
            mu_s = math.tan(half)
            tors = None if a.torsion is None else a.torsion * mu_s / a.mu
            rows = []
            for r in cone_rows(mu_s, tors, self.layout.cone):
                rows.append(r.D)
                if r.kind == "zero":
                    rows.append(-r.D)
            D = np.vstack(rows)
            self._rows_cache[key] = D / np.linalg.norm(D, axis=1, keepdims=True)
        return self._rows_cache[key]

    def atom_gap(self, x: np.ndarray, j: int, half: float) -> np.ndarray:
        """``<= 0`` where atom ``j`` is in its cone of half-angle ``half``.

        Exact cones: ``theta - half`` [rad]; pyramids: ``max_r (-D_r x) / scale``.
        """
        a = self.atoms[j]
        if not self.pyramid:
            return self._atom_angle(x, a) - half
        D = self.facet_rows(j, half)
        loc = x[..., a.offset : a.offset + a.size]
        return np.max(-(loc @ D.T), axis=-1) / self.scale

    def atom_indices(self, i: int) -> list[int]:
        """Indices of the atoms of contact ``i``."""
        return [j for j, a in enumerate(self.atoms) if a.contact == i]

    def contact_gap(self, i: int, z: np.ndarray, s: float = 0.0, x: np.ndarray | None = None
                    ) -> np.ndarray:
        """Angle gap [rad] of contact ``i`` at level ``s``: ``<= 0`` inside its region.

        The largest over its atoms of ``theta - (alpha_i - p_i s)``; NaN where the opened
        half-angle is outside ``(0, HALF_ANGLE_MAX]``.
        """
        xx = self.x(z) if x is None else x
        half = self.opened_half_angle(i, s)
        if not 0.0 < half <= HALF_ANGLE_MAX:
            return np.full(xx.shape[:-1], np.nan)
        gaps = [self.atom_gap(xx, j, half) for j in self.atom_indices(i)]
        return np.max(gaps, axis=0)

    def margins(self, z: np.ndarray) -> np.ndarray:
        """Margin against slip ``alpha_i - theta_i`` [rad] of every contact, ``(..., n)``.

        Surfaces: the least over their vertex atoms.
        """
        xx = self.x(z)
        out = []
        for i, c in enumerate(self.contacts):
            th = [self._atom_angle(xx, self.atoms[j]) for j in self.atom_indices(i)]
            out.append(c.alpha - np.max(th, axis=0))
        return np.stack(out, axis=-1)

    def smallest_margin(self, z: np.ndarray) -> np.ndarray:
        """The smallest margin over contacts [rad], shape ``(...)``."""
        return np.min(self.margins(z), axis=-1)

    def opening_level(self, z: np.ndarray) -> np.ndarray:
        """``min_i m_i / p_i`` [rad]: the largest level ``s`` at which ``z`` is in every
        opened cone (bounds and linear limits aside)."""
        return np.min(self.margins(z) / self.priority, axis=-1)

    def bound_gaps(self, z: np.ndarray) -> np.ndarray:
        """``fn_min - fn`` and ``fn - fn_max`` [N] of every contact, shape ``(..., 2n)``."""
        fn = self.x(z) @ self.layout.normal_map.T
        lo = np.array([c.fn_min for c in self.contacts])
        hi = np.array([c.fn_max for c in self.contacts])
        return np.concatenate([lo - fn, fn - hi], axis=-1)

    def linear_gaps(self, z: np.ndarray) -> np.ndarray:
        """Violation of the problem's linear force limits, shape ``(..., r)`` (``<= 0`` ok)."""
        lay = self.layout
        xx = self.x(z)
        out = [np.zeros((*xx.shape[:-1], 0))]
        F = lay.force_map.reshape(3 * lay.n, lay.nx)
        for con in lay.problem.constraints:
            val = xx @ (con.C @ F).T
            out.append(np.concatenate([con.lower - val, val - con.upper], axis=-1))
        return np.concatenate(out, axis=-1)

    def admissible(self, z: np.ndarray, s: float = 0.0, rtol: float = 1e-9) -> np.ndarray:
        """Whether each ``z`` is admissible at level ``s`` (cones, bounds, linear limits).

        Tolerances: ``rtol`` [rad] on the force angle (pyramids: ``rtol * scale`` [N] on the
        facet distances), ``rtol * scale`` [N] on the normal-force bounds.

        A contact whose opened half-angle leaves ``(0, HALF_ANGLE_MAX]`` is judged at the
        nearest drawable angle.
        """
        xx = self.x(z)
        ok = np.ones(xx.shape[:-1], dtype=bool)
        for i in range(self.layout.n):
            half = min(max(self.opened_half_angle(i, s), 0.0), HALF_ANGLE_MAX)
            if half <= 0.0 and self.pyramid:
                half = 1e-9
            for j in self.atom_indices(i):
                ok &= self.atom_gap(xx, j, half) <= rtol
        tol = rtol * self.scale
        ok &= np.all(self.bound_gaps(z) <= tol, axis=-1)
        lin = self.linear_gaps(z)
        if lin.shape[-1]:
            ok &= np.all(lin <= tol * max(1.0, float(np.abs(lin).max(initial=1.0))), axis=-1)
        return ok

    def cone_residual(self, i: int, z: np.ndarray, s: float = 0.0) -> np.ndarray:
        """Relative distance of ``z`` from contact ``i``'s (opened) cone surface, ``(...)``.

        ``min`` over its atoms of ``|sqrt(ft² + (mu m/gamma)²) - mu' fn| / scale`` with
        ``mu' = tan(alpha_i - p_i s)``.
        """
        xx = self.x(z)
        mu = math.tan(self.opened_half_angle(i, s))
        res = []
        for j in self.atom_indices(i):
            a = self.atoms[j]
            o = a.offset
            ft2 = xx[..., o] ** 2 + xx[..., o + 1] ** 2
            if a.torsion is not None:
                ft2 = ft2 + (a.mu * xx[..., o + 3] / a.torsion) ** 2
            res.append(np.abs(np.sqrt(ft2) - mu * xx[..., o + 2]) / self.scale)
        return np.min(res, axis=0)

    def plane(self, axes: tuple[int, ...], origin: np.ndarray | None = None) -> Slice:
        """The slice through ``origin`` (default the solution) along basis axes ``axes``."""
        U = np.zeros((self.k, len(axes)))
        for c, q in enumerate(axes):
            U[q, c] = 1.0
        labels = tuple(self.axis_labels[q] for q in axes)
        rest = [self.axis_labels[q].split(" [")[0] for q in range(self.k) if q not in axes]
        centre = "the solution" if self.feasible else "z = 0"
        names = ", ".join(rest) if len(rest) <= 4 else f"the other {len(rest)} coordinates"
        held = f"; {names} held at {centre}" if rest else ""
        title = f"slice ({', '.join(lb.split(' [')[0] for lb in labels)}){held}"
        z0 = np.zeros(self.k) if origin is None else np.asarray(origin, dtype=float)
        return Slice(self, z0, U, title, labels)


def force_space(solution) -> ForceSpace:
    """The force space of a distribution :class:`~forcedist.solution.Solution`.

    A solved problem is centred on its solution (``z = 0``).  An infeasible one is centred
    on the least-norm equilibrium distribution (cones ignored), which shows how the cones
    fail to meet.

    Raises
    ------
    NoForceSpaceError
        No layout in ``solution.info``, or the load is outside the range of ``G``.
    """
    layout = solution.info.get("layout") if isinstance(solution.info, dict) else None
    if not isinstance(layout, Layout):
        raise NoForceSpaceError(f"a {solution.kind!r} solution has no distribution layout")
    x = solution.info.get("x")
    if x is not None:
        return ForceSpace(layout, x, feasible=True)
    S = np.ones(layout.nx)
    for j, a in enumerate(layout.atoms):
        if a.torsion is not None:
            S[layout.offsets[j] + 3] = 1.0 / a.torsion
    y, *_ = np.linalg.lstsq(layout.G / S[None, :], -layout.w, rcond=None)
    x_p = y / S
    if layout.residual(x_p) > 1e-8 * layout.load_scale():
        raise NoForceSpaceError("the load is outside the range of the grasp map: no "
                                "equilibrium distribution exists even without friction cones")
    return ForceSpace(layout, x_p, feasible=False)


@dataclass(frozen=True)
class Boundary:
    """Traced boundary of one contact's region in a slice.

    Attributes
    ----------
    contact
        Contact index.
    level
        Opening level ``s`` [rad].
    half_angle
        ``alpha_i - p_i s`` [rad].
    curves
        Polylines in slice coordinates, each of shape ``(m, d)`` (``d`` = 1 or 2).
    """

    contact: int
    level: float
    half_angle: float
    curves: list[np.ndarray] = field(default_factory=list)


@dataclass(frozen=True)
class Slice:
    """A line or plane ``z = origin + U t`` through the force space.

    Attributes
    ----------
    space
        The force space.
    origin
        ``z`` of ``t = 0``, shape ``(k,)``.
    U
        Directions, shape ``(k, d)``, ``d`` in (1, 2).
    title
        Which slice this is, in words.
    axis_labels
        Label (with unit) of each slice coordinate.
    """

    space: ForceSpace
    origin: np.ndarray
    U: np.ndarray
    title: str
    axis_labels: tuple[str, ...]

    @property
    def dim(self) -> int:
        return int(self.U.shape[1])

    def z(self, t: np.ndarray) -> np.ndarray:
        """``z`` of slice coordinates ``t`` (..., d) [N], shape ``(..., k)``."""
        return self.origin + np.asarray(t, dtype=float) @ self.U.T

    def window(self, radius: float | None = None, pad: float = 0.3) -> np.ndarray:
        """Plot limits ``[[lo, hi], ...]`` (d, 2) [N] around the feasible part of the slice."""
        sp = self.space
        R = 3.0 * sp.scale if radius is None else radius
        if self.dim == 1:
            dirs = np.array([[1.0], [-1.0]])
        else:
            ang = np.linspace(0, 2 * math.pi, 96, endpoint=False)
            dirs = np.column_stack([np.cos(ang), np.sin(ang)])
        reach = ray_reach(sp, self.z(np.zeros(self.dim)), dirs @ self.U.T, R)
        if not np.any(reach > 0):  # nothing admissible here: show the cones about x_p
            reach = np.full(len(dirs), 1.2 * sp.scale)
        pts = np.vstack([np.zeros((1, self.dim)), dirs * reach[:, None]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.maximum(hi - lo, 0.15 * sp.scale)
        mid = 0.5 * (lo + hi)
        half = 0.5 * span * (1 + 2 * pad)
        return np.column_stack([mid - half, mid + half])

    def grid(self, window: np.ndarray, resolution: int = 201) -> tuple[np.ndarray, ...]:
        """Grid axes and points: ``(t1, [t2,] T)`` with ``T`` of shape ``(..., d)``."""
        axes = [np.linspace(w[0], w[1], resolution) for w in window]
        mesh = np.meshgrid(*axes, indexing="xy")
        return (*axes, np.stack(mesh, axis=-1))

    def boundary(self, i: int, s: float, window: np.ndarray, resolution: int = 201) -> Boundary:
        """Contact ``i``'s region boundary at level ``s``, points exactly on the cone."""
        sp = self.space
        half = sp.opened_half_angle(i, s)
        out = Boundary(i, s, half)
        if not 0.0 < half <= HALF_ANGLE_MAX:
            return out
        mu = math.tan(half)
        a0 = sp.x(self.origin)
        C = sp.N @ self.U  # (nx, d)
        atoms = sp.atom_indices(i)
        if self.dim == 1:
            pts = []
            for j in atoms:
                if sp.pyramid:
                    a = sp.atoms[j]
                    D = sp.facet_rows(j, half)
                    v0 = D @ a0[a.offset : a.offset + a.size]
                    v1 = D @ C[a.offset : a.offset + a.size, 0]
                    pts.extend(float(-u / w) for u, w in zip(v0, v1, strict=True) if w != 0)
                else:
                    pts.extend(_line_roots(sp.atoms[j], mu, a0, C[:, 0]))
            pts = [p for p in pts if window[0, 0] <= p <= window[0, 1]]
            if pts:
                T = np.array(sorted(pts))[:, None]
                keep = sp.contact_gap(i, self.z(T), s) <= 1e-9
                if keep.any():
                    out.curves.append(T[keep])
            return out
        t1, t2, T = self.grid(window, resolution)
        gap = sp.contact_gap(i, self.z(T), s)
        lines = contourpy.contour_generator(t1, t2, gap).lines(0.0)
        cell = float(max(t1[1] - t1[0], t2[1] - t2[0]))
        for line in lines:
            P = np.asarray(line, dtype=float)
            if len(P) < 2:
                continue
            for piece in _project(sp, atoms, mu, a0, C, P, 2.0 * cell, i, s, self):
                if len(piece) >= 2:
                    out.curves.append(piece)
        return out

    def bound_lines(self, i: int, window: np.ndarray, resolution: int = 201) -> list[np.ndarray]:
        """Lines ``fn_i = fn_min`` / ``fn_max`` in the slice (exact: ``fn`` is linear)."""
        c = self.space.contacts[i]
        if self.dim != 2:
            return []
        t1, t2, T = self.grid(window, resolution)
        fn = self.space.x(self.z(T)) @ self.space.layout.normal_map[i]
        out = []
        for value in (c.fn_min, c.fn_max):
            if value > 0 and math.isfinite(value):
                out.extend(np.asarray(p) for p in contourpy.contour_generator(t1, t2, fn)
                           .lines(value) if len(p) >= 2)
        return out


def _quad(a: _AtomInfo, mu: float) -> np.ndarray:
    """Diagonal ``Q`` of the opened cone surface ``ft² + (mu_a m/gamma)² - mu² fn² = 0``."""
    q = np.array([1.0, 1.0, -(mu**2)] + ([] if a.torsion is None else
                                         [a.mu**2 / a.torsion**2]))
    return q


def _line_roots(a: _AtomInfo, mu: float, x0: np.ndarray, c: np.ndarray) -> list[float]:
    """Parameters ``r`` where ``x0 + r c`` meets the atom's cone surface (``fn >= 0``)."""
    sl = slice(a.offset, a.offset + a.size)
    q = _quad(a, mu)
    u, d = x0[sl], c[sl]
    A, B, Cc = float(d @ (q * d)), float(2 * u @ (q * d)), float(u @ (q * u))
    roots: list[float] = []
    if abs(A) > 1e-14 * max(1.0, float(d @ d)):
        disc = B * B - 4 * A * Cc
        if disc >= 0:
            sq = math.sqrt(disc)
            qq = -0.5 * (B + math.copysign(sq, B))
            roots = [qq / A] + ([Cc / qq] if qq != 0 else [])
    elif abs(B) > 0:
        roots = [-Cc / B]
    return [r for r in roots if u[2] + r * d[2] >= 0]


def _project(sp: ForceSpace, atoms: list[int], mu: float, a0: np.ndarray, C: np.ndarray,
             P: np.ndarray, max_step: float, i: int, s: float, sl: Slice) -> list[np.ndarray]:
    """Move contour vertices exactly onto the active atom's cone; split where it fails.

    Each vertex moves along the gradient of the active atom's quadratic surface to the
    nearest root on the ``fn >= 0`` nappe, then two Newton steps on the unsquared residual
    ``sqrt(ft² + (mu_a m/gamma)²) - mu fn`` polish it.
    """
    X = a0 + P @ C.T
    gaps = np.stack([sp.atom_gap(X, j, math.atan(mu)) for j in atoms], axis=-1)
    active = np.argmax(gaps, axis=-1)
    good = np.zeros(len(P), dtype=bool)
    Q = P.copy()
    for jj, j in enumerate(atoms if sp.pyramid else []):  # facets: one exact linear step
        idx = np.flatnonzero(active == jj)
        a = sp.atoms[j]
        D = sp.facet_rows(j, math.atan(mu))
        Cl = C[a.offset : a.offset + a.size]
        vals = X[idx, a.offset : a.offset + a.size] @ D.T  # (m, r)
        r = np.argmin(vals, axis=1)
        g = vals[np.arange(idx.size), r]
        grad = D[r] @ Cl  # (m, 2)
        ng2 = np.sum(grad * grad, axis=1)
        ok = ng2 > 0
        step = np.where(ok, g / np.where(ok, ng2, 1.0), 0.0)
        ok &= np.abs(step) * np.sqrt(ng2) <= max_step
        Q[idx] = P[idx] - step[:, None] * grad
        good[idx] = ok
    for jj, j in enumerate([] if sp.pyramid else atoms):
        idx = np.flatnonzero(active == jj)
        if idx.size == 0:
            continue
        a = sp.atoms[j]
        Cl = C[a.offset : a.offset + a.size]  # (size, 2)
        q = _quad(a, mu)
        Xl = X[idx, a.offset : a.offset + a.size]
        grad = 2.0 * (q * Xl) @ Cl
        ng = np.linalg.norm(grad, axis=1)
        ok = ng > 0
        d = grad / np.where(ok, ng, 1.0)[:, None]
        dl = d @ Cl.T
        A = np.sum(dl * q * dl, axis=1)
        B = 2.0 * np.sum(Xl * q * dl, axis=1)
        c0 = np.sum(Xl * q * Xl, axis=1)
        disc = B * B - 4 * A * c0
        quad = np.abs(A) > 1e-14 * np.maximum(1.0, np.sum(dl * dl, axis=1))
        with np.errstate(divide="ignore", invalid="ignore"):
            sq = np.sqrt(np.maximum(disc, 0.0))
            qq = -0.5 * (B + np.where(B >= 0, sq, -sq))
            r1 = np.where(quad, qq / A, -c0 / B)
            r2 = np.where(quad, c0 / qq, np.nan)
        ok &= np.where(quad, disc >= 0, np.abs(B) > 0)
        cand = np.stack([r1, r2], axis=1)
        fn = Xl[:, 2:3] + cand * dl[:, 2:3]
        cand = np.where(np.isfinite(cand) & (fn >= 0), cand, np.inf)
        r = np.take_along_axis(cand, np.argmin(np.abs(cand), axis=1)[:, None], 1)[:, 0]
        ok &= np.abs(r) <= max_step
        r = np.where(ok, r, 0.0)
        T = P[idx] + r[:, None] * d
        for _ in range(2):
            loc = a0[a.offset : a.offset + a.size] + T @ Cl.T
            eff2 = loc[:, 0] ** 2 + loc[:, 1] ** 2
            gq = loc.copy()
            gq[:, 2] = 0.0
            if a.torsion is not None:
                eff2 = eff2 + (a.mu * loc[:, 3] / a.torsion) ** 2
                gq[:, 3] = a.mu**2 * loc[:, 3] / a.torsion**2
            eff = np.sqrt(eff2)
            h = eff - mu * loc[:, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                dh = np.sum(gq * dl, axis=1) / eff - mu * dl[:, 2]
                step = np.where((eff > 0) & (dh != 0), h / dh, 0.0)
            T = T - np.where(np.isfinite(step), step, 0.0)[:, None] * d
        Q[idx] = T
        good[idx] = ok
    if good.any():
        inside = sp.contact_gap(i, sl.z(Q[good]), s) <= 1e-9
        idx = np.flatnonzero(good)
        good[idx[~inside]] = False
    pieces, cur = [], []
    for m in range(len(P)):
        if good[m]:
            cur.append(Q[m])
        elif cur:
            pieces.append(np.array(cur))
            cur = []
    if cur:
        pieces.append(np.array(cur))
    return pieces


def ray_reach(space: ForceSpace, z0: np.ndarray, dirs: np.ndarray, radius: float,
              s: float = 0.0, iterations: int = 48) -> np.ndarray:
    """Largest ``r <= radius`` with ``z0 + r d`` admissible, per unit direction ``d``.

    The admissible set is convex, so along a ray from an admissible ``z0`` it is an
    interval and bisection finds its end.  Returns zeros where ``z0`` is not admissible.

    Parameters
    ----------
    dirs
        Directions in ``z``, shape ``(m, k)``.
    """
    m = dirs.shape[0]
    rtol = 1e-7  # accept a solver's solution that sits on a cone to its tolerance
    if not bool(space.admissible(z0, s, rtol=rtol)):
        return np.zeros(m)
    lo = np.zeros(m)
    hi = np.full(m, float(radius))
    full = space.admissible(z0 + hi[:, None] * dirs, s, rtol=rtol)
    lo[full] = hi[full]
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        ok = space.admissible(z0 + mid[:, None] * dirs, s, rtol=rtol)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return lo


def feasible_volume(space: ForceSpace, s: float = 0.0, directions: int = 500,
                    radius: float | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """Boundary points of the admissible set when ``k = 3`` (clipped to ``radius`` [N]).

    Returns
    -------
    tuple or None
        ``(centre (3,), points (m, 3))`` in ``z`` [N], or ``None`` if the set is empty
        (or thinner than rounding) at level ``s``.
    """
    if space.k != 3:
        raise NoForceSpaceError(f"a solution volume needs k = 3, not k = {space.k}")
    R = 3.0 * space.scale if radius is None else radius
    g = np.arange(directions) + 0.5
    phi = np.arccos(1 - 2 * g / directions)
    th = math.pi * (1 + 5**0.5) * g
    dirs = np.column_stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)])
    z0 = np.zeros(3)
    reach = ray_reach(space, z0, dirs, R, s)
    if not np.any(reach > 0):
        return None
    centre = np.mean(0.5 * reach[:, None] * dirs, axis=0)
    if not bool(space.admissible(centre, s, rtol=1e-7)):
        return None
    reach = ray_reach(space, centre, dirs, R, s)
    return centre, centre + reach[:, None] * dirs


def default_levels(space: ForceSpace, margin_level: float | None = None) -> list[float]:
    """Opening levels ``s`` [rad] worth drawing besides the real cones (``s = 0``).

    Between the real cones and the solution's own level (``s*`` for max_margin, else
    ``min m_i/p_i`` at the solution) when that is positive; otherwise two levels that
    open the cones further (``s < 0``), kept below a half-space.
    """
    ref = margin_level
    if ref is None and space.feasible:
        ref = float(space.opening_level(np.zeros(space.k)))
    if ref is not None and math.isfinite(ref) and ref > 1e-4:
        top = ref
        if np.any(space.alpha - space.priority * top <= 1e-3):  # the cone closes to its axis
            top = 0.9 * ref
        return [top / 3.0, 2.0 * top / 3.0, top]
    room = np.min((HALF_ANGLE_MAX - space.alpha) / space.priority)
    step = float(min(0.1, max(room, 0.0) / 2.0))
    return [-step, -2.0 * step] if step > 1e-4 else []
