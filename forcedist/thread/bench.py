"""Thread cases of ``forcedist bench`` (docs/design.md §12, §33).

- ``thread/start``: one start of ``problems/thread_m8_three_point.toml`` — the whole
  analysis (lowering, two pivots, exact refinement, force view) against the baseline of
  one coal distance query of the two meshes at the first-contact pose.
- ``thread/driver``: the same start searched with fixed pivots by the mesh driver against
  the exact driver (interleaved; the driver matters only there), target at most 1.5 times.
- ``thread/pivot``: the same start searched with the default rolling pivots against the
  fixed pivots (interleaved), target at most 5 times.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..bench.timing import (
    PROBLEMS,
    BenchRow,
    Cases,
    row,
    time_calls,
    time_interleaved,
    with_ratios,
)
from ..io import load_problem
from .analysis import analyse_start
from .model import ThreadProblem
from .search import Searcher
from .sweep import searcher_for

CASES = Cases()
"""This module's benchmark cases."""

BASELINE = "coal distance query (baseline)"
ROUTE = "analyse_start (search + force view)"


@CASES.case("thread/start")
def case_start(repeat: int) -> list[BenchRow]:
    """Median time of one start's analysis against one mesh distance query."""
    p = load_problem(PROBLEMS / "thread_m8_three_point.toml", ThreadProblem)
    s = searcher_for(p.geometry, p.mesh_deflection_deg)
    start = p.start
    if start is None:
        return []
    pose = s.lower(start.rotation(), np.asarray(start.offset))
    if pose is None:
        return []
    found = pose
    n = max(repeat // 50, 2)
    rows = [
        row("thread/start", BASELINE, time_calls(lambda: s.mesh_distance(found), 5 * n)),
        row(
            "thread/start",
            ROUTE,
            time_calls(lambda: analyse_start(s, start, p.mu, p.mass, p.push), n, warmup=1),
        ),
    ]
    return with_ratios(rows, BASELINE, {ROUTE: "<= 2000x"})


EXACT = "analyse_start, pivot='fixed', driver='exact' (baseline)"
MESH = "analyse_start, pivot='fixed', driver='mesh' (default driver)"
FIXED = "analyse_start, pivot='fixed' (baseline)"
ROLL = "analyse_start, pivot='roll' (default)"


def _two_searchers(
    case: str,
    repeat: int,
    names: tuple[str, str],
    options: tuple[dict[str, str], dict[str, str]],
    target: str,
) -> list[BenchRow]:
    """One start's analysis by two searchers, interleaved, the second against the first.

    ``options`` are :class:`Searcher` keywords; ``target`` the second's ratio target.
    """
    p = load_problem(PROBLEMS / "thread_m8_three_point.toml", ThreadProblem)
    start = p.start
    if start is None:
        return []
    searchers = [Searcher(p.geometry, p.mesh_deflection_deg, **o) for o in options]
    n = max(repeat // 50, 2)

    def job(s: Searcher) -> Callable[[], object]:
        return lambda: analyse_start(s, start, p.mu, p.mass, p.push)

    times = time_interleaved(
        {name: job(s) for name, s in zip(names, searchers, strict=True)},
        n,
        warmup=1,
    )
    rows = [row(case, name, t) for name, t in times.items()]
    return with_ratios(rows, names[0], {names[1]: target})


@CASES.case("thread/driver")
def case_driver(repeat: int) -> list[BenchRow]:
    """Median time of one start's analysis by the mesh driver against the exact driver."""
    options = ({"driver": "exact", "pivot": "fixed"}, {"driver": "mesh", "pivot": "fixed"})
    return _two_searchers("thread/driver", repeat, (EXACT, MESH), options, "<= 1.5x")


@CASES.case("thread/pivot")
def case_pivot(repeat: int) -> list[BenchRow]:
    """Median time of one start's analysis with rolling pivots against fixed pivots."""
    options = ({"pivot": "fixed"}, {"pivot": "roll"})
    return _two_searchers("thread/pivot", repeat, (FIXED, ROLL), options, "<= 5x")
