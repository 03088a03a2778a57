"""The exact gap on the solids' surfaces: its local minima, valleys and barriers.

(docs/design.md §33.)  The rolling search's contacts are distinct local minima of the
exact separation function on the bolt (or nut) surface; two minima are one contact when
the gap rises by less than ``DISTINCT`` between them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .contact import Pose, _gradient
from .geometry import ThreadGeometry
from .queries import ThreadQueries

DISTINCT = 1e-7
"""``δ`` [m] of the rolling search: two local minima of the exact gap are distinct contacts
when the gap rises by at least this between them (:meth:`Searcher.barrier`); ten times
:data:`TOUCH`, a hundred times :data:`ROLL_TOL`."""
SURFACE_XTOL = 1e-11
"""Smallest step [m] of the pivots' local minimum search (:meth:`Searcher.surface_min`)."""
SURFACE_ITER = 400
"""Most moves of that search."""
VALLEY_H0, VALLEY_H1 = 2e-5, 1e-10
"""Largest and smallest step [m] of the kink-valley walk (:func:`_valley_step`)."""
VALLEY_GOLDEN = 48
"""Golden-section iterations across a valley step (``0.618^48 ≈ 1e-10`` of ``2h``)."""
VALLEY_ITER = 60
"""Most kink-valley steps of one polished minimum search."""
BASIN_CHUNKS = 8
"""Chunks of 32 test points examined past the touching ones (:meth:`Searcher.touching`)."""
LINE_VALLEY = 1.0 / 8.0
"""Arc length [pitches] of a contact's valley along the helix, within :data:`DISTINCT` of
its bottom, from which the contact is a line (:meth:`Valleys.valley_extent`)."""
SPAN_SAMPLES = 65
"""Samples of the exact gap on each span between two contact points
(:meth:`Valleys.span_min`)."""
LINE_STEP = 1.0 / 256.0
"""Arc step [pitches] of the samples of :meth:`Valleys.valley_extent`."""


