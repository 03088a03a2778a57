"""The compiled kernels against the Python routes they replace (docs/design.md §30.8).

With numba installed a Distributor runs the closed form's one-product test and the dual
Newton iteration compiled.  They must decide as the Python routes do (same status, same
route and Newton steps but where dual Newton stalls and rounding decides), keep every
threshold and check of the Python code, give their answers to rounding, certify only
what the gate passes, at loads 1e-3..1e6, lengths 1e-3..1e3 and ``mu`` 1e-3..50 on rank-deficient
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


def _same_answer(
    a: fd.Solution, b: fd.Solution, route_a: str, route_b: str, strict: bool = True
) -> None:
    """The compiled answer ``a`` is the Python answer ``b`` to rounding, by the same route.

    ``strict=False``: where dual Newton stalls (``mu`` 1e-3 on the apex stance: the residual
    flat for a dozen line searches), the Python iteration's own step count moves by several
    and its 30-step limit is met or not with ``λ0`` moved by an ulp, so the routes may then
    differ between dual Newton and the solver, and the step counts by more than one; the
    statuses, the closed form's verdicts and the answers (two verified optima) may not.
    """
    assert a.status == b.status
    newton_or_solver = {route_a, route_b} <= {"dual-newton", "solver"}
    if strict or not newton_or_solver:
        assert (a.solver, route_a) == (b.solver, route_b)
    if not a.ok:
        return
    # (closed form: rounding; Newton: two certified points, each within 1e-6 of the optimum)
    peak = float(np.abs(b.forces).max())
    tol = 1e-12 if route_a == route_b == "closed-form" else 1e-6
    np.testing.assert_allclose(a.forces, b.forces, rtol=0.0, atol=tol * peak)
    steps_a, steps_b = a.info.get("newton_iterations"), b.info.get("newton_iterations")
    if route_a == route_b:
        assert (steps_a is None) == (steps_b is None)
    if strict:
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
@given(**strat.DEGENERATE_STANCES, fast=st.booleans())
def test_compiled_and_python_distributors_agree(kind, mu, load, length, seed, fast):
    """Scales, lengths, ``mu`` and rank-deficient ``G``: the same verdicts and answers."""
    base = strat.scale_problem(_stance(kind, mu, seed), load, length)
    c = fd.Distributor(base, fast_path=fast, compiled=True)
    py = fd.Distributor(base, fast_path=fast, compiled=False)
    for w in _loads(base, mu, length, seed):
        a, b = c.solve(wrench=w), py.solve(wrench=w)
        _same_answer(a, b, c.last_route, py.last_route, strict=False)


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
    for off in ("0", "false", "Off", " no "):
        monkeypatch.setenv(kernels.ENV, off)
        assert fd.Distributor(p).compiled is False
    monkeypatch.setenv(kernels.ENV, "1")
    assert fd.Distributor(p).compiled is True
    monkeypatch.setenv(kernels.ENV, "0")
    assert fd.Distributor(p, compiled=True).compiled is True  # (asked for: numba is here)
    monkeypatch.delenv(kernels.ENV)
    monkeypatch.setattr(kernels, "available", lambda name: False)
    monkeypatch.setattr(distributor_mod, "available", lambda name: False)
    assert fd.Distributor(p).compiled is False
    with pytest.raises(MissingExtraError) as err:
        fd.Distributor(p, compiled=True)
    assert err.value.extra == "fast" and "forcedist[fast]" in str(err.value)


# -- the compiled closed-form test on synthetic inputs, one test at a time ------------------
#
# The stance-level tests above cannot tell a dropped or loosened test from a kept one where
# another test refuses the same points (the program's and the gate's cones coincide on
# exact cones; the balance test and the gate's residual tests refuse the same unbalanced
# loads).  Here ``x = Kn w`` and ``Y = S x`` are chosen so that each test alone decides.

_EPS = float(np.finfo(float).eps)


def _fused_case(m: int = 3, k: int = 1, dg: float = 0.0, dm: float = 0.0):
    """``(Kn, S)`` of ``m`` cones, the program's ``k`` first: cone 0's tail and head are
    ``w0`` and ``w2``, the last cone's ``w3`` and ``w5``, the others ``(0, 0, w2)``;
    ``G x = -w`` but for ``-dg w2`` (force) and ``-dm w5`` (moment) off (``w1 = w4 = 0``).
    """
    assert 1 <= k <= m
    nv = 3 * m
    Kn = np.zeros((nv, 6))
    Kn[0, 0] = 1.0
    for a in range(m - 1):
        Kn[3 * a + 2, 2] = 1.0
    Kn[3 * (m - 1), 3] = Kn[3 * (m - 1) + 2, 5] = 1.0
    G = np.zeros((6, nv))
    G[0, 0] = -1.0
    G[2, 2] = -(1.0 + dg)
    for a in range(1, m - 1):  # (the middle heads copy w2 too: take them out of G x)
        G[2, 3 * a + 2] = 0.0
    G[3, 3 * (m - 1)] = -1.0
    G[5, 3 * (m - 1) + 2] = -(1.0 + dm)
    S = np.vstack([G, np.eye(nv)])  # (tail, tail, head) per cone, in x's order; no forces
    return np.ascontiguousarray(Kn), np.ascontiguousarray(S)


def _fused_prm(m=3, k=1, E=0.5, C=0.0, clear=1e-8, top=1.0, L=1.0, implied=0.0, nv=9):
    return np.array(
        [m, k, 1.0 + 4.0 * _EPS, 1.0 + 16.0 * _EPS, E, C, clear, 1e-11, top, L, implied,
         2.0 * (nv + 2) * _EPS, 1.0, 1.0, 1e-8, 1e-12]
    )  # fmt: skip


def _fused_code(w, m=3, k=1, dg=0.0, dm=0.0, **prm):
    from forcedist.kernels._closed_form import N_PARAMS, fused_test

    Kn, S = _fused_case(m, k, dg, dm)
    p = _fused_prm(m=m, k=k, nv=3 * m, **prm)
    assert p.shape == (N_PARAMS,)
    code, x, _ = fused_test(Kn, S, np.array(w, dtype=float), p)
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(x, Kn @ np.array(w, dtype=float))
    return code


def test_the_compiled_closed_form_test_keeps_each_threshold():
    """Each test of the fused form decides alone, at its own threshold (``solver.py``'s
    ``ClosedFormKernel.solve`` and ``QuickGate.residual_tolerance``), and ``prm``'s slots
    are read where ``ClosedFormKernel._constants`` writes them.
    """
    A, U, M = kernels.ACCEPT, kernels.UNDECIDED, kernels.CLEAR_MISS
    inside = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0]
    assert _fused_code(inside) == A
    # the program's cone: h - |t| (1 + 4 eps) >= E + C ||x||; a clear miss is final
    assert _fused_code([0.49, 0, 1, 0, 0, 1]) == A
    assert _fused_code([0.5, 0, 1, 0, 0, 1]) == U  # (accepted without the 1 + 4 eps)
    assert _fused_code([0.5 * (1 + 1e-9), 0, 1, 0, 0, 1]) == U
    assert _fused_code([0.9, 0, 1, 0, 0, 1]) == M
    assert _fused_code([0.9, 0, 1, 0, 0, 1], clear=1.0) == U  # (clear: slot 6)
    assert _fused_code([0.45, 0, 1, 0, 0, 1], C=0.05 / np.sqrt(3.2025)) == U  # (C: slot 5)
    assert _fused_code([0.45, 0, 1, 0, 0, 1], C=0.04 / np.sqrt(3.2025)) == A
    # the gate's cones against the same threshold, never a clear miss; the last of many
    # (more than SMALL_CONES: the compiled route tests every one)
    for m in (3, 40):
        assert _fused_code([0, 0, 1, 0.49, 0, 1], m=m) == A
        assert _fused_code([0, 0, 1, 0.5, 0, 1], m=m) == U
        assert _fused_code([0, 0, 1, 0.9, 0, 1], m=m) == U
        assert _fused_code([0, 0, 1, 0.9, 0, 1], m=m, k=m) == M  # (a program cone there)
    # the balance test: ||r|| <= 1e-11 (||w|| + ||G|| ||x||), the gate's (1e-8 F) passing
    assert _fused_code(inside, dg=1e-12) == A
    assert _fused_code(inside, dg=1e-10) == U
    assert _fused_code(inside, dm=1e-10) == U
    assert _fused_code(inside, dg=1e-7, top=1e6) == U  # (and ||G||: slot 8)
    assert _fused_code(inside, dg=1e-9, top=1e6) == A
    # the gate's residual tests (the balance test passing: a large ||G||), force and moment
    assert _fused_code(inside, dg=5e-9, top=1e6) == A
    assert _fused_code(inside, dg=2e-8, top=1e6) == U
    assert _fused_code(inside, dm=2e-8, top=1e6) == U
    assert _fused_code(inside, dm=2e-8, top=1e6, L=10.0) == A  # (the length: slot 9 ...)
    assert _fused_code(inside, dm=2e-7, top=1e6, L=10.0) == U  # (... tol 1e-8 F L)
    w10 = [0.0, 0.0, 1.0, 0.0, 0.0, 10.0]  # (F = |w_M| / L = |w_F|)
    assert _fused_code(w10, dm=5e-9, top=1e6, L=10.0) == A
    assert _fused_code(w10, dm=2e-8, top=1e6, L=10.0) == U
    # the load scale: implied (slot 10) raises F; zero or non-finite F defers
    assert _fused_code(inside, dg=1e-7, top=1e6, implied=100.0) == A
    assert _fused_code(inside, dg=1e-7, top=1e6, implied=1.0) == U
    assert _fused_code(np.zeros(6), E=0.0) == U
    for bad in (np.nan, np.inf, -np.inf):
        w = list(inside)
        w[2] = bad
        assert _fused_code(w) != A
        assert _fused_code(w, E=0.0) != A


# -- the compiled certificate of dual Newton, one check at a time --------------------------
#
# x(λ) is the exact projection, so both checks of the certificate hold by construction and
# no stance-level test reaches them.  Here the projection is made wrong on purpose (an
# atom's 1 / (1 + mu²) off by a relative delta) and the load is w = -G x(λ): the stopping
# test passes at once and the certificate alone decides, in both iterations.


def _cert_case():
    from test_dual_newton import _stance

    base = _stance("ring", 0.6, 7)
    dn = DualNewton.of(Layout(base))
    assert dn is not None
    w = base.wrench.copy()
    w[0] += 0.5 * abs(w[2])
    w[5] += 0.1 * abs(w[2])
    lam = dn.solve_one(w, fd.Distributor(base, compiled=False).least_norm.Y @ w).lam
    return dn, dual_newton._one_of(dn), lam


def _corrupt(one, deltas):
    bad = dual_newton._One.__new__(dual_newton._One)
    bad.__dict__.update(one.__dict__)
    bad.atoms = [
        (a[0], a[1] * (1.0 + d), a[2], a[3]) for a, d in zip(one.atoms, deltas, strict=True)
    ]
    bad.atom_array = np.array(bad.atoms, dtype=float).reshape(-1, 4)
    bad.h_inside = None
    return bad


def _certified(dn, one, lam, deltas):
    """Both iterations on the corrupted projection at ``λ``: (compiled, Python, gap, dual)."""
    bad = _corrupt(one, deltas)
    V, X, *_ = dual_newton._one_at(bad, lam, [0.0] * 6)
    V, X = np.array(V).reshape(-1, 3), np.array(X).reshape(-1, 3)
    c = np.array([a[2] for a in bad.atoms])[:, None]
    Z = 2.0 * c * (X - V)
    gap = float((X * Z).sum() / (c[:, 0] * (X * X).sum(axis=1)).sum())
    mu = np.array([a[0] for a in bad.atoms])
    size = np.linalg.norm(Z, axis=1) + 2.0 * c[:, 0] * np.linalg.norm(X, axis=1)
    dual = float(((mu * np.hypot(Z[:, 0], Z[:, 1]) - Z[:, 2]) / size).max())
    w = -(dn.G @ X.ravel())
    dn.__dict__["_one"] = bad
    try:
        got = [dn.solve_one(w, lam.copy(), compiled=flag) for flag in (True, False)]
    finally:
        dn.__dict__["_one"] = one
    return got[0], got[1], gap, dual


def test_the_compiled_certificate_keeps_each_check():
    dn, one, lam = _cert_case()
    m = len(one.atoms)
    V, X, *_ = dual_newton._one_at(one, lam, [0.0] * 6)
    moved = np.abs(np.array(X) - np.array(V)).reshape(-1, 3).max(axis=1)
    ray = [i for i in range(m) if moved[i] > 0.0 and max(map(abs, X[3 * i : 3 * i + 3])) > 0]
    assert len(ray) >= 2  # (two atoms on their boundary rays)
    zero = [0.0] * m

    def at(pairs):
        d = list(zero)
        for i, v in pairs:
            d[i] = v
        return d

    a, b, gap, dual = _certified(dn, one, lam, zero)  # exact: certified by both at once
    assert a is not None and b is not None and a.iterations == b.iterations == 0
    a, b, gap, dual = _certified(dn, one, lam, at([(ray[0], 1e-12)]))  # rounding-sized
    assert a is not None and b is not None and abs(gap) < dual_newton.GAP_RTOL
    # complementarity alone fails (the multipliers in their cones)
    a, b, gap, dual = _certified(dn, one, lam, at([(ray[0], 1e-10)]))
    assert 1e-12 < abs(gap) < 1e-9 and dual < 1e-12
    assert a is None and b is None
    # the dual cones alone fail: two atoms' errors cancel in the gap
    g0 = _certified(dn, one, lam, at([(ray[0], 1e-8)]))[2]
    g1 = _certified(dn, one, lam, at([(ray[1], 1e-8)]))[2]
    a, b, gap, dual = _certified(dn, one, lam, at([(ray[0], -1e-7), (ray[1], 1e-7 * g0 / g1)]))
    assert abs(gap) < 0.1 * dual_newton.GAP_RTOL and 1e-8 < dual < 1e-6
    assert a is None and b is None
    # no force at all (p = 0): refused by both
    assert dn.solve_one(np.zeros(6), np.zeros(6), compiled=True) is None
    assert dn.solve_one(np.zeros(6), np.zeros(6), compiled=False) is None


def test_a_numba_that_does_not_import_leaves_the_python_kernels(tmp_path):
    """numba found but refusing to import (built for an older NumPy): a default
    Distributor runs the Python kernels rather than failing to construct.
    """
    import os
    import subprocess
    import sys
    from pathlib import Path

    fake = tmp_path / "numba"
    fake.mkdir()
    (fake / "__init__.py").write_text('raise ImportError("Numba needs NumPy 2.2 or less")\n')
    src = str(Path(fd.__file__).resolve().parents[1])
    path = os.pathsep.join([str(tmp_path), src, os.environ.get("PYTHONPATH", "")])
    code = (
        "import forcedist as fd\n"
        f"p = fd.load_problem({str(QUAD)!r})\n"
        "d = fd.Distributor(p)\n"
        "assert d.compiled is False and d._kernel._test is None\n"
        "assert d.solve(wrench=p.wrench).status == 'optimal'\n"
        "print('ok')\n"
    )
    env = {**os.environ, "PYTHONPATH": path}
    env.pop(kernels.ENV, None)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_kernels_compile_without_a_writable_cache(tmp_path):
    """Where numba finds no cache directory it can write (a read-only installation and
    home: here no cache locator at all), the kernels compile per process and run.
    """
    import os
    import subprocess
    import sys

    (tmp_path / "nolocator.py").write_text(
        "class Never:\n"
        "    @classmethod\n"
        "    def from_function(cls, py_func, path):\n"
        "        return None\n"
    )
    code = (
        "import forcedist as fd\n"
        f"p = fd.load_problem({str(QUAD)!r})\n"
        "d = fd.Distributor(p, compiled=True)\n"
        "s = d.solve(wrench=p.wrench)\n"
        "assert d._kernel._test is not None and d.last_route == 'closed-form'\n"
        "assert s.status == 'optimal'\n"
        "w = p.wrench.copy(); w[0] += 0.38 * abs(w[2])\n"
        "assert d.solve(wrench=w).status == 'optimal' and d.last_route == 'dual-newton'\n"
        "print('ok')\n"
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
        "NUMBA_CACHE_LOCATOR_CLASSES": "nolocator.Never",
    }
    env.pop(kernels.ENV, None)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
