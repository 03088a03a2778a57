"""Leaner per-call constructions of the Distributor's routes give the same answers.

Each rewritten construction (docs/design.md §30.3, §30.7) is compared with the formula it
replaces, bit for bit: the fused closed-form test with its rows grouped per cone against
the stacked layout, the solver's multipliers unscaled on floats against numpy, ``β`` read
through a slice against the numpy formula, ``with_rhs`` told whether ``P`` stores entries,
``QuickGate`` handed ``x`` as floats; and the Distributor's new-load route keeps its
statuses, routes and refusals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import strategies as strat
from conftest import PROBLEMS, ci_examples
from hypothesis import example, given, settings
from hypothesis import strategies as st
from test_dual_newton import _loads, _stance
from test_performance_hit import _GENERAL, _fused_only, fused_kernel
from test_performance_lean import _beta_numpy

import forcedist as fd
from forcedist.conic import Cone, ConicProgram
from forcedist.distribution import solver as fsolver
from forcedist.errors import InputError
from forcedist.scaling import Scaling
from forcedist.verify import QuickGate

QUAD = PROBLEMS / "quadruped_flat.toml"
_KINDS = ("ring", "two", "colinear", "apex")


def _stacked_decision(kernel, layout):
    """The fused test as it was: ``S`` stacked as all first tails, all second tails, all
    heads, one loop over the cones with a factor per cone.  ``None`` (a clear miss),
    ``_GENERAL`` (deferred) or ``(x, forces)``.
    """
    f = kernel.fused
    m, k = f.m, f.k
    S = f.S
    cones = S[6 : 6 + 3 * m]
    # back to the stacked order: rows 3j, 3j+1, 3j+2 are cone j's tail, tail, head
    S_old = np.vstack([S[:6], cones[0::3], cones[1::3], cones[2::3], S[6 + 3 * m :]])
    w = layout.w
    x = f.Kn @ w
    Y = S_old @ x
    X = math.hypot(*x.tolist())
    thr = f.E + f.C * X
    factors = [f.factors[0]] * k + [f.factors[1]] * (m - k)
    yl = Y.tolist()
    clear = thr - f.clear * X
    for j, (a, b, h, c) in enumerate(
        zip(yl[6 : 6 + m], yl[6 + m : 6 + 2 * m], yl[6 + 2 * m : 6 + 3 * m], factors, strict=True)
    ):
        slack = h - math.hypot(a, b) * c
        if not slack >= thr:
            return None if j < k and slack < clear else _GENERAL
    return x, Y[6 + 3 * m :], Y


def _edge_loads(kernel, layout, w_in: np.ndarray, w_out: np.ndarray) -> list[np.ndarray]:
    """Loads at the stacked test's hit/miss edge between ``w_in`` and ``w_out`` and a few
    ulps either side (near misses, which the test defers), or none without an edge.
    """

    def hit(t: float) -> bool:
        got = _stacked_decision(kernel, layout.with_wrench(w_in + t * (w_out - w_in)))
        return got is not None and got is not _GENERAL

    if not hit(0.0) or hit(1.0):
        return []
    lo, hi = 0.0, 1.0
    for _ in range(60):
        t = 0.5 * (lo + hi)
        lo, hi = (t, hi) if hit(t) else (lo, t)
    out = []
    for t in (lo, hi, hi * (1.0 + 1e-10), hi * (1.0 + 1e-9)):
        out.append(w_in + t * (w_out - w_in))
    return out


@settings(max_examples=ci_examples(60, 16), deadline=None)
@given(
    kind=st.sampled_from(_KINDS),
    mu=st.sampled_from([1e-3, 0.05, 0.6, 50.0]),
    load=st.sampled_from([1e-3, 1.0, 1e3, 1e6]),
    length=st.sampled_from([1e-3, 1.0, 1e3]),
    seed=st.integers(0, 1000),
)
def test_the_fused_test_per_cone_decides_as_the_stacked_one(kind, mu, load, length, seed):
    """Loads 1e-3..1e6, lengths 1e-3..1e3, mu 1e-3..50, rank-deficient ``G``: the per-cone
    rows are the stacked rows permuted, bit for bit (one non-zero each), and the test
    refuses, defers and accepts where the stacked one did, with the same ``x`` and forces.
    """
    base = strat.scale_problem(_stance(kind, mu, seed), load, length)
    found = fused_kernel(base)
    if found is None:
        return
    d, kernel, f = found
    # every cone row holds one non-zero: its product is exact in any order
    assert np.all(np.count_nonzero(f.S[6 : 6 + 3 * f.m], axis=1) <= 1)
    pushes = _loads(base, mu, length, seed)
    inside = base.wrench
    edge = _edge_loads(kernel, d.layout, inside, pushes[0])
    for w in [*pushes, inside, *edge]:
        lay = d.layout.with_wrench(w)
        want = _stacked_decision(kernel, lay)
        if want is not None and want is not _GENERAL:
            Y_new = f.S @ want[0]
            cones = Y_new[6 : 6 + 3 * f.m]
            m = f.m
            Y_old = want[2]
            np.testing.assert_array_equal(cones[0::3], Y_old[6 : 6 + m])
            np.testing.assert_array_equal(cones[1::3], Y_old[6 + m : 6 + 2 * m])
            np.testing.assert_array_equal(cones[2::3], Y_old[6 + 2 * m : 6 + 3 * m])
        got = _fused_only(kernel, lay)
        if want is None or want is _GENERAL:
            assert got is want
            continue
        if got is _GENERAL:  # (the residual half deferred: as before, the same for both)
            continue
        np.testing.assert_array_equal(got.x, want[0])
        np.testing.assert_array_equal(got.forces, want[1].reshape(-1, 3))


def test_the_fused_strategy_reaches_every_outcome():
    """The strategy above meets clear misses, deferrals and hits."""
    seen = set()
    for kind in _KINDS:
        for mu in (0.05, 0.6):
            base = strat.scale_problem(_stance(kind, mu, 3), 1.0, 1.0)
            d = fd.Distributor(base)
            if d._kernel is None or d._kernel.fused is None:
                continue
            pushes = _loads(base, mu, 1.0, 3)
            edge = _edge_loads(d._kernel, d.layout, base.wrench, pushes[0])
            for w in [*pushes, base.wrench, *edge]:
                got = _stacked_decision(d._kernel, d.layout.with_wrench(w))
                seen.add("miss" if got is None else "defer" if got is _GENERAL else "hit")
    assert seen == {"miss", "defer", "hit"}


class _Recording:
    """An inner solver's ``scaled_multipliers`` that records (or replaces) its duals."""

    def __init__(self, inner, replace=None) -> None:
        self.lean, self.replace, self.seen = inner.scaled_multipliers, replace, []

    def __call__(self, rows):
        z, elapsed = self.lean(rows)
        if self.replace is not None and z is not None:
            z = list(self.replace)
        self.seen.append(z)
        return z, elapsed


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3, 1e6])
def test_multipliers_unscaled_on_floats_equal_the_numpy_formula(scale):
    """``E z / (c β)`` on floats is numpy's product and quotient, entry for entry."""
    p = strat.scale_problem(fd.load_problem(QUAD), scale, 1.0)
    d = fd.Distributor(p, fast_path=False)
    ps = d._persistent
    rec = _Recording(ps._inner)
    ps._inner.scaled_multipliers = rec
    rows = d.program.rows["equilibrium"]
    rng = np.random.default_rng(3)
    for _ in range(12):
        w = p.wrench.copy()
        w[:2] += rng.uniform(-0.5, 0.5, 2) * abs(w[2])
        d.solve(wrench=w)
        y, _ = ps.multipliers(rows)
        z = rec.seen[-1]
        if z is None:
            assert y is None
            continue
        sc = ps._scaling
        want = sc.row[rows] * np.asarray(z, dtype=float) / (sc.cost * sc.beta)
        assert y is not None and y.dtype == np.float64 and y.shape == (6,)
        np.testing.assert_array_equal(y, want)


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan, 1e308])
def test_non_finite_multipliers_are_refused(bad):
    """A dual that is not finite after unscaling gives no multipliers (the polish is not
    tried: the active-set route answers, as before).
    """
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p, fast_path=False)
    ps = d._persistent
    d.solve(wrench=p.wrench)
    z = [1.0, 2.0, bad, 4.0, 5.0, 6.0]
    ps._inner.scaled_multipliers = _Recording(ps._inner, replace=z)
    sc = ps._scaling
    with np.errstate(over="ignore"):
        want = sc.row[:6] * np.asarray(z) / (sc.cost * sc.beta)
    y, _ = ps.multipliers(d.program.rows["equilibrium"])
    assert (y is None) == (not np.isfinite(want).all())
    sol = d.solve(wrench=p.wrench)
    assert sol.status == "optimal"
    if y is None:
        assert fsolver.POLISH_LABEL not in sol.solver


