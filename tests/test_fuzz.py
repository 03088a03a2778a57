"""Fuzzing harness (issue #11, Build 5 and "Must show").

``test_fuzz_distribution`` solves ``FUZZ_N`` (default 2,000) generated distribution problems
and robot stances (``tests/strategies.py``; hypothesis, derandomised, no shrinking) and
classifies every answer:

- an exception that is not a :class:`forcedist.ForcedistError` is a fault;
- ``optimal`` must pass :func:`reference.check_distribution` (equilibrium <= 1e-8 F, moments
  <= 1e-8 L F, cones and bounds <= 1e-8 F, linear rows <= 1e-8 of their scale; min_friction
  in the cones of ``mu_required``; max_margin also in the cones opened to ``s*``);
- ``infeasible`` must carry a certificate that :func:`reference.check_certificate` verifies;
- every ``REF_EVERY``-th problem is solved again by the independent cvxpy formulation of
  ``tests/reference.py``; it must agree to ``TAU`` (values; ``TAU_F`` for the forces of
  the unique answers) unless the reference's feasibility margin ``delta`` (units of F) is
  within ``100 TAU`` of the boundary — such problems are counted separately;
- ``inaccurate`` and ``solver_error`` are listed with their message; the budget is < 0.5 %.

Tolerances (stated): ``TAU = 1e-6`` relative for objective values (``F²`` for min_norm and
track, ``F`` for min_peak and max_force_margin, rad for max_margin's ``s*``,
``max(mu*, 1e-3)`` for ``mu_required``); ``TAU_F = 1e-4 F`` for the forces of min_norm,
track and min_peak (a quadratic objective fixes its minimiser only to the square root of
its accuracy: values to 1e-8 relative give forces to 1e-4; the scale sweep holds the
library to 1e-7 against itself).  When a reference least-norm solve fails its forces are
not compared (the record says so).  max_margin's and min_friction's least-norm answers sit
at a level whose feasible set has no interior; the reference approaches it from inside
(gap 1e-9 rad, 1e-10 relative) and also measures how far its answer moves for a tenfold
gap, its *sensitivity* ``S``: their forces must agree to ``max(TAU_F, 2 S)``.  A summary line and
tables are printed (they show with ``-s``, and always on failure).
"""

from __future__ import annotations

import math
import os
import sys
import tomllib
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest
import reference as ref
import strategies as strat
import tomli_w
from hypothesis import HealthCheck, Phase, given, seed, settings

import forcedist as fd
from forcedist.solution import STATUSES

FUZZ_N = int(os.environ.get("FORCEDIST_FUZZ_N", "2000"))
REF_EVERY = int(os.environ.get("FORCEDIST_FUZZ_REF_EVERY", "4"))
FUZZ_SEED = int(os.environ.get("FORCEDIST_FUZZ_SEED", "20261216"))
"""The generator's seed (the same sample in every checkout)."""
TAU = 1e-6
TAU_F = 1e-4
BOUNDARY = 100 * TAU
CERT_REACH = 1e6
"""The reach of an ``infeasible`` certificate, ``Σ ||f_k|| <= CERT_REACH F`` (the library's
``forcedist.certificate.CERT_REACH``, written again)."""
BUDGET = 0.005

FUZZ_SETTINGS = dict(
    derandomize=True,
    database=None,
    deadline=None,
    phases=[Phase.explicit, Phase.generate],
    suppress_health_check=list(HealthCheck),
)


@dataclass
class Record:
    label: str
    objective: str
    status: str
    wrong: str = ""
    boundary: bool = False
    referenced: bool = False
    fault: str = ""
    message: str = ""


