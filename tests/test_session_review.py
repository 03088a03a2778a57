"""Review of the session's trust and performance changes: cases each change missed.

- ``min_friction`` with every contact bounded by ``fn_max``: every ``F(mu)`` is compact,
  so the infimum is attained; the attainment test (``ATTAIN_RATIO``) alone must not answer
  ``not_attained`` ("set fn_max", which is set) where no squeeze exists at all
  (docs/design.md §17).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import forcedist as fd
from forcedist.distribution.min_friction import params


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
