"""The thread family's answer: a :class:`~forcedist.Solution` with a :class:`ThreadResult`.

Status (docs/design.md §Statuses, §33): ``optimal`` when the state's force view holds the
load and the gate passed on the reported forces; ``infeasible`` when it cannot, with a
verified certificate (a pivot twist for one or two contacts); ``inaccurate`` when neither
could be checked; ``solver_error`` when the contact search failed (``search_failed``, with
its reason).  A sweep is ``optimal`` when every start was decided (held or with a
verified certificate).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..contacts import PointContact
from ..errors import SolverError
from ..solution import Solution, Status, contact_metrics
from .analysis import analyse_start
from .model import ThreadProblem
from .states import StartAnalysis
from .sweep import SweepResult, run_sweep, searcher_for

WORDS = {
    "stable_three_point": "stable three-point contact",
    "quasi_stable_two_point": "quasi-stable two-point contact",
    "unstable_two_point": "unstable two-point contact",
    "line": "seated on a line contact",
    "one_point": "one contact, the bolt topples",
    "no_contact": "no contact",
    "search_failed": "search failed, no state",
}


def headline_of(a: StartAnalysis) -> str:
    """One line, the answer first."""
    f = a.force
    text = WORDS[a.state]
    if a.state == "search_failed":
        return f"{text}: {a.failure}"
    if f is None:
        return text
    if a.state in ("stable_three_point", "line"):
        if f.held and f.margin is not None:
            text += f", held with margin {f.margin:.3f} rad ({math.degrees(f.margin):.2f}°)"
        else:
            text += ", but the friction cones cannot hold the load (certificate)"
    elif f.axis_moment is not None:
        sense = "restoring" if a.restoring else "not restoring"
        text += f", axis moment {f.axis_moment:+.3g} N·m ({sense})"
        text += (
            "; the other five components balance"
            if f.five_held
            else "; the other five components do not balance"
        )
    elif a.state == "one_point":
        text += " (pivot certificate)" if f.certificate is not None else ""
    if not a.agree and a.note:
        text += f" [disagree: {a.note}]"
    return text


@dataclass(frozen=True)
class ThreadResult:
    """The thread family's result (``Solution.result``).

    Attributes
    ----------
    state
        Final state of the start (one start), or ``"sweep"``.
    analysis
        The start's analysis (one start), else ``None``.
    sweep
        The sweep's map (a sweep), else ``None``.
    headline
        One line, the answer first.
    """

    state: str
    analysis: StartAnalysis | None
    sweep: SweepResult | None
    headline: str

    @property
    def margin(self) -> float | None:
        """Hong–Cipra margin [rad] of a held three-point state, else ``None``."""
        return None if self.analysis is None else self.analysis.margin

    def lines(self) -> list[str]:
        """The CLI text: contacts, state, margin or axis moment, headline."""
        out = [self.headline]
        a = self.analysis
        if a is not None:
            out.append(f"state: {a.state}  (history: {' -> '.join(s.state for s in a.history)})")
            for i, c in enumerate(a.contacts):
                p = c.point * 1e3
                out.append(
                    f"  c{i + 1}: {c.kind:4s} {c.bolt_feature}/{c.nut_feature} at "
                    f"({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f}) mm, normal "
                    f"({c.normal[0]:+.3f}, {c.normal[1]:+.3f}, {c.normal[2]:+.3f}), "
                    f"depth {c.depth * 1e9:.1f} nm"
                )
            f = a.force
            if f is not None and f.margin is not None:
                out.append(f"margin: {f.margin:.4f} rad")
            if f is not None and f.axis_moment is not None:
                out.append(f"axis moment: {f.axis_moment:+.4g} N·m (restoring: {a.restoring})")
        if self.sweep is not None:
            fr = ", ".join(f"{k} {v:.0%}" for k, v in self.sweep.fractions.items() if v)
            out.append(f"states: {fr}")
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON keys: ``headline``, ``state``, ``contacts``, ``margin`` and the rest."""
        out: dict[str, Any] = {
            "headline": self.headline,
            "state": self.state,
            "margin": self.margin,
        }
        a = self.analysis
        if a is not None:
            f = a.force
            out["contacts"] = [c.to_dict() for c in a.contacts]
            out["history"] = [s.to_dict() for s in a.history]
            out["com_path"] = a.com_path.tolist()
            out["axis_moment"] = None if f is None else f.axis_moment
            out["restoring"] = a.restoring
            out["five_components_held"] = None if f is None else f.five_held
            out["agree"] = a.agree
            out["note"] = a.note
            out["failure"] = a.failure
            out["start"] = a.start.to_dict()
            out["pose"] = None if a.pose is None else a.pose.to_dict()
        else:
            out["contacts"] = []
        if self.sweep is not None:
            out["sweep"] = self.sweep.to_dict()
        return out