def classify(case: strat.Case, with_reference: bool) -> Record:
    """Solve one case and judge the answer (see the module docstring)."""
    prob = case.problem
    rec = Record(case.label(), case.objective, "?")
    try:
        sol = fd.solve(prob, objective=case.objective, **case.options)
    except fd.ForcedistError as err:  # deliberate refusals of a valid problem are faults too
        rec.status = "raised"
        rec.fault = f"{type(err).__name__}: {err}"[:160]
        return rec
    except Exception as err:
        rec.status = "raised"
        rec.fault = f"FOREIGN {type(err).__name__}: {err}"[:160]
        return rec
    rec.status = sol.status
    rec.message = (sol.message or "")[:120]
    if sol.status not in STATUSES:
        rec.wrong = f"unknown status {sol.status!r}"
        return rec
    geo = ref.Geometry.of(prob)
    obj = case.objective
    lexicographic = dict(prob.objective.options).get("priority_mode") == "lexicographic"
    if sol.status == "optimal":
        mu_c = sol.mu_required if obj == "min_friction" else None
        if obj == "min_friction" and mu_c is None:
            rec.wrong = "optimal min_friction without mu_required"
            return rec
        level = sol.margin_level if obj == "max_margin" and not lexicographic else None
        v = ref.check_distribution(geo, sol, mu_common=mu_c, level=level)
        if not v.ok():
            rec.wrong = f"optimal fails the check: {v.describe()}"
            return rec
    elif sol.status == "infeasible":
        mu_c = math.inf if obj == "min_friction" else None
        cc = ref.check_certificate(geo, sol.certificate, mu_common=mu_c)
        if not cc.ok and cc.dual <= 0.0 < cc.value:
            # every g_k inside its dual cone and a positive value: a proof, whose margin is
            # below the reference's 1e-8 (the load lies within that of the balanceable set)
            rec.boundary = True
            rec.message += f" [certificate margin {cc.value:.1e}, below the reference's]"
        elif not cc.ok:
            rec.wrong = f"infeasible, certificate does not verify: {cc.reason}"
            if obj == "min_friction" and ref.check_certificate(geo, sol.certificate, 1e8).ok:
                rec.wrong += " (it verifies for the cones of mu = 1e8 only, not for every mu)"
            return rec
    elif sol.status == "unbounded" and obj not in ("max_force_margin",):
        rec.wrong = f"unbounded for a bounded objective {obj}"
        return rec
    if with_reference and obj != "min_torque":
        rec.referenced = True
        compare_reference(case, geo, sol, rec)
    return rec


def _forces_close(lib: np.ndarray, want: np.ndarray | None, F: float) -> float:
    """Largest force difference / F (0 when the reference has no forces: not compared)."""
    if want is None:
        return 0.0
    if lib is None or not np.all(np.isfinite(lib)):
        return math.inf
    return float(np.abs(np.asarray(lib) - want).max()) / F


