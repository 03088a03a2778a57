"""The opening program and the fast method's parts (issue 3): dual slopes against finite
differences, the least-squares start, the projection, value-only solver updates, the
least-norm solve as the last verdict, solve counts, and the bench's interleaved timing.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import PROBLEMS

import forcedist as fd
from forcedist.backends import get_backend
from forcedist.bench.timing import time_interleaved
from forcedist.conic import ConicProgram
from forcedist.distribution.margin.bench import FILES, _perturbed
from forcedist.layout import Layout
from forcedist.margin.algorithms import bisection, newton_search
from forcedist.margin.program import Opening, OpeningProgram
from forcedist.margin.search import finish_at as _finish

NAMES = ("hexapod_tripod_slope.toml", "three_finger_grasp.toml", "humanoid_double_support.toml")


def _program(problem: fd.DistributionProblem, spread: bool = False) -> OpeningProgram:
    layout = Layout(problem)
    prio = np.array([c.priority for c in problem.contacts], dtype=float)
    if spread:  # unequal priorities
        prio = prio * np.linspace(0.8, 1.3, len(prio))
    return OpeningProgram(layout, get_backend(), Opening(prio, np.zeros(layout.n)))


def _t(prog: OpeningProgram, level: float, ref: np.ndarray):
    """The max-t trial at ``level`` with the rates of ``ref`` taken at that level."""
    return prog.solve(
        level, rho=prog.rho(ref, level), cap=prog.s_max - level + 10.0, maximise_t=True
    )


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("cone", [fd.ConeSpec(), fd.ConeSpec("pyramid", 6, "inner")])
def test_slope_matches_finite_differences(name, cone):
    """dT/dL from the duals (envelope theorem) equals a central difference of T."""
    prog = _program(fd.load_problem(PROBLEMS / name).with_cone(cone), spread=True)
    ref = newton_search(prog, 0.0)
    for level in (0.5 * ref.level, 0.9 * ref.level, ref.level + 0.01):
        raw = _t(prog, level, ref.x)
        slope = prog.slope(raw, level, ref.x)
        h = 1e-6
        fd_slope = (
            _t(prog, level + h, ref.x).x[prog.t_idx] - _t(prog, level - h, ref.x).x[prog.t_idx]
        ) / (2 * h)
        assert slope == pytest.approx(fd_slope, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_trial_value_is_invariant_to_the_load_scale(name):
    """The trials are solved in forces over the load scale: a problem with every force
    (load, bounds) multiplied by 100 gives the same t (the optimal forces need not be
    unique: surface vertices).
    """
    problem = fd.load_problem(PROBLEMS / name)
    big = problem.replace(
        body=fd.Body(mass=0.0, point=problem.reference_point, wrench=100.0 * problem.wrench),
        contacts=tuple(
            replace(c, fn_min=100.0 * c.fn_min, fn_max=100.0 * c.fn_max) for c in problem.contacts
        ),
    )
    small, large = _program(problem), _program(big)
    ref = newton_search(small, 0.0)
    level = 0.9 * ref.level
    a = _t(small, level, ref.x)
    b = _t(large, level, 100.0 * ref.x)
    assert a.x[small.t_idx] == pytest.approx(b.x[large.t_idx], abs=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_least_squares_start_is_the_nearest_equilibrium(name):
    """x = x0 - W⁻¹Gᵀ(GW⁻¹Gᵀ)⁻¹(G x0 + w) balances the load and W(x - x0) lies in the
    range of Gᵀ (the optimality condition of the nearest point in the W-norm).
    """
    prog = _program(fd.load_problem(PROBLEMS / name))
    lay = prog.layout
    rng = np.random.default_rng(3)
    W = lay.weight_diagonal()
    for x0 in (None, rng.normal(size=lay.nx), np.abs(rng.normal(size=lay.nx)) * 50.0):
        out = prog.least_squares_start(x0)
        if out is None:  # some atom pulls: checked below by construction
            continue
        level, x = out
        assert lay.residual(x) <= 1e-9 * prog.scale
        d = W * (x - (0.0 if x0 is None else x0))
        coef, *_ = np.linalg.lstsq(lay.G.T, d, rcond=None)
        assert np.linalg.norm(lay.G.T @ coef - d) <= 1e-9 * max(1.0, np.linalg.norm(d))
        assert level == pytest.approx(prog.level_of(x))


def test_least_squares_start_refuses_pulling_atoms():
    """A grasp held by friction has a least-norm equilibrium with pulling fingers."""
    prog = _program(fd.load_problem(PROBLEMS / "three_finger_grasp.toml"))
    lay = prog.layout
    G = lay.G / lay.weight_diagonal()
    x = -G.T @ np.linalg.solve(G @ lay.G.T, lay.w)
    fn = x[[c.fn_idx for c in prog.cones]]
    assert (prog.least_squares_start() is None) == bool(np.any(fn <= 0.0))


@pytest.mark.parametrize("name", NAMES)
def test_project_puts_round_off_back_into_the_cones(name):
    """project() leaves an answer inside the cones of its level (to float round-off),
    zeroes negligible atoms, and moves the forces only by the round-off it removes.
    """
    prog = _program(fd.load_problem(PROBLEMS / name))
    res = newton_search(prog, 0.0)
    rng = np.random.default_rng(0)
    x = res.x.copy()
    x += rng.normal(scale=1e-9 * prog.scale, size=x.shape)  # round-off, both ways
    x[: prog.cones[0].fn_idx + 1] *= 1e-12  # one negligible atom
    y = prog.project(x, res.level)
    assert prog.contains(y, res.level, 1e-13 * prog.scale)
    assert not prog.contains(x, res.level, 1e-13 * prog.scale)  # it had something to do
    first = slice(0, prog.cones[0].fn_idx + 1)
    assert np.all(y[first] == 0.0)
    assert np.max(np.abs(y - x)) <= 1e-7 * prog.scale


def _random_program(seed: int) -> ConicProgram:
    """A small feasible QP with one second-order cone."""
    rng = np.random.default_rng(seed)
    n = 4
    M = rng.normal(size=(n, n))
    P = sp.csc_matrix(np.triu(M @ M.T + np.eye(n)))
    A = sp.csc_matrix(np.vstack([rng.normal(size=(1, n)), -np.eye(n)]))
    b = np.concatenate([[1.0], [3.0], 0.1 * rng.normal(size=n - 1)])
    from forcedist.conic import Cone

    return ConicProgram(P, rng.normal(size=n), A, b, [Cone("zero", 1), Cone("soc", n)])


@pytest.mark.parametrize("solver", ["clarabel", "cvxpy:CLARABEL"])
def test_update_values_equals_a_fresh_solve(solver):
    """Value-only updates (no structure check) give what a fresh solve of the same data
    gives, for Clarabel's in-place updates and the rebuilding fallback; ``program`` follows.
    """
    backend = get_backend(solver)
    first, second = _random_program(1), _random_program(2)
    persistent = backend.persistent(first)
    persistent.solve()
    persistent.update_values(
        A=second.A.data.copy(), b=second.b.copy(), q=second.q.copy(), P=second.P.data.copy()
    )
    kept = persistent.solve()
    fresh = get_backend("clarabel").solve(second)
    assert kept.status == fresh.status == "optimal"
    np.testing.assert_allclose(kept.x, fresh.x, atol=1e-7)
    np.testing.assert_array_equal(persistent.program.A.toarray(), second.A.toarray())
    np.testing.assert_array_equal(persistent.program.b, second.b)


@pytest.mark.parametrize("name", FILES)
def test_least_norm_as_last_verdict(name):
    """With the least-norm solve as ``finish``, the fast method returns a level within 1e-6
    of bisection whose distribution lies in its cones; refusing every ``finish`` (a solver
    that cannot prove the lower end) changes nothing but the path.
    """
    problem = fd.load_problem(PROBLEMS / name)
    for p in _perturbed(problem, 4, seed=5):
        prog = _program(p)
        ref = bisection(prog, 0.0, 1e-10).level

        with_finish = newton_search(prog, 0.0, finish=lambda level, prog=prog: _finish(prog, level))
        without = newton_search(prog, 0.0, finish=lambda level: None)
        for res in (with_finish, without):
            assert res.status == "optimal"
            assert abs(res.level - ref) <= 1e-6
            assert prog.contains(res.x, res.level, 1e-9 * prog.scale)
        assert not without.finished
        assert abs(with_finish.level - without.level) <= 1e-8


def test_fast_method_solve_counts():
    """Counted solves (not times): on the reference problems under 20 perturbed loads the
    Distributor's fast method needs at most 5 solves per load in the median, bisection to
    1e-9 at least 6 times as many.
    """
    for name in FILES:
        problem = fd.load_problem(PROBLEMS / name)
        loads = [p.wrench for p in _perturbed(problem, 20)]
        counts = {}
        for label, options in (("fast", {}), ("bisection", {"algorithm": "bisection"})):
            dist = fd.Distributor(problem, objective="max_margin", **options)
            counts[label] = [dist.solve(wrench=w).info["solves"] for w in loads]
        assert np.median(counts["fast"]) <= 5, (name, counts["fast"])
        assert np.median(counts["bisection"]) >= 6 * np.median(counts["fast"]), name


def test_time_interleaved_rotates_rounds():
    calls: list[str] = []
    out = time_interleaved({k: (lambda k=k: calls.append(k)) for k in "abc"}, repeat=4, warmup=1)
    assert {k: len(v) for k, v in out.items()} == {"a": 4, "b": 4, "c": 4}
    assert calls[3:] == list("abcbcacababc")  # after one warm-up round, rotating
    assert all(np.all(v >= 0.0) for v in out.values())
    calls.clear()  # blocks: three calls of each per round, the last round shorter
    out = time_interleaved(
        {k: (lambda k=k: calls.append(k)) for k in "ab"}, repeat=5, warmup=0, block=3
    )
    assert {k: len(v) for k, v in out.items()} == {"a": 5, "b": 5}
    assert calls == list("aaabbbbbaa")


def test_lexicographic_stages_hold_the_fixed_contacts():
    """A stage's distribution lies in the cones of its level on every contact, including
    those held at an earlier level (rate 0, which level_of does not read): seed 1184 of
    the review returned a level whose fixed contacts were 22x outside the tolerance.
    """
    from dataclasses import replace as dc_replace

    from conftest import random_problem

    from forcedist.margin.search import _lex_opening

    p = random_problem(1184, kinds=("point",), priorities=True, com_spread=0.1)
    prio = np.array([3.0, 2.0, 1.0])
    p = p.replace(
        contacts=tuple(dc_replace(c, priority=k) for c, k in zip(p.contacts, prio, strict=True))
    )
    prog = OpeningProgram(Layout(p), get_backend(), _lex_opening(prio, 1, {}))
    levels: dict[int, float] = {}
    for lev in (1, 2, 3):
        prog.set_opening(_lex_opening(prio, lev, levels))
        res = newton_search(prog, 0.0)
        assert res.status == "optimal"
        assert prog.contains(res.x, res.level, 1e-9 * prog.scale)
        # a proven-empty level close above: within 1e-8, or within 1e-6 when the solver
        # could not decide a level in between (said in the message)
        proven = [
            h["level"]
            for h in res.history
            if not h["feasible"] and not h.get("undecided") and h["level"] > res.level
        ]
        gap = min(proven, default=prog.s_max) - res.level
        assert gap <= (1e-6 if "could not decide" in res.message else 1e-8 + 1e-12), gap
        levels[lev] = res.level


def test_an_undecided_trial_proves_nothing():
    """A solver failure on one trial (max-t and its fallback) neither closes the bracket
    nor ends the search at that level: the answer is bisection's, or a solver_error.
    """
    from conftest import random_problem

    from forcedist.backends import RawResult

    checked = 0
    for seed in range(40):
        p = random_problem(seed, priorities=True, com_spread=0.3)
        prog = _program(p)
        ref = bisection(prog, 0.0, 1e-10)
        if ref.status != "optimal" or len(newton_search(prog, 0.0).history) < 3:
            continue  # (the failure is injected into the second solve of a longer search)
        checked += 1
        real, calls = prog.solve, [0]

        def flaky(*args, real=real, calls=calls, **kwargs):
            calls[0] += 1
            if calls[0] in (2, 3):
                return RawResult("solver_error", None, float("nan"), 0.0, "NumericalError")
            return real(*args, **kwargs)

        prog.solve = flaky
        res = newton_search(prog, 0.0)
        assert any(h.get("undecided") for h in res.history)
        if res.status == "optimal":
            assert abs(res.level - ref.level) <= 1e-6, (seed, res.level, ref.level)
        else:
            assert res.status == "solver_error" and "could not decide" in res.message
    assert checked >= 5


@pytest.mark.parametrize("factor", [1e-3, 1e6])
def test_programs_in_newtons_reach_the_solver_as_the_same_numbers(factor):
    """The feasibility and least-norm programs (in N, ``t`` idle) scale with the load,
    ``t``'s box included: equilibrated, a load × 1e6 gives the same data (a box fixed at
    [-1, 1] became |t| <= 1e-6 and stalled the polish of the least-norm answer).
    """
    from forcedist.scaling import Scaling

    problem = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    big = problem.replace(
        body=fd.Body(mass=0.0, point=problem.reference_point, wrench=factor * problem.wrench),
        contacts=tuple(
            replace(c, fn_min=factor * c.fn_min, fn_max=factor * c.fn_max) for c in problem.contacts
        ),
    )
    small, large = _program(problem), _program(big)
    for quadratic in (False, True):
        a = small.program(0.3, quadratic=quadratic)
        b = large.program(0.3, quadratic=quadratic)
        np.testing.assert_allclose(b.b, factor * a.b, rtol=1e-12, atol=0.0)
        sa, sb = Scaling.of(a).apply(a), Scaling.of(b).apply(b)
        np.testing.assert_allclose(sb.b, sa.b, rtol=1e-12, atol=1e-15)
    x_small = small.least_norm(0.3).x[: small.layout.nx]
    x_large = large.least_norm(0.3).x[: large.layout.nx]
    np.testing.assert_allclose(
        x_large / factor, x_small, rtol=0.0, atol=1e-10 * np.abs(x_small).max()
    )
