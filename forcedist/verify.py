"""The verification gate: an independent check of a distribution, and its polish step.

Every distribution a solver returns is checked here against the constraints it was solved
under, from the problem data alone (no solver): equilibrium, friction cones, normal-force
bounds and linear force constraints (docs/design.md §Verification gate, its scales,
thresholds and recovery).

Scales (no floors, so a problem scaled by any factor is judged by the same relative
numbers): ``F`` (:func:`load_scale`) [N], the largest force the problem itself implies,
and ``L`` (:func:`length_scale`) [m], the contact spread about the reference point.

Every amount passes when it is at most ``GATE_RTOL = 1e-8`` of its scale: ``F`` for the
force part of equilibrium and the cones, ``L F`` for the moment part, ``max(F, |bound|)``
for the normal-force bounds and ``max(||C_j|| F, |bound_j|)`` for linear row ``j``.  The
cone amount is the Euclidean distance of an atom's ``(ft1, ft2, fn, m/gamma)`` [N] to its
cone, so a pulling force in a nearly closed cone counts fully.  ``F`` in the thresholds is
never taken below ``ROUNDOFF`` times the largest atom force.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from scipy.optimize import nnls

from .cones import ConeSpec, cone_rows

if TYPE_CHECKING:
    from .layout import Layout

GATE_RTOL = 1e-8
"""Relative threshold of every check of the gate (see the module docstring)."""
ROUNDOFF = 1e-5
"""The gate's ``F`` is at least ``ROUNDOFF x`` the largest atom force [-] (≈ 1e-13 of it
for each residual: a few hundred ulp of a sum of forces)."""
ACTIVE_RTOL = 1e-6
"""Polish: a cone, bound or linear row whose slack is within ``ACTIVE_RTOL F`` is active."""
POLISH_REACH = 1e-6
"""Polish moves a distribution by at most ``POLISH_REACH F`` (metric norm) [-]: it removes
a solver's inaccuracy, never replaces a wrong answer by another admissible one."""


# ----- scales ----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Static:
    """What the gate reads from a layout's contacts and constraints (not from its load).

    Kept on the layout: ``Layout.with_wrench`` copies share it.
    """

    contacts: tuple
    constraints: tuple
    length: float
    implied: float  # largest force implied by fn_min and linear rows excluding 0 [N]
    top: float  # largest finite fn_max [N] (0 if none)
    metric: np.ndarray
    soft: np.ndarray
    rows: tuple[sp.csr_matrix, np.ndarray, np.ndarray]
    row_norms: np.ndarray
    cone: ConeSpec
    kernel: _Kernel


@dataclass(frozen=True)
class _Kernel:
    """The gate's per-layout arrays, so that a check allocates only its own results.

    ``G`` and the bound rows ``M`` dense below ``DENSE_NX`` unknowns (a small dense product
    costs less than a sparse one), the atoms' offsets, friction coefficients and which cone
    test each needs, and the bound rows' fixed scales.
    """

    off: np.ndarray
    mu: np.ndarray
    plain: np.ndarray  # frictionless atoms
    exact: np.ndarray  # exact cones with a finite mu
    general: np.ndarray  # the others (pyramids, mu = inf): by atom
    any_plain: bool
    any_soft_exact: bool
    all_exact_point: bool  # every atom an exact cone of finite mu > 0, no torsion
    torsion_col: np.ndarray  # column of each atom's m (clipped for atoms without)
    G: np.ndarray | sp.csr_matrix
    M: np.ndarray | sp.csr_matrix
    size: np.ndarray  # max(|lo|, |hi|) of each bound row (finite ones)
    unit: np.ndarray  # the bound rows' scales over F: 1 (fn), ||C_j|| (linear)
    cs: tuple[np.ndarray, np.ndarray]  # cos, sin of arctan(mu)


DENSE_NX = 200
"""Below this many unknowns the gate multiplies by dense ``G`` and bound rows."""


def _kernel(layout: Layout, rows: tuple, row_norms: np.ndarray, soft: np.ndarray) -> _Kernel:
    off = np.asarray(layout.offsets, dtype=int)
    mu = layout.atom_mu
    plain = mu <= 0.0
    exact = ~plain & np.isfinite(mu) & (layout.cone.type == "exact")
    M, lo, hi = rows
    with np.errstate(invalid="ignore"):
        size = np.maximum(
            np.where(np.isfinite(lo), np.abs(lo), 0.0), np.where(np.isfinite(hi), np.abs(hi), 0.0)
        )
    dense = layout.nx <= DENSE_NX
    half = np.arctan(mu)
    G: Any = layout.G
    if dense and not isinstance(G, np.ndarray):  # (a sparse G)
        G = G.toarray()
    return _Kernel(
        off,
        mu,
        plain,
        exact,
        np.flatnonzero(~plain & ~exact),
        bool(plain.any()),
        bool((soft & exact).any()),
        bool(exact.all() and not soft.any()),
        np.minimum(off + 3, max(layout.nx - 1, 0)),
        G,
        M.toarray() if dense else M,
        size,
        np.concatenate([np.ones(layout.n), row_norms]),
        (np.cos(half), np.sin(half)),
    )