def compare_reference(case: strat.Case, geo: ref.Geometry, sol, rec: Record) -> None:
    obj = case.objective
    R = ref.Reference(geo)
    F = geo.F
    if obj == "min_friction":

        def halfspace(t):
            out = []
            for k, a in enumerate(geo.atoms):
                out.append(R.fn(k) - t >= 0)
                if a.gamma is not None:
                    out.append(ref.cp.abs(R.tau[k]) <= R.fn(k) - t)
            return out

        st_, delta = R.feasibility_margin(halfspace)
    else:
        st_, delta = R.feasibility_margin()
    if math.isnan(delta):
        rec.boundary = True
        rec.message += f" [reference undecided: {st_}]"
        return
    if abs(delta) < BOUNDARY:
        rec.boundary = True
        return
    feasible = delta > 0
    lib = sol.status
    if lib in ("inaccurate", "solver_error"):
        return
    if feasible and lib == "infeasible" and obj == "min_friction":
        # an infeasible claims no distribution within the certificate's reach exists
        # (Σ ||f_k|| <= CERT_REACH F); in half-spaces tangential forces are not bounded by
        # the normal ones, so hold the reference to that reach (docs/design.md §14)
        reach = [ref.cp.sum(ref.cp.norm(R.f, axis=1)) <= CERT_REACH]
        _, delta_r = R.feasibility_margin(lambda t: halfspace(t) + reach)
        if math.isnan(delta_r) or abs(delta_r) < BOUNDARY:
            rec.boundary = True
            return
        feasible = delta_r > 0
    if feasible and lib == "infeasible":
        rec.wrong = f"infeasible, reference feasible (delta {delta:.3g} F)"
        return
    if not feasible and lib in ("optimal", "not_attained"):
        rec.wrong = f"{lib}, reference infeasible (delta {delta:.3g} F)"
        return
    if not feasible:
        return
    if obj == "feasible":
        return
    if obj in ("min_norm", "track"):
        rf = case.options.get("reference") if obj == "track" else None
        s2, val, forces = R.min_norm(rf)
        if s2 != "optimal":
            rec.message += f" [reference {s2}]"
            return
        if lib != "optimal":
            rec.wrong = f"{lib}, reference optimal"
            return
        mine = ref.norm_value(geo, sol, rf)
        if forces is None:
            rec.message += " [reference forces unavailable]"
        if abs(mine - val) > TAU * max(val, 1e-6 * F**2):
            rec.wrong = f"value {mine:.12g} vs reference {val:.12g}"
        elif (d := _forces_close(sol.forces, forces, F)) > TAU_F:
            rec.wrong = f"forces differ by {d:.2e} F from the reference"
        return
    if obj == "min_peak":
        s2, peak, forces = R.min_peak()
        if s2 != "optimal":
            rec.message += f" [reference {s2}]"
            return
        if lib != "optimal":
            rec.wrong = f"{lib}, reference optimal"
            return
        mine = float(sol.info.get("peak", ref.peak_value(sol)))  # t* (the answer's own peak
        # may exceed it by the least-norm stage's slack, 1e-7 relative)
        if forces is None:
            rec.message += " [reference least-norm stage failed]"
        if abs(mine - peak) > TAU * F:
            rec.wrong = f"peak {mine:.12g} vs reference {peak:.12g}"
        elif (d := _forces_close(sol.forces, forces, F)) > TAU_F:
            rec.wrong = f"forces differ by {d:.2e} F from the reference"
        return
    if obj == "max_force_margin":
        s2, val = R.max_force_margin()
        if s2 == "unbounded":
            if lib != "unbounded":
                rec.wrong = f"{lib}, reference unbounded"
            return
        if s2 != "optimal":
            rec.message += f" [reference {s2}]"
            return
        if lib != "optimal":
            rec.wrong = f"{lib}, reference optimal (margin {val:.6g} N)"
            return
        mine = ref.force_margin_value(geo, sol)
        if abs(mine - val) > TAU * F:
            rec.wrong = f"force margin {mine:.12g} vs reference {val:.12g}"
        return
    if obj == "max_margin":
        if dict(case.problem.objective.options).get("priority_mode") == "lexicographic":
            return
        s2, level, forces = R.max_margin()
        if s2 != "optimal":
            rec.message += f" [reference {s2}]"
            return
        if lib == "not_attained":
            return  # the reference's bisection cannot tell attainment; values below
        if lib != "optimal":
            rec.wrong = f"{lib}, reference optimal (s* {level:.6g})"
            return
        if abs(sol.margin_level - level) > TAU:
            rec.wrong = f"margin_level {sol.margin_level:.12g} vs reference {level:.12g}"
        elif (d := _forces_close(sol.forces, forces, F)) > max(TAU_F, 2 * R.sensitivity):
            rec.wrong = (
                f"forces differ by {d:.2e} F from the reference (s* {level:.6g}; "
                f"reference sensitivity {R.sensitivity:.1e} F)"
            )
        return
    if obj == "min_friction":
        s2, _, mu_hi, forces = R.min_friction()
        if s2 != "optimal":
            rec.message += f" [reference {s2}]"
            return
        mine = sol.mu_required
        if mine is None or lib not in ("optimal", "not_attained"):
            rec.wrong = f"{lib}, reference mu* {mu_hi:.6g}"
            return
        # the reference's mu_hi carries a distribution admissible to 1e-12 F, an upper bound
        # on mu*; the library's answer carries one admissible to the gate's 1e-8 of scale
        # (checked above, in the cones of mine), so mine may lie below mu_hi by what that
        # looser tolerance buys on an ill-conditioned problem, never above it
        if mine - mu_hi > TAU * max(mu_hi, 1e-3):
            rec.wrong = f"mu_required {mine:.12g} above the reference's {mu_hi:.12g}"
        elif mu_hi - mine > TAU * max(mu_hi, 1e-3) and lib == "not_attained":
            # the loaded bisection cannot reach a level whose distributions grow without
            # bound: compare with the least mu of a squeeze, a compact problem
            s3, rlo, rhi = R.recession_friction()
            if s3 != "optimal":
                rec.message += f" [reference squeeze {s3}]"
            elif not rlo - TAU * max(rhi, 1e-3) <= mine <= rhi + TAU * max(rhi, 1e-3):
                rec.wrong = (
                    f"not_attained mu_required {mine:.12g} outside the reference's squeeze "
                    f"bracket [{rlo:.12g}, {rhi:.12g}]"
                )
        elif mu_hi - mine > TAU * max(mu_hi, 1e-3) and lib != "optimal":
            rec.wrong = f"{lib} mu_required {mine:.12g} below the reference's {mu_hi:.12g}"
        elif mu_hi - mine > TAU * max(mu_hi, 1e-3):
            rec.message += f" [mu_required {mine:.9g} below the reference's {mu_hi:.9g}]"
        elif lib == "optimal" and (d := _forces_close(sol.forces, forces, F)) > max(
            TAU_F, 2 * R.sensitivity
        ):
            # the answer is the least-norm distribution at its own mu_required; where that
            # differs from the reference's mu* (a wider proven bracket) and the problem is
            # ill-conditioned, compare with the reference's least norm at the same level
            m = len(geo.atoms)
            at_mine = R._least_norm_in([1.0 / mine] * m, [1.0] * m) if mine > 0 else None
            d2 = math.inf if at_mine is None else _forces_close(sol.forces, at_mine, F)
            if at_mine is None:
                # the reference cannot solve the sliver F(mu_required): no verdict on the
                # forces (mu_required agrees, and the forces passed check_distribution)
                rec.message += " [reference least norm at mu_required undecided]"
            elif d2 > TAU_F:
                rec.wrong = (
                    f"forces differ by {d:.2e} F from the reference (mu* "
                    f"{mu_hi:.6g}; reference sensitivity {R.sensitivity:.1e} F), "
                    f"by {d2:.2e} F from its least norm at mu_required"
                )
        return