def _program(cones: list[Cone], quadratic: bool) -> ConicProgram:
    m = sum(c.dim for c in cones)
    rng = np.random.default_rng(m)
    import scipy.sparse as sp

    A = sp.csc_matrix(rng.normal(size=(m, 3)))
    P = sp.csc_matrix(np.diag([2.0, 3.0, 4.0])) if quadratic else sp.csc_matrix((3, 3))
    return ConicProgram(P, rng.normal(size=3), A, rng.normal(size=m), cones)


@pytest.mark.parametrize("quadratic", [True, False])
def test_with_rhs_told_whether_p_stores_entries_is_the_same_scaling(quadratic):
    """``with_rhs(program, quadratic)`` is ``with_rhs(program)``: the same ``β`` and ``c``."""
    prog = _program([Cone("zero", 2), Cone("nonneg", 2), Cone("zero", 3)], quadratic)
    sc = Scaling.of(prog)
    rng = np.random.default_rng(1)
    for scale in (1e-3, 1.0, 1e6):
        prog.b = rng.normal(size=prog.b.size) * scale
        told, read = sc.with_rhs(prog, quadratic), sc.with_rhs(prog)
        assert (told.beta, told.cost) == (read.beta, read.cost)
        assert told.row is read.row and told.col is read.col


_VALUES = st.one_of(
    st.floats(-1e6, 1e6),
    st.sampled_from([0.0, 1e-300, 1e300, -1e308, np.inf, np.nan]),
)


