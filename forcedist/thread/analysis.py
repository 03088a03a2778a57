"""Contact states of one start and their force view (docs/design.md §33).

:func:`analyse_start` runs the seed's three steps (:mod:`.search`) and names the state:

- ``stable_three_point``: the rotation about the two-contact axis meets a third contact
  while the centre of mass descends;
- ``quasi_stable_two_point``: the centre of mass reaches a minimum over the rotation
  angle ``φ`` about the two-contact axis first (``dz_c/dφ = 0``, ``d²z_c/dφ² > 0``): the load's
  moment about the axis restores on both sides;
- ``unstable_two_point``: at the two-contact pose the centre of mass is at a maximum over
  ``φ`` (``dz_c/dφ = 0``, ``d²z_c/dφ² < 0``), or it keeps descending to ``PHI_MAX`` without a
  third contact (the bolt topples about the axis);
- ``line`` (the first contact is a line: seated), ``one_point`` (no second contact within
  ``PHI_MAX``), ``no_contact`` (the bolt passes through the nut).

Each intermediate two-point pose with ``dz_c/dφ < 0`` is an unstable two-point state of the
history.  The load is gravity plus the axial push, both along ``-z`` through the centre of
mass, so ``dz_c/dφ = -(axis · M_load) / |F|`` and the sign of the axis moment and that of the
descent are one fact.
"""

from __future__ import annotations

import math

import numpy as np

from .contact import Pose, ThreadContact
from .geometry import ThreadGeometry
from .queries import PHI_MAX
from .refine import LINE_TOL, line_direction, refine
from .rolled import rolling_steps
from .search import Searcher
from .states import (
    Stage,
    Start,
    StartAnalysis,
    _com_min_angle,
    _finish,
    _free_view,
    _two_point_axis,
    level_state,
    load_of,
)


def _contact_at(searcher: Searcher, pose: Pose, avoid: list[np.ndarray]) -> ThreadContact:
    _, x, _ = searcher.min_gap(pose, avoid)
    return refine(searcher.geo, pose, x)


STOPS = ("final", "two_point", "one_point")
"""Where the search may stop: at the final state, after step 2, or after step 1."""


