"""Rotations about fixed pivots: steps 2 and 3 of the seed's tessellated search.

(docs/design.md §33.)  A new contact lies farther than ``EXCLUDE · P`` from the pivots.
coal's mesh distance certifies the far part of a rotation clear, the vertex test against
the exact solids finds the contact angle (a multiple of ``ANGLE_TOL``).
"""

from __future__ import annotations

import math

import numpy as np

from .contact import Pose
from .queries import (
    ANGLE_TOL,
    EXCLUDE,
    LIPSCHITZ,
    TOUCH,
    ThreadQueries,
    _axis_distance,
    _grid_bisect,
)

NEAR = 3.0
"""Within ``NEAR · P`` of a pivot the mesh-driven rotation uses the vertex test, beyond it
coal (the meshes next to a near-conformal pivot lie within the chordal bound of the nut)."""
MESH_STEPS = 2000
"""Most conservative-advancement steps of one mesh-driven rotation."""


class FixedPivots(ThreadQueries):
    """Steps 2 and 3 about fixed pivots (``pivot="fixed"``)."""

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
