"""The seed's contact search: lower, rotate about the first contact, rotate about two.

(docs/design.md §33; Wiedmann & Sturges 2006.)  Poses map bolt-frame points to the nut
(world) frame, ``x = R x_b + t``.

1. *Lower* the bolt along ``-z`` until the meshes touch: conservative advancement on coal's
   mesh distance (each step at most the distance over the normal's ``z`` part), closed by
   bisection to ``TOUCH`` [m].
2. *Rotate about the first contact* ``p1`` about the axis of the load's moment about ``p1``
   until a second contact appears.
3. *Rotate about the two-contact axis* ``p1 p2``, in the sense the load turns the bolt,
   until a third contact appears or the centre of mass stops descending (its height on
   the rotation circle has a closed-form minimum).

In the rotations a new contact is sought farther than ``EXCLUDE · P`` from the pivots, by
the bolt mesh's vertices against the exact nut and the nut mesh's vertices against the
exact bolt (:meth:`Searcher.min_gap`), bisected in the angle; with ``driver="mesh"`` (the
default) coal's distance first advances the rotation (:meth:`Searcher.mesh_rotation`).
Every contact is then refined on the exact surfaces (:func:`refine`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from .._optional import optional_import
from ..errors import InputError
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
"""A new contact lies farther than ``EXCLUDE · P`` from the existing ones (a rolling line
contact of the chamfer on the countersink is one contact, not several)."""
PHI_MAX = math.radians(30.0)
"""Largest rotation of steps 2 and 3 [rad] before the bolt is said to topple."""
NEAR = 3.0
"""Within ``NEAR · P`` of a pivot the mesh-driven rotation uses the vertex test, beyond it
coal (the meshes next to a near-conformal pivot lie within the chordal bound of the nut)."""
MESH_STEPS = 2000
"""Most conservative-advancement steps of one mesh-driven rotation."""
ANGLE_TOL = 1e-8
"""Bisection tolerance of the rotation angles [rad]: a contact angle is the first multiple of
it at which the vertex test touches (:func:`_grid_bisect`), whichever driver bracketed it."""
LINE_SPAN = math.radians(5.0)
"""A contact whose gap stays within ``LINE_TOL`` over ``±LINE_SPAN`` along the helix is a line."""
LINE_TOL = 2e-7
LIPSCHITZ = 2.5
"""Bound on the gradient norm of the gap functions (``√(1 + 3)`` on the 60° flanks, plus
the helix's small ``θ`` term): the culling of :meth:`Searcher.candidates`."""


def start_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R = Rx(roll) Ry(pitch) Rz(yaw)``: yaw turns the bolt about its own axis, then it tilts."""
    return Rotation.from_euler("XYZ", [roll, pitch, yaw]).as_matrix()


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix by ``angle`` [rad] about the unit ``axis``."""
    return Rotation.from_rotvec(np.asarray(axis) * angle).as_matrix()


@dataclass(frozen=True)
class ThreadContact:
    """One bolt–nut contact.

    Attributes
    ----------
    point
        Contact point (world = nut frame) [m], shape ``(3,)``: the exact bolt-surface point.
    normal
        Unit normal into the bolt (the force the nut exerts points along it), shape ``(3,)``.
    kind
        ``face``, ``edge`` (a crest, root, chamfer or rim edge of either solid) or ``line``
        (the gap stays zero along the helix: coaxial flanks).
    bolt_feature, nut_feature
        The surface pieces touching (e.g. ``bolt_flank``, ``nut_countersink``).
    depth
        Depth of intersection [m] at the found pose: minus the least signed gap of the
        exact surfaces over its gradient's norm, i.e. the overlap along the normal to first
        order (positive: penetrating).
    mesh_point, mesh_normal
        The mesh's estimate before the exact refinement (world) [m], shape ``(3,)``.
    """

    point: np.ndarray
    normal: np.ndarray
    kind: str
    bolt_feature: str
    nut_feature: str
    depth: float
    mesh_point: np.ndarray
    mesh_normal: np.ndarray

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {
            "point": self.point.tolist(),
            "normal": self.normal.tolist(),
            "kind": self.kind,
            "bolt_feature": self.bolt_feature,
            "nut_feature": self.nut_feature,
            "depth": self.depth,
        }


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


def _affine(x: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x Aᵀ + b`` by elementwise products (no BLAS threads for ``(n, 3)`` arrays)."""
    x = np.asarray(x, dtype=float)
    return x[..., 0, None] * A[:, 0] + x[..., 1, None] * A[:, 1] + x[..., 2, None] * A[:, 2] + b


@dataclass(frozen=True)
class Pose:
    """A bolt pose: ``x = R x_b + t``."""

    R: np.ndarray
    t: np.ndarray

    def apply(self, xb: np.ndarray) -> np.ndarray:
        """World coordinates of bolt-frame points ``(..., 3)``."""
        return _affine(xb, self.R, self.t)

    def inverse(self, x: np.ndarray) -> np.ndarray:
        """Bolt-frame coordinates of world points ``(..., 3)``."""
        return _affine(np.asarray(x) - self.t, self.R.T, np.zeros(3))

    def rotated(self, centre: np.ndarray, axis: np.ndarray, angle: float) -> Pose:
        """The pose turned by ``angle`` about the line through ``centre`` along ``axis``."""
        Q = axis_rotation(axis, angle)
        return Pose(Q @ self.R, centre + Q @ (self.t - centre))

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"R": self.R.tolist(), "t": self.t.tolist()}


@dataclass
class SearchStage:
    """One stage of the search: the pose reached and its contacts."""

    name: str
    pose: Pose
    contacts: list[ThreadContact]
    com: np.ndarray
    angle: float = 0.0
    com_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


class Searcher:
    """The meshes and queries of one thread pair.

    Parameters
    ----------
    geo
        The pair.
    deflection_deg
        Angular deflection of both meshes [deg].
    driver
        ``"mesh"`` (default): coal's mesh distance drives the rotations of steps 2 and 3
        until the meshes are within :attr:`chord` of a new contact, and the exact solids
        finish; ``"exact"``: the vertex test against the exact solids drives them
        throughout.  Both give the same contact angles, poses and contacts.
    """

    def __init__(
        self, geo: ThreadGeometry, deflection_deg: float = DEFLECTION_DEG, driver: str = "mesh"
    ) -> None:
        if driver not in DRIVERS:
            raise InputError("driver", "unknown contact-search driver", driver, list(DRIVERS))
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

    def rotate_until_contact(
        self,
        pose: Pose,
        centre: np.ndarray,
        axis: np.ndarray,
        limit: float,
        avoid: list[np.ndarray],
    ) -> tuple[float, Pose] | None:
        """Smallest angle in ``(0, limit]`` at which a new contact appears, or ``None``.

        With the ``mesh`` driver, :meth:`mesh_rotation` first turns the bolt to the angle at
        which the meshes come within :attr:`chord` of a new contact (none: ``None``); the
        exact vertex test then finishes from there.
        """
        start = 0.0
        if self.driver == "mesh":
            clear, _ = self.mesh_rotation(pose, centre, axis, limit, avoid, find_touch=False)
            if clear is None:
                return None
            start = clear
        return self._exact_rotation(pose, centre, axis, limit, avoid, start)

    def mesh_rotation(
        self,
        pose: Pose,
        centre: np.ndarray,
        axis: np.ndarray,
        limit: float,
        avoid: list[np.ndarray],
        find_touch: bool = True,
    ) -> tuple[float | None, float | None]:
        """The mesh-driven part of a rotation: ``(clear, touch)`` angles [rad].

        The bolt cells whose bounding spheres lie beyond ``NEAR · P`` of the pivots are the
        *far* part: coal's distance ``d`` of those cells to the nut mesh
        (:meth:`mesh_distance`) certifies a window of ``(d - 2 chord) / reach`` rad
        (``reach`` the largest distance of a cell sphere's points from ``centre``) in which
        no exact contact can appear there, until ``d <= 4 chord``.  The points of the other
        cells (bolt points and nut points within those cells' spheres' extent from the
        pivots) beyond ``EXCLUDE · P`` get the vertex test.  ``clear``: the last angle
        certified on both; ``None`` when everything stays clear up to ``limit``.  ``touch``
        (only with ``find_touch``): when coal stopped the advance, the angle at which the far
        meshes touch (``d <= TOUCH``), else ``None``.  No far cell: ``(0, None)``.
        """
        geo = self.geo
        cells = self.bolt.cells
        self.mesh_steps = 0
        piv_b = [pose.inverse(p) for p in avoid]
        far = np.ones(len(cells), dtype=bool)
        rings = []
        for p in piv_b:  # the pivots' cells, and how far their points reach from the pivot
            near = np.linalg.norm(cells.centres - p, axis=1) - cells.radii <= NEAR * geo.pitch
            far &= ~near
            extent = [
                float(np.max(np.linalg.norm(cells.points[k] - p, axis=1)))
                for k in np.flatnonzero(near)
            ]
            rings.append(max(extent, default=0.0))
        far_ids = np.flatnonzero(far)
        if not len(far_ids):
            return 0.0, None
        spheres = pose.apply(cells.centres) - centre
        reach = float(np.max(np.linalg.norm(spheres, axis=1) + cells.radii))
        margin = 2.0 * self.chord

        def distance(phi: float) -> float:
            return self.mesh_distance(pose.rotated(centre, axis, phi), far_ids)[0]

        d = distance(0.0)
        if d <= 2.0 * margin and not find_touch:  # coal cannot certify any of it
            return 0.0, None

        def near_of(x: np.ndarray, radii: list[float]) -> np.ndarray:
            out = np.zeros(len(x), dtype=bool)
            for p, r in zip(piv_b, radii, strict=True):
                out |= np.linalg.norm(x - p, axis=1) <= r
            return out

        inner = [EXCLUDE * geo.pitch] * len(piv_b)
        ib = np.flatnonzero(near_of(self._bolt_points, rings) & ~near_of(self._bolt_points, inner))
        nut_b = pose.inverse(self._nut_inner)  # static nut points in the start's bolt frame
        in_ = np.flatnonzero(near_of(nut_b, rings) & ~near_of(nut_b, inner))
        coarse = geo.pitch / 40 / reach
        rho_b, rho_n = _axis_distance(
            pose.apply(self._bolt_points[ib]), self._nut_inner[in_], centre=centre, axis=axis
        )
        span = geo.pitch / 4 / reach  # the near points are culled per window, as in the exact test
        ref, sub = -math.inf, (ib, in_)

        def near_gap(phi: float) -> float:
            nonlocal ref, sub
            at = pose.rotated(centre, axis, phi)
            if not ref <= phi < ref + span:
                ref = phi
                gb = geo.nut_gap(at.apply(self._bolt_points[ib]))
                gn = geo.bolt_gap(at.inverse(self._nut_inner[in_]))
                sub = (ib[gb <= LIPSCHITZ * rho_b * span], in_[gn <= LIPSCHITZ * rho_n * span])
            return self.min_gap(at, [], sub)[0]

        phi, clear, window = 0.0, 0.0, -1.0
        for _ in range(MESH_STEPS):
            self.mesh_steps += 1
            if phi >= window:
                d = d if phi == 0.0 else distance(phi)
                if d <= 2.0 * margin:  # the far meshes come close: the exact test takes over
                    if not find_touch:
                        return clear, None
                    touch = phi
                    for _ in range(MESH_STEPS):
                        if d <= TOUCH or touch >= limit:
                            break
                        touch = min(touch + d / reach, limit)
                        d = distance(touch)
                    return clear, (touch if d <= TOUCH else None)
                window = phi + (d - margin) / reach
            g = near_gap(phi)
            if g <= 0.0:  # a contact near the pivots: the exact test takes over
                return clear, None
            clear = phi
            if phi >= limit:
                return None, None
            phi = min(phi + max(0.5 * g / reach, coarse), window, limit, ref + span)
        return clear, None

    def _exact_rotation(
        self,
        pose: Pose,
        centre: np.ndarray,
        axis: np.ndarray,
        limit: float,
        avoid: list[np.ndarray],
        start: float = 0.0,
    ) -> tuple[float, Pose] | None:
        """The vertex test's first contact angle in ``[start, limit]``, or ``None``."""
        reach = float(np.max(np.linalg.norm(pose.apply(self.bolt.vertices) - centre, axis=1)))
        coarse = self.geo.pitch / 40 / reach  # no feature is thinner than P/40 of motion
        rho_b, rho_n = self._radii(pose, centre, axis)
        window = self.geo.pitch / 4 / reach  # the candidates are re-culled every window
        ref, sub = -math.inf, (np.zeros(0, int), np.zeros(0, int))

        def recull(phi: float) -> None:
            nonlocal ref, sub
            ref = phi
            sub = self.candidates(pose.rotated(centre, axis, phi), rho_b * window, rho_n * window)

        def gap(phi: float) -> float:
            return self.min_gap(pose.rotated(centre, axis, phi), avoid, sub)[0]

        phi = start
        recull(phi)
        g = gap(phi)
        if g <= 0.0:
            return phi, pose.rotated(centre, axis, phi)
        while phi < limit:
            step = max(0.5 * g / reach, coarse)
            if phi + step > ref + window:
                recull(phi)
            nxt = min(phi + step, limit, ref + window)
            g_next = gap(nxt)
            if g_next <= 0.0:
                hi = _grid_bisect(gap, phi, nxt, ANGLE_TOL)
                return hi, pose.rotated(centre, axis, hi)
            phi, g = nxt, g_next
        return None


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


def refine(
    geo: ThreadGeometry,
    pose: Pose,
    guess: np.ndarray,
    guess_normal: np.ndarray | None = None,
) -> ThreadContact:
    """The exact contact near the world point ``guess`` at ``pose``.

    Two local solves, Nelder–Mead on surface parameters ``(r θ, z)``: the least nut gap over
    the exact bolt surface and the least bolt gap over the exact nut surface.  The smaller
    gives the point and minus it the depth; the normal is the gradient of the other solid's
    gap (central differences), into the bolt.  A point on a kink of its own surface makes an
    ``edge`` contact; a gap that stays flat along the helix a ``line`` contact.
    """
    P = geo.pitch
    xb0 = pose.inverse(guess)
    tb0 = np.array([math.atan2(xb0[1], xb0[0]), xb0[2]])
    tn0 = np.array([math.atan2(guess[1], guess[0]), guess[2]])
    rb, rn = max(math.hypot(xb0[0], xb0[1]), 1e-4), max(math.hypot(guess[0], guess[1]), 1e-4)

    reach = 0.5 * EXCLUDE * P  # stay near the guess: other contacts lie farther away

    def bolt_side(s: np.ndarray) -> float:
        th, z = s[0] * P / rb, s[1] * P
        z = min(max(z, 0.0), geo.length)
        x = pose.apply(geo.bolt_point(th, z))
        far = max(float(np.linalg.norm(x - guess)) - reach, 0.0)
        return float(geo.nut_gap(x)) + 1e3 * far

    def nut_side(s: np.ndarray) -> float:
        th, z = s[0] * P / rn, s[1] * P
        z = min(max(z, -geo.height), 0.0)
        x = geo.nut_point(th, z)
        far = max(float(np.linalg.norm(x - guess)) - reach, 0.0)
        return float(geo.bolt_gap(pose.inverse(x))) + 1e3 * far

    opts = {"xatol": 1e-7, "fatol": 1e-12, "maxiter": 400}
    sb0 = np.array([tb0[0] * rb / P, tb0[1] / P])
    sn0 = np.array([tn0[0] * rn / P, tn0[1] / P])
    best_b = minimize(  # type: ignore[call-overload]
        bolt_side, sb0, method="Nelder-Mead", options={**opts, "initial_simplex": _simplex(sb0)}
    )
    best_n = minimize(  # type: ignore[call-overload]
        nut_side, sn0, method="Nelder-Mead", options={**opts, "initial_simplex": _simplex(sn0)}
    )
    th_b, z_b = best_b.x[0] * P / rb, min(max(best_b.x[1] * P, 0.0), geo.length)
    th_n, z_n = best_n.x[0] * P / rn, min(max(best_n.x[1] * P, -geo.height), 0.0)
    xb = geo.bolt_point(th_b, z_b)
    xn = geo.nut_point(th_n, z_n)
    bf, b_edge = geo.bolt_feature(xb, 1e-8)
    nf, n_edge = geo.nut_feature(xn, 1e-8)
    on_bolt = best_b.fun <= best_n.fun
    gap = float(min(best_b.fun, best_n.fun))
    gb, scale_b = _gradient(geo.bolt_gap, xb)
    bolt_normal = -(pose.R @ gb)  # into the bolt
    if n_edge and not b_edge:
        # a nut edge (crest, crease, rim) on a bolt face: the bolt face's normal
        point, normal, kind, scale = xn, bolt_normal, "edge", scale_b
        on_bolt = False
    else:
        point = pose.apply(xb) if on_bolt else xn
        normal, scale = _gradient(geo.nut_gap, point)
        if not on_bolt:
            scale = scale_b
        kind = "edge" if (b_edge or n_edge) else "face"
        if b_edge and n_edge:
            both = normal + bolt_normal
            normal = both / max(float(np.linalg.norm(both)), 1e-300)
    # the gap functions are radial (or axial) differences: over |∇g| they are, to first
    # order, the Euclidean gap along the normal
    depth = -gap / max(scale, 1e-300)
    if kind == "face" and on_bolt and line_direction(geo, pose, th_b, z_b, gap) is not None:
        kind = "line"
    mesh_normal = normal if guess_normal is None else guess_normal
    return ThreadContact(point, normal, kind, bf, nf, depth, np.asarray(guess), mesh_normal)


def line_direction(
    geo: ThreadGeometry, pose: Pose, theta: float, z: float, gap: float
) -> float | None:
    """``dz/dθ`` of the bolt curve along which the gap stays flat, or ``None``.

    Tried along the helix (``dz/dθ = k L / 2π``: coaxial flanks) and the circle
    (``dz/dθ = 0``: a coaxial chamfer on the circular edge where the countersink cuts the
    nut crest): flat when the gap at ``±LINE_SPAN`` differs from ``gap`` by at most
    ``LINE_TOL``.
    """
    for slope in (geo.hand * geo.lead / (2 * math.pi), 0.0):
        flat = True
        for sgn in (-1.0, 1.0):
            th = theta + sgn * LINE_SPAN
            zz = min(max(z + sgn * slope * LINE_SPAN, 0.0), geo.length)
            value = float(geo.nut_gap(pose.apply(geo.bolt_point(th, zz))))
            flat = flat and abs(value - gap) <= LINE_TOL
        if flat:
            return slope
    return None


def _simplex(s0: np.ndarray) -> np.ndarray:
    h = 0.02
    return np.array([s0, s0 + np.array([h, 0.0]), s0 + np.array([0.0, h])])


def _gradient(f, x: np.ndarray, h: float = 1e-9) -> tuple[np.ndarray, float]:
    """Unit gradient of ``f`` at ``x`` (central differences) and its norm."""
    g = np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        g[i] = (float(f(x + e)) - float(f(x - e))) / (2 * h)
    n = float(np.linalg.norm(g))
    return (g / n, n) if n > 0 else (np.array([0.0, 0.0, 1.0]), 1.0)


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
