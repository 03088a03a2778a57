"""Two-point rolling realizability (DESIGN §9, Antali & Stepan).

A sphere (mass centre possibly off its centre, any inertia, any spin) touches one or two
fixed planes under gravity.  :func:`analyse` gives the Coulomb interval of the squeeze,
every limit direction of the slipping scenarios with its rate, consistency and label, and
the verdict; :func:`solve_rolling` wraps it as a :class:`~forcedist.Solution` whose
status is checked (:func:`check_forces` for ``optimal``, :func:`verify_evidence` of the
:class:`EmptyIntervalEvidence` for ``infeasible``; :func:`verify_solution` re-checks one);
:func:`simulate` integrates the motion with regularised Coulomb friction to confirm it.

Modules: :mod:`.model` (body, surfaces, problem), :mod:`.contact_space` (Newton–Euler in
contact space), :mod:`.coulomb` (RR forces, interval), :mod:`.trig` and :mod:`.limits`
(limit directions), :mod:`.analysis` (verdict), :mod:`.simulate`, :mod:`.io`.
"""

from .analysis import (
    VERDICTS,
    RollingAnalysis,
    analyse,
    check_forces,
    scales,
    solve_rolling,
    verify_evidence,
    verify_solution,
)
from .coulomb import EmptyIntervalEvidence
from .io import rolling_from_table, rolling_to_table
from .limits import LimitDirection
from .model import Plane, RollingProblem, Sphere
from .simulate import Trajectory, simulate

__all__ = [
    "VERDICTS",
    "EmptyIntervalEvidence",
    "LimitDirection",
    "Plane",
    "RollingAnalysis",
    "RollingProblem",
    "Sphere",
    "Trajectory",
    "analyse",
    "check_forces",
    "rolling_from_table",
    "rolling_to_table",
    "scales",
    "simulate",
    "solve_rolling",
    "verify_evidence",
    "verify_solution",
]
