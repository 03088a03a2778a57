"""The meshes of one thread pair and their queries: coal distance, lowering, vertex gaps.

(docs/design.md §33.)  The bolt mesh is split into cells with their own coal models; the
vertex test evaluates each solid's mesh points (plus the exact crease points the meshes
miss) against the other solid's exact signed gap function.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from .._optional import optional_import
from ..errors import InputError
from .contact import Pose
from .geometry import ThreadGeometry
from .mesh import (
    DEFLECTION_DEG,
    ThreadMesh,
    bolt_mesh,
    mesh_length,
    nut_mesh,
    nut_outer_radius,
)

DRIVERS = ("mesh", "exact")
"""Who drives the rotations: coal's mesh distance (closed on the exact solids) or the
vertex test against the exact solids alone."""
TOUCH = 1e-8
"""Mesh distance [m] at which the lowering stops (contact)."""
EXCLUDE = 1.5
"""The ``pivot="fixed"`` rule: a new contact lies farther than ``EXCLUDE · P``
from the existing ones."""
PIVOTS = ("fixed", "roll")
"""How the rotations treat their pivots: rolling (the default: the pivots stay on the exact
surfaces and new contacts are distinct local minima of the exact gap) or fixed (the seed's
tessellated procedure: new contacts beyond ``EXCLUDE · P``, the pivots' neighbourhoods'
penetration ignored)."""
PHI_MAX = math.radians(30.0)
"""Largest rotation of steps 2 and 3 [rad] before the bolt is said to topple."""
ANGLE_TOL = 1e-8
"""Bisection tolerance of the rotation angles [rad]: a contact angle is the first multiple of
it at which the vertex test touches (:func:`_grid_bisect`), whichever driver bracketed it."""
LIPSCHITZ = 2.5
"""Bound on the gradient norm of the gap functions (``√(1 + 3)`` on the 60° flanks, plus
the helix's small ``θ`` term): the culling of :meth:`Searcher.candidates`."""


def crease_points(
    geo: ThreadGeometry, theta: np.ndarray, z0: float, z1: float, nut: bool
) -> np.ndarray:
    """Exact points of the crease where the countersink (``nut``) or chamfer meets the thread.

    The mesh's vertices miss these curves (they cross the helical rows), so the vertex
    tests add them: sign changes of ``cone - thread`` on a fine ``z`` grid per ``θ``,
    interpolated linearly (both pieces are linear in ``z`` between profile kinks).
    """
    if z1 - z0 <= 0.0:
        return np.zeros((0, 3))
    z = np.linspace(z0, z1, 801)
    TH, Z = np.meshgrid(theta, z, indexing="ij")
    if nut:
        thread = np.maximum(geo._tri(geo.helical(TH, Z)), geo.size.d1 / 2) + geo.EI / 2
        cone = geo.countersink / 2 + Z * math.tan(geo.countersink_angle / 2)
    else:
        s = geo.size
        thread = np.clip(geo._tri(geo.helical(TH, Z)), s.d3 / 2, s.d / 2) + geo.es / 2
        cone = geo.r_tip + Z * math.tan(geo.chamfer_angle)
    f = cone - thread
    i, j = np.nonzero(np.sign(f[:, :-1]) != np.sign(f[:, 1:]))
    w = f[i, j] / (f[i, j] - f[i, j + 1])
    zc = z[j] + w * (z[j + 1] - z[j])
    th = theta[i]
    r = geo.nut_radius(th, zc) if nut else geo.bolt_radius(th, zc)
    return np.column_stack([r * np.cos(th), r * np.sin(th), zc])


class ThreadQueries:
    """The meshes of one thread pair and the queries on them.

    Parameters: see :class:`~.search.Searcher`.
    """

    def __init__(
        self,
        geo: ThreadGeometry,
        deflection_deg: float = DEFLECTION_DEG,
        driver: str = "mesh",
        pivot: str = "roll",
    ) -> None:
        if driver not in DRIVERS:
            raise InputError("driver", "unknown contact-search driver", driver, list(DRIVERS))
        if pivot not in PIVOTS:
            raise InputError("pivot", "unknown pivot rule", pivot, list(PIVOTS))
        self.pivot = pivot
        self.geo = geo
        self.bolt: ThreadMesh = bolt_mesh(geo, deflection_deg)
        self.nut: ThreadMesh = nut_mesh(geo, deflection_deg)
        with optional_import("coal", "thread collision queries", extra="thread"):
            import coal  # type: ignore[import-untyped]
        self._coal = coal
        self._request, self._identity = coal.DistanceRequest(), coal.Transform3s()
        r_out = float(np.max(np.hypot(self.nut.vertices[:, 0], self.nut.vertices[:, 1])))
        inner = self.nut.vertices[
            np.hypot(self.nut.vertices[:, 0], self.nut.vertices[:, 1]) < r_out - 1e-9
        ]
        theta = 2 * math.pi * np.arange(4 * 360) / (4 * 360)
        sink = crease_points(geo, theta, geo.countersink_depth, 0.0, nut=True)
        cham = crease_points(geo, theta, 0.0, geo.chamfer, nut=False)
        self._nut_inner = np.vstack([inner, sink])
        self._bolt_points = np.vstack([self.bolt.vertices, cham])
        self.driver = driver
        self._gaps_memo: tuple | None = None
        meshed = replace(geo, length=mesh_length(geo))
        self.chord = _deviation(self.bolt, meshed.bolt_gap, math.inf) + _deviation(
            self.nut, geo.nut_gap, nut_outer_radius(geo) - 1e-6
        )
        """Bound [m] on how far the two meshes' separation differs from the exact one: the
        largest deviation of the facet centres and edge midpoints of both meshes (the nut's
        bore, not its outer wall) from the exact surfaces."""

    # ----- coal -----------------------------------------------------------------------
    def mesh_distance(
        self, pose: Pose, cells: Sequence[int] | np.ndarray | None = None
    ) -> tuple[float, np.ndarray, np.ndarray, int, int]:
        """Coal distance of the meshes: ``(d, bolt point, nut point, bolt facet, nut facet)``.

        One query per bolt cell (``cells``: their indices, default all) against the nut,
        the bolt placed by a ``Transform3s``, all filling one ``DistanceResult``: coal keeps
        the least distance found so far and each cell's traversal prunes the bounding
        volumes farther than it, so the whole costs about one query of the two meshes.
        ``d = inf`` (and NaN points) for no cells.
        """
        coal = self._coal
        bolt, nut = self.bolt.cells, self.nut.cells
        tf = coal.Transform3s(pose.R, pose.t)
        res = coal.DistanceResult()
        best, cell = math.inf, -1
        for k in range(len(bolt)) if cells is None else cells:
            coal.distance(bolt.models[k], tf, nut.models[0], self._identity, self._request, res)
            if res.min_distance < best:
                best, cell = float(res.min_distance), int(k)
        if cell < 0:
            return math.inf, np.full(3, np.nan), np.full(3, np.nan), -1, -1
        return (
            best,
            np.array(res.getNearestPoint1()),
            np.array(res.getNearestPoint2()),
            int(bolt.faces[cell][res.b1]),
            int(nut.faces[0][res.b2]),
        )

    def nut_normal(self, tri: int, point: np.ndarray) -> np.ndarray:
        """Facet normal of nut triangle ``tri``, oriented out of the nut material."""
        n = self.nut.normals[tri]
        if float(self.geo.nut_gap(point + 1e-7 * n)) < float(self.geo.nut_gap(point - 1e-7 * n)):
            n = -n
        return n

    # ----- step 1 ---------------------------------------------------------------------
    def lower(self, R: np.ndarray, offset: np.ndarray, depth: float | None = None) -> Pose | None:
        """Lower the bolt (orientation ``R``, tip at lateral ``offset``) to the first contact.

        coal's mesh distance drives the approach (steps of ``d / max(|n_z|, 1/4)``) while the
        meshes are more than ``P/5`` apart; the vertex test against the exact solids
        (:meth:`min_gap`, on the points :meth:`candidates` keeps within ``P/4`` of travel)
        closes it by bisection to ``TOUCH``.  ``depth`` [m]: start with the tip's centre at
        ``z = -depth`` inside the nut instead of above it (the bolt must be clear there).
        ``None``: the bolt passes through the nut without touching.

        Raises
        ------
        InputError
            ``start.depth``: the bolt overlaps the nut at the starting depth.
        """
        geo = self.geo
        low = float(np.min((self.bolt.vertices @ R.T)[:, 2]))
        floor = -geo.height - low
        z = geo.pitch - low if depth is None else -depth
        window = geo.pitch / 4
        ref, sub = math.inf, (np.zeros(0, int), np.zeros(0, int))

        def at(height: float) -> Pose:
            return Pose(R, np.array([offset[0], offset[1], height]))

        def gap(height: float) -> float:
            # the culled points are clear by LIPSCHITZ (window - travel from ref) at least
            nonlocal ref, sub
            if abs(height - ref) > window / 2:
                ref = height
                sub = self.candidates(at(height), window, window)
            bound = LIPSCHITZ * (window - abs(height - ref))
            return min(self.min_gap(at(height), [], sub)[0], bound)

        for _ in range(200 if depth is None else 0):
            d, pb, pn, _, _ = self.mesh_distance(at(z))
            if d <= 0.2 * geo.pitch:
                break
            nz = abs(float(pb[2] - pn[2])) / d
            z_new = z - d / max(nz, 0.25)
            if self.mesh_distance(at(z_new))[0] <= 0.0:
                break
            z = z_new
            if z < floor:
                return None
        # close approach on the exact solids
        hi = z
        g = gap(hi)
        lo = hi
        if g <= 0.0:
            if depth is not None:
                raise InputError("start.depth", "the bolt overlaps the nut at this depth", depth)
            hi = lo + geo.pitch
        else:
            while True:
                z_new = hi - max(0.4 * g, TOUCH)
                if z_new < floor:
                    return None
                g_new = gap(z_new)
                if g_new <= 0.0:
                    lo = z_new
                    break
                hi, g = z_new, g_new
        return at(_bisect(gap, lo, hi, TOUCH))

    # ----- steps 2 and 3 --------------------------------------------------------------
    def min_gap(
        self,
        pose: Pose,
        avoid: list[np.ndarray],
        subset: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[float, np.ndarray, str]:
        """Least exact gap of mesh vertices far from ``avoid`` (world points).

        Returns ``(gap, world point, "bolt" | "nut")``: bolt vertices against the exact
        nut and nut vertices against the exact bolt.  ``subset``: indices of the bolt and
        nut points to test (:meth:`candidates`); default all.
        """
        rho = EXCLUDE * self.geo.pitch
        bp, npts = self._bolt_points, self._nut_inner
        if subset is not None:
            bp, npts = bp[subset[0]], npts[subset[1]]
        vb = pose.apply(bp)
        vb = vb[vb[:, 2] < self.geo.pitch]
        vn = npts
        if len(vb):
            vn = vn[vn[:, 2] > float(np.min(vb[:, 2])) - self.geo.pitch]
        for p in avoid:
            vb = vb[np.linalg.norm(vb - p, axis=1) > rho]
            vn = vn[np.linalg.norm(vn - p, axis=1) > rho]
        gb = self.geo.nut_gap(vb) if len(vb) else np.array([np.inf])
        gn = self.geo.bolt_gap(pose.inverse(vn)) if len(vn) else np.array([np.inf])
        ib, in_ = int(np.argmin(gb)), int(np.argmin(gn))
        if not (len(vb) or len(vn)):
            return math.inf, np.full(3, np.nan), "bolt"
        if gb[ib] <= gn[in_]:
            return float(gb[ib]), vb[ib], "bolt"
        return float(gn[in_]), vn[in_], "nut"

    def candidates(
        self, pose: Pose, move_b: np.ndarray | float, move_n: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the points that can reach contact within a motion window.

        ``move_b`` / ``move_n`` bound how far each bolt / nut point (or all) moves relative
        to the other solid in the window [m].  The gap functions are Lipschitz with
        constant below :data:`LIPSCHITZ` (flank slope ``√3``), so a point whose gap at
        ``pose`` exceeds ``LIPSCHITZ · move`` stays clear in the whole window.
        """
        gb = self.geo.nut_gap(pose.apply(self._bolt_points))
        gn = self.geo.bolt_gap(pose.inverse(self._nut_inner))
        return (
            np.flatnonzero(gb <= LIPSCHITZ * np.asarray(move_b)),
            np.flatnonzero(gn <= LIPSCHITZ * np.asarray(move_n)),
        )

    def _radii(self, pose: Pose, centre: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, ...]:
        """Distances of the bolt (world) and nut points from the rotation axis [m]."""
        return _axis_distance(
            pose.apply(self._bolt_points), self._nut_inner, centre=centre, axis=axis
        )

    def _gaps(
        self, pose: Pose, subset: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``(k, 3)`` and exact gaps ``(k,)`` of the (subset of) test points.

        The last call's answer is kept: a roll's closed pose is tested next at once.
        """
        memo = self._gaps_memo
        if memo is not None and memo[0] is pose and memo[1] is subset:
            return memo[2]
        out = self._gaps_at(pose, subset)
        self._gaps_memo = (pose, subset, out)
        return out

    def _gaps_at(
        self, pose: Pose, subset: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray]:
        bp, npts = self._bolt_points, self._nut_inner
        if subset is not None:
            bp, npts = bp[subset[0]], npts[subset[1]]
        vb = pose.apply(bp)
        gb = self.geo.nut_gap(vb)
        gn = self.geo.bolt_gap(pose.inverse(npts))
        return np.vstack([vb, npts]).reshape(-1, 3), np.concatenate([gb, gn])


def _axis_distance(
    *points: np.ndarray, centre: np.ndarray, axis: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Distances [m] of each ``(n, 3)`` array of world points from the line ``centre + s axis``."""
    out = []
    for x in points:
        v = x - centre
        out.append(np.linalg.norm(v - np.outer(v @ axis, axis), axis=1))
    return tuple(out)


def _deviation(mesh: ThreadMesh, gap, r_max: float) -> float:
    """Largest ``|gap|`` [m] at the facet centres and edge midpoints within radius ``r_max``."""
    v = mesh.vertices[mesh.faces]
    out = 0.0
    for x in (
        v.mean(axis=1),
        0.5 * (v[:, 0] + v[:, 1]),
        0.5 * (v[:, 1] + v[:, 2]),
        0.5 * (v[:, 0] + v[:, 2]),
    ):
        x = x[np.hypot(x[:, 0], x[:, 1]) < r_max]
        out = max(out, float(np.max(np.abs(gap(x)))))
    return out


def _grid_bisect(gap: Callable[[float], float], outside: float, inside: float, tol: float) -> float:
    """The first multiple of ``tol`` in ``(outside, inside]`` at which ``gap <= 0``.

    ``gap(outside) > 0 >= gap(inside)``.  The answer depends on the crossing alone, not on
    the bracket, when ``gap`` changes sign once between the grid points around the bracket
    (else plain :func:`_bisect`): the mesh and exact drivers bracket a contact differently
    and reach the same angle.
    """
    lo, hi = math.floor(outside / tol), math.ceil(inside / tol)
    if lo >= hi or gap(lo * tol) <= 0.0 or gap(hi * tol) > 0.0:
        return _bisect(gap, inside, outside, tol)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if gap(mid * tol) <= 0.0:
            hi = mid
        else:
            lo = mid
    return hi * tol


def _bisect(gap: Callable[[float], float], inside: float, outside: float, tol: float) -> float:
    """Bisect between ``inside`` (``gap <= 0``: touching) and ``outside`` (``gap > 0``) to ``tol``.

    Returns the touching end.
    """
    while abs(outside - inside) > tol:
        mid = 0.5 * (inside + outside)
        if gap(mid) <= 0.0:
            inside = mid
        else:
            outside = mid
    return inside
