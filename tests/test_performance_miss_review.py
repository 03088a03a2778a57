"""Adversarial checks of the lean interior-point route (docs/design.md §30.7).

QuickGate's boundary test against the gate's exact arithmetic at any friction coefficient,
force and load scale (down to the ulps either side of QuickGate's own acceptance edge); the
polish kernel against the general polish on degenerate programs (pyramid apexes, surfaces,
``fn`` bounds, linear rows, tracking costs); the kept polish kernel, template Solution and
kept equilibration when a Distributor or ``forcedist.solve`` is reused with moved contacts,
other contacts or loads a million times larger or smaller.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import ci_examples, random_problem
from hypothesis import given, settings
from hypothesis import strategies as st
from test_performance_miss import _general

import forcedist as fd
import forcedist.backends.base as base
import forcedist.distribution.solver as fsolver
from forcedist import polish as pm
from forcedist.layout import Layout, LinearForceConstraint
from forcedist.verify import CONE_ROUNDING, QuickGate, _wedge_distance, admissibility


# ----- QuickGate ---------------------------------------------------------------------------
@settings(max_examples=ci_examples(300, 60), deadline=None)
@given(seed=st.integers(0, 2**32 - 1), span=st.sampled_from([300.0, 30.0, 8.0]))
def test_cone_bound_is_above_the_gates_computed_wedge_distance(seed, span):
    """Gate's computed ``(r cos a - fn sin a)+`` <= ``r - mu fn + 16 eps (r + mu fn)``.

    For ``fn >= 0`` and ``r > fl(mu fn)`` (inside, both are 0).

    Friction coefficients and normal forces log-uniform over ``10^±span`` (subnormal
    products included), ``r`` within a few thousand ulps of ``mu fn`` or further out.
    """
    rng = np.random.default_rng(seed)
    n = 20_000
    mu = 10.0 ** rng.uniform(-span, span, n)
    fn = 10.0 ** rng.uniform(-span, span, n)
    with np.errstate(over="ignore", under="ignore"):
        mfn = mu * fn
        keep = np.isfinite(mfn) & (mfn > 0.0)
        mu, fn, mfn = mu[keep], fn[keep], mfn[keep]
        ulps = rng.integers(-8, 4096, mu.size).astype(float)
        far = np.where(rng.uniform(size=mu.size) < 0.3, 10.0 ** rng.uniform(-12, 1, mu.size), 0.0)
        r = mfn * (1.0 + ulps * np.finfo(float).eps) * (1.0 + far)
        ok = np.isfinite(r) & np.isfinite(r + mfn)
        mu, fn, mfn, r = mu[ok], fn[ok], mfn[ok], r[ok]
    a = np.arctan(mu)
    d = _wedge_distance(r, fn, mu, (np.cos(a), np.sin(a)))  # what the gate computes
    bound = r - mfn + CONE_ROUNDING * (r + mfn)  # what QuickGate computes
    out = r > mfn
    assert out.any()
    assert np.all(d[out] <= bound[out])
    assert np.all(d[~out] == 0.0)


def _boundary_case(seed: int):
    """A random point/surface layout with one atom on its cone and the rest inside or on."""
    rng = np.random.default_rng(seed)
    kinds = [("point",), ("surface",), ("point", "surface")][seed % 3]
    p = random_problem(seed, kinds=kinds, bounds=seed % 4 == 0)
    lmu = rng.uniform(-9.0, 9.0)
    contacts = tuple(
        dataclasses.replace(c, mu=float(10.0 ** (lmu + rng.uniform(-1, 1)))) for c in p.contacts
    )
    lay = Layout(p.replace(contacts=contacts))
    G = np.asarray(lay.G)
    scale = 10.0 ** rng.uniform(-3.0, 6.0)
    x = np.zeros(lay.nx)
    for k, a in enumerate(lay.atoms):
        fn = scale * 10.0 ** rng.uniform(-2.0, 0.0) if rng.uniform() > 0.15 else 0.0  # apexes
        th = rng.uniform(0.0, 2.0 * math.pi)
        r = a.mu * fn * (1.0 if rng.uniform() < 0.5 else rng.uniform())
        x[3 * k : 3 * k + 3] = [r * math.cos(th), r * math.sin(th), fn]
    k = int(rng.integers(len(lay.atoms)))
    x[3 * k + 2] = max(x[3 * k + 2], scale)
    th = rng.uniform(0.0, 2.0 * math.pi)
    return lay, G, x, k, th, scale


@settings(max_examples=ci_examples(150, 25), deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_quick_gate_at_its_own_acceptance_edge_never_passes_what_the_gate_refuses(seed):
    """Bisect QuickGate's edge in one atom's ``r``, then step 40 ulps either side of it.

    mu over 1e-10..1e10, loads 1e-3..1e6 N, atoms at their apex, points and surfaces, ``fn``
    bounds; the load is ``-G x`` of each point (the residual at rounding level).
    """
    lay, G, x, k, th, scale = _boundary_case(seed)
    a = lay.atoms[k]
    gate = QuickGate(lay)
    assert gate.points

    def at(r: float):
        y = x.copy()
        y[3 * k], y[3 * k + 1] = r * math.cos(th), r * math.sin(th)
        return y, lay.with_wrench(-(G @ y))

    def quick(r: float) -> bool:
        y, lw = at(r)
        return gate.passes(y, lw.w)

    lo = a.mu * x[3 * k + 2]
    hi = lo + 1e-6 * scale * (1.0 + a.mu)
    if not quick(lo) or quick(hi):  # (a bound row met inexactly, or an F above the step)
        return
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if quick(mid) else (lo, mid)
    rs = [lo]
    for direction in (-math.inf, math.inf):
        r = lo
        for _ in range(40):
            r = float(np.nextafter(r, direction))
            rs.append(r)
    passed = 0
    for r in rs:
        y, lw = at(r)
        if gate.passes(y, lw.w):
            passed += 1
            adm = admissibility(lw, y)
            assert adm.passed, (a.mu, r, adm.ratios)
    assert passed >= 1


# ----- the polish kernel against the general polish ------------------------------------------


def _kkt_residual(program, x, z) -> float:
    """``||P x + q + Aᵀz||∞`` (stationarity; the polish accepts only feasible points)."""
    P = program.P.toarray()
    P = P + np.triu(P, 1).T
    return float(np.abs(P @ x + program.q + program.A.T @ z).max())


def _degenerate_problem(seed: int) -> fd.DistributionProblem:
    rng = np.random.default_rng(seed)
    kinds = [("surface",), ("point", "surface"), ("point",), ("soft_finger",)][seed % 4]
    p = random_problem(seed, kinds=kinds, bounds=seed % 3 == 0, com_spread=rng.uniform(0.3, 1.1))
    if seed % 2:
        C = np.zeros((2, 3 * len(p.contacts)))
        C[0, 0], C[1, 3], C[1, 5] = 1.0, 1.0, -0.3
        cons = (LinearForceConstraint(C, np.array([-3.0, -np.inf]), np.array([3.0, 10.0])),)
        p = p.replace(constraints=cons)
    cone = "pyramid" if seed % 3 != 1 else None  # pyramids: apexes hold dependent facets
    if seed % 5 == 2:
        ref = rng.normal(0.0, 20.0, (len(p.contacts), 3)) + np.array([0.0, 0.0, 40.0])
        return p.with_objective("track", reference=ref).with_cone(cone)
    return p.with_cone(cone)


@pytest.mark.parametrize("seed", range(6))
def test_polish_kernel_on_degenerate_programs(seed):
    """The same point to 1e-12 (relative), the same equilibrium duals, valid multipliers.

    At a pyramid's apex its facet rows are dependent and their multipliers are not unique:
    the two routes may return different (both valid) ones, and a wrong-signed noise
    multiplier may release other rows and so change which of them accepts; an accepted
    answer is always a KKT point.
    """
    p = _degenerate_problem(seed)
    rng = np.random.default_rng(seed)
    seen: list[tuple] = []
    real = base.polish

    def spy(program, x, z):
        seen.append((program, x.copy(), z.copy()))
        return real(program, x, z)

    d = fd.Distributor(p, fast_path=False, polish="active-set")
    base.polish = spy
    try:
        for _ in range(5):
            w = p.wrench.copy()
            w[:2] += rng.normal(0.0, 0.3 * abs(w[2]), 2)
            d.solve(wrench=w * 10.0 ** rng.uniform(-3, 6))
    finally:
        base.polish = real
    assert seen
    for program, x, z in seen:
        got, want = pm.polish(program, x, z), _general(program, x, z)
        for ans in (got, want):
            if ans is not None:
                assert _kkt_residual(program, *ans) <= 1e-8
                assert np.linalg.norm(ans[0] - x) <= 1e-3 * max(1.0, np.linalg.norm(x))
        if got is not None and want is not None:
            size = max(1.0, float(np.abs(want[0]).max()))
            np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-12 * size)
            eq = program.rows.get("equilibrium")
            if eq is not None:
                np.testing.assert_allclose(got[1][eq], want[1][eq], rtol=0, atol=1e-10)


def test_polish_kernel_follows_moved_contacts():
    """A moved contact gives new matrices: a new kernel, never the old one's blocks."""
    p = random_problem(3, n=4)
    d = fd.Distributor(p, fast_path=False, polish="active-set")
    w = p.wrench.copy()
    w[:2] += 0.4 * abs(w[2])
    d.solve(wrench=w)
    before = pm.PolishKernel.of(d._persistent._inner.program)
    pos = np.array([c.position for c in p.contacts]) + 0.05
    got = d.solve(wrench=w, positions=pos)
    after = pm.PolishKernel.of(d._persistent._inner.program)
    assert before is not None and after is not None and after is not before
    np.testing.assert_array_equal(after.A, d._persistent._inner.program.A.toarray())
    fresh = fd.Distributor(d.problem, fast_path=False, polish="active-set").solve(wrench=w)
    assert got.status == fresh.status == "optimal"
    np.testing.assert_allclose(got.forces, fresh.forces, rtol=0, atol=1e-9 * abs(w[2]))


