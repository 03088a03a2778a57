"""The single-load dual Newton route of ``Distributor`` and ``solve`` (docs/design.md §30.3).

A ``min_norm`` load whose least-norm point leaves a cone is solved by the dual Newton
method before the interior-point solver.  Its answers are checked against that solver
(``fast_path=False``, active-set polish: forces, equilibrium duals, status) over scales,
friction coefficients, rank-deficient layouts, an unloaded contact and infeasible loads, and
against the independent check of ``reference.py``; every refusal falls back to the solver.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import strategies as strat
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from test_dual_newton import _loads, _stance, _with_load

import forcedist as fd
from forcedist import dual_newton
from forcedist.distribution import solver as fsolver
from forcedist.distribution.solver import NEWTON_LABEL

QUAD = PROBLEMS / "quadruped_flat.toml"


def _push(p: fd.DistributionProblem, frac: float, theta: float) -> np.ndarray:
    w = p.wrench.copy()
    w[:2] += frac * abs(w[2]) * np.array([np.cos(theta), np.sin(theta)])
    return w


def _kkt_multipliers(sol: fd.Solution) -> bool:
    """Whether ``sol.equilibrium_duals`` are KKT multipliers of its answer (to 1e-9).

    ``z_k = 2 c_k x_k + G_kᵀ y`` in the dual cone of every atom, ``Σ x_k·z_k = 0``.
    """
    lay = sol.layout
    assert lay is not None and sol.x is not None and sol.equilibrium_duals is not None
    G = np.asarray(lay.G.toarray() if hasattr(lay.G, "toarray") else lay.G)
    c = lay.weight_diagonal()
    z = (2 * c * sol.x + G.T @ sol.equilibrium_duals).reshape(-1, 3)
    X = sol.x.reshape(-1, 3)
    mu = np.array([a.mu for a in lay.atoms])
    size = np.abs(z).max() + 2 * np.abs(c * sol.x).max()
    dual = float(np.max(mu * np.hypot(z[:, 0], z[:, 1]) - z[:, 2]))
    return dual <= 1e-9 * size and abs(float((X * z).sum())) <= 1e-9 * float(sol.x @ (c * sol.x))


def _better(a: fd.Solution, b: fd.Solution) -> None:
    """``a`` (dual Newton) is the optimum and ``b`` (the solver's) differs from it by no more
    than its own suboptimality allows: for the optimum ``x*`` of the strictly convex
    ``p(x) = xᵀ W x`` and any feasible ``x``, ``||x - x*||²_W <= p(x) - p(x*)``.
    """
    assert a.solver == NEWTON_LABEL and a.x is not None and b.x is not None
    assert a.layout is not None
    c = a.layout.weight_diagonal()
    pa, pb = float(a.x @ (c * a.x)), float(b.x @ (c * b.x))
    d = a.x - b.x
    assert pa <= pb * (1 + 1e-12)
    assert float(d @ (c * d)) <= (pb - pa) + 1e-10 * pb


def _agree(a: fd.Solution, b: fd.Solution) -> None:
    assert a.status == b.status, (a.solver, a.message, b.solver, b.message)
    if a.ok:
        scale = np.abs(b.forces).max()
        if np.abs(a.forces - b.forces).max() > 1e-6 * scale:
            _better(a, b)
            return
        assert a.equilibrium_duals is not None and b.equilibrium_duals is not None
        # duals are unique up to null(Gᵀ) (two contacts, colinear ones): compare Gᵀy; where
        # the active set is degenerate the multiplier set is not a point either, and both
        # answers' duals must then be KKT multipliers of their (equal) distributions
        G = np.asarray(b.layout.G.toarray() if hasattr(b.layout.G, "toarray") else b.layout.G)
        ya, yb = G.T @ a.equilibrium_duals, G.T @ b.equilibrium_duals
        if np.abs(ya - yb).max() > 1e-6 * np.abs(yb).max():
            assert _kkt_multipliers(a) and _kkt_multipliers(b)


@settings(max_examples=ci_examples(60, 16), deadline=None, derandomize=True)
@given(**strat.DEGENERATE_STANCES)
def test_distributor_misses_equal_the_interior_point_route(kind, mu, load, length, seed):
    """Loads 1e-3..1e6, lengths 1e-3..1e3, mu 1e-3..50, rank-deficient ``G``, an unloaded
    contact (the apex stance's ceiling), infeasible loads (the last pull of each sequence):
    the Distributor's answers are those of ``fast_path=False`` (status, forces and duals to
    1e-6), so are ``forcedist.solve``'s; a dual Newton answer is optimal and passes the
    independent check; no infeasible load is labelled optimal.
    """
    import reference as ref

    base = strat.scale_problem(_stance(kind, mu, seed), load, length)
    on, off = fd.Distributor(base), fd.Distributor(base, fast_path=False, polish="active-set")
    for k, w in enumerate(_loads(base, mu, length, seed)):
        got, want = on.solve(wrench=w), off.solve(wrench=w)
        assert off.last_route == "solver" and want.solver == "clarabel"
        _agree(got, want)
        q = _with_load(base, w)
        _agree(fd.solve(q), want)
        if got.solver == NEWTON_LABEL:
            assert on.last_route == "dual-newton" and got.status == "optimal"
            v = ref.check_distribution(ref.Geometry.of(q), got)
            assert v.ok(), v.describe()
        # a pull away from the ground (the apex has a ceiling; at mu = 50 friction on the
        # ring's tilted normals can hold a pull: checked feasible by reference.py)
        if k == 7 and kind != "apex" and mu <= 5.0:
            assert got.status != "optimal" and want.status != "optimal"


@pytest.mark.parametrize("kind", ["ring", "two", "colinear", "apex"])
def test_degenerate_stances_take_the_route(kind):
    """The stances above really miss the closed form and are certified by the route."""
    base = _stance(kind, 0.6, 1)
    d = fd.Distributor(base)
    routes = []
    for w in _loads(base, 0.6, 1.0, 2)[:7]:
        d.solve(wrench=w)
        routes.append(d.last_route)
    assert "dual-newton" in routes, routes


def test_quadruped_miss_is_certified_and_reported():
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p)
    w = _push(p, 0.38, 0.3)
    sol = d.solve(wrench=w)
    assert d.last_route == "dual-newton" and sol.solver == NEWTON_LABEL
    assert sol.message == fsolver.NEWTON_MESSAGE
    assert sol.info["solves"] == 0 and 1 <= sol.info["newton_iterations"] <= 10
    assert abs(sol.info["complementarity"]) <= dual_newton.GAP_RTOL
    assert sol.info["admissibility"].passed and sol.check().passed
    # at least one contact on its cone's boundary: the closed form could not have held
    ft = np.linalg.norm(sol.forces - (sol.forces * [0, 0, 1]), axis=1)
    assert np.any(np.abs(ft - 0.6 * sol.forces[:, 2]) <= 1e-9 * np.abs(sol.forces).max())
    # the lazy fields are complete and the Solution is its own (pickled, re-solved)
    again = pickle.loads(pickle.dumps(sol))
    d.solve(wrench=_push(p, 0.38, 2.0))
    assert np.array_equal(again.forces, sol.forces) and np.all(np.isfinite(sol.margins))
    assert np.allclose(sol.layout.w, w, rtol=0, atol=0)
    # fast_path=False keeps meaning the interior-point solver, no shortcut
    off = fd.Distributor(p, fast_path=False, polish="active-set")
    assert off.solve(wrench=w).solver == "clarabel" and off.last_route == "solver"
    assert fd.solve(_with_load(p, w), fast_path=False, polish="active-set").solver == "clarabel"
    assert fd.solve(_with_load(p, w)).solver == NEWTON_LABEL


def test_nearby_loads_start_warm():
    """A load within WARM_RTOL of the last certified one starts from its multipliers."""
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p)
    w = _push(p, 0.38, 0.3)
    first = d.solve(wrench=w)
    near = w * (1 + 1e-3)
    kernel = d._newton
    assert kernel is not None and kernel.start(near) is kernel.last_lam
    second = d.solve(wrench=near)
    assert second.info["newton_iterations"] < first.info["newton_iterations"]
    _agree(second, fd.Distributor(p, fast_path=False, polish="active-set").solve(wrench=near))
    far = _push(p, 0.38, 2.5)
    assert kernel.start(far) is not kernel.last_lam


def test_uncertified_loads_fall_back_to_the_solver(monkeypatch):
    """A load the method does not certify (here: one iteration allowed) goes to Clarabel."""
    monkeypatch.setattr(dual_newton, "ONE_MAX_ITER", 1)
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p)
    w = _push(p, 0.38, 0.3)
    sol = d.solve(wrench=w)
    assert d.last_route == "solver" and sol.solver == "clarabel"
    _agree(sol, fd.Distributor(p, fast_path=False, polish="active-set").solve(wrench=w))


def test_layouts_outside_the_method_keep_the_solver():
    """Pyramids, fn bounds, track and a named solver never take the route."""
    p = fd.load_problem(QUAD)
    w = _push(p, 0.38, 0.3)
    for d in (
        fd.Distributor(p.with_cone("pyramid")),
        fd.Distributor(p, objective="track", reference=np.zeros((4, 3))),
        fd.Distributor(p, solver="clarabel"),
    ):
        d.solve(wrench=w)
        assert d._newton is None and d.last_route != "dual-newton"
