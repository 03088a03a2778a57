"""The three level searches behind ``max_margin`` (docs/design.md §5).

They run on an :class:`~forcedist.margin.program.OpeningProgram`: the paper's
incremental opening, bisection, and the fast method (its argument: docs/design.md §26).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple, TypeGuard

import numpy as np

from ..backends import RawResult
from ..errors import SolverError
from .program import Measure, OpeningProgram

if TYPE_CHECKING:
    from ..backends.base import SolvedResult

FEAS_TOL = 1e-9
"""Cone tolerance of a feasibility verdict, relative to the load scale [-]."""
GAIN_TOL = 1e-9
"""Predicted gain [rad] below which the fast method has converged to the solver accuracy."""
T_ROOM = 10.0
"""Room [rad] of the max-t trials above ``s_max - L``: the model may predict past ``s_max``
(squeezing internal forces up to their bounds), so that ``t`` is never held by its cap."""
T_ROOM_MIN = 0.5
"""Once a step is known, the room is ``min(T_ROOM, max(T_ROOM_MIN, 4 |last step|))`` [rad]:
a tighter box on ``t`` saves the interior-point solver ~1 iteration a trial."""
UNDECIDED_TOL = 1e-6
"""A search stopped by a level the solver cannot decide still returns ``optimal`` (with a
message) when its proven bracket is this narrow [rad] (the agreement asked of the methods)."""
SLOPE_RANGE = (0.1, 10.0)
"""A trial's ``-dT/dL`` from its duals is used for its Newton step only within this range."""


# ---------------------------------------------------------------------------------------
@dataclass
class LevelResult:
    """Outcome of a level search.

    Attributes
    ----------
    status
        ``optimal``, ``infeasible`` (not even at ``s_lo``) or ``solver_error``.
    level
        ``s*`` [rad] (a level at which a distribution was found), or ``None``.
    x
        A distribution at ``level`` (local coordinates, length ``nx``), or ``None``.
    history
        ``{"level", "feasible"}`` per solve, in order.
    """

    status: str
    level: float | None = None
    x: np.ndarray | None = None
    history: list[dict] = field(default_factory=list)
    message: str = ""
    finished: bool = False
    """``x`` came from the ``finish`` callback of :func:`newton_search` (the final program)."""
    refuted: bool = False
    """A checked distribution reached above a level the solver's ``t < 0`` called empty:
    that verdict was wrong, and the status is ``inaccurate`` (docs/design.md §26)."""


def _feasible(prog: OpeningProgram, s: float, history: list[dict]) -> tuple[bool | None, RawResult]:
    """Verdict on level ``s`` for bisection and the incremental opening.

    ``True`` when a returned distribution lies in the cones of ``s`` (to ``FEAS_TOL`` of the load),
    ``False`` when proven empty, ``None`` when the solver cannot decide.
    """
    tol = FEAS_TOL * prog.scale
    raw = prog.solve(s)
    if solved(raw) and prog.contains(raw.x, s, tol):
        ok: bool | None = True
    elif raw.status == "infeasible":
        ok = False
    else:
        # a pure feasibility problem with a thin interior can defeat the solver; the
        # max-t program always has an interior and its sign decides
        alt = prog.solve(s, rho=prog.uniform_rho(s), cap=max(prog.s_max - s, 0.0), maximise_t=True)
        ok = None
        if alt.status == "infeasible":
            ok, raw = False, alt
        elif solved(alt):
            if prog.contains(alt.x, s, tol):
                ok, raw = True, alt
            elif alt.x[prog.t_idx] < 0.0 and _reliable(alt):
                ok, raw = False, alt
    history.append({"level": float(s), "feasible": bool(ok)})
    if ok is None:
        history[-1]["undecided"] = True
    return ok, raw


def _point(raw: RawResult) -> np.ndarray:
    """The distribution of a result :func:`_feasible` judged feasible.

    Such a result always carries one.
    """
    if raw.x is None:
        raise SolverError("a level judged feasible has no distribution")
    return raw.x


def incremental(prog: OpeningProgram, s_lo: float, step: float) -> LevelResult:
    """The paper's procedure: open every cone in steps of ``step`` [rad].

    The cones open from closed (``s_max``) in steps of ``step`` until a distribution exists; the
    first feasible level is returned (so ``s* - step < level <= s*``).  Below ``s_lo`` the problem
    is declared infeasible.
    """
    hist: list[dict] = []
    j = 0
    while True:
        s = prog.s_max - j * step
        if s < s_lo:
            s = s_lo
        ok, raw = _feasible(prog, s, hist)
        if ok is None:
            return LevelResult("solver_error", history=hist, message=f"at s={s}: {raw.message}")
        if ok:
            return LevelResult("optimal", s, _point(raw)[: prog.layout.nx], hist)
        if s <= s_lo:
            return LevelResult("infeasible", history=hist)
        j += 1


