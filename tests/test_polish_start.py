"""The polished route's looser interior-point start and the lean paths (docs/design.md §30.7).

The dual Newton polish starts from a Clarabel solve stopped at ``START_GAP``; its answer is
certified, a refused one is re-solved at the usual tolerances with the active-set polish.
Checked: the settings each route reports, the fallback and the kept solver's state after
it, user settings left alone, answers equal to the independent active-set route, the
Python-float cone test of ``QuickGate`` against its numpy test, the kept cone groups of the
equilibration, and the margin's per-atom least-norm solve against the batched one.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st
from test_dual_route import _push

import forcedist as fd
from forcedist import dual_newton, scaling, verify
from forcedist.backends.clarabel_backend import TOLERANCE_KEYS
from forcedist.distribution import solver as fsolver
from forcedist.layout import Layout

QUAD = PROBLEMS / "quadruped_flat.toml"
POLISHED = f"clarabel + {fsolver.POLISH_LABEL}"


def _is_start(used: dict) -> bool:
    return all(used[k] == fsolver.START_GAP for k in TOLERANCE_KEYS) and (
        used["iterative_refinement_enable"] is False
    )


def _is_full(used: dict) -> bool:
    return (
        all(used[k] == 1e-10 for k in TOLERANCE_KEYS) and "iterative_refinement_enable" not in used
    )


def test_the_distributor_polishes_a_loose_start_to_the_active_set_answer():
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p, fast_path=False)
    ref = fd.Distributor(p, fast_path=False, polish="active-set")
    for th in np.linspace(0.0, 6.0, 7):
        for frac in (0.05, 0.38):
            w = _push(p, frac, th)
            got, want = d.solve(wrench=w), ref.solve(wrench=w)
            assert got.solver == POLISHED and _is_start(got.info["solver_settings"])
            assert _is_full(want.info["solver_settings"])
            scale = np.abs(want.forces).max()
            np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-9 * scale)
            assert got.check().passed


def test_a_refused_polish_is_solved_again_at_the_usual_tolerances(monkeypatch):
    p = fd.load_problem(QUAD)
    w = _push(p, 0.38, 0.3)
    want = fd.Distributor(p, fast_path=False, polish="active-set").solve(wrench=w)
    monkeypatch.setattr(
        dual_newton.DualNewton, "solve_one", lambda self, w, lam0, compiled=False: None
    )
    d = fd.Distributor(p, fast_path=False)
    got = d.solve(wrench=w)
    assert got.solver == "clarabel" and _is_full(got.info["solver_settings"])
    np.testing.assert_allclose(
        got.forces, want.forces, rtol=0, atol=1e-9 * np.abs(want.forces).max()
    )
    # both solves are counted, the refused loose one and the full one
    assert got.info["solves"] == 2 and got.info["polish_refused"] is True
    assert want.info["solves"] == 1 and "polish_refused" not in want.info
    # the kept solver is back at the start for the next load
    assert d._persistent is not None
    assert _is_start(d._persistent._inner.settings_used)  # type: ignore[attr-defined]
    # the one-shot route on a kept structure counts them alike
    fsolver.clear_structures()
    fd.solve(p, fast_path=False)  # (keeps the structure)
    one = fd.solve(
        p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=w)), fast_path=False
    )
    assert one.status == "optimal" and one.info["solves"] == 2 and one.info["polish_refused"]
    np.testing.assert_allclose(
        one.forces, want.forces, rtol=0, atol=1e-9 * np.abs(want.forces).max()
    )
    fsolver.clear_structures()


def test_user_settings_are_never_loosened():
    p = fd.load_problem(QUAD)
    w = _push(p, 0.38, 1.0)
    d = fd.Distributor(p, fast_path=False, solver_options={"max_iter": 150})
    sol = d.solve(wrench=w)
    assert sol.solver == POLISHED and _is_full(sol.info["solver_settings"])
    assert sol.info["solver_settings"]["max_iter"] == 150
    fsolver.clear_structures()
    q = p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=w))
    for _ in range(2):  # (the second call takes the kept structure)
        one = fd.solve(q, fast_path=False, solver_options={"max_iter": 150})
        assert _is_full(one.info["solver_settings"])


def test_the_one_shot_kept_route_starts_loose_and_agrees():
    p = fd.load_problem(QUAD)
    fsolver.clear_structures()
    for th in (0.2, 2.0, 4.0):
        w = _push(p, 0.38, th)
        q = p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=w))
        got = fd.solve(q, fast_path=False)
        want = fd.solve(q, fast_path=False, polish="active-set")
        assert got.solver == POLISHED
        if th != 0.2:  # (the first call builds the structure: no kept route yet)
            assert _is_start(got.info["solver_settings"])
        scale = np.abs(want.forces).max()
        np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-9 * scale)


def _numpy_passes(gate: verify.QuickGate, x: np.ndarray, w: np.ndarray) -> bool:
    small, gate._mus = gate._mus, None
    try:
        return gate.passes(x, w)
    finally:
        gate._mus = small


@settings(max_examples=ci_examples(200, 50), deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    edge=st.sampled_from([0.0, 1e-16, 1e-13, 1e-9, 1e-6, -1e-16, -1e-13, -1e-9]),
    scale=st.sampled_from([1e-3, 1.0, 1e6]),
)
def test_the_python_cone_test_implies_the_numpy_one(seed, edge, scale):
    """Atoms on their cone's boundary, inside and outside it (relative ``edge``), at
    loads 1e-3..1e6: a pass on Python floats is a pass of the numpy test, and the two
    agree away from the last ulps.
    """
    rng = np.random.default_rng(seed)
    p = fd.load_problem(QUAD)
    lay = Layout(p)
    gate = verify.quick_gate(lay)
    assert gate._mus is not None
    x = np.zeros(lay.nx)
    for k, mu in enumerate(gate.mu):
        fn = scale * rng.uniform(0.5, 2.0)
        th = rng.uniform(0, 2 * np.pi)
        r = mu * fn * (1.0 + edge * rng.integers(0, 2))
        x[3 * k : 3 * k + 3] = r * np.cos(th), r * np.sin(th), fn
    w = -(lay.G @ x)  # balanced: only the cones decide
    small = gate.passes(x, w)
    if small:
        assert _numpy_passes(gate, x, w)
    if abs(edge) >= 1e-13:
        assert small == _numpy_passes(gate, x, w)


def test_the_cone_strategy_reaches_both_verdicts():
    seen = set()
    for seed in range(20):
        for edge in (-1e-9, 1e-6):
            p = fd.load_problem(QUAD)
            lay = Layout(p)
            gate = verify.quick_gate(lay)
            rng = np.random.default_rng(seed)
            x = np.zeros(lay.nx)
            for k, mu in enumerate(gate.mu):
                fn, th = rng.uniform(0.5, 2.0), rng.uniform(0, 2 * np.pi)
                r = mu * fn * (1.0 + edge)
                x[3 * k : 3 * k + 3] = r * np.cos(th), r * np.sin(th), fn
            seen.add(gate.passes(x, -(lay.G @ x)))
    assert seen == {True, False}


def test_the_python_cone_test_refuses_what_it_must():
    p = fd.load_problem(QUAD)
    lay = Layout(p)
    gate = verify.quick_gate(lay)
    x = fd.solve(p).x
    assert x is not None and gate.passes(x, lay.w)
    for bad in (np.nan, np.inf, -1.0):
        y = x.copy()
        y[2] = bad * abs(y[2]) if np.isfinite(bad) else bad
        with np.errstate(invalid="ignore"):
            assert not gate.passes(y, lay.w) and not _numpy_passes(gate, y, lay.w)


def test_the_kept_cone_groups_equal_a_fresh_equilibration():
    p = fd.load_problem(QUAD)
    prog = fd.distribution.objectives.get_objective("min_norm").build(Layout(p), {})
    scaling._CONE_GROUPS.clear()
    fresh = scaling.Scaling.of(prog)
    again = scaling.Scaling.of(prog)  # (the kept groups)
    other = scaling.Scaling.of(type(prog)(prog.P, prog.q, prog.A, prog.b, list(prog.cones)))
    for s in (again, other):
        np.testing.assert_array_equal(s.col, fresh.col)
        np.testing.assert_array_equal(s.row, fresh.row)
        np.testing.assert_array_equal(s.zero_rows, fresh.zero_rows)
        assert (s.beta, s.cost) == (fresh.beta, fresh.cost)


@pytest.mark.parametrize("file", ["hexapod_tripod_slope.toml", "humanoid_double_support.toml"])
def test_the_margin_least_norm_is_the_batched_methods(file, monkeypatch):
    """max_margin's least-norm point at its level by ``solve_one`` equals the batched
    method's: the same margin and forces as with the batched solve forced.
    """
    p = fd.load_problem(PROBLEMS / file)
    calls = []
    one = dual_newton.DualNewton.solve_one

    def counted(self, w, lam0):
        calls.append(1)
        return one(self, w, lam0)

    monkeypatch.setattr(dual_newton.DualNewton, "solve_one", counted)
    got = fd.solve(p, objective="max_margin")
    assert calls  # the level's least-norm point went through solve_one
    real = dual_newton.DualNewton.solve

    def batched(self, w, lam0):
        r = real(self, np.asarray(w, float)[:, None], np.asarray(lam0)[:, None])
        if not r.certified[0]:
            return None
        x = np.ascontiguousarray(r.X[:, 0])
        return dual_newton.OneResult(x, r.lam[:, 0], self.G @ x + w, int(r.iterations[0]), 0.0)

    monkeypatch.setattr(dual_newton.DualNewton, "solve_one", batched)
    want = fd.solve(p, objective="max_margin")
    assert got.status == want.status == "optimal"
    assert got.margin_level == pytest.approx(want.margin_level, rel=1e-9, abs=1e-12)
    scale = np.abs(want.forces).max()
    np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("solver", [None, "cvxpy"])
def test_the_multipliers_alone_are_the_full_answers(solver):
    """``PersistentSolver.multipliers`` (Clarabel's lean read of the duals, or the default
    through ``solve``) gives the equilibrium duals of the same unpolished solve.
    """
    pytest.importorskip("cvxpy") if solver else None
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p, fast_path=False, solver=solver)
    w = _push(p, 0.38, 2.0)
    sol = d.solve(wrench=w)
    assert sol.status == "optimal" and sol.solver.endswith(fsolver.POLISH_LABEL)
    persistent, prog = d._persistent, d.program
    assert persistent is not None and prog is not None
    lam, _ = persistent.multipliers(prog.rows["equilibrium"])
    persistent.polish = False
    try:
        raw = persistent.solve()
    finally:
        persistent.polish = True
    want = fsolver.equilibrium_duals(prog, raw)
    assert lam is not None and want is not None
    np.testing.assert_allclose(lam, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
