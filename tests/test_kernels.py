"""The compiled kernels against the Python routes they replace (docs/design.md §30.8).

With numba installed a Distributor runs the closed form's one-product test and the dual
Newton iteration compiled.  They must decide as the Python routes do (same status, same
route, same Newton steps), give their answers to rounding, certify only what the gate
passes, at loads 1e-3..1e6, lengths 1e-3..1e3 and ``mu`` 1e-3..50 on rank-deficient
stances too, and hand a singular Newton matrix back to the Python iteration.
"""

from __future__ import annotations

import numpy as np
import pytest
import strategies as strat
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st
from test_dual_newton import _loads, _pushes, _stance

import forcedist as fd
from forcedist import dual_newton, kernels
from forcedist.distribution import distributor as distributor_mod
from forcedist.dual_newton import DualNewton
from forcedist.errors import InputError, MissingExtraError
from forcedist.layout import Layout
from forcedist.verify import admissibility

numba = pytest.importorskip("numba", reason="numba (extra [fast]) not installed")

QUAD = PROBLEMS / "quadruped_flat.toml"


def _same_answer(a: fd.Solution, b: fd.Solution, route_a: str, route_b: str) -> None:
    """The compiled answer ``a`` is the Python answer ``b`` to rounding, by the same route."""
    assert (a.status, a.solver, route_a) == (b.status, b.solver, route_b)
    if not a.ok:
        return
    # (closed form: rounding; Newton: two certified points, each within 1e-6 of the optimum)
    peak = float(np.abs(b.forces).max())
    tol = 1e-12 if route_a == "closed-form" else 1e-6
    np.testing.assert_allclose(a.forces, b.forces, rtol=0.0, atol=tol * peak)
    steps_a, steps_b = a.info.get("newton_iterations"), b.info.get("newton_iterations")
    assert (steps_a is None) == (steps_b is None)
    assert steps_a is None or abs(steps_a - steps_b) <= 1  # (rounding: a step either way)
    assert a.layout is not None and admissibility(a.layout, a.x).passed


def test_the_quadruped_takes_every_compiled_route_and_agrees():
    """Loads inside the cones (closed form), pushes of 0.38 and 0.9 of the weight (dual
    Newton; some infeasible) and the same with ``fast_path=False`` (the polish, its
    inside step included): each route is reached and gives the Python route's answer.
    """
    p = fd.load_problem(QUAD)
    loads = _pushes(p, 0.05, 6, 1) + _pushes(p, 0.38, 6, 2) + _pushes(p, 0.9, 4, 3)
    seen: dict[tuple[bool, str], int] = {}
    for fast in (True, False):
        c = fd.Distributor(p, fast_path=fast, compiled=True)
        py = fd.Distributor(p, fast_path=fast, compiled=False)
        assert c._kernel is None or c._kernel._test is not None
        for w in loads:
            a, b = c.solve(wrench=w), py.solve(wrench=w)
            _same_answer(a, b, c.last_route, py.last_route)
            key = (fast, f"{c.last_route}: {a.solver} {a.status}")
            seen[key] = seen.get(key, 0) + 1
    routes = {k[1] for k in seen}
    assert any(r.startswith("closed-form:") for r in routes)
    assert any(r.startswith("dual-newton:") for r in routes)
    assert any("dual Newton polish" in r for r in routes)
    assert any(r.endswith("infeasible") for r in routes), routes


@settings(max_examples=ci_examples(60, 16), deadline=None)
@given(
    kind=st.sampled_from(["ring", "two", "colinear", "apex"]),
    mu=st.sampled_from([1e-3, 0.05, 0.6, 5.0, 50.0]),
    load=st.sampled_from([1e-3, 1.0, 1e6]),
    length=st.sampled_from([1e-3, 1.0, 1e3]),
    seed=st.integers(0, 1000),
    fast=st.booleans(),
)
def test_compiled_and_python_distributors_agree(kind, mu, load, length, seed, fast):
    """Scales, lengths, ``mu`` and rank-deficient ``G``: the same verdicts and answers."""
    base = strat.scale_problem(_stance(kind, mu, seed), load, length)
    c = fd.Distributor(base, fast_path=fast, compiled=True)
    py = fd.Distributor(base, fast_path=fast, compiled=False)
    for w in _loads(base, mu, length, seed):
        a, b = c.solve(wrench=w), py.solve(wrench=w)
        _same_answer(a, b, c.last_route, py.last_route)


