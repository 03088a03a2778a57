"""The verification gate and the statuses of distribution problems (issue #11).

Every check here is written from the problem data (world coordinates, docs/design.md §3–§4), not
from the library's own gate, except where the gate itself is the subject.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import time

import numpy as np
import pytest
from checks import certificate_ok
from conftest import PROBLEMS, random_problem

import forcedist as fd
from forcedist.backends import RawResult, get_backend
from forcedist.backends import clarabel_backend as cb
from forcedist.verify import GATE_RTOL, admissibility

fsolve = importlib.import_module("forcedist.distribution.solver")  # the gate lives here
OBJECTIVES = ("min_norm", "feasible", "min_peak", "max_force_margin", "max_margin")


# ----- an independent check ------------------------------------------------------------
def scales(problem: fd.DistributionProblem) -> tuple[float, float]:
    """``(F, L)`` from the problem data: the gate's definitions, written out again."""
    o = problem.reference_point
    pts = [
        p for c in problem.contacts for p in (c.vertices if c.type == "surface" else [c.position])
    ]
    L = max(float(np.linalg.norm(np.asarray(p) - o)) for p in pts)
    L = max([L] + [c.torsion for c in problem.contacts if c.type == "soft_finger"]) or 1.0
    w = problem.wrench
    F = max(
        [float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:])) / L]
        + [c.fn_min for c in problem.contacts]
    )
    return F, L


def independent_violations(
    problem: fd.DistributionProblem, sol: fd.Solution, mu: np.ndarray | None = None
) -> dict[str, float]:
    """Relative equilibrium, cone and bound violations of ``sol.forces``/``sol.moments``
    (surfaces: also every vertex force is pushing, from the centre of pressure).
    """
    F, L = scales(problem)
    o = problem.reference_point
    w = problem.wrench
    force = sol.forces.sum(axis=0) + w[:3]
    moment = w[3:].copy()
    cone = bound = 0.0
    for i, (c, f, m) in enumerate(zip(problem.contacts, sol.forces, sol.moments, strict=True)):
        moment += np.cross(c.position - o, f) + m
        mu_i = c.mu if mu is None else mu[i]
        fn = float(f @ c.normal)
        ft = float(np.linalg.norm(f - fn * c.normal))
        if c.type == "soft_finger":
            tors = float(m @ c.normal)
            ft = math.hypot(ft, mu_i * tors / c.torsion)
        # distance of (ft, fn) to the cone of half-angle atan(mu)
        a = math.atan(mu_i)
        if ft > mu_i * fn:  # outside: to the apex (polar cone) or to the boundary ray
            polar = mu_i * ft <= -fn
            cone = max(cone, math.hypot(ft, fn) if polar else ft * math.cos(a) - fn * math.sin(a))
        bound = max(bound, (c.fn_min - fn) / max(F, c.fn_min), (fn - c.fn_max) / max(F, c.fn_max))
    return {
        "force": float(np.linalg.norm(force)) / F,
        "moment": float(np.linalg.norm(moment)) / (L * F),
        "cone": cone / F,
        "bounds": bound,
    }


def vertex_normal_forces(sol: fd.Solution) -> np.ndarray:
    """Normal force of every atom (surface vertex) of an optimal answer [N]."""
    layout, x = sol.layout, sol.x
    return np.array([float(layout.local(k, x)[2]) for k in range(len(layout.atoms))])


def with_mu(problem: fd.DistributionProblem, mu: float) -> fd.DistributionProblem:
    return problem.replace(contacts=tuple(dataclasses.replace(c, mu=mu) for c in problem.contacts))


def assert_trustworthy(problem: fd.DistributionProblem, sol: fd.Solution) -> None:
    """An optimal answer passes the independent check; an infeasible one carries a
    certificate that verifies (by hand for exact cones).
    """
    assert sol.status in fd.solution.STATUSES
    if sol.status == "optimal":
        bad = {
            k: r for k, r in independent_violations(problem, sol).items() if not r <= 2 * GATE_RTOL
        }
        assert not bad, (sol.objective, sol.message, bad)
    elif sol.status == "infeasible":
        assert sol.certificate is not None and sol.certificate.verified
        if problem.cone.type == "exact":
            assert certificate_ok(problem, sol.certificate)
    elif sol.status == "inaccurate":
        assert sol.message


