"""The orientation sweep: the contact-state map and the design view (docs/design.md §33).

:func:`run_sweep` analyses every start of a grid (:class:`~.model.Sweep`) through an
optional executor (anything with ``map(fn, iterable)``, e.g. a
``concurrent.futures.ProcessPoolExecutor``; default serial) with a tqdm progress bar.
The map is the fraction of starts per final state and the state as a function of tilt and
yaw; the design view is the range of tilt and offset from which a start reaches a stable
three-point state, or a quasi-stable one with a restoring moment.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .analysis import analyse_start
from .geometry import ThreadGeometry
from .search import Searcher
from .states import STATES, Start, StartAnalysis

GOOD = ("stable_three_point", "quasi_stable_two_point", "line")
"""Final states a compliant start is designed to reach (quasi-stable only when restoring)."""


@lru_cache(maxsize=4)
def searcher_for(geo: ThreadGeometry, deflection_deg: float) -> Searcher:
    """One :class:`Searcher` per pair and deflection in each process (meshes are costly)."""
    return Searcher(geo, deflection_deg)


def analyse_job(job: tuple[ThreadGeometry, float, Start, float, float, float]) -> StartAnalysis:
    """``analyse_start`` of one ``(geometry, deflection, start, mu, mass, push)`` job."""
    geo, deflection, start, mu, mass, push = job
    return analyse_start(searcher_for(geo, deflection), start, mu, mass, push)


def is_good(a: StartAnalysis) -> bool:
    """Whether a start reaches a designed-for state (see :data:`GOOD`) that the cones hold.

    Stable three-point and line states count when the friction cones hold the load;
    quasi-stable two-point states when their axis moment restores and the force view
    confirms them (the five other components balance and the axis moment vanishes).
    """
    held = a.force is not None and a.force.held
    if a.state == "quasi_stable_two_point":
        return bool(a.restoring) and held
    return a.state in GOOD and held


@dataclass(frozen=True)
class SweepResult:
    """The contact-state map of a sweep.

    Attributes
    ----------
    starts
        The analyses, grid order.
    fractions
        Fraction of starts in each final state (:data:`~.analysis.STATES` order).
    tilts
        Distinct tilt values [rad], ascending.
    stable_fraction
        Fraction of starts with tilt ``<= tilts[i]`` that reach a :func:`is_good` state.
    good_tilt, good_offset
        The largest tilt [rad] and lateral offset [m] from which *every* start reaches a
        good state (the design view; ``-1`` when even the smallest fails).
    """

    starts: list[StartAnalysis]
    fractions: dict[str, float]
    tilts: np.ndarray
    stable_fraction: np.ndarray
    good_tilt: float
    good_offset: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "fractions": self.fractions,
            "tilts_deg": np.degrees(self.tilts).tolist(),
            "stable_fraction": self.stable_fraction.tolist(),
            "design": {
                "good_tilt_deg": math.degrees(self.good_tilt) if self.good_tilt >= 0 else None,
                "good_offset": self.good_offset if self.good_offset >= 0 else None,
            },
            "history": [
                {
                    **a.start.to_dict(),
                    "state": a.state,
                    "states": [s.state for s in a.history],
                    "margin": a.margin,
                    "agree": a.agree,
                }
                for a in self.starts
            ],
        }


def summarise(analyses: list[StartAnalysis]) -> SweepResult:
    """The map and design view of a list of analyses."""
    n = max(len(analyses), 1)
    fractions = {s: sum(a.state == s for a in analyses) / n for s in STATES}
    tilt = np.array([round(a.start.tilt, 12) for a in analyses])
    good = np.array([is_good(a) for a in analyses])
    tilts = np.unique(tilt)
    frac = np.array([good[tilt <= t].mean() if np.any(tilt <= t) else 0.0 for t in tilts])
    ok_tilt = -1.0
    for t in tilts:
        if good[tilt <= t].all():
            ok_tilt = float(t)
        else:
            break
    offset = np.array([math.hypot(*a.start.offset) for a in analyses])
    ok_off = -1.0
    for o in np.unique(offset):
        if good[offset <= o].all():
            ok_off = float(o)
        else:
            break
    return SweepResult(analyses, fractions, tilts, frac, ok_tilt, ok_off)


def run_sweep(
    geo: ThreadGeometry,
    starts: Iterable[Start],
    mu: float,
    mass: float,
    push: float,
    deflection_deg: float = 0.5,
    executor: Any = None,
    progress: bool = True,
) -> SweepResult:
    """Analyse every start (serially, or through ``executor.map``) and summarise them."""
    jobs = [(geo, deflection_deg, s, mu, mass, push) for s in starts]
    mapped = map(analyse_job, jobs) if executor is None else executor.map(analyse_job, jobs)
    if progress:
        from tqdm import tqdm

        mapped = tqdm(mapped, total=len(jobs), desc="thread starts", unit="start", leave=False)
    return summarise(list(mapped))