def _static(layout: Layout) -> _Static:
    st = layout.__dict__.get("_gate_static")
    if (
        st is not None
        and st.contacts is layout.contacts
        and st.constraints is layout.problem.constraints
        and st.cone is layout.cone
    ):
        return st
    soft = layout.__dict__.get("_soft")  # (the layout's own torsion flags, when it has them)
    if soft is None or soft.shape != (len(layout.atoms),):
        soft = np.array([a.torsion is not None for a in layout.atoms], dtype=bool)
    rows = _bound_rows(layout)
    norms = _force_row_norms(layout)
    st = _Static(
        layout.contacts,
        layout.problem.constraints,
        _spread(layout),
        _implied_force(layout),
        _top_bound(layout.normal_bounds[1]),
        _metric(layout),
        soft,
        rows,
        norms,
        layout.cone,
        _kernel(layout, rows, norms, soft),
    )
    layout.__dict__["_gate_static"] = st
    return st


def _top_bound(hi: np.ndarray) -> float:
    """The largest finite ``fn_max > 0`` [N], else 0."""
    fin = hi[np.isfinite(hi) & (hi > 0.0)]
    return float(fin.max()) if fin.size else 0.0


def _spread(layout: Layout) -> float:
    if not layout.atoms:
        return 1.0
    positions = layout.__dict__.get("_positions")  # (the layout's own (na, 3) array)
    if positions is None:
        positions = np.array([a.position for a in layout.atoms])
    pts = positions - layout.reference_point
    spread = float(np.max(np.linalg.norm(pts, axis=1)))
    soft = layout.__dict__.get("_soft")
    if soft is not None and soft.shape == (len(layout.atoms),) and not soft.any():
        gamma = 0.0  # (no torsion, from the layout's own flags)
    else:
        gamma = max((a.torsion for a in layout.atoms if a.torsion is not None), default=0.0)
    spread = max(spread, float(gamma))
    return spread if math.isfinite(spread) and spread > 0.0 else 1.0


def _implied_force(layout: Layout) -> float:
    lo = layout.normal_bounds[0]
    best = float(lo.max()) if lo.size else 0.0
    for con in layout.problem.constraints:
        norms = np.linalg.norm(con.C, axis=1)
        gap = np.maximum(np.maximum(con.lower, 0.0), np.maximum(-con.upper, 0.0))
        use = (norms > 0.0) & np.isfinite(gap) & (gap > 0.0)
        if use.any():
            best = max(best, float(np.max(gap[use] / norms[use])))
    return best


def length_scale(layout: Layout) -> float:
    """Contact spread ``L`` about the reference point [m].

    The largest distance ``||p_k - o||`` over every atom (surface vertices included), or
    the largest soft-finger torsion radius if that is larger.  When every contact sits at
    ``o`` and none has torsion, the contacts cannot produce a moment at all and any length
    serves: 1 m is returned.
    """
    return _static(layout).length


def load_scale(layout: Layout, length: float | None = None) -> float:
    """Load scale ``F`` of a distribution problem [N] (no floor).

    The largest of ``||w_F||``, ``||w_M|| / L``, every contact's ``fn_min`` and, for every
    linear constraint row whose interval ``[lower_j, upper_j]`` excludes 0, the least force
    ``dist(0, [lower_j, upper_j]) / ||C_j||`` it implies.  If all of them are zero (an
    unloaded problem without lower limits, whose distribution may be zero) the largest
    finite ``fn_max`` is used, the only force the problem still names; with none of those
    either, 1 N (the thresholds must be positive, and any value is then as good).
    """
    st = _static(layout)
    w = np.asarray(layout.w, dtype=float)
    L = st.length if length is None else length
    best = max(math.sqrt(float(w[:3] @ w[:3])), math.sqrt(float(w[3:] @ w[3:])) / L, st.implied)
    if math.isfinite(best) and best > 0.0:
        return best
    return st.top if st.top > 0.0 else 1.0