# ----- the defects ---------------------------------------------------------------
@pytest.mark.parametrize("objective", OBJECTIVES)
def test_nearly_frictionless_infeasible_stance_never_pulls(objective):
    """infeasible_stance.toml with every mu = 1e-12: was optimal with a foot at fz = -42 N."""
    problem = with_mu(fd.load_problem(PROBLEMS / "infeasible_stance.toml"), 1e-12)
    sol = fd.solve(problem, objective=objective)
    assert sol.status in ("infeasible", "inaccurate")
    assert_trustworthy(problem, sol)
    if sol.status == "infeasible":
        assert sol.certificate.value > 0


def _surface_stance(comx: float, mu: float) -> fd.DistributionProblem:
    feet = []
    for name, (x, y) in {
        "LF": (0.35, 0.2),
        "RF": (0.35, -0.2),
        "LH": (-0.35, 0.2),
        "RH": (-0.35, -0.2),
    }.items():
        h = 0.03
        verts = np.array(
            [[x + h, y + h, 0], [x - h, y + h, 0], [x - h, y - h, 0], [x + h, y - h, 0]]
        )
        feet.append(
            fd.SurfaceContact(name=name, vertices=verts, normal=np.array([0, 0, 1.0]), mu=mu)
        )
    return fd.DistributionProblem(tuple(feet), fd.Body(mass=30.0, com=np.array([comx, 0, 0.45])))


@pytest.mark.parametrize(
    "case",
    [("stance", 0.0), ("stance", 0.3), ("stance", 0.34), ("stance", 0.55)]
    + [("random", s) for s in range(12)],
)
def test_min_peak_on_nearly_frictionless_surfaces_never_pulls(case):
    """A min_peak surface case with mu = 3.6e-6 had vertex forces of -31 to -47 N."""
    kind, arg = case
    problem = (
        _surface_stance(arg, 3.6e-6)
        if kind == "stance"
        else with_mu(random_problem(int(arg), kinds=("surface",)), 3.6e-6)
    )
    sol = fd.solve(problem, objective="min_peak")
    assert_trustworthy(problem, sol)
    if sol.status == "optimal":
        F, _ = scales(problem)
        assert vertex_normal_forces(sol).min() >= -GATE_RTOL * F


def _scaled(problem: fd.DistributionProblem, k: float) -> fd.DistributionProblem:
    body = dataclasses.replace(
        problem.body, mass=problem.body.mass * k, wrench=np.asarray(problem.body.wrench) * k
    )
    contacts = tuple(
        dataclasses.replace(c, fn_min=c.fn_min * k, fn_max=c.fn_max * k) for c in problem.contacts
    )
    return problem.replace(contacts=contacts, body=body)


@pytest.mark.parametrize("k", [1e-3, 1e5, 1e6])
@pytest.mark.parametrize(
    "objective",
    ["min_norm", "feasible", "min_peak", "max_force_margin", "max_margin", "min_friction"],
)
def test_scaled_three_finger_grasp_is_never_an_unverified_infeasible(objective, k):
    """three_finger_grasp.toml with mass, wrench and bounds x 1e5 was printed as
    "infeasible (verified: False)"; it is feasible at every scale.
    """
    problem = _scaled(fd.load_problem(PROBLEMS / "three_finger_grasp.toml"), k)
    sol = fd.solve(problem, objective=objective)
    assert sol.status != "infeasible"
    if objective != "min_friction":
        assert sol.status == "optimal", sol.message
        assert_trustworthy(problem, sol)


# ----- backends: structural statuses ----------------------------------------------------
class _FakeClarabelSolution:
    def __init__(self, word: str, x: np.ndarray) -> None:
        self.status = f"SolverStatus.{word}"
        self.x, self.z, self.obj_val = x, np.zeros(1), 0.0


