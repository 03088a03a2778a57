"""The Hong–Cipra margin of a layout: ``s*``, its least-norm distribution and their check.

With ``m_i = atan(mu_i) - theta_i`` [rad] the margin of contact ``i`` and rates ``p_i > 0``,
:func:`search_margin` solves ``max s`` subject to ``m_i >= p_i s`` for every atom,
equilibrium and the bounds (``"weighted"``), or opens integer priority levels one after the
other, each fixed ``LEX_FIX`` below its value (``"lexicographic"``).  The forces are the
least-norm ones at ``s*`` with the solver's round-off projected out of the opened cones;
a level approached only as internal forces grow is ``not_attained``.  :func:`max_margin` is
the one-call form for any family: it builds the program, searches, and checks the answer
with the verification gate (:func:`forcedist.verify.admissibility`) in the cones of
``s*``.  The methods and their convergence: docs/design.md §5 and §26.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..backends import Backend, get_backend
from ..errors import InputError, SolverError
from ..layout import Layout
from ..verify import Admissibility, admissibility
from .algorithms import ALGORITHMS, FEAS_TOL, LevelResult, newton_search, solved
from .program import Opening, OpeningProgram

PRIORITY_MODES = ("weighted", "lexicographic")
BIND_TOL = 1e-6
"""A contact binds when some atom's margin is within this of its bound [rad]."""
LEX_FIX = 5e-8
"""Lexicographic mode: a fixed level is imposed this much below its value [rad], well above
the level searches' error, so that later levels do not depend on that error."""
UNBOUNDED_FORCE = 1e6
"""A distribution larger than this many load scales approaches ``s*`` only as internal
forces grow (``not_attained``)."""


@dataclass
class MarginResult:
    """What :func:`search_margin` finds.

    Attributes
    ----------
    status
        ``optimal``, ``not_attained`` (``x`` is ``None``), or a failed search's status
        (``infeasible``, ``solver_error``).
    x
        Least-norm distribution at ``s*`` (local coordinates, length ``nx``), or ``None``.
    level
        ``s*`` [rad] (lexicographic: the first stage's level), ``None`` if the search failed.
    levels
        Level of every stage [rad] (weighted: ``{0: s*}``).
    history
        Every verdict of the level searches, in order.
    binding
        Names of the contacts whose margin constraint is active at ``x``.
    message
        Notes of the search, in words.
    attained_with
        With ``not_attained``: the bound that would attain the level (``fn_max``).
    """

    status: str
    x: np.ndarray | None = None
    level: float | None = None
    levels: dict[int, float] = field(default_factory=dict)
    history: list[dict] = field(default_factory=list)
    binding: list[str] = field(default_factory=list)
    message: str = ""
    attained_with: str | None = None
    refuted: bool = False
    """A level the solver called empty was refuted by a checked distribution above it
    (status ``inaccurate``; :class:`~forcedist.margin.algorithms.LevelResult`)."""


def priorities(layout: Layout, mode: str) -> np.ndarray:
    """Rates ``p_i`` (weighted) or integer levels (lexicographic, validated), shape ``(n,)``."""
    prio = np.array([c.priority for c in layout.contacts])
    if mode == "lexicographic":
        for c in layout.contacts:
            if not float(c.priority).is_integer() or c.priority < 1:
                raise InputError(
                    f"contact {c.name!r}.priority",
                    "must be an integer level >= 1 in lexicographic mode",
                    c.priority,
                )
    return prio


