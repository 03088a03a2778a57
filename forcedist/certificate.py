"""Infeasibility certificates and the closest balanceable wrench (docs/design.md §4).

A certificate is a wrench direction ``y`` (about the reference point ``o``) with
multipliers ``lower_i, upper_i >= 0`` on the normal-force bounds such that for every
atom ``k`` of contact ``i``

    g_k = G_kᵀ y - (lower_i - upper_i) e_n   lies in the dual cone K_k*,

and ``value = y·w + Σ lower_i fn_min_i - Σ upper_i fn_max_i > 0``.  Then every
admissible ``f`` has ``y·(G f) >= Σ lower fn_min - Σ upper fn_max``, while balance needs
``y·(G f) = -y·w``: a contradiction.  Without bounds it reduces to ``G_iᵀ y ∈ K_i*`` and
``y·w > 0``.  :func:`verify_certificate` checks this from closed-form dual cones, with no
solver.  Free columns ``B`` (``G f + B z = -w``, any ``z``; docs/design.md §36): ``Bᵀ y = 0``.

Linear force constraints ``lower <= C F <= upper`` (e.g. joint effort limits, rows
stacked over ``problem.constraints``; ``M = C F_map`` maps ``x`` to them) enter exactly like
the bounds: multipliers ``linear_lower_j, linear_upper_j >= 0`` give
``g_k -= M_kᵀ (linear_lower - linear_upper)`` and add
``Σ linear_lower lower - Σ linear_upper upper`` to the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .backends import Backend
from .cones import ConeSpec, cone_generators, in_dual_cone
from .conic import ProgramBuilder
from .layout import Layout, linear_rows
from .verify import length_scale, load_scale
from .wrench import atom_wrench_matrix


@dataclass
class Certificate:
    """Proof that no admissible distribution balances the load.

    Attributes
    ----------
    y
        Wrench direction about ``reference_point``, shape ``(6,)``, ``||y||_inf = 1``.
    lower, upper
        Multipliers of ``fn >= fn_min`` and ``fn <= fn_max`` per contact, shape ``(n,)``.
    value
        ``y·w + Σ lower fn_min - Σ upper fn_max`` [N]; positive for a valid certificate.
    verified
        Result of :func:`verify_certificate` when the certificate was made.
    closest_wrench
        The balanceable applied wrench nearest to ``w`` (least ``||G f + w||``), shape ``(6,)``.
    distance
        ``||G f + w||`` at that nearest distribution.
    wrench_change
        ``closest_wrench - w`` about ``reference_point``, shape ``(6,)``: force [N] then
        moment [N·m] parts (kept here so that a solution without its layout, e.g. one
        returned by a remote worker, still states the gap).
    closest_forces
        Contact forces [N] of that nearest distribution, shape ``(n, 3)``.
    linear_lower, linear_upper
        Multipliers of the linear constraint rows ``C F >= lower`` and ``C F <= upper``,
        one per row of the stacked ``problem.constraints`` (zero where that side is
        absent), shape ``(r,)``.  With such rows, ``y`` and these multipliers are scaled
        together so that the largest of them is 1.
    """

    y: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    value: float
    verified: bool
    closest_wrench: np.ndarray | None = None
    distance: float | None = None
    wrench_change: np.ndarray | None = None
    closest_forces: np.ndarray | None = None
    linear_lower: np.ndarray = field(default_factory=lambda: np.zeros(0))
    linear_upper: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict:
        """The certificate as a JSON-ready dict (arrays as lists; linear multipliers if any)."""
        out = {
            "y": self.y.tolist(),
            "lower_multipliers": self.lower.tolist(),
            "upper_multipliers": self.upper.tolist(),
            "value": self.value,
            "verified": self.verified,
            "closest_wrench": None if self.closest_wrench is None else self.closest_wrench.tolist(),
            "distance": self.distance,
        }
        if self.linear_lower.size:
            out["linear_lower_multipliers"] = self.linear_lower.tolist()
            out["linear_upper_multipliers"] = self.linear_upper.tolist()
        return out


def _atom_mus(layout: Layout, mu: np.ndarray | None) -> list[float]:
    return [
        a.mu if mu is None else float(mu[layout.atom_contact[k]])
        for k, a in enumerate(layout.atoms)
    ]


def find_certificate(
    layout: Layout,
    backend: Backend,
    mu: np.ndarray | None = None,
    cone: ConeSpec | None = None,
    free: np.ndarray | None = None,
) -> Certificate | None:
    """Search a certificate by the dual conic program; ``None`` if the search fails.

    ``free`` (6, p): wrench columns of free variables; the certificate is found with
    ``freeᵀ y = 0`` (then projected onto that null space exactly, :func:`project_free`) and
    verified with it (:func:`verify_certificate`), so it proves infeasibility for every
    value of those variables.

    Solves ``max value`` over ``y`` in the box ``[-1, 1]^6`` and the bound (and linear-row)
    multipliers, with every ``g_k`` stated directly in its closed-form dual cone
    (:func:`dual_cone_rows`: well scaled for any ``mu``, unlike multipliers of the primal
    cone rows, which need ``1/sin(atan mu)`` for a nearly closed cone).

    A solver leaves ``g_k`` on the boundary of its dual cone to its own tolerance, which
    may fall outside; when the certificate does not verify the search is repeated in the
    dual cones of the slightly larger coefficients ``TIGHTEN`` names (smaller dual cones,
    so a certificate found there also holds at ``mu``) and verified at ``mu`` itself.
    """
    spec = cone or layout.cone
    cert = _search(layout, backend, _atom_mus(layout, mu), spec, free)
    if cert is None:
        return None
    cert.verified = verify_certificate(layout, cert, mu, spec, free=free)
    if cert.verified:
        return cert
    own = _atom_mus(layout, mu)
    # an atom the certificate leaves idle has g_k ~ 1e-12 in any direction, outside its dual
    # cone by that much, which no smaller cone repairs: ask every g_k to lie inside by RESERVE
    reserve = RESERVE * min(1.0, length_scale(layout))
    inside = _search(layout, backend, own, spec, free, reserve)
    if inside is not None and verify_certificate(layout, inside, mu, spec, free=free):
        inside.verified = True
        return inside
    if all(math.isinf(m) for m in own):
        return cert  # half-spaces: every smaller dual cone is the same one
    for rel, step in TIGHTEN:
        wider = [m if math.isinf(m) else m * (1.0 + rel) + step for m in own]
        tight = _search(layout, backend, wider, spec, free)
        if tight is not None and verify_certificate(layout, tight, mu, spec, free=free):
            tight.verified = True
            return tight
    return cert


RESERVE = 1e-9
"""How far inside its dual cone the repeated search asks each ``g_k`` to lie, relative to
the size of ``g`` of a unit ``y`` (``min(1, L)``, ``L`` the length scale) [-]: above the
solver's rounding (1e-12), below what costs a certificate just under ``mu*`` its value."""

