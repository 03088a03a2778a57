"""Benchmark cases of ``max_margin`` (issue 3): the fast exact method against ``min_norm``
on the same problem (target <= 6x) and against bisection to 1e-9 (target >= 5x faster).

Every route is the full :func:`forcedist.solve` call (problem layout, solves, Solution),
run in this process on the same sequence of slightly perturbed loads.
"""

from __future__ import annotations

import numpy as np

from .backends import get_backend
from .bench import PROBLEMS, BenchRow, register_case, row, time_calls, with_ratios
from .io import load_problem
from .layout import Layout
from .margin_algorithms import Opening, OpeningProgram, bisection, fast
from .problem import Body
from .solve import solve

FILES = ("hexapod_tripod_slope.toml", "three_finger_grasp.toml",
         "humanoid_double_support.toml", "quadruped_flat.toml")


def _perturbed(problem, count: int, seed: int = 0) -> list:
    """``count`` copies of ``problem`` with the extra wrench perturbed (a few % of the load)."""
    rng = np.random.default_rng(seed)
    b = problem.body
    scale = max(float(np.linalg.norm(problem.wrench[:3])), 1.0)
    out = []
    for _ in range(count):
        extra = b.wrench + np.concatenate([rng.normal(0, 0.02 * scale, 3),
                                           rng.normal(0, 0.002 * scale, 3)])
        body = Body(mass=b.mass, com=b.com, gravity=b.gravity, wrench=extra, point=b.point)
        out.append(problem.replace(body=body))
    return out


def _cycler(items: list):
    state = {"i": 0}

    def nxt():
        item = items[state["i"] % len(items)]
        state["i"] += 1
        return item

    return nxt


def margin_case(file: str, repeat: int) -> list[BenchRow]:
    """Rows of one problem file: min_norm, max_margin fast, max_margin bisection 1e-9."""
    base = load_problem(PROBLEMS / file)
    case = f"max_margin/{file.removesuffix('.toml')}"
    problems = _perturbed(base, 20)
    feasible = [p for p in problems if solve(p, objective="max_margin").status == "optimal"]
    problems = feasible or problems
    solves = {}

    def route(**kw):
        nxt = _cycler(problems)

        def call():
            sol = solve(nxt(), objective="max_margin", **kw)
            solves.setdefault(kw.get("algorithm", "fast"), []).append(sol.info["solves"])
            return sol

        return call

    nxt_norm = _cycler(problems)
    t_norm = time_calls(lambda: solve(nxt_norm(), objective="min_norm"), repeat)
    t_fast = time_calls(route(), repeat)
    t_bis = time_calls(route(algorithm="bisection", tol=1e-9), max(10, repeat // 4))
    rows = [
        row(case, "forcedist.solve min_norm", t_norm),
        row(case, "max_margin fast", t_fast,
            notes={"solves_median": float(np.median(solves["fast"]))}),
        row(case, "max_margin bisection tol=1e-9", t_bis,
            notes={"solves_median": float(np.median(solves["bisection"]))}),
    ]
    rows = with_ratios(rows, "forcedist.solve min_norm", {"max_margin fast": "<= 6x"})
    speed = row(case, "max_margin fast (vs bisection)", t_fast,
                notes={"speedup": float(np.median(t_bis) / np.median(t_fast))})
    speed.ratio_to = "max_margin bisection tol=1e-9"
    speed.ratio = speed.median_s / rows[2].median_s
    speed.target = "<= 0.2x (>= 5x faster)"
    # the level searches alone, on programs assembled once (no layout, no final solve)
    progs = [OpeningProgram(Layout(p), get_backend(), Opening(
        np.array([c.priority for c in p.contacts]), np.zeros(len(p.contacts))))
        for p in problems]
    nxt_f, nxt_b = _cycler(progs), _cycler(progs)
    s_fast = time_calls(lambda: fast(nxt_f(), 0.0), repeat)
    s_bis = time_calls(lambda: bisection(nxt_b(), 0.0, 1e-9), max(10, repeat // 4))
    search = [row(case, "level search only: bisection 1e-9", s_bis),
              row(case, "level search only: fast", s_fast)]
    search = with_ratios(search, "level search only: bisection 1e-9",
                         {"level search only: fast": "<= 0.2x"})
    return [*rows, speed, *search]


for _file in FILES:
    register_case(f"max_margin/{_file.removesuffix('.toml')}")(
        lambda repeat, _f=_file: margin_case(_f, repeat))