def report(records: list[Record], title: str) -> str:
    counts = Counter(r.status for r in records)
    wrong = [r for r in records if r.wrong]
    faults = [r for r in records if r.fault]
    failing = [r for r in records if r.status in ("inaccurate", "solver_error")]
    boundary = [r for r in records if r.boundary]
    lines = [
        f"{title}: {len(records)} problems, "
        f"{sum(r.referenced for r in records)} reference-checked, "
        f"{len(boundary)} boundary; statuses {dict(sorted(counts.items()))}; "
        f"{len(wrong)} wrong; {len(faults)} raised; "
        f"{len(failing)} inaccurate/solver_error "
        f"({100 * len(failing) / max(len(records), 1):.2f} %)"
    ]
    for name, rows, key in (
        ("WRONG", wrong, "wrong"),
        ("RAISED", faults, "fault"),
        ("INACCURATE / SOLVER_ERROR", failing, "message"),
    ):
        if rows:
            lines.append(f"--- {name} ({len(rows)})")
            for r in rows:
                lines.append(f"  {r.label:60s} {r.status:13s} {getattr(r, key)}")
    return "\n".join(lines)


# ----- the CI run -------------------------------------------------------------------------
ROBOT_SHARE = 0.1
"""One generated problem in ten is a perturbed robot stance, the rest are built from scratch."""


def with_objective(case: strat.Case, objective: str, seed: int) -> strat.Case:
    """The case with another objective (track: reference forces from a seeded generator)."""
    prob = case.problem
    options: dict = {}
    if objective == "track":
        rng = np.random.default_rng(seed)
        n = len(prob.contacts)
        load = max(float(np.linalg.norm(prob.wrench[:3])), 1e-300)
        options["reference"] = rng.uniform(-0.5, 0.5, (n, 3)) * load
    if objective == "min_torque" and prob.robot is None:
        objective = "min_norm"
    return strat.Case(prob, objective, options, case.tags)


_CASES: list[strat.Case] = []
"""The generated cases; forked workers read them by index (nothing is pickled)."""