def _decided(a: StartAnalysis) -> bool:
    f = a.force
    if f is None:
        return False
    if f.held:
        return f.check is None or f.check.passed or f.margin is None
    return (f.certificate is not None and f.certificate.verified) or a.state == "no_contact"


def solve_thread(problem: ThreadProblem, executor: Any = None, progress: bool = False) -> Solution:
    """Search the contacts of the start (or every start of the sweep) and check the forces."""
    t0 = time.perf_counter()
    geo = problem.geometry
    if problem.sweep is not None:
        res = run_sweep(
            geo, problem.sweep.starts(), problem.mu, problem.mass, problem.push,
            problem.mesh_deflection_deg, executor, progress,
        )  # fmt: skip
        frac = res.fractions
        good = res.stable_fraction[-1] if len(res.stable_fraction) else 0.0
        head = (
            f"{good:.0%} of {len(res.starts)} starts reach a stable or restoring state "
            f"(stable three-point {frac['stable_three_point']:.0%}, quasi-stable two-point "
            f"{frac['quasi_stable_two_point']:.0%}, "
            f"unstable two-point {frac['unstable_two_point']:.0%})"
        )
        disagree = sum(not a.agree for a in res.starts)
        if disagree:
            head += f"; the force view disagrees with the geometric state on {disagree}"
        decided = all(_decided(a) for a in res.starts)
        result = ThreadResult("sweep", None, res, head)
        return Solution(
            kind="thread", status="optimal" if decided else "inaccurate", objective="equilibrium",
            contacts=[], forces=np.zeros((0, 3)), moments=np.zeros((0, 3)), margins=np.zeros(0),
            utilization=np.zeros(0), reference_point=np.zeros(3), solver="clarabel",
            solve_time_s=time.perf_counter() - t0, cone="exact (second-order cone)",
            message="" if decided else "some starts could not be decided", result=result,
        )  # fmt: skip
    if problem.start is None:  # a problem has a start or a sweep (checked at load)
        raise SolverError("a thread problem without a sweep needs a start")
    a = analyse_start(
        searcher_for(geo, problem.mesh_deflection_deg),
        problem.start,
        problem.mu,
        problem.mass,
        problem.push,
        stop=problem.stop,
    )
    return solution_of(a, problem.mu, time.perf_counter() - t0)


def solution_of(a: StartAnalysis, mu: float, elapsed: float) -> Solution:
    """The :class:`~forcedist.Solution` of one start's analysis."""
    f = a.force
    names = [f"c{i + 1}" for i in range(len(a.contacts))]
    forces = np.full((len(a.contacts), 3), np.nan) if f is None else np.asarray(f.forces)
    if forces.shape != (len(a.contacts), 3):
        forces = np.full((len(a.contacts), 3), np.nan)
    moments = np.zeros_like(forces)
    pcs = [
        PointContact(name=n, position=c.point, normal=c.normal, mu=mu)
        for n, c in zip(names, a.contacts, strict=True)
    ]
    if f is not None and f.held and np.all(np.isfinite(forces)):
        m = contact_metrics(pcs, forces, moments)
        margins, util = m.margins, m.utilization
    else:
        margins = util = np.full(len(a.contacts), np.nan)
    if f is not None and f.held:
        status: Status = "optimal" if f.check is None or f.check.passed else "inaccurate"
    elif a.state == "no_contact" or (
        f is not None and f.certificate is not None and f.certificate.verified
    ):
        status = "infeasible"
    else:
        status = "inaccurate"
    message = a.note
    if status == "inaccurate" and not message:
        message = "the force view could not be verified"
    if a.state == "search_failed":
        status, message = "solver_error", a.failure
    if a.state == "no_contact":
        message = "no contact: nothing holds the bolt against the load"
    return Solution(
        kind="thread", status=status, objective="equilibrium", contacts=names, forces=forces,
        moments=moments, margins=margins, utilization=util,
        reference_point=np.zeros(3) if not a.contacts else a.contacts[0].point,
        solver="clarabel", solve_time_s=elapsed, margin_level=None if f is None else f.margin,
        certificate=None if f is None else f.certificate, cone="exact (second-order cone)",
        message=message, result=ThreadResult(a.state, a, None, headline_of(a)),
    )  # fmt: skip