TIGHTEN = ((1e-7, 0.0), (1e-6, 1e-9), (1e-5, 1e-6), (1e-4, 1e-4))
"""``(e, s)``: the repeated certificate searches use the dual cones of ``mu (1 + e) + s``
(see :func:`find_certificate`), smallest first: a nearly frictionless contact needs the
absolute step, a level just below ``mu*`` only a small relative one."""


def _search(
    layout: Layout,
    backend: Backend,
    mus: list[float],
    spec: ConeSpec,
    free: np.ndarray | None = None,
    reserve: float = 0.0,
) -> Certificate | None:
    """One dual-program search with atom ``k`` in the dual cone of friction ``mus[k]``.

    With ``free`` (6, p), ``freeᵀ y = 0`` is a constraint and the answer's ``y`` is
    projected onto that null space.  ``reserve``: each ``g_k`` lies that far inside (its
    cone's head, or each ray's product, exceeds the rest by it; not the equality rows of a
    frictionless half-space).  Unverified: ``Certificate.verified`` is left False.
    """
    lo_idx = [i for i, c in enumerate(layout.contacts) if c.fn_min > 0]
    hi_idx = [i for i, c in enumerate(layout.contacts) if np.isfinite(c.fn_max)]
    ny, nl, nh = 6, len(lo_idx), len(hi_idx)
    M, c_lo, c_hi = linear_rows(layout)
    r_lo = np.flatnonzero(np.isfinite(c_lo))
    r_hi = np.flatnonzero(np.isfinite(c_hi))
    nb = ny + nl + nh  # first linear-row multiplier
    nv = nb + len(r_lo) + len(r_hi)
    b = ProgramBuilder(nv)
    for k, a in enumerate(layout.atoms):
        E = np.zeros((a.size, nv))  # g_k = E v
        E[:, :ny] = atom_wrench_matrix(a, layout.reference_point).T
        ci = layout.atom_contact[k]
        if ci in lo_idx:
            E[2, ny + lo_idx.index(ci)] = -1.0
        if ci in hi_idx:
            E[2, ny + nl + hi_idx.index(ci)] = 1.0
        o = layout.offsets[k]
        E[:, nb : nb + len(r_lo)] = -M[r_lo, o : o + a.size].T
        E[:, nb + len(r_lo) :] = M[r_hi, o : o + a.size].T
        for kind, R in dual_cone_rows(mus[k], a.torsion, spec):
            d = np.zeros(R.shape[0])
            if kind == "soc":
                d[0] = -reserve
            elif kind == "nonneg":
                d[:] = -reserve
            b.add_in_cone(kind, R @ E, d)
    if nl + nh:
        D = np.zeros((nl + nh, nv))
        D[:, ny:nb] = np.eye(nl + nh)
        b.add_in_cone("nonneg", D)
    if nv > nb:  # linear-row multipliers in [0, 1] (they may certify with y = 0)
        D = np.zeros((2 * (nv - nb), nv))
        D[: nv - nb, nb:] = np.eye(nv - nb)
        D[nv - nb :, nb:] = -np.eye(nv - nb)
        b.add_in_cone("nonneg", D, np.r_[np.zeros(nv - nb), np.ones(nv - nb)])
    box = np.zeros((12, nv))
    box[:6, :6] = np.eye(6)
    box[6:, :6] = -np.eye(6)
    b.add("nonneg", box, np.ones(12))
    if free is not None and free.size:
        Z = np.zeros((free.shape[1], nv))
        Z[:, :ny] = free.T / np.maximum(np.linalg.norm(free, axis=0), 1e-300)[:, None]
        b.add("zero", Z, np.zeros(free.shape[1]))
    q = np.zeros(nv)
    q[:ny] = -layout.w
    for j, i in enumerate(lo_idx):
        q[ny + j] = -layout.contacts[i].fn_min
    for j, i in enumerate(hi_idx):
        q[ny + nl + j] = layout.contacts[i].fn_max
    q[nb : nb + len(r_lo)] = -c_lo[r_lo]
    q[nb + len(r_lo) :] = c_hi[r_hi]
    raw = backend.solve(b.build(None, q))
    if raw.x is None or raw.claimed != "optimal":  # (a reduced-accuracy one is verified)
        return None
    y = raw.x[:ny] if free is None else project_free(raw.x[:ny], free)
    lower = np.zeros(layout.n)
    upper = np.zeros(layout.n)
    for j, i in enumerate(lo_idx):
        lower[i] = max(raw.x[ny + j], 0.0)
    for j, i in enumerate(hi_idx):
        upper[i] = max(raw.x[ny + nl + j], 0.0)
    lin_lo = np.zeros(len(c_lo))
    lin_hi = np.zeros(len(c_hi))
    lin_lo[r_lo] = np.maximum(raw.x[nb : nb + len(r_lo)], 0.0)
    lin_hi[r_hi] = np.maximum(raw.x[nb + len(r_lo) : nv], 0.0)
    scale = max(
        float(np.abs(y).max()),
        float(np.max(lin_lo, initial=0.0)),
        float(np.max(lin_hi, initial=0.0)),
        1e-300,
    )
    y, lower, upper = y / scale, lower / scale, upper / scale
    lin_lo, lin_hi = lin_lo / scale, lin_hi / scale
    value = certificate_value(layout, y, lower, upper, lin_lo, lin_hi)
    return Certificate(y, lower, upper, value, False, linear_lower=lin_lo, linear_upper=lin_hi)


