"""Rolling forces and the Coulomb interval of the squeeze (DESIGN §9, scenario RR).

With every contact rolling, ``s = s0 + D F = 0``.  For two contacts ``D`` (6, 6) has the
null vector ``z = (e_AB, -e_AB)`` (equal and opposite forces along ``AB`` exert no
wrench), so the rolling forces are ``F(lambda) = F* + (lambda - lambda*) z`` where the
*squeeze* ``lambda = (F_A - F_B) · e_AB / 2`` [N] (positive: the contacts press the
body together).  The Coulomb interval is ``{lambda : F_k(lambda) in K_k, k = A, B}``;
each cone condition along a line is a convex set, so the interval is an intersection
of two intervals, found in closed form (:func:`cone_interval`).

One contact: ``D`` (3, 3) is invertible and the rolling force is unique; there is no
squeeze, which we define as ``0``.  The interval degenerates to ``[0, 0]`` when that force
lies in the cone and to the empty set otherwise, so the verdict logic of §9 applies
unchanged (the classical ``mu >= (2/7) tan(beta)`` of a uniform ball on an incline).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .contact_space import ContactSpace

MEMBER_RTOL = 1e-12
"""Relative tolerance of the cone membership test [-] (forces at the cone boundary)."""


@dataclass(frozen=True)
class RollingForces:
    """The family of all-rolling contact forces.

    Attributes
    ----------
    base
        ``F`` at squeeze 0 [N], shape ``(n, 3)``.
    direction
        ``dF/dlambda`` [-], shape ``(n, 3)`` (zero for one contact).
    residual
        ``||s0 + D F||`` of the base forces [m/s²] (0 up to round-off).
    """

    base: np.ndarray
    direction: np.ndarray
    residual: float

    def at(self, squeeze: float) -> np.ndarray:
        """Rolling forces at squeeze ``lambda`` [N], shape ``(n, 3)``."""
        return self.base + squeeze * self.direction


def rolling_forces(space: ContactSpace, e_ab: np.ndarray | None) -> RollingForces:
    """All-rolling forces parametrised by the squeeze (see the module docstring)."""
    if space.n == 1:
        F = -np.linalg.solve(space.D, space.s0)
        res = float(np.linalg.norm(space.s0 + space.D @ F))
        return RollingForces(F.reshape(1, 3), np.zeros((1, 3)), res)
    F, *_ = np.linalg.lstsq(space.D, -space.s0, rcond=1e-12)
    res = float(np.linalg.norm(space.s0 + space.D @ F))
    F = F.reshape(2, 3)
    z = np.array([e_ab, -e_ab])
    lam = float((F[0] - F[1]) @ e_ab) / 2.0
    return RollingForces(F - lam * z, z, res)


def in_cone(f: np.ndarray, n: np.ndarray, mu: float, scale: float | None = None) -> bool:
    """``f`` in ``{fn >= 0, ||f_t|| <= mu fn}`` up to ``MEMBER_RTOL * scale`` [N]."""
    fn = float(f @ n)
    ft = float(np.linalg.norm(f - fn * n))
    tol = MEMBER_RTOL * (float(np.linalg.norm(f)) if scale is None else scale)
    return fn >= -tol and ft - mu * fn <= tol


def cone_interval(
    f0: np.ndarray, d: np.ndarray, n: np.ndarray, mu: float
) -> tuple[float, float] | None:
    """The set ``{lambda : f0 + lambda d in K}`` of one friction cone.

    ``K`` is convex, so the set is an interval.  Its ends are among the real roots of
    ``q(lambda) = ||f_t||² - mu² fn²`` and of ``fn(lambda) = 0``; every such breakpoint,
    a point inside each segment between them and a point beyond each end are tested for
    membership, and the interval is spanned by the members.

    Returns
    -------
    tuple or None
        ``(lo, hi)`` [N] (``±inf`` for unbounded ends), or ``None`` if empty.
    """
    a, bn = float(f0 @ n), float(d @ n)
    t0, t1 = f0 - a * n, d - bn * n
    A = float(t1 @ t1) - mu**2 * bn**2
    B = 2.0 * (float(t0 @ t1) - mu**2 * a * bn)
    C = float(t0 @ t0) - mu**2 * a**2
    pts: list[float] = []
    big = max(float(d @ d) * (1.0 + mu**2), 1e-300)
    if abs(A) > 1e-13 * big:
        disc = B * B - 4 * A * C
        if disc >= 0:
            r = math.sqrt(disc)
            pts += [(-B - r) / (2 * A), (-B + r) / (2 * A)]
        else:
            pts.append(-B / (2 * A))  # nearest approach (double root if disc ~ 0)
    elif abs(B) > 1e-13 * math.sqrt(big) * (float(np.linalg.norm(f0)) + math.sqrt(big)):
        pts.append(-C / B)
    if bn != 0.0:
        pts.append(-a / bn)
    pts = sorted(p for p in pts if math.isfinite(p))
    scale = float(np.linalg.norm(f0)) + float(np.linalg.norm(d))

    def member(lam: float) -> bool:
        return in_cone(f0 + lam * d, n, mu, scale * (1.0 + abs(lam)))

    span = max([abs(p) for p in pts] + [1.0]) * 10.0 + 1.0
    if not pts:  # membership is the same all along the line
        return (-math.inf, math.inf) if member(0.0) else None
    # (probe, interval it certifies when a member): breakpoints, segments, the two ends
    probes = [(pts[0] - span, -math.inf, pts[0])]
    for i, p in enumerate(pts):
        probes.append((p, p, p))
        if i + 1 < len(pts):
            probes.append((0.5 * (p + pts[i + 1]), p, pts[i + 1]))
    probes.append((pts[-1] + span, pts[-1], math.inf))
    lo, hi = math.inf, -math.inf
    for lam, left, right in probes:
        if member(lam):
            lo, hi = min(lo, left), max(hi, right)
    if lo > hi:
        return None
    return lo, hi


def coulomb_interval(
    forces: RollingForces, normals: np.ndarray, mus: np.ndarray
) -> tuple[float, float] | None:
    """The Coulomb interval of the squeeze [N], or ``None`` when empty.

    One contact: ``(0, 0)`` when the unique rolling force lies in its cone, else ``None``.
    """
    if len(normals) == 1:
        f = forces.base[0]
        return (0.0, 0.0) if in_cone(f, normals[0], float(mus[0])) else None
    lo, hi = -math.inf, math.inf
    for k in range(2):
        iv = cone_interval(forces.base[k], forces.direction[k], normals[k], float(mus[k]))
        if iv is None:
            return None
        lo, hi = max(lo, iv[0]), min(hi, iv[1])
    if lo > hi:
        return None
    return lo, hi


def representative_squeeze(interval: tuple[float, float], weight: float) -> float:
    """The squeeze at which the reported RR forces are taken [N].

    The interval midpoint when both ends are finite; the finite end moved one body
    weight ``m |g|`` into the interval when one end is infinite; 0 when both are.
    """
    lo, hi = interval
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    if math.isfinite(lo):
        return lo + weight
    if math.isfinite(hi):
        return hi - weight
    return 0.0
