"""min_friction: analytic answers, the least-norm answer at mu_required, not_attained,
infeasible, and agreement with an independent bisection written here with cvxpy.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import pytest
from checks import certificate_ok, cone_violation, wrench_residual
from conftest import PROBLEMS, random_problem

import forcedist as fd
from forcedist.backends import get_backend
from forcedist.certificate import find_certificate
from forcedist.cones import ConeSpec
from forcedist.layout import Layout


def _min_friction(problem: fd.DistributionProblem) -> fd.Solution:
    return fd.solve(problem, objective="min_friction")


def _with_mu(problem: fd.DistributionProblem, mu: float) -> fd.DistributionProblem:
    """The same problem with every contact's mu set to ``mu``."""
    out = []
    for c in problem.contacts:
        fields = _init_fields(c)
        fields["mu"] = mu
        out.append(type(c)(**fields))
    return problem.replace(contacts=tuple(out))


def _init_fields(c) -> dict:
    return {f.name: getattr(c, f.name) for f in dataclasses.fields(c) if f.init}


def _mass_scale(problem: fd.DistributionProblem) -> float:
    return float(np.linalg.norm(problem.wrench[:3]))


# ----- analytic answers ----------------------------------------------------------------
def test_tripod_on_a_10_degree_slope_needs_tan_10():
    sol = _min_friction(fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml"))
    assert sol.status == "optimal"
    assert sol.mu_required == pytest.approx(math.tan(math.radians(10.0)), rel=1e-8)
    assert np.abs(sol.forces[:, :2]).max() <= 1e-7 * _mass_scale(
        fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml")
    )


def test_box_on_wedge_needs_no_friction():
    problem = fd.load_problem(PROBLEMS / "box_on_wedge.toml")
    sol = _min_friction(problem)
    assert sol.status == "optimal" and sol.mu_required == 0.0
    for c, f in zip(problem.contacts, sol.forces, strict=True):
        assert f == pytest.approx(2.0 * 9.81 / 1.6 * c.normal, abs=1e-8 * 19.62)


def test_humanoid_answer_is_the_least_norm_distribution_at_mu_required():
    problem = fd.load_problem(PROBLEMS / "humanoid_double_support.toml")
    sol = _min_friction(problem)
    assert sol.status == "optimal"
    mu = sol.mu_required
    ref = fd.solve(_with_mu(problem, mu), objective="min_norm")
    assert ref.status == "optimal"
    F = _mass_scale(problem)
    assert np.abs(sol.forces - ref.forces).max() <= 1e-6 * F
    assert wrench_residual(problem, sol) <= 1e-8 * F
    # mu_required is the threshold: the cones a little lower admit nothing (a certificate
    # checked by hand), and the forces reach the cone boundary somewhere
    below = _with_mu(problem, mu * (1 - 1e-6))
    cert = find_certificate(Layout(below), get_backend(None))
    assert cert is not None and certificate_ok(below, cert)
    assert np.nanmax(
        sol.utilization * np.array([c.mu for c in problem.contacts]) / mu
    ) == pytest.approx(1.0, abs=1e-6)


# ----- not attained and infeasible -----------------------------------------------------
def _squeeze(tilt: float = 0.0, mass: float = 1.0) -> fd.DistributionProblem:
    """Two point fingers at x = -+0.05 m pressing towards each other on a body of
    ``mass`` kg; normals tilted by ``tilt`` [rad] downwards (a wedge opening upwards).
    """
    contacts = []
    for side in (-1.0, 1.0):
        n = np.array([-side * math.cos(tilt), 0.0, math.sin(tilt)])
        contacts.append(
            fd.PointContact(name=f"f{int(side)}", position=[0.05 * side, 0, 0], normal=n, mu=0.5)
        )
    return fd.DistributionProblem(tuple(contacts), fd.Body(mass=mass, com=[0.0, 0.0, 0.0]))


def test_two_finger_squeeze_is_not_attained_and_fn_max_attains_it():
    sol = _min_friction(_squeeze())
    assert sol.status == "not_attained"
    assert sol.mu_required == pytest.approx(0.0, abs=1e-11)
    assert (sol.attained_with or sol.info.get("attained_with")) == "fn_max"
    assert "grows without bound" in sol.message and "fn_max" in sol.message
    # with fn_max the squeeze is finite: mu* = (m g / 2) / fn_max
    bounded = _squeeze().replace(
        contacts=tuple(
            fd.PointContact(name=c.name, position=c.position, normal=c.normal, mu=c.mu, fn_max=50.0)
            for c in _squeeze().contacts
        )
    )
    sol = _min_friction(bounded)
    assert sol.status == "optimal"
    assert sol.mu_required == pytest.approx(9.81 / 2 / 50.0, rel=1e-8)


def test_tilted_squeeze_approaches_the_tangent_of_its_tilt():
    # normals tilted up (a wedge opening upwards): it holds the body without friction
    sol = _min_friction(_squeeze(tilt=0.2))
    assert sol.status == "optimal" and sol.mu_required == 0.0
    # normals tilted down (a wedge opening downwards): every finite squeeze needs
    # mu > tan(0.2), approached as the squeeze grows
    sol = _min_friction(_squeeze(tilt=-0.2))
    assert sol.status == "not_attained"
    assert sol.mu_required == pytest.approx(math.tan(0.2), rel=1e-8)


def test_load_no_normal_force_can_balance_is_infeasible_with_a_half_space_certificate():
    problem = fd.load_problem(PROBLEMS / "infeasible_stance.toml")
    sol = _min_friction(problem)
    assert sol.status == "infeasible"
    assert sol.certificate is not None and sol.certificate.verified
    assert certificate_ok(_with_mu(problem, 1e9), sol.certificate)


# ----- scale invariance ----------------------------------------------------------------
SCALES = [(1e-3, 1e-3), (1e-3, 1e3), (1e6, 1e-3), (1e6, 1e3)]
"""The corners of the sweep: loads 1e-3 .. 1e6, lengths 1e-3 .. 1e3."""


@functools.cache
def _scale_case(name: str) -> tuple[fd.DistributionProblem, fd.Solution]:
    problem = (
        _squeeze(tilt=-0.2) if name == "squeeze" else fd.load_problem(PROBLEMS / f"{name}.toml")
    )
    return problem, _min_friction(problem)


@pytest.mark.parametrize("name", ["humanoid_double_support", "three_finger_grasp", "squeeze"])
@pytest.mark.parametrize("load, length", SCALES)
def test_mu_required_and_forces_are_scale_invariant(name, load, length):
    problem, base = _scale_case(name)
    sol = _min_friction(_scaled(problem, load, length))
    assert sol.status == base.status
    assert sol.mu_required == pytest.approx(base.mu_required, rel=1e-8)
    if base.status == "optimal":  # the least-norm answer scales with the load
        F = _mass_scale(problem)
        assert np.abs(sol.forces / load - base.forces).max() <= 1e-7 * F


def _scaled(problem: fd.DistributionProblem, load: float, length: float):
    contacts = []
    for c in problem.contacts:
        fields = _init_fields(c)
        for key in ("position", "vertices"):
            if key in fields and fields[key] is not None:
                fields[key] = np.asarray(fields[key]) * length
        for key in ("fn_min", "fn_max"):
            if key in fields:
                fields[key] = fields[key] * load
        if "torsion" in fields:
            fields["torsion"] = fields["torsion"] * length
        contacts.append(type(c)(**fields))
    b = problem.body
    body = fd.Body(
        mass=b.mass * load,
        com=np.asarray(b.com) * length,
        gravity=b.gravity,
        wrench=np.r_[b.wrench[:3] * load, b.wrench[3:] * load * length],
    )
    return problem.replace(contacts=tuple(contacts), body=body)


# ----- agreement with an independent bisection -----------------------------------------
@dataclass
class Reference:
    """The independent answer: status and mu."""

    status: str
    mu: float | None


class FeasibilityModel:
    """``exists f: balance, cones at mu, bounds`` in world coordinates with cvxpy.

    Atoms: a point force per point contact and per surface vertex; a force and a torsional
    moment for a soft finger, whose cone is ``||(f_t / mu, m / gamma)|| <= fn``.  The
    parameter is ``1 / mu``.  Two programs: the least total normal force (the attainment
    test, and the verdict where the other has none) and the least common shift ``t`` of the
    cones (:meth:`decide`), whose sign decides a level.
    """

    def __init__(self, problem: fd.DistributionProblem, squeeze: bool = False) -> None:
        o = problem.reference_point
        w = np.zeros(6) if squeeze else problem.wrench
        self.inv_mu = cp.Parameter(nonneg=True)
        self.F = max(float(np.linalg.norm(w[:3])), 1e-300)
        self.atoms: list = []
        force_sum, moment_sum = 0, 0
        common, plain, shifted, bounded, normal_total = [], [], [], [], 0
        self.t = cp.Variable()
        n_atoms = sum(len(c.vertices) if c.type == "surface" else 1 for c in problem.contacts)
        share = (
            max(
                float(np.linalg.norm(w[:3])),
                float(np.linalg.norm(w[3:])),
                max((c.fn_min for c in problem.contacts), default=0.0),
                1e-300,
            )
            / n_atoms
        )
        for c in problem.contacts:
            n = np.asarray(c.normal, dtype=float)
            t1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
            t1 /= np.linalg.norm(t1)
            T = np.vstack([t1, np.cross(n, t1)])
            points = c.vertices if c.type == "surface" else [c.position]
            fn_contact = 0
            for p in points:
                f = cp.Variable(3)
                fn = n @ f
                force_sum = force_sum + f
                moment_sum = moment_sum + cp.hstack(_cross(np.asarray(p) - o, f))
                tangential = self.inv_mu * (T @ f)
                if c.type == "soft_finger":
                    m = cp.Variable()
                    moment_sum = moment_sum + m * n
                    tangential = cp.hstack([tangential, m / c.torsion])
                plain.append(cp.SOC(fn, tangential))
                shifted.append(cp.SOC(fn + self.t * share, tangential))
                self.atoms.append(
                    (f, m if c.type == "soft_finger" else None, n, T, getattr(c, "torsion", None))
                )
                fn_contact = fn_contact + fn
            if c.fn_min > 0:
                common.append(fn_contact >= c.fn_min)
            if math.isfinite(c.fn_max):
                common.append(fn_contact <= c.fn_max)
                bounded.append(fn_contact)
            normal_total = normal_total + fn_contact
        common += [force_sum + w[:3] == 0, moment_sum + w[3:] == 0]
        self.balance = common[-2:]
        if squeeze:  # self-balanced forces, bounded contacts idle, unit total normal force
            common = [c for c in common if not isinstance(c, cp.constraints.Inequality)]
            common += [fn_c == 0 for fn_c in bounded] + [normal_total == 1.0]
            self.F = 1.0
        self.least = cp.Problem(cp.Minimize(normal_total / self.F), [*common, *plain])
        self.margin = cp.Problem(cp.Minimize(self.t), [*common, *shifted, self.t >= -1.0])

    def decide(self, mu: float) -> bool | None:
        """Feasibility at ``mu`` from the sign of ``t*(mu)``, the least shift of every cone
        by ``t F / n_atoms`` that admits a distribution: continuous and decreasing in
        ``mu`` with its root at ``mu*``, so the verdict is never a solver status read at
        the threshold; the least-normal-force verdict when the solver has no answer.
        """
        self.inv_mu.value = 1.0 / mu
        try:
            self.margin.solve(solver=cp.CLARABEL, **SOLVER_SETTINGS)
        except cp.SolverError:
            return self.feasible(mu)
        if self.margin.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and self.t.value is not None:
            if self.t.value <= 0.0:
                return True
            # t > 0 by rounding where the forces grow without bound (an infimum only
            # approached: t* -> 0 like 1 / forces): a full-accuracy distribution decides
            try:
                self.least.solve(solver=cp.CLARABEL, **SOLVER_SETTINGS)
            except cp.SolverError:
                return False
            return self.least.status == cp.OPTIMAL
        if self.margin.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return False  # balance and limits alone cannot hold: no mu suffices
        return self.feasible(mu)

    def feasible(self, mu: float) -> bool | None:
        """The solver's verdict at tight tolerances (its reduced-accuracy verdicts count:
        near the threshold they are all it has); None when it has none.
        """
        self.inv_mu.value = 1.0 / mu  # 0 for mu = inf: half-spaces fn >= 0
        try:
            self.least.solve(solver=cp.CLARABEL, **SOLVER_SETTINGS)
        except cp.SolverError:
            return None
        if self.least.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return False
        if self.least.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return True
        return None

    def total_normal(self, mu: float) -> float | None:
        """Least total normal force [N] at ``mu``, or None."""
        return self.least.value * self.F if self.feasible(mu) else None


SOLVER_SETTINGS = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "max_iter": 400}
"""Clarabel's settings for the reference (cvxpy's defaults decide feasibility to 1e-8)."""


