"""Rolling pivots: re-closing the contacts after each increment of a rotation.

(docs/design.md §33.)  After each rotation increment the pivots move to the lowest points
of their valleys and the bolt is moved by the least-norm twist that closes their gaps; a
new contact is a test point touching outside the pivots' valleys.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .contact import Pose, Turn, _gradient, _twisted, close_points
from .queries import ANGLE_TOL
from .valleys import DISTINCT, Valleys, _depth_b, _depth_n

ROLL_TOL = 1e-9
"""A rolled pivot's exact gap [m] is closed to within this (:meth:`Searcher.roll`)."""
ROLL_CAP = 1.0 / 40.0
"""Most total twist correction [pitches] of one rolled increment (:meth:`Searcher.roll`)."""
ROLL_ITER = 40
"""Most correction moves of one rolled increment."""
DEPTH_TOL = 1e-6
"""Largest depth of intersection [pitches] a rolling search's contacts may show; a deeper
one is refused (state ``search_failed``), never reported (docs/design.md §33)."""
ROLL_MIN_STEP = 1e-6
"""Smallest rotation increment [rad] tried before a failed roll is reported, or before two
pivots whose valleys merge in every smaller increment are merged into one contact."""
STOP_LEVER = 1e-7
"""A rolled two-point end's load lever about its contact axis, over the contacts' distance,
is at most this, or its bisection reached ``ANGLE_TOL`` (``moment_of`` of
:meth:`Rolling.roll_until_contact`); the force view's test is ten times looser."""
JUMP = 1e-5
"""Bolt-side move [pitches] of a pivot within one ``ANGLE_TOL`` increment that is a jump to
another low point of its valley, not a roll (:meth:`Rolling.roll_until_contact`)."""
AXIS_TURN = 0.5
"""A lever's sign change across two states whose axes are within 60° of opposite
(cosine below ``-AXIS_TURN``) is the axis's sense flipping, not the load's moment: the
turn ends ``"axis"`` (:meth:`Rolling.roll_until_contact`)."""
MAX_MERGES = 4
"""Most pivot merges (:meth:`Searcher.merged`) and restarts of a turn whose axis turned over
(``"axis"``) one rolling search may go through before it is refused (``search_failed``)."""
SIDE_H0 = 1.0 / 256.0
"""First step [pitches] of a pivot's nut-side minimum search (:meth:`Searcher.roll`)."""
SIDE_NEAR = 1.0 / 16.0
"""A nut-side minimum farther than this [pitches] from the bolt-side one is another contact."""
SIDE_SWITCHES = 3
"""Most side changes of one pivot in one :meth:`Searcher.roll`."""
SIDE_EDGE_TOL = 1e-8
"""Distance [m] from a kink of a solid's surface within which a pivot lies on its edge."""
CLOSE_EXTRA = 2
"""Most contacts met by the close of step 3's new contact that are added (each closed with
the others; ``extra`` of :meth:`Rolling.roll_until_contact`)."""
FD_AFTER = 3
"""Failed halvings in a row after which :meth:`Searcher.roll` takes its slopes by differences."""
FD_STEP = 1e-8
"""Twist step [m] of those differences (:meth:`Searcher._numeric_rows`)."""


