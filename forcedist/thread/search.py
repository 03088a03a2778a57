"""The seed's contact search: lower, rotate about the first contact, rotate about two.

(docs/design.md §33; Wiedmann & Sturges 2006.)  Poses map bolt-frame points to the nut
(world) frame, ``x = R x_b + t``.

1. *Lower* the bolt along ``-z`` until the meshes touch (coal's conservative advancement,
   closed by bisection to ``TOUCH`` [m]).
2. *Rotate about the first contact* ``p1`` about the axis of the load's moment about ``p1``
   until a second contact appears.
3. *Rotate about the two-contact axis* ``p1 p2``, in the sense the load turns the bolt,
   until a third contact appears or the centre of mass stops descending (its height on
   the rotation circle has a closed-form minimum).

By default (``pivot="fixed"``) a new contact lies farther than ``EXCLUDE · P`` from fixed
pivots (:meth:`Searcher.min_gap`: mesh vertices against the other exact solid, bisected in
the angle; ``driver="mesh"`` lets coal's distance advance first).  With ``pivot="roll"``
the pivots roll, merge when their valleys do, and a new contact is a distinct local
minimum of the exact gap (:meth:`Searcher.roll_until_contact`).  Every contact is then
refined on the exact surfaces (:func:`refine`).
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
"""The ``pivot="fixed"`` rule: a new contact lies farther than ``EXCLUDE · P``
from the existing ones."""
DISTINCT = 1e-7
"""``δ`` [m] of the rolling search: two local minima of the exact gap are distinct contacts
when the gap rises by at least this between them (:meth:`Searcher.barrier`); ten times
:data:`TOUCH`, a hundred times :data:`ROLL_TOL`."""
ROLL_TOL = 1e-9
"""A rolled pivot's exact gap [m] is closed to within this (:meth:`Searcher.roll`)."""
ROLL_CAP = 1.0 / 40.0
"""Most total twist correction [pitches] of one rolled increment (:meth:`Searcher.roll`)."""
ROLL_ITER = 40
"""Most correction moves of one rolled increment."""
DEPTH_TOL = 1e-6
"""Largest depth of intersection [pitches] a rolling search's contacts may show; a deeper
one is refused (state ``search_failed``), never reported (docs/design.md §33)."""
ROLL_MIN_STEP = 1e-6
"""Smallest rotation increment [rad] tried before a failed roll is reported, or before two
pivots whose valleys merge in every smaller increment are merged into one contact."""
MAX_MERGES = 4
"""Most pivot merges (:meth:`Searcher.merged`) one rolling search may go through before it
is refused (``search_failed``)."""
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
SIDE_H0 = 1.0 / 256.0
"""First step [pitches] of a pivot's nut-side minimum search (:meth:`Searcher.roll`)."""
SIDE_NEAR = 1.0 / 16.0
"""A nut-side minimum farther than this [pitches] from the bolt-side one is another contact."""
SIDE_SWITCHES = 3
"""Most side changes of one pivot in one :meth:`Searcher.roll`."""
SIDE_EDGE_TOL = 1e-8
"""Distance [m] from a kink of a solid's surface within which a pivot lies on its edge."""
FD_AFTER = 3
"""Failed halvings in a row after which :meth:`Searcher.roll` takes its slopes by differences."""
FD_STEP = 1e-8
"""Twist step [m] of those differences (:meth:`Searcher._numeric_rows`)."""
PIVOTS = ("fixed", "roll")
"""How the rotations treat their pivots: fixed (the default: new contacts beyond
``EXCLUDE · P``, the pivots' neighbourhoods' penetration ignored) or rolling (opt-in: new
contacts are distinct local minima of the exact gap)."""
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


