"""Screw-thread assembly: contact states of a bolt starting into a nut (docs/design.md §33).

After Wiedmann & Sturges (2006): ISO metric bolt and nut as exact helicoidal solids
(:mod:`.iso`, :mod:`.geometry`) and as trimesh meshes with coal collision models
(:mod:`.mesh`); the seed's contact search, lowered and pivoted on the meshes and refined on
the exact surfaces (:mod:`.search`); the contact states and their force view through the
core conic layer (:mod:`.analysis`, :mod:`.forces`); the orientation sweep with its state
map and design view (:mod:`.sweep`); files (:mod:`.keys`, :mod:`.io`), the answer
(:mod:`.answer`), figures (:mod:`.plots`) and bench cases (:mod:`.bench`).
"""

from __future__ import annotations

from typing import Any

from ..errors import InputError
from ..family import Family, Options
from ..solution import Solution
from ..text import result_lines
from .analysis import analyse_start
from .answer import ThreadResult, solve_thread
from .geometry import ThreadGeometry
from .io import thread_from_table, thread_to_table
from .iso import ThreadSize, parse_class, parse_size
from .keys import SCHEMA
from .model import Sweep, ThreadProblem
from .states import STATES, Start, StartAnalysis
from .sweep import SweepResult, run_sweep

__all__ = [
    "FAMILY",
    "STATES",
    "Start",
    "StartAnalysis",
    "Sweep",
    "SweepResult",
    "ThreadGeometry",
    "ThreadProblem",
    "ThreadResult",
    "ThreadSize",
    "analyse_start",
    "parse_class",
    "parse_size",
    "run_sweep",
    "solve_thread",
    "thread_from_table",
    "thread_to_table",
]


def _report_figures(problem: ThreadProblem, solution: Solution) -> list[tuple[str, Any]]:
    from .plots import report_figures

    return report_figures(problem, solution)


def _executor(field: str, value: Any) -> Any:
    if value is not None and not callable(getattr(value, "map", None)):
        raise InputError(field, "must have a map(fn, iterable) method (an executor)", value)
    return value


def _flag(field: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise InputError(field, "must be true or false", value)
    return value


def _bench_cases() -> dict:
    from ..bench.timing import cases_of

    return cases_of(f"{__name__}.bench")


FAMILY = Family(
    kind="thread",
    problem_type=ThreadProblem,
    load=thread_from_table,
    dump=thread_to_table,
    solve=solve_thread,
    options=Options(keywords={"executor": _executor, "progress": _flag}),
    summary=ThreadProblem.summary,
    report_figures=_report_figures,
    text=result_lines,
    bench_cases=_bench_cases,
    schema=SCHEMA,
)
"""The thread family (:mod:`forcedist.family`): no objective, cone or solver option (the
force view uses the exact cone and Clarabel through the core); a sweep takes ``executor``
(anything with ``map``) and ``progress`` (a tqdm bar)."""
