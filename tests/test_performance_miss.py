"""The lean interior-point route (docs/design.md §30.7): polish kernel, gate, Solution.

Each lean piece is checked against the general route it shortcuts: the polish kernel
against the general active-set polish on real interior-point answers (exact cones and
pyramids), QuickGate's boundary test against the full gate at its threshold, the
template Solution against :func:`~forcedist.distribution.solver.gated_solution`'s, and
the kept equilibration of ``forcedist.solve`` against a rebuilt solve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st

import forcedist as fd
import forcedist.backends.base as base
from forcedist import polish as pm
from forcedist.distribution.solver import clear_structures

QUAD = PROBLEMS / "quadruped_flat.toml"
MG = 30 * 9.81


def _push(frac: float, theta: float) -> np.ndarray:
    w = fd.load_problem(QUAD).wrench.copy()
    w[:2] += frac * MG * np.array([np.cos(theta), np.sin(theta)])
    return w


def _recorded(cone: str | None, loads: list[np.ndarray]) -> list[tuple]:
    """The (scaled program, x, z) every polish of a Distributor's solves received."""
    seen: list[tuple] = []
    real = base.polish

    def spy(program, x, z):
        seen.append((program, x.copy(), z.copy()))
        return real(program, x, z)

    d = fd.Distributor(fd.load_problem(QUAD).with_cone(cone), fast_path=False, polish="active-set")
    base.polish = spy
    try:
        for w in loads:
            d.solve(wrench=w)
    finally:
        base.polish = real
    return seen


def _general(program, x, z):
    """The general polish (no kernel)."""
    of = pm.PolishKernel.of
    pm.PolishKernel.of = staticmethod(lambda p: None)  # type: ignore[method-assign]
    try:
        return pm.polish(program, x, z)
    finally:
        pm.PolishKernel.of = of  # type: ignore[method-assign]


@pytest.mark.parametrize("cone", [None, "pyramid"])
def test_polish_kernel_equals_the_general_polish(cone):
    """Same acceptance, same point and duals to rounding, on hit and missed loads."""
    loads = [_push(f, th) for f in (0.05, 0.3, 0.38, 0.42) for th in np.linspace(0, 6, 5)]
    seen = _recorded(cone, loads)
    assert seen
    for program, x, z in seen:
        assert pm.PolishKernel.of(program) is not None
        got, want = pm.polish(program, x, z), _general(program, x, z)
        assert (got is None) == (want is None)
        if got is not None:
            np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-11)


def test_polish_kernel_keeps_one_block_set_per_active_set():
    seen = _recorded(None, [_push(0.38, th) for th in np.linspace(0, 6, 12)])
    kernel = pm.PolishKernel.of(seen[-1][0])
    assert kernel is not None and 1 <= len(kernel.sets) <= pm.MAX_KERNEL_SETS
    assert len(kernel.sets) < len(seen)  # active sets repeat: their blocks are reused


@settings(max_examples=ci_examples(200, 40), deadline=None)
@given(seed=st.integers(0, 2**32 - 1), ulps=st.integers(-64, 64), factor=st.floats(0.5, 1.5))
def test_quick_gate_boundary_test_never_passes_what_the_gate_refuses(seed, ulps, factor):
    """Atoms outside their cone by about the gate's threshold: QuickGate ⇒ gate.

    ``factor`` 0.5..1.5 of the threshold distance (both gates pass below about 1, the
    boundary test of QuickGate a little earlier), ``ulps`` steps around it.
    """
    from forcedist.distribution.distributor import Layout
    from forcedist.verify import GATE_RTOL, QuickGate, admissibility

    rng = np.random.default_rng(seed)
    lay = Layout(fd.load_problem(QUAD))
    x = np.zeros(lay.nx)
    for k, a in enumerate(lay.atoms):
        fn = float(10.0 ** rng.uniform(0, 3))
        th = rng.uniform(0, 2 * np.pi)
        x[3 * k : 3 * k + 3] = [a.mu * fn * np.cos(th), a.mu * fn * np.sin(th), fn]
    w = -(np.asarray(lay.G) @ x)
    F = max(np.linalg.norm(w[:3]), np.linalg.norm(w[3:]) / 1.0)
    k = int(rng.integers(len(lay.atoms)))
    a = lay.atoms[k]
    # push atom k out by the threshold distance (plus ``ulps`` steps of it)
    out = factor * GATE_RTOL * F * math.sqrt(1 + a.mu**2)
    for _ in range(abs(ulps)):
        out = float(np.nextafter(out, np.inf if ulps > 0 else 0.0))
    out *= 1.0 + 1e-9 * ulps
    r = math.hypot(x[3 * k], x[3 * k + 1])
    x[3 * k : 3 * k + 2] *= (r + out) / r
    lw = lay.with_wrench(-(np.asarray(lay.G) @ x))
    if QuickGate(lw).passes(x, lw.w):
        assert admissibility(lw, x).passed
    r = math.hypot(x[3 * k], x[3 * k + 1])  # ten thresholds outside: both refuse
    x[3 * k : 3 * k + 2] *= (r + 10.0 * GATE_RTOL * F * math.sqrt(1 + a.mu**2)) / r
    lw = lay.with_wrench(-(np.asarray(lay.G) @ x))
    assert not QuickGate(lw).passes(x, lw.w) and not admissibility(lw, x).passed


def _same_solution(got: fd.Solution, want: fd.Solution) -> None:
    assert got.status == want.status == "optimal"
    assert (got.solver, got.message, got.objective) == (want.solver, want.message, want.objective)
    np.testing.assert_array_equal(got.forces, want.forces)
    np.testing.assert_array_equal(got.equilibrium_duals, want.equilibrium_duals)
    a, b = got.to_dict(), want.to_dict()
    a.pop("solve_time_s"), b.pop("solve_time_s")
    assert a.keys() == b.keys()
    assert repr(a) == repr(b)


@pytest.mark.parametrize("theta", [0.3, 1.9, 4.4])
def test_template_solution_equals_the_gated_solution(theta):
    """The Distributor's lean solver-route Solution is the general route's, field by field."""
    p = fd.load_problem(QUAD)
    lean, plain = (
        fd.Distributor(p, fast_path=False, polish="active-set"),
        fd.Distributor(p, fast_path=False, polish="active-set"),
    )
    plain._solved = None  # the general route: outcome, gate, solution_of
    w = _push(0.38, theta)
    got, want = lean.solve(wrench=w), plain.solve(wrench=w)
    assert "_fill" in got.__dict__ and got.__dict__["_fill"] is not None  # lazy
    _same_solution(got, want)
    assert got.info["admissibility"].passed


@pytest.mark.parametrize("theta", [0.3, 2.5])
def test_one_shot_with_kept_equilibration_equals_a_rebuilt_solve(theta):
    """forcedist.solve of a built problem (kept scaling) against one built from nothing."""
    p = fd.load_problem(QUAD)
    w = _push(0.38, theta)
    prob = p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=w))
    clear_structures()
    first = fd.solve(prob)  # builds and keeps the structure (the general route)
    again = fd.solve(prob)  # kept structure: kept equilibration, template Solution
    assert first.status == again.status == "optimal"
    np.testing.assert_allclose(again.forces, first.forces, rtol=0, atol=1e-9 * MG)
    assert again.info["admissibility"].passed
    dist = fd.Distributor(p, fast_path=False, polish="active-set").solve(wrench=w)
    np.testing.assert_allclose(again.forces, dist.forces, rtol=0, atol=1e-9 * MG)