def _cross(a: np.ndarray, f: cp.Variable) -> list:
    return [a[1] * f[2] - a[2] * f[1], a[2] * f[0] - a[0] * f[2], a[0] * f[1] - a[1] * f[0]]


def reference_min_friction(problem: fd.DistributionProblem, tol: float = 1e-10) -> Reference:
    """Bisection on mu in [0, 1e8] of the sign of ``t*(mu)`` (:meth:`FeasibilityModel.decide`)
    to ``tol`` relative; not attained when the least total normal force grows tenfold
    between mu* + 1e-2 w and mu* + 1e-4 w (w = max(mu*, 1e-3)).
    """
    model = FeasibilityModel(problem)
    half_spaces = model.feasible(math.inf)
    if half_spaces is None:
        return Reference("undecided", None)
    if not half_spaces:
        return Reference("infeasible", None)
    hi = 1.0
    while not model.decide(hi):
        hi *= 10.0
        if hi > 1e8:
            return Reference("infeasible", None)
    lo = 0.0
    if model.decide(1e-9):  # little friction is needed: bisect below 1e-9
        hi = 1e-9
    while hi - lo > tol * max(hi, 1e-3):
        mid = math.sqrt(lo * hi) if lo > 0 and hi > 4 * lo else 0.5 * (lo + hi)
        ok = model.decide(mid)
        if ok is None:  # a level the solver cannot decide: stop with the bracket
            break
        lo, hi = (lo, mid) if ok else (mid, hi)
    mu = 0.0 if hi <= 1e-12 else hi
    width = max(mu, 1e-3)
    sums = [model.total_normal(mu + frac * width) for frac in (1e-2, 1e-4)]
    if sums[0] is not None and (sums[1] is None or sums[1] > 10.0 * sums[0]):
        # the value approached: the least mu of a squeeze (a compact problem, attained),
        # bisected the same way from the bracket's end down
        squeeze = FeasibilityModel(problem, squeeze=True)
        lo, hi = 0.0, mu
        if squeeze.decide(hi):
            while hi - lo > tol * max(hi, 1e-3):
                mid = 0.5 * (lo + hi)
                ok = squeeze.decide(mid)
                if ok is None:
                    break
                lo, hi = (lo, mid) if ok else (mid, hi)
            mu = hi
        return Reference("not_attained", mu)
    return Reference("optimal", mu)


