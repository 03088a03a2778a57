"""The least common friction coefficient that admits a distribution (objective ``min_friction``).

``mu* = inf {mu >= 0 : F(mu) != {}}`` where ``F(mu)`` is the set of admissible
distributions (equilibrium, bounds, linear limits) with every atom in its cone at the
common coefficient ``mu`` (the contacts' own ``mu`` ignored; a soft finger's ellipse and
a pyramid scale with ``mu``).  The sets grow with ``mu``, so the problem is quasi-convex.

The search keeps a certified bracket ``lo <= mu* <= hi`` (docs/design.md §min_friction):

- ``hi`` is the exact friction ratio :func:`friction_ratio` of a distribution that was
  checked (equilibrium, bounds, ``fn >= 0`` to ``FEAS_TOL`` of the load);
- ``lo`` is the level :func:`certified_level` of an infeasibility certificate: the
  largest ``mu`` at which its every ``g_k`` lies *exactly* in the dual cone, with a
  positive value; the dual cones shrink as ``mu`` grows, so it proves ``F(mu) = {}`` for
  every ``mu <= lo``.

Trial levels come from a Dinkelbach step (the next level is the ratio of the
distribution that maximises the least distance to the cones of the current level) with
bisection as the safeguard.  A level the solver cannot decide proves nothing.  The answer
is the least-norm distribution at ``mu_required`` (``hi`` plus ``MU_SLACK``); when the
least total normal force grows without bound as ``mu`` decreases to the infimum the status
is ``not_attained`` (:func:`_attainment`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from . import _validate as v
from .backends import Backend, RawResult
from .certificate import (
    Certificate,
    certificate_value,
    find_certificate,
    linear_rows,
    verify_certificate,
)
from .cones import _edge_directions, _facet_directions, cone_rows
from .conic import ProgramBuilder
from .layout import Layout
from .objectives import Objective, Outcome, register
from .problem import Body, LinearForceConstraint
from .wrench import atom_wrench_matrix

TOL = 1e-8
"""Default relative bracket width: ``hi - lo <= TOL * max(hi, MU_FLOOR)``."""
MU_FLOOR = 1e-3
"""Below this coefficient the bracket width is absolute (``TOL * MU_FLOOR``)."""
MU_SLACK = 1e-10
"""Relative slack of the final least-norm solve: its cones are at ``hi (1 + MU_SLACK)``."""
MU_CEILING = 1e8
"""Largest finite coefficient tried; a certificate beyond it reports ``infeasible``."""
FEAS_TOL = 1e-8
"""Residual, bound and ``fn >= 0`` tolerance of a bracket distribution, relative to the
load scale [-] (tighter than the gate's 1e-8)."""
ATTAIN_RATIO = 0.1
"""``T(lo + 1e-4 w) / T(lo + 1e-2 w)`` below this: the infimum is not attained
(``T = 1 / (1 + least Σ fn / load)``, ``w = max(lo, MU_FLOOR)``; a blow-up like
``1 / (mu - mu*)`` gives 0.01, an attained infimum ~1)."""
ATTAIN_LEVELS = (1e-2, 1e-4)
"""Where ``T`` is measured above ``lo``, as fractions of ``w``."""
TAU_MIN = 1e-8
"""Least ``tau`` of the homogenised problem accepted as a distribution ``x / tau``."""
MAX_TRIALS = 60
"""Trial levels before the search stops as undecided."""
HANDOFF_TOL = 1e-6
"""A least-norm answer within this violation (relative to the load) goes to the
verification gate, which polishes it or reports it ``inaccurate``."""
WIDE_TOL = 1e-6
"""A search stopped by an undecided level is still ``optimal`` if its certified bracket
is this narrow (relative), with the bracket in the message; else ``inaccurate``."""


class MinFriction(Objective):
    """The least common friction coefficient that admits a distribution (``mu_i`` ignored).

    Option ``tol`` (default ``TOL``) is the relative width of the certified bracket.  The
    forces returned are the least-norm distribution at ``mu_required``; ``Outcome.mu`` is
    the common coefficient the status refers to.
    """

    name = "min_friction"
    options: ClassVar[Mapping[str, Callable[[str, Any], Any]]] = {
        "tol": lambda f, x: v.number(f, x, minimum=0.0, strict=True)
    }

    def run(self, layout: Layout, backend: Backend, options: Mapping[str, Any]) -> Outcome:
        return _Search(layout, backend, float(options.get("tol", TOL))).run()


# ---------------------------------------------------------------------------------------
def friction_ratio(layout: Layout, x: np.ndarray) -> np.ndarray:
    """Per atom, the least ``mu`` whose cone (the layout's cone type) contains ``x_k``.

    ``inf`` where no finite ``mu`` does (``fn <= 0`` with a tangential force, or a
    torsion beyond ``gamma fn``).  Shape ``(len(layout.atoms),)``.
    """
    spec = layout.cone
    out = np.zeros(len(layout.atoms))
    for k, a in enumerate(layout.atoms):
        loc = layout.local(k, x)
        ft, fn = loc[:2], float(loc[2])
        m = abs(float(loc[3])) / a.torsion if a.torsion is not None else 0.0
        if spec.type == "exact":
            num = math.hypot(ft[0], ft[1])
            den = math.sqrt(max(fn * fn - m * m, 0.0)) if fn >= m else -1.0
        else:
            num = max(float(np.max(_facet_directions(spec.facets) @ ft)), 0.0)
            reach = math.cos(math.pi / spec.facets) if spec.approximation == "inner" else 1.0
            if a.torsion is None or spec.approximation == "outer":
                den = reach * fn if fn >= m else -1.0
            else:
                den = reach * (fn - m)
        if num == 0.0:
            out[k] = 0.0 if den >= 0.0 else math.inf
        else:
            out[k] = num / den if den > 0.0 else math.inf
    return out


def _dual_level(g: np.ndarray, torsion: float | None, layout: Layout) -> float:
    """Largest ``mu >= 0`` with ``g`` (local) in the dual cone ``K(mu)*``; ``-inf`` if none."""
    spec = layout.cone
    gn = float(g[2])
    gm = abs(float(g[3])) * torsion if torsion is not None else 0.0
    if spec.type == "exact":
        s = math.hypot(g[0], g[1])
        room = math.sqrt(max(gn * gn - gm * gm, 0.0)) if gn >= gm else -1.0
    else:
        # generators: inner (mu d_j, 1[, 0]) and (0, 0, 1, +-gamma); outer
        # (mu d_j / cos(pi/k), 1[, +-gamma])
        s = max(float(np.max(-_edge_directions(spec.facets) @ g[:2])), 0.0)
        if spec.approximation == "outer":
            room = math.cos(math.pi / spec.facets) * (gn - gm) if gn >= gm else -1.0
        else:
            room = gn if gn >= gm else -1.0
    if room < 0.0:
        # no mu > 0; at mu = 0 the cone is {f_t = 0, m = 0, fn >= 0} (cones.cone_rows)
        return 0.0 if gn >= 0.0 else -math.inf
    return math.inf if s == 0.0 else room / s


def _normal_needed(g: np.ndarray, torsion: float | None, layout: Layout, mu: float) -> float:
    """The least ``g_n`` with ``g``'s other parts in ``K(mu)*`` (inverse of
    :func:`_dual_level`)."""
    spec = layout.cone
    gm = abs(float(g[3])) * torsion if torsion is not None else 0.0
    if spec.type == "exact":
        return math.hypot(mu * math.hypot(g[0], g[1]), gm)
    s = max(float(np.max(-_edge_directions(spec.facets) @ g[:2])), 0.0)
    if spec.approximation == "outer":
        return mu * s / math.cos(math.pi / spec.facets) + gm
    return max(mu * s, gm)


def _dual_vectors(layout: Layout, cert: Certificate) -> list[np.ndarray]:
    """``g_k = G_kᵀ y - (lower - upper) e_n - M_kᵀ (linear_lower - linear_upper)``."""
    M, c_lo, _ = linear_rows(layout)
    lam = cert.linear_lower - cert.linear_upper if len(c_lo) else np.zeros(0)
    out = []
    for k, a in enumerate(layout.atoms):
        ci = layout.atom_contact[k]
        g = atom_wrench_matrix(a, layout.reference_point).T @ cert.y
        g[2] -= cert.lower[ci] - cert.upper[ci]
        if len(lam):
            o = layout.offsets[k]
            g = g - M[:, o : o + a.size].T @ lam
        out.append(g)
    return out


def _value_terms(layout: Layout, cert: Certificate) -> tuple[float, float]:
    """The certificate's value [N] and the sum of its terms' magnitudes (rounding scale)."""
    value = certificate_value(layout, cert.y, cert.lower, cert.upper,
                              cert.linear_lower, cert.linear_upper)
    _, c_lo, c_hi = linear_rows(layout)
    terms = float(np.abs(cert.y) @ np.abs(layout.w))
    for i, c in enumerate(layout.contacts):
        terms += cert.lower[i] * c.fn_min + (cert.upper[i] * c.fn_max if cert.upper[i] else 0.0)
    for lam, bound in ((cert.linear_lower, c_lo), (cert.linear_upper, c_hi)):
        used = lam > 0
        terms += float(lam[used] @ np.abs(bound[used])) if used.any() else 0.0
    return value, terms


def certified_level(layout: Layout, cert: Certificate, mu: float | None = None) -> float:
    """The largest common ``mu`` at which ``cert`` proves ``F(mu)`` empty, or ``-inf``.

    Every ``g_k`` (:func:`_dual_vectors`) must lie exactly (no tolerance) in
    ``K_k(mu)*``, the multipliers be non-negative and the value exceed the rounding level
    of its terms; the level is then the least of the atoms' :func:`_dual_level` (the
    certificate proves every ``mu`` up to it).  With ``mu`` (the level the certificate was
    searched at), a contact's ``fn_min`` multiplier is first lowered and then its ``fn_max``
    multiplier raised by the least amounts that put its atoms' ``g_k`` into ``K(mu)*`` (a
    solver leaves ``g_k ~ 1e-13`` just outside), as long as half the value remains: a
    valid certificate too.
    """
    mults = (cert.lower, cert.upper, cert.linear_lower, cert.linear_upper)
    if any(np.any(~np.isfinite(m)) or np.any(m < 0) for m in mults):
        return -math.inf
    value, terms = _value_terms(layout, cert)
    if not value > 1e-12 * terms:
        return -math.inf
    if mu is not None and math.isfinite(mu):
        gs = _dual_vectors(layout, cert)
        deficit = np.zeros(layout.n)
        for k, a in enumerate(layout.atoms):
            need = _normal_needed(gs[k], a.torsion, layout, mu) - float(gs[k][2])
            deficit[layout.atom_contact[k]] = max(deficit[layout.atom_contact[k]], need)
        # a contact's g_n rises by lowering its fn_min multiplier (cost fn_min each) and
        # then by raising its fn_max multiplier (cost fn_max each)
        cut = np.minimum(np.maximum(deficit, 0.0), cert.lower)
        rest = np.maximum(deficit, 0.0) - cut
        fn_max = np.array([c.fn_max for c in layout.contacts])
        fn_min = np.array([c.fn_min for c in layout.contacts])
        fixable = bool(np.all((rest <= 0.0) | np.isfinite(fn_max)))
        cost = float(cut @ fn_min) + float(rest @ np.where(np.isfinite(fn_max), fn_max, 0.0))
        if fixable and 0.0 < cost < 0.5 * value:
            cert = dataclasses.replace(cert, lower=cert.lower - cut,
                                       upper=cert.upper + np.where(rest > 0.0, rest, 0.0))
            value, terms = _value_terms(layout, cert)
            if not value > 1e-12 * terms:
                return -math.inf
    gs = _dual_vectors(layout, cert)
    levels = [_dual_level(g, a.torsion, layout) for g, a in zip(gs, layout.atoms, strict=True)]
    if mu is not None and math.isfinite(mu) and levels and min(levels) < mu:
        # atoms whose g_k is at rounding level (below ROUNDING_G of the largest) and just
        # outside K(mu)*: their defect eps_k bounds g_k . x_k >= -eps_k |x_k|, so the
        # certificate still excludes every distribution with forces below
        # value / Σ eps_k; accepted when that is at least FORCE_BOUND x the load
        top = max(float(np.linalg.norm(g)) for g in gs)
        eps = 0.0
        for k, a in enumerate(layout.atoms):
            if levels[k] < mu and float(np.linalg.norm(gs[k])) <= ROUNDING_G * top:
                eps += max(_normal_needed(gs[k], a.torsion, layout, mu) - float(gs[k][2]),
                           0.0) + float(np.linalg.norm(gs[k]))
                levels[k] = mu
        load = float(np.linalg.norm(layout.w[:3])) + float(np.max(
            [c.fn_min for c in layout.contacts], initial=0.0))
        if eps > 0.0 and value < eps * FORCE_BOUND * max(load, 1e-300):
            return -math.inf
    return min(levels, default=math.inf)


ROUNDING_G = 1e-9
"""A certificate's ``g_k`` below this fraction of the largest may be taken as zero (its
defect then limits the proof to bounded forces, see ``FORCE_BOUND``)."""
FORCE_BOUND = 1e6
"""Such atoms are accepted when the certificate still excludes every distribution whose
atom forces stay below this multiple of the load."""


# ---------------------------------------------------------------------------------------
@dataclass
class _Scale:
    """Load scale ``F`` [N] and length scale ``L`` [m] of the tolerances."""

    F: float
    L: float

    @classmethod
    def of(cls, layout: Layout) -> _Scale:
        pts = np.array([a.position for a in layout.atoms])
        L = float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1))) if len(pts) else 0.0
        if not L > 0.0:
            L = max(float(np.max(np.linalg.norm(pts - layout.reference_point, axis=1))), 1.0)
        w = layout.w
        F = max(float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:])) / L,
                max((c.fn_min for c in layout.contacts), default=0.0))
        return cls(F if F > 0.0 else 1.0, L)