def _classify_job(i: int) -> Record:
    return classify(_CASES[i], with_reference=i % REF_EVERY == 0)


def _draw(strategy, n: int) -> list[strat.Case]:
    cases: list[strat.Case] = []

    # an explicit seed: the derandomised default derives one from the test's code and
    # location, so a checkout elsewhere (CI's fresh clone) would draw another sample
    @seed(FUZZ_SEED)
    @settings(max_examples=n, **FUZZ_SETTINGS)
    @given(case=strategy)
    def collect(case):
        cases.append(case)

    collect()
    return cases[:n]


def generate(n: int) -> list[strat.Case]:
    """``n`` cases, the same every run (derandomised): distribution problems and robot
    stances (``ROBOT_SHARE``), the objectives assigned in turn so that each gets its share.
    """
    n_robot = round(ROBOT_SHARE * n)
    cases = _draw(strat.distribution_cases(), n - n_robot) + _draw(strat.robot_cases(), n_robot)
    objectives = (*strat.DISTRIBUTION_OBJECTIVES, "min_torque")
    out = []
    for i, case in enumerate(cases):
        k = len(objectives) if case.problem.robot is not None else len(objectives) - 1
        out.append(with_objective(case, objectives[i % k], seed=i))
    return out


def run_cases(cases: list[strat.Case]) -> list[Record]:
    """Classify every case, on ``FORCEDIST_FUZZ_WORKERS`` forked processes (default 2)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    _CASES[:] = cases
    workers = int(os.environ.get("FORCEDIST_FUZZ_WORKERS", str(min(2, os.cpu_count() or 1))))
    if workers <= 1 or "fork" not in mp.get_all_start_methods():
        return [_classify_job(i) for i in range(len(cases))]
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) as ex:
        return list(ex.map(_classify_job, range(len(cases)), chunksize=4))


def _fuzz(n: int) -> None:
    records = run_cases(generate(n))
    text = report(records, "fuzz distribution")
    print("\n" + text)
    faults = [r for r in records if r.fault]
    wrong = [r for r in records if r.wrong]
    failing = [r for r in records if r.status in ("inaccurate", "solver_error")]
    assert len(records) >= n, f"only {len(records)} problems generated"
    assert not faults, f"{len(faults)} problems raised:\n{text}"
    assert not wrong, f"{len(wrong)} wrong answers:\n{text}"
    assert len(failing) < BUDGET * len(records), (
        f"{len(failing)} inaccurate/solver_error (budget {BUDGET:.1%}):\n{text}"
    )


def test_fuzz_distribution():
    """The CI run: FUZZ_N (2,000) problems, every REF_EVERY-th (4th) reference-checked."""
    _fuzz(FUZZ_N)


@pytest.mark.slow
def test_fuzz_distribution_large(monkeypatch):
    """10,000 problems, every one reference-checked."""
    monkeypatch.setattr(sys.modules[__name__], "REF_EVERY", 1)
    _fuzz(10_000)


@pytest.mark.parametrize("family", ["fixture", "rolling"])
def test_fuzz_other_families(family, capsys):
    """Perturbed shipped fixtures and rolling scenes: statuses from the contract, no
    foreign exception; a rolling scene rotated about gravity keeps its verdict.
    """
    rows: list[str] = []
    n = [0]
    strategy = strat.fixture_cases() if family == "fixture" else strat.rolling_cases()

    @settings(max_examples=int(os.environ.get("FORCEDIST_FUZZ_FAMILY_N", "60")), **FUZZ_SETTINGS)
    @given(case=strategy)
    def run(case):
        n[0] += 1
        try:
            sol = fd.solve(case.problem)
        except fd.ForcedistError as err:
            rows.append(f"{case.label()}: raised {type(err).__name__}: {err}")
            return
        except Exception as err:
            rows.append(f"{case.label()}: FOREIGN {type(err).__name__}: {err}")
            return
        if sol.status not in STATUSES:
            rows.append(f"{case.label()}: status {sol.status!r}")
        if family == "rolling" and "base" in case.options:
            base = fd.solve(case.options["base"])
            if base.result.verdict != sol.result.verdict:
                rows.append(
                    f"{case.label()}: verdict {sol.result.verdict} rotated, "
                    f"{base.result.verdict} unrotated"
                )

    run()
    with capsys.disabled():
        print(f"\nfuzz {family}: {n[0]} problems, {len(rows)} faults")
        for r in rows:
            print("  " + r)
    assert not rows


# ----- corruptions -------------------------------------------------------------------------
def test_fuzz_corrupt_calls(capsys):
    """Corrupted API arguments (types, shapes, non-finite values) raise InputError only."""
    rows: list[str] = []
    n = [0]

    @settings(max_examples=int(os.environ.get("FORCEDIST_FUZZ_CORRUPT_N", "400")), **FUZZ_SETTINGS)
    @given(item=strat.corrupt_calls())
    def run(item):
        desc, call = item
        n[0] += 1
        try:
            out = call()
        except fd.InputError:
            return
        except Exception as err:
            rows.append(f"{desc}: {type(err).__name__}: {err}"[:200])
            return
        status = getattr(out, "status", None)
        rows.append(f"{desc}: accepted" + (f" (status {status})" if status else ""))

    run()
    uniq = sorted(set(rows))
    with capsys.disabled():
        print(
            f"\nfuzz corrupt calls: {n[0]} calls, {len(rows)} not refused with InputError "
            f"({len(uniq)} distinct)"
        )
        for r in uniq:
            print("  " + r)
    assert not rows


def test_fuzz_corrupt_files(tmp_path, capsys):
    """Corrupted problem files raise ProblemFileError only (which is an InputError)."""
    rows: list[str] = []
    n = [0]

    @settings(max_examples=int(os.environ.get("FORCEDIST_FUZZ_FILES_N", "200")), **FUZZ_SETTINGS)
    @given(item=strat.corrupt_tables())
    def run(item):
        desc, table = item
        n[0] += 1
        path = tmp_path / "p.toml"
        path.write_text(tomli_w.dumps(table))
        try:
            prob = fd.load_problem(path)
            sol = fd.solve(prob)
        except fd.ProblemFileError:
            return
        except fd.InputError as err:
            rows.append(f"{desc}: InputError but not ProblemFileError: {err}"[:200])
            return
        except Exception as err:
            rows.append(f"{desc}: {type(err).__name__}: {err}"[:200])
            return
        rows.append(f"{desc}: accepted (status {sol.status})")

    run()
    uniq = sorted(set(rows))
    with capsys.disabled():
        print(f"\nfuzz corrupt files: {n[0]} files, {len(rows)} not refused ({len(uniq)} distinct)")
        for r in uniq:
            print("  " + r)
    assert not rows


def test_fuzz_extreme_values():
    """Extreme but finite values: an InputError, or an answer that passes the check."""
    rows = []
    base = strat.PROBLEMS / "quadruped_flat.toml"
    for key, factor in (
        ("position", 1e150),
        ("position", 1e-150),
        ("mass", 1e300),
        ("mass", 1e-300),
        ("mu", 1e300),
        ("mu", 1e-300),
    ):
        t = tomllib.loads(base.read_text())
        if key == "mass":
            t["body"]["mass"] = t["body"]["mass"] * factor
        for c in t["contacts"]:
            if key == "position":
                c["position"] = [x * factor for x in c["position"]]
            elif key == "mu":
                c["mu"] = c["mu"] * factor
        if key == "position":
            t["body"]["com"] = [x * factor for x in t["body"]["com"]]
        try:
            prob = fd.io.problem_from_table(t, strat.PROBLEMS)
            sol = fd.solve(prob)
        except fd.InputError:
            continue
        except Exception as err:
            rows.append(f"{key} x {factor:g}: {type(err).__name__}: {err}")
            continue
        geo = ref.Geometry.of(prob)
        if sol.status == "optimal":
            v = ref.check_distribution(geo, sol)
            if not v.ok():
                rows.append(f"{key} x {factor:g}: optimal fails the check: {v.describe()}")
        elif sol.status == "infeasible":
            cc = ref.check_certificate(geo, sol.certificate)
            if not cc.ok:
                rows.append(f"{key} x {factor:g}: infeasible, certificate: {cc.reason}")
        elif sol.status not in STATUSES:
            rows.append(f"{key} x {factor:g}: status {sol.status}")
    assert not rows, "\n".join(rows)


# ----- regressions of the distribution defects ------------------------------------
def _gate(prob, objective=None, **options):
    sol = fd.solve(prob, objective=objective, **options)
    geo = ref.Geometry.of(prob)
    if sol.status == "optimal":
        mu_c = sol.mu_required if (objective or prob.objective.name) == "min_friction" else None
        v = ref.check_distribution(geo, sol, mu_common=mu_c)
        assert v.ok(), f"optimal fails the check: {v.describe()}"
    elif sol.status == "infeasible":
        cc = ref.check_certificate(geo, sol.certificate)
        assert cc.ok, f"infeasible, certificate does not verify: {cc.reason}"
    else:
        assert sol.status in STATUSES
    return sol


def _with_mu(prob: fd.DistributionProblem, mu: float) -> fd.DistributionProblem:
    return prob.replace(contacts=tuple(strat.replace_mu(c, mu) for c in prob.contacts))


def test_regression_infeasible_stance_tiny_mu():
    """issue #11: infeasible_stance with every mu = 1e-12 was optimal with fz = -42 N."""
    prob = _with_mu(fd.load_problem(strat.PROBLEMS / "infeasible_stance.toml"), 1e-12)
    for obj in ("min_norm", "feasible", "min_peak", "max_margin"):
        sol = _gate(prob, obj)
        assert sol.status != "optimal" or np.all(
            np.einsum("ij,ij->i", sol.forces, [c.normal for c in prob.contacts]) >= 0
        )


