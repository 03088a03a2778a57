"""The states of one start, its record and its force view (docs/design.md §33).

:data:`STATES` names the contact states; :class:`StartAnalysis` records a start's search
and force view, which :func:`_finish` builds for either search (fixed or rolling pivots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..wrench import DEFAULT_GRAVITY
from . import forces as fv
from .contact import Pose, ThreadContact, start_rotation
from .geometry import HELICAL
from .search import Searcher

STATES = (
    "stable_three_point",
    "quasi_stable_two_point",
    "unstable_two_point",
    "line",
    "one_point",
    "no_contact",
    "search_failed",
)
"""Every final state, best first; ``search_failed``: the rolling pivots could not be kept
in contact (:attr:`StartAnalysis.failure` says why), so there is no state to report."""

MOMENT_TOL = 1e-9
"""Relative axis moment ``|a · M| / (|F| P)`` below which ``dz_c/dφ`` counts as zero."""


@dataclass(frozen=True)
class Start:
    """A starting pose: tilt by roll (about x) and pitch (about y) after yaw (about the bolt axis).

    Attributes
    ----------
    roll, pitch, yaw
        [rad]; ``R = Rx(roll) Ry(pitch) Rz(yaw)``.
    offset
        Lateral offset of the bolt tip's centre from the nut axis [m], shape ``(2,)``.
    depth
        ``None``: lowered from above the nut.  A number [m]: lowered from the tip's centre
        at ``z = -depth``, already inside the thread (the screw-symmetry tests of
        docs/design.md §33 start there, clear of the entry's countersink and run-out).
    """

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    offset: tuple[float, float] = (0.0, 0.0)
    depth: float | None = None

    @property
    def tilt(self) -> float:
        """Angle between the bolt axis and the nut axis [rad]."""
        return math.acos(min(1.0, math.cos(self.roll) * math.cos(self.pitch)))

    def rotation(self) -> np.ndarray:
        """``R`` (3, 3)."""
        return start_rotation(self.roll, self.pitch, self.yaw)

    def to_dict(self) -> dict:
        """JSON-ready, angles in degrees."""
        return {
            "roll_deg": math.degrees(self.roll),
            "pitch_deg": math.degrees(self.pitch),
            "yaw_deg": math.degrees(self.yaw),
            "offset": list(self.offset),
            **({} if self.depth is None else {"depth": self.depth}),
        }


@dataclass
class Stage:
    """One state of a start's history."""

    state: str
    contacts: list[ThreadContact]
    com: np.ndarray
    angle: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {
            "state": self.state,
            "contacts": [c.to_dict() for c in self.contacts],
            "com": self.com.tolist(),
            "angle": self.angle,
        }


@dataclass
class StartAnalysis:
    """The search and force view of one start.

    Attributes
    ----------
    start
        The start.
    state
        The final state (one of :data:`STATES`).
    contacts
        The final contacts.
    pose
        The final bolt pose.
    history
        The states passed, in order.
    com_path
        Centre-of-mass positions along the search [m], shape ``(k, 3)``.
    force
        The force view of the final state.
    restoring
        Two-point states: whether the axis moment restores (a minimum of ``z_c``).
    pivot
        ``(centre, axis)`` of the last rotation [m, -], or ``None``.
    agree
        Whether the force view agrees with the geometric state (held exactly for
        ``stable_three_point``, ``quasi_stable_two_point`` and ``line``).
    note
        The disagreement in words, or ``""``.
    helical
        Whether every contact lies on a helical nut feature below the countersink.
    failure
        ``search_failed``: why the search could not keep its pivots in contact (the
        ``contacts`` and ``pose`` are the last ones it trusted, not a state); else ``""``.
    merges
        How often the rolling search merged pivots that rolled into one valley, or
        restarted a turn whose axis turned over (docs/design.md §33).
    """

    start: Start
    state: str
    contacts: list[ThreadContact]
    pose: Pose | None
    history: list[Stage]
    com_path: np.ndarray
    force: fv.ForceView | None
    restoring: bool | None = None
    pivot: tuple[np.ndarray, np.ndarray] | None = None
    agree: bool = True
    note: str = ""
    helical: bool = field(default=False)
    failure: str = ""
    merges: int = 0

    @property
    def margin(self) -> float | None:
        """Hong–Cipra margin [rad] of a three-point (or line) state, else ``None``."""
        return None if self.force is None else self.force.margin


def load_of(mass: float, push: float, gravity: float = -DEFAULT_GRAVITY[2]) -> np.ndarray:
    """The load force [N]: gravity and the push, along ``-z``, shape ``(3,)``."""
    return np.array([0.0, 0.0, -(mass * gravity + push)])


def _com_min_angle(com: np.ndarray, centre: np.ndarray, axis: np.ndarray) -> float:
    """First ``φ > 0`` at which ``z`` of ``com`` turned about (centre, axis) is least."""
    v = com - centre
    vperp = v - (v @ axis) * axis
    A = float(vperp[2])
    B = float(np.cross(axis, vperp)[2])
    phi0 = math.atan2(B, A)
    return (phi0 + math.pi) % (2 * math.pi)


def _com_path(poses: list[Pose], com_b: np.ndarray, k: int) -> list[np.ndarray]:
    """Up to ``k`` centre-of-mass positions [m] along a rotation's poses (after the first)."""
    rest = poses[1:]
    if len(rest) > k:
        rest = [rest[i] for i in np.linspace(0, len(rest) - 1, k).round().astype(int)]
    return [p.apply(com_b) for p in rest]


def _two_point_axis(
    c1: ThreadContact, c2: ThreadContact, com: np.ndarray, F: np.ndarray, pitch: float
) -> tuple[np.ndarray, bool]:
    """The two-contact axis, turned the way the load turns the bolt, and whether it is level.

    Level: the load's moment about it is at most ``MOMENT_TOL`` of ``|F| P``, so the second
    derivative of the centre of mass's height decides the state (docs/design.md §33).
    """
    axis = c2.point - c1.point
    axis = axis / float(np.linalg.norm(axis))
    moment = float(axis @ np.cross(com - c1.point, F))
    if moment < 0:
        axis, moment = -axis, -moment
    return axis, moment <= MOMENT_TOL * float(np.linalg.norm(F)) * pitch


def load_lever(
    com: np.ndarray, centre: np.ndarray, axis: np.ndarray, F: np.ndarray, length: float
) -> float:
    """The load's moment about the line (``centre``, unit ``axis``) over ``|F| length``.

    ``length`` [m]: the distance of the contacts on the line.  Signed in ``axis``'s sense:
    positive while the load turns the bolt on about it.
    """
    return float(axis @ np.cross(com - centre, F)) / (float(np.linalg.norm(F)) * length)


def _curvature(com: np.ndarray, centre: np.ndarray, axis: np.ndarray) -> float:
    v = com - centre
    vperp = v - (v @ axis) * axis
    return -float(vperp[2])  # d²z/dφ² at φ = 0


def level_state(com: np.ndarray, centre: np.ndarray, axis: np.ndarray) -> tuple[str, bool]:
    """The two-point state where ``dz/dφ = 0`` about ``axis``: its second derivative decides.

    Returns the state (``"quasi_stable_two_point"`` at a minimum of the centre of mass's
    height, else ``"unstable_two_point"``) and whether the moment about the axis restores.
    """
    restoring = _curvature(com, centre, axis) > 0
    return ("quasi_stable_two_point" if restoring else "unstable_two_point"), restoring


def _free_view(F: np.ndarray) -> fv.ForceView:
    return fv.ForceView(False, np.zeros((0, 3)))


def _finish(
    searcher: Searcher,
    start: Start,
    state: str,
    contacts: list[ThreadContact],
    pose: Pose,
    history: list[Stage],
    path: list[np.ndarray],
    F: np.ndarray,
    mu: float,
) -> StartAnalysis:
    geo = searcher.geo
    com = pose.apply(geo.mass_centre)
    if not history or history[-1].state != state:
        history.append(Stage(state, contacts, com))
    p1 = contacts[0].point
    load = np.concatenate([F, np.cross(com - p1, F)])
    st = fv.stance([c.point for c in contacts], [c.normal for c in contacts], mu, load, p1)
    note = ""
    if len(contacts) >= 3:
        view = fv.margin_view(st, mu)
        agree = view.held == (state in ("stable_three_point", "line"))
        if not view.held:
            note = "geometric three-point state, but the friction cones cannot hold the load"
    elif len(contacts) == 2:
        view = fv.two_point_view(st, mu)
        held_geo = state == "quasi_stable_two_point"
        agree = view.held == held_geo
        if held_geo and not view.five_held:
            note = (
                "quasi-stable about the contact axis, but the other five components do not balance"
            )
        elif held_geo and not view.held:
            note = "quasi-stable geometrically, but the axis moment does not vanish at this pose"
    else:
        from ..layout import Layout

        layout = Layout(st)
        tau = load[3:]
        axis = tau / max(float(np.linalg.norm(tau)), 1e-300)
        cert = fv.pivot_certificate(layout, p1, axis, float(np.linalg.norm(tau)))
        view = fv.ForceView(False, np.full((1, 3), np.nan), certificate=cert)
        agree = True
    # screw-invariant: helical nut features, below the countersink's crease
    below = geo.countersink_depth - geo.pitch / 8
    helical = all(c.nut_feature in HELICAL and c.point[2] < below for c in contacts)
    return StartAnalysis(
        start,
        state,
        contacts,
        pose,
        history,
        np.array(path),
        view,
        agree=agree,
        note=note,
        helical=helical,
    )
