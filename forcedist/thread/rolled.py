"""Steps 2 and 3 of the rolling search, its line contacts and its hard check.

(docs/design.md §33.)  With ``Searcher(pivot="roll")`` the pivots roll, pivots that roll
into one valley are one contact, a valley flat along the helix is a line contact held at
its two ends, and a state whose contacts overlap beyond ``DEPTH_TOL · P`` is refused.
"""

from __future__ import annotations

import math

import numpy as np

from .contact import Pose, ThreadContact, Turn, _gradient
from .queries import PHI_MAX
from .refine import refine
from .rolling import CLOSE_EXTRA, DEPTH_TOL, MAX_MERGES
from .search import Searcher
from .states import (
    Stage,
    Start,
    StartAnalysis,
    _com_min_angle,
    _com_path,
    _finish,
    _two_point_axis,
    level_state,
    load_lever,
)
from .valleys import LINE_VALLEY, _depth_b


def rolling_steps(
    searcher: Searcher,
    start: Start,
    c1: ThreadContact,
    pose: Pose,
    history: list[Stage],
    path: list[np.ndarray],
    F: np.ndarray,
    mu: float,
    path_points: int,
    stop: str,
) -> StartAnalysis:
    """Steps 2 and 3 with rolling pivots (``Searcher(pivot="roll")``, docs/design.md §33).

    Pivots that roll into one valley (a ``"merged"`` turn) are one contact: the search goes
    on about the distinct ones left (step 2 again for one), at most ``MAX_MERGES`` times.
    """
    count = [0]
    res = _rolling_search(searcher, start, c1, pose, history, path, F, mu, path_points, stop, count)
    res.merges = count[0]
    return res