def bisection(prog: OpeningProgram, s_lo: float, tol: float) -> LevelResult:
    """Bisection on ``s`` in ``[s_lo, s_max]`` to a bracket width ``tol`` [rad].

    Returns the feasible end.  A midpoint the solver cannot decide is replaced by the points at
    0.382 and 0.618 of the bracket; if none decides, the search stops (``optimal`` with a message if
    the bracket is within ``UNDECIDED_TOL``, else ``solver_error``).
    """
    hist: list[dict] = []
    ok, raw = _feasible(prog, s_lo, hist)
    if ok is None:
        return LevelResult("solver_error", history=hist, message=raw.message)
    if not ok:
        return LevelResult("infeasible", history=hist)
    lo, hi, x = s_lo, prog.s_max, _point(raw)
    ok, raw = _feasible(prog, hi, hist)
    if ok:
        return LevelResult("optimal", hi, _point(raw)[: prog.layout.nx], hist)
    while hi - lo > tol:
        for frac in (0.5, 0.382, 0.618):  # an undecided midpoint: try other points once
            mid = lo + frac * (hi - lo)
            ok, raw = _feasible(prog, mid, hist)
            if ok is not None:
                break
        if ok is None:  # the solver cannot decide: stop with the proven bracket
            status = "optimal" if hi - lo <= UNDECIDED_TOL else "solver_error"
            return LevelResult(
                status,
                lo,
                x[: prog.layout.nx],
                hist,
                message=(
                    f"bisection: the solver could not decide {mid:.10g} rad ({raw.message}); "
                    f"s* is proven in [{lo:.10g}, {hi:.10g}]"
                ),
            )
        if ok:
            lo, x = mid, _point(raw)
        else:
            hi = mid
    return LevelResult("optimal", lo, x[: prog.layout.nx], hist)


def _reliable(raw: RawResult) -> bool:
    """True for a full-accuracy answer.

    The solvers' reduced-accuracy ones (Clarabel ``AlmostSolved``, cvxpy ``optimal_inaccurate``)
    come as status ``inaccurate``.
    """
    return raw.status == "optimal"


def solved(raw: RawResult) -> TypeGuard[SolvedResult]:
    """A distribution the solver claims optimal, at full or reduced accuracy.

    Its verdict is then taken only from the independent checks of :class:`OpeningProgram`.
    """
    return raw.x is not None and raw.claimed == "optimal"


class Trial(NamedTuple):
    """One max-t solve of the fast method.

    Attributes
    ----------
    feasible
        ``True``: ``x`` lies in the cones of the trial level; ``False``: the level is
        proven empty (``t < 0`` at full accuracy, or an infeasibility certificate);
        ``None``: the solver could not decide.
    t
        The model's ``T(L)`` [rad] (``-inf`` with a certificate).
    step
        The Newton step ``T(L) / -T'(L)`` [rad] (``t`` when the slope is unknown).
    x
        The trial's distribution (local coordinates, length ``nx``) or ``None``.
    measure
        Its :class:`~forcedist.margin.program.Measure` (``None`` with ``x``).
    level
        The level ``x`` reaches [rad] (``-inf`` without ``x``; the trial level if ``x`` is
        only in its cones to the verdict's tolerance).
    raw
        The solver's answer.
    """

    feasible: bool | None
    t: float
    step: float
    x: np.ndarray | None
    measure: Measure | None
    level: float
    raw: RawResult


def _trial(prog: OpeningProgram, s: float, ref: Measure | None, room: float = T_ROOM) -> Trial:
    """One max-t solve at level ``s``, ``t <= s_max - s + room``.

    The rates are those of the distribution measured by ``ref`` (uniform if ``None``).
    """
    # (rates of a reference with pulling atoms are clipped: only positive rates make a model)
    rho = prog.uniform_rho(s) if ref is None else np.maximum(prog.rho(ref, s), 0.0)
    raw = prog.solve(s, rho=rho, cap=max(prog.s_max - s, 0.0) + room, maximise_t=True)
    feas_tol = FEAS_TOL * prog.scale
    if solved(raw):
        t = float(raw.x[prog.t_idx])
        x = raw.x[: prog.layout.nx]
        m = prog.measure(x)
        d = None if ref is None else prog.slope(raw, s, ref)
        if d is not None and not SLOPE_RANGE[0] <= -d <= SLOPE_RANGE[1]:
            d = None
        step = t if d is None else t / -d
        level = prog.level_of(m)
        # level_of reads the opening contacts only; one held at a fixed level (rate 0,
        # lexicographic stages) is checked by contains.  (A tiny negative t: round-off.)
        if (level >= s and prog.all_open) or prog.contains(m, s, feas_tol):
            return Trial(True, max(t, 0.0), max(step, 0.0), x, m, max(level, s), raw)
        if t < 0.0 and _reliable(raw):
            return Trial(False, t, step, x, m, level, raw)
    elif raw.status == "infeasible":
        return Trial(False, -math.inf, -math.inf, None, None, -math.inf, raw)
    # undecided: ask the plain feasibility problem
    alt = prog.solve(s)
    if alt.status == "infeasible":
        return Trial(False, -math.inf, -math.inf, None, None, -math.inf, alt)
    if solved(alt):
        x = alt.x[: prog.layout.nx]
        m = prog.measure(x)
        level = prog.level_of(m)
        if (level >= s and prog.all_open) or prog.contains(m, s, feas_tol):
            return Trial(True, 0.0, 0.0, x, m, max(level, s), alt)
    return Trial(None, 0.0, 0.0, None, None, -math.inf, raw)