def search_margin(
    prog: OpeningProgram,
    prio: np.ndarray,
    mode: str = "weighted",
    algorithm: str = "fast",
    param: float = 1e-8,
    warm: tuple[float, np.ndarray] | None = None,
    weighted: Opening | None = None,
) -> MarginResult:
    """The margin level(s) and distribution of ``prog`` (see the module docstring).

    Parameters
    ----------
    prog
        The opening program (its opening is changed in lexicographic mode).
    prio
        Priorities per contact (:func:`priorities`).
    mode
        ``"weighted"`` or ``"lexicographic"``.
    algorithm
        ``"fast"``, ``"bisection"`` or ``"incremental"``.
    param
        The method's tolerance [rad] (fast, bisection) or step [rad] (incremental).
    warm
        ``(s*, x)`` of an earlier answer of the same contacts: the fast method's start.
    weighted
        The weighted opening (default: rates ``prio``, no offsets).
    """
    weighted = Opening(prio, np.zeros(len(prio))) if weighted is None else weighted
    out = MarginResult("optimal")
    levels: dict[int, float] = {}
    found: np.ndarray | None = None  # the last distribution a stage returned
    stages = sorted({int(p) for p in prio}) if mode == "lexicographic" else [0]
    for lev in stages:
        if mode == "lexicographic":
            prog.set_opening(_lex_opening(prio, lev, levels))
        if mode == "weighted" and algorithm == "fast":
            res: LevelResult = newton_search(
                prog, 0.0, param, start=warm, finish=lambda s: finish_at(prog, s)
            )
        else:
            res = ALGORITHMS[algorithm](prog, 0.0, param)
        out.history.extend(
            {**h, "stage": lev} if mode == "lexicographic" else h for h in res.history
        )
        found = found if res.x is None else res.x
        out.message = res.message or out.message
        if res.status != "optimal" and (not levels or res.status in ("solver_error", "inaccurate")):
            out.status, out.refuted = res.status, res.refuted
            return out
        if res.level is None:  # a later stage is feasible at 0 up to round-off
            out.message = f"level {lev}: search found no level above 0 ({res.status})"
        levels[lev] = 0.0 if res.level is None else float(res.level)
    if found is None:  # the first stage is optimal, and an optimal search returns one
        raise SolverError("max_margin: the level search returned no distribution")
    if res.finished:  # the least-norm solve closed the search (found is its x)
        x = prog.project(found, levels[0])
    else:  # a later lexicographic stage that found nothing keeps an earlier stage's x
        x, levels = _least_norm(prog, prio, levels, mode, found, out, weighted)
    out.level, out.levels = levels[stages[0]], levels
    if float(np.abs(x).max()) > UNBOUNDED_FORCE * prog.scale:
        out.status = "not_attained"
        out.attained_with = "fn_max"
        out.message = (
            f"the level s* = {out.level:.6g} rad is approached only as internal "
            "forces grow without bound; fn_max bounds would attain it"
        )
        return out
    out.x = x
    bound = prio * out.level if mode == "weighted" else np.array([levels[int(p)] for p in prio])
    out.binding = _binding(prog, x, prog.alpha - bound)
    return out


@dataclass(frozen=True)
class MarginAnswer:
    """:func:`max_margin`'s answer: the search and the gate's check of its distribution.

    Attributes
    ----------
    result
        The search (:class:`MarginResult`).
    mu
        Friction coefficients of the cones of ``s*`` per contact, ``tan(beta_i(s*))``, or
        ``None`` without a level.
    check
        The gate's amounts of ``result.x`` in those cones, or ``None`` without a distribution.
    """

    result: MarginResult
    mu: np.ndarray | None
    check: Admissibility | None

    @property
    def verified(self) -> bool:
        """Whether the search is optimal and its distribution passes the gate."""
        return self.result.status == "optimal" and self.check is not None and self.check.passed


LEVEL_SLACK = 1e-8
"""Half-angle [rad] by which a margin answer's cones of ``s*`` are opened when its
distribution is checked: the accuracy the level is stated to (docs/design.md §14)."""


def level_mu(prog: OpeningProgram, s: float, slack: float = 0.0) -> np.ndarray:
    """Friction coefficient ``tan(beta_i(s) + slack)`` of every contact's cone at level ``s``.

    ``slack`` [rad] opens every cone by that much more (:data:`LEVEL_SLACK` for a check).
    """
    op = prog.opening
    beta = np.clip(prog.alpha - op.offset - op.rate * s + slack, 0.0, 0.5 * math.pi)
    return np.tan(np.minimum(beta, 0.5 * math.pi - 1e-12))


