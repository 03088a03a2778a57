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


def _binding_grasp() -> fd.DistributionProblem:
    """A fuzz case (three soft fingers, outer pyramids) whose search answer misses
    equilibrium by 2e-8 of the load: a polish in the cones of ``s*`` keeps the binding
    atoms on their boundary and cannot restore it, the one in the contacts' own cones
    can and stays in the cones of ``s*`` (to ``LEVEL_SLACK``).
    """
    rows = [
        (
            [5.6619922998312764e-05, 3.726041533689154e-06, -6.45508993732317e-06],
            [-0.9914468136933311, -0.06524509060839252, 0.11303226870608164],
            0.5,
            1.0,
            4.9999999999999996e-05,
            0.0322428726592756,
            9.672861797782678,
            [-0.19279362018251356, -0.9345566116823627, 0.4235971666308699],
        ),
        (
            [-1.864876742708576e-05, 5.397282112907834e-05, 7.247791136307084e-07],
            [0.3265504448927478, -0.9450945656718645, -0.012691291418076563],
            0.3078741258731105,
            0.5,
            4.021534274226336e-05,
            0.0,
            3.2242872659275594,
            None,
        ),
        (
            [-3.1117804211876835e-05, -4.669042636652817e-05, 1.063266658405529e-05],
            [0.5448903177759101, 0.8175757224618071, -0.18618399403579738],
            0.3271636450172417,
            1.0,
            3.122972028650853e-05,
            0.0,
            9.672861797782678,
            None,
        ),
    ]
    contacts = [
        fd.SoftFingerContact(
            name=f"f{i}",
            position=p,
            normal=n,
            mu=mu,
            priority=pr,
            weight=pr,
            torsion=g,
            fn_min=lo,
            fn_max=hi,
            tangent=t,
        )
        for i, (p, n, mu, pr, g, lo, hi, t) in enumerate(rows)
    ]
    w = [0.7339081032863576, 1.6121436329637796e-07, -0.05840123770601517, 0.0]
    w += [9.206691382727412e-12, 9.206691382727412e-12]
    return fd.DistributionProblem(
        contacts=contacts,
        body=fd.Body(mass=0.3286735235400162, com=[0.0, 0.0, 0.0], wrench=w),
        cone=fd.ConeSpec("pyramid", facets=4, approximation="outer"),
    )


def test_a_claim_does_not_refuse_a_polish_that_keeps_it():
    """The gate polishes in the status's cones too when the claim's cannot restore
    equilibrium: the answer is ``optimal`` and the reference finds it in the cones of its
    ``s*`` (as it was before the claim was checked).
    """
    prob = _binding_grasp()
    sol = fd.solve(prob, objective="max_margin", algorithm="bisection")
    assert sol.status == "optimal", sol.message
    v = ref.check_distribution(ref.Geometry.of(prob), sol, level=sol.margin_level)
    assert v.ok(), v.describe()
    layout = Layout(prob)
    assert admissibility(layout, sol.x, _level_cones(prob, sol.margin_level)).passed


def _soft_wall() -> fd.DistributionProblem:
    """A fuzz case: a soft finger whose polished answer had its torsion outside the cone
    of ``s*`` (radius ``gamma mu_s / mu``) by 1.3e-8 of the load, inside radius ``gamma``.
    """
    z = [0.0, 0.0, 1.0]
    mu = 0.6597368215287557
    contacts = [
        fd.SoftFingerContact(
            name="floor0",
            position=[0.2, 0.15, 0.0],
            normal=z,
            mu=mu,
            priority=2.0,
            torsion=0.02790140875821156,
        ),
        fd.PointContact(name="floor1", position=[0.2, -0.15, 0.0], normal=z, mu=mu, priority=0.5),
        fd.PointContact(
            name="wall0", position=[0.0, 0.0, 0.3], normal=[1.0, 0, 0], mu=0.5, priority=2.0
        ),
    ]
    body = fd.Body(
        mass=2.203022721672617,
        com=[0.1, -0.1, 0.484960602520526],
        wrench=[-2.4122294675264087, 0.0021611652899608375, 0.0, 0.0, 0.0, 0.0],
        point=[0.1, 0.0, 0.0],
    )
    return fd.DistributionProblem(contacts=contacts, body=body)


def test_a_soft_fingers_torsion_is_checked_in_its_cone_of_the_level():
    """The claim's soft-finger cones have torsion radius ``gamma mu_s / mu`` (design
    §26): an answer outside it is not ``optimal``, and never ``infeasible``.
    """
    prob = _soft_wall()
    sol = fd.solve(prob, objective="max_margin", algorithm="bisection")
    assert sol.status in ("optimal", "inaccurate")
    if sol.status == "optimal":
        v = ref.check_distribution(ref.Geometry.of(prob), sol, level=sol.margin_level)
        assert v.ok(), v.describe()
    assert fd.solve(prob).status == "optimal"


def test_the_claims_torsion_radius_is_the_levels():
    """A single soft finger holding a twist within radius ``gamma`` but not within
    ``gamma mu_s / mu``: the gate refuses the claim of ``mu_s``, accepts it without one.
    """
    from forcedist.backends import get_backend
    from forcedist.distribution.objective import Outcome
    from forcedist.distribution.solver import settle

    c = fd.SoftFingerContact(name="c", position=[0, 0, 0], normal=[0, 0, 1], mu=1.0, torsion=0.01)
    prob = fd.DistributionProblem(
        contacts=[c], body=fd.Body(mass=1.0, com=[0, 0, 0.1], wrench=[0, 0, 0, 0, 0, 0.05])
    )
    layout = Layout(prob)
    x = np.array(fd.solve(prob).x, dtype=float)  # fn = 9.81 N, |m| = 0.05 N m = 0.51 gamma fn
    claim = np.array([0.1])
    assert settle(layout, get_backend(None), Outcome("optimal", x.copy())).status == "optimal"
    v = settle(layout, get_backend(None), Outcome("optimal", x.copy(), claim_mu=claim))
    assert v.status == "inaccurate"
    assert admissibility(layout, x, claim, np.array([10.0])).ratios["cone"] > 0.1
    assert admissibility(layout, x, claim).passed  # (radius gamma: inside)
