"""Poses, contacts and stages of the thread contact search (docs/design.md §33).

Poses map bolt-frame points to the nut (world) frame, ``x = R x_b + t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation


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
        ``"contact"``, ``"jump"`` (a pivot jumped to another low point of its valley:
        ``point`` is that point, both touch), ``"stop"`` (the stop angle: where the load's
        moment about the rolled axis vanishes, or the centre of mass's lowest point),
        ``"kink"`` (the stop where the load's moment about the axis changes sign without
        vanishing, such as before a jump of the rolled path), ``"axis"`` (the rolled axis's
        sense flipped within ``ANGLE_TOL``, so the moment's sign change is the axis's: the
        search goes on about the pivots with a new axis), ``"limit"``, ``"merged"`` (two
        pivots rolled into one valley, also in the smallest increment: ``pivots`` are the
        distinct ones left, every contact found included, and the search goes on about them)
        or ``"failed"`` (the pivots could not be kept in contact within :data:`ROLL_TOL`:
        ``pose`` is the last pose that kept them, not a state).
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


def _twisted(pose: Pose, xi: np.ndarray, length: float, centre: np.ndarray) -> Pose:
    """The pose moved by the twist ``ξ = (v, L ω)`` about ``c``: ``x -> Q(ω)(x - c) + c + v``."""
    w = np.asarray(xi[3:]) / length
    angle = float(np.linalg.norm(w))
    moved = pose if angle == 0.0 else pose.rotated(centre, w / angle, angle)
    return Pose(moved.R, moved.t + np.asarray(xi[:3]))


def _gradient(f, x: np.ndarray, h: float = 1e-9) -> tuple[np.ndarray, float]:
    """Unit gradient of ``f`` at ``x`` (central differences) and its norm."""
    g = np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        g[i] = (float(f(x + e)) - float(f(x - e))) / (2 * h)
    n = float(np.linalg.norm(g))
    return (g / n, n) if n > 0 else (np.array([0.0, 0.0, 1.0]), 1.0)


def close_points(
    gap,
    pose: Pose,
    points_b: list[np.ndarray],
    length: float,
    tol: float,
    step: float = 1e-9,
    iters: int = 20,
) -> tuple[Pose, bool]:
    """The pose nearest ``pose`` at which every bolt point of ``points_b`` has ``gap = 0``.

    Gauss–Newton on the least-norm twist ``ξ = (v, L ω)`` about the points' mean (rows by
    forward differences of ``step`` [m] of twist, so kinks of ``gap`` cost no accuracy);
    ``gap`` is the nut's signed gap of world points, ``points_b`` (bolt frame) [m] stay fixed
    on the bolt, ``length`` is ``L`` [m].  Returns the pose and whether every ``|gap| <= tol``
    [m] within ``iters`` steps.
    """

    def gaps(at: Pose) -> np.ndarray:
        return np.array([float(gap(at.apply(x))) for x in points_b])

    for _ in range(iters):
        g0 = gaps(pose)
        if float(np.max(np.abs(g0))) <= tol:
            return pose, True
        centre = np.mean([pose.apply(x) for x in points_b], axis=0)
        J = np.column_stack(
            [(gaps(_twisted(pose, step * e, length, centre)) - g0) / step for e in np.eye(6)]
        )
        xi = -np.linalg.pinv(J) @ g0
        pose = _twisted(pose, xi, length, centre)
    return pose, float(np.max(np.abs(gaps(pose)))) <= tol