def _grasp(seed: int) -> fd.DistributionProblem:
    """Random fingers around a small body, normals pointing inwards (squeezes exist)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 5))
    contacts = []
    for i in range(n):
        az = 2 * math.pi * i / n + rng.uniform(-0.3, 0.3)
        el = rng.uniform(-0.4, 0.4)
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        kw = dict(name=f"g{i}", position=0.05 * d, normal=-d, mu=0.5)
        if rng.uniform() < 0.3:
            kw["fn_max"] = rng.uniform(20.0, 200.0)
        if rng.uniform() < 0.3:
            contacts.append(fd.SoftFingerContact(torsion=rng.uniform(0.005, 0.02), **kw))
        else:
            contacts.append(fd.PointContact(**kw))
    body = fd.Body(
        mass=rng.uniform(0.2, 2.0),
        com=rng.uniform(-0.01, 0.01, 3),
        wrench=np.r_[rng.normal(0, 1.0, 3), rng.normal(0, 0.02, 3)],
    )
    return fd.DistributionProblem(tuple(contacts), body)


def agreement_problem(i: int) -> fd.DistributionProblem:
    """Problem ``i`` of the agreement set: stances of every contact kind, with and
    without bounds, feasible and not, and grasps.
    """
    variant = i % 8
    kinds = [("point",), ("soft_finger",), ("surface",), ("point", "soft_finger", "surface")]
    if variant == 7:
        return _grasp(i)
    return random_problem(
        10_000 + i,
        kinds=kinds[variant % 4],
        bounds=variant in (1, 4, 6),
        com_spread=(0.5, 0.9, 1.3)[variant % 3],
    )


TOLERANCE = {"optimal": 1e-8, "not_attained": 1e-6}
"""|Δ atan μ| / max(atan μ*, 1e-3) allowed (relative in μ for μ << 1).  An infimum only
approached is a boundary case: the reference's bisection ends where the forces it needs
(~ F / (μ - μ*)) defeat the solver."""


def _angle_gap(mu: float, mu_ref: float) -> float:
    """``|atan mu - atan mu_ref|`` [rad]: the cones resolve the friction angle, not mu (at
    mu = 1400 a 1e-7 relative change of mu turns the cone by 7e-11 rad).
    """
    return abs(math.atan(mu) - math.atan(mu_ref))


def _refuted(problem: fd.DistributionProblem, sol: fd.Solution, ref: Reference) -> bool:
    """Independent evidence that the reference, not the library, is off: a certificate at
    the reference's mu checked by hand (``checks.certificate_ok``, exact dual cones), or
    the library's distribution below it balancing the load and inside the cones at its
    mu_required (checked here, without the library).
    """
    F = _mass_scale(problem)
    if ref.mu < sol.mu_required:
        at = _with_mu(problem, max(ref.mu, 1e-12))  # (a soft finger needs mu > 0)
        cert = find_certificate(Layout(at), get_backend(None))
        return cert is not None and certificate_ok(at, cert, rtol=1e-9)
    mu = max(sol.mu_required, 1e-12)
    at = _with_mu(problem, mu)
    # the gate's load scale is never below 1e-5 of the largest force (docs/design.md §14):
    # a sum of forces of 1e6 F is not evaluated more precisely than that
    F = max(F, 1e-5 * float(np.abs(np.asarray(sol.forces, float)).max()))
    # the gate bounds each atom's distance to its cone by 1e-8 F; ||f_t|| - mu fn of a
    # contact's aggregate is at most sqrt(1 + mu²) times the sum of its atoms' distances
    atoms = max(len(c.vertices) if c.type == "surface" else 1 for c in problem.contacts)
    cone_tol = 1e-8 * F * math.sqrt(1.0 + mu**2) * atoms
    return wrench_residual(problem, sol) <= 1e-8 * F and cone_violation(at, sol) <= cone_tol


def _agreement(indices, tolerance: dict[str, float]) -> None:
    counts: dict[str, int] = {}
    failures, disagreements, refuted = [], [], []
    for i in indices:
        problem = agreement_problem(i)
        sol = _min_friction(problem)
        ref = reference_min_friction(problem)
        key = f"{sol.status}/{ref.status}"
        counts[key] = counts.get(key, 0) + 1
        if sol.status in ("inaccurate", "solver_error"):
            failures.append((i, sol.status, sol.message))
            continue
        if ref.status == "undecided":
            continue
        row = (i, sol.status, ref.status, sol.mu_required, ref.mu)
        if sol.status != ref.status:
            # an attained answer below the reference's "infimum only approached" refutes
            # that infimum when its distribution checks here (then mu* <= mu_required)
            refutes = (
                sol.status == "optimal"
                and ref.status == "not_attained"
                and sol.mu_required <= ref.mu
                and _refuted(problem, sol, ref)
            )
            (refuted if refutes else disagreements).append(row)
        elif sol.status in ("optimal", "not_attained") and _angle_gap(
            sol.mu_required, ref.mu
        ) > tolerance[sol.status] * max(math.atan(ref.mu), 1e-3):
            (refuted if _refuted(problem, sol, ref) else disagreements).append(row)
    n = len(indices)
    print(
        f"\nmin_friction agreement on {n} problems (library/reference): "
        + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        + f"; failures {len(failures)}, disagreements {len(disagreements)}, "
        f"beyond tolerance with the reference refuted {len(refuted)}"
    )
    for f in failures:
        print("  failure", f)
    for r in refuted:
        print("  reference refuted", r)
    assert not disagreements, disagreements[:10]
    assert len(failures) <= 0.005 * n


def test_agreement_with_independent_bisection_ci_sample():
    # 20 of the 500 (every 25th: each variant of agreement_problem), at the same tolerances
    _agreement(range(0, 500, 25), TOLERANCE)


@pytest.mark.slow
def test_agreement_with_independent_bisection_500():
    _agreement(range(500), TOLERANCE)


def test_pyramids_bracket_the_exact_cone_answer():
    # inner pyramids lie inside the exact cone, outer ones contain it
    problem = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    exact = _min_friction(problem).mu_required
    for facets in (4, 8):
        inner = _min_friction(problem.replace(cone=ConeSpec("pyramid", facets, "inner")))
        outer = _min_friction(problem.replace(cone=ConeSpec("pyramid", facets, "outer")))
        assert inner.status == outer.status == "optimal"
        assert outer.mu_required < exact < inner.mu_required
        # the k-facet inner pyramid reaches cos(pi/k) of the cone in its worst direction
        assert inner.mu_required <= exact / math.cos(math.pi / facets) * (1 + 1e-8)
        assert outer.mu_required >= exact * math.cos(math.pi / facets) * (1 - 1e-8)


# ----- the frictionless limit of a soft finger -----------------------------------------
def test_soft_finger_cone_at_mu_zero_is_the_limit_of_the_cones_above():
    # mu -> 0+: ||(f_t / mu, m / gamma)|| <= fn tends to f_t = 0, |m| <= gamma fn
    from forcedist.certificate import dual_cone_gap
    from forcedist.cones import in_cone, in_dual_cone

    gamma, exact = 0.02, ConeSpec("exact")
    for mu in (0.0, 1e-9):
        assert in_cone(np.array([0.0, 0.0, 1.0, 0.9 * gamma]), mu, gamma, exact, 1e-12)
        assert not in_cone(np.array([0.0, 0.0, 1.0, 1.1 * gamma]), mu, gamma, exact, 1e-12)
        assert not in_cone(np.array([1e-3, 0.0, 1.0, 0.0]), mu, gamma, exact, 1e-12)
    # the dual: g_n >= gamma |g_m|, g_t free
    assert in_dual_cone(np.array([5.0, -3.0, 1.0, 0.9 / gamma]), 0.0, gamma, exact, 0.0)
    assert not in_dual_cone(np.array([0.0, 0.0, 1.0, 1.1 / gamma]), 0.0, gamma, exact, 0.0)
    assert dual_cone_gap(
        np.array([0.0, 0.0, 1.0, 2.0 / gamma]), 0.0, gamma, exact
    ) == pytest.approx(1.0)


def _twisted_soft_finger() -> fd.DistributionProblem:
    c = fd.SoftFingerContact(name="s", position=[0, 0, 0], normal=[0, 0, 1], mu=0.5, torsion=0.02)
    return fd.DistributionProblem(
        (c,), fd.Body(mass=1.0, com=[0, 0, 0.1], wrench=[0, 0, 0, 0, 0, 0.05])
    )


def test_a_torsion_within_gamma_fn_needs_no_friction_in_the_reference():
    # |m| = 0.05 <= gamma m g = 0.196: every cone with mu > 0 holds it, so mu* = 0
    ref = reference_min_friction(_twisted_soft_finger())
    assert ref.status == "optimal" and ref.mu == 0.0


def test_a_torsion_within_gamma_fn_needs_no_friction():
    sol = _min_friction(_twisted_soft_finger())
    assert sol.status == "optimal" and sol.mu_required == 0.0
    assert sol.moments[0] @ [0, 0, 1] == pytest.approx(-0.05, abs=1e-10)