class Rolling(Valleys):
    """Rotations about rolling pivots (``pivot="roll"``)."""

    def roll(
        self,
        pose: Pose,
        pivots: list[np.ndarray],
        subset: tuple[np.ndarray, np.ndarray] | None = None,
        polish: bool = False,
    ) -> tuple[Pose, list[np.ndarray], bool]:
        """Re-find the pivots as the lowest points of their valleys and restore contact.

        Each pivot moves to a local minimum of :meth:`surface_gap` near it and then to the
        lowest test point of its valley (:meth:`outside_basins`), if any lies lower, and
        descends again from there.  Its gap ``g_j`` is the exact separation on the side
        that owns the contact: a pivot whose nearby minimum of :meth:`nut_surface_gap` lies
        on a nut edge while the bolt point is on a bolt face (a nut edge on a bolt face, a
        kink of the bolt-side gap) is tracked on the nut surface, the rest on the bolt
        surface; once closed, a side whose minimum lies deeper (over its gradient norm)
        than the tracked one's takes over (at most :data:`SIDE_SWITCHES` times).  The bolt
        is then moved by the least-norm twist ``ξ = (v, L ω)`` that closes every ``g_j`` to
        first order, ``k_j s_j [n_j · v + ω · ((x_j - c) × n_j)] = -g_j`` (``n_j``, ``s_j``:
        the unit gradient, out of the other solid, of the side's gap function at the pivot
        ``x_j`` and its norm; ``c`` the pivots' mean; ``L`` the bolt's half-diagonal;
        :func:`_twisted`).  ``k_j`` is the secant factor of the previous move (the slope the
        gap showed over the slope predicted); a move that does not reduce the largest
        ``|g_j|`` is halved and retried, and after :data:`FD_AFTER` such halvings in a row
        (at an edge across an edge the one-sided gradient is not the slope) the rows are
        taken by differences of the re-found minima (:meth:`_numeric_rows`).  It stops
        when every ``|g_j| <= ROLL_TOL`` and no point of a valley lies lower.  ``subset``:
        the test points (:meth:`candidates`).  ``polish`` (a state's final pose): once
        closed, the minima are re-found with the kink-valley walk (:meth:`surface_min`) and
        the gaps closed again with them.

        Returns ``(pose, pivots (world: the bolt or nut surface point), ok)``; ``ok`` is
        ``False`` when the gaps could not be closed within :data:`ROLL_ITER` moves whose
        lengths ``|ξ|`` sum to at most ``ROLL_CAP · P`` (docs/design.md §33).
        """
        geo = self.geo
        cap = ROLL_CAP * geo.pitch
        L = math.hypot(geo.length, geo.size.d / 2)
        params = [self.bolt_params(pose, p)[0] for p in pivots]
        nparams = [np.array([math.atan2(p[1], p[0]), p[2]]) for p in pivots]
        nut_side = np.zeros(len(pivots), dtype=bool)  # the pivot lies on a nut edge
        switches = np.zeros(len(pivots), dtype=int)
        used = 0.0
        halved, numeric = 0, False  # failed halvings in a row; slopes by differences
        factor = np.ones(len(pivots))
        fine = False  # the minima found with the kink-valley walk
        # the last accepted base: (pose, its gaps, the move ξ, its centre, predicted change)
        last: tuple[Pose, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        for it in range(ROLL_ITER):
            walk = fine or numeric  # the kink-valley walk: a state's end, or slopes by differences
            found = [self.surface_min(pose, float(q[0]), float(q[1]), polish=walk) for q in params]
            nfound: list[tuple[float, float, float] | None] = [
                self.surface_min(pose, float(q[0]), float(q[1]), SIDE_H0 * geo.pitch, True, walk)
                if nut_side[j]
                else None
                for j, q in enumerate(nparams)
            ]
            tracked = [
                nf[2] if nf is not None else f[2] for f, nf in zip(found, nfound, strict=True)
            ]
            deeper = switched = False
            # the valleys' test points: at the first move and once closed (in between the
            # moves are corrections of at most ROLL_CAP P and the pivots stay in them)
            check = it == 0 or max(abs(t) for t in tracked) <= ROLL_TOL
            if check:
                x, g = self._gaps(pose, subset)
                for j, f in enumerate(found):
                    pivot = pose.apply(geo.bolt_point(f[0], f[1]))
                    low = np.flatnonzero(g < tracked[j] - ROLL_TOL)
                    low = low[np.argsort(g[low])][:256]
                    if not len(low):
                        continue
                    inside = ~self.outside_basins(pose, x[low], [pivot])
                    if inside.any():
                        q = self.bolt_params(pose, x[low[int(np.argmax(inside))]])[0]
                        again = self.surface_min(pose, float(q[0]), float(q[1]))
                        if again[2] < tracked[j] - ROLL_TOL:
                            found[j], deeper = again, True
                            nut_side[j], nfound[j] = False, None
                            tracked[j] = again[2]
                # the two-sided separation: a nut edge on a bolt face is a kink of the
                # bolt-side gap and a minimum of the nut-side one; each pivot is tracked on
                # the side whose minimum near it is the deeper (docs/design.md §33)
                for j, f in enumerate(found):
                    if switches[j] >= SIDE_SWITCHES:
                        continue
                    xb = pose.apply(geo.bolt_point(f[0], f[1]))
                    if it == 0 and not nut_side[j]:  # by the features: a nut edge on a bolt face
                        q = np.array([math.atan2(xb[1], xb[0]), xb[2]])
                        nf = self.surface_min(
                            pose, float(q[0]), float(q[1]), SIDE_H0 * geo.pitch, True, walk
                        )
                        y = geo.nut_point(float(nf[0]), float(nf[1]))
                        near = float(np.linalg.norm(y - xb)) <= SIDE_NEAR * geo.pitch
                        b_edge = geo.bolt_feature(pose.inverse(xb), SIDE_EDGE_TOL)[1]
                        n_edge = geo.nut_feature(y, SIDE_EDGE_TOL)[1]
                        if near and n_edge and not b_edge:
                            nparams[j], nfound[j], nut_side[j] = np.array(nf[:2]), nf, True
                            tracked[j] = nf[2]
                        continue
                    held = nfound[j]
                    if held is not None:  # on the nut side
                        y = geo.nut_point(float(held[0]), float(held[1]))
                        flip = _depth_b(geo, xb, f[2]) < _depth_n(geo, pose, y, held[2]) - ROLL_TOL
                    else:
                        q = np.array([math.atan2(xb[1], xb[0]), xb[2]])
                        nf = self.surface_min(
                            pose, float(q[0]), float(q[1]), SIDE_H0 * geo.pitch, True, walk
                        )
                        y = geo.nut_point(float(nf[0]), float(nf[1]))
                        near = float(np.linalg.norm(y - xb)) <= SIDE_NEAR * geo.pitch
                        flip = near and (
                            _depth_n(geo, pose, y, nf[2]) < _depth_b(geo, xb, f[2]) - ROLL_TOL
                        )
                    if flip:
                        nut_side[j] = not nut_side[j]
                        switches[j] += 1
                        switched = True
                        if nut_side[j]:
                            nparams[j], nfound[j], tracked[j] = np.array(nf[:2]), nf, nf[2]
                        else:
                            nfound[j], tracked[j] = None, f[2]
            params = [np.array(f[:2]) for f in found]
            for j, got in enumerate(nfound):
                if got is not None:
                    nparams[j] = np.array(got[:2])
            xs = [
                geo.nut_point(float(nparams[j][0]), float(nparams[j][1]))
                if nut_side[j]
                else pose.apply(geo.bolt_point(float(q[0]), float(q[1])))
                for j, q in enumerate(params)
            ]
            gaps = np.array(tracked)
            worst = float(np.max(np.abs(gaps)))
            if not deeper and not switched and worst <= ROLL_TOL:
                if fine or not polish:
                    return pose, xs, True
                fine, last = True, None  # closed: look again with the valley walk
                continue
            if deeper or switched:
                factor, last = np.ones(len(pivots)), None
            elif last is not None:
                base, g0, xi, c0, pred = last
                if worst >= float(np.max(np.abs(g0))):  # no better: halve the move, retry
                    used -= 0.5 * float(np.linalg.norm(xi))
                    halved += 1
                    if numeric and halved >= FD_AFTER:
                        # the difference rows stall too: were the base's minima its valleys'
                        # lowest points?  The moves' minima, searched again at the base, may
                        # lie lower (a flat valley whose search stalled above its bottom, so
                        # that no move could look better): then the base's gaps were misread,
                        # and the correction starts again from the base with the lower ones
                        reread = self._pivot_gaps(base, params, nparams, nut_side, walk)
                        if np.any(reread < g0 - ROLL_TOL):
                            pose, last, factor, halved = base, None, np.ones(len(pivots)), 0
                            continue
                    if halved >= FD_AFTER and not numeric:
                        # the one-sided gradients mislead (an edge across an edge): from
                        # the base, take the slopes by differences of the re-found minima
                        numeric, halved, last, pose = True, 0, None, base
                        continue
                    last = (base, g0, xi / 2, c0, pred / 2)
                    pose = _twisted(base, xi / 2, L, c0)
                    continue
                halved = 0
                safe = np.where(np.abs(pred) > 0.0, pred, 1.0)
                ratio = np.where(np.abs(pred) > 1e-3 * np.abs(g0).max(), (gaps - g0) / safe, 1.0)
                factor = factor * np.clip(ratio, 0.2, 5.0)
            c = np.mean(xs, axis=0)
            if numeric:
                J = self._numeric_rows(pose, params, nparams, nut_side, c, L, walk)
                factor = np.ones(len(pivots))
            rows = []
            for j, (xq, k) in enumerate(zip(xs, factor, strict=True)):
                if numeric:
                    break
                if nut_side[j]:  # the bolt's gap at the nut point: -s m · (motion there)
                    m, scale = _gradient(geo.bolt_gap, pose.inverse(xq))
                    n = -(pose.R @ m)
                else:
                    n, scale = _gradient(geo.nut_gap, xq)
                rows.append(k * scale * np.concatenate([n, np.cross(xq - c, n) / L]))
            if not numeric:
                J = np.array(rows)
            xi = np.linalg.lstsq(J, -gaps, rcond=None)[0]
            used += float(np.linalg.norm(xi))
            if used > cap and not numeric:  # a near-singular one-sided model: differences
                used -= float(np.linalg.norm(xi))
                numeric, halved, last = True, 0, None
                continue
            if used > cap:
                return pose, xs, False
            last = (pose, gaps, xi, c, J @ xi)
            pose = _twisted(pose, xi, L, c)
        xs = [
            geo.nut_point(float(nparams[j][0]), float(nparams[j][1]))
            if nut_side[j]
            else pose.apply(geo.bolt_point(float(q[0]), float(q[1])))
            for j, q in enumerate(params)
        ]
        return pose, xs, False

    def _numeric_rows(
        self,
        pose: Pose,
        params: list[np.ndarray],
        nparams: list[np.ndarray],
        nut_side: np.ndarray,
        centre: np.ndarray,
        length: float,
        polish: bool,
    ) -> np.ndarray:
        """The twist Jacobian ``(k, 6)`` of the pivots' gaps by forward differences.

        Each pivot's minimum (on its side, as :meth:`roll` finds it: :meth:`surface_min`
        from its parameters) is re-found at the pose moved by each unit twist of ``FD_STEP``
        [m] (``ξ = (v, L ω)`` about ``centre``); the differences over the step are the
        rows.  Used when the one-sided gradients mislead (docs/design.md §33).
        """

        def gaps(at: Pose) -> np.ndarray:
            return self._pivot_gaps(at, params, nparams, nut_side, polish)

        g0 = gaps(pose)
        cols = []
        for k in range(6):
            e = np.zeros(6)
            e[k] = FD_STEP
            cols.append((gaps(_twisted(pose, e, length, centre)) - g0) / FD_STEP)
        return np.column_stack(cols)

    def _pivot_gaps(
        self,
        pose: Pose,
        params: list[np.ndarray],
        nparams: list[np.ndarray],
        nut_side: np.ndarray,
        polish: bool,
    ) -> np.ndarray:
        """Each pivot's gap [m] at ``pose``, shape ``(k,)``.

        The local minimum on the pivot's side (:meth:`roll`), found by :meth:`surface_min`
        from its bolt (or nut) parameters.
        """
        h_nut = SIDE_H0 * self.geo.pitch
        out = []
        for j, q in enumerate(params):
            if nut_side[j]:
                n0, n1 = float(nparams[j][0]), float(nparams[j][1])
                f = self.surface_min(pose, n0, n1, h_nut, True, polish)
            else:
                f = self.surface_min(pose, float(q[0]), float(q[1]), polish=polish)
            out.append(f[2])
        return np.array(out)

    def roll_until_contact(
        self,
        pose: Pose,
        pivots: list[np.ndarray],
        axis_of: Callable[[Pose, list[np.ndarray]], tuple[np.ndarray, np.ndarray]],
        limit: float,
        stop_of: Callable[[Pose, np.ndarray, np.ndarray], float] | None = None,
        leaving: list[np.ndarray] | None = None,
        extra: int = 0,
        moment_of: Callable[[Pose, list[np.ndarray], np.ndarray, np.ndarray], float] | None = None,
    ) -> Turn:
        """Turn the bolt about its rolling pivots until a new contact appears.

        ``axis_of(pose, pivots) -> (centre, unit axis)`` gives the rotation axis at a pose
        (the sense is kept continuous); after each increment the pivots roll
        (:meth:`roll`) and the axis moves with them.  A new contact is a test point with
        gap ``<= 0`` outside the pivots' valleys (:meth:`touching`); the increment that
        meets it is bisected to :data:`ANGLE_TOL`.  ``stop_of(pose, centre, axis)``: the
        angle from a pose at which the rotation stops anyway (the centre of mass's lowest
        point about the present axis); ``limit``: the largest total angle [rad].

        Two pivots whose valleys merge after an increment (:meth:`merged`) are an overshoot
        first: the increment is halved.  If they merge down to :data:`ROLL_MIN_STEP`, or
        the contacts of the end pose merge, the rotation ends ``"merged"`` with the distinct
        pivots left (docs/design.md §33).

        ``leaving``: contacts at ``pose`` (world) that the turn lifts off; the valley of each
        is no new contact while the gap at its bolt point stays within :data:`DISTINCT`.
        ``extra``: most contacts met by the close of the new one that are added (the turn's
        ``pivots`` then list them after the old pivots); see ``close`` below.

        ``moment_of(pose, pivots, centre, axis)``: the load's moment about the rolled axis, in
        the turn's sense, over the load's size and the contacts' distance (a lever ratio).
        When given it is the stop rule: the rotation ends ``"stop"`` (``"kink"`` where the
        sign changes without a zero) where it changes sign (bisected until it is at most
        :data:`STOP_LEVER` or the increment :data:`ANGLE_TOL`), so a two-point end is an
        equilibrium about its own contact axis, with the moment restoring beyond it. Where
        the sign changes because a pivot jumped to another low point of its valley, both
        points touch and the turn ends ``"jump"`` with that point as the new contact.
        ``stop_of`` then only bounds the increment (twice the rigid turn's lowest point);
        the rotation does not end there.
        """
        geo = self.geo
        pose, pivots, ok = self.roll(pose, pivots)
        if not ok:
            why = "the pivots could not be brought into contact at the start of the rotation"
            return Turn(0.0, pose, pivots, None, "failed", [pose], why)
        kept = self.merged(pose, pivots)
        if len(kept) < len(pivots):
            return Turn(0.0, pose, kept, None, "merged", [pose])
        centre, axis = axis_of(pose, pivots)
        reach = float(np.max(np.linalg.norm(pose.apply(self.bolt.vertices) - centre, axis=1)))
        reach += geo.pitch
        coarse = geo.pitch / 40 / reach  # no feature is thinner than P/40 of motion
        window, slack = geo.pitch / 4 / reach, geo.pitch / 40
        cb = pose.inverse(pivots[0])
        ref: dict = {}

        def recull(phi: float, at: Pose) -> None:
            c = at.apply(cb)
            rb = np.linalg.norm(at.apply(self._bolt_points) - c, axis=1)
            rn = np.linalg.norm(self._nut_inner - c, axis=1)
            ref.update(
                phi=phi, c=c, sub=self.candidates(at, rb * window + slack, rn * window + slack)
            )

        lifted = [pose.inverse(x) for x in leaving or []]

        def test(phi: float, at: Pose, piv: list[np.ndarray]) -> tuple[float, np.ndarray | None]:
            if phi - ref["phi"] > window or np.linalg.norm(at.apply(cb) - ref["c"]) > slack:
                recull(phi, at)
            near = [at.apply(x) for x in lifted]
            near = [x for x in near if float(geo.nut_gap(x)) <= DISTINCT]
            return self.touching(at, [*piv, *near], ref["sub"])

        def advance(state: tuple, step: float) -> tuple | None:
            """The state turned by ``step`` and rolled, or ``None`` (the roll failed)."""
            at, piv, c0, a0 = state[:4]
            moved, piv2, ok = self.roll(at.rotated(c0, a0, step), piv, ref["sub"])
            if not ok:
                return None
            if len(self.merged(moved, piv2)) < len(piv2):  # no axis through merged pivots
                return moved, piv2, c0, a0, True
            c1, a1 = axis_of(moved, piv2)
            return moved, piv2, c1, (a1 if float(a1 @ a0) >= 0.0 else -a1), False

        def failed(state: tuple, phi: float, step: float) -> Turn:
            why = (
                f"the pivots could not be kept within {ROLL_TOL:.0e} m of contact by twist "
                f"corrections of at most {ROLL_CAP:g} P per increment (after {phi:.4g} rad, "
                f"increments down to {step:.1e} rad)"
            )
            return Turn(phi, state[0], state[1], None, "failed", poses, why)

        def merges(trial: tuple | None) -> bool:
            return trial is not None and trial[4]

        def merged_turn(angle: float, trial: tuple) -> Turn:
            """The turn ending ``"merged"`` at ``trial``'s pose, its distinct pivots kept."""
            poses.append(trial[0])
            return Turn(angle, trial[0], self.merged(trial[0], trial[1]), None, "merged", poses)

        def end_turn(angle: float, at: Pose, piv: list[np.ndarray], point, end: str) -> Turn:
            """The turn's end, or ``"merged"`` when its contacts merged at the end pose."""
            every = [*piv] if point is None else [*piv, point]
            kept = self.merged(at, every)
            if len(kept) < len(every):
                return Turn(angle, at, kept, None, "merged", poses)
            return Turn(angle, at, piv, point, end, poses)

        def close(at0: Pose, piv0: list[np.ndarray]) -> tuple[Pose, list[np.ndarray]]:
            """The contact pose closed on every pivot and the new contact (valley walk).

            The close moves the bolt, and a test point outside every valley may then
            overlap: a contact met by the close, added and closed with the others (at most
            ``extra`` times).  If a close fails the last pose stands (the depth
            check decides).
            """
            at, piv, ok = self.roll(at0, piv0, ref["sub"], polish=True)
            if not ok:
                return at0, piv0
            for _ in range(extra):
                g_new, met = self.touching(at, piv, None)
                if met is None or g_new >= -ROLL_TOL:
                    break
                at1, piv1, ok = self.roll(at, [*piv, met], None, polish=True)
                if not ok:
                    break
                at, piv = at1, piv1
            return at, piv

        def settle(state: tuple) -> tuple[Pose, list[np.ndarray]]:
            """The end pose with its pivots closed on the valley walk (or as it was)."""
            at, piv, ok = self.roll(state[0], state[1], ref["sub"], polish=True)
            return (at, piv) if ok else (state[0], state[1])

        state = (pose, pivots, centre, axis, False)
        recull(0.0, pose)
        phi = 0.0
        poses = [pose]
        g, point = test(phi, pose, pivots)
        if point is not None:
            at, piv = close(pose, [*pivots, point])
            poses[:] = [at]
            return end_turn(0.0, at, piv[:-1], piv[-1], "contact")

        def lever(trial: tuple) -> float:
            return math.inf if moment_of is None else moment_of(*trial[:4])

        def zero(step: float, trial: tuple) -> tuple[float, tuple, Turn | None] | Turn | None:
            """Where within ``step`` the lever changes sign: ``(angle, state, jump)``.

            ``jump``: the sign changed with no zero between two states ``ANGLE_TOL`` apart
            because a pivot jumped to another low point of its valley (more than
            :data:`JUMP` ``· P`` on the bolt): the turn ends ``"jump"`` where that point
            touches (:func:`jumped`).  Any other sign change without a zero is a kink: the
            stop stands before it, and the turn ends ``"kink"``.  A
            turn ``"axis"``: the two states' axes are within 60° of opposite (the sense
            kept from the increment's start is arbitrary where the axis turned about 90°
            within it), so the sign is the axis's, not the load's.  ``None``: a bisection
            state would not roll (the increment is to be halved).
            """
            lo, hi, lo_t, hi_t, at, t = 0.0, step, state, trial, step, trial
            while abs(lever(t)) > STOP_LEVER and hi - lo > ANGLE_TOL:
                at = 0.5 * (lo + hi)
                t_mid = advance(state, at)
                if t_mid is None:  # the main loop retries with a smaller increment
                    return None
                if merges(t_mid):
                    return merged_turn(phi + at, t_mid)
                t = t_mid
                if lever(t) > 0.0:
                    lo, lo_t = at, t
                else:
                    hi, hi_t = at, t
            if abs(lever(t)) <= STOP_LEVER:
                return at, t, None
            if float(lo_t[3] @ hi_t[3]) < -AXIS_TURN:  # the axis's sense flipped, not the load's
                poses.append(lo_t[0])
                return Turn(phi + lo, lo_t[0], list(lo_t[1]), None, "axis", poses)
            moves = [
                float(np.linalg.norm(lo_t[0].inverse(p) - hi_t[0].inverse(q)))
                for p, q in zip(lo_t[1], hi_t[1], strict=True)
            ]
            j = int(np.argmax(moves))
            if moves[j] > JUMP * geo.pitch:
                xb = hi_t[0].inverse(hi_t[1][j])  # the pivot's new place (bolt frame)
                found = jumped(lo, lo_t, xb)
                if found is None or isinstance(found, Turn):
                    return found
                lo, lo_t, end = found
                if end is not None:
                    return lo, lo_t, end
                kink[1] = xb
            kink[0] = True  # no zero: the stop stands at a kink before it
            return lo, lo_t, None

        def jumped(lo: float, lo_t: tuple, xb: np.ndarray) -> tuple | Turn | None:
            """The jump's end, the bolt point ``xb`` (bolt frame) of the pivot's new place.

            At the state ``lo_t`` before the jump the new place's gap is within ``δ`` and
            ``-DEPTH_TOL · P``: both places touch there (the new one open by at most ``δ``,
            as a line's ends may be). If it already overlaps, it met the nut earlier, inside
            the pivot's valley where the contact test does not look: the angle where its gap
            crosses zero is bisected (to ``DEPTH_TOL · P`` or ``ANGLE_TOL``), and the state
            there, the last where it is clear, stands for ``lo_t``. That pose is closed on
            the pivots and the new place (:func:`~.contact.close_points`); the closed pose,
            or else the pose as it was, is the jump's end if no test point and no span
            between the places (:meth:`span_min`) overlaps beyond ``DEPTH_TOL · P``. Returns
            ``(angle, state, jump turn)``, or ``(lo, lo_t, None)``: a kink before the jump
            (neither pose is clean, or the new place is farther than ``δ``; the main loop
            refuses a kink whose new place overlaps); ``None``: a bisection state would not
            roll (the increment is to be halved); a failed turn: the new place overlaps at
            the increment's start too.
            """
            tol = DEPTH_TOL * geo.pitch
            before = (lo, lo_t, None)  # a kink: the stop before the jump
            g_lo = float(geo.nut_gap(lo_t[0].apply(xb)))
            if g_lo > DISTINCT:
                return before
            if g_lo < -tol:
                if float(geo.nut_gap(state[0].apply(xb))) < -tol:
                    why = "a low point of a pivot's valley overlaps the nut before the jump"
                    return Turn(phi, state[0], state[1], None, "failed", poses, why)
                a, b, lo, lo_t = 0.0, lo, 0.0, state
                while b - a > ANGLE_TOL:
                    mid = 0.5 * (a + b)
                    t_mid = advance(state, mid)
                    if t_mid is None:
                        return None
                    if merges(t_mid):
                        return merged_turn(phi + mid, t_mid)
                    g_mid = float(geo.nut_gap(t_mid[0].apply(xb)))
                    if g_mid < -tol:
                        b = mid
                    else:
                        a, lo, lo_t = mid, mid, t_mid
                        if g_mid <= tol:
                            break
            base = lo_t[0]
            held = [*(base.inverse(x) for x in lo_t[1]), xb]
            # closed on the pivots and the new place, each held at its point of the bolt (a
            # roll would slide one into the other), or else as it is
            L = math.hypot(geo.length, geo.size.d / 2)
            closed, ok = close_points(geo.nut_gap, base, held, L, ROLL_TOL)
            for at in ([closed] if ok else []) + [base]:
                if self.min_gap(at, [])[0] >= -tol and self.span_min(at, held)[0] >= -tol:
                    piv = [at.apply(x) for x in held]
                    poses.append(at)
                    return lo, lo_t, Turn(phi + lo, at, piv[:-1], piv[-1], "jump", poses)
            return before

        cap = math.inf  # the increment after a bisection state that would not roll
        kink: list = [False, None]  # a kink stop, and the rejected jump's new place (bolt)
        while phi < limit - 1e-15:
            step = min(max(0.5 * g / reach, coarse), limit - phi, cap)
            stop = math.inf if stop_of is None else stop_of(state[0], state[2], state[3])
            if moment_of is None:
                ending = stop <= step
                step = min(step, stop)
            else:  # overshoot the rigid turn's lowest point: the lever's sign decides
                ending = False
                step = min(step, max(2.0 * stop, ROLL_MIN_STEP))
            trial = advance(state, step)
            # a smaller increment rolls less (a merge may be an overshoot)
            while (trial is None or merges(trial)) and step > ROLL_MIN_STEP:
                step, ending = 0.5 * step, False
                trial = advance(state, step)
            if trial is None:
                return failed(state, phi, step)
            if merges(trial):
                return merged_turn(phi + step, trial)
            if lever(trial) <= STOP_LEVER:  # the load's moment about the axis turned over
                found = zero(step, trial)
                if found is None:  # as for a failed roll: a smaller increment from here
                    if step <= ROLL_MIN_STEP:
                        return failed(state, phi, step)
                    cap = 0.5 * step
                    continue
                if isinstance(found, Turn):
                    return found
                step, trial, jump = found
                if jump is not None and test(phi + step, trial[0], trial[1])[1] is None:
                    return jump
                ending = True
            g_t, point = test(phi + step, trial[0], trial[1])
            if point is not None:
                lo, hi, hit = 0.0, step, (trial, point)
                while hi - lo > ANGLE_TOL:
                    mid = 0.5 * (lo + hi)
                    t_mid = advance(state, mid)
                    if t_mid is None:
                        return failed(state, phi, mid)
                    if merges(t_mid):
                        return merged_turn(phi + mid, t_mid)
                    _, p_m = test(phi + mid, t_mid[0], t_mid[1])
                    if p_m is not None:
                        hi, hit = mid, (t_mid, p_m)
                    else:
                        lo = mid
                # the vertex test sees the new valley late: close it with the pivots
                # (if that fails the bisected pose stands; the depth check decides)
                at, piv = close(hit[0][0], [*hit[0][1], hit[1]])
                poses.append(at)
                return end_turn(phi + hi, at, piv[:-1], piv[-1], "contact")
            state, phi, g, cap = trial, phi + step, g_t, math.inf
            poses.append(state[0])
            if ending:
                at, piv = settle(state)
                xb = kink[1]
                if xb is not None and float(geo.nut_gap(at.apply(xb))) < -DEPTH_TOL * geo.pitch:
                    why = "the stop before a pivot's jump overlaps the nut at the new place"
                    return Turn(phi, at, piv, None, "failed", poses, why)
                return end_turn(phi, at, piv, None, "kink" if kink[0] else "stop")
        return end_turn(phi, *settle(state), None, "limit")
