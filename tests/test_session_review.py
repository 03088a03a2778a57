"""Review of the session's trust and performance changes: cases each change missed.

- ``min_friction`` with every contact bounded by ``fn_max``: every ``F(mu)`` is compact,
  so the infimum is attained; the attainment test (``ATTAIN_RATIO``) alone must not answer
  ``not_attained`` ("set fn_max", which is set) where no squeeze exists at all
  (docs/design.md §17).
- ``max_margin`` after a refuted empty verdict searches again (``REFUTED_TOL``): the
  history keeps both searches' verdicts, as the solve count does (docs/design.md §26).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import forcedist as fd
from forcedist.distribution.margin import max_margin
from forcedist.distribution.min_friction import params

DATA = Path(__file__).parent / "data"


def _leaning_fingers(tmp_path, fn_max: float) -> fd.DistributionProblem:
    """Two fingers at (±1, 0, 0) leaning by atan 0.3 off the line joining them (the squeeze
    of ``tests/test_fuzz.py``'s known answer), each with ``fn_max``.
    """
    c, s = math.cos(math.atan(0.3)), math.sin(math.atan(0.3))
    path = tmp_path / "p.toml"
    path.write_text(
        'kind = "distribution"\n[body]\nmass = 1.0\ncom = [0.0, 0.0, 0.0]\n'
        '[objective]\nname = "min_friction"\n'
        f"[[contacts]]\nposition = [1.0, 0.0, 0.0]\nnormal = [{-c}, {s}, 0.0]\nmu = 1.0\n"
        f"fn_max = {fn_max}\n"
        f"[[contacts]]\nposition = [-1.0, 0.0, 0.0]\nnormal = [{c}, {s}, 0.0]\nmu = 1.0\n"
        f"fn_max = {fn_max}\n"
    )
    return fd.load_problem(path)


@pytest.mark.parametrize("fn_max", [1e4, 1e6])
def test_bounded_normal_forces_attain_the_least_friction(tmp_path, fn_max):
    """The squeeze needs ``fn ~ C (mu - 0.3)^-1/2``; bounded by ``fn_max`` the least mu is
    attained just above 0.3 (``0.3 + (C / fn_max)²``, C from the fn_max = 100 answer), with a
    distribution that the gate checks.
    """
    p = _leaning_fingers(tmp_path, fn_max)
    sol = fd.solve(p)
    assert sol.status == "optimal", sol.message
    assert sol.check().passed and sol.forces is not None
    fn = np.array([f @ c.normal for f, c in zip(sol.forces, p.contacts, strict=True)])
    assert fn.max() <= fn_max * (1 + 1e-8)
    C = 100.0 * math.sqrt(fd.solve(_leaning_fingers(tmp_path, 100.0)).mu_required - 0.3)
    assert sol.mu_required == pytest.approx(0.3 + (C / fn_max) ** 2, rel=1e-6, abs=1e-9)
    # the attainment test alone (its ratio) reads this as a blow-up: the case is reached
    assert sol.info.get("tau") is not None
    taus = sol.info["tau"]
    assert taus[1] < params.ATTAIN_RATIO * taus[0]


def test_a_refuted_search_keeps_every_verdict_in_the_history():
    """``info["history"]`` lists every verdict of the level search (max_margin's module
    docstring) and ``info["solves"]`` counts the solves of both searches after a refuted
    verdict (docs/design.md §26): the first search's verdicts, including the refuted one,
    stay in the history, each search at 1-2 solves a verdict plus its least-norm solves.
    """
    problem = fd.load_problem(DATA / "fuzz_max_margin_unattained.toml")
    sol = fd.solve(problem, objective="max_margin")
    assert sol.status == "not_attained" and "called empty" in sol.message
    hist = sol.info["history"]
    first = [h for h in hist if "gap_tolerance" not in h]
    again = [h for h in hist if h.get("gap_tolerance") == max_margin.REFUTED_TOL]
    assert first and again and len(first) + len(again) == len(hist)
    # the first search proved a level empty that a distribution then exceeded
    assert any(not h["feasible"] and not h.get("undecided") for h in first)
    assert len(hist) <= sol.info["solves"] <= 2 * len(hist) + 6