def test_regression_min_peak_surface_tiny_mu():
    """issue #11: a min_peak surface case with mu = 3.6e-6 had vertex forces of -31..-47 N."""
    prob = _with_mu(fd.load_problem(strat.PROBLEMS / "humanoid_double_support.toml"), 3.6e-6)
    _gate(prob, "min_peak")
    _gate(prob.replace(body=fd.Body(mass=60.0, com=[0.02, 0.0, 0.9])), "min_peak")


def test_regression_grasp_load_1e5():
    """issue #11: three_finger_grasp with mass, wrench and bounds x 1e5 was 'infeasible
    (verified: False)'; it must keep the nominal status and scaled answer.
    """
    prob = fd.load_problem(strat.PROBLEMS / "three_finger_grasp.toml")
    nominal = _gate(prob)
    big = _gate(strat.scale_problem(prob, 1e5, 1.0))
    assert big.status == nominal.status == "optimal"
    assert np.abs(big.forces / 1e5 - nominal.forces).max() <= 1e-7 * ref.Geometry.of(prob).F


def test_regression_huge_normals():
    """issue #11: normals [0, 0, 1e200] overflowed to zero and gave a wrong infeasible."""
    prob = fd.load_problem(strat.PROBLEMS / "quadruped_flat.toml")
    contacts = tuple(
        fd.PointContact(name=c.name, position=c.position, normal=c.normal * 1e200, mu=c.mu)
        for c in prob.contacts
    )
    big = prob.replace(contacts=contacts)
    for c, c0 in zip(big.contacts, prob.contacts, strict=True):
        assert np.allclose(c.normal, c0.normal, rtol=0, atol=1e-15)
    a, b = _gate(prob), _gate(big)
    assert a.status == b.status == "optimal"
    np.testing.assert_allclose(b.forces, a.forces, rtol=0, atol=1e-9 * ref.Geometry.of(prob).F)