def max_margin(
    layout: Layout,
    backend: Backend | None = None,
    algorithm: str = "fast",
    tol: float = 1e-8,
    **options: Any,
) -> MarginAnswer:
    """The weighted Hong–Cipra margin of ``layout``, checked by the verification gate.

    ``options`` go to :func:`search_margin` (``warm``).  The distribution is checked by
    :func:`forcedist.verify.admissibility` in the cones of ``s*`` (:func:`level_mu`).
    """
    backend = backend or get_backend("clarabel")
    prio = priorities(layout, "weighted")
    opening = Opening(prio, np.zeros(layout.n))
    prog = OpeningProgram(layout, backend, opening)
    res = search_margin(prog, prio, "weighted", algorithm, tol, weighted=opening, **options)
    if res.level is None:
        return MarginAnswer(res, None, None)
    mu = level_mu(prog, res.level)
    check = None if res.x is None else admissibility(layout, res.x, mu)
    return MarginAnswer(res, mu, check)


def finish_at(prog: OpeningProgram, s: float) -> np.ndarray | None:
    """The least-norm distribution at level ``s``, or ``None`` (the fast method's ``finish``).

    ``None`` unless the solver returns one in the cones of ``s`` (to the verdicts' tolerance).
    """
    raw = prog.least_norm(s)
    if solved(raw) and prog.contains(raw.x, s, FEAS_TOL * prog.scale):
        return raw.x[: prog.layout.nx]
    return None


def _least_norm(
    prog: OpeningProgram,
    prio: np.ndarray,
    levels: dict[int, float],
    mode: str,
    fallback: np.ndarray,
    out: MarginResult,
    weighted: Opening,
) -> tuple[np.ndarray, dict[int, float]]:
    """Least-norm distribution at the found level(s), just below them.

    Just below so that the program keeps an interior; if the solver fails there, the level is
    lowered (at most 1e-7 rad, reported) or the search's own distribution is returned (with a
    message).
    """
    n = prog.layout.n
    delta = 1e-9 / max(1.0, float(prio.max())) if mode == "weighted" else LEX_FIX
    for drop in (delta, 10 * delta, 100 * delta):
        if mode == "weighted":
            prog.set_opening(weighted)
            s = levels[0] - drop
        else:
            prog.set_opening(Opening(np.zeros(n), np.array([levels[int(p)] - drop for p in prio])))
            s = 0.0
        raw = prog.least_norm(s)
        if solved(raw):
            if drop > delta:  # the level search overshot by round-off: report what holds
                levels = {k: val - (drop - delta) for k, val in levels.items()}
                out.message = f"least-norm solve needed the level lowered by {drop:.1e} rad"
            return prog.project(raw.x[: prog.layout.nx], s), levels
    out.message = (out.message + "; " if out.message else "") + (
        "least-norm solve at s* failed; returning the level search's distribution"
    )
    return prog.project(fallback, s), levels


def _lex_opening(prio: np.ndarray, lev: int, fixed: dict[int, float]) -> Opening:
    """Stage ``lev`` of the lexicographic mode.

    Level ``lev`` opens at rate 1, earlier levels are fixed just below their value, later levels
    keep their own cones.
    """
    rate = np.where(prio == lev, 1.0, 0.0)
    offset = np.array([fixed[int(p)] - LEX_FIX if int(p) in fixed else 0.0 for p in prio])
    return Opening(rate, offset)


def _binding(prog: OpeningProgram, x: np.ndarray, beta_bound: np.ndarray) -> list[str]:
    """Names of contacts with an atom within ``BIND_TOL`` of its cone.

    The cone has half-angle ``beta_bound`` [rad]; cones open beyond pi/2 never bind.
    """
    bound = beta_bound[prog.atom_contact]
    with np.errstate(invalid="ignore"):  # NaN angles (negligible forces) never bind
        binds = (prog.atom_angles(x) >= bound - BIND_TOL) & (bound < math.pi / 2)
    hit = np.bincount(prog.atom_contact, binds, minlength=prog.layout.n) > 0
    return [c.name for c, h in zip(prog.layout.contacts, hit, strict=True) if h]