# ----- the check -------------------------------------------------------------------------
@dataclass(frozen=True)
class Admissibility:
    """How well a distribution satisfies the constraints it was solved under.

    Attributes
    ----------
    residual
        Equilibrium residual ``||G x + w||`` [N, N·m mixed].
    cone_violation
        Largest distance of an atom's local force ``(ft1, ft2, fn, m/gamma)`` to its
        friction cone (as solved: exact or pyramid) [N]; 0 inside.
    bound_violation
        Largest excess over ``fn_min <= fn <= fn_max`` [N] and over the linear limits (in
        their own units); 0 inside.
    force_residual
        ``||sum f + w_F||`` [N].
    moment_residual
        ``||sum (p - o) x f + m + w_M||`` [N·m].
    load_scale, length_scale
        ``F`` [N] and ``L`` [m] the thresholds refer to (``F`` after its round-off floor).
    ratios
        Each amount divided by its threshold scale (``force``, ``moment``, ``cone``,
        ``bounds``, ``linear``); the gate passes when every ratio is ``<= GATE_RTOL``.
    """

    residual: float
    cone_violation: float
    bound_violation: float
    force_residual: float = 0.0
    moment_residual: float = 0.0
    load_scale: float = 1.0
    length_scale: float = 1.0
    ratios: dict[str, float] = field(default_factory=dict)

    def ok(self, tol: float) -> bool:
        """True when residual, cone and bound violations are all within ``tol`` (absolute)."""
        return max(self.residual, self.cone_violation, self.bound_violation) <= tol

    @property
    def failed(self) -> list[str]:
        """Names of the checks above ``GATE_RTOL`` (empty when the gate passes)."""
        return [k for k, r in self.ratios.items() if not r <= GATE_RTOL]

    @property
    def passed(self) -> bool:
        """Whether the verification gate passes."""
        return bool(self.ratios) and not self.failed

    @property
    def worst(self) -> float:
        """The largest ratio (``inf`` when some amount is not finite)."""
        vals = [r if math.isfinite(r) else math.inf for r in self.ratios.values()]
        return max(vals, default=math.inf)

    def describe(self) -> str:
        """The failed checks in words, e.g. ``"cone 3.1e-05 > 1e-08"``."""
        return ", ".join(f"{k} {self.ratios[k]:.2g} > {GATE_RTOL:g}" for k in self.failed)

    def to_dict(self) -> dict:
        """The amounts, scales and ``relative`` ratios as a JSON-ready dict."""
        return {
            "residual": self.residual,
            "force_residual": self.force_residual,
            "moment_residual": self.moment_residual,
            "cone_violation": self.cone_violation,
            "bound_violation": self.bound_violation,
            "load_scale": self.load_scale,
            "length_scale": self.length_scale,
            "relative": dict(self.ratios),
        }


def atom_mus(layout: Layout, cone_mu: np.ndarray | None) -> list[float]:
    """Friction coefficient of each atom: its own, or ``cone_mu`` of its contact."""
    if cone_mu is None:
        return [a.mu for a in layout.atoms]
    return [float(cone_mu[layout.atom_contact[k]]) for k in range(len(layout.atoms))]


def _metric(layout: Layout) -> np.ndarray:
    """``S`` with ``S x`` in [N]: torsional moments divided by their radius, shape ``(nx,)``."""
    s = np.ones(layout.nx)
    soft = layout.__dict__.get("_soft")
    if soft is not None and soft.shape == (len(layout.atoms),) and not soft.any():
        return s  # (no torsion: the layout's own flags say so without a pass)
    for k, a in enumerate(layout.atoms):
        if a.torsion is not None:
            s[layout.offsets[k] + 3] = 1.0 / a.torsion
    return s


def _project_atom(v: np.ndarray, mu: float, torsion: float | None, spec: ConeSpec) -> np.ndarray:
    """A point of an atom's cone near its metric coordinates ``v`` [N].

    ``v = (ft1, ft2, fn[, m/gamma])``.  The Euclidean projection, except for the exact
    soft-finger cone (no closed form), whose tangential part ``(ft, m)`` is shrunk radially
    onto it.
    """
    if mu <= 0.0:  # frictionless: fn >= 0 (a soft finger keeps |m|/gamma <= fn)
        out = np.zeros_like(v)
        if torsion is None:
            out[2] = max(v[2], 0.0)
            return out
        m, fn = float(v[3]), float(v[2])  # project (|m|, fn) onto the wedge |m| <= fn
        if abs(m) <= fn:
            out[2], out[3] = fn, m
        elif abs(m) > -fn:
            t = 0.5 * (abs(m) + fn)
            out[2], out[3] = t, math.copysign(t, m)
        return out
    if spec.type == "exact" and math.isfinite(mu):
        fn = float(v[2])
        if torsion is not None:  # elliptic in v: shrink (ft, m) radially onto the cone
            r = math.sqrt(v[0] ** 2 + v[1] ** 2 + (mu * v[3]) ** 2)
            if r <= mu * fn:
                return v.copy()
            out = v * (max(mu * fn, 0.0) / r)
            out[2] = max(fn, 0.0)
            return out
        r = math.hypot(v[0], v[1])
        if r <= mu * fn:
            return v.copy()
        if mu * r <= -fn:
            return np.zeros_like(v)
        sa, ca = math.sin(math.atan(mu)), math.cos(math.atan(mu))
        ell = r * sa + fn * ca
        out = v * (ell * sa / r)
        out[2] = ell * ca
        return out
    D = _metric_rows(mu, torsion, spec)
    if np.all(D @ v >= 0.0):
        return v.copy()
    lam, _ = nnls(-D.T, v)
    return v + D.T @ lam