def _rolling_search(
    searcher: Searcher,
    start: Start,
    c1: ThreadContact,
    pose: Pose,
    history: list[Stage],
    path: list[np.ndarray],
    F: np.ndarray,
    mu: float,
    path_points: int,
    stop: str,
    count: list[int],
) -> StartAnalysis:
    """:func:`rolling_steps`, counting the merges in ``count[0]``."""
    geo = searcher.geo
    com_b = geo.mass_centre
    if stop == "one_point":  # the lowering's contact, closed like a pivot
        at, piv, ok = searcher.roll(pose, [c1.point], polish=True)
        if not ok:
            turn = Turn(0.0, at, piv, None, "failed", [], "the first contact could not be closed")
            return _failed(start, turn, history, path, "step 1")
        c1 = refine(geo, at, piv[0])
        return _checked_finish(searcher, start, "one_point", [c1], at, history, path, F, mu)

    # step 2: pivot about the (rolling) first contact, about the load's moment about it
    def axis2(at: Pose, piv: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        tau = np.cross(at.apply(com_b) - piv[0], F)
        return piv[0], tau / max(float(np.linalg.norm(tau)), 1e-300)

    def com_stop(at: Pose, centre: np.ndarray, a: np.ndarray) -> float:
        return _com_min_angle(at.apply(com_b), centre, a)

    def lever_of(at: Pose, piv: list[np.ndarray], centre: np.ndarray, a: np.ndarray) -> float:
        length = float(np.linalg.norm(piv[1] - piv[0]))
        return load_lever(at.apply(com_b), centre, a, F, length)

    pivots, merges = [c1.point], 0
    seed_turn = False  # the next step 3 is the seed's turn about two points (no line rule)
    while True:
        if len(pivots) == 1:
            turn = searcher.roll_until_contact(pose, pivots, axis2, PHI_MAX)
            path.extend(_com_path(turn.poses, com_b, path_points))
            if turn.end == "failed":
                return _failed(start, turn, history, path, "step 2")
            if turn.end == "merged":  # one pivot cannot merge: its new contact joined it
                pivots, pose, merges = turn.pivots, turn.pose, merges + 1
                count[0] = merges
                if merges > MAX_MERGES:
                    return _failed(start, _too_many(turn), history, path, "step 2")
                continue
            if turn.point is None:
                c1 = refine(geo, turn.pose, turn.pivots[0])
                res = _checked_finish(
                    searcher, start, "one_point", [c1], turn.pose, history, path, F, mu
                )
                return _set(res, None, axis2(turn.pose, turn.pivots))
            pose, pivots = turn.pose, [turn.pivots[0], turn.point]
        # step 3: rotate about the two-contact axis
        c1, c2 = (refine(geo, pose, p) for p in pivots)
        com = pose.apply(com_b)
        axis, level = _two_point_axis(c1, c2, com, F, geo.pitch)
        if level:
            state, restoring = level_state(com, c1.point, axis)
            history.append(Stage(state, [c1, c2], com))
            res = _checked_finish(searcher, start, state, [c1, c2], pose, history, path, F, mu)
            return _set(res, restoring, (c1.point, axis))
        history.append(Stage("unstable_two_point", [c1, c2], com))
        if stop == "two_point":
            res = _checked_finish(
                searcher, start, "unstable_two_point", [c1, c2], pose, history, path, F, mu
            )
            return _set(res, False, (c1.point, axis))
        line = None if seed_turn else _line_pivot(searcher, pose, pivots)
        if line is not None:  # a point and a line: three contacts, or a turn about the line
            out = _line_step(
                searcher, start, pose, pivots, line, history, path, F, mu, path_points, count
            )
            if isinstance(out, StartAnalysis):
                return out
            pose, pivots, seed_turn = out
            merges = count[0]  # (one count: the line turn's merges and restarts included)
            continue
        seed_turn = False
        sense = axis

        def axis3(
            at: Pose, piv: list[np.ndarray], sense: np.ndarray = sense
        ) -> tuple[np.ndarray, np.ndarray]:
            a = piv[1] - piv[0]
            a = a / float(np.linalg.norm(a))
            return piv[0], (a if float(a @ sense) >= 0.0 else -a)

        turn = searcher.roll_until_contact(
            pose, pivots, axis3, PHI_MAX, com_stop, extra=CLOSE_EXTRA, moment_of=lever_of
        )
        path.extend(_com_path(turn.poses, com_b, path_points))
        if turn.end == "failed":
            return _failed(start, turn, history, path, "step 3")
        if turn.end in ("merged", "axis"):  # go on about the pivots left (a new axis)
            pivots, pose, merges = turn.pivots, turn.pose, merges + 1
            count[0] = merges
            if merges > MAX_MERGES:
                return _failed(start, _too_many(turn), history, path, "step 3")
            if len(pivots) == 1:
                history.append(
                    Stage("one_point", [refine(geo, pose, pivots[0])], pose.apply(com_b))
                )
            continue
        break
    if turn.point is not None:
        pose3 = turn.pose  # three contacts, or more when the close met others
        valleys = None
        if turn.end == "jump":  # the contact spans a valley's places where one is flat
            met, valleys = _jump_contacts(searcher, pose3, turn.pivots, turn.point)
        else:  # a new contact, and any the close met
            met = [refine(geo, pose3, p) for p in [*turn.pivots, turn.point]]
        com3 = pose3.apply(com_b)
        history.append(Stage("stable_three_point", met, com3, turn.angle))
        res = _checked_finish(
            searcher, start, "stable_three_point", met, pose3, history, path, F, mu, valleys
        )
        return _set(res, None, axis3(pose3, turn.pivots))
    end = turn.pose
    c1, c2 = (refine(geo, end, p) for p in turn.pivots)
    com_end = end.apply(com_b)
    if turn.end in ("stop", "kink"):
        state, restoring = "quasi_stable_two_point", True
    else:
        state, restoring = "unstable_two_point", False
    history.append(Stage(state, [c1, c2], com_end, turn.angle))
    res = _checked_finish(searcher, start, state, [c1, c2], end, history, path, F, mu)
    return _set(_kinked(res, turn), restoring, axis3(end, turn.pivots))


def _line_pivot(
    searcher: Searcher, pose: Pose, pivots: list[np.ndarray]
) -> tuple[int, np.ndarray, np.ndarray] | None:
    """The first pivot whose valley is a near-line contact: ``(index, end a, end b)``.

    A valley within ``DISTINCT`` of its bottom over at least ``LINE_VALLEY · P`` of helix
    (:meth:`~.valleys.Valleys.valley_extent`) does not fix its contact's place along it,
    so an axis through one point of it is ill-defined (docs/design.md §33).
    """
    for j, p in enumerate(pivots):
        a, b, length = searcher.valley_extent(pose, p)
        if length >= LINE_VALLEY * searcher.geo.pitch:
            return j, a, b
    return None


def _tipping_edges(
    contacts: list[ThreadContact], com: np.ndarray, F: np.ndarray
) -> list[tuple[float, tuple[int, int]]]:
    """The edges of a three-contact triangle about which the load turns the bolt freely.

    For each edge ``(i, k)`` the bolt turned about it in the sense of the load's moment
    ``M`` about it moves the third contact ``m`` at ``ω × (x_m - x_i)``; when that leaves
    the nut (along ``n_m``, into the bolt) the edge is returned as ``(M, (i, k))``.
    """
    out = []
    for i, k, m in ((1, 2, 0), (0, 1, 2), (0, 2, 1)):
        e = contacts[k].point - contacts[i].point
        e = e / max(float(np.linalg.norm(e)), 1e-300)
        moment = float(e @ np.cross(com - contacts[i].point, F))
        if moment < 0.0:
            e, moment = -e, -moment
        if float(np.cross(e, contacts[m].point - contacts[i].point) @ contacts[m].normal) > 0.0:
            out.append((moment, (i, k)))
    return out


def _end_contact(searcher: Searcher, pose: Pose, x: np.ndarray) -> ThreadContact:
    """One end ``x`` (world, on the bolt surface) of a line contact, as a ``line`` contact.

    The point stays at the end (a refinement would slide it to the valley's bottom); the
    normal is the nut's gap gradient there, into the bolt; the features are the valley's.
    """
    geo = searcher.geo
    c = refine(geo, pose, x)
    normal, scale = _gradient(geo.nut_gap, x)
    depth = -float(geo.nut_gap(x)) / max(scale, 1e-300)
    return ThreadContact(x, normal, "line", c.bolt_feature, c.nut_feature, depth, x, normal)


def _jump_contacts(
    searcher: Searcher,
    pose: Pose,
    pivots: list[np.ndarray],
    point: np.ndarray,
    line_ends: list[ThreadContact] | None = None,
) -> tuple[list[ThreadContact], list[np.ndarray]]:
    """The contacts of a turn ended ``"jump"``, and one point of each of their valleys.

    ``pivots`` (world) are the rolled pivots and ``point`` the place jumped to.  The points
    are grouped by valley (:meth:`~.valleys.Valleys.outside_basins`).  A point
    alone in its valley is refined as any contact; the points of a valley holding several
    span it as a short line, each an end at its place (:func:`_kept_end`).  The group of
    the place jumped to comes last.  ``line_ends``: the turn was about a line whose valley
    is the first pivot's; its ends stand for that pivot (docs/design.md §33).
    """
    members = [*pivots, point]
    anchors: list[np.ndarray] = []
    groups: list[list[int]] = []
    for i, x in enumerate(members):
        for k, a in enumerate(anchors):
            if not searcher.outside_basins(pose, x[None, :], [a])[0]:
                groups[k].append(i)
                break
        else:
            anchors.append(x)
            groups.append([i])
    order = sorted(range(len(groups)), key=lambda k: len(pivots) in groups[k])
    contacts: list[ThreadContact] = []
    valleys: list[np.ndarray] = []  # a lone contact's refined point: it may have moved
    for k in order:
        g = groups[k]
        if line_ends is not None and g[0] == 0:
            contacts += [*line_ends, *(_kept_end(searcher, pose, members[i]) for i in g[1:])]
            valleys.append(anchors[k])
        elif len(g) == 1:
            contacts.append(refine(searcher.geo, pose, members[g[0]]))
            valleys.append(contacts[-1].point)
        else:
            contacts += [_kept_end(searcher, pose, members[i]) for i in g]
            valleys.append(anchors[k])
    return contacts, valleys


def _kept_end(searcher: Searcher, pose: Pose, x: np.ndarray) -> ThreadContact:
    """An end ``x`` (world) of the short line a jump spans, as a ``line`` contact.

    The point keeps its place (its depth from the nut's gap there) and takes the normal of
    the exact contact refined from it (where the bolt's edge crosses the nut's crease, the
    creases' common normal), docs/design.md §33.
    """
    c = refine(searcher.geo, pose, x)
    depth = -_depth_b(searcher.geo, x, float(searcher.geo.nut_gap(x)))
    return ThreadContact(x, c.normal, "line", c.bolt_feature, c.nut_feature, depth, x, c.normal)


def _line_axis(
    searcher: Searcher, at: Pose, point: np.ndarray, F: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The chord of the line contact's valley through ``point``, turned the way the load is."""
    a, b, _ = searcher.valley_extent(at, point)
    u = b - a
    norm = float(np.linalg.norm(u))
    if norm <= 1e-9:  # the valley has shrunk to a point: its helix tangent
        geo = searcher.geo
        th, z = searcher.bolt_params(at, point)[0]
        t_b = np.array([-math.sin(th), math.cos(th), geo.hand * geo.lead / (2 * math.pi)])
        u, norm = at.R @ (t_b * float(geo.bolt_radius(np.asarray(th), np.asarray(z)))), 1.0
        norm = float(np.linalg.norm(u))
    u = u / norm
    if float(u @ np.cross(at.apply(searcher.geo.mass_centre) - a, F)) < 0.0:
        u = -u
    return a, u


def _line_step(
    searcher: Searcher,
    start: Start,
    pose: Pose,
    pivots: list[np.ndarray],
    line: tuple[int, np.ndarray, np.ndarray],
    history: list[Stage],
    path: list[np.ndarray],
    F: np.ndarray,
    mu: float,
    path_points: int,
    count: list[int],
) -> StartAnalysis | tuple[Pose, list[np.ndarray], bool]:
    """Step 3 when a pivot is a near-line contact (:func:`_line_pivot`).

    The line is held at the two ends of its valley, so with the point contact the bolt
    has three.  If the load turns the bolt about no edge of their triangle
    (:func:`_tipping_edges`), the three hold it: a stable three-point state (the force view
    decides on the point and the ends).  If it turns the bolt over the point and one end,
    the seed's step 3 goes on about those two (``(pose, pivots, True)``: without this rule
    on that turn).  If it turns it about the line's own chord (the natural two-contact
    motion of a line), the point lifts and the bolt turns about the line (its pivot
    rolling, the axis its valley's chord at each pose, in the load's sense) until a third
    contact (stable three-point on the ends and it), the centre of mass's lowest point
    (quasi-stable on the two ends) or the limit (unstable); a merged turn returns
    ``(pose, pivots, False)`` to go on with (docs/design.md §33).
    """
    geo = searcher.geo
    com_b = geo.mass_centre
    j, a, b = line
    p = pivots[1 - j]
    cp = refine(geo, pose, p)
    centre, u = _line_axis(searcher, pose, pivots[j], F)
    ends = [_end_contact(searcher, pose, x) for x in (a, b)]
    support = [cp, *ends]
    tips = _tipping_edges(support, pose.apply(com_b), F)
    if not tips:  # no edge of the three contacts' triangle lets the load turn the bolt
        history.append(Stage("stable_three_point", support, pose.apply(com_b)))
        res = _checked_finish(
            searcher,
            start,
            "stable_three_point",
            support,
            pose,
            history,
            path,
            F,
            mu,
            valleys=[cp.point, pivots[j]],
        )
        return _set(res, None, (centre, u))
    edge = max(tips)[1]
    if edge != (1, 2):  # over the point and one end: the seed's turn about the two pivots
        return pose, pivots, True

    def axis_line(at: Pose, piv: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        return _line_axis(searcher, at, piv[0], F)

    def com_stop(at: Pose, c: np.ndarray, axis: np.ndarray) -> float:
        return _com_min_angle(at.apply(com_b), c, axis)

    def lever_of(at: Pose, piv: list[np.ndarray], c: np.ndarray, axis: np.ndarray) -> float:
        a, b, _ = searcher.valley_extent(at, piv[0])
        length = max(float(np.linalg.norm(b - a)), 1e-9)
        return load_lever(at.apply(com_b), c, axis, F, length)

    turn = searcher.roll_until_contact(
        pose, [pivots[j]], axis_line, PHI_MAX, com_stop, [p], CLOSE_EXTRA, lever_of
    )
    path.extend(_com_path(turn.poses, com_b, path_points))
    if turn.end == "failed":
        return _failed(start, turn, history, path, "step 3 (line)")
    if turn.end in ("merged", "axis"):  # go on from the pivots left
        count[0] += 1
        if count[0] > MAX_MERGES:
            return _failed(start, _too_many(turn), history, path, "step 3 (line)")
        return turn.pose, turn.pivots, False
    end = turn.pose
    a, b, _ = searcher.valley_extent(end, turn.pivots[0])
    ends = [_end_contact(searcher, end, x) for x in (a, b)]
    centre, u = _line_axis(searcher, end, turn.pivots[0], F)
    valleys = [turn.pivots[0]]
    if turn.point is not None and turn.end == "jump":  # the line's low point jumped
        contacts, valleys = _jump_contacts(searcher, end, turn.pivots, turn.point, ends)
        state, restoring = "stable_three_point", None
    elif turn.point is not None:  # the third contact, and any the close met
        others = [*turn.pivots[1:], turn.point]
        contacts = [*ends, *(refine(geo, end, x) for x in others)]
        state, restoring = "stable_three_point", None
        valleys += others
    else:
        contacts = ends
        restoring = turn.end in ("stop", "kink")
        state = "quasi_stable_two_point" if restoring else "unstable_two_point"
    history.append(Stage(state, contacts, end.apply(com_b), turn.angle))
    res = _checked_finish(
        searcher, start, state, contacts, end, history, path, F, mu, valleys=valleys
    )
    return _set(_kinked(res, turn), restoring, (centre, u))


def _kinked(res: StartAnalysis, turn: Turn) -> StartAnalysis:
    """The note of a quasi-stable end at a kink of the rolled path, saying so.

    ``turn.end == "kink"``: the force view's disagreement gets its reason (§33).
    """
    if turn.end == "kink" and res.state == "quasi_stable_two_point" and not res.agree:
        why = (
            "the load's moment about the contact axis changes sign here without vanishing "
            "(a kink minimum of the centre of mass's height, no equilibrium about the axis)"
        )
        res.note = f"{why}; {res.note}" if res.note else why
    return res


def _too_many(turn: Turn) -> Turn:
    """The refusal of a search whose pivots kept merging."""
    why = f"the pivots merged (or a turn's axis turned over) more than {MAX_MERGES} times"
    return Turn(turn.angle, turn.pose, turn.pivots, None, "failed", turn.poses, why)


def _set(
    res: StartAnalysis, restoring: bool | None, pivot: tuple[np.ndarray, np.ndarray]
) -> StartAnalysis:
    """Record the restoring sense and the last rotation's pivot, unless the start failed."""
    if res.state != "search_failed":
        res.restoring, res.pivot = restoring, pivot
    return res


def _checked_finish(
    searcher: Searcher,
    start: Start,
    state: str,
    contacts: list[ThreadContact],
    pose: Pose,
    history: list[Stage],
    path: list[np.ndarray],
    F: np.ndarray,
    mu: float,
    valleys: list[np.ndarray] | None = None,
) -> StartAnalysis:
    """:func:`_finish` after the hard check of the rolling search.

    Every contact's depth of intersection and the least exact gap of all test points must
    lie within ``DEPTH_TOL · P``, and the contacts must be distinct (no two in one valley,
    :meth:`~.search.Searcher.merged`; ``valleys``: one point of each contact's valley
    instead of the contacts' points, where a line contact's two ends share one);
    otherwise the start is refused (``search_failed``).
    """
    tol = DEPTH_TOL * searcher.geo.pitch
    worst = max((c.depth for c in contacts), default=0.0)
    least = searcher.min_gap(pose, [])[0]
    points = [c.point for c in contacts] if valleys is None else valleys
    distinct = len(searcher.merged(pose, points)) + len(contacts) - len(points)
    if worst > tol or least < -tol or distinct < len(contacts):
        why = (
            f"refused: contact depth {worst:.3g} m / least test-point gap {least:.3g} m "
            f"beyond the tolerance {tol:.3g} m ({DEPTH_TOL:g} P)"
            if distinct == len(contacts)
            else f"refused: {len(contacts)} contacts but only {distinct} distinct valleys"
        )
        turn = Turn(0.0, pose, [c.point for c in contacts], None, "failed", [], why)
        return _failed(start, turn, history, path, state)
    return _finish(searcher, start, state, contacts, pose, history, path, F, mu)


def _failed(
    start: Start, turn: Turn, history: list[Stage], path: list[np.ndarray], step: str
) -> StartAnalysis:
    """The typed failure of a rolling rotation: no state, no force view, the reason."""
    last = history[-1].contacts if history else []
    return StartAnalysis(
        start, "search_failed", last, turn.pose, history, np.array(path), None,
        pivot=None, agree=True, note="", failure=f"{step}: {turn.failure}",
    )  # fmt: skip