def newton_search(
    prog: OpeningProgram,
    s_lo: float,
    tol: float = 1e-8,
    max_iter: int = 40,
    start: tuple[float, np.ndarray] | None = None,
    finish: Callable[[float], np.ndarray | None] | None = None,
) -> LevelResult:
    """Safeguarded Newton iteration on the level (docs/design.md §26).

    Each trial solves, at a level ``L``, ``max t`` subject to ``sigma_r(x; L) >= rho_r t``
    with ``rho_r = -d sigma_r/ds`` at the previous trial's distribution.  Every trial
    feeds both ends of the bracket ``[lo, hi]``:

    - its distribution ``x`` reaches ``level_of(x)``, checked independently of the solver
      (:meth:`~forcedist.margin.program.OpeningProgram.contains`), which proves
      ``level_of(x) <= s*`` whichever side of ``s*`` the trial was on;
    - ``t < 0`` from a full-accuracy solve (or an infeasibility certificate) proves ``F(L)``
      empty: ``hi = L``.

    The next trial is the Newton estimate ``L + T(L)/-T'(L)`` (slope from the duals) plus
    ``tol/2``, so that once the estimate is accurate one trial lands just above ``s*`` and
    closes the bracket; if that trial is just too high, the next is ``tol/2`` below the
    estimate.  A trial with uniform rates (no reference yet) is followed by one at the level
    its distribution reached.  A trial outside ``(lo, hi)``, or any after two that did not
    halve the bracket, is replaced by the midpoint.  The search stops once
    ``hi - lo <= tol`` [rad] with ``hi`` proven (or ``lo`` reaches ``s_max``) and returns
    ``lo`` with its distribution.

    ``start = (level, x)`` (a warm start, e.g. the previous solve of a
    :class:`~forcedist.Distributor`): the first trial is made at ``level`` with the rates of
    ``x``.  Without it the first trial is at the level of the least-norm equilibrium with
    its rates (:meth:`~.program.OpeningProgram.least_squares_start`), or
    at ``s_lo`` with uniform rates if some atom of that equilibrium pulls.  Every verdict is
    the exact oracle's, so the proven bracket and the answer do not depend on the start.

    ``finish(level)`` (optional) solves the caller's final program at ``level`` and returns
    its distribution if that lies in the cones of ``level`` (to the verdict's tolerance),
    else ``None``.  When an aimed trial was just too high and its distribution does not
    close the bracket, ``finish`` is asked first at ``tol/2`` below the estimate: its answer
    then proves the lower end and is returned (``finished``), saving the separate trial.
    """
    hist: list[dict] = []
    feas_tol = FEAS_TOL * prog.scale
    lo, x_lo = -math.inf, None  # best level reached by a distribution found so far
    hi, hi_proven = prog.s_max, False
    warm = start is not None
    if start is None:
        start = prog.least_squares_start()
    if start is not None:
        trial, ref = min(max(float(start[0]), s_lo), prog.s_max), prog.measure(start[1])
    else:
        trial, ref = s_lo, None
    aim = 0.5 * tol
    room = T_ROOM_MIN if warm else T_ROOM
    undecided, retried = math.inf, False  # lowest level the solver could not decide
    aimed: float | None = None  # the estimate the last trial was aimed just above
    widths: list[float] = []
    for _ in range(max_iter):
        uniform = ref is None
        ok, t, step, x, m, level, raw = _trial(prog, trial, ref, room)
        hist.append({"level": float(trial), "feasible": bool(ok)})
        if ok is None:  # proves nothing: trials stay below it, but no bracket closes on it
            hist[-1]["undecided"] = True
            undecided = min(undecided, trial)
            if trial <= s_lo and lo < s_lo:
                return LevelResult("solver_error", history=hist, message=raw.message)
        if m is not None:
            # a distribution off its trial's cones reaches level_of exactly, but a contact
            # that does not open (rate 0) is only held by the solver: check it
            if (
                level > lo
                and level >= s_lo
                and (ok or prog.all_open or prog.contains(m, level, feas_tol))
            ):
                lo, x_lo = level, x
            ref = m
        if ok is False:  # proven empty
            hi, hi_proven = min(hi, trial), True
            if trial <= s_lo and lo < s_lo:
                return LevelResult("infeasible", history=hist)
        if lo >= prog.s_max - GAIN_TOL:  # (s* <= s_max by definition)
            return LevelResult("optimal", lo, x_lo, hist)
        if hi_proven and lo > hi + tol:
            # a distribution checked independently of the solver lies above a level a
            # full-accuracy t < 0 called empty (near an infimum approached only as internal
            # forces grow, the solver's t stays below 0 where distributions exist)
            return LevelResult(
                "inaccurate",
                lo,
                x_lo,
                hist,
                message=(
                    f"fast method: a distribution reaches {lo:.10g} rad, above the level "
                    f"{hi:.10g} rad the solver called empty"
                ),
                refuted=True,
            )
        if hi_proven and hi - lo <= tol * (1.0 + 1e-6):
            return LevelResult("optimal", lo, x_lo, hist)
        top = min(hi, undecided)  # trials stay below proven-empty and undecided levels
        if lo >= top - tol:  # only an undecided level closes the bracket: not a proof
            if not retried:  # once more, with other numbers (uniform rates)
                retried, undecided, trial, ref = True, math.inf, top, None
                continue
            if hi_proven and hi - lo <= UNDECIDED_TOL:
                return LevelResult(
                    "optimal",
                    lo,
                    x_lo,
                    hist,
                    message=(
                        f"fast method: the solver could not decide {top:.10g} rad; "
                        f"s* is proven within {hi - lo:.1e} rad"
                    ),
                )
            return LevelResult(
                "solver_error",
                lo,
                x_lo,
                hist,
                message=(
                    f"fast method: the solver could not decide the level {top:.10g} rad "
                    f"({raw.message}); a distribution reaches {lo:.10g} rad"
                ),
            )
        floor = max(lo, s_lo)
        if math.isfinite(step) and not uniform:
            room = min(T_ROOM, max(T_ROOM_MIN, 4.0 * abs(step)))
        estimate = None
        if (
            ok is False
            and aimed is not None
            and floor < aimed - aim
            and (not math.isfinite(t) or trial + step >= aimed - tol)
        ):
            guess = aimed - aim  # the aimed trial was just too high: just below the estimate
            if finish is not None and hi_proven and hi - guess <= tol * (1.0 + 1e-6):
                xf = finish(guess)
                hist.append({"level": float(guess), "feasible": xf is not None})
                if xf is not None:
                    return LevelResult("optimal", guess, xf, hist, finished=True)
                hist[-1]["undecided"] = True  # no distribution proves nothing either
        elif ok is None or not math.isfinite(t):
            guess = -math.inf
        elif ok and (uniform or trial + step <= floor + GAIN_TOL):
            # no estimate, or no gain predicted: try just above the level reached (the
            # offset growing while such trials stay feasible)
            guess, aim = floor + aim, 4.0 * aim
        else:
            estimate = max(trial + step, floor)
            aim = 0.5 * tol
            guess = estimate + aim
        bounded = hi_proven or undecided < math.inf
        widths.append(top - floor)
        slow = bounded and len(widths) > 2 and widths[-1] > 0.5 * widths[-3]
        if lo < s_lo and not s_lo < guess < top:  # no distribution yet, no usable estimate
            guess, estimate = s_lo, None
            cold = prog.least_squares_start() if warm else None
            warm = False  # a warm start that found nothing: the cold start instead
            if cold is not None and s_lo < cold[0] < top:
                guess, ref = cold[0], prog.measure(cold[1])
        elif bounded and (slow or not floor < guess < top):
            guess, estimate = 0.5 * (floor + top), None  # Newton slow or outside: bisect
            widths.clear()
        aimed = estimate
        trial = max(min(guess, prog.s_max), s_lo)
    if lo < s_lo:
        return LevelResult(
            "solver_error", history=hist, message=f"fast method: no level found in {max_iter} steps"
        )
    return LevelResult(
        "optimal",
        lo,
        x_lo,
        hist,
        message=f"fast method: bracket {hi - lo:.2e} rad after {max_iter} steps",
    )


ALGORITHMS: dict[str, Callable[..., LevelResult]] = {
    "fast": newton_search,
    "bisection": bisection,
    "incremental": incremental,
}
