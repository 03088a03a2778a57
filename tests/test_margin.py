"""Hong–Cipra max-margin objective (issue 3, docs/design.md §5): known answers, options, CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from checks import certificate_ok, wrench_residual
from conftest import PROBLEMS

import forcedist as fd
from forcedist.backends import get_backend
from forcedist.cones import ConeSpec, in_cone
from forcedist.layout import Layout
from forcedist.margin.program import Opening, OpeningProgram

HEXAPOD = PROBLEMS / "hexapod_tripod_slope.toml"
ALGORITHMS = ("fast", "bisection", "incremental")


def force_angles(problem: fd.DistributionProblem, sol: fd.Solution) -> np.ndarray:
    """atan2(||f_t||, fn) of each point contact, from the reported forces only."""
    out = []
    for c, f in zip(problem.contacts, sol.forces, strict=True):
        fn = float(f @ c.normal)
        out.append(math.atan2(float(np.linalg.norm(f - fn * c.normal)), fn))
    return np.array(out)


# ----- the tripod on a 10 degree slope: s* = atan(0.5) - 10 deg, vertical forces --------
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_tripod_on_slope_known_level(algorithm):
    problem = fd.load_problem(HEXAPOD)
    sol = fd.solve(problem, objective="max_margin", algorithm=algorithm)
    expected = math.atan(0.5) - math.radians(10.0)
    assert sol.status == "optimal"
    if algorithm == "incremental":
        assert expected - 1e-3 - 1e-12 <= sol.margin_level <= expected + 1e-9
    else:
        assert sol.margin_level == pytest.approx(expected, abs=1e-8)
    # the forces are vertical and carry a third of the weight each (COM over the centroid)
    weight = 12.0 * 9.81
    f = sol.forces
    assert np.abs(f[:, :2]).max() < 1e-5 * weight
    np.testing.assert_allclose(f[:, 2], weight / 3, rtol=1e-6)
    assert wrench_residual(problem, sol) < 1e-7 * weight
    # every margin equals alpha - 10 deg (computed here from the forces)
    np.testing.assert_allclose(math.atan(0.5) - force_angles(problem, sol), expected, atol=1e-6)
    if algorithm != "incremental":  # its level lies up to a step below s*: nothing binds
        assert sorted(sol.extra["binding"]) == ["L1", "L3", "R2"]


def test_tripod_level_equals_angle_bound():
    """Equal priorities and mu: s* = alpha - (angle of the resultant from the normal)."""
    problem = fd.load_problem(HEXAPOD)
    sol = fd.solve(problem, objective="max_margin")
    resultant = -problem.wrench[:3]
    n = problem.contacts[0].normal
    angle = math.acos(float(resultant @ n) / float(np.linalg.norm(resultant)))
    assert sol.margin_level == pytest.approx(math.atan(0.5) - angle, abs=1e-9)


def test_equal_priority_scaling_leaves_forces():
    """Scaling every priority by k divides s* by k and keeps the distribution."""
    problem = fd.load_problem(HEXAPOD)
    base = fd.solve(problem, objective="max_margin")
    scaled = problem.replace(
        contacts=tuple(
            fd.PointContact(
                name=c.name, position=c.position, normal=c.normal, mu=c.mu, priority=2.5
            )
            for c in problem.contacts
        )
    )
    sol = fd.solve(scaled, objective="max_margin")
    assert sol.margin_level == pytest.approx(base.margin_level / 2.5, abs=1e-9)
    np.testing.assert_allclose(sol.forces, base.forces, atol=1e-5)


# ----- lexicographic mode on cases with derived answers ----------------------------------
def _same_point_problem(contacts, wrench) -> fd.DistributionProblem:
    return fd.DistributionProblem(
        tuple(contacts), fd.Body(mass=0.0, com=np.zeros(3), wrench=wrench)
    )


@pytest.mark.parametrize("algorithm", ["fast", "bisection"])
def test_lexicographic_closed_first_level(algorithm):
    """A (level 1, fn >= F0) can push along its normal: s1 = alpha_A.  Then B (level 2) takes
    the whole tangential load h with the largest normal force left, V - F0:
    s2 = alpha_B - atan(h / (V - F0)).
    """
    mu_a, mu_b, f0, v, h = 0.5, 0.7, 10.0, 100.0, 20.0
    o = np.zeros(3)
    a = fd.PointContact(name="A", position=o, normal=[0, 0, 1], mu=mu_a, priority=1, fn_min=f0)
    b = fd.PointContact(name="B", position=o, normal=[0, 0, 1], mu=mu_b, priority=2)
    problem = _same_point_problem([a, b], [h, 0, -v, 0, 0, 0])
    sol = fd.solve(
        problem, objective="max_margin", priority_mode="lexicographic", algorithm=algorithm
    )
    assert sol.status == "optimal"
    s2 = math.atan(mu_b) - math.atan(h / (v - f0))
    assert sol.margin_level == pytest.approx(math.atan(mu_a), abs=1e-7)
    assert sol.extra["margin_levels"]["2"] == pytest.approx(s2, abs=1e-7)
    # (level 1 is imposed LEX_FIX = 5e-8 rad below alpha_A: A may tilt by that much)
    np.testing.assert_allclose(sol.forces, [[0, 0, f0], [-h, 0, v - f0]], atol=1e-4)
    # the weighted mode with equal priorities shares the load instead
    weighted = fd.solve(
        problem.replace(
            contacts=(
                fd.PointContact(name="A", position=o, normal=[0, 0, 1], mu=mu_a, fn_min=f0),
                fd.PointContact(name="B", position=o, normal=[0, 0, 1], mu=mu_b),
            )
        ),
        objective="max_margin",
    )
    assert weighted.margin_level < sol.margin_level


def test_lexicographic_open_first_level():
    """A, B (level 1, same mu) share what C (level 2, fn <= Fc) cannot carry; C at its
    friction limit with fn = Fc is best for them: s1 = alpha - atan((h - mu_C Fc)/(V - Fc));
    C is then left exactly on its cone: s2 = 0.
    """
    mu, mu_c, fc, v, h = 0.5, 0.6, 30.0, 100.0, 40.0
    o = np.zeros(3)
    cs = [
        fd.PointContact(name="A", position=o, normal=[0, 0, 1], mu=mu, priority=1),
        fd.PointContact(name="B", position=o, normal=[0, 0, 1], mu=mu, priority=1),
        fd.PointContact(name="C", position=o, normal=[0, 0, 1], mu=mu_c, priority=2, fn_max=fc),
    ]
    problem = _same_point_problem(cs, [h, 0, -v, 0, 0, 0])
    sol = fd.solve(problem, objective="max_margin", priority_mode="lexicographic")
    s1 = math.atan(mu) - math.atan((h - mu_c * fc) / (v - fc))
    assert sol.margin_level == pytest.approx(s1, abs=1e-7)
    assert sol.extra["margin_levels"]["2"] == pytest.approx(0.0, abs=1e-7)
    assert sol.forces[2, 2] == pytest.approx(fc, rel=1e-6)
    np.testing.assert_allclose(sol.margins[:2], s1, atol=1e-6)


def test_lexicographic_single_level_is_weighted_unit_rates():
    problem = fd.load_problem(HEXAPOD)
    lex = fd.solve(problem, objective="max_margin", priority_mode="lexicographic")
    wtd = fd.solve(problem, objective="max_margin")
    assert lex.margin_level == pytest.approx(wtd.margin_level, abs=1e-8)


def test_lexicographic_needs_integer_levels():
    problem = fd.load_problem(HEXAPOD)
    c0 = problem.contacts[0]
    bad = problem.replace(
        contacts=(
            fd.PointContact(
                name=c0.name, position=c0.position, normal=c0.normal, mu=c0.mu, priority=1.5
            ),
            *problem.contacts[1:],
        )
    )
    with pytest.raises(fd.InputError, match="priority"):
        fd.solve(bad, objective="max_margin", priority_mode="lexicographic")


# ----- options, infeasibility, history ---------------------------------------------------
def test_options_are_validated():
    problem = fd.load_problem(HEXAPOD)
    with pytest.raises(fd.InputError) as err:
        fd.solve(problem, objective="max_margin", speed=3)
    assert err.value.field == "objective.speed"
    with pytest.raises(fd.InputError) as err:
        fd.solve(problem, objective="max_margin", algorithm="newton")
    assert err.value.field == "objective.algorithm"
    with pytest.raises(fd.InputError):
        fd.solve(problem, objective="max_margin", priority_mode="loudest")
    with pytest.raises(fd.InputError):
        fd.solve(problem, objective="max_margin", algorithm="incremental", step=0.0)
    with pytest.raises(fd.InputError):
        fd.solve(problem, objective="max_margin", algorithm="bisection", tol=-1.0)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_infeasible_stance(algorithm):
    """Centre of mass far outside the feet: even the real cones admit nothing (s* < 0)."""
    problem = fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml")
    far = problem.replace(body=fd.Body(mass=12.0, com=[2.0, 0.0, 0.18]))
    sol = fd.solve(far, objective="max_margin", algorithm=algorithm, step=0.02)
    assert sol.status == "infeasible"
    assert sol.margin_level is None
    assert sol.certificate is not None and sol.certificate.verified
    assert certificate_ok(far, sol.certificate)
    assert sol.info["history"] and not any(h["feasible"] for h in sol.info["history"])


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_history_is_consistent_with_level(algorithm):
    problem = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    sol = fd.solve(problem, objective="max_margin", algorithm=algorithm, step=5e-3)
    assert sol.status == "optimal"
    ref = fd.solve(problem, objective="max_margin").margin_level
    hist = sol.info["history"]
    # an entry is a verdict; "undecided" (the solver could not decide) proves nothing
    assert all(set(h) in ({"level", "feasible"}, {"level", "feasible", "undecided"}) for h in hist)
    for h in hist:
        if h["feasible"]:
            assert h["level"] <= ref + 1e-8
        elif not h.get("undecided"):
            assert h["level"] >= ref - 1e-8
    assert any(h["feasible"] for h in hist)
    if algorithm == "bisection":
        assert max(h["level"] for h in hist if h["feasible"]) == pytest.approx(
            sol.margin_level, abs=1e-12
        )


def test_fast_needs_few_solves():
    problem = fd.load_problem(HEXAPOD)
    fast = fd.solve(problem, objective="max_margin")
    bis = fd.solve(problem, objective="max_margin", algorithm="bisection")
    assert fast.info["solves"] <= 6
    assert bis.info["solves"] >= 5 * fast.info["solves"]


def test_soft_grasp_with_bounds():
    problem = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    sol = fd.solve(problem, objective="max_margin")
    assert sol.status == "optimal"
    fn = np.array([f @ c.normal for c, f in zip(problem.contacts, sol.forces, strict=True)])
    assert np.all(fn >= 2.0 - 1e-6) and np.all(fn <= 20.0 + 1e-6)
    assert np.all(sol.margins >= sol.margin_level - 1e-7)
    assert sol.extra["binding"]
    assert "torsion_moments" in sol.to_dict()


def test_surfaces_aggregate_margin():
    problem = fd.load_problem(PROBLEMS / "humanoid_double_support.toml")
    for cone in ("exact", "pyramid"):
        sol = fd.solve(problem, objective="max_margin", cone=cone)
        assert sol.status == "optimal"
        assert np.all(sol.margins >= sol.margin_level - 1e-7)
        assert wrench_residual(problem, sol) < 1e-6 * 600


# ----- the opened cone rows agree with the core's cones ----------------------------------
@pytest.mark.parametrize(
    "spec", [ConeSpec(), ConeSpec("pyramid", 4, "inner"), ConeSpec("pyramid", 6, "outer")]
)
@pytest.mark.parametrize("soft", [False, True])
def test_opened_rows_match_core_cones(spec, soft):
    """Membership in the opened cone of level s == cones.in_cone with mu_s = tan(beta) and
    torsion radius gamma mu_s / mu.
    """
    mu, gamma, prio = 0.6, 0.02, 1.3
    kw = {"torsion": gamma} if soft else {}
    cls = fd.SoftFingerContact if soft else fd.PointContact
    c = cls(name="c", position=[0, 0, 0], normal=[0.1, -0.2, 1.0], mu=mu, priority=prio, **kw)
    layout = Layout(fd.DistributionProblem((c,), fd.Body(mass=1.0)).with_cone(spec))
    prog = OpeningProgram(layout, get_backend(), Opening(np.array([prio]), np.zeros(1)))
    rng = np.random.default_rng(3)
    checked = 0
    for s in (-0.3, 0.0, 0.2, 0.4):
        beta = math.atan(mu) - prio * s
        mu_s = math.tan(beta)
        tors = gamma * mu_s / mu if soft else None
        for _ in range(200):
            x = rng.normal(size=layout.nx) * [1, 1, 1, 0.02][: layout.nx]
            x[2] = abs(x[2])
            inside = prog.contains(x, s, 0.0)
            core = in_cone(x, mu_s, tors, spec, 0.0)
            margin = abs(prog.cones[0].gauge(x) * math.cos(beta) - x[2] * math.sin(beta))
            if margin > 1e-9:
                assert inside == core
                checked += 1
    assert checked > 500


def test_rho_is_the_level_derivative():
    """rho_r = -d sigma_r / d s, checked by central differences."""
    problem = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    layout = Layout(problem)
    prio = np.array([1.0, 0.7, 1.8])
    prog = OpeningProgram(layout, get_backend(), Opening(prio, np.zeros(3)))
    x = np.random.default_rng(0).normal(size=layout.nx)
    for cone in prog.cones:
        x[cone.fn_idx] = abs(x[cone.fn_idx]) + 1.0
    s, h = 0.1, 1e-6

    def sigma(level):
        beta, _ = prog.betas(level)
        return np.array(
            [
                x[prog.cones[k].fn_idx] * math.sin(beta[k])
                - prog.cones[k].row_gauges(x)[j] * math.cos(beta[k])
                for k, j in prog.rho_rows
            ]
        )

    fd_rho = -(sigma(s + h) - sigma(s - h)) / (2 * h)
    np.testing.assert_allclose(prog.rho(x, s), fd_rho, rtol=1e-6, atol=1e-8)


# ----- command line ----------------------------------------------------------------------
def _solve_hexapod_max_margin(*args: str) -> subprocess.CompletedProcess[str]:
    """``forcedist solve`` of the hexapod with max_margin and ``args``, in a subprocess."""
    cmd = [sys.executable, "-m", "forcedist.cli", "solve", str(HEXAPOD), "--objective"]
    return subprocess.run([*cmd, "max_margin", *args], capture_output=True, text=True)


def test_cli_json_gives_margin_level():
    out = _solve_hexapod_max_margin("--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["status"] == "optimal"
    assert data["margin_level"] == pytest.approx(math.atan(0.5) - math.radians(10), abs=1e-8)
    assert sorted(data["binding"]) == ["L1", "L3", "R2"]


def test_cli_text_prints_degrees_and_bad_option_exit_2():
    out = _solve_hexapod_max_margin("--set", "algorithm=bisection")
    assert out.returncode == 0
    assert "margin level s*: 16.565°" in out.stdout  # degrees to 0.001° (design §31)
    bad = _solve_hexapod_max_margin("--set", "algorithm=newton")
    assert bad.returncode == 2
    assert "objective.algorithm" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_gait_example_runs_headless(tmp_path):
    """The tripod-gait example solves every phase and writes its PNG (Agg backend)."""
    import runpy

    from conftest import ROOT

    mod = runpy.run_path(str(ROOT / "examples" / "gait_hexapod_margins.py"))
    path = mod["run"](tmp_path / "figs", samples=9)
    assert path.exists() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # every phase is solvable and the middle leg's margin is at least 1.5 s*
    for phase in np.linspace(0, 1, 9, endpoint=False):
        problem, _ = mod["stance"](float(phase))
        sol = fd.solve(problem, objective="max_margin")
        assert sol.status == "optimal"
        prio = np.array([c.priority for c in problem.contacts])
        assert np.all(sol.margins >= prio * sol.margin_level - 1e-7)


@pytest.mark.parametrize("name", ["humanoid_double_support", "three_finger_grasp"])
def test_pyramid_levels_bracket_the_exact_level(name):
    """Inner pyramids lie inside the exact cones, outer ones contain them (for every opening),
    so s*(inner) <= s*(exact) <= s*(outer); inner-pyramid forces meet the exact bound.
    """
    problem = fd.load_problem(PROBLEMS / f"{name}.toml")
    exact = fd.solve(problem, objective="max_margin")
    inner = fd.solve(problem.with_cone(ConeSpec("pyramid", 8, "inner")), objective="max_margin")
    outer = fd.solve(problem.with_cone(ConeSpec("pyramid", 8, "outer")), objective="max_margin")
    assert inner.margin_level <= exact.margin_level + 1e-8
    assert exact.margin_level <= outer.margin_level + 1e-8
    assert inner.margin_level < outer.margin_level
    assert np.all(inner.margins >= inner.margin_level - 1e-7)


# ----- re-solves through the Distributor (per-layout state, warm start) -----------------
def _loads(problem: fd.DistributionProblem, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    w = problem.wrench
    scale = float(np.linalg.norm(w[:3]))
    return [
        w + np.concatenate([rng.normal(0, 0.03 * scale, 3), rng.normal(0, 0.003 * scale, 3)])
        for _ in range(count)
    ]


@pytest.mark.parametrize(
    "name", ["hexapod_tripod_slope.toml", "three_finger_grasp.toml", "humanoid_double_support.toml"]
)
def test_distributor_resolves_match_fresh_bisection(name):
    """Warm-started re-solves on the kept opening program give the level of a fresh
    bisection to 1e-6 rad (issue 3's agreement) and the guaranteed margins.
    """
    problem = fd.load_problem(PROBLEMS / name)
    dist = fd.Distributor(problem, objective="max_margin")
    prog = dist._state.prog
    prio = np.array([c.priority for c in problem.contacts])
    for w in _loads(problem, 6, 1):
        sol = dist.solve(wrench=w)
        fresh_problem = problem.replace(
            body=fd.Body(mass=0.0, point=problem.reference_point, wrench=w)
        )
        ref = fd.solve(fresh_problem, objective="max_margin", algorithm="bisection", tol=1e-9)
        assert sol.status == ref.status
        if sol.status != "optimal":
            continue
        assert abs(sol.margin_level - ref.margin_level) <= 1e-6
        assert np.all(sol.margins >= prio * sol.margin_level - 1e-7)
        assert wrench_residual(fresh_problem, sol) <= 1e-6 * float(np.linalg.norm(w))
        # this call's solves only: a level verdict is 1-2 solves, the least-norm solve 0-3
        # (none when it closed the search as its last verdict)
        trials = len(sol.info["history"])
        assert trials <= sol.info["solves"] <= 2 * trials + 3
    assert dist._state.prog is prog  # the program was assembled once
    # moved contacts: a new opening program for the new layout
    positions = np.array([c.position for c in problem.contacts]) + 1e-3
    dist.solve(positions=positions)
    assert dist._state.prog is not prog


def test_kept_program_equals_a_fresh_assembly():
    """OpeningProgram.set_layout (new wrench) gives the program a fresh assembly gives."""
    problem = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")  # with fn bounds
    layout = Layout(problem)
    prio = np.array([c.priority for c in problem.contacts])
    prog = OpeningProgram(layout, get_backend(), Opening(prio, np.zeros(3)))
    for w in _loads(problem, 3, 2):
        moved = layout.with_wrench(w)
        prog.set_layout(moved)
        fresh = OpeningProgram(moved, get_backend(), Opening(prio, np.zeros(3)))
        a, b = prog.program(0.2), fresh.program(0.2)
        np.testing.assert_array_equal(a.b, b.b)
        np.testing.assert_array_equal(a.A.toarray(), b.A.toarray())
        assert prog.scale == fresh.scale
    other = Layout(problem.replace(contacts=problem.contacts[:2]))
    with pytest.raises(fd.InputError):
        prog.set_layout(other)


@pytest.mark.parametrize("where", ["high", "low", "outside"])
def test_warm_start_anywhere_gives_the_cold_level(where):
    """The warm start only changes the path: from a level far above s* (with a poor
    reference distribution), below it, or outside [0, s_max], the fast method returns the
    level of a cold start to 1e-8 rad (and of bisection to 1e-6), with a distribution that
    reaches it and a proven-empty level within 1e-8 above.
    """
    from forcedist.margin.algorithms import bisection, newton_search

    problem = fd.load_problem(PROBLEMS / "humanoid_double_support.toml")
    layout = Layout(problem)
    prio = np.array([c.priority for c in problem.contacts])
    prog = OpeningProgram(layout, get_backend(), Opening(prio, np.zeros(layout.n)))
    ref = newton_search(prog, 0.0).level
    assert abs(bisection(prog, 0.0, 1e-9).level - ref) <= 1e-6
    x_ref = np.random.default_rng(4).normal(size=layout.nx)
    start = {"high": 0.95 * prog.s_max, "low": 0.1 * ref, "outside": 5.0}[where]
    res = newton_search(prog, 0.0, start=(start, x_ref))
    assert res.status == "optimal"
    assert abs(res.level - ref) <= 1e-8
    assert prog.contains(res.x, res.level, 1e-9 * prog.scale)  # the verdict's tolerance
    assert any(not h["feasible"] and h["level"] <= res.level + 1e-8 + 1e-12 for h in res.history)


def test_fresh_infeasible_then_feasible_distributor():
    """A load no distribution carries, then a feasible one: the kept state recovers."""
    problem = fd.load_problem(HEXAPOD)
    dist = fd.Distributor(problem, objective="max_margin")
    first = dist.solve()
    w = problem.wrench.copy()
    w[3:] += np.cross([2.0, 0.0, 0.0], w[:3])  # the weight's line of action far outside
    bad = dist.solve(wrench=w)
    assert bad.status == "infeasible" and bad.certificate is not None
    again = dist.solve(wrench=problem.wrench)
    assert again.status == "optimal"
    assert again.margin_level == pytest.approx(first.margin_level, abs=1e-8)


def test_a_refuted_empty_level_is_searched_again(monkeypatch):
    """A fuzz grasp whose supremum 0.2693207 rad needs unbounded internal forces: the
    solver's t < 0 called 0.2693104 empty while a checked distribution reached 0.2693167.
    The refuted search is repeated at a tighter tolerance and answers ``not_attained`` at the
    level of the independent cvxpy bisection (``tests/reference.py``).
    """
    from pathlib import Path

    import reference as ref

    import forcedist.distribution.margin.max_margin as mm

    problem = fd.load_problem(Path(__file__).parent / "data" / "fuzz_max_margin_unattained.toml")
    status, level, _ = ref.Reference(ref.Geometry.of(problem)).max_margin()
    assert status == "optimal"
    for solve in (
        lambda: fd.solve(problem, objective="max_margin"),
        lambda: fd.Distributor(problem, objective="max_margin").solve(),
    ):
        sol = solve()
        assert sol.status == "not_attained"
        assert sol.margin_level == pytest.approx(level, abs=1e-7)
        assert "called empty" in sol.message
    # without the second search the refuted verdict is reported, never optimal
    monkeypatch.setattr(mm, "REFUTED_TOL", None)
    sol = fd.solve(problem, objective="max_margin")
    assert sol.status == "inaccurate"
    assert "called empty" in sol.message
