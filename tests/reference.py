"""Independent reference formulations and checkers for distribution problems.

Nothing here uses the library's Layout, ProgramBuilder, cone rows, certificate or
verification code: the contacts are read through their public attributes (position,
vertices, normal, tangent, mu, torsion, bounds, weight, priority) and every program is
stated again with cvxpy directly in world coordinates, solved in units of the load scale
``F`` and the length scale ``L`` (so the reference itself is scale free).

Scales (README "Conventions"; issue #11 "Must show")
----------------------------------------------------
- ``L`` [m]: the contact spread, the largest distance of a contact point (surface vertices
  included) from the reference point ``o``, or the largest torsion radius (1 m if zero).
- ``F`` [N]: the load scale, ``max(||w_force||, ||w_moment|| / L, max_i fn_min_i)`` and the
  least force ``dist(0, [lo_j, hi_j]) / ||C_j||`` of a linear row that excludes zero; for an
  unloaded problem the largest finite ``fn_max`` (else 1 N).  No floor otherwise.

Checks of an ``optimal`` answer (:func:`check_distribution`): force residual
``<= 1e-8 F``, moment residual ``<= 1e-8 L F``, every atom's cone (as solved: exact or
pyramid, the contacts' own ``mu`` or a common ``mu_required``) violated by at most
``1e-8 F`` measured as a distance to the cone (``cos a ||f_t|| - sin a fn`` for an exact
cone, the facet-plane distance for a pyramid), normal-force bounds by at most ``1e-8 F``
and linear rows by at most ``1e-8 ||C_row|| F``.

Certificates (:func:`check_certificate`): with ``g_k = G_k^T y - (lower_i - upper_i) e_n -
C_k^T (lin_lower - lin_upper)`` in world coordinates, every ``g_k`` lies in the dual cone
to ``1e-8 s_y`` (``s_y = ||y_f|| + ||y_tau|| L + multipliers``) and the value ``y·w + Σ lower
fn_min - Σ upper fn_max + Σ lin_lower lo - Σ lin_upper hi`` exceeds ``1e-8 s_y F``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np

CHECK_TOL = 1e-8
"""Relative tolerance of the gate checks (issue #11, Build 1)."""

SOLVER_OPTS = dict(
    solver="CLARABEL",
    tol_gap_abs=1e-11,
    tol_gap_rel=1e-11,
    tol_feas=1e-11,
    max_iter=400,
)


# ----- geometry --------------------------------------------------------------------------
def frame(normal: np.ndarray, tangent: np.ndarray | None) -> np.ndarray:
    """(t1, t2, n) as columns, README convention (written again here)."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    if tangent is None:
        ex = np.array([1.0, 0.0, 0.0])
        guess = ex if np.linalg.norm(np.cross(ex, n)) > 1e-6 else np.array([0.0, 1.0, 0.0])
    else:
        guess = np.asarray(tangent, float)
    t1 = guess - (guess @ n) * n
    t1 /= np.linalg.norm(t1)
    return np.column_stack([t1, np.cross(n, t1), n])


@dataclass
class RefAtom:
    contact: int
    p: np.ndarray
    R: np.ndarray
    mu: float
    gamma: float | None
    n_atoms: int  # atoms of its contact

    @property
    def n(self) -> np.ndarray:
        return self.R[:, 2]


@dataclass
class Geometry:
    """The problem read through public attributes only."""

    problem: object
    atoms: list[RefAtom] = field(default_factory=list)
    o: np.ndarray = field(default_factory=lambda: np.zeros(3))
    w: np.ndarray = field(default_factory=lambda: np.zeros(6))
    F: float = 1.0
    L: float = 1.0
    cone_type: str = "exact"
    facets: int = 4
    approximation: str = "inner"

    @classmethod
    def of(cls, problem) -> Geometry:
        g = cls(problem)
        body = problem.body
        g.o = np.asarray(body.com if body.point is None else body.point, float)
        force = body.mass * np.asarray(body.gravity, float)
        g.w = np.concatenate([force, np.cross(np.asarray(body.com, float) - g.o, force)])
        g.w = g.w + np.asarray(body.wrench, float)
        for i, c in enumerate(problem.contacts):
            R = frame(c.normal, c.tangent)
            pts = np.asarray(c.vertices, float) if c.type == "surface" else [c.position]
            for p in pts:
                g.atoms.append(
                    RefAtom(
                        i,
                        np.asarray(p, float),
                        R,
                        float(c.mu),
                        float(c.torsion) if c.type == "soft_finger" else None,
                        len(pts),
                    )
                )
        P = np.array([a.p for a in g.atoms]) - g.o
        spread = max(
            float(np.linalg.norm(P, axis=1).max()),
            max((a.gamma for a in g.atoms if a.gamma is not None), default=0.0),
        )
        g.L = spread if spread > 0 else 1.0
        F = max(
            float(np.linalg.norm(g.w[:3])),
            float(np.linalg.norm(g.w[3:])) / g.L,
            max((c.fn_min for c in problem.contacts), default=0.0),
        )
        for con in problem.constraints:  # rows whose interval excludes 0 imply a force
            norms = np.linalg.norm(con.C, axis=1)
            gap = np.maximum(np.maximum(con.lower, 0.0), np.maximum(-con.upper, 0.0))
            use = (norms > 0) & (gap > 0)
            if use.any():
                F = max(F, float(np.max(gap[use] / norms[use])))
        if F <= 0:  # unloaded: the only force the problem names
            F = max([c.fn_max for c in problem.contacts if math.isfinite(c.fn_max)] or [1.0])
        g.F = F
        g.cone_type = problem.cone.type
        g.facets = problem.cone.facets
        g.approximation = problem.cone.approximation
        return g

    @property
    def contacts(self):
        return self.problem.contacts

    def offsets(self) -> list[int]:
        out, k = [], 0
        for a in self.atoms:
            out.append(k)
            k += 3 if a.gamma is None else 4
        return out

    def facet_dirs(self) -> np.ndarray:
        k = self.facets
        phi = 2 * math.pi * (np.arange(k) + 0.5) / k
        return np.column_stack([np.cos(phi), np.sin(phi)])

    def reach(self) -> float:
        return math.cos(math.pi / self.facets) if self.approximation == "inner" else 1.0


# ----- answers ---------------------------------------------------------------------------
def atom_answer(geo: Geometry, sol) -> tuple[np.ndarray, np.ndarray] | None:
    """World force (m, 3) [N] and torsional moment (m,) [N·m] of every atom of a solution.

    Read from the solution's local coordinates ``x`` with this module's own frames
    and offsets; ``None`` when the solution carries none.
    """
    x = getattr(sol, "x", None)
    if x is None:
        return None
    x = np.asarray(x, float)
    f = np.zeros((len(geo.atoms), 3))
    m = np.zeros(len(geo.atoms))
    for k, (a, o) in enumerate(zip(geo.atoms, geo.offsets(), strict=True)):
        f[k] = a.R @ x[o : o + 3]
        if a.gamma is not None:
            m[k] = x[o + 3]
    return f, m


@dataclass
class Violations:
    """Relative violations (already divided by their scale); ``ok`` if all <= 1e-8."""

    force: float = 0.0
    moment: float = 0.0
    cone: float = 0.0
    bound: float = 0.0
    linear: float = 0.0
    aggregate: float = 0.0  # reported aggregate forces/moments vs the atom forces
    finite: bool = True

    def worst(self) -> float:
        if not self.finite:
            return math.inf
        return max(self.force, self.moment, self.cone, self.bound, self.linear, self.aggregate)

    def ok(self, tol: float = CHECK_TOL) -> bool:
        return self.worst() <= tol

    def describe(self) -> str:
        return (
            f"force {self.force:.2e} moment {self.moment:.2e} cone {self.cone:.2e} "
            f"bound {self.bound:.2e} linear {self.linear:.2e} agg {self.aggregate:.2e}"
        )


def cone_distance(
    geo: Geometry, a: RefAtom, f: np.ndarray, m: float, mu: float, q: float | None = None
) -> float:
    """Signed distance-like violation [N] of one atom force (<= 0 inside).

    ``q`` is the torsion coefficient of the opened soft-finger cone (see :func:`_q`);
    default: the cone of friction ``mu`` with torsion radius gamma.
    """
    n = a.n
    fn = float(f @ n)
    ft_vec = f - fn * n
    if a.gamma is not None:
        tau = m / a.gamma
        qq = math.sin(math.atan(mu)) if q is None else q
    if mu <= 0.0:
        # the limit mu -> 0+: f_t = 0; a soft finger keeps |m|/gamma <= fn (its torsion
        # radius does not scale with mu) unless q closes the torsion too (max_margin's
        # cone opened to angle 0 has radius gamma mu_s / mu = 0)
        worst = max(float(np.linalg.norm(ft_vec)), -fn)
        if a.gamma is not None:
            worst = max(worst, abs(tau) - fn if q is None else abs(tau))
        return worst
    sa, ca = math.sin(math.atan(mu)), math.cos(math.atan(mu))
    if math.isinf(mu):
        sa, ca = 1.0, 0.0
    if geo.cone_type == "exact":
        if a.gamma is None:
            return ca * float(np.linalg.norm(ft_vec)) - sa * fn
        return math.hypot(ca * float(np.linalg.norm(ft_vec)), qq * tau) - sa * fn
    # pyramid, rows normalised to unit length in (f_t, fn[, tau])
    t = np.array([ft_vec @ a.R[:, 0], ft_vec @ a.R[:, 1]])
    r = geo.reach()
    c = geo.facet_dirs()
    proj = c @ t
    worst = -math.inf
    if a.gamma is None or geo.approximation == "outer":
        rows = (ca * proj - sa * r * fn) / math.hypot(ca, sa * r)
        worst = float(rows.max())
        if a.gamma is not None:  # |m| <= gamma_s fn  ->  q |tau| <= sa fn
            worst = max(worst, (qq * abs(tau) - sa * fn) / math.hypot(qq, sa))
        return max(worst, -fn)
    rows = (ca * proj + r * qq * abs(tau) - sa * r * fn) / math.sqrt(
        ca**2 + (r * qq) ** 2 + (sa * r) ** 2
    )
    return max(float(rows.max()), -fn)


def check_distribution(
    geo: Geometry, sol, mu_common: float | None = None, level: float | None = None
) -> Violations:
    """Equilibrium, cones, bounds and linear rows of an answer, relative (see module doc).

    ``mu_common``: check every atom in the cone of this friction coefficient
    (min_friction's ``mu_required``) instead of its own.  ``level``: max_margin's ``s*``;
    then every atom must also lie in its cone opened to ``alpha - p s*`` to 1e-8 rad.
    """
    v = Violations()
    ans = atom_answer(geo, sol)
    F, L = geo.F, geo.L
    forces = np.asarray(sol.forces, float)
    moments = np.asarray(sol.moments, float)
    if ans is None:
        v.finite = False
        return v
    f, m = ans
    if not (
        np.all(np.isfinite(f))
        and np.all(np.isfinite(m))
        and np.all(np.isfinite(forces))
        and np.all(np.isfinite(moments))
    ):
        v.finite = False
        return v
    # equilibrium from the atom forces
    fsum = f.sum(axis=0) + geo.w[:3]
    msum = geo.w[3:].copy()
    for k, a in enumerate(geo.atoms):
        msum += np.cross(a.p - geo.o, f[k])
        if a.gamma is not None:
            msum += m[k] * a.n
    v.force = float(np.linalg.norm(fsum)) / F
    v.moment = float(np.linalg.norm(msum)) / (L * F)
    # aggregates reported vs atoms
    n = len(geo.contacts)
    agg_f = np.zeros((n, 3))
    agg_m = np.zeros((n, 3))
    for k, a in enumerate(geo.atoms):
        agg_f[a.contact] += f[k]
        c = geo.contacts[a.contact]
        agg_m[a.contact] += np.cross(a.p - np.asarray(c.position, float), f[k])
        if a.gamma is not None:
            agg_m[a.contact] += m[k] * a.n
    v.aggregate = max(
        float(np.abs(agg_f - forces).max()) / F, float(np.abs(agg_m - moments).max()) / (L * F)
    )
    # cones
    worst = -math.inf
    for k, a in enumerate(geo.atoms):
        c = geo.contacts[a.contact]
        mu = a.mu if mu_common is None else mu_common
        q = None
        if mu_common is None and a.gamma is not None and mu > 0:
            q = math.sin(math.atan(mu))
        worst = max(worst, cone_distance(geo, a, f[k], m[k], mu, q))
        if level is not None:
            beta = min(max(math.atan(a.mu) - c.priority * level + 1e-8, 0.0), math.pi / 2)
            mu_s = math.tan(beta)
            qs = math.cos(beta) * a.mu if a.gamma is not None else None
            worst = max(worst, cone_distance(geo, a, f[k], m[k], mu_s, qs))
    v.cone = max(worst, 0.0) / F
    # bounds on each contact's total normal force
    for i, c in enumerate(geo.contacts):
        fn = sum(float(f[k] @ a.n) for k, a in enumerate(geo.atoms) if a.contact == i)
        v.bound = max(v.bound, (c.fn_min - fn) / F)
        if math.isfinite(c.fn_max):
            v.bound = max(v.bound, (fn - c.fn_max) / F)
    # linear rows
    Fvec = agg_f.ravel()
    for con in geo.problem.constraints:
        vals = con.C @ Fvec
        scale = np.linalg.norm(con.C, axis=1) * F
        scale = np.where(scale > 0, scale, 1.0)
        lo = np.where(np.isfinite(con.lower), (con.lower - vals) / scale, 0.0)
        hi = np.where(np.isfinite(con.upper), (vals - con.upper) / scale, 0.0)
        v.linear = max(v.linear, float(np.max(lo, initial=0.0)), float(np.max(hi, initial=0.0)))
    return v


# ----- certificates ----------------------------------------------------------------------
def dual_violation(geo: Geometry, a: RefAtom, g: np.ndarray, gm: float, mu: float) -> float:
    """How far ``g`` (world, on the atom force) and ``gm`` (on m) are outside K* (<= 0 in)."""
    n = a.n
    gn = float(g @ n)
    gt = g - gn * n
    if math.isinf(mu):
        out = max(float(np.linalg.norm(gt)), -gn)
        if a.gamma is not None:
            out = max(out, a.gamma * abs(gm) - gn)
        return out
    if mu <= 0.0:
        # K = {f_t = 0, fn >= 0, m = 0 (soft)}: K* = {gn >= 0}
        return -gn
    if geo.cone_type == "exact":
        if a.gamma is None:
            return mu * float(np.linalg.norm(gt)) - gn
        return math.sqrt((mu * float(np.linalg.norm(gt))) ** 2 + (a.gamma * gm) ** 2) - gn
    # pyramid generators (edges) in local coordinates, as the README / cones docs state
    k = geo.facets
    th = 2 * math.pi * np.arange(k) / k
    mu_e = mu if geo.approximation == "inner" else mu / math.cos(math.pi / k)
    edges = np.column_stack([mu_e * np.cos(th), mu_e * np.sin(th), np.ones(k)])
    gl = np.array([gt @ a.R[:, 0], gt @ a.R[:, 1], gn])
    if a.gamma is None:
        rays = np.column_stack([edges, np.zeros(k)])
    elif geo.approximation == "inner":
        rays = np.vstack(
            [np.column_stack([edges, np.zeros(k)]), [[0, 0, 1, a.gamma], [0, 0, 1, -a.gamma]]]
        )
    else:
        rays = np.vstack(
            [
                np.column_stack([edges, np.full(k, a.gamma)]),
                np.column_stack([edges, np.full(k, -a.gamma)]),
            ]
        )
    rays = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    return float(-(rays @ np.r_[gl, gm]).min())


@dataclass
class CertificateCheck:
    ok: bool
    dual: float  # worst dual-cone violation / s_y
    value: float  # value / (s_y F)
    reason: str = ""


def check_certificate(geo: Geometry, cert, mu_common: float | None = None) -> CertificateCheck:
    """Verify an infeasibility certificate from its definition (see the module doc)."""
    if cert is None:
        return CertificateCheck(False, math.inf, -math.inf, "no certificate")
    y = np.asarray(cert.y, float)
    n = len(geo.contacts)
    lower = np.asarray(cert.lower, float).reshape(-1)
    upper = np.asarray(cert.upper, float).reshape(-1)
    lin_lo = np.asarray(getattr(cert, "linear_lower", np.zeros(0)), float).reshape(-1)
    lin_hi = np.asarray(getattr(cert, "linear_upper", np.zeros(0)), float).reshape(-1)
    if y.shape != (6,) or lower.shape != (n,) or upper.shape != (n,):
        return CertificateCheck(False, math.inf, -math.inf, "shapes")
    vals = [y, lower, upper, lin_lo, lin_hi]
    if not all(np.all(np.isfinite(x)) for x in vals):
        return CertificateCheck(False, math.inf, -math.inf, "non-finite")
    if np.any(lower < 0) or np.any(upper < 0) or np.any(lin_lo < 0) or np.any(lin_hi < 0):
        return CertificateCheck(False, math.inf, -math.inf, "negative multiplier")
    cons = geo.problem.constraints
    C = np.vstack([c.C for c in cons]) if cons else np.zeros((0, 3 * n))
    lo = np.concatenate([c.lower for c in cons]) if cons else np.zeros(0)
    hi = np.concatenate([c.upper for c in cons]) if cons else np.zeros(0)
    if len(lo):
        if lin_lo.shape != lo.shape or lin_hi.shape != hi.shape:
            return CertificateCheck(False, math.inf, -math.inf, "linear multiplier shapes")
    else:
        lin_lo = lin_hi = np.zeros(0)
    lam = lin_lo - lin_hi
    s_y = (
        float(np.linalg.norm(y[:3]))
        + float(np.linalg.norm(y[3:])) * geo.L
        + float(np.abs(lower).max(initial=0.0))
        + float(np.abs(upper).max(initial=0.0))
        + (
            float(np.abs(lam).max(initial=0.0)) * float(np.abs(C).max(initial=0.0))
            if len(lam)
            else 0.0
        )
    )
    if s_y <= 0:
        return CertificateCheck(False, math.inf, -math.inf, "zero certificate")
    worst = -math.inf
    for a in geo.atoms:
        i = a.contact
        g = y[:3] + np.cross(y[3:], a.p - geo.o)
        g = g - (lower[i] - upper[i]) * a.n
        if len(lam):
            g = g - C[:, 3 * i : 3 * i + 3].T @ lam
        gm = float(y[3:] @ a.n)
        mu = a.mu if mu_common is None else mu_common
        worst = max(worst, dual_violation(geo, a, g, gm, mu))
    value = float(y @ geo.w)
    for i, c in enumerate(geo.contacts):
        if lower[i] > 0:
            value += lower[i] * c.fn_min
        if upper[i] > 0:
            if not math.isfinite(c.fn_max):
                return CertificateCheck(False, worst / s_y, -math.inf, "multiplier on fn_max=inf")
            value -= upper[i] * c.fn_max
    for lam_j, b, sign in ((lin_lo, lo, 1.0), (lin_hi, hi, -1.0)):
        used = lam_j > 0
        if np.any(~np.isfinite(b[used])):
            return CertificateCheck(False, worst / s_y, -math.inf, "multiplier on an absent side")
        value += sign * float(lam_j[used] @ b[used])
    dual = worst / s_y
    val = value / (s_y * geo.F)
    ok = dual <= CHECK_TOL and val > CHECK_TOL
    reason = (
        "" if ok else (f"dual violation {dual:.2e}" if dual > CHECK_TOL else f"value {val:.2e}")
    )
    return CertificateCheck(ok, dual, val, reason)


# ----- cvxpy reference programs ----------------------------------------------------------
def _max_violation(prob: cp.Problem) -> float:
    """Largest constraint violation of cvxpy's returned point (units of F)."""
    try:
        return max(float(np.max(c.violation(), initial=0.0)) for c in prob.constraints)
    except (ValueError, TypeError):
        return math.inf


def _status(prob: cp.Problem) -> str:
    s = prob.status
    if s == cp.OPTIMAL:
        return "optimal"
    if s == cp.INFEASIBLE:
        return "infeasible"
    if s == cp.UNBOUNDED:
        return "unbounded"
    return "error"


class Reference:
    """cvxpy programs of one problem in world coordinates, units F (forces) and L (lengths).

    Variables: ``f`` (m, 3) atom forces / F and ``tau`` (m,) soft-finger moments / (gamma F).
    """

    def __init__(self, geo: Geometry) -> None:
        self.geo = geo
        m = len(geo.atoms)
        self.f = cp.Variable((m, 3))
        self.tau = cp.Variable(m)
        soft = [k for k, a in enumerate(geo.atoms) if a.gamma is not None]
        self.cons_fixed = [self.tau[k] == 0 for k in range(m) if k not in soft]
        self.sensitivity = math.inf
        self._eq = self._equilibrium()

    # -- building blocks --
    def _equilibrium(self) -> list:
        g = self.geo
        F, L = g.F, g.L
        R = np.array([(a.p - g.o) / L for a in g.atoms])
        mom = 0
        for k, a in enumerate(g.atoms):
            mom = mom + cp.hstack(
                [
                    R[k, 1] * self.f[k, 2] - R[k, 2] * self.f[k, 1],
                    R[k, 2] * self.f[k, 0] - R[k, 0] * self.f[k, 2],
                    R[k, 0] * self.f[k, 1] - R[k, 1] * self.f[k, 0],
                ]
            )
            if a.gamma is not None:
                mom = mom + (a.gamma / L) * self.tau[k] * a.n
        return [cp.sum(self.f, axis=0) + g.w[:3] / F == 0, mom + g.w[3:] / (F * L) == 0]

    def fn(self, k: int):
        return self.f[k] @ self.geo.atoms[k].n

    def ft(self, k: int):
        a = self.geo.atoms[k]
        return a.R[:, :2].T @ self.f[k]  # (t1, t2) components

    def contact_fn(self, i: int):
        return sum(self.fn(k) for k, a in enumerate(self.geo.atoms) if a.contact == i)

    def contact_force(self, i: int):
        return sum(self.f[k] for k, a in enumerate(self.geo.atoms) if a.contact == i)

    def cone(self, k: int, kt, kq, t) -> list:
        """Atom ``k`` shifted by ``t`` along its normal in a friction cone.

        The cone of friction ``mu_s`` is written in the well-conditioned inverse form
        ``||[kt f_t, kq tau]|| <= fn - t`` with ``kt = 1 / mu_s`` (0: the half-space) and,
        for a soft finger, ``kq`` the torsion coefficient (``1``: torsion radius gamma;
        ``mu / mu_s``: max_margin's opened cone, radius ``gamma mu_s / mu``); pyramids:
        ``kt c_j·f_t <= r (fn - t)`` (point), ``kt c_j·f_t + r kq |tau| <= r (fn - t)``
        (inner soft finger), ``kt c_j·f_t <= fn - t`` and ``kq |tau| <= fn - t`` (outer).
        ``kt = None`` is the cone closed to angle 0: ``f_t = 0`` and, for a soft finger,
        ``kq |tau| <= fn`` (``kq = 1``: the limit mu -> 0+ of friction mu, torsion radius
        gamma) or ``tau = 0`` (``kq`` infinite: max_margin's cone opened to angle 0).
        ``kt`` and ``kq`` may be non-negative cvxpy parameters.
        """
        g = self.geo
        a = g.atoms[k]
        fn = self.fn(k) - t
        ft = self.ft(k)
        out = [fn >= 0]
        if kt is None:
            out.append(ft == 0)
            if a.gamma is not None:
                out.append(self.tau[k] == 0 if math.isinf(kq) else cp.abs(kq * self.tau[k]) <= fn)
            return out
        if a.gamma is not None:
            # |m| <= gamma fn: implied by every soft-finger cone below, and their limit as
            # the cone opens to the half-space (kt = 0)
            out.append(cp.abs(self.tau[k]) <= fn)
        if g.cone_type == "exact":
            if a.gamma is None:
                out.append(cp.norm(cp.multiply(kt, ft)) <= fn)
            else:
                tq = cp.reshape(cp.multiply(kq, self.tau[k]), (1,), order="C")
                out.append(cp.norm(cp.hstack([cp.multiply(kt, ft), tq])) <= fn)
            return out
        proj = g.facet_dirs() @ ft
        r = g.reach()
        if a.gamma is None:
            out.append(cp.multiply(kt, proj) <= r * fn)
        elif g.approximation == "outer":
            out.append(cp.multiply(kt, proj) <= fn)
            out.append(cp.abs(cp.multiply(kq, self.tau[k])) <= fn)
        else:
            out.append(cp.multiply(kt, proj) + r * cp.abs(cp.multiply(kq, self.tau[k])) <= r * fn)
        return out

    def own_cones(self, t=0.0) -> list:
        out = []
        for k, a in enumerate(self.geo.atoms):
            out += self.cone(k, None if a.mu <= 0 else 1.0 / a.mu, 1.0, t)
        return out

    def bounds(self, t=0.0) -> list:
        g = self.geo
        out = []
        for i, c in enumerate(g.contacts):
            fn = self.contact_fn(i)
            if c.fn_min > 0:
                out.append(fn >= c.fn_min / g.F + t)
            if math.isfinite(c.fn_max):
                out.append(fn <= c.fn_max / g.F - t)
        for con in g.problem.constraints:
            n = len(g.contacts)
            Fvec = cp.hstack([self.contact_force(i) for i in range(n)])
            norms = np.linalg.norm(con.C, axis=1)
            val = con.C @ Fvec
            lo = np.isfinite(con.lower)
            hi = np.isfinite(con.upper)
            if lo.any():
                out.append(val[lo] >= con.lower[lo] / g.F + t * norms[lo])
            if hi.any():
                out.append(val[hi] <= con.upper[hi] / g.F - t * norms[hi])
        return out

    def norm_objective(self, ref: np.ndarray | None = None):
        """Σ weight ||f - f_ref||² + weight tau² over atoms (units F²)."""
        g = self.geo
        terms = []
        for k, a in enumerate(g.atoms):
            wgt = g.contacts[a.contact].weight
            fk = self.f[k] if ref is None else self.f[k] - ref[a.contact] / (g.F * a.n_atoms)
            terms.append(wgt * cp.sum_squares(fk))
            if a.gamma is not None:
                terms.append(wgt * cp.square(self.tau[k]))
        return cp.sum(cp.hstack(terms)) if len(terms) > 1 else terms[0]

    def solve(self, objective, constraints) -> tuple[str, cp.Problem]:
        prob = cp.Problem(objective, constraints + self._eq + self.cons_fixed)
        for opts in (SOLVER_OPTS, {"solver": "CLARABEL"}):
            try:
                prob.solve(**opts)
            except cp.error.SolverError:
                continue
            if _status(prob) != "error":
                break
            if prob.status == cp.OPTIMAL_INACCURATE and _max_violation(prob) <= 1e-9:
                return "optimal", prob  # a thin feasible set; the point itself checks out
        return _status(prob), prob

    def forces_newton(self) -> np.ndarray:
        """Aggregate contact forces [N] of the last solve, (n, 3)."""
        g = self.geo
        out = np.zeros((len(g.contacts), 3))
        for k, a in enumerate(g.atoms):
            out[a.contact] += self.f.value[k] * g.F
        return out

    # -- problems --
    def feasibility_margin(self, cones=None) -> tuple[str, float]:
        """``delta`` (units F): largest normal shift ``t <= 1`` keeping everything admissible.

        ``> 0`` strictly feasible, ``< 0`` infeasible (by how much), ``-inf`` when no shift
        helps (frictionless tangential load, load outside the grasp map's range).
        """
        t = cp.Variable()
        cons = (self.own_cones(t) if cones is None else cones(t)) + self.bounds(t) + [t <= 1]
        st, _ = self.solve(cp.Maximize(t), cons)
        if st == "optimal":
            return st, float(t.value)
        if st == "infeasible":
            return st, -math.inf
        return st, math.nan

    def min_norm(self, ref=None) -> tuple[str, float, np.ndarray | None]:
        st, prob = self.solve(
            cp.Minimize(self.norm_objective(ref)), self.own_cones() + self.bounds()
        )
        if st != "optimal":
            return st, math.nan, None
        return st, float(prob.value) * self.geo.F**2, self.forces_newton()

    def max_force_margin(self) -> tuple[str, float]:
        g = self.geo
        t = cp.Variable()
        cons = self.own_cones() + self.bounds()
        for k, a in enumerate(g.atoms):
            fn, ft = self.fn(k), self.ft(k)
            if a.mu <= 0 or g.cone_type == "exact":
                al = math.atan(a.mu)
                cons.append(math.sin(al) * fn - math.cos(al) * cp.norm(ft) >= t)
            else:
                r = g.reach()
                rows = (a.mu * r * fn - g.facet_dirs() @ ft) / math.hypot(1.0, a.mu * r)
                cons.append(rows >= t)
        st, _ = self.solve(cp.Maximize(t), cons)
        return st, (float(t.value) * g.F if st == "optimal" else math.nan)

    def min_peak(self, slack: float = 1e-7) -> tuple[str, float, np.ndarray | None]:
        g = self.geo
        t = cp.Variable()
        n = len(g.contacts)
        peaks = [cp.norm(self.contact_force(i)) <= t for i in range(n)]
        st, _ = self.solve(cp.Minimize(t), self.own_cones() + self.bounds() + peaks)
        if st != "optimal":
            return st, math.nan, None
        peak = float(t.value)
        cap = peak * (1 + slack)
        caps = [cp.norm(self.contact_force(i)) <= cap for i in range(n)]
        st2, _ = self.solve(
            cp.Minimize(self.norm_objective()), self.own_cones() + self.bounds() + caps
        )
        return "optimal", peak * g.F, (self.forces_newton() if st2 == "optimal" else None)

    # -- parametric level searches (bisection, one compiled program each) --
    def _level_program(self):
        """max t over the cones of per-atom parameters (kt, kq), for the bisections."""
        m = len(self.geo.atoms)
        kt = cp.Parameter(m, nonneg=True)
        kq = cp.Parameter(m, nonneg=True)
        t = cp.Variable()
        cons = []
        for k in range(m):
            cons += self.cone(k, kt[k], kq[k], t)
        cons += [*self.bounds(t), t <= 1, t >= -1]
        prob = cp.Problem(cp.Maximize(t), cons + self._eq + self.cons_fixed)
        return prob, kt, kq, t

    def _least_norm_in(self, kts, kqs) -> np.ndarray | None:
        cons = []
        for k, (a, b) in enumerate(zip(kts, kqs, strict=True)):
            cons += self.cone(k, a, b, 0.0)
        st, _ = self.solve(cp.Minimize(self.norm_objective()), cons + self.bounds())
        return self.forces_newton() if st == "optimal" else None

    def _closed_margin(self, kts, kqs) -> float:
        """max-t with some cones closed (``kt`` None), non-parametric; nan if undecided."""
        _, delta = self.feasibility_margin(
            lambda t: [
                c
                for k, (a, b) in enumerate(zip(kts, kqs, strict=True))
                for c in self.cone(k, a, b, t)
            ]
        )
        return delta

    @staticmethod
    def _bisect(prob, t, setter, lo: float, hi: float, tol: float):
        """Largest level with max-t >= 0 (``setter(level)`` sets the parameters): (lo, hi)."""

        def feasible(level: float) -> bool | None:
            setter(level)
            try:
                prob.solve(**SOLVER_OPTS)
            except cp.error.SolverError:
                return None
            if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
                return float(t.value) >= -1e-12
            if prob.status == cp.INFEASIBLE:
                return False
            return None

        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            ok = feasible(mid)
            if ok is None:
                return None
            if ok:
                lo = mid
            else:
                hi = mid
        return lo, hi

    def max_margin(self, tol: float = 1e-10) -> tuple[str, float, np.ndarray | None]:
        """Hong–Cipra level s* (weighted priorities), bisection; least norm just below s*."""
        g = self.geo
        st, delta = self.feasibility_margin()
        if st != "optimal" or delta < 0:
            return ("infeasible" if st in ("optimal", "infeasible") else "error"), math.nan, None
        pr = np.array([g.contacts[a.contact].priority for a in g.atoms])
        al = np.array([math.atan(a.mu) for a in g.atoms])
        mus = np.array([a.mu for a in g.atoms])
        s_max = float(np.min(al / pr))
        prob, kt, kq, t = self._level_program()

        def params(level: float):
            """(kt, kq) per atom at a level; kt None where the cone is closed."""
            b = np.clip(al - pr * level, 0.0, math.pi / 2)
            tb = np.tan(b)
            kts = [None if x <= 0 else 1.0 / x for x in tb]
            kqs = [math.inf if x <= 0 else mu / x for x, mu in zip(tb, mus, strict=True)]
            return kts, kqs

        def setter(level: float) -> None:
            kts, kqs = params(level)
            kt.value = np.array([1e15 if x is None else min(x, 1e15) for x in kts])
            kq.value = np.array([min(x, 1e15) for x in kqs])

        out = self._bisect(prob, t, setter, 0.0, s_max, tol)
        if out is None:
            return "error", math.nan, None
        lo = out[0]
        if self._closed_margin(*params(s_max)) >= -1e-12:
            lo = s_max

        def least_norm(gap: float) -> np.ndarray | None:
            return self._least_norm_in(*params(max(lo - gap / max(1.0, float(pr.max())), 0.0)))

        return "optimal", lo, self._approach(least_norm, (1e-9, 1e-8, 1e-7))

    def min_friction(self, tol: float = 1e-12) -> tuple[str, float, float, np.ndarray | None]:
        """Least common mu (bisection on its angle); returns status, mu_lo, mu_hi, forces.

        Forces are the least-norm distribution just above the upper end of the bracket.
        """
        m = len(self.geo.atoms)
        prob, kt, kq, t = self._level_program()
        kq.value = np.ones(m)

        def setter(a: float) -> None:  # common friction tan(a)
            kt.value = np.full(m, min(1.0 / math.tan(a), 1e15) if a < math.pi / 2 else 0.0)

        # feasible for a large enough mu at all?  (half-space cones)
        setter(math.pi / 2)
        try:
            prob.solve(**SOLVER_OPTS)
        except cp.error.SolverError:  # the reference's own solver failed: no verdict
            return "error", math.nan, math.nan, None
        if prob.status == cp.INFEASIBLE or (prob.status == cp.OPTIMAL and float(t.value) < 0):
            return "infeasible", math.nan, math.nan, None
        if self._closed_margin([None] * m, [1.0] * m) >= -1e-12:
            return "optimal", 0.0, 0.0, self._least_norm_in([None] * m, [1.0] * m)
        # feasibility is a lower set of the negated angle: bisect on -a
        out = self._bisect(prob, t, lambda level: setter(-level), -math.pi / 2, -1e-300, tol)
        if out is None:
            return "error", math.nan, math.nan, None
        a_hi, a_lo = -out[0], -out[1]

        def least_norm(gap: float) -> np.ndarray | None:
            mu = math.tan(min(a_hi * (1 + gap) + gap, math.pi / 2))
            return self._least_norm_in([1.0 / mu] * m, [1.0] * m)

        forces = self._approach(least_norm, (1e-10, 1e-9, 1e-8))
        return "optimal", math.tan(a_lo), math.tan(a_hi), forces

    def recession_friction(self, tol: float = 1e-12) -> tuple[str, float, float]:
        """Least common mu of a squeeze: status, mu_lo, mu_hi (bisection on its angle).

        A squeeze is a distribution ``d`` with ``G d = 0`` (no load) and ``Σ fn = F``,
        every atom in the cone of the common mu: a compact set, so the bisection is well
        conditioned.  Its least mu is the value ``min_friction``'s ``not_attained`` answer
        approaches (docs/design.md §17), which the bisection on the loaded problem cannot
        resolve (its distributions grow without bound).  The limits enter as their
        recession cones: a finite ``fn_max`` leaves its contact unloaded, ``fn_min`` adds
        nothing, a linear row bounded below (above) needs ``C_j d >= 0`` (``<= 0``).
        """
        g = self.geo
        free = Geometry(
            g.problem, g.atoms, g.o, np.zeros(6), g.F, g.L, g.cone_type, g.facets, g.approximation
        )
        R = Reference(free)
        m = len(g.atoms)
        kt = cp.Parameter(m, nonneg=True)
        kq = cp.Parameter(m, nonneg=True)
        kq.value = np.ones(m)
        t = cp.Variable()
        cons = [c for k in range(m) for c in R.cone(k, kt[k], kq[k], t)]
        cons += [sum(R.fn(k) for k in range(m)) == 1, t <= 1, t >= -1]
        n = len(g.contacts)
        cons += [R.contact_fn(i) == 0 for i, c in enumerate(g.contacts) if math.isfinite(c.fn_max)]
        for con in g.problem.constraints:
            val = con.C @ cp.hstack([R.contact_force(i) for i in range(n)])
            lo, hi = np.isfinite(con.lower), np.isfinite(con.upper)
            if lo.any():
                cons.append(val[lo] >= 0)
            if hi.any():
                cons.append(val[hi] <= 0)
        prob = cp.Problem(cp.Maximize(t), cons + R._eq + R.cons_fixed)

        def setter(a: float) -> None:
            kt.value = np.full(m, min(1.0 / math.tan(a), 1e15) if a < math.pi / 2 else 0.0)

        out = self._bisect(prob, t, lambda level: setter(-level), -math.pi / 2, -1e-300, tol)
        if out is None:
            return "error", math.nan, math.nan
        return "optimal", math.tan(-out[1]), math.tan(-out[0])

    def _approach(self, least_norm, gaps) -> np.ndarray | None:
        """The least-norm distribution just inside the optimal level, which has no interior.

        Solved at the first gap that works; ``self.sensitivity`` [units F] is how far the
        answer moves when the gap grows tenfold (``inf`` if that solve fails): the answer at
        the optimum itself is known to about that, whatever solver computes it.
        """
        self.sensitivity = math.inf
        for j, gap in enumerate(gaps):
            forces = least_norm(gap)
            if forces is None:
                continue
            other = least_norm(gap * 10) if j + 1 < len(gaps) else None
            if other is not None:
                self.sensitivity = float(np.abs(other - forces).max()) / self.geo.F
            return forces
        return None


# ----- objective values of an answer (the library's, recomputed here) --------------------
def norm_value(geo: Geometry, sol, ref: np.ndarray | None = None) -> float:
    f, m = atom_answer(geo, sol)
    total = 0.0
    for k, a in enumerate(geo.atoms):
        wgt = geo.contacts[a.contact].weight
        fk = f[k] if ref is None else f[k] - ref[a.contact] / a.n_atoms
        total += wgt * float(fk @ fk)
        if a.gamma is not None:
            total += wgt * (m[k] / a.gamma) ** 2
    return total


def force_margin_value(geo: Geometry, sol) -> float:
    f, _ = atom_answer(geo, sol)
    worst = math.inf
    for k, a in enumerate(geo.atoms):
        fn = float(f[k] @ a.n)
        ftv = f[k] - fn * a.n
        if a.mu <= 0 or geo.cone_type == "exact":
            al = math.atan(a.mu)
            d = math.sin(al) * fn - math.cos(al) * float(np.linalg.norm(ftv))
        else:
            r = geo.reach()
            t = np.array([ftv @ a.R[:, 0], ftv @ a.R[:, 1]])
            d = float(((a.mu * r * fn - geo.facet_dirs() @ t) / math.hypot(1, a.mu * r)).min())
        worst = min(worst, d)
    return worst


def peak_value(sol) -> float:
    return float(np.linalg.norm(np.asarray(sol.forces, float), axis=1).max())