class Valleys(ThreadQueries):
    """The surface gap functions and their minima (used by the rolling search)."""

    def surface_gap(self, pose: Pose, theta: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The exact separation function on the bolt surface: ``nut_gap`` of the bolt point.

        ``theta``, ``z`` [rad, m] (any matching shapes) are the bolt's cylindrical
        parameters, ``z`` clipped to the bolt; the value [m] is the nut's signed function at
        the bolt surface point placed by ``pose`` (zero: touching, negative: overlapping).
        Its local minima are the contacts (docs/design.md §33).
        """
        geo = self.geo
        th = np.asarray(theta, dtype=float)
        zz = np.clip(np.asarray(z, dtype=float), 0.0, geo.length)
        r = geo.bolt_radius(th, zz)
        xb = np.stack([r * np.cos(th), r * np.sin(th), zz], axis=-1)
        return geo.nut_gap(pose.apply(xb))

    def nut_surface_gap(self, pose: Pose, theta: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The exact separation function on the nut surface: ``bolt_gap`` of the nut point.

        ``theta``, ``z`` [rad, m]: the nut's cylindrical parameters, ``z`` clipped to the
        nut; the value [m] is the bolt's signed function at the nut surface point, seen from
        the bolt placed by ``pose``.  Its local minima are the contacts of a nut edge (crest,
        crease, rim) on a bolt face, which :meth:`surface_gap` sees only as a kink.
        """
        geo = self.geo
        th = np.asarray(theta, dtype=float)
        zz = np.clip(np.asarray(z, dtype=float), -geo.height, 0.0)
        r = geo.nut_radius(th, zz)
        x = np.stack([r * np.cos(th), r * np.sin(th), zz], axis=-1)
        return geo.bolt_gap(pose.inverse(x))

    def surface_min(
        self,
        pose: Pose,
        theta: float,
        z: float,
        h0: float | None = None,
        nut: bool = False,
        polish: bool = False,
    ) -> tuple[float, float, float]:
        """Local minimum of :meth:`surface_gap` from ``(theta, z)``: ``(θ, z, gap)``.

        A vectorised multi-scale pattern search on the arc length ``r θ`` and ``z``, along
        the parameter axes, their diagonals, the helix and the normal to it (the directions
        of the solids' edges), at steps ``h0 · 2^-j`` down to :data:`SURFACE_XTOL`.
        ``nut``: the same on the nut surface (:meth:`nut_surface_gap`, nut parameters).
        ``polish``: then walk along a kink valley (an edge of one solid on a face of the
        other, where a pattern search stalls): :func:`_valley_step` until it gains nothing.
        """
        geo = self.geo
        if nut:
            fn, z_lo, z_hi, radius = self.nut_surface_gap, -geo.height, 0.0, geo.nut_radius
        else:
            fn, z_lo, z_hi, radius = self.surface_gap, 0.0, geo.length, geo.bolt_radius
        r0 = max(float(radius(np.asarray(theta), np.asarray(z))), 1e-4)
        h0 = geo.pitch / 16 if h0 is None else h0
        slope = geo.hand * geo.lead / (2 * math.pi * r0)  # dz/ds along the helix
        dirs = np.array([[1, 0], [0, 1], [1, 1], [1, -1], [1, slope], [-slope, 1]], dtype=float)
        dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        dirs = np.vstack([dirs, -dirs])
        n_scales = max(1, math.ceil(math.log2(h0 / SURFACE_XTOL)))
        steps = h0 * 0.5 ** np.arange(n_scales)
        ds = (dirs[:, None, :] * steps[None, :, None]).reshape(-1, 2)

        def pattern(th: float, zz: float, best: float) -> tuple[float, float, float]:
            for _ in range(SURFACE_ITER):
                ths = th + ds[:, 0] / r0
                zs = np.clip(zz + ds[:, 1], z_lo, z_hi)
                values = fn(pose, ths, zs)
                i = int(np.argmin(values))
                if not values[i] < best:
                    break
                th, zz, best = float(ths[i]), float(zs[i]), float(values[i])
            return th, zz, best

        th, zz = float(theta), min(max(float(z), z_lo), z_hi)
        th, zz, best = pattern(th, zz, float(fn(pose, np.asarray(th), np.asarray(zz))))
        for _ in range(VALLEY_ITER if polish else 0):
            step = _valley_step(lambda a, b: fn(pose, a, b), r0, th, zz, best, (z_lo, z_hi))
            if step is None:
                break
            th, zz, best = pattern(*step)
        return th, zz, best

    def barrier(self, pose: Pose, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Height [m] of the gap maximum between surface points ``a`` and ``b``.

        ``a``, ``b``: bolt parameters ``(θ, z)``, shapes ``(k, 2)`` and ``(2,)``.  Along the
        straight path in ``(θ, z)`` (the shorter way round; helices and circles, the solids'
        edge directions, are straight there) :meth:`surface_gap` is sampled every ``P/64``
        at most; the result is its maximum minus the larger end value.  Two minima are
        distinct contacts when it is at least :data:`DISTINCT`.
        """
        a = np.atleast_2d(np.asarray(a, dtype=float))
        dth = (b[0] - a[:, 0] + math.pi) % (2 * math.pi) - math.pi
        dz = b[1] - a[:, 1]
        r = self.geo.size.d / 2
        length = float(np.max(np.hypot(r * dth, dz))) if len(a) else 0.0
        n = int(min(max(8, math.ceil(length / (self.geo.pitch / 64))), 512))
        s = np.linspace(0.0, 1.0, n + 1)
        th = a[:, 0, None] + s[None, :] * dth[:, None]
        zz = a[:, 1, None] + s[None, :] * dz[:, None]
        f = self.surface_gap(pose, th, zz)
        ends = np.maximum(f[:, 0], f[:, -1])
        return np.max(f, axis=1) - ends

    def bolt_params(self, pose: Pose, x: np.ndarray) -> np.ndarray:
        """Bolt cylindrical parameters ``(θ, z)`` of world points ``x`` ``(k, 3)``: ``(k, 2)``."""
        xb = pose.inverse(np.atleast_2d(x))
        return np.column_stack([np.arctan2(xb[:, 1], xb[:, 0]), xb[:, 2]])

    def outside_basins(self, pose: Pose, x: np.ndarray, pivots: list[np.ndarray]) -> np.ndarray:
        """Mask of world points ``x`` ``(k, 3)`` not in the valley of any pivot.

        A point is in a pivot's valley when the gap maximum on the path between them
        (:meth:`barrier`) is below :data:`DISTINCT`: its local minimum is not a new contact.
        """
        out = np.ones(len(x), dtype=bool)
        if not len(x) or not pivots:
            return out
        a = self.bolt_params(pose, x)
        for p in pivots:
            b = self.bolt_params(pose, p)[0]
            out &= self.barrier(pose, a, b) >= DISTINCT
        return out

    def valley_extent(self, pose: Pose, point: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The ends (world) and arc length [m] of a contact's valley along the helix.

        From the bolt parameters of the contact ``point`` the exact gap
        (:meth:`surface_gap`) is sampled along the bolt's helix every
        ``LINE_STEP · P`` of arc, up to half a turn each way; the valley is the run of
        samples about the contact whose gap stays within :data:`DISTINCT` of the least one
        in it (the same ``δ`` that makes two minima one contact).  Its ends are the bolt
        surface points at the run's ends.  A valley at least ``LINE_VALLEY · P`` long is a
        near-line contact: the contact's place along it is not fixed by the geometry to
        within ``δ`` (docs/design.md §33).
        """
        geo = self.geo
        th0, z0 = (float(v) for v in self.bolt_params(pose, point)[0])
        r = max(float(geo.bolt_radius(np.asarray(th0), np.asarray(z0))), 1e-4)
        slope = geo.hand * geo.lead / (2 * math.pi)  # dz/dθ along the helix
        dth = LINE_STEP * geo.pitch / math.hypot(r, slope)
        n = math.ceil(math.pi / dth)
        j = np.arange(-n, n + 1)
        th = th0 + j * dth
        g = self.surface_gap(pose, th, z0 + slope * j * dth)
        m = n  # the sampled bottom: downhill from the contact
        while True:
            k = min((m - 1, m + 1), key=lambda q: float(g[q]) if 0 <= q <= 2 * n else math.inf)
            if not (0 <= k <= 2 * n and g[k] < g[m]):
                break
            m = k
        inside = g <= float(g[m]) + DISTINCT
        lo = hi = m
        while lo > 0 and inside[lo - 1]:
            lo -= 1
        while hi < 2 * n and inside[hi + 1]:
            hi += 1
        ends = [
            pose.apply(
                geo.bolt_point(float(th[k]), min(max(z0 + slope * (k - n) * dth, 0.0), geo.length))
            )
            for k in (lo, hi)
        ]
        return ends[0], ends[1], (hi - lo) * dth * math.hypot(r, slope)

    def span_min(self, pose: Pose, points: list[np.ndarray]) -> tuple[float, np.ndarray]:
        """Least exact gap [m] on the bolt surface between every two of ``points``, and where.

        ``points`` (bolt frame) [m] are joined as :meth:`span_params` says and the exact gap
        sampled there (:meth:`surface_gap`); the place is returned as its ``(θ, z)``.  The
        test points alone see such a span only at mesh vertices.
        """
        th, z = self.span_params(points)
        g = self.surface_gap(pose, th, z)
        j = np.unravel_index(int(np.argmin(g)), g.shape)
        return float(g[j]), np.array([th[j], z[j]])

    def span_params(self, points: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Bolt parameters ``(θ, z)`` [rad, m] of the spans between every two ``points``.

        Each pair (bolt frame) is joined by a straight line in ``(θ, z)``, one row of
        :data:`SPAN_SAMPLES` samples per pair.  Of the angle's turns ``Δθ + 2πk`` the one
        nearest the helix's ``Δz / (dz/dθ)`` is taken, so two points of one crest or flank
        line are joined along it, the long way round if need be.
        """
        geo = self.geo
        xb = np.array(points, dtype=float)
        q = np.column_stack([np.arctan2(xb[:, 1], xb[:, 0]), xb[:, 2]])
        i, k = np.triu_indices(len(points), 1)
        t = np.linspace(0.0, 1.0, SPAN_SAMPLES)[None, :]
        slope = geo.hand * geo.lead / (2 * math.pi)  # dz/dθ along the helix
        dth = (q[k, 0] - q[i, 0] + math.pi) % (2 * math.pi) - math.pi
        dth = dth + 2 * math.pi * np.round(((q[k, 1] - q[i, 1]) / slope - dth) / (2 * math.pi))
        th = q[i, 0][:, None] + t * dth[:, None]
        z = q[i, 1][:, None] + t * (q[k, 1] - q[i, 1])[:, None]
        return th, z

    def merged(self, pose: Pose, points: list[np.ndarray]) -> list[np.ndarray]:
        """The distinct ones of the contact ``points`` (world) at ``pose``, in order.

        A point whose path to an earlier kept one has a gap maximum below :data:`DISTINCT`
        above the higher end (:meth:`barrier`; coincident points included) lies in the same
        valley: it is one contact with it and is dropped (docs/design.md §33).
        """
        kept: list[np.ndarray] = []
        for x in points:
            if kept and not self.outside_basins(pose, np.atleast_2d(x), kept)[0]:
                continue
            kept.append(x)
        return kept

    def touching(
        self, pose: Pose, pivots: list[np.ndarray], subset: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[float, np.ndarray | None]:
        """Least exact gap [m] of the test points outside the pivots' valleys, and its point.

        The point (world) is returned when that gap is ``<= 0`` and the local minimum below
        it (:meth:`surface_min`) is itself outside every valley: a new contact.  Points are
        examined in order of their gap, in chunks, until one qualifies or the gaps turn
        positive beyond :data:`BASIN_CHUNKS` chunks (the last gap examined then bounds the
        least one below).
        """
        x, g = self._gaps(pose, subset)
        if not len(g):
            return math.inf, None
        order = np.argsort(g)
        size = 32
        for k in range(0, len(order), size):
            idx = order[k : k + size]
            mask = self.outside_basins(pose, x[idx], pivots)
            for i in idx[mask]:
                if g[i] > 0.0:
                    return float(g[i]), None
                q = self.bolt_params(pose, x[i])[0]
                th, z, _ = self.surface_min(pose, float(q[0]), float(q[1]))
                bottom = pose.apply(self.geo.bolt_point(th, z))[None, :]
                if self.outside_basins(pose, bottom, pivots)[0]:
                    return float(g[i]), x[i]
            if g[idx[-1]] > 0.0 and k >= BASIN_CHUNKS * size:
                return float(g[idx[-1]]), None
        return math.inf, None


def _valley_step(
    fn: Callable[[np.ndarray, np.ndarray], np.ndarray],
    r0: float,
    theta: float,
    z: float,
    best: float,
    z_range: tuple[float, float],
) -> tuple[float, float, float] | None:
    """One step along a kink valley of ``fn(θ, z)`` from ``(theta, z)``, or ``None``.

    On a kink (the V of an edge against a face) the valley may run between every pattern
    direction, so a pattern search stalls above its bottom.  Here each step ``h u_k``
    (twelve directions ``u_k`` in the ``(r θ, z)`` plane, ``h`` from ``P/64``-like
    ``VALLEY_H0`` down to ``VALLEY_H1``) is followed by a golden-section minimum across it,
    over ``±h`` along ``u_k⊥``: the V's bottom whatever the valley's direction within 45°.
    Returns the best such point ``(θ, z, value)`` if it lies below ``best``.
    """
    ang = np.arange(12) * (math.pi / 6)
    n_h = max(1, math.ceil(math.log2(VALLEY_H0 / VALLEY_H1)))
    h = VALLEY_H0 * 0.5 ** np.arange(n_h)
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    base = (u[:, None, :] * h[None, :, None]).reshape(-1, 2)
    perp = np.repeat(np.column_stack([-u[:, 1], u[:, 0]]), n_h, axis=0)
    half = np.tile(h, len(ang))
    gr = (math.sqrt(5.0) - 1.0) / 2.0
    lo, hi = -half.copy(), half.copy()

    def at(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = r0 * theta + base[:, 0] + w * perp[:, 0]
        zz = np.clip(z + base[:, 1] + w * perp[:, 1], *z_range)
        return s / r0, zz

    for _ in range(VALLEY_GOLDEN):
        c = hi - gr * (hi - lo)
        d = lo + gr * (hi - lo)
        left = fn(*at(c)) < fn(*at(d))
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
    ths, zs = at(0.5 * (lo + hi))
    values = fn(ths, zs)
    i = int(np.argmin(values))
    if not values[i] < best:
        return None
    return float(ths[i]), float(zs[i]), float(values[i])


def _depth_b(geo: ThreadGeometry, x: np.ndarray, gap: float) -> float:
    """Bolt-side gap ``nut_gap`` [m] at the world point ``x`` over its gradient norm."""
    return gap / _gradient(geo.nut_gap, x)[1]


def _depth_n(geo: ThreadGeometry, pose: Pose, y: np.ndarray, gap: float) -> float:
    """Nut-side gap ``bolt_gap`` [m] at the nut point ``y`` over its gradient norm."""
    return gap / _gradient(geo.bolt_gap, pose.inverse(y))[1]
