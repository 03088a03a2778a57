"""The active-set Newton polish of interior-point answers (forcedist.polish)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import PROBLEMS

import forcedist as fd
from forcedist.backends import get_backend
from forcedist.conic import ProgramBuilder
from forcedist.distribution.objectives import get_objective
from forcedist.layout import Layout
from forcedist.polish import polish
from forcedist.scaling import Scaling


def _kkt(program, x, z) -> float:
    P = program.P + sp.triu(program.P, k=1).T
    return float(np.abs(P @ x + program.q + program.A.T @ z).max())


@pytest.mark.parametrize(
    "name",
    ["quadruped_flat", "humanoid_double_support", "three_finger_grasp", "hexapod_tripod_slope"],
)
def test_polished_answer_is_a_kkt_point_of_the_whole_program(name):
    problem = fd.load_problem(PROBLEMS / f"{name}.toml")
    prog = get_objective("min_norm").build(Layout(problem), {})
    scaled = Scaling.of(prog).apply(prog)
    raw = get_backend()._solve(scaled)
    out = polish(scaled, raw.x, raw.z)
    assert out is not None
    x, z = out
    assert _kkt(scaled, x, z) <= 1e-10
    s = scaled.b - scaled.A @ x
    assert np.abs(s[:6]).max() <= 1e-12  # equilibrium rows exactly
    assert float(s @ z) == pytest.approx(0.0, abs=1e-10)  # complementarity


def test_track_of_a_point_on_the_cone_boundary_returns_it_exactly():
    """The reference lies on a friction cone: the constraint is active with a zero
    multiplier, where an interior-point answer is accurate only to sqrt(gap).
    """
    problem = fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml")
    base = fd.solve(problem, objective="min_friction")  # every foot at its cone's edge
    on_edge = problem.replace(
        contacts=tuple(dataclasses.replace(c, mu=base.mu_required) for c in problem.contacts)
    )
    tracked = fd.solve(on_edge, objective="track", reference=base.forces)
    assert tracked.status == "optimal"
    scale = float(np.linalg.norm(problem.wrench))
    assert np.abs(tracked.forces - base.forces).max() <= 1e-9 * scale


def test_a_wrongly_held_constraint_is_released():
    """Duals that claim the bound x0 <= 0 is active, where the minimiser is inside.

    Held, the bound gets a multiplier of the wrong sign (-1); the polish releases it and
    returns the true minimiser with a zero multiplier, never the point on the bound.
    """
    b = ProgramBuilder(2)
    b.add("nonneg", np.array([[1.0, 0.0]]), np.array([0.0]))  # x0 <= 0
    prog = b.build(np.eye(2), np.array([1.0, 0.0]))  # minimiser x = (-1, 0), inside
    x = np.array([0.0, 0.0])
    z = np.array([5.0])  # says: active, with a multiplier of 5
    out = polish(prog, x, z)
    assert out is not None
    np.testing.assert_allclose(out[0], [-1.0, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(out[1], [0.0], rtol=0, atol=1e-15)
    raw = get_backend().solve(prog)
    np.testing.assert_allclose(raw.x, [-1.0, 0.0], atol=1e-9)


def test_a_wrong_active_set_is_refused():
    """Duals that say the bound x0 <= 0 is free, where the minimiser lies on it.

    Free, Newton goes to the unconstrained minimiser (1, 0), which breaks the bound: no
    multiplier has the wrong sign to release, so the solver's own answer stands.
    """
    b = ProgramBuilder(2)
    b.add("nonneg", np.array([[1.0, 0.0]]), np.array([0.0]))  # x0 <= 0
    prog = b.build(np.eye(2), np.array([-1.0, 0.0]))  # minimiser x = (0, 0), on the bound
    assert polish(prog, np.array([-0.5, 0.0]), np.array([0.0])) is None


def test_a_linear_program_is_polished_to_its_vertex():
    """min x0 + x1 over x0 >= 1, x1 >= 2: an interior-point answer a little inside."""
    b = ProgramBuilder(2)
    b.add("nonneg", -np.eye(2), -np.array([1.0, 2.0]))
    prog = b.build(None, np.array([1.0, 1.0]))
    out = polish(prog, np.array([1.0 + 1e-7, 2.0 + 3e-8]), np.array([1.0, 1.0]))
    assert out is not None
    np.testing.assert_allclose(out[0], [1.0, 2.0], rtol=0, atol=1e-15)


def test_a_step_whose_norm_overflows_is_refused_quietly(monkeypatch):
    """A near-singular KKT matrix can give a Newton step of ~1e200 (seen in the fuzz, on a
    min_peak stance and a colinear min_friction one): its squared norm overflows, the
    polish refuses the step, and no numpy RuntimeWarning reaches the caller (with warnings
    as errors it would be a foreign exception).  The solve then keeps the interior-point
    answer, verified by the gate.
    """
    import warnings

    from forcedist import polish as polish_module

    real = polish_module.lapack.dgesv
    calls = []

    def huge(K, rhs):
        lu, piv, step, info = real(K, rhs)
        calls.append(info)
        return lu, piv, np.full_like(step, 1e200), 0

    monkeypatch.setattr(polish_module.lapack, "dgesv", huge)
    p = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = fd.solve(p, objective="max_margin")
    assert calls  # (the polish's Newton step was taken, and refused)
    assert sol.status == "optimal"
    assert sol.info["admissibility"].passed


@pytest.mark.parametrize("objective", ["feasible", "min_norm", "max_margin"])
def test_a_cone_at_its_apex_in_the_polish_raises_no_warning(objective):
    """The 10,000-problem fuzz's single contact under the centre of mass (mu = 1e-6, a
    normal with a subnormal component, fn_max below the weight): the polish met a cone
    whose tail norm was about 0 and divided by it (numpy's overflow warning reached the
    caller).  The step is refused quietly, and the answer is the physics: infeasible, as
    one contact of at most 165.5 N cannot carry 276 N.
    """
    import warnings

    c = fd.PointContact(
        name="c0",
        position=np.array([-0.26642001, -0.52895227, 0.0]),
        normal=np.array([-0.0, -5e-324, 1.0]),
        mu=1e-6,
        fn_min=2.7591575087188898,
        fn_max=165.54945052313337,
    )
    body = fd.Body(mass=28.125968488469823, com=np.array([-0.26642001, -0.52895227, 0.77546719]))
    p = fd.DistributionProblem(contacts=(c,), body=body)
    assert 9.81 * body.mass > c.fn_max
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = fd.solve(p, objective=objective)
    assert sol.status == "infeasible"