@settings(max_examples=ci_examples(200, 60), deadline=None, derandomize=True)
@given(b=st.lists(_VALUES, min_size=7, max_size=7), hint=st.sampled_from([None, 1.0, 1e9]))
def test_beta_of_zero_rows_apart_equals_the_numpy_formula(b, hint):
    """Zero rows that are not one run (read with ``take``, not a slice): the same ``β``."""
    prog = _program([Cone("zero", 2), Cone("nonneg", 2), Cone("zero", 3)], True)
    sc = Scaling.of(prog)
    assert list(np.flatnonzero(sc.zero_rows)) == [0, 1, 4, 5, 6]
    arr = np.array(b)
    with np.errstate(over="ignore", invalid="ignore"):
        assert sc._beta(arr, hint) == _beta_numpy(sc, arr, hint)
        assert sc._beta(arr, hint) == _beta_numpy(sc, arr, hint)  # (the kept terms)


@settings(max_examples=ci_examples(60, 20), deadline=None)
@given(seed=st.integers(0, 10_000), scale=st.sampled_from([1e-3, 1.0, 1e6]))
def test_quick_gate_given_x_as_floats_decides_as_without(seed, scale):
    """Points inside, on and just outside the cones: ``x_list`` changes nothing."""
    p = strat.scale_problem(fd.load_problem(QUAD), scale, 1.0)
    d = fd.Distributor(p)
    gate = QuickGate(d.layout)
    rng = np.random.default_rng(seed)
    x0 = d.solve(wrench=p.wrench).x
    for _ in range(8):
        x = x0 * (1.0 + rng.normal(0.0, 1e-9, x0.size) * rng.choice([0.0, 1.0, 1e3]))
        w = p.wrench + rng.normal(0.0, 1e-9, 6) * scale * rng.choice([0.0, 1.0, 1e3])
        r = d.layout.G @ x + w
        assert gate.passes(x, w, r, x.tolist()) == gate.passes(x, w, r)


@pytest.mark.parametrize("polish", ["dual-newton", "active-set"])
@pytest.mark.parametrize("kind", ["ring", "two", "apex"])
def test_the_new_load_route_keeps_statuses_routes_and_refusals(polish, kind):
    """A Distributor's loads (hits, misses, infeasible pulls) with the fast path on and off:
    every answer matches a Distributor made for that load alone (statuses, solver labels,
    the same optimum), an infeasible load stays infeasible, a bad load is refused.
    """
    mu = 0.6
    base = _stance(kind, mu, 5)
    loads = _loads(base, mu, 1.0, 5)
    for fast in (True, False):
        d = fd.Distributor(base, fast_path=fast, polish=polish)
        for w in loads:
            got = d.solve(wrench=w)
            ref_d = fd.Distributor(base, fast_path=fast, polish=polish)
            want = ref_d.solve(wrench=w)
            assert got.status == want.status
            assert d.last_route == ref_d.last_route
            if fast is False:
                assert d.last_route == "solver"
            if want.status == "optimal":
                assert got.solver == want.solver
                scale = np.abs(w).max()
                np.testing.assert_allclose(got.x, want.x, rtol=0, atol=1e-7 * scale)
            if want.status == "infeasible":
                assert got.x is None or got.status != "optimal"
        with pytest.raises(InputError):
            d.solve(wrench=np.array([np.nan, 0, 0, 0, 0, 0]))


