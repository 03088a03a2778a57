"""The dual Newton polish of the Distributor's solver answers (docs/design.md §30.3).

With ``fast_path=False`` the interior-point solver runs on every load; a ``min_norm``
answer on point atoms with exact cones is then refined by dual Newton from the solver's
own equilibrium multipliers.  Checked against the independent active-set polish
(``polish="active-set"``) and ``forcedist.solve``: status, forces, duals; the polished
answers are KKT points checked by ``reference.py``; infeasible loads keep their
certificates; refusals and layouts outside the method fall back to the active-set polish.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st
from test_dual_newton import _loads, _stance, _with_load
from test_dual_route import _agree as _agree_route
from test_dual_route import _kkt_multipliers, _push

import forcedist as fd
from forcedist import dual_newton
from forcedist.distribution import solver as fsolver

QUAD = PROBLEMS / "quadruped_flat.toml"
POLISHED = f"clarabel + {fsolver.POLISH_LABEL}"


def _agree(a: fd.Solution, b: fd.Solution) -> None:
    """:func:`test_dual_route._agree`, with a polished answer as the optimum where they differ.

    Where the forces differ by more than 1e-6 the polished ``a`` must be the optimum and
    ``b`` no farther from it than its own suboptimality allows (``||x - x*||²_W <=
    p(x) - p(x*)`` for the strictly convex ``p``).
    """
    if a.status == b.status == "optimal" and a.solver == POLISHED:
        scale = np.abs(b.forces).max()
        if np.abs(a.forces - b.forces).max() > 1e-6 * scale:
            assert a.layout is not None and a.x is not None and b.x is not None
            c = a.layout.weight_diagonal()
            pa, pb = float(a.x @ (c * a.x)), float(b.x @ (c * b.x))
            d = a.x - b.x
            assert pa <= pb * (1 + 1e-12)
            assert float(d @ (c * d)) <= (pb - pa) + 1e-10 * pb
            return
    _agree_route(a, b)


def _equal_optima(a: fd.Solution, b: fd.Solution) -> None:
    """Both optimal with the same forces to 1e-9 of the largest (the optimum is unique)."""
    assert a.status == b.status == "optimal", (a.message, b.message)
    scale = np.abs(b.forces).max()
    np.testing.assert_allclose(a.forces, b.forces, rtol=0, atol=1e-9 * scale)


def test_quadruped_misses_are_polished_by_dual_newton():
    """Every missed load: the solver ran once, Newton took at most three steps from its
    multipliers, and the answer is the active-set route's and a certified KKT point.
    """
    import reference as ref

    p = fd.load_problem(QUAD)
    pol = fd.Distributor(p, fast_path=False)
    act = fd.Distributor(p, fast_path=False, polish="active-set")
    for th in np.linspace(0.0, 6.0, 12):
        w = _push(p, 0.38, th)
        got, want = pol.solve(wrench=w), act.solve(wrench=w)
        assert pol.last_route == "solver" and got.solver == POLISHED
        assert want.solver == "clarabel"
        assert got.info["solves"] == 1 and 0 <= got.info["newton_iterations"] <= 3
        # the polished route's solver stops at START_GAP, and says so (docs/design.md §30.7)
        loose: dict = dict.fromkeys(("tol_gap_abs", "tol_gap_rel", "tol_feas"), fsolver.START_GAP)
        loose["iterative_refinement_enable"] = False
        assert got.info["solver_settings"] == {**want.info["solver_settings"], **loose}
        assert got.message == fsolver.POLISH_MESSAGE
        _equal_optima(got, want)
        assert _kkt_multipliers(got)
        v = ref.check_distribution(ref.Geometry.of(_with_load(p, w)), got)
        assert v.ok(), v.describe()
        assert got.check().passed


@settings(max_examples=ci_examples(40, 12), deadline=None, derandomize=True)
@given(
    kind=st.sampled_from(["ring", "two", "colinear", "apex"]),
    mu=st.sampled_from([1e-3, 0.6, 50.0]),
    load=st.sampled_from([1e-3, 1.0, 1e6]),
    length=st.sampled_from([1e-3, 1.0, 1e3]),
    seed=st.integers(0, 1000),
)
def test_polished_answers_equal_the_active_set_route(kind, mu, load, length, seed):
    """Loads 1e-3..1e6, lengths 1e-3..1e3, rank-deficient ``G``, an unloaded contact,
    infeasible pulls: the same status as the active-set route and ``forcedist.solve``,
    the same forces and duals; no infeasible load labelled optimal.
    """
    import strategies as strat

    base = strat.scale_problem(_stance(kind, mu, seed), load, length)
    pol = fd.Distributor(base, fast_path=False)
    act = fd.Distributor(base, fast_path=False, polish="active-set")
    for k, w in enumerate(_loads(base, mu, length, seed)):
        got, want = pol.solve(wrench=w), act.solve(wrench=w)
        _agree(got, want)
        _agree(got, fd.solve(_with_load(base, w), fast_path=False, polish="active-set"))
        _agree(got, fd.solve(_with_load(base, w), fast_path=False))
        if got.solver == POLISHED:
            assert got.status == "optimal" and _kkt_multipliers(got)
        if k == 7 and kind != "apex" and mu <= 5.0:  # a pull (see test_dual_route)
            assert got.status != "optimal" and got.status == want.status


def test_the_stances_reach_the_polish():
    """The strategy above really reaches the polished case (and its fallbacks)."""
    labels = set()
    for kind in ("ring", "two", "colinear", "apex"):
        base = _stance(kind, 0.6, 3)
        d = fd.Distributor(base, fast_path=False)
        for w in _loads(base, 0.6, 1.0, 4):
            labels.add(d.solve(wrench=w).solver)
    assert POLISHED in labels


def test_infeasible_load_keeps_its_certificate():
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p, fast_path=False)
    w = p.wrench.copy()
    w[2] = -w[2]  # pulls the body off the ground
    sol = d.solve(wrench=w)
    assert sol.status == "infeasible" and sol.certificate is not None
    assert sol.solver != POLISHED


def test_a_refused_polish_falls_back_to_the_active_set(monkeypatch):
    """Newton refusing (here: forced) gives the active-set answer, labelled as such; the
    fast path's own failed Newton attempt is not repeated as a polish.
    """
    p = fd.load_problem(QUAD)
    w = _push(p, 0.38, 0.3)
    want = fd.Distributor(p, fast_path=False, polish="active-set").solve(wrench=w)
    calls = []

    def refuse(self, w, lam0, compiled=False):
        calls.append(1)
        return None

    monkeypatch.setattr(dual_newton.DualNewton, "solve_one", refuse)
    off = fd.Distributor(p, fast_path=False)
    got = off.solve(wrench=w)
    assert got.solver == "clarabel" and len(calls) == 1
    _equal_optima(got, want)
    calls.clear()
    on = fd.Distributor(p)
    got = on.solve(wrench=w)
    assert on.last_route == "solver" and got.solver == "clarabel"
    assert len(calls) == 1  # the dual Newton route only: no polish attempt after it
    _equal_optima(got, want)


@pytest.mark.parametrize("cone", ["pyramid"])
def test_layouts_outside_the_method_take_the_active_set_polish(cone):
    p = fd.load_problem(QUAD).with_cone(cone)
    sol = fd.Distributor(p, fast_path=False).solve(wrench=_push(p, 0.3, 1.0))
    assert sol.status == "optimal" and sol.solver == "clarabel"


def test_unknown_polish_names_the_field_and_the_options():
    with pytest.raises(fd.InputError) as err:
        fd.Distributor(fd.load_problem(QUAD), polish="newton")
    assert err.value.field == "polish" and "active-set" in str(err.value)


@pytest.mark.parametrize("n", [10, 100])
def test_one_shot_solve_is_polished_too(n):
    """``forcedist.solve(fast_path=False)`` on a ring: the same polish, the same answer as
    the active-set route; an unknown ``polish`` names the field.
    """
    from forcedist.distribution.bench import ring_problem

    p = ring_problem(n, push=0.5)  # (a push the least-norm point cannot carry at mu 0.6)
    got = fd.solve(p, fast_path=False)
    want = fd.solve(p, fast_path=False, polish="active-set")
    assert got.solver == POLISHED and want.solver == "clarabel"
    _equal_optima(got, want)
    assert _kkt_multipliers(got) and got.check().passed
    with pytest.raises(fd.InputError) as err:
        fd.solve(p, polish="lbfgs")
    assert err.value.field == "polish"