@functools.lru_cache(maxsize=256)
def _metric_rows(mu: float, torsion: float | None, spec: ConeSpec) -> np.ndarray:
    """Unit rows ``D`` with the cone ``{v : D v >= 0}`` in metric coordinates.

    Pyramids, and the half-space of an unlimited ``mu``.
    """
    rows = []
    for r in cone_rows(mu, torsion, spec):
        D = r.D.copy()
        if r.kind == "zero":
            D = np.vstack([D, -D])
        rows.append(D)
    D = np.vstack(rows)
    if torsion is not None:
        D[:, 3] *= torsion  # rows on (.., m) -> rows on (.., m/gamma)
    D = D / np.linalg.norm(D, axis=1, keepdims=True)
    D.flags.writeable = False  # (cached)
    return D


def _wedge_distance(
    r: np.ndarray, fn: np.ndarray, mu: np.ndarray, cs: tuple | None = None
) -> np.ndarray:
    """Distance of ``(r, fn)`` (``r >= 0``) to the 2-D wedge ``r <= mu fn`` [N].

    ``cs``: ``(cos, sin)`` of ``arctan(mu)`` when the caller keeps them.
    """
    with np.errstate(invalid="ignore", over="ignore"):
        if cs is None:
            a = np.arctan(mu)
            cs = (np.cos(a), np.sin(a))
        boundary = r * cs[0] - fn * cs[1]
        out = np.where(mu * r <= -fn, np.hypot(r, fn), boundary)
    return np.where(r <= mu * fn, 0.0, np.maximum(out, 0.0))


def cone_distances(layout: Layout, x: np.ndarray, cone_mu: np.ndarray | None = None) -> np.ndarray:
    """Distance [N] of every atom's force to its friction cone, shape ``(atoms,)``.

    Euclidean in ``(ft1, ft2, fn, m/gamma)``; for an exact soft-finger cone the largest of
    the distances to its force cone ``||f_t|| <= mu fn``, its torsion cone
    ``|m|/gamma <= fn`` and the combined cone in ``(f_t, mu m/gamma, fn)`` (each zero
    exactly inside the cone; the cone itself has no closed-form projection).
    """
    st = _static(layout)
    return _cone_distances(layout, st, st.metric * np.asarray(x, dtype=float)[: layout.nx], cone_mu)


def _cone_distances(
    layout: Layout, st: _Static, v: np.ndarray, cone_mu: np.ndarray | None
) -> np.ndarray:
    """:func:`cone_distances` of the metric coordinates ``v``."""
    kn = st.kernel
    off = kn.off
    ft = np.hypot(v[off], v[off + 1])
    fn = v[off + 2]
    if cone_mu is None:
        mu, plain, exact, general = kn.mu, kn.plain, kn.exact, kn.general
        if kn.all_exact_point:  # the common case: one wedge distance per atom
            return _wedge_distance(ft, fn, mu, kn.cs)
        any_plain = kn.any_plain
    else:
        mu = np.asarray(atom_mus(layout, cone_mu), dtype=float)
        plain = mu <= 0.0
        exact = ~plain & np.isfinite(mu) & (layout.cone.type == "exact")
        general = np.flatnonzero(~plain & ~exact)
        any_plain = bool(plain.any())
    soft = st.soft
    m = np.where(soft, v[kn.torsion_col], 0.0)
    out = np.zeros(len(layout.atoms))
    if any_plain:  # frictionless: a push along the normal (soft: |m|/gamma <= fn, the
        # limit mu -> 0+ of the ellipse)
        out[plain] = np.hypot(
            ft[plain],
            np.where(
                soft[plain],
                _wedge_distance(np.abs(m[plain]), fn[plain], np.ones(int(plain.sum()))),
                np.minimum(fn[plain], 0.0),
            ),
        )
    if exact.any():
        d = _wedge_distance(ft[exact], fn[exact], mu[exact])
        sf = soft[exact]
        if sf.any():
            mm, ff, uu = m[exact], fn[exact], mu[exact]
            d = np.where(
                sf,
                np.maximum.reduce(
                    [
                        d,
                        _wedge_distance(np.abs(mm), ff, np.ones_like(uu)),
                        _wedge_distance(np.hypot(ft[exact], uu * mm), ff, uu),
                    ]
                ),
                d,
            )
        out[exact] = d
    for k in general:  # pyramids, and the half-space of mu = inf
        a = layout.atoms[k]
        vk = v[off[k] : off[k] + a.size]
        D = _metric_rows(float(mu[k]), a.torsion, layout.cone)
        out[k] = _polyhedral_distance(D, vk)
    return out


