"""Acceleration-level contact dynamics of a rigid body (Sharf & Zhang).

A :class:`RigidBody` (mass properties through Pinocchio ``Inertia``) with a set of
:class:`DynamicContact` s, each ``rolling``, ``slipping`` (Coulomb force
``N (n - mu u)``) or ``sticking``; :func:`contact_dynamics` solves the KKT system of
Newton–Euler and the acceleration constraints, or the explicit closed form
(:func:`normal_forces_closed_form`).  :mod:`.wedge` builds the rod and cube test cases;
:mod:`.reference` is the independent Pinocchio route.  SI units.
"""

from .body import CONTACT_MODES, DynamicContact, RigidBody
from .reference import ReferenceResult, pinocchio_contact_dynamics
from .solve import (
    METHODS,
    ConstraintSystem,
    DynamicsResult,
    constraint_system,
    contact_dynamics,
    normal_forces_closed_form,
)
from .wedge import Scenario, cube_on_wedge, rod_on_wedge

__all__ = [
    "CONTACT_MODES",
    "METHODS",
    "ConstraintSystem",
    "DynamicContact",
    "DynamicsResult",
    "ReferenceResult",
    "RigidBody",
    "Scenario",
    "constraint_system",
    "contact_dynamics",
    "cube_on_wedge",
    "normal_forces_closed_form",
    "pinocchio_contact_dynamics",
    "rod_on_wedge",
]
