"""Contact kinematics up to second order (Montana; Sankar, Kumar & Yun).

A rigid body bounded by an ellipsoid (or sphere) touches a fixed plane or the inside of
a fixed cylinder (a groove).  :func:`find_contact` gives the contact geometry,
:func:`contact_velocity` / :func:`contact_acceleration` the contact point velocities and
accelerations, :func:`contact_constraints` the velocity and acceleration constraints of
contact, rolling and pure rolling.  SI units: m, s, rad.
"""

from .contact import (
    CONSTRAINT_KINDS,
    ContactAcceleration,
    ContactConstraints,
    ContactGeometry,
    ContactVelocity,
    contact_acceleration,
    contact_constraints,
    contact_velocity,
    find_contact,
)
from .motion import Trajectory, integrate_contact_motion
from .surfaces import CylinderGroove, Ellipsoid, Plane, Quadric, sphere

__all__ = [
    "CONSTRAINT_KINDS",
    "ContactAcceleration",
    "ContactConstraints",
    "ContactGeometry",
    "ContactVelocity",
    "CylinderGroove",
    "Ellipsoid",
    "Plane",
    "Quadric",
    "Trajectory",
    "contact_acceleration",
    "contact_constraints",
    "contact_velocity",
    "find_contact",
    "integrate_contact_motion",
    "sphere",
]