class _FakeSolver:
    def __init__(self, word: str, x: np.ndarray | None = None, exc: Exception | None = None):
        self.word, self.x, self.exc = word, np.zeros(2) if x is None else x, exc

    def solve(self):
        if self.exc is not None:
            raise self.exc
        return _FakeClarabelSolution(self.word, self.x)


@pytest.mark.parametrize(
    "word, claimed",
    [
        ("AlmostSolved", "optimal"),
        ("AlmostPrimalInfeasible", "infeasible"),
        ("AlmostDualInfeasible", "unbounded"),
    ],
)
def test_clarabel_almost_statuses_are_inaccurate_with_the_claim(word, claimed):
    raw = cb._result(_FakeSolver(word, np.array([1.0, 2.0])), time.perf_counter())
    assert raw.status == "inaccurate" and raw.claimed == claimed
    if claimed == "optimal":
        assert np.array_equal(raw.x, [1.0, 2.0]) and raw.z is not None
    else:
        assert raw.x is None


def test_clarabel_foreign_exception_is_a_solver_error():
    raw = cb._result(_FakeSolver("Solved", exc=RuntimeError("boom")), time.perf_counter())
    assert raw.status == "solver_error" and "boom" in raw.message


class _Reduced(type(get_backend())):  # type: ignore[misc]
    """Clarabel whose every optimal answer is reported as AlmostSolved, optionally with a
    perturbed distribution (``noise`` relative to the answer's size).  With noise above
    1e-6 the duals are dropped too (a solver that returns none): exact duals would let the
    active-set polish recover ``x`` (a verified KKT point is the optimum), and the path
    where nothing recovers the answer would go untested.
    """

    def __init__(self, noise: float = 0.0) -> None:
        super().__init__(None)
        self.noise = noise
        self.rng = np.random.default_rng(3)

    def _solve(self, program):
        raw = super()._solve(program)
        if raw.status != "optimal":
            return raw
        x = raw.x * (1.0 + self.noise * self.rng.standard_normal(raw.x.shape))
        z = raw.z if self.noise <= 1e-6 else None
        return dataclasses.replace(
            raw, status="inaccurate", claimed="optimal", x=x, z=z, message="AlmostSolved"
        )


@pytest.mark.parametrize("noise", [0.0, 1e-9, 0.3])
def test_almost_solved_is_recovered_and_verified_or_reported_inaccurate(monkeypatch, noise):
    backend = _Reduced(noise)
    monkeypatch.setattr(fsolve, "get_backend", lambda name=None: backend)
    for name in ("quadruped_flat.toml", "three_finger_grasp.toml"):
        problem = fd.load_problem(PROBLEMS / name)
        sol = fd.solve(
            problem, fast_path=False, polish="active-set"
        )  # the solver route (no closed form)
        assert sol.status in ("optimal", "inaccurate")
        if noise == 0.0:  # the almost-solution verifies as it is, or once polished
            assert sol.status == "optimal"
            assert "verified" in sol.message or "polished" in sol.message, sol.message
        if sol.status == "optimal":
            assert sol.check().passed
            assert_trustworthy(problem, sol)
        else:
            assert sol.violation is not None and sol.violation.failed
            assert "violation" in sol.to_dict()
            assert np.all(np.isnan(sol.forces))
        if noise == 0.3:  # far off, no duals to polish from, and the re-solve is as far
            assert sol.status == "inaccurate"  # off: never optimal


def test_a_foreign_exception_in_any_solver_call_becomes_solver_error(monkeypatch):
    class Boom:
        def __init__(self, *args, **kwargs):
            raise RuntimeError("solver exploded")

    monkeypatch.setattr(cb.clarabel, "DefaultSolver", Boom)
    sol = fd.solve(
        fd.load_problem(PROBLEMS / "quadruped_flat.toml"), fast_path=False, polish="active-set"
    )
    assert sol.status == "solver_error" and "solver exploded" in sol.message


