"""Wrenches and the grasp map (docs/design.md §3).

A wrench is ``[fx, fy, fz, tx, ty, tz]`` ([N], [N·m]) acting on the body, the moment
taken about a reference point ``o`` [m].  The grasp map ``G`` sends contact force
coordinates to the wrench they exert on the body; equilibrium is ``G x = -w``.

The maps here are those of Pinocchio's ``SE3.toDualActionMatrix`` (a force expressed
in the contact frame at ``p``, moved to a frame at ``o`` with world axes); the test
suite checks them against Pinocchio, and they are written with numpy so that a
re-solve with moved contacts costs no Python-level loop per contact.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .contacts import Atom

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
"""Gravity acceleration [m/s²] of every family's default load."""


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[a]×`` with ``[a]× b = a × b``, shape ``(3, 3)``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def atom_wrench_matrix(atom: Atom, reference_point: np.ndarray) -> np.ndarray:
    """Map from an atom's local coordinates to the body wrench about ``o``.

    Parameters
    ----------
    atom
        The contact atom (position [m], frame, optional torsion).
    reference_point
        ``o`` [m], shape ``(3,)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(6, 3)`` (point) or ``(6, 4)`` (soft finger, last column the torsional
        moment about ``n``): ``[R; [p - o]× R]`` and ``[0; n]``.
    """
    R = atom.frame
    block = np.zeros((6, atom.size))
    block[:3, :3] = R
    block[3:, :3] = skew(atom.position - reference_point) @ R
    if atom.torsion is not None:
        block[3:, 3] = atom.normal
    return block


def grasp_map(atoms: Sequence[Atom], reference_point: np.ndarray) -> np.ndarray:
    """Grasp map ``G`` of stacked local coordinates, shape ``(6, sum(sizes))``."""
    return np.hstack([atom_wrench_matrix(a, reference_point) for a in atoms])


def gravity_wrench(
    mass: float, com: np.ndarray, gravity: np.ndarray, reference_point: np.ndarray
) -> np.ndarray:
    """Wrench of gravity ``F = m g`` acting at the centre of mass ``c``, about ``o``.

    Returns
    -------
    numpy.ndarray
        ``[m g, (c - o) × m g]``, shape ``(6,)`` [N, N·m].
    """
    force = mass * np.asarray(gravity, dtype=float)
    if force.shape == (3,) and np.shape(com) == np.shape(reference_point) == (3,):
        # (np.cross's own operations on Python floats: the same numbers, a tenth the time)
        r0, r1, r2 = (np.asarray(com, dtype=float) - reference_point).tolist()
        f0, f1, f2 = force.tolist()
        return np.array([f0, f1, f2, r1 * f2 - r2 * f1, r2 * f0 - r0 * f2, r0 * f1 - r1 * f0])
    return np.concatenate([force, np.cross(com - reference_point, force)])


def shift_wrench(wrench: np.ndarray, from_point: np.ndarray, to_point: np.ndarray) -> np.ndarray:
    """Express a wrench taken about ``from_point`` about ``to_point`` instead, shape ``(6,)``."""
    f = wrench[:3]
    return np.concatenate([f, wrench[3:] + np.cross(from_point - to_point, f)])