def _admissible_but_cones(layout: Layout, x: np.ndarray, scale: _Scale, tau: float = 1.0,
                          size: float | None = None) -> bool:
    """``x`` balances ``tau w`` and meets ``tau``-scaled bounds, linear limits and
    ``fn >= 0`` to ``FEAS_TOL`` of ``size`` [N] (default the load scale)."""
    tol = FEAS_TOL * (scale.F if size is None else size)
    r = layout.G @ x[: layout.nx] + tau * layout.w
    if np.linalg.norm(r[:3]) > tol or np.linalg.norm(r[3:]) > tol * scale.L:
        return False
    if not np.all(np.isfinite(x)):
        return False
    fn_atoms = x[layout.offsets + 2]
    if np.any(fn_atoms < -tol):
        return False
    fn = layout.normal_map @ x[: layout.nx]
    for i, c in enumerate(layout.contacts):
        if fn[i] < tau * c.fn_min - tol or fn[i] > tau * c.fn_max + tol:
            return False
    M, lo, hi = linear_rows(layout)
    if len(lo):
        s = M @ x[: layout.nx]
        bound = np.where(np.isfinite(lo), lo, 0.0), np.where(np.isfinite(hi), hi, 0.0)
        ltol = tol * np.maximum(1.0, np.maximum(np.abs(bound[0]), np.abs(bound[1])) / scale.F)
        if np.any(s < tau * lo - ltol) or np.any(s > tau * hi + ltol):
            return False
    return True


