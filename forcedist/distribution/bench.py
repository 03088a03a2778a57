"""Core benchmark cases: min_norm on the shipped stances against the §12 baselines.

Baselines, all in this process on the same problem and load sequence:
- ``bare clarabel (prebuilt)``: Clarabel on matrices built once, only ``b`` changed;
- ``cvxpy rebuilt each call``: a fresh cvxpy problem per load (world coordinates);
- ``cvxpy DPP (parameters)``: one parametrised cvxpy problem, the load a Parameter;
- ``qpsolvers pyramid``: the 8-facet inner pyramid QP through qpsolvers.
forcedist's routes are ``forcedist.solve`` (builds everything per call) and
``Distributor.solve`` (keeps the structure).  Ratios are against bare Clarabel.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .._optional import optional_import
from ..bench.timing import PROBLEMS, BenchRow, Cases, row, skip, time_calls, with_ratios
from ..errors import MissingExtraError
from ..io import load_problem
from ..layout import Layout
from ..solve import solve
from .body import Body
from .distributor import Distributor
from .objectives import get_objective
from .problem import DistributionProblem

if TYPE_CHECKING:
    import cvxpy as cp

CASES = Cases()
"""This module's benchmark cases."""

CVXPY_BASELINES = "the cvxpy baselines"


def _loads(problem, count: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    w = problem.wrench
    scale = np.linalg.norm(w[:3])
    return [
        w + np.concatenate([rng.normal(0, 0.03 * scale, 3), rng.normal(0, 0.3, 3)])
        for _ in range(count)
    ]


def cvxpy_world_constraints(contacts, reference_point, wrench) -> tuple[cp.Variable, list]:
    """The baseline's statement in cvxpy.

    World forces ``F`` (n, 3) [N], equilibrium about ``reference_point`` under ``wrench``
    (an array or a cvxpy Parameter, (6,)) and the exact friction cones.
    """
    with optional_import("cvxpy", CVXPY_BASELINES):
        import cvxpy as cp

    o = reference_point
    f = cp.Variable((len(contacts), 3))
    moment = wrench[3:]
    cons = []
    for i, c in enumerate(contacts):
        r = c.position - o
        moment = moment + cp.hstack(
            [
                r[1] * f[i, 2] - r[2] * f[i, 1],
                r[2] * f[i, 0] - r[0] * f[i, 2],
                r[0] * f[i, 1] - r[1] * f[i, 0],
            ]
        )
        fn = f[i] @ c.normal
        cons.append(cp.norm(f[i] - cp.multiply(fn, c.normal)) <= c.mu * fn)
    cons += [cp.sum(f, axis=0) + wrench[:3] == 0, moment == 0]
    return f, cons


def _cvxpy_problem(problem, wrench_param):
    import cvxpy as cp  # present: cvxpy_world_constraints checked

    contacts = problem.contacts
    f, cons = cvxpy_world_constraints(contacts, problem.reference_point, wrench_param)
    obj = cp.Minimize(sum(c.weight * cp.sum_squares(f[i]) for i, c in enumerate(contacts)))
    return cp.Problem(obj, cons)


def min_norm_case(file: str, repeat: int) -> list[BenchRow]:
    """The rows of the min_norm case of ``problems/<file>`` (``repeat`` calls each)."""
    import clarabel

    from ..backends.clarabel_backend import _cones, _settings

    problem = load_problem(PROBLEMS / file, DistributionProblem)
    case = f"min_norm/{file.removesuffix('.toml')}"
    loads = _loads(problem, repeat)
    it = iter(())

    def cycle():
        nonlocal it
        try:
            return next(it)
        except StopIteration:
            it = iter(loads)
            return next(it)

    o = problem.reference_point
    layout = Layout(problem)
    prog = get_objective("min_norm").build(layout, {})
    solver = clarabel.DefaultSolver(prog.P, prog.q, prog.A, prog.b, _cones(prog), _settings(True))

    def bare():
        b = prog.b.copy()
        b[prog.rows["equilibrium"]] = -cycle()
        solver.update(b=b)
        return solver.solve()

    def fresh():
        w = cycle()
        return solve(problem.replace(body=Body(mass=0.0, point=o, wrench=w)))

    dist = Distributor(problem)

    def distributor():
        return dist.solve(wrench=cycle())

    rows = [
        row(case, "bare clarabel (prebuilt)", time_calls(bare, repeat)),
        row(case, "forcedist Distributor.solve", time_calls(distributor, repeat)),
        row(case, "forcedist solve (fresh)", time_calls(fresh, repeat)),
    ]
    try:
        rows += _cvxpy_rows(problem, case, cycle, repeat)
    except MissingExtraError as err:
        skip(f"{case}: {CVXPY_BASELINES}", err)
    try:
        rows.append(_qpsolvers_row(problem, case, cycle, repeat))
    except MissingExtraError as err:
        skip(f"{case}: the qpsolvers baseline", err)
    return with_ratios(rows, "bare clarabel (prebuilt)")


def _cvxpy_rows(problem, case: str, cycle, repeat: int) -> list[BenchRow]:
    dpp_solve = _dpp_call(problem, cycle)  # (MissingExtraError without cvxpy)

    def rebuilt():
        p = _cvxpy_problem(problem, cycle())
        p.solve(solver="CLARABEL")

    return [
        row(case, "cvxpy DPP (parameters)", time_calls(dpp_solve, max(repeat // 4, 5))),
        row(case, "cvxpy rebuilt each call", time_calls(rebuilt, max(repeat // 10, 5))),
    ]


def _dpp_call(problem, nxt: Callable[[], np.ndarray]) -> Callable[[], object]:
    """A call of cvxpy with the load a ``Parameter`` (DPP: canonicalised once) set to ``nxt()``."""
    with optional_import("cvxpy", CVXPY_BASELINES):
        import cvxpy as cp

    param = cp.Parameter(6)
    dpp = _cvxpy_problem(problem, param)

    def call():
        param.value = nxt()
        return dpp.solve(solver="CLARABEL")

    return call


def _qpsolvers_row(problem, case: str, cycle, repeat: int) -> BenchRow:
    from ..cones import ConeSpec

    # without qpsolvers, get_backend raises SolverNotAvailableError (a MissingExtraError)
    pyr = Distributor(problem.with_cone(ConeSpec("pyramid", 8, "inner")), solver="qpsolvers")

    def qp():
        return pyr.solve(wrench=cycle())

    return row(case, "qpsolvers pyramid (8 facets)", time_calls(qp, repeat))


@CASES.case("min_norm/quadruped_flat")
def _quadruped(repeat: int) -> list[BenchRow]:
    return min_norm_case("quadruped_flat.toml", repeat)


@CASES.case("min_norm/humanoid_double_support")
def _humanoid(repeat: int) -> list[BenchRow]:
    return min_norm_case("humanoid_double_support.toml", repeat)


# ----- docs/design.md §30: the performance targets -----------------------------------------
def _fresh_bare(prog, cones, settings):
    """A fresh bare Clarabel solve of a prebuilt program: ``refill(b)`` then solve."""
    import clarabel

    def call(b):
        return clarabel.DefaultSolver(prog.P, prog.q, prog.A, b, cones, settings).solve()

    return call


def _pushes(problem, frac: float, count: int, seed: int) -> list[np.ndarray]:
    """Loads: the problem's own plus a horizontal push of ``frac`` of the vertical load."""
    rng = np.random.default_rng(seed)
    w = problem.wrench
    vertical = abs(float(w[2]))
    out = []
    for th in rng.uniform(0.0, 2 * np.pi, count):
        p = w.copy()
        p[:2] += frac * vertical * np.array([np.cos(th), np.sin(th)])
        out.append(p)
    return out


HIT, MISS = 0.05, 0.38
"""Push fractions of the quadruped's weight: the least-norm point stays in the cones at
``HIT`` and leaves them at ``MISS`` (every such stance is still feasible)."""


@CASES.case("performance/quadruped_min_norm")
def _performance_quadruped(repeat: int) -> list[BenchRow]:
    """Distributor, one-shot solve and baselines on hit and missed loads (docs §30)."""
    import clarabel

    from ..backends.clarabel_backend import _cones, _settings
    from ..bench.timing import against, time_interleaved

    problem = load_problem(PROBLEMS / "quadruped_flat.toml", DistributionProblem)
    case = "performance/quadruped_min_norm"
    layout = Layout(problem)
    prog = get_objective("min_norm").build(layout, {})
    cones = _cones(prog)
    eq = prog.rows["equilibrium"]
    kept = clarabel.DefaultSolver(prog.P, prog.q, prog.A, prog.b, cones, _settings(True))
    fresh = _fresh_bare(prog, cones, _settings(False))
    o = problem.reference_point
    loads = {"hit": _pushes(problem, HIT, 50, 1), "miss": _pushes(problem, MISS, 50, 2)}
    built = {
        k: [problem.replace(body=Body(mass=0.0, point=o, wrench=w)) for w in v]
        for k, v in loads.items()
    }
    on, off = Distributor(problem), Distributor(problem, fast_path=False)
    rows: list[BenchRow] = []
    for kind in ("hit", "miss"):
        nxt = _cycle(loads[kind])
        nxp = _cycle(built[kind])

        def bare(nxt=nxt):
            b = prog.b.copy()
            b[eq] = -nxt()
            kept.update(b=b)
            return kept.solve()

        def bare_fresh(nxt=nxt):
            b = prog.b.copy()
            b[eq] = -nxt()
            return fresh(b)

        fns: dict[str, Callable[[], object]] = {
            "bare": bare,
            "fresh": bare_fresh,
            "on": functools.partial(_next_solve, on, nxt),
            "off": functools.partial(_next_solve, off, nxt),
            "solve": functools.partial(_next_one_shot, nxp),
        }
        if kind == "hit":
            try:  # the peer in the same interleaved rounds (its caches as cold as ours)
                fns["klampt"] = _klampt_call(problem)
            except MissingExtraError as err:
                skip(f"{case}: the Klampt com_equilibrium peer", err)
        t = time_interleaved(fns, repeat)
        base = row(case, f"bare clarabel update(b)+solve [{kind} loads]", t["bare"])
        fresh_row = row(case, f"bare clarabel fresh, prebuilt [{kind} loads]", t["fresh"])
        dist_on = row(case, f"Distributor.solve [{kind} loads]", t["on"])
        dist_off = row(case, f"Distributor.solve fast_path=False [{kind}]", t["off"])
        one = row(case, f"forcedist.solve, built problem [{kind}]", t["solve"])
        against(dist_on, base, "<= 0.333x (>= 3x faster)" if kind == "hit" else "<= 1.5x")
        against(dist_off, base, "<= 1.5x")
        against(one, fresh_row, "<= 2.5x")
        dist_on.notes["route"] = on.last_route
        for r, d in ((dist_on, on), (dist_off, off)):  # (docs/design.md §30.8)
            r.notes["kernels"] = "compiled (numba)" if d.compiled else "Python"
        rows += [base, fresh_row, dist_on, dist_off, one]
        if kind == "miss":
            try:
                rows += _dpp_rows(problem, case, loads[kind], off, repeat)
            except MissingExtraError as err:
                skip(f"{case}: {CVXPY_BASELINES}", err)
        if "klampt" in t:
            rows.append(_klampt_row(case, t["klampt"], dist_on))
    build = time_calls(
        lambda: problem.replace(body=Body(mass=0.0, point=o, wrench=loads["hit"][0])), repeat
    )
    rows.append(row(case, "problem construction + validation (not in the above)", build))
    return rows


def _next_solve(dist: Distributor, nxt: Callable[[], np.ndarray]) -> object:
    return dist.solve(wrench=nxt())


def _next_one_shot(nxt: Callable[[], DistributionProblem]) -> object:
    return solve(nxt())


def _cycle(items: list):
    state = {"i": 0}

    def nxt():
        item = items[state["i"] % len(items)]
        state["i"] += 1
        return item

    return nxt


def _dpp_rows(problem, case: str, loads: list, off: Distributor, repeat: int) -> list[BenchRow]:
    """The cvxpy DPP peer against ``Distributor(fast_path=False)``, in rounds of their own.

    Rounds of ten calls of each (:func:`~forcedist.bench.timing.time_interleaved`'s
    ``block``): a call of cvxpy touches so much memory that the call after it, of either,
    runs with caches colder than in its own loop; in blocks both are timed as they run in
    a loop of their own.
    """
    from ..bench.timing import against, time_interleaved

    fns: dict[str, Callable[[], object]] = {
        "off": functools.partial(_next_solve, off, _cycle(loads)),
        "dpp": _dpp_call(problem, _cycle(loads)),
    }
    n = max(repeat // 4, 10)
    t = time_interleaved(fns, n, block=10)
    mine = row(case, "Distributor.solve fast_path=False [miss, blocks of 10]", t["off"])
    peer = row(case, "cvxpy DPP (speed-up of Distributor, fast off)", t["dpp"])
    return [mine, against(peer, mine, ">= 10x", invert=False)]


def _klampt_call(problem) -> Callable[[], object]:
    """Klampt's ``com_equilibrium`` (a C++ LP, 4-edge pyramids) on the same stance."""
    with optional_import("klampt", "the Klampt com_equilibrium peer", "bench"):
        import klampt  # type: ignore[import-not-found, import-untyped, unused-ignore]

    contacts = [
        [*map(float, c.position), *map(float, c.normal), float(c.mu)] for c in problem.contacts
    ]
    mass = problem.body.mass
    fext = [0.0, 0.0, -9.81 * mass]
    com = [float(v) for v in problem.body.com]
    return functools.partial(klampt.com_equilibrium, contacts, fext, com)


def _klampt_row(case: str, times: np.ndarray, dist_row: BenchRow) -> BenchRow:
    """The Klampt peer's row, timed in the Distributor's interleaved rounds.

    Its ratio is its time over the ``Distributor``'s on loads that hit the closed form:
    ``>= 1x`` means forcedist is the faster.
    """
    r = row(case, "Klampt com_equilibrium (over Distributor, hit)", times)
    r.ratio_to = dist_row.method
    r.ratio = r.median_s / dist_row.median_s
    r.target = ">= 1x (forcedist faster)"
    return r


@CASES.case("performance/batch_10000")
def _performance_batch(repeat: int) -> list[BenchRow]:
    """10,000 same-layout stances, half of them missing the closed form, against a loop."""
    import time as _time

    from ..backends.clarabel_backend import _cones, _settings
    from ..bench.timing import against
    from ..solve import solve_many

    problem = load_problem(PROBLEMS / "quadruped_flat.toml", DistributionProblem)
    case = "performance/batch_10000"
    count = 10_000
    o = problem.reference_point
    loads = _pushes(problem, HIT, count // 2, 3) + _pushes(problem, MISS, count - count // 2, 4)
    problems = [problem.replace(body=Body(mass=0.0, point=o, wrench=w)) for w in loads]
    layout = Layout(problem)
    prog = get_objective("min_norm").build(layout, {})
    fresh = _fresh_bare(prog, _cones(prog), _settings(False))
    eq = prog.rows["equilibrium"]

    def loop():
        for w in loads:
            b = prog.b.copy()
            b[eq] = -w
            fresh(b)

    def timed(fn) -> np.ndarray:
        t0 = _time.perf_counter()
        fn()
        return np.array([_time.perf_counter() - t0])

    base = row(case, "loop of fresh bare clarabel (10,000)", timed(loop))
    out: list = []
    batch = row(
        case, "solve_many (10,000, half missing)", timed(lambda: out.extend(solve_many(problems)))
    )
    routes = [s.info.get("batch", "") for s in out]
    miss = sum("closed-form" not in r for r in routes) / len(routes)
    newton = sum(r.startswith("dual Newton") for r in routes) / len(routes)
    exact = sum(r.startswith("solver") for r in routes) / len(routes)
    sample = range(0, count, max(count // 200, 1))
    diff = max(
        float(np.abs(out[i].forces - solve(problems[i]).forces).max() / np.abs(out[i].forces).max())
        for i in sample
        if out[i].ok
    )
    batch.notes.update(
        {
            "miss_fraction": miss,  # left the closed form's cones
            "dual_newton_fraction": newton,  # of all: certified by the batched dual Newton
            "exact_solver_fraction": exact,  # of all: the exact solver one by one
            "max_rel_diff_vs_solve": diff,
        }
    )
    against(batch, base, "<= 0.2x (>= 5x throughput)")
    hits = problems[: count // 2]
    hit_row = row(case, "solve_many (5,000, all hit)", timed(lambda: solve_many(hits)))
    hit_base = row(
        case,
        "loop of fresh bare clarabel (5,000 hit loads)",
        timed(lambda: [fresh(_refill(prog, eq, w)) for w in loads[: count // 2]]),
    )
    against(hit_row, hit_base, "<= 0.2x (>= 5x throughput)")
    return [base, batch, hit_base, hit_row]


def _refill(prog, eq, w):
    b = prog.b.copy()
    b[eq] = -w
    return b


@CASES.case("performance/scaling")
def _performance_scaling(repeat: int) -> list[BenchRow]:
    """forcedist.solve against a fresh bare Clarabel solve at 10 to 10,000 contacts."""
    import resource
    import tracemalloc

    from ..backends.clarabel_backend import _cones, _settings
    from ..bench.timing import against, time_interleaved

    case = "performance/scaling"
    rows: list[BenchRow] = []
    for n in (10, 100, 1000, 10_000):
        calls = max(1, min(repeat, {10: 50, 100: 20, 1000: 5, 10_000: 2}[n]))
        problem = ring_problem(n)
        layout = Layout(problem)
        prog = get_objective("min_norm").build(layout, {})
        fresh = _fresh_bare(prog, _cones(prog), _settings(False))
        # every forcedist call builds the layout and program afresh (no kept structure,
        # §30.3); one call of each route per round, as in the other performance cases
        t = time_interleaved(
            {
                "bare": functools.partial(fresh, prog.b),
                "exact": functools.partial(_uncached, problem, False),
                "fast": functools.partial(_uncached, problem, True),
                "build": functools.partial(ring_problem, n),
            },
            calls,
            1,
        )
        base = row(case, f"bare clarabel fresh, prebuilt [{n} contacts]", t["bare"])
        exact = row(case, f"forcedist.solve fast_path=False [{n}]", t["exact"])
        fast = row(case, f"forcedist.solve (closed form) [{n}]", t["fast"])
        build = row(case, f"problem construction + validation [{n}]", t["build"])
        tracemalloc.start()
        solve(problem, fast_path=False)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        exact.notes["python_peak_MB"] = peak / 1e6
        exact.notes["process_max_rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
        # the target is set at 100 contacts and up; at 10 the ratio is shown bare
        against(exact, base, "<= 2x" if n >= 100 else "")
        against(fast, base)
        rows += [base, exact, fast, build]
    return rows


def _uncached(problem: DistributionProblem, fast_path: bool) -> object:
    """``forcedist.solve`` with no structure kept from an earlier call."""
    from .solver import clear_structures

    clear_structures()
    return solve(problem, fast_path=fast_path)


def ring_problem(n: int, push: float = 0.2) -> DistributionProblem:
    """``n`` point contacts on a unit circle under 100 kg, pushed by ``push`` of its weight."""
    from ..contacts import PointContact

    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    contacts = tuple(
        PointContact(
            name=f"c{i}",
            position=np.array([np.cos(t), np.sin(t), 0.0]),
            normal=np.array([0.0, 0.0, 1.0]),
            mu=0.6,
        )
        for i, t in enumerate(th)
    )
    w = np.array([push * 981.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    return DistributionProblem(
        contacts=contacts, body=Body(mass=100.0, com=np.array([0.1, 0.05, 0.5]), wrench=w)
    )
