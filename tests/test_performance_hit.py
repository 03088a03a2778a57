"""The Distributor's closed-form hit in one product (docs/design.md §30.3).

``ClosedFormKernel``'s fused test (one stacked product, the program's and the gate's cone
tests together, on Python floats for a few cones and numpy beyond) must accept only what
the general tests accept: ``ConeCheck.inside``, ``QuickGate.passes`` and
``admissibility``, at the edge between hit and miss included, and give their answer.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from conftest import COMPILED_MODES, PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st

import forcedist as fd
from forcedist.contacts import PointContact
from forcedist.distribution import solver as solver_mod
from forcedist.verify import QuickGate, admissibility

_GENERAL = object()


def _stance(n: int, seed: int) -> fd.DistributionProblem:
    """``n`` point contacts about a ring, slightly tilted normals, random friction."""
    rng = np.random.default_rng(seed)
    contacts = []
    for i in range(n):
        normal = np.array([*rng.normal(0.0, 0.05, 2), 1.0])
        th = 2 * np.pi * i / n + rng.normal(0.0, 0.2)
        contacts.append(
            PointContact(
                name=f"c{i}",
                position=np.array([np.cos(th), np.sin(th), rng.uniform(-0.05, 0.05)]),
                normal=normal / np.linalg.norm(normal),
                mu=float(rng.uniform(0.3, 1.2)),
            )
        )
    body = fd.Body(mass=0.0, point=np.zeros(3), wrench=np.array([0, 0, -100.0, 0, 0, 0]))
    return fd.DistributionProblem(contacts=tuple(contacts), body=body)


def _fused_only(kernel, layout):
    """The kernel's answer from its fused test alone (``_GENERAL``: it deferred)."""
    general = kernel._solve
    kernel._solve = lambda *a: _GENERAL
    try:
        return kernel.solve(layout)
    finally:
        kernel._solve = general


def fused_kernel(
    base: fd.DistributionProblem, compiled: bool = False
) -> tuple[fd.Distributor, Any, Any] | None:
    """A Distributor of ``base``, its kernel and the kernel's fused test, or ``None``.

    (``compiled=False``: the Python form of the test, which these tests compare bit for bit
    with the general test; ``tests/test_kernels.py`` compares the compiled one.)
    """
    d = fd.Distributor(base, compiled=compiled)
    kernel = d._kernel
    if kernel is None or kernel.fused is None:
        return None
    return d, kernel, kernel.fused