def analyse_start(
    searcher: Searcher,
    start: Start,
    mu: float,
    mass: float,
    push: float,
    path_points: int = 12,
    stop: str = "final",
) -> StartAnalysis:
    """Search the contacts of ``start`` and check their force view (see the module).

    ``stop``: ``"two_point"`` (or ``"one_point"``) reports the state reached after step 2
    (step 1) instead of the final one.
    """
    geo: ThreadGeometry = searcher.geo
    F = load_of(mass, push)
    com_b = geo.mass_centre
    pose = searcher.lower(start.rotation(), np.asarray(start.offset, dtype=float), start.depth)
    path: list[np.ndarray] = []
    if pose is None:
        return StartAnalysis(start, "no_contact", [], None, [], np.zeros((0, 3)), _free_view(F))
    c1 = _contact_at(searcher, pose, [])
    com = pose.apply(com_b)
    path.append(com)
    history = [Stage("one_point", [c1], com)]
    if c1.kind == "line":
        res = _finish(
            searcher, start, "line", _line_contacts(searcher, pose, c1), pose, history, path, F, mu
        )
        return res
    if searcher.pivot == "roll":
        return rolling_steps(searcher, start, c1, pose, history, path, F, mu, path_points, stop)
    if stop == "one_point":
        return _finish(searcher, start, "one_point", [c1], pose, history, path, F, mu)
    # step 2: pivot about the first contact, about the load's moment
    p1 = c1.point
    tau = np.cross(com - p1, F)
    axis1 = tau / max(float(np.linalg.norm(tau)), 1e-300)
    hit = searcher.rotate_until_contact(pose, p1, axis1, PHI_MAX, [p1])
    path.extend(_arc(pose, com_b, p1, axis1, 0.0 if hit is None else hit[0], path_points))
    if hit is None:
        end = pose.rotated(p1, axis1, PHI_MAX)
        res = _finish(searcher, start, "one_point", [c1], end, history, path, F, mu)
        res.pivot = (p1, axis1)
        return res
    pose = hit[1]
    c2 = _contact_at(searcher, pose, [p1])
    com = pose.apply(com_b)
    # step 3: rotate about the two-contact axis
    axis, level = _two_point_axis(c1, c2, com, F, geo.pitch)
    if level:
        state, restoring = level_state(com, c1.point, axis)
        history.append(Stage(state, [c1, c2], com))
        res = _finish(searcher, start, state, [c1, c2], pose, history, path, F, mu)
        res.restoring, res.pivot = restoring, (c1.point, axis)
        return res
    history.append(Stage("unstable_two_point", [c1, c2], com))
    if stop == "two_point":
        res = _finish(searcher, start, "unstable_two_point", [c1, c2], pose, history, path, F, mu)
        res.restoring, res.pivot = False, (c1.point, axis)
        return res
    phi_min = _com_min_angle(com, c1.point, axis)
    limit = min(phi_min, PHI_MAX)
    hit3 = searcher.rotate_until_contact(pose, c1.point, axis, limit, [c1.point, c2.point])
    path.extend(_arc(pose, com_b, c1.point, axis, limit if hit3 is None else hit3[0], path_points))
    if hit3 is not None:
        pose3 = hit3[1]
        c3 = _contact_at(searcher, pose3, [c1.point, c2.point])
        com3 = pose3.apply(com_b)
        history.append(Stage("stable_three_point", [c1, c2, c3], com3, hit3[0]))
        res = _finish(
            searcher, start, "stable_three_point", [c1, c2, c3], pose3, history, path, F, mu
        )
        res.pivot = (c1.point, axis)
        return res
    end = pose.rotated(c1.point, axis, limit)
    com_end = end.apply(com_b)
    if phi_min <= PHI_MAX:
        state, restoring = "quasi_stable_two_point", True
    else:
        state, restoring = "unstable_two_point", False
    history.append(Stage(state, [c1, c2], com_end, limit))
    res = _finish(searcher, start, state, [c1, c2], end, history, path, F, mu)
    res.restoring, res.pivot = restoring, (c1.point, axis)
    return res


def _arc(
    pose: Pose, com_b: np.ndarray, centre: np.ndarray, axis: np.ndarray, angle: float, k: int
) -> list[np.ndarray]:
    return [pose.rotated(centre, axis, angle * (i + 1) / k).apply(com_b) for i in range(k)]


def _line_contacts(
    searcher: Searcher, pose: Pose, c: ThreadContact, count: int = 72
) -> list[ThreadContact]:
    """Points of a line contact spread over the helix (each refined exactly)."""
    geo = searcher.geo
    xb = pose.inverse(c.point)
    th0 = math.atan2(xb[1], xb[0])
    gap = float(geo.nut_gap(c.point))
    slope = line_direction(geo, pose, th0, float(xb[2]), gap)
    slope = 0.0 if slope is None else slope
    out = []
    for i in range(count):
        th = th0 + 2 * math.pi * i / count
        z = float(xb[2]) + slope * (th - th0)
        if not 0.0 <= z <= geo.length:
            continue
        guess = pose.apply(geo.bolt_point(th, z))
        ci = refine(geo, pose, guess)
        if abs(ci.depth - c.depth) > 10 * LINE_TOL:
            continue  # the line ends (the crest or flank runs out)
        out.append(
            ThreadContact(
                ci.point,
                ci.normal,
                "line",
                ci.bolt_feature,
                ci.nut_feature,
                ci.depth,
                guess,
                ci.normal,
            )
        )
    if len(out) > 8:
        out = [out[i] for i in np.linspace(0, len(out) - 1, 8).round().astype(int)]
    return out or [c]