def test_regression_min_friction_humanoid_least_norm():
    """issue #11: min_friction on the humanoid returned forces 1.3 % above the least-norm
    distribution at mu_required; the answer must be the reference's least-norm one.
    """
    prob = fd.load_problem(strat.PROBLEMS / "humanoid_double_support.toml")
    sol = _gate(prob, "min_friction")
    assert sol.status == "optimal"
    geo = ref.Geometry.of(prob)
    st_, _, mu_hi, forces = ref.Reference(geo).min_friction()
    assert st_ == "optimal"
    assert abs(sol.mu_required - mu_hi) <= 1e-8 * max(mu_hi, 1e-3)
    assert np.abs(sol.forces - forces).max() <= TAU_F * geo.F


def test_regression_min_friction_check_uses_mu_required():
    """issue #11: Solution.check() on a min_friction answer checked the contacts' own mu."""
    prob = _with_mu(fd.load_problem(strat.PROBLEMS / "hexapod_tripod_slope.toml"), 0.05)
    sol = fd.solve(prob, objective="min_friction")
    assert sol.status == "optimal"
    adm = sol.check()
    geo = ref.Geometry.of(prob)
    assert ref.check_distribution(geo, sol, mu_common=sol.mu_required).ok()
    assert max(adm.residual, adm.cone_violation, adm.bound_violation) <= 1e-8 * geo.F