def _newton_cases():
    """(DualNewton, load, start) over the four stances, three scales, hit and miss loads."""
    for kind in ("ring", "two", "colinear", "apex"):
        for mu, load, length in ((0.6, 1.0, 1.0), (0.05, 1e6, 1e-3), (5.0, 1e-3, 1e3)):
            base = strat.scale_problem(_stance(kind, mu, 7), load, length)
            lay = Layout(base)
            dn = DualNewton.of(lay)
            assert dn is not None
            Y = fd.Distributor(base, compiled=False).least_norm.Y
            for w in _loads(base, mu, length, 7):
                yield dn, w, Y @ w


def test_the_compiled_iteration_is_the_python_one():
    """Certified answers: the same steps, ``x`` and ``λ`` to rounding; refusals (infeasible
    pulls, diverging duals) refused by both.  Both kinds are reached.
    """
    certified = refused = same_steps = 0
    for dn, w, lam0 in _newton_cases():
        a = dn.solve_one(w, lam0, compiled=True)
        b = dn.solve_one(w, lam0, compiled=False)
        assert (a is None) == (b is None)
        if a is None or b is None:
            refused += 1
            continue
        certified += 1
        # (rounding may cost or save a step where the stopping test is met by a hair)
        assert abs(a.iterations - b.iterations) <= 1
        same_steps += a.iterations == b.iterations
        # (two certified points: each within sqrt(GAP_RTOL) = 1e-6 of the optimum, W-norm)
        scale = float(np.abs(b.x).max())
        np.testing.assert_allclose(a.x, b.x, rtol=0.0, atol=1e-6 * scale)
        # (λ is unique only up to the null space of Gᵀ: two contacts, colinear ones)
        v_a, v_b = dn.G.T @ a.lam, dn.G.T @ b.lam
        np.testing.assert_allclose(v_a, v_b, rtol=0.0, atol=1e-6 * np.abs(v_b).max())
        np.testing.assert_allclose(a.residual, dn.G @ a.x + w, rtol=0, atol=1e-9 * scale)
        assert abs(a.gap) <= dual_newton.GAP_RTOL
    assert certified >= 20 and refused >= 4, (certified, refused)
    assert same_steps >= 0.9 * certified, (same_steps, certified)


def test_a_singular_newton_matrix_goes_to_the_python_iteration(monkeypatch):
    """A Newton matrix that is not positive definite: the compiled step says so, and the
    Python iteration (a least-squares step there) gives the answer instead.
    """
    from forcedist.kernels._dual_newton import _step

    H = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    H[0, 1] = H[1, 0] = 0.5
    g = np.arange(1.0, 7.0)
    step, ok = _step(np.ascontiguousarray(H.reshape(36, 1)), np.ones(1), g)
    assert ok
    np.testing.assert_allclose(step, np.linalg.solve(H, g), rtol=1e-14)
    H[5, 5] = -1.0
    assert not _step(np.ascontiguousarray(H.reshape(36, 1)), np.ones(1), g)[1]
    H[5, 5] = np.nan
    assert not _step(np.ascontiguousarray(H.reshape(36, 1)), np.ones(1), g)[1]

    dn, w, lam0 = next(c for c in _newton_cases() if c[0].solve_one(c[1], c[2]) is not None)
    want = dn.solve_one(w, lam0, compiled=False)
    real = kernels.newton_one()
    calls = []

    def singular(*args):
        calls.append(1)
        _code, *rest = real(*args)
        return (kernels.SINGULAR, *rest)

    monkeypatch.setattr(dual_newton, "newton_one", lambda: singular)
    got = dn.solve_one(w, lam0, compiled=True)
    assert calls and got is not None and want is not None
    np.testing.assert_array_equal(got.x, want.x)


def test_the_compiled_option():
    p = fd.load_problem(QUAD)
    with pytest.raises(InputError) as err:
        fd.Distributor(p, compiled="yes")
    assert err.value.field == "compiled"
    assert fd.Distributor(p).compiled is True  # (numba is installed: this module runs)
    assert fd.Distributor(p, compiled=False)._kernel._test is None


def test_without_numba_or_turned_off(monkeypatch):
    p = fd.load_problem(QUAD)
    monkeypatch.setenv(kernels.ENV, "0")
    assert fd.Distributor(p).compiled is False
    assert fd.Distributor(p, compiled=True).compiled is True  # (asked for: numba is here)
    monkeypatch.delenv(kernels.ENV)
    monkeypatch.setattr(kernels, "available", lambda name: False)
    monkeypatch.setattr(distributor_mod, "available", lambda name: False)
    assert fd.Distributor(p).compiled is False
    with pytest.raises(MissingExtraError) as err:
        fd.Distributor(p, compiled=True)
    assert err.value.extra == "fast" and "forcedist[fast]" in str(err.value)