def _polyhedral_distance(D: np.ndarray, v: np.ndarray) -> float:
    """Euclidean distance of ``v`` to the cone ``{u : D u >= 0}``.

    ``D`` has unit rows, the normal coordinate third; the distance is the norm of the
    projection onto the polar cone (Moreau), by NNLS.

    A row violated by round-off only (below 1e-14 of ``|v|``) counts as met, and an NNLS
    answer that is not the projection (``v - p`` outside the cone, which a degenerate
    corner can give) is replaced by the distance of the shift along the normal that enters
    the cone, an upper bound.
    """
    gaps = D @ v
    size = float(np.linalg.norm(v))
    if gaps.min(initial=0.0) >= -1e-14 * size:
        return 0.0
    lam, _ = nnls(-D.T, v)
    p = -D.T @ lam
    if float((D @ (v - p)).min()) >= -1e-9 * max(size, 1e-300):
        return float(np.linalg.norm(p))
    up = D[:, 2]
    need = np.where(gaps < 0.0, -gaps, 0.0)
    if np.any((need > 0.0) & (up <= 0.0)):
        return size  # the cone's apex is within |v| of any point
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(need > 0.0, need / up, 0.0)
    return min(float(shift.max()), size)


def _bound_rows(layout: Layout) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """Every bounded row on ``x`` as ``(M, lower, upper)``.

    Contacts' ``fn``, then the linear constraint rows.
    """
    from .layout import linear_rows

    lo, hi = layout.normal_bounds
    if not layout.problem.constraints:  # (the contacts' fn alone: no sparse stacking)
        return layout.normal_matrix, lo, hi  # (read only, as the layout's own)
    M, c_lo, c_hi = linear_rows(layout)
    return (
        sp.vstack([layout.normal_matrix, sp.csr_matrix(M)], format="csr"),
        np.concatenate([lo, c_lo]),
        np.concatenate([hi, c_hi]),
    )


def admissibility(
    layout: Layout,
    x: np.ndarray,
    cone_mu: np.ndarray | None = None,
    torsion_scale: np.ndarray | None = None,
) -> Admissibility:
    """The gate's check of local coordinates ``x`` (length ``>= layout.nx``).

    ``cone_mu`` (per contact) replaces the contacts' own friction coefficients, e.g.
    ``mu_required`` for every contact of a ``min_friction`` answer.  ``torsion_scale``
    (per contact, ``>= 1``): each soft finger's ``m/gamma`` is taken that many times
    larger in the cone test, i.e. torsion radius ``gamma / scale`` (the cones of a
    max_margin level ``s*``: ``mu / mu_s``, docs/design.md §26).
    """
    x = np.asarray(x, dtype=float)[: layout.nx]
    st = _static(layout)
    kn = st.kernel
    L = st.length
    F0 = load_scale(layout, L)
    v = st.metric * x
    atom_norms = np.sqrt(np.add.reduceat(v * v, kn.off)) if v.size else np.zeros(0)
    F = max(F0, ROUNDOFF * float(atom_norms.max(initial=0.0)))
    r = kn.G @ x + layout.w
    fr, mr = math.sqrt(float(r[:3] @ r[:3])), math.sqrt(float(r[3:] @ r[3:]))
    vc = v if torsion_scale is None else _scaled_torsion(layout, v, torsion_scale)
    cone = float(_cone_distances(layout, st, vc, cone_mu).max(initial=0.0))
    _, lo, hi = st.rows
    val = kn.M @ x
    n = layout.n
    excess = np.maximum(np.maximum(lo - val, val - hi), 0.0)
    excess[np.isnan(val)] = np.inf
    bound_abs = float(excess.max(initial=0.0))
    rel = excess / np.maximum(np.maximum(F * kn.unit, kn.size), 1e-300)
    ratios = {
        "force": fr / F,
        "moment": mr / (L * F),
        "cone": cone / F,
        "bounds": float(rel[:n].max(initial=0.0)),
        "linear": float(rel[n:].max(initial=0.0)),
    }
    if not np.isfinite(x).all():
        ratios = {k: math.inf for k in ratios}
    return Admissibility(math.sqrt(float(r @ r)), cone, bound_abs, fr, mr, F, L, ratios)


