"""min_friction's limit point (docs/design.md §min_friction): where the admissible set at
``mu*`` is one point, the answer is that point, found by Newton's method on the KKT system
of ``min mu``, and it is the limit of the least-norm answers at ``mu* (1 + s)`` as the slack
``s`` vanishes (which converge like ``sqrt(s)`` on a curved sliver).

Independent routes: the least-norm programs at growing slacks (Clarabel), the reference
bisection of ``tests/reference.py`` (cvxpy), and the closed-form friction ratios.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import reference as ref
from conftest import random_problem

import forcedist as fd
from forcedist.backends import get_backend
from forcedist.distribution.min_friction import Search
from forcedist.distribution.min_friction.levels import Scale, friction_ratio
from forcedist.distribution.min_friction.limit import limit_point
from forcedist.layout import Layout
from forcedist.verify import load_scale

SLIVERS = {
    "points": random_problem(11),
    "mixed_bounds": random_problem(12, kinds=("point", "soft_finger", "surface"), bounds=True),
    "soft": random_problem(14, kinds=("soft_finger", "point"), priorities=True),
    "soft_pyramid": random_problem(14, kinds=("soft_finger", "point"), priorities=True).replace(
        cone=fd.ConeSpec("pyramid", 8, "inner")
    ),
    "mixed_pyramid": random_problem(
        12, kinds=("point", "soft_finger", "surface"), bounds=True
    ).replace(cone=fd.ConeSpec("pyramid", 8, "inner")),
}


def _solve(problem: fd.DistributionProblem):
    sol = fd.solve(problem, objective="min_friction")
    assert sol.status == "optimal", sol.message
    return sol


@pytest.mark.parametrize("name", sorted(SLIVERS))
def test_answer_is_the_limit_point(name):
    """The answer lies on its active cones at mu_required exactly (ratios equal to 1e-12),
    balances the load, and is reported as the limit point.
    """
    problem = SLIVERS[name]
    sol = _solve(problem)
    assert sol.info.get("limit_point") is True
    lay = Layout(problem)
    x = np.asarray(sol.x)
    ratios = friction_ratio(lay, x)
    F = load_scale(lay)
    carrying = np.array([np.linalg.norm(lay.local(k, x)) > 1e-6 * F for k in range(len(lay.atoms))])
    assert float(ratios[carrying].max()) == pytest.approx(sol.mu_required, rel=1e-12)
    assert lay.residual(x) <= 1e-10 * F


@pytest.mark.parametrize("name", sorted(SLIVERS))
def test_least_norm_answers_converge_to_it(name):
    """Least-norm distributions at mu* (1 + s), s = 1e-5, 1e-7, 1e-9, approach the limit
    point at least like sqrt(s) (linearly where the sliver's corners are flat): each
    hundredfold smaller slack brings them at least three times closer.
    """
    problem = SLIVERS[name]
    sol = _solve(problem)
    lay = Layout(problem)
    search = Search(lay, get_backend("clarabel"), 1e-9)
    x_star = np.asarray(sol.x)
    F = load_scale(lay)
    dist = []
    for s in (1e-5, 1e-7, 1e-9):
        raw = search.least_norm(sol.mu_required * (1.0 + s))
        assert raw.claimed == "optimal" and raw.x is not None
        dist.append(float(np.abs(raw.x[: lay.nx] - x_star).max()) / F)
    for far, near in itertools.pairwise(dist):
        assert near < far / 3.0, dist


@pytest.mark.parametrize("name", sorted(SLIVERS))
def test_limit_agrees_with_the_reference_bisection(name):
    """mu_required lies in the reference's cvxpy bisection bracket (widened by 1e-9), and
    the reference's least-norm forces just above its bracket approach the answer within
    their own sensitivity (their distance to the limit scales like sqrt of their gap).
    """
    problem = SLIVERS[name]
    sol = _solve(problem)
    geo = ref.Geometry.of(problem)
    R = ref.Reference(geo)
    st, lo, hi, forces = R.min_friction()
    assert st == "optimal"
    assert lo * (1 - 1e-9) <= sol.mu_required <= hi * (1 + 1e-9)
    assert forces is not None
    d = float(np.abs(np.asarray(forces) - sol.forces).max()) / geo.F
    assert d <= max(1e-4, 3 * R.sensitivity)


def test_newton_refuses_a_degenerate_start():
    """A start that is not on any cone (mu far above mu*) finds no active set to refine;
    a start just above mu* finds the same point.
    """
    problem = SLIVERS["points"]
    lay = Layout(problem)
    scale = Scale.of(lay)
    sol = _solve(problem)
    x = np.asarray(sol.x)
    assert limit_point(lay, x, 10.0 * sol.mu_required, scale) is None
    found = limit_point(lay, x, sol.mu_required * (1 + 1e-6), scale)
    assert found is not None
    assert found[0] == pytest.approx(sol.mu_required, rel=1e-12)
    assert math.isfinite(found[0])


def test_a_diverging_limit_iteration_stays_quiet():
    """A humanoid load whose limit-point Newton iteration overflows (it diverges): no
    RuntimeWarning reaches the caller (with warnings as errors it would be a foreign
    exception), the iterate is refused, and the answer still lies in the reference's
    bisection bracket.
    """
    import warnings

    from conftest import PROBLEMS

    base = fd.load_problem(PROBLEMS / "humanoid_double_support.toml")
    body = base.body
    extra = np.array(
        [-27.43339113, 37.41844394, -14.70069244, -0.86401337, -0.64217944, -0.37320736]
    )
    problem = base.replace(
        body=fd.Body(
            mass=body.mass, com=body.com, gravity=body.gravity, wrench=extra, point=body.point
        )
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = fd.solve(problem, objective="min_friction")
        again = fd.Distributor(problem, objective="min_friction").solve()
    assert sol.status == again.status == "optimal"
    st, lo, hi, _ = ref.Reference(ref.Geometry.of(problem)).min_friction()
    assert st == "optimal"
    for s in (sol, again):
        assert lo * (1 - 1e-9) <= s.mu_required <= hi * (1 + 1e-9)
