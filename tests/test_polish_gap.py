"""The active-set polish accepts only a KKT point with a small duality gap (docs/design.md §15).

Two cases of the 10,000-problem fuzz (``tests/test_fuzz.py``, slow), where a polished
``track`` answer passed every residual test and was labelled ``optimal`` while its value
lay above the optimum:

- ``fuzz_track_closed_pyramid``: an 8-facet pyramid of μ = 1e-6 held at its facets met the
  residual tests within 1e-10 with its normal force still free; the value was 1.7e-4 above
  the optimum.  The complementarity test (``GAP_RTOL``) now refuses it.
- ``fuzz_track_closed_cone``: a loaded exact cone of μ = 1e-6 has a small slack because its
  rows are small, and was held at its apex; no active set verified, and the tighter
  re-solve stayed 1.7e-6 above.  Its dual is on the boundary, so it is now held on its
  boundary (``APEX_RATIO``) and the polish reaches the optimum.

The optimum is the independent cvxpy formulation of ``tests/reference.py`` at 1e-11.
Each test also runs with its guard switched off, to show that it reaches the case.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import reference as ref

import forcedist as fd
import forcedist.polish as polish

DATA = Path(__file__).parent / "data"

PYRAMID_REF = np.array(
    [
        [-105.55567856660672, 37.370012290936494, 98.89713015203549],
        [-107.47666267691191, -134.34572462082082, 68.26112016874576],
        [24.056744413911474, 15.407722217403744, 57.21240549347166],
        [32.55252965864941, -116.80002540972744, 37.400880405992545],
        [-19.077473575145486, 137.6373255845471, 15.121267995001368],
        [12.11493507331893, -61.76855529332412, 100.17628894158321],
    ]
)
CONE_REF = np.array(
    [
        [51149.56635617206, 33244.43747041972, 15652.369368295527],
        [-7824.119533104768, 29392.964987011244, -25758.840849514992],
        [-3482.2944603417945, 43172.57977220599, 28249.466656341483],
        [5415.648394867958, 17415.35221499218, 11168.538748079278],
        [-14510.816679660364, 9936.360662605015, 11883.920286002789],
        [32233.428285126272, -43548.902715728385, 37671.851275406436],
    ]
)


def _case(name: str, reference: np.ndarray) -> tuple[fd.DistributionProblem, float]:
    problem = fd.load_problem(DATA / f"{name}.toml")
    status, value, _ = ref.Reference(ref.Geometry.of(problem)).min_norm(reference)
    assert status == "optimal"
    return problem, value


def _relative_excess(problem: fd.DistributionProblem, reference: np.ndarray, best: float) -> float:
    sol = fd.solve(problem, objective="track", reference=reference)
    assert sol.status == "optimal"
    assert ref.check_distribution(ref.Geometry.of(problem), sol).ok()
    return (ref.norm_value(ref.Geometry.of(problem), sol, reference) - best) / best


def test_closed_pyramid_polish_with_a_gap_is_refused(monkeypatch):
    problem, best = _case("fuzz_track_closed_pyramid", PYRAMID_REF)
    assert _relative_excess(problem, PYRAMID_REF, best) <= 1e-6  # fuzz TAU
    monkeypatch.setattr(polish, "GAP_RTOL", np.inf)
    assert _relative_excess(problem, PYRAMID_REF, best) > 1e-5  # the old answer


def test_loaded_closed_cone_is_held_on_its_boundary(monkeypatch):
    problem, best = _case("fuzz_track_closed_cone", CONE_REF)
    sol = fd.solve(problem, objective="track", reference=CONE_REF)
    assert "polished" in sol.message
    assert abs(_relative_excess(problem, CONE_REF, best)) <= 1e-9
    monkeypatch.setattr(polish, "APEX_RATIO", -1.0)
    assert _relative_excess(problem, CONE_REF, best) > 1e-6  # the old answer


@pytest.mark.parametrize("xPx", [0.0, -1e-30])
def test_linear_objectives_are_not_gap_tested(xPx):
    s = np.array([1.0, 2.0])
    z = np.array([3.0, 4.0])
    empty = np.zeros(0, dtype=int)
    assert polish._complementary(s, z, np.arange(2), empty, empty, xPx)


def test_complementarity_counts_nonneg_rows_and_cones():
    s = np.array([1e-7, 0.0, 1.0, 1.0, 0.0])
    z = np.array([1e-7, 5.0, 1.0, -1.0, 0.0])  # the cone's s·z = 0: on opposite boundaries
    nonneg = np.arange(2)
    soc_rows = np.arange(2, 5)
    seg = np.zeros(3, dtype=int)
    edge = 1e-14 / polish.GAP_RTOL  # the xᵀPx at which 1e-14 is the allowance
    assert polish._complementary(s, z, nonneg, soc_rows, seg, 2 * edge)
    assert not polish._complementary(s, z, nonneg, soc_rows, seg, 0.5 * edge)
    z[4] = 1.0  # s·z of the cone: 1 - 1 + 0 = 0 still; move s off its boundary
    s[4] = 0.5
    assert not polish._complementary(s, z, nonneg, soc_rows, seg, 1e3 * edge)