def _cones_small_reference(gate: QuickGate, x: np.ndarray, tol: float) -> bool:
    """``QuickGate._cones_small`` as it was: one pass with three flags."""
    from forcedist.verify import _PAD, CONE_ROUNDING

    xl = x.tolist()
    inside = signed = excess = True
    for a, b, fn, mu in zip(xl[0::3], xl[1::3], xl[2::3], gate._mus or (), strict=True):
        r = math.hypot(a, b) * _PAD
        mfn = mu * fn
        inside = inside and r <= mfn
        signed = signed and fn >= 0.0
        excess = excess and r - mfn + CONE_ROUNDING * (r + mfn) <= tol
    return inside or (signed and excess)


_ENTRY = st.one_of(
    st.floats(-2.0, 2.0),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, np.inf, -np.inf, np.nan]),
)


@settings(max_examples=ci_examples(400, 120), deadline=None, derandomize=True)
@given(
    dx=st.lists(_ENTRY, min_size=12, max_size=12),
    size=st.sampled_from([0.0, 1e-16, 1e-9, 1e-3, 1.0]),
    tol=st.sampled_from([0.0, 1e-12, 1e-6, 1.0]),
    shrink=st.sampled_from([1.0, 0.5]),
)
@example(dx=[0.0] * 12, size=0.0, tol=1e-6, shrink=1.0)  # on the boundary: the second pass
@example(dx=[0.0] * 12, size=0.0, tol=0.0, shrink=1.0)  # ... refusing
def test_the_gates_cone_test_in_two_passes_decides_as_in_one(dx, size, tol, shrink):
    """Atoms inside, on the boundary (outside by rounding), outside, with ``fn < 0``, NaN
    and infinities: the second pass only where an atom is outside decides the same.
    """
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p)
    gate = QuickGate(d.layout)
    x0 = d.solve(wrench=p.wrench).x
    X = x0.reshape(-1, 3).copy()
    mu = np.asarray(gate._mus)
    # on the boundary, or inside at half its radius
    X[:, :2] *= (shrink * mu * X[:, 2] / np.hypot(X[:, 0], X[:, 1]))[:, None]
    with np.errstate(invalid="ignore", over="ignore"):
        x = X.ravel() + size * np.abs(x0).max() * np.array(dx)
    assert gate._cones_small(x, tol) == _cones_small_reference(gate, x, tol)


@pytest.mark.parametrize("kind", _KINDS)
def test_the_kept_inside_hessian_gives_the_products_answers(kind):
    """Loads 1e-3..1e6 from the least-norm duals and from Clarabel's: the kept ``H`` of an
    all-inside step gives bit for bit the answers (``x``, ``λ``, iterations, gap) of the
    product ``Q J`` made afresh, and the all-inside steps are reached.
    """
    from forcedist.distribution.fastpath import LeastNorm
    from forcedist.dual_newton import DualNewton

    mu = 0.6
    kept_steps = 0
    for scale in (1e-3, 1.0, 1e6):
        base = strat.scale_problem(_stance(kind, mu, 2), scale, 1.0)
        lay = fd.Distributor(base).layout
        dn = DualNewton.of(lay)
        assert dn is not None
        Y = LeastNorm.of(lay).Y
        loads = [*_loads(base, mu, 1.0, 2), base.wrench, 0.9 * base.wrench]
        for w in loads:
            for lam0 in (Y @ w, 1.001 * (Y @ w)):
                dn.solve_one(w, lam0)  # (the kept H, if any, made)
                one = dn.__dict__["_one"]
                kept = one.h_inside
                got = dn.solve_one(w, lam0)
                one.h_inside = None  # the product afresh on the first all-inside step
                want = dn.solve_one(w, lam0)
                assert (got is None) == (want is None)
                if got is None or want is None:
                    continue
                np.testing.assert_array_equal(got.x, want.x)
                np.testing.assert_array_equal(got.lam, want.lam)
                assert (got.iterations, got.gap) == (want.iterations, want.gap)
                if kept is not None and one.h_inside is not None:  # (made afresh again)
                    np.testing.assert_array_equal(kept, one.h_inside)
                    kept_steps += 1
    assert kept_steps > 0 or kind == "apex"  # (its unloaded contact is never inside)