# ----- the reference itself ---------------------------------------------------------------
def test_reference_known_answers():
    """The independent formulation reproduces the shipped problems' analytic answers."""
    hexa = fd.load_problem(strat.PROBLEMS / "hexapod_tripod_slope.toml")
    R = ref.Reference(ref.Geometry.of(hexa))
    st_, _, mu_hi, forces = R.min_friction()
    assert st_ == "optimal"
    assert mu_hi == pytest.approx(math.tan(math.radians(10)), rel=1e-9)
    np.testing.assert_allclose(forces, np.tile([0, 0, 12 * 9.81 / 3], (3, 1)), atol=1e-6)
    st_, level, _ = ref.Reference(ref.Geometry.of(hexa)).max_margin()
    assert st_ == "optimal"
    assert level == pytest.approx(math.atan(0.5) - math.radians(10), abs=1e-9)
    box = fd.load_problem(strat.PROBLEMS / "box_on_wedge.toml")
    st_, _, mu_hi, forces = ref.Reference(ref.Geometry.of(box)).min_friction()
    assert st_ == "optimal" and mu_hi <= 1e-9
    np.testing.assert_allclose(np.linalg.norm(forces, axis=1), 12.2625, rtol=1e-7)
    bad = fd.load_problem(strat.PROBLEMS / "infeasible_stance.toml")
    st_, delta = ref.Reference(ref.Geometry.of(bad)).feasibility_margin()
    assert delta < -BOUNDARY
    sol = fd.solve(bad)
    assert sol.status == "infeasible"
    assert ref.check_certificate(ref.Geometry.of(bad), sol.certificate).ok
    # a certificate that is not one: its value turned negative
    flipped = type(sol.certificate)(
        -sol.certificate.y, sol.certificate.lower, sol.certificate.upper, 0.0, False
    )
    assert not ref.check_certificate(ref.Geometry.of(bad), flipped).ok


def test_reference_squeeze_known_answer(tmp_path):
    """Two fingers at (±1, 0, 0) whose normals lean by α (tan α = 0.3) off the line
    joining them: a squeeze along that line needs μ = tan α, and the weight's share makes
    any finite squeeze need more, so min_friction's infimum tan α is not attained (the
    squeeze grows like (μ - tan α)^-1/2).  The reference's squeeze bisection finds tan α.
    """
    c, s = math.cos(math.atan(0.3)), math.sin(math.atan(0.3))
    (tmp_path / "p.toml").write_text(
        'kind = "distribution"\n[body]\nmass = 1.0\ncom = [0.0, 0.0, 0.0]\n'
        '[objective]\nname = "min_friction"\n'
        f"[[contacts]]\nposition = [1.0, 0.0, 0.0]\nnormal = [{-c}, {s}, 0.0]\nmu = 1.0\n"
        f"[[contacts]]\nposition = [-1.0, 0.0, 0.0]\nnormal = [{c}, {s}, 0.0]\nmu = 1.0\n"
    )
    problem = fd.load_problem(tmp_path / "p.toml")
    sol = fd.solve(problem)
    assert sol.status == "not_attained"
    assert sol.mu_required == pytest.approx(0.3, rel=1e-8)
    R = ref.Reference(ref.Geometry.of(problem))
    st_, lo, hi = R.recession_friction()
    assert st_ == "optimal"
    assert lo == pytest.approx(0.3, rel=1e-9) and hi == pytest.approx(0.3, rel=1e-9)