def test_a_foreign_exception_in_cvxpy_and_qpsolvers_becomes_solver_error(monkeypatch):
    import cvxpy as cp
    import qpsolvers

    def boom(*args, **kwargs):
        raise ValueError("foreign failure")

    problem = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    monkeypatch.setattr(cp.Problem, "solve", boom)
    assert get_backend("cvxpy").solve(_program(problem)).status == "solver_error"
    monkeypatch.setattr(qpsolvers, "solve_problem", boom)
    pyramid = problem.with_cone(fd.ConeSpec("pyramid", 4, "inner"))
    raw = get_backend("qpsolvers").solve(_program(pyramid))
    assert raw.status == "solver_error" and "foreign failure" in raw.message


def _program(problem):
    from forcedist.distribution.objectives import get_objective
    from forcedist.layout import Layout

    return get_objective("min_norm").build(Layout(problem), {})


# ----- statuses --------------------------------------------------------------------------
def test_an_unverifiable_infeasible_claim_is_undecided(monkeypatch):
    """A solver that says infeasible about a feasible problem: no certificate verifies."""
    real = get_backend()

    class Liar(type(real)):  # type: ignore[misc]
        calls = 0

        def _solve(self, program):
            Liar.calls += 1
            if Liar.calls == 1:
                return RawResult("infeasible", None, float("nan"), 0.0, "PrimalInfeasible")
            return super()._solve(program)

    backend = Liar(None)
    monkeypatch.setattr(fsolve, "get_backend", lambda name=None: backend)
    sol = fd.solve(
        fd.load_problem(PROBLEMS / "quadruped_flat.toml"), fast_path=False, polish="active-set"
    )
    # the tighter re-solve finds the verified distribution; without it: undecided
    assert sol.status == "optimal"
    Liar.calls = -10  # every solve lies now
    monkeypatch.setattr(
        Liar,
        "_solve",
        lambda self, p: RawResult("infeasible", None, float("nan"), 0.0, "PrimalInfeasible"),
    )
    sol = fd.solve(
        fd.load_problem(PROBLEMS / "quadruped_flat.toml"), fast_path=False, polish="active-set"
    )
    assert sol.status == "inaccurate" and "undecided" in sol.message


def test_max_margin_level_only_approached_is_not_attained():
    """Two opposed fingers holding a weight by friction: squeezing harder brings every
    force angle to 0, so the margin level s_max = atan(mu) is approached, never reached.
    """
    fingers = (
        fd.PointContact(
            name="a", position=np.array([0.05, 0, 0]), normal=np.array([-1.0, 0, 0]), mu=0.5
        ),
        fd.PointContact(
            name="b", position=np.array([-0.05, 0, 0]), normal=np.array([1.0, 0, 0]), mu=0.5
        ),
    )
    problem = fd.DistributionProblem(fingers, fd.Body(mass=1.0, com=np.zeros(3)))
    sol = fd.solve(problem, objective="max_margin")
    assert sol.status == "not_attained"
    assert sol.attained_with == "fn_max"
    assert sol.margin_level == pytest.approx(math.atan(0.5), abs=1e-6)
    assert sol.to_dict()["attained_with"] == "fn_max"
    bounded = problem.replace(contacts=tuple(dataclasses.replace(c, fn_max=100.0) for c in fingers))
    sol = fd.solve(bounded, objective="max_margin")
    assert sol.status == "optimal" and sol.margin_level < math.atan(0.5)
    assert_trustworthy(bounded, sol)


def test_check_of_min_friction_uses_mu_required():
    """The contacts' own mu (0.01, far too small) is ignored by min_friction: its answer is
    checked in the cones of mu_required.
    """
    problem = with_mu(random_problem(5, com_spread=0.3), 0.01)
    sol = fd.solve(problem, objective="min_friction")
    if sol.status != "optimal":
        pytest.skip(f"min_friction: {sol.status}")
    assert np.allclose(sol.cone_mu, sol.mu_required)
    assert sol.check().passed
    mu = np.full(len(problem.contacts), sol.mu_required * (1 + 1e-7))
    assert max(independent_violations(problem, sol, mu).values()) <= 2 * GATE_RTOL
    layout = sol.layout
    assert not admissibility(layout, sol.x).passed  # in the contacts' own cones