@dataclass
class Turn:
    """The end of one rolling rotation (:meth:`Searcher.rotate_until_contact`).

    Attributes
    ----------
    angle
        Total angle turned [rad].
    pose
        The pose reached.
    pivots
        The rolled pivots there (world points) [m].
    point
        The new contact's touching test point (world) [m], or ``None``.
    end
        ``"contact"``, ``"stop"`` (the stop angle, e.g. the centre of mass's lowest point),
        ``"limit"``, ``"merged"`` (two pivots rolled into one valley, also in the smallest
        increment: ``pivots`` are the distinct ones left, every contact found included, and
        the search goes on about them) or ``"failed"`` (the pivots could not be kept in
        contact within :data:`ROLL_TOL`: ``pose`` is the last pose that kept them, not a
        state).
    poses
        The poses passed.
    failure
        Why the rotation failed, or ``""``.
    """

    angle: float
    pose: Pose
    pivots: list[np.ndarray]
    point: np.ndarray | None
    end: str
    poses: list[Pose]
    failure: str = ""


class Searcher:
    """The meshes and queries of one thread pair.

    Parameters
    ----------
    geo
        The pair.
    deflection_deg
        Angular deflection of both meshes [deg].
    driver
        With ``pivot="fixed"``: ``"mesh"`` (default): coal's mesh distance drives the
        rotations of steps 2 and 3 until the meshes are within :attr:`chord` of a new
        contact, and the exact solids finish; ``"exact"``: the vertex test against the
        exact solids drives them throughout.  Both give the same contact angles, poses and
        contacts.  With ``pivot="roll"`` the rotations are always driven by the exact
        vertex test (:meth:`roll_until_contact`; coal drives only the lowering), so
        ``driver`` has no effect there (docs/design.md §33).
    pivot
        ``"fixed"`` (default): the rotations turn about fixed pivots and a new contact lies
        beyond ``EXCLUDE · P`` (the pivots' neighbourhoods may penetrate, by up to tens of
        µm); ``"roll"`` (opt-in): the pivots roll (:meth:`roll_until_contact`), pivots
        whose valleys merge are one contact (:meth:`merged`), and a new contact is a
        distinct local minimum of the exact gap; a start it cannot close within
        ``DEPTH_TOL · P`` is refused (docs/design.md §33).
    """

    def __init__(
        self,
        geo: ThreadGeometry,
        deflection_deg: float = DEFLECTION_DEG,
        driver: str = "mesh",
        pivot: str = "fixed",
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

        Used by the ``pivot="fixed"`` search only (its culling is the ``EXCLUDE · P`` rule);
        the rolling search does not call it.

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

    # ----- the rolling pivot and distinct contacts ------------------------------------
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

    def roll(
        self,
        pose: Pose,
        pivots: list[np.ndarray],
        subset: tuple[np.ndarray, np.ndarray] | None = None,
        polish: bool = False,
    ) -> tuple[Pose, list[np.ndarray], bool]:
        """Re-find the pivots as the lowest points of their valleys and restore contact.

        Each pivot moves to a local minimum of :meth:`surface_gap` near it and then to the
        lowest test point of its valley (:meth:`outside_basins`), if any lies lower, and
        descends again from there.  Its gap ``g_j`` is the exact separation on the side
        that owns the contact: a pivot whose nearby minimum of :meth:`nut_surface_gap` lies
        on a nut edge while the bolt point is on a bolt face (a nut edge on a bolt face, a
        kink of the bolt-side gap) is tracked on the nut surface, the rest on the bolt
        surface; once closed, a side whose minimum lies deeper (over its gradient norm)
        than the tracked one's takes over (at most :data:`SIDE_SWITCHES` times).  The bolt
        is then moved by the least-norm twist ``ξ = (v, L ω)`` that closes every ``g_j`` to
        first order, ``k_j s_j [n_j · v + ω · ((x_j - c) × n_j)] = -g_j`` (``n_j``, ``s_j``:
        the unit gradient, out of the other solid, of the side's gap function at the pivot
        ``x_j`` and its norm; ``c`` the pivots' mean; ``L`` the bolt's half-diagonal;
        :func:`_twisted`).  ``k_j`` is the secant factor of the previous move (the slope the
        gap showed over the slope predicted); a move that does not reduce the largest
        ``|g_j|`` is halved and retried, and after :data:`FD_AFTER` such halvings in a row
        (at an edge across an edge the one-sided gradient is not the slope) the rows are
        taken by differences of the re-found minima (:meth:`_numeric_rows`).  It stops
        when every ``|g_j| <= ROLL_TOL`` and no point of a valley lies lower.  ``subset``:
        the test points (:meth:`candidates`).  ``polish`` (a state's final pose): once
        closed, the minima are re-found with the kink-valley walk (:meth:`surface_min`) and
        the gaps closed again with them.

        Returns ``(pose, pivots (world: the bolt or nut surface point), ok)``; ``ok`` is
        ``False`` when the gaps could not be closed within :data:`ROLL_ITER` moves whose
        lengths ``|ξ|`` sum to at most ``ROLL_CAP · P`` (docs/design.md §33).
        """
        geo = self.geo
        cap = ROLL_CAP * geo.pitch
        L = math.hypot(geo.length, geo.size.d / 2)
        params = [self.bolt_params(pose, p)[0] for p in pivots]
        nparams = [np.array([math.atan2(p[1], p[0]), p[2]]) for p in pivots]
        nut_side = np.zeros(len(pivots), dtype=bool)  # the pivot lies on a nut edge
        switches = np.zeros(len(pivots), dtype=int)
        used = 0.0
        halved, numeric = 0, False  # failed halvings in a row; slopes by differences
        factor = np.ones(len(pivots))
        fine = False  # the minima found with the kink-valley walk
        # the last accepted base: (pose, its gaps, the move ξ, its centre, predicted change)
        last: tuple[Pose, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        for it in range(ROLL_ITER):
            walk = fine or numeric  # the kink-valley walk: a state's end, or slopes by differences
            found = [self.surface_min(pose, float(q[0]), float(q[1]), polish=walk) for q in params]
            nfound: list[tuple[float, float, float] | None] = [
                self.surface_min(pose, float(q[0]), float(q[1]), SIDE_H0 * geo.pitch, True, walk)
                if nut_side[j]
                else None
                for j, q in enumerate(nparams)
            ]
            tracked = [
                nf[2] if nf is not None else f[2] for f, nf in zip(found, nfound, strict=True)
            ]
            deeper = switched = False
            # the valleys' test points: at the first move and once closed (in between the
            # moves are corrections of at most ROLL_CAP P and the pivots stay in them)
            check = it == 0 or max(abs(t) for t in tracked) <= ROLL_TOL
            if check:
                x, g = self._gaps(pose, subset)
                for j, f in enumerate(found):
                    pivot = pose.apply(geo.bolt_point(f[0], f[1]))
                    low = np.flatnonzero(g < tracked[j] - ROLL_TOL)
                    low = low[np.argsort(g[low])][:256]
                    if not len(low):
                        continue
                    inside = ~self.outside_basins(pose, x[low], [pivot])
                    if inside.any():
                        q = self.bolt_params(pose, x[low[int(np.argmax(inside))]])[0]
                        again = self.surface_min(pose, float(q[0]), float(q[1]))
                        if again[2] < tracked[j] - ROLL_TOL:
                            found[j], deeper = again, True
                            nut_side[j], nfound[j] = False, None
                            tracked[j] = again[2]
                # the two-sided separation: a nut edge on a bolt face is a kink of the
                # bolt-side gap and a minimum of the nut-side one; each pivot is tracked on
                # the side whose minimum near it is the deeper (docs/design.md §33)
                for j, f in enumerate(found):
                    if switches[j] >= SIDE_SWITCHES:
                        continue
                    xb = pose.apply(geo.bolt_point(f[0], f[1]))
                    if it == 0 and not nut_side[j]:  # by the features: a nut edge on a bolt face
                        q = np.array([math.atan2(xb[1], xb[0]), xb[2]])
                        nf = self.surface_min(
                            pose, float(q[0]), float(q[1]), SIDE_H0 * geo.pitch, True, walk
                        )
                        y = geo.nut_point(float(nf[0]), float(nf[1]))
                        near = float(np.linalg.norm(y - xb)) <= SIDE_NEAR * geo.pitch
                        b_edge = geo.bolt_feature(pose.inverse(xb), SIDE_EDGE_TOL)[1]
                        n_edge = geo.nut_feature(y, SIDE_EDGE_TOL)[1]
                        if near and n_edge and not b_edge:
                            nparams[j], nfound[j], nut_side[j] = np.array(nf[:2]), nf, True
                            tracked[j] = nf[2]
                        continue
                    held = nfound[j]
                    if held is not None:  # on the nut side
                        y = geo.nut_point(float(held[0]), float(held[1]))
                        flip = _depth_b(geo, xb, f[2]) < _depth_n(geo, pose, y, held[2]) - ROLL_TOL
                    else:
                        q = np.array([math.atan2(xb[1], xb[0]), xb[2]])
                        nf = self.surface_min(
                            pose, float(q[0]), float(q[1]), SIDE_H0 * geo.pitch, True, walk
                        )
                        y = geo.nut_point(float(nf[0]), float(nf[1]))
                        near = float(np.linalg.norm(y - xb)) <= SIDE_NEAR * geo.pitch
                        flip = near and (
                            _depth_n(geo, pose, y, nf[2]) < _depth_b(geo, xb, f[2]) - ROLL_TOL
                        )
                    if flip:
                        nut_side[j] = not nut_side[j]
                        switches[j] += 1
                        switched = True
                        if nut_side[j]:
                            nparams[j], nfound[j], tracked[j] = np.array(nf[:2]), nf, nf[2]
                        else:
                            nfound[j], tracked[j] = None, f[2]
            params = [np.array(f[:2]) for f in found]
            for j, got in enumerate(nfound):
                if got is not None:
                    nparams[j] = np.array(got[:2])
            xs = [
                geo.nut_point(float(nparams[j][0]), float(nparams[j][1]))
                if nut_side[j]
                else pose.apply(geo.bolt_point(float(q[0]), float(q[1])))
                for j, q in enumerate(params)
            ]
            gaps = np.array(tracked)
            worst = float(np.max(np.abs(gaps)))
            if not deeper and not switched and worst <= ROLL_TOL:
                if fine or not polish:
                    return pose, xs, True
                fine, last = True, None  # closed: look again with the valley walk
                continue
            if deeper or switched:
                factor, last = np.ones(len(pivots)), None
            elif last is not None:
                base, g0, xi, c0, pred = last
                if worst >= float(np.max(np.abs(g0))):  # no better: halve the move, retry
                    used -= 0.5 * float(np.linalg.norm(xi))
                    halved += 1
                    if numeric and halved >= FD_AFTER:
                        # the difference rows stall too: were the base's minima its valleys'
                        # lowest points?  The moves' minima, searched again at the base, may
                        # lie lower (a flat valley whose search stalled above its bottom, so
                        # that no move could look better): then the base's gaps were misread,
                        # and the correction starts again from the base with the lower ones
                        reread = self._pivot_gaps(base, params, nparams, nut_side, walk)
                        if np.any(reread < g0 - ROLL_TOL):
                            pose, last, factor, halved = base, None, np.ones(len(pivots)), 0
                            continue
                    if halved >= FD_AFTER and not numeric:
                        # the one-sided gradients mislead (an edge across an edge): from
                        # the base, take the slopes by differences of the re-found minima
                        numeric, halved, last, pose = True, 0, None, base
                        continue
                    last = (base, g0, xi / 2, c0, pred / 2)
                    pose = _twisted(base, xi / 2, L, c0)
                    continue
                halved = 0
                safe = np.where(np.abs(pred) > 0.0, pred, 1.0)
                ratio = np.where(np.abs(pred) > 1e-3 * np.abs(g0).max(), (gaps - g0) / safe, 1.0)
                factor = factor * np.clip(ratio, 0.2, 5.0)
            c = np.mean(xs, axis=0)
            if numeric:
                J = self._numeric_rows(pose, params, nparams, nut_side, c, L, walk)
                factor = np.ones(len(pivots))
            rows = []
            for j, (xq, k) in enumerate(zip(xs, factor, strict=True)):
                if numeric:
                    break
                if nut_side[j]:  # the bolt's gap at the nut point: -s m · (motion there)
                    m, scale = _gradient(geo.bolt_gap, pose.inverse(xq))
                    n = -(pose.R @ m)
                else:
                    n, scale = _gradient(geo.nut_gap, xq)
                rows.append(k * scale * np.concatenate([n, np.cross(xq - c, n) / L]))
            if not numeric:
                J = np.array(rows)
            xi = np.linalg.lstsq(J, -gaps, rcond=None)[0]
            used += float(np.linalg.norm(xi))
            if used > cap and not numeric:  # a near-singular one-sided model: differences
                used -= float(np.linalg.norm(xi))
                numeric, halved, last = True, 0, None
                continue
            if used > cap:
                return pose, xs, False
            last = (pose, gaps, xi, c, J @ xi)
            pose = _twisted(pose, xi, L, c)
        xs = [
            geo.nut_point(float(nparams[j][0]), float(nparams[j][1]))
            if nut_side[j]
            else pose.apply(geo.bolt_point(float(q[0]), float(q[1])))
            for j, q in enumerate(params)
        ]
        return pose, xs, False

    def _numeric_rows(
        self,
        pose: Pose,
        params: list[np.ndarray],
        nparams: list[np.ndarray],
        nut_side: np.ndarray,
        centre: np.ndarray,
        length: float,
        polish: bool,
    ) -> np.ndarray:
        """The twist Jacobian ``(k, 6)`` of the pivots' gaps by forward differences.

        Each pivot's minimum (on its side, as :meth:`roll` finds it: :meth:`surface_min`
        from its parameters) is re-found at the pose moved by each unit twist of ``FD_STEP``
        [m] (``ξ = (v, L ω)`` about ``centre``); the differences over the step are the
        rows.  Used when the one-sided gradients mislead (docs/design.md §33).
        """

        def gaps(at: Pose) -> np.ndarray:
            return self._pivot_gaps(at, params, nparams, nut_side, polish)

        g0 = gaps(pose)
        cols = []
        for k in range(6):
            e = np.zeros(6)
            e[k] = FD_STEP
            cols.append((gaps(_twisted(pose, e, length, centre)) - g0) / FD_STEP)
        return np.column_stack(cols)

    def _pivot_gaps(
        self,
        pose: Pose,
        params: list[np.ndarray],
        nparams: list[np.ndarray],
        nut_side: np.ndarray,
        polish: bool,
    ) -> np.ndarray:
        """Each pivot's gap [m] at ``pose``, shape ``(k,)``.

        The local minimum on the pivot's side (:meth:`roll`), found by :meth:`surface_min`
        from its bolt (or nut) parameters.
        """
        h_nut = SIDE_H0 * self.geo.pitch
        out = []
        for j, q in enumerate(params):
            if nut_side[j]:
                n0, n1 = float(nparams[j][0]), float(nparams[j][1])
                f = self.surface_min(pose, n0, n1, h_nut, True, polish)
            else:
                f = self.surface_min(pose, float(q[0]), float(q[1]), polish=polish)
            out.append(f[2])
        return np.array(out)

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

    def roll_until_contact(
        self,
        pose: Pose,
        pivots: list[np.ndarray],
        axis_of: Callable[[Pose, list[np.ndarray]], tuple[np.ndarray, np.ndarray]],
        limit: float,
        stop_of: Callable[[Pose, np.ndarray, np.ndarray], float] | None = None,
        height_of: Callable[[Pose], float] | None = None,
    ) -> Turn:
        """Turn the bolt about its rolling pivots until a new contact appears.

        ``axis_of(pose, pivots) -> (centre, unit axis)`` gives the rotation axis at a pose
        (the sense is kept continuous); after each increment the pivots roll
        (:meth:`roll`) and the axis moves with them.  A new contact is a test point with
        gap ``<= 0`` outside the pivots' valleys (:meth:`touching`); the increment that
        meets it is bisected to :data:`ANGLE_TOL`.  ``stop_of(pose, centre, axis)``: the
        angle from a pose at which the rotation stops anyway (the centre of mass's lowest
        point about the present axis); ``limit``: the largest total angle [rad].
        ``height_of(pose)``: the height [m] that must descend along the rolled path (the
        centre of mass's): an increment that raises it is halved, and when it still rises
        at :data:`ROLL_MIN_STEP` the rotation ends ``"stop"`` there (the rolled pivots move
        the axis, so the lowest point about one axis is not the lowest point of the path).

        Two pivots whose valleys merge after an increment (:meth:`merged`) are an overshoot
        first: the increment is halved.  If they merge down to :data:`ROLL_MIN_STEP`, or
        the contacts of the end pose merge, the rotation ends ``"merged"`` with the distinct
        pivots left (docs/design.md §33).
        """
        geo = self.geo
        pose, pivots, ok = self.roll(pose, pivots)
        if not ok:
            why = "the pivots could not be brought into contact at the start of the rotation"
            return Turn(0.0, pose, pivots, None, "failed", [pose], why)
        kept = self.merged(pose, pivots)
        if len(kept) < len(pivots):
            return Turn(0.0, pose, kept, None, "merged", [pose])
        centre, axis = axis_of(pose, pivots)
        reach = float(np.max(np.linalg.norm(pose.apply(self.bolt.vertices) - centre, axis=1)))
        reach += geo.pitch
        coarse = geo.pitch / 40 / reach  # no feature is thinner than P/40 of motion
        window, slack = geo.pitch / 4 / reach, geo.pitch / 40
        cb = pose.inverse(pivots[0])
        ref: dict = {}

        def recull(phi: float, at: Pose) -> None:
            c = at.apply(cb)
            rb = np.linalg.norm(at.apply(self._bolt_points) - c, axis=1)
            rn = np.linalg.norm(self._nut_inner - c, axis=1)
            ref.update(
                phi=phi, c=c, sub=self.candidates(at, rb * window + slack, rn * window + slack)
            )

        def test(phi: float, at: Pose, piv: list[np.ndarray]) -> tuple[float, np.ndarray | None]:
            if phi - ref["phi"] > window or np.linalg.norm(at.apply(cb) - ref["c"]) > slack:
                recull(phi, at)
            return self.touching(at, piv, ref["sub"])

        def advance(state: tuple, step: float) -> tuple | None:
            """The state turned by ``step`` and rolled, or ``None`` (the roll failed)."""
            at, piv, c0, a0 = state[:4]
            moved, piv2, ok = self.roll(at.rotated(c0, a0, step), piv, ref["sub"])
            if not ok:
                return None
            if len(self.merged(moved, piv2)) < len(piv2):  # no axis through merged pivots
                return moved, piv2, c0, a0, True
            c1, a1 = axis_of(moved, piv2)
            return moved, piv2, c1, (a1 if float(a1 @ a0) >= 0.0 else -a1), False

        def failed(state: tuple, phi: float, step: float) -> Turn:
            why = (
                f"the pivots could not be kept within {ROLL_TOL:.0e} m of contact by twist "
                f"corrections of at most {ROLL_CAP:g} P per increment (after {phi:.4g} rad, "
                f"increments down to {step:.1e} rad)"
            )
            return Turn(phi, state[0], state[1], None, "failed", poses, why)

        def merges(trial: tuple | None) -> bool:
            return trial is not None and trial[4]

        def merged_turn(angle: float, trial: tuple) -> Turn:
            """The turn ending ``"merged"`` at ``trial``'s pose, its distinct pivots kept."""
            poses.append(trial[0])
            return Turn(angle, trial[0], self.merged(trial[0], trial[1]), None, "merged", poses)

        def end_turn(angle: float, at: Pose, piv: list[np.ndarray], point, end: str) -> Turn:
            """The turn's end, or ``"merged"`` when its contacts merged at the end pose."""
            every = [*piv] if point is None else [*piv, point]
            kept = self.merged(at, every)
            if len(kept) < len(every):
                return Turn(angle, at, kept, None, "merged", poses)
            return Turn(angle, at, piv, point, end, poses)

        def settle(state: tuple) -> tuple[Pose, list[np.ndarray]]:
            """The end pose with its pivots closed on the valley walk (or as it was)."""
            at, piv, ok = self.roll(state[0], state[1], ref["sub"], polish=True)
            return (at, piv) if ok else (state[0], state[1])

        state = (pose, pivots, centre, axis, False)
        recull(0.0, pose)
        phi = 0.0
        poses = [pose]
        g, point = test(phi, pose, pivots)
        if point is not None:
            at, piv, ok = self.roll(pose, [*pivots, point], ref["sub"], polish=True)
            if not ok:
                at, piv = pose, [*pivots, point]
            poses[:] = [at]
            return end_turn(0.0, at, piv[:-1], piv[-1], "contact")
        ceiling = math.inf  # the increment that last had to be halved for the height
        while phi < limit - 1e-15:
            step = min(max(0.5 * g / reach, coarse), limit - phi, ceiling)
            stop = math.inf if stop_of is None else stop_of(state[0], state[2], state[3])
            ending = stop <= step
            step = min(step, stop)
            h0 = math.inf if height_of is None else height_of(state[0])

            def rises(trial: tuple, h0: float = h0) -> bool:
                return height_of is not None and height_of(trial[0]) > h0

            trial = advance(state, step)
            # a smaller increment rolls less (a merge may be an overshoot, and a rise of
            # the centre of mass means its lowest point on the path lies within the step)
            while (trial is None or merges(trial) or rises(trial)) and step > ROLL_MIN_STEP:
                step, ending = 0.5 * step, False
                ceiling = step if trial is not None and rises(trial) else ceiling
                trial = advance(state, step)
            if trial is None:
                return failed(state, phi, step)
            if merges(trial):
                return merged_turn(phi + step, trial)
            if rises(trial):  # the path's lowest point, to within ROLL_MIN_STEP
                return end_turn(phi, *settle(state), None, "stop")
            g_t, point = test(phi + step, trial[0], trial[1])
            if point is not None:
                lo, hi, hit = 0.0, step, (trial, point)
                while hi - lo > ANGLE_TOL:
                    mid = 0.5 * (lo + hi)
                    t_mid = advance(state, mid)
                    if t_mid is None:
                        return failed(state, phi, mid)
                    if merges(t_mid):
                        return merged_turn(phi + mid, t_mid)
                    _, p_m = test(phi + mid, t_mid[0], t_mid[1])
                    if p_m is not None:
                        hi, hit = mid, (t_mid, p_m)
                    else:
                        lo = mid
                # the vertex test sees the new valley late: close it with the pivots
                # (if that fails the bisected pose stands; the depth check decides)
                at, piv, ok = self.roll(hit[0][0], [*hit[0][1], hit[1]], ref["sub"], polish=True)
                if not ok:
                    at, piv = hit[0][0], [*hit[0][1], hit[1]]
                poses.append(at)
                return end_turn(phi + hi, at, piv[:-1], piv[-1], "contact")
            state, phi, g = trial, phi + step, g_t
            poses.append(state[0])
            if ending:
                return end_turn(phi, *settle(state), None, "stop")
        return end_turn(phi, *settle(state), None, "limit")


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


def _twisted(pose: Pose, xi: np.ndarray, length: float, centre: np.ndarray) -> Pose:
    """The pose moved by the twist ``ξ = (v, L ω)`` about ``c``: ``x -> Q(ω)(x - c) + c + v``."""
    w = np.asarray(xi[3:]) / length
    angle = float(np.linalg.norm(w))
    moved = pose if angle == 0.0 else pose.rotated(centre, w / angle, angle)
    return Pose(moved.R, moved.t + np.asarray(xi[:3]))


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
