"""Objective ``max_margin``: Hong–Cipra margin against slip, contact priority (docs/design.md §5).

With ``m_i = atan(mu_i) - theta_i`` [rad] the margin of contact ``i`` and priorities
``p_i > 0``, it solves ``max s`` subject to ``m_i >= p_i s`` for every atom, equilibrium and
the bounds: the cones are opened together and ``s*`` is the first level at which they admit
a distribution.  The forces returned are the least-norm ones at ``s*``.  ``s* < 0`` is
``infeasible`` (with the certificate of the contacts' own cones); a level approached only as
internal forces grow is ``not_attained`` with ``attained_with = "fn_max"``.

Options: ``priority_mode`` (``"weighted"``: rates ``p_i``; ``"lexicographic"``: integer
levels, each fixed ``LEX_FIX`` rad below its value before the next), ``algorithm``
(``"fast"``, ``"bisection"``, ``"incremental"``: :mod:`forcedist.margin.algorithms`),
``step`` [rad] and ``tol`` [rad] (the search: :func:`forcedist.margin.search_margin`).
Results: ``margin_level = s*`` [rad], ``Solution.margins`` [rad], ``Solution.extra["binding"]``
(contacts whose margin constraint is active) and ``Solution.info["history"]`` (every
verdict of the level search, ``"undecided"`` and a re-search's ``"gap_tolerance"`` marked).

The fast method, its convergence and the warm re-solves of :class:`~forcedist.Distributor`:
docs/design.md §26.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ... import _validate as v
from ...backends import Backend
from ...headline import join_parts
from ...layout import Layout
from ...margin.algorithms import ALGORITHMS
from ...margin.program import Opening, OpeningProgram
from ...margin.search import (
    LEVEL_SLACK,
    PRIORITY_MODES,
    level_mu,
    priorities,
    search_margin,
)
from ..objective import Objective, Outcome

REFUTED_TOL = 1e-12
"""Solver gap tolerance of the second search after a refuted verdict (100 times tighter
than the default 1e-10)."""


def _positive(field: str, value: Any) -> float:
    return v.number(field, value, minimum=0.0, strict=True)


class MaxMargin(Objective):
    """Maximise the level s at which every margin atan(mu_i) - theta_i >= p_i s [rad] (Hong–Cipra).

    The cones are opened together at rates ``p_i`` (the contacts' ``priority``); the
    forces are the least-norm ones at ``s*`` (see this module's docstring).
    """

    name = "max_margin"
    options: ClassVar[Mapping[str, Any]] = {
        "priority_mode": lambda f, x: v.choice(f, x, PRIORITY_MODES),
        "algorithm": lambda f, x: v.choice(f, x, ALGORITHMS),
        "step": _positive,
        "tol": _positive,
    }

    def prepare(self, layout: Layout, backend: Backend, options: Mapping[str, Any]) -> MarginState:
        """The opening program of ``layout``, assembled once, with its persistent solvers.

        They are kept by :class:`~forcedist.Distributor` across re-solves with other loads.
        """
        prio = priorities(layout, options.get("priority_mode", "weighted"))
        opening = Opening(prio, np.zeros(layout.n))
        return MarginState(OpeningProgram(layout, backend, opening), prio, opening)

    def run(
        self,
        layout: Layout,
        backend: Backend,
        options: Mapping[str, Any],
        state: MarginState | None = None,
    ) -> Outcome:
        """Solve (see the module docstring), reusing ``state`` from :meth:`prepare`.

        ``state`` from a layout of the same contacts (only the wrench may differ) is reused and
        warm-starts the fast method from its previous answer.
        """
        mode = options.get("priority_mode", "weighted")
        algorithm = options.get("algorithm", "fast")
        param = {
            "fast": 1e-8,
            "bisection": options.get("tol", 1e-9),
            "incremental": options.get("step", 1e-3),
        }[algorithm]
        if state is None or not state.fits(layout, backend):
            state = self.prepare(layout, backend, options)
        else:
            state.prog.set_layout(layout)
        prio, prog = state.prio, state.prog
        prog.set_opening(state.opening)
        solves0, time0 = prog.solves, prog.solve_time_s
        warm = state.last if mode == "weighted" and algorithm == "fast" else None
        out = self._search(layout, prog, prio, mode, algorithm, param, warm, state.opening)
        out.solves, out.solve_time_s = prog.solves - solves0, prog.solve_time_s - time0
        if out.values.get("refuted") and prog.tolerance is None:
            # a level the solver called empty holds a checked distribution: search again
            # with REFUTED_TOL (docs/design.md §26); its verdicts stand or fall the same way
            tight = OpeningProgram(layout, backend, state.opening)
            tight.tolerance = REFUTED_TOL
            again = self._search(layout, tight, prio, mode, algorithm, param, None, state.opening)
            again.solves, again.solve_time_s = (
                out.solves + tight.solves,
                (out.solve_time_s + tight.solve_time_s),
            )
            # every verdict of both searches, the second's marked with its tolerance
            again.values["history"] = list(out.values.get("history", [])) + [
                {**h, "gap_tolerance": REFUTED_TOL} for h in again.values.get("history", [])
            ]
            if again.status in ("optimal", "not_attained"):
                again.message = join_parts(
                    again.message,
                    f"after a re-solve with gap tolerance {REFUTED_TOL:g} ({out.message})",
                )
            out = again
        if out.status == "optimal" and out.x is not None and mode == "weighted":
            state.last = (float(out.values["margin_level"]), out.x)
        return out

    def _search(
        self,
        layout: Layout,
        prog: OpeningProgram,
        prio: np.ndarray,
        mode: str,
        algorithm: str,
        param: float,
        warm: tuple[float, np.ndarray] | None,
        weighted: Opening,
    ) -> Outcome:
        res = search_margin(prog, prio, mode, algorithm, param, warm, weighted)
        out = Outcome("optimal", None, message=res.message)
        out.status = res.status  # the objective's claim stays the search's start (as before)
        out.values["history"] = res.history
        if res.refuted:  # no claim: the search's own verdicts contradict each other
            out.values["refuted"] = True
            out.claimed = "inaccurate"
        if res.level is None:
            return out
        out.values["margin_level"] = res.level
        out.values["algorithm"] = algorithm
        if res.x is None:
            out.attained_with = res.attained_with
            return out
        out.x = res.x
        if mode == "weighted":  # the gate checks the distribution in the cones of s*
            out.claim_mu = level_mu(prog, res.level, LEVEL_SLACK)
        out.values["binding"] = res.binding
        extra: dict[str, Any] = {"binding": res.binding}
        if mode == "lexicographic":
            extra["margin_levels"] = {str(k): val for k, val in res.levels.items()}
        out.values["extra"] = extra
        return out


@dataclass
class MarginState:
    """Per-layout state of ``max_margin`` (:meth:`MaxMargin.prepare`).

    Attributes
    ----------
    prog
        The opening program, assembled once, with its persistent solvers.
    prio
        Priorities ``p_i`` per contact [-], shape ``(n,)``.
    opening
        The weighted opening ``beta_i = alpha_i - p_i s``.
    last
        ``(s*, x)`` of the last optimal weighted answer [rad, local coordinates], the warm
        start of the next fast search, or ``None``.
    """

    prog: OpeningProgram
    prio: np.ndarray
    opening: Opening
    last: tuple[float, np.ndarray] | None = None

    def fits(self, layout: Layout, backend: Backend) -> bool:
        """Whether ``layout`` has this state's contacts (``Layout.with_wrench`` of it)."""
        return self.prog.backend is backend and layout.G is self.prog.layout.G