def project_free(y: np.ndarray, free: np.ndarray) -> np.ndarray:
    """``y`` projected onto the null space of ``freeᵀ`` (``free`` (6, p)), shape ``(6,)``.

    The orthonormal basis of ``range(free)`` comes from an SVD (rank to 1e-12).  When
    ``range(free)`` is spanned by coordinate axes (its non-zero rows are as many as its
    rank, e.g. vertical gravity's moment columns) those coordinates are zeroed exactly and
    the others kept, whatever basis the SVD picks; else coordinates along basis vectors
    that are coordinate axes are zeroed exactly.
    """
    y = np.asarray(y, dtype=float)
    if free.size == 0:
        return y.copy()
    free = np.asarray(free, dtype=float)
    U, sv, _ = np.linalg.svd(free, full_matrices=False)
    Q = U[:, sv > 1e-12 * max(float(sv.max(initial=0.0)), 1e-300)]
    rows = np.flatnonzero(np.any(free != 0.0, axis=1))
    if len(rows) == Q.shape[1]:  # range(free) = span of those axes
        out = y.copy()
        out[rows] = 0.0
        return out
    out = y - Q @ (Q.T @ y)
    for q in Q.T:  # a coordinate axis (to rounding): that coordinate exactly zero
        i = int(np.argmax(np.abs(q)))
        if np.all(np.abs(np.delete(q, i)) <= 1e-15):
            out[i] = 0.0
    return out


