"""Realizability of (two-point) rolling: the verdict of DESIGN §9.

- ``not_realizable``: the Coulomb interval is empty (the consistent repelling directions,
  if any, are reported; if none, the first-order analysis finds no way out of rolling).
- ``ambiguous``: the interval is non-empty *and* a consistent repelling limit direction
  exists (rolling and slipping are both consistent).
- ``realizable``: otherwise.

Neutral directions (``|rho| <= 1e-9 |g|``) are RR states at the friction limit and never
count as repelling.  With one surface the same rules apply to the degenerate interval
(``[0, 0]`` or empty, :mod:`.coulomb`) and the single scenario ``S``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..solution import Solution, contact_metrics
from ..wrench import grasp_map
from .contact_space import ContactSpace, contact_space
from .coulomb import RollingForces, coulomb_interval, representative_squeeze, rolling_forces
from .limits import LimitDirection, limit_directions
from .model import RollingProblem

VERDICTS = ("realizable", "ambiguous", "not_realizable")


@dataclass
class RollingAnalysis:
    """Everything the rolling analysis finds.

    Attributes
    ----------
    interval
        Coulomb interval of the squeeze ``(lo, hi)`` [N] or ``None`` (empty).
    squeeze
        The squeeze at which :attr:`forces` are taken [N] (``nan`` if the interval is
        empty); see :func:`.coulomb.representative_squeeze`.
    forces
        All-rolling contact forces at :attr:`squeeze` [N], shape ``(n, 3)`` (NaN if empty).
    rolling
        The whole family of all-rolling forces.
    directions
        Every limit direction of every slipping scenario.
    verdict
        ``realizable``, ``ambiguous`` or ``not_realizable``.
    degenerate
        Scenarios whose root function vanished identically.
    space
        The contact-space dynamics at the instant.
    """

    interval: tuple[float, float] | None
    squeeze: float
    forces: np.ndarray
    rolling: RollingForces
    directions: list[LimitDirection]
    verdict: str
    degenerate: list[str]
    space: ContactSpace
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def repelling(self) -> list[LimitDirection]:
        """Consistent repelling limit directions."""
        return [d for d in self.directions if d.consistent and d.label == "repelling"]


def problem_space(problem: RollingProblem) -> ContactSpace:
    """:class:`ContactSpace` of the problem at its rolling instant."""
    b = problem.body
    return contact_space(b.mass, b.com_offset, b.theta, problem.omega, b.gravity, b.radius,
                         problem.normals)


def gravity_scale(problem: RollingProblem) -> float:
    """``|g|`` [m/s²] for the neutral tolerance (1 if gravity is zero)."""
    g = float(np.linalg.norm(problem.body.gravity))
    return g if g > 0 else 1.0


def analyse(problem: RollingProblem) -> RollingAnalysis:
    """Coulomb interval, limit directions and verdict of a rolling problem."""
    space = problem_space(problem)
    rf = rolling_forces(space, problem.e_ab)
    interval = coulomb_interval(rf, problem.normals, problem.mus)
    weight = problem.body.mass * gravity_scale(problem)
    if interval is None:
        lam, forces = math.nan, np.full((problem.n, 3), np.nan)
    else:
        lam = representative_squeeze(interval, weight)
        forces = rf.at(lam)
    dirs, degenerate = limit_directions(space, problem.mus, gravity_scale(problem))
    repelling = any(d.consistent and d.label == "repelling" for d in dirs)
    if interval is None:
        verdict = "not_realizable"
    elif repelling:
        verdict = "ambiguous"
    else:
        verdict = "realizable"
    return RollingAnalysis(interval, lam, forces, rf, dirs, verdict, degenerate, space,
                           info={"reason": verdict_reason(interval, dirs)})


def verdict_reason(interval: tuple[float, float] | None, dirs: list[LimitDirection]) -> str:
    """The verdict in words (which directions decide it)."""
    rep = [f"{d.scenario} (rho {d.rho:.4g} m/s^2)" for d in dirs
           if d.consistent and d.label == "repelling"]
    if interval is None:
        if rep:
            return "empty Coulomb interval; consistent repelling: " + ", ".join(rep)
        return ("empty Coulomb interval; the first-order analysis (contacts kept) finds no "
                "consistent repelling limit direction")
    if rep:
        return "rolling forces exist, and slipping is consistent too: " + ", ".join(rep)
    return "rolling forces exist and no consistent limit direction is repelling"


def newton_euler_residual(problem: RollingProblem, forces: np.ndarray,
                          accelerations: np.ndarray) -> float:
    """``||G f + w_g - (m a_G, Theta alpha + omega × Theta omega)||`` [N, N·m], about ``G``.

    Uses the core grasp map of the contacts; an independent check of the solve.
    """
    b = problem.body
    G0 = b.mass_centre
    Gm = grasp_map([a for c in problem.contacts() for a in c.atoms()], G0)
    local = np.concatenate([c.frame.T @ f for c, f in zip(problem.contacts(), forces,
                                                          strict=True)])
    a_C, alpha = accelerations[:3], accelerations[3:]
    w, e, th = problem.omega, b.com_offset, b.theta
    a_G = a_C + np.cross(alpha, e) + np.cross(w, np.cross(w, e))
    inertial = np.concatenate([b.mass * a_G, th @ alpha + np.cross(w, th @ w)])
    applied = np.concatenate([b.mass * b.gravity, np.zeros(3)])
    return float(np.linalg.norm(Gm @ local + applied - inertial))


def solve_rolling(problem: RollingProblem, objective: str | None = None, cone: str | None = None,
                  solver: str | None = None, **options: Any) -> Solution:
    """Solve a rolling problem (the ``FAMILY_SOLVERS["rolling"]`` entry, DESIGN §11).

    ``objective``, ``cone``, ``solver`` and options do not apply to the rolling analysis
    (closed-form linear algebra and polynomial roots; the cones are the exact Coulomb
    cones): giving one is an :class:`~forcedist.errors.InputError`.

    Returns
    -------
    Solution
        ``status`` ``optimal`` (rolling forces exist: the Coulomb interval is non-empty)
        or ``infeasible`` (empty interval); ``forces`` the RR forces at the
        representative squeeze (NaN when empty; see
        :func:`.coulomb.representative_squeeze`), ``residual`` the Newton–Euler residual
        of those forces (core grasp map about the mass centre).  ``extra`` carries
        ``coulomb_interval`` (``[lo, hi]`` [N], an unbounded end is JSON ``null``; the whole
        value is ``null`` when empty), ``verdict``, ``limit_directions`` (one dict per
        direction: ``scenario``, ``directions``, ``angles``, ``weights``, ``rates``,
        ``rho``, ``normal_forces``, ``forces``, ``consistent``, ``label``, ``degenerate``),
        ``squeeze``, ``e_ab`` and ``degenerate``.
    """
    for name, value in (("objective", objective), ("cone", cone), ("solver", solver),
                        *options.items()):
        if value is not None:
            raise InputError(name, "does not apply to a rolling problem", value)
    t0 = time.perf_counter()
    an = analyse(problem)
    elapsed = time.perf_counter() - t0
    n = problem.n
    contacts = problem.contacts()
    nan = np.full(n, np.nan)
    status = "optimal" if an.interval is not None else "infeasible"
    sol = Solution(
        kind="rolling", status=status, objective="rolling_realizability",
        contacts=[c.name for c in contacts], forces=an.forces,
        moments=np.zeros((n, 3)) if an.interval is not None else np.full((n, 3), np.nan),
        margins=nan.copy(), utilization=nan.copy(),
        reference_point=problem.body.mass_centre.copy(), solver="closed-form",
        solve_time_s=elapsed, cone="exact (Coulomb)",
        message="" if not an.degenerate else
        f"degenerate scenarios {an.degenerate}: a continuum of limit directions; sampled",
        info={"analysis": an},
    )
    if an.interval is not None:
        metrics = contact_metrics(contacts, an.forces, np.zeros((n, 3)))
        sol.margins, sol.utilization = metrics.margins, metrics.utilization
        sol.info["metrics"] = metrics
        acc = an.space.accelerations(an.forces)
        sol.residual = newton_euler_residual(problem, an.forces, acc)
    sol.extra.update({
        "coulomb_interval": None if an.interval is None else list(an.interval),
        "verdict": an.verdict,
        "verdict_reason": an.info["reason"],
        "limit_directions": [d.to_dict() for d in an.directions],
        "squeeze": an.squeeze if an.interval is not None else None,
        "squeeze_choice": "interval midpoint (one body weight inside a half-open interval)",
        "e_ab": None if problem.e_ab is None else problem.e_ab.tolist(),
        "degenerate": an.degenerate,
    })
    return sol