def _ratio(layout: Layout, x: np.ndarray, scale: _Scale, size: float | None = None) -> float:
    """The common ``mu`` whose cones hold ``x``; atoms carrying less than ``FEAS_TOL`` of
    ``size`` (default the load scale) are ignored (their cone violation is negligible)."""
    r = friction_ratio(layout, x)
    tiny = FEAS_TOL * (scale.F if size is None else size)
    norms = np.array([np.linalg.norm(layout.local(k, x)) for k in range(len(layout.atoms))])
    r[norms <= tiny] = 0.0
    return float(r.max(initial=0.0))


class _Search:
    """One min_friction solve: programs, bracket and the final answer."""

    def __init__(self, layout: Layout, backend: Backend, tol: float,
                 nested: bool = False) -> None:
        self.nested = nested
        self.layout = layout
        self.backend = backend
        self.tol = tol
        self.scale = _Scale.of(layout)
        self.out = Outcome("optimal", None)
        self.history: list[dict[str, Any]] = []
        self.lo = 0.0
        self.hi = math.inf
        self.x_hi: np.ndarray | None = None
        self.cert_mu = 0.0

    # ----- programs ----------------------------------------------------------------------
    def _solve(self, b: ProgramBuilder, P: np.ndarray | None, q: np.ndarray) -> RawResult:
        raw = self.backend.solve(b.build(P, q))
        self.out.solves += 1
        self.out.solve_time_s += raw.solve_time_s
        return raw

    def _mus(self, mu: float) -> np.ndarray:
        return np.full(self.layout.n, mu)

    def least_norm(self, mu: float, near: np.ndarray | None = None) -> RawResult:
        """Least ``Σ weight ||f||²`` over ``F(mu)``; with ``near`` (a distribution close to
        the answer) solved in ``d = x - near``, so that the solver's tolerances apply to
        ``d`` and not to forces that may be many times the load."""
        lay = self.layout
        b = ProgramBuilder(lay.nx)
        lay.add_admissible(b, mu=self._mus(mu))
        prog = b.build(np.diag(2.0 * lay.weight_diagonal()), np.zeros(lay.nx))
        if near is None:
            raw = self.backend.solve(prog)
        else:
            raw = self.backend.solve(prog.shifted(near))
            if raw.x is not None:
                raw.x = raw.x + near
        self.out.solves += 1
        self.out.solve_time_s += raw.solve_time_s
        return raw

    def margin_trial(self, mu: float) -> RawResult:
        """Dinkelbach subproblem at ``mu``: least ``t >= -1`` with every atom ``k`` in its
        cone at ``mu`` shifted by ``t c_k``, ``fn >= 0``.

        Each cone row gets ``t fn_ref,k`` times its ``fn`` coefficient (point, exact:
        ``(||f_t|| - mu fn) / (mu fn_ref) <= t``), ``fn_ref`` the normal forces of the
        current upper distribution (at least 1e-3 of their largest): the normalisation of
        Crouzeix, Ferland and Schaible's method, whose levels converge superlinearly.
        ``t <= 0``: the distribution lies in the cones at ``mu``.
        """
        lay = self.layout
        nv = lay.nx + 1
        b = ProgramBuilder(nv)
        lay.add_equilibrium(b)  # the only zero rows: their duals are y
        self._add_limits(b)  # the first nonneg rows: their duals are the multipliers
        lay.add_cones(b, mu=self._mus(math.inf))
        ref = self._fn_ref()
        for k, a in enumerate(lay.atoms):
            o = lay.offsets[k]
            for rows in cone_rows(mu, a.torsion, lay.cone):
                D = np.zeros((rows.D.shape[0], nv))
                D[:, o : o + a.size] = rows.D
                D[:, -1] = ref[k] * rows.D[:, 2] if rows.kind != "soc" else 0.0
                if rows.kind == "soc":
                    D[0, -1] = ref[k] * rows.D[0, 2]
                b.add_in_cone(rows.kind, D)
        e = np.zeros((1, nv))
        e[0, -1] = 1.0
        b.add_in_cone("nonneg", e, np.ones(1))
        q = np.zeros(nv)
        q[-1] = 1.0
        return self._solve(b, None, q)

    def _limit_rows(self) -> list[tuple[str, int, np.ndarray, float]]:
        """Bound and linear rows ``D x + d >= 0`` on ``x``: ``(kind, index, D, d)`` with
        kind ``lower``/``upper`` (contact ``index``) or ``linear_lower``/``linear_upper``
        (row ``index`` of :func:`~forcedist.certificate.linear_rows`)."""
        lay = self.layout
        rows: list[tuple[str, int, np.ndarray, float]] = []
        for i, c in enumerate(lay.contacts):
            if c.fn_min > 0.0:
                rows.append(("lower", i, lay.normal_map[i], -c.fn_min))
            if np.isfinite(c.fn_max):
                rows.append(("upper", i, -lay.normal_map[i], c.fn_max))
        M, c_lo, c_hi = linear_rows(lay)
        for j in range(len(c_lo)):
            if np.isfinite(c_lo[j]):
                rows.append(("linear_lower", j, M[j], -c_lo[j]))
            if np.isfinite(c_hi[j]):
                rows.append(("linear_upper", j, -M[j], c_hi[j]))
        return rows

    def _add_limits(self, b: ProgramBuilder) -> None:
        rows = self._limit_rows()
        if rows:
            D = np.zeros((len(rows), b.num_vars))
            D[:, : self.layout.nx] = np.array([r[2] for r in rows])
            b.add_in_cone("nonneg", D, np.array([r[3] for r in rows]))

    def dual_certificate(self, raw: RawResult) -> Certificate | None:
        """The infeasibility certificate in the duals of a margin trial with ``t > 0``
        (``y``: equilibrium duals; multipliers: the limit rows' duals).  Its dual
        objective is ``value - z_t = t``, so ``value > 0``; :func:`certified_level`
        checks it without the solver."""
        if raw.z is None:
            return None
        lay = self.layout
        z = np.asarray(raw.z, dtype=float)
        y = z[:6].copy()
        n_lin = len(linear_rows(lay)[1])
        mult = {"lower": np.zeros(lay.n), "upper": np.zeros(lay.n),
                "linear_lower": np.zeros(n_lin), "linear_upper": np.zeros(n_lin)}
        for r, (kind, idx, _, _) in enumerate(self._limit_rows()):
            mult[kind][idx] = max(z[6 + r], 0.0)
        value = certificate_value(lay, y, mult["lower"], mult["upper"], mult["linear_lower"],
                                  mult["linear_upper"])
        return Certificate(y, mult["lower"], mult["upper"], value, False,
                           linear_lower=mult["linear_lower"], linear_upper=mult["linear_upper"])

    def _fn_ref(self) -> np.ndarray:
        """Per-atom normal forces of the current upper distribution [N] (floored)."""
        n_atoms = len(self.layout.atoms)
        if self.x_hi is None:
            return np.full(n_atoms, self.scale.F / n_atoms)
        fn = np.maximum(self.x_hi[self.layout.offsets + 2], 0.0)
        top = float(fn.max(initial=0.0))
        if not top > 0.0:
            return np.full(n_atoms, self.scale.F / n_atoms)
        return np.maximum(fn, 1e-3 * top)

    def tau_trial(self, mu: float) -> RawResult:
        """Homogenised problem at ``mu``: greatest ``tau`` with ``(x, tau)`` balancing
        ``tau w`` under ``tau``-scaled bounds and ``tau + Σ fn / F = 1``.  ``x / tau`` is a
        distribution, so ``tau = 1 / (1 + least Σ fn / F)``."""
        lay = self.layout
        nv = lay.nx + 1
        F = self.scale.F
        b = ProgramBuilder(nv)
        A = np.zeros((6, nv))
        A[:, : lay.nx] = lay.G
        A[:, -1] = lay.w
        b.add("zero", A, np.zeros(6))
        norm = np.zeros((1, nv))
        norm[0, lay.offsets + 2] = 1.0 / F
        norm[0, -1] = 1.0
        b.add("zero", norm, np.ones(1))
        lay.add_cones(b, mu=self._mus(mu))
        for i, c in enumerate(lay.contacts):
            e = np.zeros(nv)
            e[: lay.nx] = lay.normal_map[i]
            if c.fn_min > 0.0:
                e2 = e.copy()
                e2[-1] = -c.fn_min
                b.add_in_cone("nonneg", e2[None, :])
            if np.isfinite(c.fn_max):
                e2 = -e
                e2[-1] = c.fn_max
                b.add_in_cone("nonneg", e2[None, :])
        M, c_lo, c_hi = linear_rows(lay)
        for bound, sign in ((c_lo, 1.0), (c_hi, -1.0)):
            rows = np.flatnonzero(np.isfinite(bound))
            if len(rows):
                D = np.zeros((len(rows), nv))
                D[:, : lay.nx] = sign * M[rows]
                D[:, -1] = -sign * bound[rows]
                b.add_in_cone("nonneg", D)
        e = np.zeros((1, nv))
        e[0, -1] = 1.0
        b.add_in_cone("nonneg", e)
        q = np.zeros(nv)
        q[-1] = -1.0
        return self._solve(b, None, q)

    # ----- verdicts ----------------------------------------------------------------------
    def _record(self, mu: float, kind: str, verdict: str, level: float | None = None) -> None:
        self.history.append({"mu": float(mu), "program": kind, "verdict": verdict,
                             "level": None if level is None else float(level)})

    def upper(self, x: np.ndarray, mu: float, kind: str) -> bool:
        """Take ``x`` as an upper bracket if it checks; ``True`` if it does."""
        if not _admissible_but_cones(self.layout, x, self.scale):
            self._record(mu, kind, "unchecked")
            return False
        r = _ratio(self.layout, x, self.scale)
        self._record(mu, kind, "feasible", r)
        if r < self.hi:
            self.hi, self.x_hi = r, x[: self.layout.nx].copy()
        return True

    def lower(self, mu: float, cert: Certificate | None = None) -> bool:
        """Take the certificate ``cert`` (default: search one at ``mu``) as a lower bracket
        if it proves a level above ``lo``; ``True`` if it does."""
        kind = "dual"
        if cert is None:
            kind = "certificate"
            cert = find_certificate(self.layout, self.backend, mu=self._mus(mu))
            self.out.solves += 1
        level = -math.inf if cert is None else certified_level(self.layout, cert, mu)
        self._record(mu, kind, "infeasible" if level > -math.inf else "undecided", level)
        if level > self.lo:
            self.lo = min(level, self.hi)
            self.cert_mu = min(level, mu)
            return True
        return False

    def trial(self, mu: float) -> bool | None:
        """Decide level ``mu``: ``True`` feasible (``hi`` updated), ``False`` proven
        empty (``lo`` updated), ``None`` undecided."""
        raw = self.margin_trial(mu)
        if raw.claimed == "optimal" and raw.x is not None:
            t = float(raw.x[-1])
            if t <= 0.0 and self.upper(raw.x, mu, "margin"):
                return True
            if t > 0.0:
                self.upper(raw.x, mu, "margin")  # its ratio still bounds mu* above
                dual = self.dual_certificate(raw)
                if (dual is not None and self.lower(mu, dual)) or self.lower(mu):
                    return False
        # the margin program failed, or its verdict was not confirmed: the homogenised
        # problem is bounded however large the forces at mu are
        tau = self.tau_trial(mu)
        if tau.claimed == "optimal" and tau.x is not None:
            t = float(tau.x[-1])
            size = self.scale.F
            if t > TAU_MIN and _admissible_but_cones(self.layout, tau.x, self.scale, t,
                                                            size):
                x = tau.x[: self.layout.nx] / t
                r = _ratio(self.layout, tau.x, self.scale, size)
                self._record(mu, "tau", "feasible", r)
                if r < self.hi:
                    self.hi, self.x_hi = r, x
                return True
        if self.lower(mu):
            return False
        return None

    # ----- the search --------------------------------------------------------------------
    def width(self) -> float:
        return self.tol * max(self.hi, MU_FLOOR)

    def run(self) -> Outcome:
        out = self.out
        out.values["history"] = self.history
        first = self.least_norm(0.0)
        if first.claimed == "optimal" and first.x is not None and self._at(first.x, 0.0):
            return self._answer(0.0, first.x)
        start = self.least_norm(math.inf)
        if start.claimed == "optimal" and start.x is not None:
            self.upper(start.x, math.inf, "least_norm")
        elif start.claimed == "infeasible":
            return self._infeasible_at_inf()
        mu = self.hi if math.isfinite(self.hi) else 1.0
        while not math.isfinite(self.hi):
            verdict = self.trial(mu)
            if verdict is None:
                return self._undecided(mu)
            if self.lo >= MU_CEILING:
                return self._no_mu()
            mu = max(mu, self.lo) * 10.0
        mode, step = "newton", math.inf
        for _ in range(MAX_TRIALS):
            if self.hi - self.lo <= self.width():
                return self._finish()
            old_lo, old_hi = self.lo, self.hi
            if mode == "newton":
                mu = self.hi  # Dinkelbach: the ratio of the last distribution
                retry = [self.lo + f * (self.hi - self.lo) for f in (0.382, 0.618)]
            elif mode == "close":
                mu = max(self.lo, self.hi - 0.75 * self.width())
                retry = [max(self.lo, self.hi - 0.95 * self.width())]
            else:
                mu = self._midpoint()
                retry = [self.lo + f * (self.hi - self.lo) for f in (0.382, 0.618)]
            verdict = self.trial(mu)
            for mu in retry if verdict is None else ():  # an undecided level: others once
                verdict = self.trial(mu)
                if verdict is not None:
                    break
            if verdict is None:
                return self._stopped(mu)
            gain = old_hi - self.hi
            if mode == "newton":
                if gain <= 0.5 * self.width():
                    mode = "close"  # converged from above: prove the lower end
                elif gain > 0.5 * step:
                    mode = "bisect"  # not superlinear: one safeguard step
                step = gain
            elif mode == "close":
                # a proof ends the search; a distribution below hi resumes the Newton
                # steps only if it halved the bracket
                mode = "newton" if gain > 0.5 * (old_hi - old_lo) else "bisect"
                step = math.inf
            else:
                mode, step = "newton", math.inf
        return self._stopped(mu)

    def _midpoint(self) -> float:
        if self.lo > 0.0 and self.hi > 4.0 * self.lo:
            return math.sqrt(self.lo * self.hi)
        return 0.5 * (self.lo + self.hi)

    def _at(self, x: np.ndarray, mu: float) -> bool:
        """``x`` checks and lies in the cones at ``mu`` (to ``FEAS_TOL`` of the load)."""
        return self._violation(x, mu) <= FEAS_TOL

    def _violation(self, x: np.ndarray, mu: float) -> float:
        """Largest violation of balance, limits, ``fn >= 0`` and the cones at ``mu`` by
        ``x``, relative to the load scale (moments: to load x length)."""
        lay, sc = self.layout, self.scale
        if not np.all(np.isfinite(x[: lay.nx])):
            return math.inf
        r = lay.G @ x[: lay.nx] + lay.w
        worst = max(float(np.linalg.norm(r[:3])), float(np.linalg.norm(r[3:])) / sc.L)
        fn = lay.normal_map @ x[: lay.nx]
        for i, c in enumerate(lay.contacts):
            worst = max(worst, c.fn_min - fn[i], fn[i] - c.fn_max)
        M, lo, up = linear_rows(lay)
        if len(lo):
            v = M @ x[: lay.nx]
            with np.errstate(invalid="ignore"):
                worst = max(worst, float(np.max(np.r_[lo - v, v - up, -np.inf])))
        for k, a in enumerate(lay.atoms):
            loc = lay.local(k, x)
            for rows in cone_rows(mu, a.torsion, lay.cone):
                s = rows.D @ loc
                if rows.kind == "soc":
                    worst = max(worst, float(np.linalg.norm(s[1:]) - s[0]))
                elif rows.kind == "nonneg":
                    worst = max(worst, float(-s.min()))
                else:
                    worst = max(worst, float(np.abs(s).max()))
        return worst / sc.F

    # ----- answers -----------------------------------------------------------------------
    def _finish(self) -> Outcome:
        """The answer at a closed bracket: the least-norm distribution at ``mu_required =
        hi (1 + MU_SLACK)`` (then ``10 MU_SLACK``), unless the infimum is not attained."""
        hi = self.hi
        if not self.nested and self._not_attained():
            return self._approached()
        best: tuple[float, float, np.ndarray] | None = None
        for slack in (MU_SLACK, 10.0 * MU_SLACK):
            mu_f = hi * (1.0 + slack) if hi > 0.0 else 0.0
            for near in (None, self.x_hi):
                raw = self.least_norm(mu_f, near)
                if raw.claimed != "optimal" or raw.x is None:
                    continue
                bad = self._violation(raw.x, mu_f)
                if bad <= FEAS_TOL:
                    return self._answer(mu_f, raw.x)
                if best is None or bad < best[0]:
                    best = (bad, mu_f, raw.x)
            if hi == 0.0:
                break
        # the least-norm solves stayed inaccurate: the bracket's own (checked)
        # distribution is still an answer, though not the least-norm one
        if self.x_hi is not None and self._violation(self.x_hi, hi) <= FEAS_TOL:
            out = self._answer(hi, self.x_hi)
            out.message = (f"the least-norm solve at mu_required stayed inaccurate (violation "
                           f"{best[0] if best else math.inf:.1e} of the load): the forces "
                           "are the bracket's distribution, not the least-norm one")
            out.values["least_norm"] = False
            return out
        if best is not None and best[0] <= HANDOFF_TOL:
            # the verification gate polishes this least-norm answer or reports it inaccurate
            out = self._answer(best[1], best[2])
            out.message = (f"least-norm solve at reduced accuracy (violation {best[0]:.1e} of "
                           "the load) handed to the verification gate")
            return out
        return self._undecided(hi)

    def _not_attained(self) -> bool:
        """The least total normal force tends to infinity as ``mu`` decreases to ``lo``:
        ``T`` (see :meth:`tau_trial`) falls by more than ``1 / ATTAIN_RATIO`` between the
        levels ``lo + ATTAIN_LEVELS w``."""
        w = max(self.lo, MU_FLOOR)
        taus = []
        for frac in ATTAIN_LEVELS:
            raw = self.tau_trial(self.lo + frac * w)
            if raw.claimed != "optimal" or raw.x is None:
                return False
            taus.append(float(raw.x[-1]))
        self.out.values["tau"] = taus
        return taus[0] > 0.0 and taus[1] < ATTAIN_RATIO * taus[0]

    def _stopped(self, mu: float) -> Outcome:
        """A level the solver could not decide stopped the search: an infimum only
        approached, or a wider certified bracket (proofs further below ``hi``): within
        ``WIDE_TOL`` still ``optimal`` (the message states it), else undecided."""
        if not self.nested and self._not_attained():
            return self._approached()
        for k in (2.0, 5.0, 10.0, 30.0, 100.0):
            if self.hi - self.lo <= k * self.width():
                break
            if self.trial(max(self.lo, self.hi - k * self.width())) is False:
                break
        if self.hi - self.lo <= WIDE_TOL * max(self.hi, MU_FLOOR):
            out = self._finish()
            if out.status == "optimal":
                out.message = (f"mu* is proven in [{self.lo:.12g}, {self.hi:.12g}] (wider than "
                               f"tol: the solver could not decide mu={mu:.12g})")
            return out
        return self._undecided(mu)

    def _recession_level(self) -> float | None:
        """``mu_rec``: the least common ``mu`` whose cones hold a squeeze (a direction
        ``d != 0`` with ``G d = 0``, ``fn_max`` contacts idle, linear limits' recession),
        found by the same search on that problem normalised by ``Σ fn = 1`` [N] (a
        compact set: attained).  An infimum only approached is approached along such
        directions, so ``mu_rec <= mu*``; it is the value reported when it lies in the
        bracket (it is computed to full accuracy, unlike the blown-up bracket)."""
        prob = self.layout.problem
        contacts = tuple(dataclasses.replace(c, fn_min=0.0, fn_max=0.0 if math.isfinite(
            c.fn_max) else math.inf) for c in prob.contacts)
        cons = [LinearForceConstraint(c.C, np.where(np.isfinite(c.lower), 0.0, -math.inf),
                                      np.where(np.isfinite(c.upper), 0.0, math.inf))
                for c in prob.constraints]
        normals = np.concatenate([c.normal for c in prob.contacts])[None, :]
        cons.append(LinearForceConstraint(normals, np.ones(1), np.ones(1)))
        body = Body(mass=0.0, com=prob.reference_point)
        rec = prob.replace(contacts=contacts, constraints=tuple(cons), body=body)
        search = _Search(Layout(rec), self.backend, self.tol, nested=True)
        out = search.run()
        self.out.solves += out.solves
        self.out.solve_time_s += out.solve_time_s
        if out.status != "optimal":
            return None
        return search.hi

    def _approached(self) -> Outcome:
        out = self.out
        lo = self.lo
        rec = self._recession_level()
        slack = 10.0 * self.width()
        if rec is not None and self.lo - slack <= rec <= self.hi + slack:
            lo = rec
        out.status = out.claimed = "not_attained"
        out.attained_with = "fn_max"  # type: ignore[attr-defined]
        out.x = None
        out.mu = self._mus(lo)
        out.values["mu_required"] = lo
        out.values["attained_with"] = "fn_max"
        out.values["bracket"] = [float(lo), float(self.hi)]
        out.message = (f"the friction needed tends to {lo:.10g} as the squeeze grows without "
                       "bound; set fn_max to get a finite answer")
        return out

    def _answer(self, mu: float, x: np.ndarray) -> Outcome:
        out = self.out
        out.status = out.claimed = "optimal"
        out.x = x[: self.layout.nx].copy()
        out.mu = self._mus(mu)
        out.values["mu_required"] = float(mu)
        out.values["bracket"] = [float(self.lo), float(min(self.hi, mu))]
        return out

    def _infeasible_at_inf(self) -> Outcome:
        """Even half-space contacts (``fn >= 0``, ``mu = inf``) cannot balance the load."""
        inf = self._mus(math.inf)
        cert = find_certificate(self.layout, self.backend, mu=inf)
        self.out.solves += 1
        level = -math.inf if cert is None else certified_level(self.layout, cert)
        self._record(math.inf, "certificate", "infeasible" if level > -math.inf else "undecided",
                     level)
        at_inf = cert is not None and verify_certificate(self.layout, cert, inf)
        if cert is None or (level < MU_CEILING and not at_inf):
            return self._undecided(math.inf)
        out = self.out
        out.status = out.claimed = "infeasible"
        # the certificate's tangential parts vanish to the solver's accuracy: it proves
        # every mu up to ``level`` exactly, and mu = inf to verify_certificate's tolerance
        out.mu = inf if at_inf else self._mus(level)
        out.values["certified_mu"] = level
        out.message = ("no friction coefficient suffices: normal forces (fn >= 0) cannot "
                       "balance the load")
        return out

    def _no_mu(self) -> Outcome:
        out = self.out
        out.status = out.claimed = "infeasible"
        out.mu = self._mus(self.cert_mu)
        out.message = f"no friction coefficient up to {self.cert_mu:.6g} suffices"
        return out

    def _undecided(self, mu: float) -> Outcome:
        out = self.out
        out.status = out.claimed = "inaccurate"  # no claim: the gate keeps it undecided
        out.x = None
        out.mu = None
        out.message = (f"undecided at mu={mu:.10g}: the solver could not decide this level; "
                       f"mu* is proven in [{self.lo:.10g}, {self.hi:.10g}]")
        out.values["bracket"] = [float(self.lo), float(self.hi)]
        return out


register(MinFriction())
