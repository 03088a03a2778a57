"""Contact models: point, soft finger and planar surface contacts (docs/design.md §3).

Conventions
-----------
- SI units: positions [m], forces [N], torsion radius ``gamma`` [m].
- The unit normal ``n`` points **into the body that receives the contact force**;
  the normal part of the force ``fn = f · n >= 0`` (contacts push, never pull).
  A non-unit normal is normalised (scaled by its largest entry first, so any finite
  non-zero vector keeps its direction); a zero or non-finite one is an input error.
- Local frame ``(t1, t2, n)``: ``t1`` is the normalised projection of ``tangent`` (if
  given), else of world x, or of world y when x is within 1e-6 of parallel to ``n``;
  ``t2 = n × t1``.

Every contact is reduced to one or more *atoms* (a point with a frame and a friction
cone); a surface contact is represented by the point contacts at its vertices, whose
friction cones sum to its contact wrench cone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import _validate as v
from .errors import InputError


def contact_frame(normal: np.ndarray, tangent: np.ndarray | None = None) -> np.ndarray:
    """Local contact frame as a rotation matrix.

    Parameters
    ----------
    normal
        Unit normal ``n``, shape ``(3,)``.
    tangent
        Optional direction for ``t1``, shape ``(3,)``; projected onto the tangent plane.

    Returns
    -------
    numpy.ndarray
        ``R`` of shape ``(3, 3)`` whose columns are ``t1, t2, n`` (world coordinates),
        so that a local force ``(ft1, ft2, fn)`` maps to the world as ``R @ x``.
    """
    n = normal
    if tangent is None:
        ex = np.array([1.0, 0.0, 0.0])
        guess = ex if np.linalg.norm(_cross(ex, n)) > 1e-6 else np.array([0.0, 1.0, 0.0])
    else:
        guess, size = v.normalized(np.asarray(tangent, dtype=float))  # no overflow
        if size == 0.0:
            raise InputError("tangent", "must be a non-zero vector", tangent)
    t1 = guess - np.dot(guess, n) * n
    norm = np.linalg.norm(t1)
    if norm < 1e-9:
        raise InputError("tangent", "must not be parallel to the normal", tangent)
    t1 = t1 / norm
    t2 = _cross(n, t1)
    R = np.empty((3, 3))
    R[:, 0], R[:, 1], R[:, 2] = t1, t2, n
    return R


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.cross`` of two 3-vectors, the same products and differences (bit for bit)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@dataclass(frozen=True)
class Atom:
    """One point of contact with its frame and friction data (internal building block).

    Attributes
    ----------
    position
        Contact point ``p`` [m], shape ``(3,)``.
    frame
        Rotation ``(3, 3)``, columns ``t1, t2, n``.
    mu
        Friction coefficient [-].
    torsion
        Soft-finger torsion radius ``gamma`` [m], or ``None`` for a point atom.
    """

    position: np.ndarray
    frame: np.ndarray
    mu: float
    torsion: float | None = None

    @property
    def normal(self) -> np.ndarray:
        """Unit normal ``n`` (world), shape ``(3,)``."""
        return self.frame[:, 2]

    @property
    def size(self) -> int:
        """Number of local force coordinates: 3, or 4 with a torsional moment."""
        return 3 if self.torsion is None else 4


_NEW = object.__new__
_SET = object.__setattr__


def new_atom(
    position: np.ndarray, frame: np.ndarray, mu: float, torsion: float | None = None
) -> Atom:
    """``Atom(position, frame, mu, torsion)``, its fields set as one dict.

    The same object (fields, equality, hash) as the frozen dataclass's constructor makes,
    without its per-field ``object.__setattr__`` (a layout of 10,000 contacts makes 10,000).
    """
    atom = _NEW(Atom)
    _SET(atom, "__dict__", {"position": position, "frame": frame, "mu": mu, "torsion": torsion})
    return atom


@dataclass(frozen=True, kw_only=True)
class Contact:
    """Common data of every contact (docs/design.md §3, §4).

    Parameters
    ----------
    name
        Unique name of the contact.
    position
        Contact point [m], shape ``(3,)`` (for a surface: the centroid, derived).
    normal
        Normal into the body, shape ``(3,)``; normalised on construction.
    mu
        Coulomb friction coefficient, ``mu >= 0``.
    priority
        Hong–Cipra priority ``p > 0`` (rate at which the cone is opened, §5).
    weight
        Weight ``> 0`` of the contact in quadratic objectives.
    fn_min, fn_max
        Bounds on the normal force [N], ``0 <= fn_min <= fn_max`` (``fn_max`` may be inf).
    tangent
        Optional direction of the local ``t1`` axis, shape ``(3,)``.
    """

    type: ClassVar[str] = "point"

    name: str
    position: np.ndarray
    normal: np.ndarray
    mu: float
    priority: float = 1.0
    weight: float = 1.0
    fn_min: float = 0.0
    fn_max: float = math.inf
    tangent: np.ndarray | None = None
    frame: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        v.name("name", self.name)
        f = self._field
        set_ = object.__setattr__
        set_(self, "position", v.vector(f("position"), self.position))
        set_(self, "normal", v.unit(f("normal"), self.normal))
        set_(self, "mu", v.number(f("mu"), self.mu, minimum=0.0))
        set_(self, "priority", v.number(f("priority"), self.priority, minimum=0.0, strict=True))
        set_(self, "weight", v.number(f("weight"), self.weight, minimum=0.0, strict=True))
        set_(self, "fn_min", v.number(f("fn_min"), self.fn_min, minimum=0.0))
        set_(self, "fn_max", v.number(f("fn_max"), self.fn_max, minimum=0.0, allow_inf=True))
        if self.fn_max < self.fn_min:
            raise InputError(f("fn_max"), f"must be >= fn_min = {self.fn_min}", self.fn_max)
        tangent = (
            None if self.tangent is None else v.vector(f("tangent"), self.tangent, bounded=False)
        )
        set_(self, "tangent", tangent)
        try:
            set_(self, "frame", contact_frame(self.normal, tangent))
        except InputError as err:
            raise InputError(f("tangent"), err.message, tangent) from None

    def _field(self, key: str) -> str:
        return f"contact {self.name!r}.{key}"

    @property
    def alpha(self) -> float:
        """Friction cone half-angle ``atan(mu)`` [rad]."""
        return math.atan(self.mu)

    def atoms(self) -> list[Atom]:
        """The point atoms that represent this contact."""
        return [new_atom(self.position, self.frame, self.mu)]


@dataclass(frozen=True, kw_only=True)
class PointContact(Contact):
    """A frictional point contact: force ``f`` in the cone ``||f_t|| <= mu fn``."""

    type: ClassVar[str] = "point"


@dataclass(frozen=True, kw_only=True)
class SoftFingerContact(Contact):
    """A soft-finger contact: a force and a torsional moment ``m`` about ``n``.

    The elliptic cone is ``sqrt(||f_t||^2 / mu^2 + m^2 / gamma^2) <= fn``.

    Parameters
    ----------
    torsion
        ``gamma`` [m] > 0, the ratio of the largest torsional moment to ``fn``.
    """

    type: ClassVar[str] = "soft_finger"

    torsion: float

    def __post_init__(self) -> None:
        super().__post_init__()
        gamma = v.number(self._field("torsion"), self.torsion, minimum=0.0, strict=True)
        object.__setattr__(self, "torsion", gamma)
        if self.mu <= 0.0:
            raise InputError(self._field("mu"), "must be > 0 for a soft finger", self.mu)

    def atoms(self) -> list[Atom]:
        """One atom at ``position`` with the torsion radius ``gamma``."""
        return [new_atom(self.position, self.frame, self.mu, self.torsion)]


@dataclass(frozen=True, kw_only=True)
class SurfaceContact(Contact):
    """A planar convex polygon with Coulomb friction (e.g. a foot sole).

    Represented by point contacts at its vertices; reported as one aggregate wrench:
    total force, centre of pressure and yaw moment about ``n``.  ``position`` is the
    polygon's area centroid and is derived from ``vertices``.  ``fn_min``/``fn_max``
    bound the *total* normal force.

    Parameters
    ----------
    vertices
        Polygon corners [m], shape ``(m, 3)``, ``m >= 3``, in order around the polygon,
        coplanar and convex, in the plane normal to ``normal``.
    """

    type: ClassVar[str] = "surface"

    vertices: np.ndarray
    # derived from the vertices in __post_init__ (a given value is replaced)
    position: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))

    def __post_init__(self) -> None:
        v.name("name", self.name)
        verts = v.matrix(self._field("vertices"), self.vertices, None, 3, max_rows=v.MAX_VERTICES)
        if verts.shape[0] < 3:
            raise InputError(self._field("vertices"), "needs at least 3 vertices", self.vertices)
        object.__setattr__(self, "vertices", verts)
        object.__setattr__(self, "position", verts.mean(axis=0))
        super().__post_init__()
        n = self.normal
        scale = max(float(np.ptp(verts, axis=0).max()), 1e-12)
        off_plane = np.abs((verts - verts[0]) @ n).max()
        if off_plane > 1e-6 * scale:
            raise InputError(
                self._field("vertices"),
                f"must lie in one plane normal to the normal (off by {off_plane:.3g} m)",
                self.vertices,
            )
        m = len(verts)
        turns = [
            float(np.dot(np.cross(verts[(i + 1) % m] - verts[i], verts[(i + 2) % m] - verts[i]), n))
            for i in range(m)
        ]
        area2 = sum(turns)
        eps = 1e-12 * scale**2
        if not (all(t > -eps for t in turns) or all(t < eps for t in turns)):
            raise InputError(self._field("vertices"), "must form a convex polygon in order", verts)
        if abs(area2) < 1e-12 * scale**2:
            raise InputError(self._field("vertices"), "polygon has zero area", verts)
        object.__setattr__(self, "position", _polygon_centroid(verts, n))

    def atoms(self) -> list[Atom]:
        """One point atom per polygon vertex."""
        return [new_atom(p, self.frame, self.mu) for p in self.vertices]


def _polygon_centroid(verts: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Area centroid of a planar polygon, shape ``(3,)``."""
    o = verts[0]
    total = 0.0
    acc = np.zeros(3)
    for i in range(1, len(verts) - 1):
        a = float(np.dot(np.cross(verts[i] - o, verts[i + 1] - o), n)) / 2.0
        acc += a * (o + verts[i] + verts[i + 1]) / 3.0
        total += a
    return acc / total


CONTACT_TYPES: dict[str, type[Contact]] = {
    cls.type: cls for cls in (PointContact, SoftFingerContact, SurfaceContact)
}
"""Contact classes by their ``type`` name in problem files."""
