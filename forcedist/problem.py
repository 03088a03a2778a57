"""A distribution problem: contacts + applied wrench + objective + cone (DESIGN §4).

The applied wrench ``w = [F, tau]`` acts on the body with ``tau`` about the reference
point ``o``.  Gravity contributes ``F = m g`` at the centre of mass ``c``; an optional
extra wrench is given about ``o``.  Contact forces balance it: ``G f = -w``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from . import _validate as v
from .cones import ConeSpec
from .contacts import Atom, Contact
from .errors import InputError
from .wrench import gravity_wrench

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


@dataclass(frozen=True, kw_only=True)
class Body:
    """The loaded body (every argument is a keyword; ``mass`` is required).

    Parameters
    ----------
    mass
        Mass ``m`` [kg], ``>= 0``; required (``mass=0`` states a wrench-only load).
    com
        Centre of mass ``c`` [m], shape ``(3,)``.
    gravity
        Gravity acceleration [m/s²], shape ``(3,)``.
    wrench
        Extra applied wrench ``[F, tau]`` [N, N·m] about ``point``, shape ``(6,)``.
    point
        Reference point ``o`` [m] for ``wrench``, the grasp map and certificates;
        defaults to the centre of mass.
    """

    mass: float = None  # type: ignore[assignment]  # required: checked in __post_init__
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gravity: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_GRAVITY))
    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))
    point: np.ndarray | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.mass is None:
            raise InputError("body.mass", "is required (mass=0 states a wrench-only load)")
        set_(self, "mass", v.number("body.mass", self.mass, minimum=0.0))
        set_(self, "com", v.vector("body.com", self.com))
        set_(self, "gravity", v.vector("body.gravity", self.gravity))
        set_(self, "wrench", v.vector("body.wrench", self.wrench, 6))
        if self.point is not None:
            set_(self, "point", v.vector("body.point", self.point))

    @property
    def reference_point(self) -> np.ndarray:
        """``o`` [m]: ``point`` if given, else the centre of mass."""
        return self.com if self.point is None else self.point

    def applied_wrench(self) -> np.ndarray:
        """Total applied wrench ``w`` about ``o`` [N, N·m], shape ``(6,)``."""
        o = self.reference_point
        return gravity_wrench(self.mass, self.com, self.gravity, o) + self.wrench


@dataclass(frozen=True)
class ObjectiveSpec:
    """An objective by name with its options (see :mod:`forcedist.objectives`)."""

    name: str = "min_norm"
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from .objectives import get_objective, objective_names

        v.choice("objective.name", self.name, objective_names())
        options = dict(v.mapping("objective.options", self.options))
        get_objective(self.name).parse_options(options)  # names the first bad option
        object.__setattr__(self, "options", options)


@dataclass(frozen=True)
class LinearForceConstraint:
    """Linear limits on the contact forces: ``lower <= C @ F.ravel() <= upper``.

    ``F`` is the ``(n, 3)`` array of aggregate world contact forces [N] (row ``i`` the
    force of contact ``i``), so ``C`` has shape ``(r, 3n)``.  Robots use it for joint
    effort limits (DESIGN §7); infinite entries of ``lower``/``upper`` are absent sides.

    Parameters
    ----------
    C
        Shape ``(r, 3n)``.
    lower, upper
        Shape ``(r,)``, in the units of ``C @ F`` (e.g. [N·m] for joint torques).
    labels
        Name of each row, for reports (e.g. the joint names).
    """

    C: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        C = np.atleast_2d(v.real_array("constraints.C", self.C, "a matrix of numbers"))
        if C.ndim != 2:
            raise InputError("constraints.C", f"must be a matrix, got shape {C.shape}", C)
        r = C.shape[0]
        v.count("constraints.C", r, v.MAX_CONSTRAINT_ROWS, "rows")
        if not np.all(np.isfinite(C)):
            raise InputError("constraints.C", "must be finite", C)
        v.magnitude("constraints.C", C)
        bounds = []
        for key, raw, bad in (("lower", self.lower, math.inf), ("upper", self.upper, -math.inf)):
            b = v.real_array(f"constraints.{key}", raw, f"{r} numbers").reshape(-1)
            if b.shape != (r,):
                raise InputError(f"constraints.{key}", f"must have shape ({r},), got {b.shape}",
                                 raw)
            if np.any(np.isnan(b)):
                raise InputError(f"constraints.{key}", "must not be nan (inf means no bound)",
                                 raw)
            if np.any(b == bad):
                raise InputError(f"constraints.{key}", f"must not be {bad}", raw)
            v.magnitude(f"constraints.{key}", b)
            bounds.append(b)
        lo, hi = bounds
        if np.any(lo > hi):
            raise InputError("constraints.lower", "must be <= upper", lo)
        if isinstance(self.labels, str) or not isinstance(self.labels, (list, tuple)):
            raise InputError("constraints.labels", "must be a list of strings", self.labels)
        labels = tuple(v.text(f"constraints.labels[{i}]", s) for i, s in enumerate(self.labels))
        if labels and len(labels) != r:
            raise InputError("constraints.labels", f"must have {r} entries", labels)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "labels", labels)


@dataclass(frozen=True)
class DistributionProblem:
    """Contacts, body load, objective and cone of one force distribution problem.

    Parameters
    ----------
    contacts
        The contacts, in order (names unique).
    body
        Mass, centre of mass, gravity and extra wrench (required).
    objective
        What to optimise (default ``min_norm``).
    cone
        Exact or pyramid friction cones (default exact).
    name, description
        Free text.
    robot
        Robot stance data when the body comes from a Pinocchio model (DESIGN §7).
    constraints
        Extra linear limits on the contact forces (e.g. joint effort limits).
    """

    kind: ClassVar[str] = "distribution"

    contacts: tuple[Contact, ...]
    body: Body = None  # type: ignore[assignment]  # required: checked in __post_init__
    objective: ObjectiveSpec = field(default_factory=ObjectiveSpec)
    cone: ConeSpec = field(default_factory=ConeSpec)
    name: str = ""
    description: str = ""
    robot: Any = None
    constraints: tuple[LinearForceConstraint, ...] = ()

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        contacts = v.sequence("contacts", self.contacts)
        if not contacts:
            raise InputError("contacts", "at least one contact is needed", self.contacts)
        v.count("contacts", len(contacts), v.MAX_CONTACTS, "contacts")
        for i, c in enumerate(contacts):
            v.instance(f"contacts[{i}]", c, Contact, "a Contact (PointContact, ...)")
        names = [c.name for c in contacts]
        if len(set(names)) != len(names):
            dup = {n for n in names if names.count(n) > 1}
            raise InputError("contacts", f"duplicate contact names {sorted(dup)}", names)
        set_(self, "contacts", contacts)
        if self.body is None:
            raise InputError("body", "is required: a Body(mass=..., ...)")
        v.instance("body", self.body, Body, "a Body")
        if isinstance(self.objective, str):
            set_(self, "objective", ObjectiveSpec(self.objective))
        v.instance("objective", self.objective, ObjectiveSpec, "an ObjectiveSpec or a name")
        if isinstance(self.cone, str):
            set_(self, "cone", ConeSpec(self.cone))
        v.instance("cone", self.cone, ConeSpec, "a ConeSpec or 'exact'/'pyramid'")
        v.text("name", self.name)
        v.text("description", self.description)
        cons = v.sequence("constraints", self.constraints)
        for i, con in enumerate(cons):
            v.instance(f"constraints[{i}]", con, LinearForceConstraint, "a LinearForceConstraint")
            if con.C.shape[1] != 3 * len(contacts):
                raise InputError(f"constraints[{i}].C",
                                 f"must have {3 * len(contacts)} columns", con.C.shape)
        set_(self, "constraints", cons)

    @property
    def names(self) -> list[str]:
        """Contact names in order."""
        return [c.name for c in self.contacts]

    @property
    def reference_point(self) -> np.ndarray:
        """``o`` [m] that the wrench, ``G`` and certificates refer to."""
        return self.body.reference_point

    @property
    def wrench(self) -> np.ndarray:
        """Applied wrench ``w`` about ``o`` [N, N·m], shape ``(6,)``."""
        return self.body.applied_wrench()

    def atoms(self) -> list[Atom]:
        """All atoms of all contacts, in contact order."""
        return [a for c in self.contacts for a in c.atoms()]

    def replace(self, **changes: Any) -> DistributionProblem:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def with_objective(
        self, objective: str | ObjectiveSpec | None, **options: Any
    ) -> DistributionProblem:
        """A copy with another objective; options given here update the file's options."""
        if objective is None and not options:
            return self
        if isinstance(objective, ObjectiveSpec):
            return self.replace(objective=objective)
        if objective is not None and not isinstance(objective, str):
            raise InputError("objective", "must be an objective name or an ObjectiveSpec",
                             objective)
        name = objective or self.objective.name
        base = dict(self.objective.options) if name == self.objective.name else {}
        base.update(options)
        return self.replace(objective=ObjectiveSpec(name, base))

    def with_cone(self, cone: str | ConeSpec | None) -> DistributionProblem:
        """A copy with another cone (a name keeps the file's facets and approximation)."""
        if cone is None:
            return self
        if isinstance(cone, str):
            cone = ConeSpec(cone, self.cone.facets, self.cone.approximation)
        v.instance("cone", cone, ConeSpec, "a ConeSpec or 'exact'/'pyramid'")
        return self.replace(cone=cone)

    def to_toml(self) -> str:
        """The problem as a TOML problem file (DESIGN §10); ``load_problem`` reads it back."""
        from .io import dump_problem

        return dump_problem(self)


