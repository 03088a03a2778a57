"""Where a mesh contact may lie from the exact one: separation along the normal, creases.

(docs/design.md §33.)  The exact separation near a contact, its sublevel extent (how far
a mesh within ``2ε`` may put its nearest pair) and the offsets of a point from an edge
contact's crease, along and across it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .contact import Pose, ThreadContact
from .geometry import ThreadGeometry

SEPARATION_SPAN = 3e-4
"""Half-width [m] of the bracket in which :func:`normal_separation` seeks the surfaces."""


def normal_separation(
    geo: ThreadGeometry, pose: Pose, point: np.ndarray, normal: np.ndarray, y: np.ndarray
) -> float:
    """Separation of the exact solids along the contact normal through ``y`` [m].

    On the line ``y + λ n`` (``n`` into the bolt) the nut's surface is crossed at ``λ_n``
    (``nut_gap = 0``) and the bolt's at ``λ_b``; the separation is ``λ_b - λ_n`` (negative:
    overlap).  Near a contact at ``point`` it is ``S(s) ≈ S_0 + κ s²/2`` along a tangent
    direction, smooth along an edge even where it kinks across it.  ``NaN`` when a surface is
    not crossed within :data:`SEPARATION_SPAN`.
    """
    from scipy.optimize import brentq

    n = np.asarray(normal, dtype=float)
    y = np.asarray(y, dtype=float)
    span = SEPARATION_SPAN

    def nut(lam: float) -> float:
        return float(geo.nut_gap(y + lam * n))

    def bolt(lam: float) -> float:
        return float(geo.bolt_gap(pose.inverse(y + lam * n)))

    try:
        lam_n = brentq(nut, -span, span, xtol=1e-13)
        lam_b = brentq(bolt, -span, span, xtol=1e-13)
    except ValueError:
        return math.nan
    return float(lam_b - lam_n)


def sublevel_extent(
    geo: ThreadGeometry,
    pose: Pose,
    contact: ThreadContact,
    direction: np.ndarray,
    level: float,
    step: float = 2e-5,
    reach: float = 2e-3,
) -> float:
    """How far [m] along a tangent ``direction`` the exact separation stays within ``level``.

    The largest ``s <= reach`` (in steps of ``step``) such that every point up to it has
    :func:`normal_separation` at most ``S(0) + level``: the part of the surfaces where a mesh
    whose separation is within ``level`` of the exact one may put its nearest pair.  A point
    where the normal line misses a surface ends the extent.
    """
    n = contact.normal
    e = np.asarray(direction, dtype=float)
    e = e - (e @ n) * n
    e = e / max(float(np.linalg.norm(e)), 1e-300)
    s0 = normal_separation(geo, pose, contact.point, n, contact.point)
    s = 0.0
    while s + step <= reach:
        value = normal_separation(geo, pose, contact.point, n, contact.point + (s + step) * e)
        if not value <= s0 + level:  # NaN ends it too
            break
        s += step
    return s


def position_tolerance(
    geo: ThreadGeometry, pose: Pose, contact: ThreadContact, direction: np.ndarray, eps: float
) -> float:
    """How far [m] a mesh contact may lie from the exact ``contact`` along ``direction``.

    ``ε`` [m] bounds each mesh's deviation from its exact surface near the contact (the
    chordal deviation), so the meshes' separation is within ``2ε`` of the exact one and their
    nearest pair lies where the exact separation is within ``2ε`` of its least value: the
    tolerance is that set's extent (:func:`sublevel_extent`) plus ``ε`` across the surfaces.
    For a separation ``S_0 + κ s²/2`` it is ``ε + 2√(ε/κ)`` (docs/design.md §33).
    """
    return eps + sublevel_extent(geo, pose, contact, direction, 2.0 * eps)


def crease_curve(
    geo: ThreadGeometry, pose: Pose, contact: ThreadContact, length: float, step: float = 1e-5
) -> np.ndarray | None:
    """World points of the crease an edge contact lies on, ``length`` [m] of arc each way.

    The crease of a solid (where two pieces of its radius function meet, e.g. countersink
    and thread, or flank and crest) is a curve ``z(θ)``: it is followed from the contact in
    steps of about ``step`` [m] of arc, each point found by bisection in ``z`` (within
    20 µm of the last) on the change of the active piece; the tip's and the nut top's rims
    are circles.  Shape ``(2m + 1, 3)``, the contact's crease point in the middle.  ``None``
    when the point lies on no edge of either solid, or the crease cannot be followed.
    """
    for nut in (True, False):
        x = contact.point if nut else pose.inverse(contact.point)
        feature = geo.nut_feature if nut else geo.bolt_feature
        if not feature(x, 1e-8)[1]:
            continue
        piece: Callable[[float, float], str] = geo._nut_piece if nut else geo._bolt_piece
        surface = geo.nut_point if nut else geo.bolt_point
        r, th0, z0 = math.hypot(x[0], x[1]), math.atan2(x[1], x[0]), float(x[2])
        dth = step / max(r, 1e-4)
        m = max(1, math.ceil(length / step))

        def crease_z(
            t: float, z: float, piece: Callable[[float, float], str] = piece
        ) -> float | None:
            lo, hi = z - 2e-5, z + 2e-5
            below = piece(t, lo)
            if below == piece(t, hi):
                return None
            while hi - lo > 1e-13:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if piece(t, mid) == below else (lo, mid)
            return 0.5 * (lo + hi)

        rim = abs(z0) <= 1e-8
        zc = 0.0 if rim else crease_z(th0, z0)
        if zc is None:
            continue
        side: dict[int, list[np.ndarray]] = {-1: [], 1: []}
        for sgn in (-1, 1):
            z = zc
            for k in range(1, m + 1):
                t = th0 + sgn * k * dth
                zk = 0.0 if rim else crease_z(t, z)
                if zk is None:
                    return None
                z = zk
                side[sgn].append(surface(t, z))
        pts = np.array([*side[-1][::-1], surface(th0, zc), *side[1]])
        return pts if nut else pose.apply(pts)
    return None


def edge_offsets(
    geo: ThreadGeometry, pose: Pose, contact: ThreadContact, y: np.ndarray, length: float = 2e-3
) -> tuple[float, float, float] | None:
    """Where the world point ``y`` lies from an edge contact: ``(along, across, normal)`` [m].

    ``along``: signed arc length on the crease (:func:`crease_curve`) to its point ``q``
    nearest ``y`` (sign: along the crease's ``θ`` sense); ``across``: the distance of ``y - q``
    perpendicular to the crease's tangent at ``q`` within the contact's tangent plane;
    ``normal``: its component along the contact normal.  ``None`` without a crease or when
    the nearest crease point lies at the end of the ``length`` followed.
    """
    step = 1e-5
    pts = crease_curve(geo, pose, contact, length, step)
    if pts is None:
        return None
    i = int(np.argmin(np.linalg.norm(pts - y, axis=1)))
    if i in (0, len(pts) - 1):
        return None
    # the nearest point on the polyline's two segments about i
    best = (math.inf, pts[i], pts[i + 1] - pts[i - 1])
    for u, v in ((pts[i - 1], pts[i]), (pts[i], pts[i + 1])):
        seg = v - u
        q = u + float(np.clip((y - u) @ seg / (seg @ seg), 0.0, 1.0)) * seg
        if float(np.linalg.norm(y - q)) < best[0]:
            best = (float(np.linalg.norm(y - q)), q, seg)
    _, q, tangent = best
    n = contact.normal
    tangent = tangent - (tangent @ n) * n
    tangent = tangent / float(np.linalg.norm(tangent))
    d = y - q
    normal = float(d @ n)
    across = float(np.linalg.norm(d - normal * n - (d @ tangent) * tangent))
    seglen = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    mid = len(pts) // 2
    arc = float(np.sum(seglen[mid:i])) if i >= mid else -float(np.sum(seglen[i:mid]))
    return arc + float((q - pts[i]) @ tangent), across, normal
