"""Infeasibility certificates and the closest balanceable wrench (DESIGN §4).

A certificate is a wrench direction ``y`` (about the reference point ``o``) with
multipliers ``lower_i, upper_i >= 0`` on the normal-force bounds such that for every
atom ``k`` of contact ``i``

    g_k = G_kᵀ y - (lower_i - upper_i) e_n   lies in the dual cone K_k*,

and ``value = y·w + Σ lower_i fn_min_i - Σ upper_i fn_max_i > 0``.  Then every
admissible ``f`` has ``y·(G f) >= Σ lower fn_min - Σ upper fn_max``, while balance needs
``y·(G f) = -y·w``: a contradiction.  Without bounds it reduces to ``G_iᵀ y ∈ K_i*`` and
``y·w > 0``.  :func:`verify_certificate` checks this from closed-form dual cones, with no
solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .backends import Backend
from .cones import ConeSpec, cone_rows, in_dual_cone
from .conic import ProgramBuilder
from .layout import Layout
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
    closest_forces
        Contact forces [N] of that nearest distribution, shape ``(n, 3)``.
    """

    y: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    value: float
    verified: bool
    closest_wrench: np.ndarray | None = None
    distance: float | None = None
    closest_forces: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {
            "y": self.y.tolist(),
            "lower_multipliers": self.lower.tolist(),
            "upper_multipliers": self.upper.tolist(),
            "value": self.value,
            "verified": self.verified,
            "closest_wrench": None if self.closest_wrench is None else self.closest_wrench.tolist(),
            "distance": self.distance,
        }


def _atom_mus(layout: Layout, mu: np.ndarray | None) -> list[float]:
    return [a.mu if mu is None else float(mu[layout.atom_contact[k]])
            for k, a in enumerate(layout.atoms)]


def find_certificate(
    layout: Layout,
    backend: Backend,
    mu: np.ndarray | None = None,
    cone: ConeSpec | None = None,
) -> Certificate | None:
    """Search a certificate by the dual conic program; ``None`` if the search fails.

    Solves ``max value`` over ``y`` in the box ``[-1, 1]^6``, cone multipliers ``z``
    in the (self-dual) standard cones of each atom's rows, and bound multipliers.
    """
    spec = cone or layout.cone
    mus = _atom_mus(layout, mu)
    lo_idx = [i for i, c in enumerate(layout.contacts) if c.fn_min > 0]
    hi_idx = [i for i, c in enumerate(layout.contacts) if np.isfinite(c.fn_max)]
    atom_rows = [cone_rows(m, a.torsion, spec) for m, a in zip(mus, layout.atoms, strict=True)]
    nz = sum(r.D.shape[0] for rows in atom_rows for r in rows)
    ny, nl, nh = 6, len(lo_idx), len(hi_idx)
    nv = ny + nz + nl + nh
    b = ProgramBuilder(nv)
    zpos = ny
    z_slices = []
    for k, a in enumerate(layout.atoms):
        Gk = atom_wrench_matrix(a, layout.reference_point)
        E = np.zeros((a.size, nv))
        E[:, :ny] = Gk.T
        ci = layout.atom_contact[k]
        for rows in atom_rows[k]:
            r = rows.D.shape[0]
            E[:, zpos : zpos + r] = -rows.D.T
            z_slices.append((rows.kind, zpos, r))
            zpos += r
        if ci in lo_idx:
            E[2, ny + nz + lo_idx.index(ci)] = -1.0
        if ci in hi_idx:
            E[2, ny + nz + nl + hi_idx.index(ci)] = 1.0
        b.add("zero", E, np.zeros(a.size))
    for kind, start, r in z_slices:
        if kind == "zero":
            continue  # dual of the zero cone is free
        D = np.zeros((r, nv))
        D[:, start : start + r] = np.eye(r)
        b.add_in_cone(kind, D)
    if nl + nh:
        D = np.zeros((nl + nh, nv))
        D[:, ny + nz :] = np.eye(nl + nh)
        b.add_in_cone("nonneg", D)
    box = np.zeros((12, nv))
    box[:6, :6] = np.eye(6)
    box[6:, :6] = -np.eye(6)
    b.add("nonneg", box, np.ones(12))
    q = np.zeros(nv)
    q[:ny] = -layout.w
    for j, i in enumerate(lo_idx):
        q[ny + nz + j] = -layout.contacts[i].fn_min
    for j, i in enumerate(hi_idx):
        q[ny + nz + nl + j] = layout.contacts[i].fn_max
    raw = backend.solve(b.build(None, q))
    if raw.status != "optimal" or raw.x is None:
        return None
    y = raw.x[:ny]
    lower = np.zeros(layout.n)
    upper = np.zeros(layout.n)
    for j, i in enumerate(lo_idx):
        lower[i] = max(raw.x[ny + nz + j], 0.0)
    for j, i in enumerate(hi_idx):
        upper[i] = max(raw.x[ny + nz + nl + j], 0.0)
    scale = max(float(np.abs(y).max()), 1e-300)
    y, lower, upper = y / scale, lower / scale, upper / scale
    cert = Certificate(y, lower, upper, certificate_value(layout, y, lower, upper), False)
    cert.verified = verify_certificate(layout, cert, mu, spec)
    return cert


def certificate_value(layout: Layout, y: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """``y·w + Σ lower fn_min - Σ upper fn_max`` [N] (finite bounds only)."""
    val = float(y @ layout.w)
    for i, c in enumerate(layout.contacts):
        if lower[i] > 0:
            val += lower[i] * c.fn_min
        if upper[i] > 0:
            val -= upper[i] * c.fn_max
    return val


def verify_certificate(
    layout: Layout,
    cert: Certificate,
    mu: np.ndarray | None = None,
    cone: ConeSpec | None = None,
    rtol: float = 1e-7,
) -> bool:
    """Check a certificate from closed-form dual cones (no solver involved)."""
    spec = cone or layout.cone
    mus = _atom_mus(layout, mu)
    scale = max(1.0, float(np.abs(layout.G).max()))
    tol = rtol * scale * max(1.0, float(np.abs(cert.y).max()))
    for k, a in enumerate(layout.atoms):
        ci = layout.atom_contact[k]
        g = atom_wrench_matrix(a, layout.reference_point).T @ cert.y
        g[2] -= cert.lower[ci] - cert.upper[ci]
        if not in_dual_cone(g, mus[k], a.torsion, spec, tol):
            return False
    if np.any(cert.lower < 0) or np.any(cert.upper < 0):
        return False
    value = certificate_value(layout, cert.y, cert.lower, cert.upper)
    return value > rtol * layout.load_scale()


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
    if raw.status != "optimal" or raw.x is None:
        return None
    return raw.x, layout.residual(raw.x)
