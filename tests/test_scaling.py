"""The equilibration every program passes through before a solver (forcedist.scaling)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import PROBLEMS, random_problem

import forcedist as fd
from forcedist.backends import get_backend
from forcedist.conic import ProgramBuilder
from forcedist.distribution.objectives import get_objective
from forcedist.layout import Layout
from forcedist.scaling import Scaling

FILES = ["quadruped_flat.toml", "humanoid_double_support.toml", "three_finger_grasp.toml"]


def _stance(seed: int, **kw) -> fd.DistributionProblem:
    """A feasible shipped problem (the seed picks which)."""
    return fd.load_problem(PROBLEMS / FILES[seed % len(FILES)])


def _program(problem: fd.DistributionProblem, objective: str = "min_norm"):
    layout = Layout(problem)
    obj = get_objective(objective)
    return layout, obj.build(layout, {})


def _kkt_residual(program, x: np.ndarray, z: np.ndarray) -> float:
    """``||P x + q + Aᵀ z||`` with the full symmetric ``P``."""
    P = program.P + sp.triu(program.P, k=1).T
    return float(np.linalg.norm(P @ x + program.q + program.A.T @ z))


def test_soc_rows_share_one_factor_and_factors_are_bounded():
    _, prog = _program(_stance(3, kinds=("soft_finger",)))
    sc = Scaling.of(prog)
    row = 0
    for c in prog.cones:
        block = sc.row[row : row + c.dim]
        if c.kind in ("soc", "pow3"):
            assert np.ptp(block) == 0.0
        row += c.dim
    assert np.all(sc.row > 0) and np.all(sc.col > 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scaled_and_unscaled_solves_agree_and_duals_map_back(seed):
    """The scaled program's answer, mapped back, is the original program's: same x and
    objective, and its duals satisfy the original KKT stationarity.
    """
    _, prog = _program(_stance(seed, kinds=("point", "surface")))
    clarabel = get_backend("clarabel")
    plain = clarabel._solve(prog)
    scaled = clarabel.solve(prog)
    assert plain.status == scaled.status == "optimal"
    scale = np.abs(prog.b).max()
    # both at the solver's default gap (1e-10): forces agree to about sqrt(gap)
    assert np.abs(plain.x - scaled.x).max() <= 1e-4 * scale
    assert scaled.objective == pytest.approx(plain.objective, rel=1e-7)
    assert _kkt_residual(prog, scaled.x, scaled.z) <= 1e-6 * scale


@pytest.mark.parametrize("factor", [1e-3, 1e6])
def test_a_scaled_load_reaches_the_solver_as_the_same_numbers(factor):
    """Loads × a: the equilibrated data is identical, so the answer is exactly × a."""
    problem = _stance(0)
    _, prog = _program(problem)
    body = problem.body
    big = problem.replace(
        body=fd.Body(
            mass=body.mass * factor, com=body.com, wrench=body.wrench * factor, gravity=body.gravity
        )
    )
    _, prog_big = _program(big)
    a, b = Scaling.of(prog), Scaling.of(prog_big)
    assert b.beta == pytest.approx(a.beta * factor, rel=1e-12)
    np.testing.assert_allclose(b.apply(prog_big).b, a.apply(prog).b, rtol=1e-12, atol=1e-15)
    x = get_backend().solve(prog).x
    x_big = get_backend().solve(prog_big).x
    np.testing.assert_allclose(x_big / factor, x, rtol=1e-9, atol=1e-9 * np.abs(x).max())


def test_persistent_solver_follows_a_load_change_of_a_million():
    """A persistent solver keeps D, E; a new right-hand side refreshes β only."""
    _, prog = _program(_stance(3))
    solver = get_backend().persistent(prog)
    first = solver.solve()
    b = prog.b.copy()
    b[:6] *= 1e6
    solver.update_values(b=b)
    again = solver.solve()
    fresh = get_backend().solve(type(prog)(prog.P, prog.q, prog.A, b, prog.cones))
    assert again.status == fresh.status == "optimal"
    np.testing.assert_allclose(again.x, fresh.x, rtol=1e-8, atol=1e-9 * np.abs(fresh.x).max())
    np.testing.assert_allclose(again.x / 1e6, first.x, rtol=1e-7, atol=1e-8 * np.abs(first.x).max())


def test_shifted_program_keeps_its_magnitude():
    """A program shifted to its own optimum has zero equilibrium rows; its stated scale
    keeps the equilibration sane (track re-solves at the reference).
    """
    problem = random_problem(1852)
    layout, prog = _program(problem)
    x = get_backend().solve(prog).x
    shifted = prog.shifted(x[: layout.nx])
    assert shifted.scale is not None and shifted.scale >= np.abs(x).max()
    again = get_backend().solve(shifted)
    assert again.status == "optimal"
    assert np.abs(again.x).max() <= 1e-6 * np.abs(x).max()


def test_empty_program_right_hand_side_falls_back_to_unit_scale():
    b = ProgramBuilder(2)
    b.add("nonneg", np.eye(2), np.zeros(2))
    prog = b.build(np.eye(2), np.array([1.0, -1.0]))
    sc = Scaling.of(prog)
    assert sc.beta == 1.0
    raw = get_backend().solve(prog)
    assert raw.status == "optimal"
    np.testing.assert_allclose(raw.x, [-1.0, 0.0], atol=1e-8)


def test_persistent_solver_refits_its_factors_to_new_matrix_values():
    """New ``A`` values get new ``D``, ``E`` (fitted to those values, not the first ones):
    the persistent answer equals a fresh equilibrated solve.
    """
    _, prog = _program(_stance(1))
    solver = get_backend().persistent(prog)
    solver.solve()
    A = sp.csc_matrix(prog.A, copy=True)
    A.data = A.data * np.linspace(0.2, 5.0, A.nnz)
    solver.update_values(A=A.data)
    again = solver.solve()
    new = type(prog)(prog.P, prog.q, A, prog.b, prog.cones)
    fresh = get_backend().solve(new)
    assert again.status == fresh.status
    if fresh.x is not None:
        np.testing.assert_allclose(again.x, fresh.x, rtol=1e-8, atol=1e-9 * np.abs(fresh.x).max())
    sc = Scaling.of(new)
    np.testing.assert_array_equal(solver._scaling.col, sc.col)
    np.testing.assert_array_equal(solver._scaling.row, sc.row)


def test_uniform_scaling_keeps_only_the_load_and_cost_factors():
    _, prog = _program(_stance(0))
    uni = Scaling.uniform(prog)
    assert np.all(uni.col == 1.0) and np.all(uni.row == 1.0)
    assert float(np.abs(uni.apply(prog).b[uni.zero_rows]).max()) <= 1.0 + 1e-12
    backend = get_backend()
    scaled = uni.apply(prog)
    raw = uni.unscale(backend._solve(scaled))
    ref = backend.solve(prog)
    assert raw.status == ref.status == "optimal"
    np.testing.assert_allclose(raw.x, ref.x, atol=1e-6 * np.abs(ref.x).max())


class _FirstInaccurate(type(get_backend())):  # type: ignore[misc]
    """Clarabel whose first answer of every program is a reduced-accuracy one without
    duals (so that nothing polishes it).
    """

    def __init__(self) -> None:
        super().__init__(None)
        self.calls = 0

    def _solve(self, program):
        self.calls += 1
        raw = super()._solve(program)
        if self.calls % 2 == 1 and raw.status == "optimal":
            return dataclasses.replace(
                raw,
                status="inaccurate",
                claimed="optimal",
                x=raw.x * 1.001,
                z=None,
                message="AlmostSolved",
            )
        return raw


def test_a_reduced_accuracy_answer_is_solved_again_under_the_uniform_scaling():
    """Backend.solve: an ``inaccurate`` answer of the Ruiz-scaled program is replaced by the
    full-accuracy answer of the same program under ``Scaling.uniform``.
    """
    _, prog = _program(_stance(0))
    backend = _FirstInaccurate()
    raw = backend.solve(prog)
    ref = get_backend().solve(prog)
    assert backend.calls == 2
    assert raw.status == "optimal"
    np.testing.assert_allclose(raw.x, ref.x, atol=1e-6 * np.abs(ref.x).max())


def test_kept_entry_orderings_equal_a_fresh_build():
    """A pattern seen before (values changed, or the pattern edited in place) gives the
    entries a fresh build gives: the kept orderings are matched entry for entry.
    """
    import scipy.sparse as sp

    from forcedist import scaling as sc

    rng = np.random.default_rng(3)
    M = sp.random(40, 30, density=0.2, format="csc", random_state=4)
    for symmetric in (False, True):
        sc._PATTERNS.clear()
        sc._Entries.of(M, symmetric)  # kept
        N = M.copy()
        N.data = rng.normal(size=N.data.shape)
        got = sc._Entries.of(N, symmetric)  # from the kept orderings
        sc._PATTERNS.clear()
        want = sc._Entries.of(N, symmetric)
        for f in ("rows", "cols", "values", "col_keys", "col_starts", "by_row", "row_keys"):
            np.testing.assert_array_equal(getattr(got, f), getattr(want, f))
        # the same arrays edited in place: another pattern, not the kept one
        sc._Entries.of(N, symmetric)
        N.indices[:] = N.indices[::-1].copy()
        got = sc._Entries.of(N, symmetric)
        sc._PATTERNS.clear()
        want = sc._Entries.of(N, symmetric)
        np.testing.assert_array_equal(got.rows, want.rows)
        np.testing.assert_array_equal(got.values, want.values)


def test_copies_with_another_magnitude_hint_recompute_their_beta_terms():
    """``Scaling.of`` and ``with_rhs`` copies share the kept ``β`` terms; a copy asked with
    another program magnitude (``scale``) recomputes them: ``β`` as a fresh record's.
    """
    p = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    prog = get_objective("min_norm").build(Layout(p), {})
    sc = Scaling.of(prog)
    for hint in (None, 1.0, 1e9, 3.0):
        shifted = dataclasses.replace(prog, scale=hint)
        copy = sc.with_rhs(shifted)
        fresh = Scaling(sc.col, sc.row, 1.0, 1.0, sc.zero_rows)
        assert copy.beta == fresh._beta(shifted.b, hint)
        assert sc._beta(prog.b, hint) == fresh._beta(prog.b, hint)