def _edge(d: fd.Distributor, w_in: np.ndarray, w_out: np.ndarray) -> float:
    """The fraction ``t`` of the way from a hit to a miss where the general test stops."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        t = 0.5 * (lo + hi)
        lay = d.layout.with_wrench(w_in + t * (w_out - w_in))
        ok = d._kernel._solve(lay, 0.0) is not None
        lo, hi = (t, hi) if ok else (lo, t)
    return lo


@settings(max_examples=ci_examples(40, 12), deadline=None)
@given(
    n=st.sampled_from([3, 4, 6, 12, 16]),  # 16 contacts: 32 tested cones, the numpy route
    seed=st.integers(0, 10_000),
    steps=st.integers(-40, 40),
)
@pytest.mark.parametrize("compiled", COMPILED_MODES)
def test_fused_test_accepts_only_what_the_general_tests_accept(compiled, n, seed, steps):
    p = _stance(n, seed)
    d = fd.Distributor(p, compiled=compiled)
    kernel = d._kernel
    assert kernel is not None and kernel.fused is not None
    assert kernel.fused.small == (kernel.fused.m <= solver_mod.SMALL_CONES)
    rng = np.random.default_rng(seed + 1)
    w_in = np.array([0, 0, -100.0, 0, 0, 0])
    w_out = w_in + np.concatenate([rng.normal(0, 80.0, 3), rng.normal(0, 20.0, 3)])
    if d._kernel._solve(d.layout.with_wrench(w_in), 0.0) is None:
        return  # the vertical load itself misses: no edge to walk along
    t = _edge(d, w_in, w_out)
    t = float(np.nextafter(t, np.inf)) if steps > 0 else t
    for _ in range(abs(steps)):  # ulps either side of the edge
        t = float(np.nextafter(t, np.inf if steps > 0 else -np.inf))
    for tt in (t, 0.5 * t, 0.0, 1.0, 0.5 + 0.5 * t):
        w = w_in + tt * (w_out - w_in)
        lay = d.layout.with_wrench(w)
        got = _fused_only(kernel, lay)
        want = kernel._solve(lay, 0.0)
        if got is _GENERAL:
            continue
        if got is None:  # a clear miss of a program cone: the general test refuses too
            assert want is None and tt > t
            continue
        x = got.x
        # (the general test may refuse an accepted point by a last ulp: math.hypot against
        # numpy's, ||x|| by hypot against sqrt(x @ x); the guarantee is the three below)
        assert d.cone_check.inside(x)
        assert QuickGate(lay).passes(x, w)
        assert admissibility(lay, x).passed
        if want is None:
            continue
        if compiled:  # (its own product K w: the same x to rounding; the general test on it)
            np.testing.assert_allclose(x, want.x, rtol=0, atol=64 * np.finfo(float).eps * 100.0)
            want = kernel._solve(lay, 0.0, x)
            if want is None:  # (refused by a last ulp, as above)
                continue
        np.testing.assert_array_equal(x, want.x)
        np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-13 * 100.0)
        assert got.info["solves"] == 0 and got.info["admissibility"].passed


@pytest.mark.parametrize("compiled", COMPILED_MODES)
def test_a_clear_miss_is_final_and_a_near_miss_defers(compiled):
    """A push far outside the cones is refused by the fused test itself (no general
    test after it); one a few ulps past the edge goes on to the general test.
    """
    p = _stance(4, 3)
    d = fd.Distributor(p, compiled=compiled)
    kernel = d._kernel
    w_in = np.array([0, 0, -100.0, 0, 0, 0])
    w_out = w_in + np.array([90.0, 40.0, 0.0, 0.0, 0.0, 0.0])
    far = d.layout.with_wrench(w_out)
    assert _fused_only(kernel, far) is None and kernel._solve(far, 0.0) is None
    t = _edge(d, w_in, w_out)
    for _ in range(3):
        t = float(np.nextafter(t, np.inf))
    near = d.layout.with_wrench(w_in + t * (w_out - w_in))
    assert _fused_only(kernel, near) is _GENERAL


def test_fused_route_takes_the_shipped_hit_and_equals_solve():
    p = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    d = fd.Distributor(p)
    w = p.wrench.copy()
    w[0] += 0.05 * abs(w[2])
    got = _fused_only(d._kernel, d.layout.with_wrench(w))
    assert got is not _GENERAL and got is not None and got.solver == fd.solve(p).solver
    want = fd.solve(p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=w)))
    np.testing.assert_allclose(got.forces, want.forces, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(got.equilibrium_duals, want.equilibrium_duals, rtol=1e-10)


@pytest.mark.parametrize(
    "bad", [np.inf, -np.inf, np.nan, 2e30], ids=["inf", "-inf", "nan", "too large"]
)
def test_distributor_load_check_refuses_what_the_full_check_refuses(bad):
    d = fd.Distributor(_stance(4, 1))
    w = np.array([0, 0, -100.0, 0, 0, 0])
    w[3] = bad
    with pytest.raises(fd.InputError, match="wrench"):
        d.solve(wrench=w)
    big = np.full(6, 4e29)  # over the quick sum, under the limit entry by entry
    assert d.solve(wrench=big) is not None


def _extreme_stance(n: int, seed: int, length: float, mu_exp: tuple[float, float]):
    """``n`` contacts on a ring of radius ``length`` [m], friction ``10**U(mu_exp)``."""
    rng = np.random.default_rng(seed)
    flat = seed % 3 == 0  # flat: tangential least-norm forces ~0 (tiny mu can still hit)
    contacts = []
    for i in range(n):
        normal = np.array([0.0, 0.0, 1.0]) if flat else np.array([*rng.normal(0, 0.05, 2), 1.0])
        th = 2 * np.pi * i / n + rng.normal(0.0, 0.2)
        z = 0.0 if flat else rng.uniform(-0.05, 0.05)
        contacts.append(
            PointContact(
                name=f"c{i}",
                position=length * np.array([np.cos(th), np.sin(th), z]),
                normal=normal / np.linalg.norm(normal),
                mu=float(10.0 ** rng.uniform(*mu_exp)),
            )
        )
    body = fd.Body(mass=0.0, point=np.zeros(3), wrench=np.array([0, 0, -1.0, 0, 0, 0]))
    return fd.DistributionProblem(contacts=tuple(contacts), body=body)


@settings(max_examples=ci_examples(200, 40), deadline=None)
@given(
    n=st.sampled_from([3, 4, 12, 16]),  # 12: 24 tested cones (Python floats); 16: numpy
    seed=st.integers(0, 10_000),
    mu_exp=st.sampled_from([(-10.0, -8.0), (-2.0, 2.0), (8.0, 10.0), (-10.0, 10.0)]),
    length_exp=st.floats(-3.0, 3.0),
    load_exp=st.floats(-3.0, 6.0),
    push_exp=st.floats(-12.0, 0.0),  # tiny pushes: the edge where fn ~ 0 or mu ~ 1e-10
    steps=st.integers(-30, 30),
)
def test_fused_accept_implies_the_full_gate_at_extreme_friction_and_scales(
    n, seed, mu_exp, length_exp, load_exp, push_exp, steps
):
    """Fused accept => ConeCheck.inside, QuickGate, admissibility, at the hit/miss edge.

    mu 1e-10..1e10, ring radius 1e-3..1e3 m, loads 1e-3..1e6 N; the edge is found by
    bisection on the fused test itself and walked ulp by ulp on both sides.
    """
    length, load = 10.0**length_exp, 10.0**load_exp
    d = fd.Distributor(_extreme_stance(n, seed, length, mu_exp))
    kernel = d._kernel
    assert kernel is not None and kernel.fused is not None
    rng = np.random.default_rng(seed + 7)
    w_in = np.array([0, 0, -load, 0, 0, 0])
    push = np.concatenate([rng.normal(0, load, 3), rng.normal(0, load * length, 3)])
    w_out = w_in + push * 10.0**push_exp

    def fused(t: float):
        lay = d.layout.with_wrench(w_in + t * (w_out - w_in))
        got = _fused_only(kernel, lay)
        return lay, (None if got is _GENERAL else got)

    if fused(0.0)[1] is None:
        return  # the fused test defers at the start: no edge of its own to walk
    lo, hi = 0.0, 1.0
    for _ in range(60):
        t = 0.5 * (lo + hi)
        lo, hi = (t, hi) if fused(t)[1] is not None else (lo, t)
    t = lo
    for _ in range(abs(steps)):
        t = float(np.nextafter(t, np.inf if steps > 0 else -np.inf))
    lay, got = fused(t)
    if got is None:
        return
    x = got.x
    assert d.cone_check is not None and d.cone_check.inside(x)
    assert QuickGate(lay).passes(x, lay.w)
    adm = admissibility(lay, x)
    assert adm.passed, adm
    X = x.reshape(-1, 3)
    mu = np.array([c.mu for c in d.problem.contacts])
    assert np.all(np.hypot(X[:, 0], X[:, 1]) <= mu * X[:, 2])  # the exact-cone gate, strict
    assert got.status == "optimal"


def test_closed_form_solutions_survive_a_reused_distributor():
    """Hit, miss, kept-load and moved-contact calls: earlier Solutions read at the end."""
    p = _stance(4, 3)
    d = fd.Distributor(p)
    rng = np.random.default_rng(5)
    pos0 = np.array([c.position for c in p.contacts])
    kept = []
    for j in range(8):
        w = np.array([0, 0, -100.0, 0, 0, 0])
        w[:2] += rng.normal(0.0, 5.0 if j % 3 else 20.0, 2)  # every third call misses
        pos = pos0 + rng.normal(0.0, 0.01, pos0.shape) if j % 4 == 3 else None
        arg = None if j == 5 else w  # j = 5: the last load kept
        sol = d.solve(wrench=arg, positions=pos)
        load = d.layout.w.copy()
        fresh = fd.Distributor(d.problem).solve(wrench=load)
        kept.append((sol, fresh, d.last_route, load))
        if arg is not None:
            arg[:] = 1e3  # the caller reuses its array: the Solution copied it
    routes = {r for *_, r, _ in kept}
    assert "closed-form" in routes and routes & {"solver", "dual-newton"}  # hits and misses
    for sol, fresh_sol, _, load in kept:  # read only now
        got, fresh = sol.to_dict(), fresh_sol.to_dict()
        for key in ("solve_time_s", "info"):
            got.pop(key, None)
            fresh.pop(key, None)
        assert got.keys() == fresh.keys()
        np.testing.assert_allclose(sol.forces, fresh_sol.forces, rtol=0, atol=1e-7)
        np.testing.assert_allclose(sol.margins, fresh_sol.margins, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(sol.layout.w, load)
        assert sol.status == fresh_sol.status == "optimal"
        assert sol.residual is not None and sol.residual <= 1e-8 * 100.0
        assert got["headline"] == fresh["headline"]
