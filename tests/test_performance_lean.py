"""The per-call Python of the solver route on Python floats (docs/design.md §30.7).

``DualNewton.solve_one`` (projections, Jacobian blocks and the certificate on Python
floats, one ``[G | I]`` product per evaluation) is checked against the batched numpy
method ``DualNewton.solve`` on stances whose answers hold atoms inside their cones, on
their boundaries and at the apex; ``Scaling._beta`` on floats against its numpy formula,
non-finite and zero loads included; the looser interior-point start against the
independent active-set route.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st
from test_dual_newton import _loads, _stance

import forcedist as fd
from forcedist.distribution import solver as fsolver
from forcedist.distribution.fastpath import LeastNorm
from forcedist.dual_newton import DualNewton
from forcedist.layout import Layout
from forcedist.scaling import BETA_LIMITS, Scaling

QUAD = PROBLEMS / "quadruped_flat.toml"


def _classes(dn: DualNewton, x: np.ndarray) -> set[str]:
    """Where each atom of ``x`` lies: inside its cone, on its boundary, or at the apex."""
    X = x.reshape(-1, 3)
    s = np.hypot(X[:, 0], X[:, 1])
    mu = dn.mu[:, 0]
    size = np.abs(X).max() + 1e-300
    out = set()
    for sk, fn, m in zip(s, X[:, 2], mu, strict=True):
        if max(sk, abs(fn)) <= 1e-12 * size:
            out.add("apex")
        elif abs(sk - m * fn) <= 1e-9 * max(sk, m * fn):
            out.add("boundary")
        else:
            out.add("inside")
    return out


def _compare(p: fd.DistributionProblem, loads: list[np.ndarray]) -> tuple[set[str], int]:
    """solve_one and the batched method from the same start: the same certified optimum.

    Compared where both certify (their stopping tests differ: 1e-11 and 1e-12 of the
    load's scale); returns the kinds of atom those answers hold and their count.
    """
    lay = Layout(p)
    dn = DualNewton.of(lay)
    assert dn is not None and dn.m <= 8
    least = LeastNorm.of(lay)
    W = np.stack(loads, axis=1)
    lam0 = least.duals(W)
    batched = dn.solve(W, lam0)
    seen: set[str] = set()
    compared = 0
    for k, w in enumerate(loads):
        one = dn.solve_one(w, lam0[:, k])
        if one is None or not batched.certified[k]:
            continue
        compared += 1
        xb = batched.X[:, k]
        scale = np.abs(xb).max()
        np.testing.assert_allclose(one.x, xb, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(one.residual, dn.G @ one.x + w, rtol=0, atol=1e-12 * scale)
        # λ is unique only up to the null space of Gᵀ (two contacts, colinear ones)
        zb = dn.G.T @ batched.lam[:, k]
        np.testing.assert_allclose(dn.G.T @ one.lam, zb, rtol=0, atol=1e-8 * np.abs(zb).max())
        seen |= _classes(dn, one.x)
    return seen, compared


@settings(max_examples=ci_examples(60, 12), deadline=None, derandomize=True)
@given(
    kind=st.sampled_from(["ring", "two", "colinear", "apex"]),
    mu=st.sampled_from([1e-3, 0.05, 0.6, 5.0, 50.0]),
    load=st.sampled_from([1e-3, 1.0, 1e6]),
    length=st.sampled_from([1e-3, 1.0, 1e3]),
    seed=st.integers(0, 1000),
)
def test_the_float_route_equals_the_batched_method(kind, mu, load, length, seed):
    """Loads 1e-3..1e6, lengths 1e-3..1e3, mu 1e-3..50, rank-deficient and apex stances:
    where both certify, the same ``x`` (1e-9 of its size) and ``Gᵀλ``.
    """
    p = _stance(kind, mu, seed)
    p = p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=p.wrench * load))
    _compare(p, _loads(p, mu, length, seed))


def test_the_stances_reach_every_kind_of_atom():
    """The draws above really compare answers, with atoms inside, on the boundary and at
    the apex.
    """
    seen: set[str] = set()
    total = 0
    for kind in ("ring", "two", "colinear", "apex"):
        for mu in (0.05, 0.6, 50.0):
            p = _stance(kind, mu, 3)
            kinds, compared = _compare(p, _loads(p, mu, 1.0, 3))
            seen |= kinds
            total += compared
    assert seen == {"inside", "boundary", "apex"}
    assert total >= 40


def _beta_numpy(sc: Scaling, b: np.ndarray, hint: float | None) -> float:
    """``Scaling._beta`` as numpy arrays (the formula the float route must equal)."""
    eb = np.abs(sc.row * b)
    floor = hint / float(sc.col.max()) if hint and sc.col.size else 0.0
    zero = eb[sc.zero_rows]
    top = max(float(zero.max()) if zero.size else 0.0, floor)
    if not (top > 0 and np.isfinite(top)):
        top = max(float(eb.max()) if eb.size else 0.0, floor)
        if not (top > 0 and np.isfinite(top)):
            return 1.0
    return min(max(top, BETA_LIMITS[0]), BETA_LIMITS[1])


_VALUES = st.one_of(
    st.floats(-1e6, 1e6),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e308, np.inf, -np.inf, np.nan]),
)


@settings(max_examples=ci_examples(300, 80), deadline=None, derandomize=True)
@given(
    zero=st.lists(_VALUES, min_size=6, max_size=6),
    rest=st.lists(_VALUES, min_size=1, max_size=6),
    hint=st.sampled_from([None, 0.0, 1.0, 1e-3, 1e9]),
)
def test_beta_on_floats_equals_the_numpy_formula(zero, rest, hint):
    """Zero rows and other rows, zeros, NaN, inf, overflowing products: the same ``β``."""
    p = fd.load_problem(QUAD)
    lay = Layout(p)
    from forcedist.distribution.objectives import get_objective

    prog = get_objective("min_norm").build(lay, {})
    sc = Scaling.of(prog)
    b = np.zeros(prog.A.shape[0])
    zi = np.flatnonzero(sc.zero_rows)
    oi = np.flatnonzero(~sc.zero_rows)
    assert zi.size == 6 and oi.size >= len(rest)
    b[zi] = zero
    b[oi[: len(rest)]] = rest
    other = Scaling(sc.col * 2.0, sc.row * 3.0, sc.beta, sc.cost, sc.zero_rows)
    with np.errstate(over="ignore", invalid="ignore"):
        assert sc._beta(b, hint) == _beta_numpy(sc, b, hint)
        # a record with other factors does not read the kept terms of another
        assert other._beta(b, hint) == _beta_numpy(other, b, hint)


@pytest.mark.parametrize("frac", [0.05, 0.38])
def test_the_loose_start_is_polished_to_the_active_set_answer(frac):
    """At START_GAP the quadruped's loads (inside the cones and pushed out of them) are
    polished by Newton to the active-set route's optimum (1e-9 of the largest force).
    """
    assert fsolver.START_GAP == 1e-5
    p = fd.load_problem(QUAD)
    pol = fd.Distributor(p, fast_path=False)
    act = fd.Distributor(p, fast_path=False, polish="active-set")
    rng = np.random.default_rng(7)
    for th in rng.uniform(0.0, 2 * np.pi, 12):
        w = p.wrench.copy()
        w[:2] += frac * abs(w[2]) * np.array([np.cos(th), np.sin(th)])
        got, want = pol.solve(wrench=w), act.solve(wrench=w)
        assert got.solver == f"clarabel + {fsolver.POLISH_LABEL}"
        assert got.info["solves"] == 1 and got.info["newton_iterations"] <= 3
        assert got.status == want.status == "optimal"
        scale = np.abs(want.forces).max()
        np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-9 * scale)