def dual_cone_rows(
    mu: float, torsion: float | None, spec: ConeSpec
) -> list[tuple[str, np.ndarray]]:
    """The dual cone ``K*`` of an atom's friction cone as ``(kind, R)``.

    ``R g`` lies in a standard cone: the closed forms of :func:`forcedist.cones.in_dual_cone`.
    """
    size = 3 if torsion is None else 4
    e = np.eye(size)
    if math.isinf(mu):  # K = half-space (and |m| <= gamma fn): g_t = 0, g_n >= gamma |g_m|
        if torsion is None:
            return [("zero", e[[0, 1]]), ("nonneg", e[[2]])]
        twist = np.vstack([e[2] - torsion * e[3], e[2] + torsion * e[3]])
        return [("zero", e[[0, 1]]), ("nonneg", twist / np.hypot(1.0, torsion))]
    if mu <= 0.0:  # K = {ft = 0, fn >= 0 (, |m| <= gamma fn)}: K* = {g_n >= gamma |g_m|}
        if torsion is None:
            return [("nonneg", e[[2]])]
        twist = np.vstack([e[2] - torsion * e[3], e[2] + torsion * e[3]])
        return [("nonneg", twist / np.hypot(1.0, torsion))]
    if spec.type == "exact":  # mu ||g_t|| (with gamma g_m) <= g_n, times cos(atan mu)
        sa, ca = math.sin(math.atan(mu)), math.cos(math.atan(mu))
        rows = [ca * e[2], sa * e[0], sa * e[1]]
        if torsion is not None:
            rows.append(ca * torsion * e[3])
        return [("soc", np.vstack(rows))]
    rays = cone_generators(mu, torsion, spec)
    return [("nonneg", rays / np.linalg.norm(rays, axis=1, keepdims=True))]


def certificate_value(
    layout: Layout,
    y: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    linear_lower: np.ndarray | None = None,
    linear_upper: np.ndarray | None = None,
) -> float:
    """``y·w + Σ lower fn_min - Σ upper fn_max + Σ linear_lower lo - Σ linear_upper up``.

    Finite bounds only; a positive multiplier on an absent (infinite) side gives ``-inf``.
    """
    val = float(y @ layout.w)
    for i, c in enumerate(layout.contacts):
        if lower[i] > 0:
            val += lower[i] * c.fn_min
        if upper[i] > 0:
            val -= upper[i] * c.fn_max
    _, c_lo, c_hi = linear_rows(layout)
    for lam, bound, sign in ((linear_lower, c_lo, 1.0), (linear_upper, c_hi, -1.0)):
        if lam is None or not len(lam):
            continue
        used = lam > 0
        if np.any(~np.isfinite(bound[used])):
            return -np.inf
        val += sign * float(lam[used] @ bound[used])
    return val


CERT_REACH = 1e6
"""A certificate's value must exceed what its largest dual-cone violation could absorb over
distributions whose forces sum in size to ``Σ ||x_k|| <= CERT_REACH F`` (``F`` the load
scale) [-]: what it proves is that no distribution that large exists.  At finite μ the
normal forces bound the rest; in half-spaces (μ = ∞) they do not, and a load that only
tangential forces beyond this reach can carry is infeasible (docs/design.md §14)."""


def dual_cone_gap(g: np.ndarray, mu: float, torsion: float | None, spec: ConeSpec) -> float:
    """The least ``tol >= 0`` for which :func:`~forcedist.cones.in_dual_cone` accepts ``g``."""
    if math.isinf(mu):
        twist = 0.0 if torsion is None else torsion * abs(g[3])
        return max(math.hypot(g[0], g[1]), twist - g[2], 0.0)
    if mu <= 0.0:
        twist = 0.0 if torsion is None else torsion * abs(g[3])
        return max(twist - g[2], 0.0)
    if spec.type == "exact":
        tors = 0.0 if torsion is None else torsion * g[3]
        return max(math.sqrt((mu * g[0]) ** 2 + (mu * g[1]) ** 2 + tors**2) - g[2], 0.0)
    rays = cone_generators(mu, torsion, spec)
    rays = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    return max(float(np.max(-(rays @ g))), 0.0)