def test_polish_kernel_evicts_its_oldest_active_set():
    p = random_problem(5, n=4)
    d = fd.Distributor(p.with_cone("pyramid"), fast_path=False, polish="active-set")
    d.solve(wrench=p.wrench)
    kernel = pm.PolishKernel.of(d._persistent._inner.program)
    assert kernel is not None
    n = len(kernel.nonneg)
    rng = np.random.default_rng(0)
    for _ in range(pm.MAX_KERNEL_SETS + 5):
        kernel._blocks(rng.uniform(size=n) < 0.5, np.zeros(kernel.k, dtype=np.int8))
    assert len(kernel.sets) <= pm.MAX_KERNEL_SETS


# ----- template Solutions and kept equilibration under reuse ---------------------------------
def _plain_dict(sol: fd.Solution) -> str:
    out = sol.to_dict()
    out.pop("solve_time_s")
    return repr(out)


def test_template_solutions_survive_a_reused_distributor():
    """Solutions read after later solves (moved contacts, new loads) are those of their call.

    A lean and a general Distributor take the same calls in lockstep and their Solutions are
    read only at the end: equal field by field; and equal to a fresh Distributor's at each
    call's contacts and load (to rounding: a reused solver is warm).
    """
    hits = []
    real = fsolver.SolvedKernel.solution

    def spy(self, *args):
        out = real(self, *args)
        hits.append(out is not None)
        return out

    fsolver.SolvedKernel.solution = spy  # type: ignore[method-assign]
    try:
        p = random_problem(11, n=4, com_spread=0.5)
        c0 = p.contacts[0]  # a contact that cannot help: unloaded (margin atan(mu))
        down = dataclasses.replace(c0, normal=np.array([0.0, 0.2, -1.0]) / math.hypot(0.2, 1.0))
        p = p.replace(contacts=(down, *p.contacts[1:]))
        lean, plain = (
            fd.Distributor(p, fast_path=False, polish="active-set"),
            fd.Distributor(p, fast_path=False, polish="active-set"),
        )
        plain._solved = None  # the general route: outcome, gate, solution_of
        rng = np.random.default_rng(2)
        pos0 = np.array([c.position for c in p.contacts])
        kept = []
        for j in range(6):
            w = p.wrench.copy()
            w[:2] += rng.normal(0.0, 0.1 * abs(w[2]), 2)
            w *= 10.0 ** rng.uniform(-3, 6)
            pos = pos0 + rng.normal(0.0, 0.01, pos0.shape) if j % 2 else None
            got, want = lean.solve(wrench=w, positions=pos), plain.solve(wrench=w, positions=pos)
            fresh = fd.Distributor(lean.problem, fast_path=False, polish="active-set").solve(
                wrench=w
            )
            kept.append((got, want, fresh, w))
    finally:
        fsolver.SolvedKernel.solution = real  # type: ignore[method-assign]
    assert sum(hits) >= 3
    for got, want, fresh, w in kept:  # read only now
        assert got.status == want.status == fresh.status == "optimal"
        assert got.certificate is None and got.headline == want.headline
        assert _plain_dict(got) == _plain_dict(want)
        F = float(np.linalg.norm(w[:3]))
        np.testing.assert_allclose(got.forces, fresh.forces, rtol=0, atol=1e-9 * F)
        np.testing.assert_allclose(got.margins, fresh.margins, rtol=0, atol=1e-6)
        if np.linalg.norm(got.forces[0]) <= 1e-9 * F:
            assert got.margins[0] == pytest.approx(math.atan(p.contacts[0].mu), abs=1e-12)


@pytest.mark.parametrize("objective", ["min_norm", "max_force_margin"])
@pytest.mark.parametrize("cone", [None, "pyramid"])
def test_kept_equilibration_across_load_scales_and_structures(objective, cone):
    """Kept structures alternated with others, loads 1e-3..1e6: a rebuilt solve's answer."""
    pa = random_problem(21, kinds=("point", "surface")).with_objective(objective).with_cone(cone)
    pb = random_problem(22).with_objective(objective).with_cone(cone)
    calls = []
    for s in (1.0, 1e6, 1e-3, 1.0):
        for p in (pa, pb):
            body = fd.Body(mass=0.0, point=p.reference_point, wrench=p.wrench * s)
            calls.append(p.replace(body=body))
    fsolver.clear_structures()
    got = [fd.solve(prob, fast_path=False, polish="active-set") for prob in calls]
    for prob, sol in zip(calls, got, strict=True):
        fsolver.clear_structures()
        want = fd.solve(prob, fast_path=False, polish="active-set")
        assert sol.status == want.status == "optimal"
        F = float(np.abs(want.forces).max())
        np.testing.assert_allclose(sol.forces, want.forces, rtol=0, atol=1e-7 * F)
        assert sol.info["admissibility"].passed
