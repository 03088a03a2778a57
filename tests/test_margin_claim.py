"""A max_margin answer is ``optimal`` only with its distribution in the cones of its ``s*``.

The gate checks an objective's claim (``Outcome.claim_mu``) beside the contacts' own cones:
for the weighted margin, every atom in its cone opened to ``alpha_i - p_i s*`` (plus the
level's stated accuracy ``LEVEL_SLACK``), docs/design.md §26.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference as ref
from conftest import PROBLEMS

import forcedist as fd
from forcedist.distribution.solver import _check_mu
from forcedist.layout import Layout
from forcedist.margin.search import LEVEL_SLACK
from forcedist.verify import admissibility


def _level_cones(prob, level: float) -> np.ndarray:
    """``tan(atan(mu_i) - p_i s* + LEVEL_SLACK)`` per contact (weighted priorities)."""
    out = []
    for c in prob.contacts:
        beta = math.atan(c.mu) - c.priority * level + LEVEL_SLACK
        out.append(math.tan(min(max(beta, 0.0), 0.5 * math.pi - 1e-12)))
    return np.array(out)


def _nearly_closed() -> fd.DistributionProblem:
    """The fuzz case (hypothesis, 2,000-problem run) whose polished answer left its cones.

    Two contacts of mu 0.05 whose cones at ``s*`` (0.04996 rad) are 2.3e-7 rad wide; the
    gate's polish of the search's answer (equilibrium to 8e-8) moved their tangential forces
    by a few µN, out of those cones by 1.5e-8 of the load, and the answer was labelled
    ``optimal`` with that ``s*``.
    """
    v = [
        [0.2605887714526115, 0.0, 0.0],
        [0.253678941396361, 0.009510565162951536, 0.0],
        [0.24249860150886202, 0.005877852522924732, 0.0],
        [0.24249860150886202, -0.005877852522924731, 0.0],
        [0.253678941396361, -0.009510565162951536, 0.0],
    ]
    z = [0.0, 0.0, 1.0]
    contacts = [
        fd.SoftFingerContact(
            name="c0",
            position=[-0.2505887714526115, 0.0, 0.0],
            normal=z,
            mu=0.9999999999999999,
            weight=2.0,
            torsion=0.01,
        ),
        fd.SoftFingerContact(
            name="c1", position=[0.0, 0.0, 0.0], normal=z, mu=0.05, weight=2.0, torsion=0.002
        ),
        fd.SurfaceContact(
            name="c2",
            position=[0.2505887714526115, 2.226557866807751e-19, 0.0],
            normal=z,
            mu=0.05,
            vertices=v,
        ),
    ]
    C = np.zeros((2, 9))
    C[0, 0] = 1.0
    C[1, 6:] = [0.3, 0.4, 1.0]
    cons = fd.LinearForceConstraint(
        C, [1.9865386104852528e-05, -math.inf], [1.9865584758713577, math.inf]
    )
    return fd.DistributionProblem(
        contacts=contacts,
        body=fd.Body(mass=20.250138740930204, com=[0.0, 0.0005011775429052231, 0.1]),
        cone=fd.ConeSpec("pyramid", facets=3, approximation="inner"),
        constraints=(cons,),
    )


def test_a_nearly_closed_cone_answer_is_not_optimal_outside_its_level():
    """The fuzz case: ``optimal`` only if the reference finds every atom in its cone of
    ``s*`` (to 1e-8 rad and 1e-8 of the load); here the polish cannot keep equilibrium in
    those cones, so the answer is ``inaccurate`` with the gate's amounts, never
    ``infeasible`` (the problem has distributions: min_norm is optimal).
    """
    prob = _nearly_closed()
    sol = fd.solve(prob, objective="max_margin")
    assert sol.status in ("optimal", "inaccurate")
    if sol.status == "optimal":
        v = ref.check_distribution(ref.Geometry.of(prob), sol, level=sol.margin_level)
        assert v.ok(), v.describe()
    else:
        assert "verification gate" in sol.message
    assert fd.solve(prob).status == "optimal"


@pytest.mark.parametrize("algorithm", ["fast", "bisection"])
def test_optimal_margin_answers_lie_in_the_cones_of_their_level(algorithm):
    """Shipped hexapod and perturbed loads: every optimal answer's atoms lie in the cones of
    its ``s*`` by the gate's own check against those cones (independent of the search).
    """
    base = fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml")
    rng = np.random.default_rng(3)
    seen = 0
    for k in range(6):
        w = np.concatenate([rng.normal(0.0, 20.0, 3), rng.normal(0.0, 2.0, 3)]) if k else None
        prob = (
            base
            if w is None
            else base.replace(body=fd.Body(mass=base.body.mass, com=base.body.com, wrench=w))
        )
        sol = fd.solve(prob, objective="max_margin", algorithm=algorithm)
        if sol.status != "optimal":
            continue
        seen += 1
        layout = Layout(prob)
        adm = admissibility(layout, sol.x, _level_cones(prob, sol.margin_level))
        assert adm.passed, adm
    assert seen >= 3


def test_the_checked_cones_are_the_narrower_of_own_and_claimed():
    layout = Layout(fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml"))
    own = np.array([c.mu for c in layout.contacts])
    claim = own * np.linspace(0.5, 1.5, layout.n)
    assert np.array_equal(_check_mu(layout, None, claim), np.minimum(own, claim))
    assert _check_mu(layout, None, None) is None
    req = np.full(layout.n, 0.2)
    assert np.array_equal(_check_mu(layout, req, claim), np.minimum(req, claim))