def dual_vectors(layout: Layout, cert: Certificate) -> list[np.ndarray]:
    """Every atom's ``g_k``, which a valid certificate puts in the atom's dual cone.

    ``g_k = G_kᵀ y - (lower - upper) e_n - M_kᵀ (linear_lower - linear_upper)``.
    """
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


def verify_certificate(
    layout: Layout,
    cert: Certificate,
    mu: np.ndarray | None = None,
    cone: ConeSpec | None = None,
    rtol: float = 1e-8,
    free: np.ndarray | None = None,
) -> bool:
    """Check a certificate from closed-form dual cones (no solver involved).

    With free wrench columns ``free`` (6, p) also ``|freeᵀ y| <= 1e-12 ||free_j|| ||y||``
    for each column (the certificate then holds for every value of the free variables up
    to the reach its caller states, e.g. :class:`forcedist.distribution.planner.region.
    EmptinessCertificate`).

    Every ``g_k`` must lie in its dual cone to ``rtol`` of the certificate's size
    ``|y_f| + |y_m| L`` plus its largest bound and row multipliers (``L`` the length scale),
    the multipliers must be non-negative, and the value must be positive beyond what the
    largest dual-cone violation ``delta`` could absorb: ``value > CERT_REACH delta F``
    (``F`` the load scale), and ``value > 1e-12 F`` in any case.
    """
    spec = cone or layout.cone
    mus = _atom_mus(layout, mu)
    M, c_lo, _ = linear_rows(layout)
    lam = np.zeros(len(c_lo))
    if len(c_lo):
        if cert.linear_lower.shape != lam.shape or cert.linear_upper.shape != lam.shape:
            return False
        if np.any(cert.linear_lower < 0) or np.any(cert.linear_upper < 0):
            return False
        lam = cert.linear_lower - cert.linear_upper
    # the size of a g_k in force units: |y_f| + |y_m| L (a moment multiplier acts through
    # lever arms of length L) and the bound and row multipliers; the same at every scale
    size = (
        float(np.linalg.norm(cert.y[:3]))
        + float(np.linalg.norm(cert.y[3:])) * length_scale(layout)
        + float(np.max(np.abs(cert.lower), initial=0.0))
        + float(np.max(np.abs(cert.upper), initial=0.0))
        + float(np.abs(M).max(initial=0.0)) * float(np.abs(lam).max(initial=0.0))
    )
    tol = rtol * size
    worst = 0.0
    for k, (a, g) in enumerate(zip(layout.atoms, dual_vectors(layout, cert), strict=True)):
        if not np.all(np.isfinite(g)) or not in_dual_cone(g, mus[k], a.torsion, spec, tol):
            return False
        worst = max(worst, dual_cone_gap(g, mus[k], a.torsion, spec))
    if np.any(cert.lower < 0) or np.any(cert.upper < 0):
        return False
    if free is not None and free.size:
        slope = np.abs(free.T @ cert.y)
        if np.any(slope > 1e-12 * np.linalg.norm(free, axis=0) * np.linalg.norm(cert.y)):
            return False
    value = certificate_value(
        layout, cert.y, cert.lower, cert.upper, cert.linear_lower, cert.linear_upper
    )
    F = load_scale(layout)
    return bool(value > max(CERT_REACH * worst * F, 1e-12 * F))


def closest_balanceable(layout: Layout, backend: Backend, mu: np.ndarray | None = None):
    """Least ``||G f + w||`` over the cones and bounds.

    Returns
    -------
    tuple or None
        ``(x, distance)`` with ``x`` the local coordinates, or ``None`` if the solve fails.
    """
    b = ProgramBuilder(layout.nx)
    layout.add_cones(b, mu)
    layout.add_bounds(b)
    layout.add_linear_constraints(b)
    G = layout.G
    raw = backend.solve(b.build(G.T @ G, G.T @ layout.w))
    if raw.x is None or raw.claimed != "optimal":
        return None
    return raw.x, layout.residual(raw.x)