def test_distributor_answers_are_gated():
    problem = with_mu(fd.load_problem(PROBLEMS / "infeasible_stance.toml"), 1e-12)
    dist = fd.Distributor(problem)
    sol = dist.solve()
    assert sol.status in ("infeasible", "inaccurate")
    f = np.array([0, 0, -100.0])  # straight down through the middle of the feet
    w = np.concatenate([f, np.cross(-problem.reference_point, f)])
    feasible = dist.solve(wrench=w)
    assert feasible.status == "optimal" and feasible.check().passed
    assert np.linalg.norm(feasible.forces.sum(axis=0) + w[:3]) <= GATE_RTOL * 100.0
    assert feasible.forces[:, 2].min() >= -GATE_RTOL * 100.0


# ----- random problems: every optimal passes the independent check ------------------------
_KINDS = (("point",), ("soft_finger",), ("surface",), ("point", "soft_finger", "surface"))


@pytest.mark.parametrize("chunk", range(6))
def test_every_optimal_of_random_problems_passes_an_independent_check(chunk):
    """300 random problems (six chunks of 50): objectives, contact kinds, bounds, cones and
    load scales vary; whatever the status, no optimal fails and no infeasible lacks proof.
    """
    for seed in range(chunk * 50, chunk * 50 + 50):
        rng = np.random.default_rng(seed)
        problem = random_problem(
            seed,
            kinds=_KINDS[seed % 4],
            bounds=seed % 3 == 0,
            com_spread=float(rng.uniform(0.2, 1.4)),
        )
        if seed % 5 == 0:
            problem = problem.with_cone(fd.ConeSpec("pyramid", 4 + seed % 5, "inner"))
        if seed % 7 == 0:
            problem = _scaled(problem, float(10.0 ** rng.uniform(-3, 6)))
        objective = OBJECTIVES[seed % len(OBJECTIVES)]
        if objective == "max_force_margin" and seed % 3 != 0:
            objective = "min_norm"  # (unbounded without fn_max)
        sol = fd.solve(problem, objective=objective)
        assert sol.status != "solver_error", (seed, sol.message)
        assert_trustworthy(problem, sol)


def test_an_unpolished_track_answer_is_re_solved_tighter():
    """A fuzz case (load 2.6e7 N, lengths 1e3 m, a surface wall): Clarabel's 'Solved' at its
    1e-10 gap, unpolished, was 1.25e-6 of the track value above the optimum and passed the
    feasibility gate.  A unique-optimum answer the polish did not reach is re-solved with
    tighter tolerances; the value now agrees with the tight solve to 1e-9.
    """
    from pathlib import Path

    p = fd.load_problem(Path(__file__).parent / "data" / "fuzz_track_wall.toml")
    ref = np.array(
        [
            [7232863.374233966, 7222201.048493726, 5826241.040109366],
            [8404772.134920266, -2695211.8812371315, 10901151.568749351],
            [1615721.813164002, -10523868.03665464, -12803756.937659279],
        ]
    )
    tight = {"tol_gap_abs": 1e-13, "tol_gap_rel": 1e-13, "tol_feas": 1e-13}
    w = np.array([c.weight for c in p.contacts])

    def value(sol: fd.Solution) -> float:
        return float(np.sum(w * np.sum((sol.forces - ref) ** 2, axis=1)))

    sol = fd.solve(p, objective="track", reference=ref)
    best = fd.solve(p, objective="track", reference=ref, solver_options=tight)
    assert sol.status == best.status == "optimal"
    assert "polished" in sol.message or "tighter" in sol.message
    assert abs(value(sol) - value(best)) <= 1e-9 * value(best)