def _scaled_torsion(layout: Layout, v: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Metric coordinates ``v`` with each soft finger's ``m/gamma`` times ``scale``.

    ``scale`` is per contact; a zero stays zero, so that an infinite scale asks for no torsion.
    """
    out = v.copy()
    for k, a in enumerate(layout.atoms):
        if a.torsion is not None:
            j = int(layout.offsets[k]) + 3
            if out[j] != 0.0:
                out[j] *= float(scale[layout.atom_contact[k]])
    return out


_EPS = float(np.finfo(float).eps)
QUICK_SLACK = 1e-12
"""Relative room :class:`QuickGate` leaves below every residual threshold (some eps of
rounding in the gate's own norms, scales and divisions)."""


SMALL_ATOMS = 24
"""Up to this many atoms :class:`QuickGate` tests the cones on Python floats."""
_PAD = 1.0 + 16.0 * _EPS
"""A ``math.hypot`` norm times this bounds numpy's ``hypot`` of the same numbers."""

CONE_ROUNDING = 16.0 * _EPS
"""Rounding of the gate's wedge distance ``r cos(a) - fn sin(a)`` against ``r - mu fn``,
relative to ``r + mu fn`` (:class:`QuickGate` adds it to an atom's excess)."""


class QuickGate:
    """The gate's sufficient test of one layout's distributions (docs/design.md §30).

    :meth:`passes` is ``True`` only where :func:`admissibility` passes: both residual
    ratios within :data:`GATE_RTOL` of the scales with ``F`` taken as the load scale
    (never above the gate's own ``F``), every atom inside its exact cone or outside it by
    at most the cone threshold (``r - mu fn`` plus the gate's rounding, with ``fn >= 0``:
    an upper bound of the gate's distance) and every bound and linear row met exactly.
    ``False`` means undecided: the caller runs :func:`admissibility`.  The exact-cone
    test is taken on layouts of point atoms (three local coordinates each, no torsion);
    on others it always defers.
    """

    def __init__(self, layout: Layout) -> None:
        st = _static(layout)
        kn = st.kernel
        self.length = st.length
        self.implied = st.implied
        self.G = kn.G
        M, lo, hi = st.rows
        self.points = bool(
            kn.all_exact_point
            and layout.nx == 3 * len(layout.atoms)
            and isinstance(kn.G, np.ndarray)
            and np.all(st.metric == 1.0)
            and np.all(kn.mu > 0.0)
        )
        self.mu = kn.mu
        self.nx = layout.nx
        # a few atoms: the cone test on Python floats (numpy calls cost more)
        self._mus = kn.mu.tolist() if self.points and layout.nx <= 3 * SMALL_ATOMS else None
        # fn >= 0 follows from ||f_t|| <= mu fn: with no lower bound above 0, no upper
        # bound and no linear rows, the bounds hold wherever the cones do
        self.bounds_free = bool(
            self.points and M.shape[0] == layout.n and np.all(lo <= 0.0) and np.all(np.isinf(hi))
        )
        self.M, self.lo, self.hi = kn.M, lo, hi
        # the residual the caller computed and the gate's own ``G x + w`` may differ by
        # rounding: each is within ``g (|w| + |G||x|)`` of the exact one (a dot product of
        # ``nx`` terms plus one sum), the norm of that within ``g (||w|| + ||G||_F ||x||)``
        Gd = kn.G.toarray() if sp.issparse(kn.G) else np.asarray(kn.G)
        self._g = 2.0 * (layout.nx + 2) * _EPS
        self._gf = float(np.sqrt((Gd[:3] ** 2).sum())) if Gd.size else 0.0
        self._gm = float(np.sqrt((Gd[3:] ** 2).sum())) if Gd.size else 0.0

    def passes(
        self,
        x: np.ndarray,
        w: np.ndarray,
        r: np.ndarray | None = None,
        x_list: list[float] | None = None,
    ) -> bool:
        """Whether the gate certainly passes on ``x`` (nx,) under load ``w`` (6,).

        ``r``: ``G x + w`` when the caller has it; ``x_list``: ``x.tolist()`` when the
        caller has it.
        """
        if not self.points:
            return False
        if r is None:
            r = self.G @ x + w
        r0, r1, r2, r3, r4, r5 = r.tolist()
        w0, w1, w2, w3, w4, w5 = w.tolist()
        return self.passes_norms(
            x,
            r0 * r0 + r1 * r1 + r2 * r2,
            r3 * r3 + r4 * r4 + r5 * r5,
            w0 * w0 + w1 * w1 + w2 * w2,
            w3 * w3 + w4 * w4 + w5 * w5,
            None,
            x_list,
        )

    def residual_tolerance(
        self, rf: float, rm: float, wf: float, wm: float, xx: float
    ) -> float | None:
        """The residual half of :meth:`passes_norms`: its cone threshold, or ``None``.

        ``None`` when a residual test fails (or the load scale is zero or not finite);
        else ``GATE_RTOL F (1 - QUICK_SLACK)`` [N], the threshold of the boundary test of
        the cones.  Arguments as for :meth:`passes_norms` (``xx = x @ x``, required).
        """
        L = self.length
        F = max(math.sqrt(wf), math.sqrt(wm) / L, self.implied)
        if not (math.isfinite(F) and F > 0.0):
            return None
        size = math.sqrt(xx) * (1.0 + QUICK_SLACK)
        g = self._g
        tol = GATE_RTOL * F * (1.0 - QUICK_SLACK)
        if not math.sqrt(rf) + 2.0 * g * (math.sqrt(wf) + self._gf * size) <= tol:
            return None
        if not math.sqrt(rm) + 2.0 * g * (math.sqrt(wm) + self._gm * size) <= tol * L:
            return None
        return tol

    def residual_constants(self) -> tuple[float, float, float, float, float]:
        """The constants of :meth:`residual_tolerance`: ``(length, implied, g, gf, gm)``.

        For a compiled copy of that test (:mod:`forcedist.kernels`, docs/design.md §30.8):
        ``length`` [m], ``implied`` [N], the rounding factor ``g`` and the norms of ``G``'s
        force and moment rows.
        """
        return self.length, self.implied, self._g, self._gf, self._gm

    def cone_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Rows ``(μ e_fn, e_t1, e_t2)`` per atom, each ``(atoms, nx)``, or ``None``.

        A product of ``x`` with them gives this gate's ``μ fn``, ``ft1``, ``ft2`` bit for
        bit (one non-zero per row), so that a caller can stack them with other rows and
        test ``hypot(ft1, ft2) <= μ fn`` itself (docs/design.md §30.3).  ``None`` where
        the exact-cone test does not apply (:attr:`points` false).
        """
        if not self.points:
            return None
        na = self.nx // 3
        atoms = np.arange(na)
        rows = []
        for j, scale in ((2, self.mu), (0, 1.0), (1, 1.0)):
            R = np.zeros((na, self.nx))
            R[atoms, 3 * atoms + j] = scale
            rows.append(R)
        return rows[0], rows[1], rows[2]

    def passes_norms(
        self,
        x: np.ndarray,
        rf: float,
        rm: float,
        wf: float,
        wm: float,
        xx: float | None = None,
        x_list: list[float] | None = None,
    ) -> bool:
        """:meth:`passes` from the squared norms of the residual's and the load's parts.

        ``rf, rm``: ``||r_F||², ||r_M||²`` of ``r = G x + w``; ``wf, wm``: ``||w_F||²,
        ||w_M||²``; ``xx``: ``x @ x`` and ``x_list``: ``x.tolist()`` when the caller has
        them.  Rounding-safe: the residual
        tests leave room for the rounding difference between the caller's ``r`` and the
        gate's, and a relative ``QUICK_SLACK`` for the gate's divisions and norms.
        """
        if not self.points or x.shape != (self.nx,):
            return False
        tol = self.residual_tolerance(rf, rm, wf, wm, float(x @ x) if xx is None else xx)
        if tol is None:
            return False
        if self._mus is not None:
            return self._cones_small(x, tol, x_list)
        X = x.reshape(-1, 3)
        r = np.hypot(X[:, 0], X[:, 1])
        mfn = self.mu * X[:, 2]
        if not bool((r <= mfn).all()):
            # atoms on the boundary (a polished optimum) just outside by rounding: the
            # gate's distance is at most r - mu fn plus its own rounding, when fn >= 0
            if not X[:, 2].min() >= 0.0:
                return False
            if not float((r - mfn + CONE_ROUNDING * (r + mfn)).max()) <= tol:
                return False
        if not self.bounds_free:
            val = self.M @ x
            if not bool(((val >= self.lo) & (val <= self.hi)).all()):
                return False
        return True

    def _cones_small(self, x: np.ndarray, tol: float, xl: list[float] | None = None) -> bool:
        """The cone and bound half of :meth:`passes_norms` on Python floats (a few atoms).

        ``math.hypot`` and numpy's may differ by an ulp or two: each tangential norm is
        taken ``1 + 16 eps`` larger, so that a pass here implies the numpy test's (every
        comparison is monotone in that norm).  ``xl``: ``x.tolist()`` when the caller has it.
        """
        if xl is None:
            xl = x.tolist()
        hyp = math.hypot
        mus = self._mus or ()
        for a, b, fn, mu in zip(xl[0::3], xl[1::3], xl[2::3], mus, strict=True):
            if not hyp(a, b) * _PAD <= mu * fn:
                # an atom outside (by rounding, on its boundary): every atom must then have
                # fn >= 0 and an excess within the threshold
                for a, b, fn, mu in zip(xl[0::3], xl[1::3], xl[2::3], mus, strict=True):
                    r = hyp(a, b) * _PAD
                    mfn = mu * fn
                    if not (fn >= 0.0 and r - mfn + CONE_ROUNDING * (r + mfn) <= tol):
                        return False
                break
        if not self.bounds_free:
            val = self.M @ x
            if not bool(((val >= self.lo) & (val <= self.hi)).all()):
                return False
        return True


def quick_gate(layout: Layout) -> QuickGate:
    """The :class:`QuickGate` of ``layout``, kept on it (its ``with_wrench`` copies share it)."""
    st = _static(layout)
    kept = layout.__dict__.get("_quick_gate")
    if kept is not None and kept[0] is st:
        return kept[1]
    gate = QuickGate(layout)
    layout.__dict__["_quick_gate"] = (st, gate)
    return gate


def _force_row_norms(layout: Layout) -> np.ndarray:
    """``||C_j||`` of every linear constraint row (on the stacked world forces)."""
    cons = layout.problem.constraints
    if not cons:
        return np.zeros(0)
    return np.concatenate([np.linalg.norm(c.C, axis=1) for c in cons])


# ----- polish ----------------------------------------------------------------------------
def polish(
    layout: Layout, x: np.ndarray, cone_mu: np.ndarray | None = None, iterations: int = 4
) -> np.ndarray:
    """Remove a solver's residual errors from ``x`` while keeping its active set.

    Each round projects every atom onto its cone, then makes the least change (in
    ``(ft, fn, m/gamma)`` [N]) that restores equilibrium and holds the active constraints:
    atoms at the apex stay zero, atoms on their cone's boundary move in its tangent space
    (exact cones) or along their active facets (pyramids), bounds and linear rows at their
    limit (or beyond it) are moved onto it; the other atoms move freely.  Returns the
    first round's answer that passes :func:`admissibility`, else the last one; ``x`` itself
    (unchanged) when that moves it by more than ``POLISH_REACH F``.
    """
    x0 = np.array(x[: layout.nx], dtype=float)
    if not np.isfinite(x0).all():
        return x0
    s = _static(layout).metric
    out = _polish(layout, x0, cone_mu, iterations, s)
    reach = POLISH_REACH * load_scale(layout)
    return out if float(np.linalg.norm(s * (out - x0))) <= reach else x0


def _polish(
    layout: Layout, x: np.ndarray, cone_mu: np.ndarray | None, iterations: int, s: np.ndarray
) -> np.ndarray:
    mus = atom_mus(layout, cone_mu)
    F = load_scale(layout)
    L = length_scale(layout)
    M, lo, hi = _static(layout).rows
    for _ in range(iterations):
        v = s * x
        act = ACTIVE_RTOL * max(F, ROUNDOFF * float(np.abs(v).max(initial=0.0)))
        br: list[np.ndarray] = []  # sparse directions: (row in x, column, value)
        bc: list[np.ndarray] = []
        bv: list[np.ndarray] = []
        ncol = 0
        for k, a in enumerate(layout.atoms):
            o = layout.offsets[k]
            sl = slice(o, o + a.size)
            v[sl] = _project_atom(v[sl], mus[k], a.torsion, layout.cone)
            basis = _atom_directions(v[sl], mus[k], a.torsion, layout.cone, act)
            if basis.shape[1]:
                ii, jj = np.meshgrid(np.arange(a.size), np.arange(basis.shape[1]), indexing="ij")
                br.append((o + ii).ravel())
                bc.append((ncol + jj).ravel())
                bv.append(basis.ravel())
                ncol += basis.shape[1]
        x = v / s
        if not ncol:
            break
        R = np.concatenate(br)
        # directions in x, unit in the metric
        B = sp.csr_matrix(
            (np.concatenate(bv) / s[R], (R, np.concatenate(bc))), shape=(layout.nx, ncol)
        )
        r = layout.G @ x + layout.w
        val = M @ x
        target = np.clip(val, lo, hi)
        hold = (np.abs(val - lo) <= act) | (np.abs(val - hi) <= act) | (val != target)
        dense = np.vstack([layout.G[:3], layout.G[3:] / L, M[np.flatnonzero(hold)].toarray()])
        rows = np.asarray((B.T @ dense.T).T)
        rhs = np.concatenate([-r[:3], -r[3:] / L, target[hold] - val[hold]])
        z, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
        x = x + B @ z
        if admissibility(layout, x, cone_mu).passed:
            return x
    return x


def _atom_directions(
    v: np.ndarray, mu: float, torsion: float | None, spec: ConeSpec, act: float
) -> np.ndarray:
    """Directions in which a projected atom ``v`` may move, staying in its cone to first order.

    Orthonormal columns, in metric coordinates.
    """
    size = v.shape[0]
    if float(np.linalg.norm(v)) <= act:
        return np.zeros((size, 0))  # at the apex: held at zero
    if mu <= 0.0:
        e = np.zeros((size, 1))
        e[2, 0] = 1.0
        return e
    if spec.type == "exact" and math.isfinite(mu):
        t2 = v[0] ** 2 + v[1] ** 2 + (0.0 if torsion is None else (mu * v[3]) ** 2)
        r = math.sqrt(t2)
        slack = (mu * v[2] - r) / math.hypot(1.0, mu)
        if slack > act:
            return np.eye(size)
        grad = np.zeros(size)  # of ||t|| - mu fn
        grad[0], grad[1], grad[2] = v[0] / r, v[1] / r, -mu
        if torsion is not None:
            grad[3] = mu * mu * v[3] / r
        active = grad[None, :]
    else:
        D = _metric_rows(mu, torsion, spec)
        active = D[D @ v <= act]
        if not len(active):
            return np.eye(size)
    _, sv, Vt = np.linalg.svd(active)
    rank = int(np.sum(sv > 1e-9 * sv.max())) if sv.size else 0
    return Vt[rank:].T
