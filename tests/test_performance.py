"""The performance routes (docs/design.md §30): sparse programs, the closed form, batches.

Every answer of a fast route is checked against the interior-point route it replaces:
the closed-form least-norm point against Clarabel (forces, duals), batches against
one-by-one :func:`forcedist.solve`, and sparse builds against the dense statement.
"""

from __future__ import annotations

import dataclasses
import math
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st

import forcedist as fd
from forcedist.conic import ProgramBuilder
from forcedist.contacts import PointContact, SoftFingerContact
from forcedist.distribution.fastpath import SOLVER_LABEL, ConeCheck, LeastNorm
from forcedist.distribution.objectives import get_objective
from forcedist.distribution.solver import NEWTON_LABEL
from forcedist.layout import Layout

QUAD = PROBLEMS / "quadruped_flat.toml"
MG = 30 * 9.81


def ring(n: int, lateral: float = 0.0, mass: float = 100.0) -> fd.DistributionProblem:
    """``n`` point contacts on a unit circle under a body with an offset centre of mass."""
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
    body = fd.Body(
        mass=mass, com=np.array([0.1, 0.05, 0.5]), wrench=np.array([lateral, 0, 0, 0, 0, 0.0])
    )
    return fd.DistributionProblem(contacts=contacts, body=body)


def _with_load(p: fd.DistributionProblem, w: np.ndarray) -> fd.DistributionProblem:
    return p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=w))


def _push(frac: float, theta: float) -> np.ndarray:
    w = fd.load_problem(QUAD).wrench.copy()
    w[:2] += frac * MG * np.array([np.cos(theta), np.sin(theta)])
    return w


# ----- sparse builds ---------------------------------------------------------------------
def test_sparse_builder_matches_dense_blocks():
    """Triplet blocks and dense blocks assemble to the same program, in cone order."""
    dense, sparse = ProgramBuilder(4), ProgramBuilder(4)
    rows = [
        ("soc", np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]])),
        ("zero", np.eye(4)[:2]),
    ]
    rows.append(("nonneg", np.array([[0.0, 0, 0, 2.0]])))
    for kind, D in rows:
        dense.add_in_cone(kind, D)
        r, c = np.nonzero(D)
        sparse.add_in_cone_triplets(kind, r, c, D[r, c], np.zeros(D.shape[0]))
    a, b = dense.build(None, np.zeros(4)), sparse.build(None, np.zeros(4))
    assert (a.A != b.A).nnz == 0 and [c.kind for c in a.cones] == ["zero", "nonneg", "soc"]


@pytest.mark.parametrize(
    "name", ["quadruped_flat", "humanoid_double_support", "three_finger_grasp"]
)
def test_layout_sparse_maps_equal_dense_definition(name):
    lay = Layout(fd.load_problem(PROBLEMS / f"{name}.toml"))
    x = np.random.default_rng(0).normal(size=lay.nx)
    agg = lay.aggregate(x)
    for i, _c in enumerate(lay.contacts):
        f = sum(
            a.frame @ lay.local(k, x)[:3]
            for k, a in enumerate(lay.atoms)
            if lay.atom_contact[k] == i
        )
        assert np.allclose(agg.forces[i], f, atol=1e-12)
    assert np.allclose(
        lay.normal_matrix @ x,
        agg.forces @ np.zeros(3)
        + [
            sum(lay.local(k, x)[2] for k in range(len(lay.atoms)) if lay.atom_contact[k] == i)
            for i in range(lay.n)
        ],
    )


def test_program_memory_is_linear_in_the_contacts():
    """Building the 5,000-contact program allocates O(n): below 40 kB per contact."""
    p = ring(5000)
    tracemalloc.start()
    lay = Layout(p)
    prog = get_objective("min_norm").build(lay, {})
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert prog.A.nnz < 20 * 5000
    assert peak < 40e3 * 5000  # a dense (m, nv) block alone would be 5000 * 15000 * 8 B


@pytest.mark.parametrize("n", [1000, 5000])
def test_large_ring_solves_and_agrees_with_the_closed_form(n):
    p = ring(n, lateral=150.0)
    exact = fd.solve(p, fast_path=False, polish="active-set")
    fast = fd.solve(p)
    assert exact.status == fast.status == "optimal"
    assert fast.solver == SOLVER_LABEL
    scale = np.abs(exact.forces).max()
    assert np.abs(fast.forces - exact.forces).max() <= 1e-6 * scale


def test_min_peak_builds_with_sparse_caps():
    p = ring(200, lateral=50.0)
    sol = fd.solve(p, objective="min_peak")
    assert sol.status == "optimal"
    peak = np.linalg.norm(sol.forces, axis=1).max()
    assert peak == pytest.approx(sol.info["peak"], rel=1e-6)


# ----- the closed form ---------------------------------------------------------------------
@settings(max_examples=ci_examples(60, 25), deadline=None)
@given(
    frac=st.floats(0.0, 0.42),
    theta=st.floats(0.0, 6.283),
    kind=st.sampled_from(["exact", "pyramid"]),
)
def test_closed_form_equals_clarabel_hit_or_miss(frac, theta, kind):
    """Whichever route is taken, the answer is Clarabel's: forces and equilibrium duals."""
    p = _with_load(fd.load_problem(QUAD), _push(frac, theta))
    fast, exact = (
        fd.solve(p, cone=kind),
        fd.solve(p, cone=kind, fast_path=False, polish="active-set"),
    )
    assert exact.solver == "clarabel"
    if exact.status != "optimal":
        assert fast.status == exact.status
        return
    assert fast.status == "optimal"
    scale = np.abs(exact.forces).max()
    assert np.abs(fast.forces - exact.forces).max() <= 1e-7 * scale
    assert np.allclose(fast.equilibrium_duals, exact.equilibrium_duals, rtol=1e-5, atol=1e-6)
    if fast.solver == SOLVER_LABEL:  # a hit: certified inside every cone, the gate passes
        assert fast.check().passed


def test_fast_path_is_hit_for_a_vertical_load_and_missed_for_a_large_push():
    d = fd.Distributor(fd.load_problem(QUAD))
    assert d.solve().solver == SOLVER_LABEL and d.last_route == "closed-form"
    miss = d.solve(wrench=_push(0.38, 0.3))
    assert miss.solver == NEWTON_LABEL and d.last_route == "dual-newton"
    assert (
        fd.Distributor(fd.load_problem(QUAD), fast_path=False, polish="active-set").solve().solver
        == "clarabel"
    )


def test_rank_deficient_grasp_two_fingers():
    """Two opposed fingers: G has rank 5; a load in its range is balanced, one outside not."""
    fingers = tuple(
        PointContact(
            name=n, position=np.array([s * 0.05, 0, 0]), normal=np.array([-s, 0, 0.0]), mu=0.5
        )
        for n, s in (("a", 1.0), ("b", -1.0))
    )
    p = fd.DistributionProblem(
        contacts=fingers, body=fd.Body(mass=0.0, wrench=np.array([0, 0, -1.0, 0, 0, 0]))
    )
    lay = Layout(p)
    least = LeastNorm.of(lay)
    assert least.rank == 5
    fast, exact = fd.solve(p), fd.solve(p, fast_path=False, polish="active-set")
    assert exact.status == fast.status
    if exact.ok:
        assert np.allclose(fast.forces, exact.forces, atol=1e-7)
    twist = np.array([0, 0, 0, 1.0, 0, 0])  # a moment about the finger axis: out of range
    d = least.correction(twist)
    assert not least.balanced(d, twist)


def test_cone_check_never_accepts_a_point_outside():
    """A point just outside the cone (by one part in 1e15) is refused; one inside accepted."""
    p = fd.load_problem(QUAD)
    lay = Layout(p)
    prog = get_objective("min_norm").build(lay, {})
    check = ConeCheck(prog, prog.rows["equilibrium"])
    x = np.zeros(lay.nx)
    for k in range(4):
        x[3 * k : 3 * k + 3] = [0.6 * 10.0, 0.0, 10.0]  # on the boundary exactly
    assert not check.inside(x)
    x[2::3] *= 1 + 1e-12
    assert check.inside(x)
    X = np.column_stack([x, -x])
    assert list(check.inside(X)) == [True, False]


def test_soft_finger_torsion_weight_in_the_closed_form():
    fingers = tuple(
        SoftFingerContact(
            name=f"f{i}",
            position=np.array([0.05 * np.cos(t), 0.05 * np.sin(t), 0.0]),
            normal=-np.array([np.cos(t), np.sin(t), 0.0]),
            mu=0.8,
            torsion=0.01,
            fn_min=1.0,
        )
        for i, t in enumerate((0.0, 2.1, 4.2))
    )
    p = fd.DistributionProblem(contacts=fingers, body=fd.Body(mass=0.2))
    fast, exact = fd.solve(p), fd.solve(p, fast_path=False, polish="active-set")
    assert exact.ok and fast.ok
    assert np.allclose(fast.forces, exact.forces, atol=1e-7)
    assert np.allclose(fast.moments, exact.moments, atol=1e-8)


def test_track_fast_path_in_the_distributor():
    p = fd.load_problem(QUAD)
    ref = fd.solve(p)
    d = fd.Distributor(p, objective="track", reference=ref)
    w = _push(0.05, 1.0)
    fast = d.solve(wrench=w)
    exact = fd.solve(
        _with_load(p, w), objective="track", reference=ref, fast_path=False, polish="active-set"
    )
    assert fast.solver == SOLVER_LABEL
    assert np.abs(fast.forces - exact.forces).max() <= 1e-7 * np.abs(exact.forces).max()


def test_lazy_solution_copies_what_the_distributor_reuses():
    d = fd.Distributor(fd.load_problem(QUAD))
    a = d.solve(wrench=_push(0.05, 0.0))
    b = d.solve(wrench=_push(0.2, 2.0))
    fresh = fd.solve(_with_load(fd.load_problem(QUAD), _push(0.05, 0.0)))
    assert np.allclose(a.margins, fresh.margins) and np.allclose(a.moments, fresh.moments)
    assert not np.allclose(a.forces, b.forces)
    assert a.residual is not None and a.residual < 1e-9


# ----- batches -----------------------------------------------------------------------------
def _mix(count: int, seed: int = 0) -> list[fd.DistributionProblem]:
    rng = np.random.default_rng(seed)
    p = fd.load_problem(QUAD)
    return [
        _with_load(p, _push(0.38 if k % 2 else 0.1, rng.uniform(0, 2 * np.pi)))
        for k in range(count)
    ]


def _chunked(probs: list, size: int) -> list[fd.Solution]:
    """``solve_many`` here on the chunks an executor's workers get."""
    return [s for k in range(0, len(probs), size) for s in fd.solve_many(probs[k : k + size])]


def _same(a: fd.Solution, b: fd.Solution, here: fd.Solution | None = None) -> None:
    assert a.status == b.status
    if here is not None:  # a solution back from a worker (no layout) reads as the same
        # route's solution here (contacts tied at round-off may be named in another order
        # by another route: the batched dual Newton and the solver)
        assert a.headline == here.headline
    if a.ok:
        assert np.abs(a.forces - b.forces).max() <= 1e-6 * np.abs(b.forces).max()


def test_solve_many_batch_equals_solve_and_names_routes():
    probs = _mix(40)
    many = fd.solve_many(probs)
    routes = {s.info["batch"] for s in many}
    assert any("closed-form" in r for r in routes) and any("dual Newton" in r for r in routes)
    for a, q in zip(many, probs, strict=True):
        _same(a, fd.solve(q))


def test_solve_many_on_an_executor_in_chunks():
    probs = _mix(12, seed=3)
    seen = []
    with ThreadPoolExecutor(2) as pool:
        many = fd.solve_many(
            probs, executor=pool, chunk_size=5, max_pending=2, progress=lambda d, t: seen.append(d)
        )
    assert seen[-1] == 12 and len(seen) == 3
    for a, q, h in zip(many, probs, _chunked(probs, 5), strict=True):
        assert a.layout is None
        _same(a, fd.solve(q), h)


def test_solve_many_on_a_dask_cluster():
    distributed = pytest.importorskip("distributed")
    probs = _mix(6, seed=5)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        many = fd.solve_many(probs, executor=client.get_executor(), chunk_size=2)
    for a, q, h in zip(many, probs, _chunked(probs, 2), strict=True):
        assert a.layout is None
        _same(a, fd.solve(q), h)


# ----- the command line and the bench ------------------------------------------------------
def test_solve_many_cli_writes_one_json_per_problem_and_a_summary(tmp_path, capsys):
    import json
    import shutil

    from forcedist.cli import main

    src = tmp_path / "in"
    src.mkdir()
    for name in ("quadruped_flat", "humanoid_double_support", "infeasible_stance"):
        shutil.copy(PROBLEMS / f"{name}.toml", src / f"{name}.toml")
    (src / "broken.toml").write_text("kind = 'distribution'\n")
    out = tmp_path / "out"
    code = main(["solve-many", str(src), "-o", str(out), "--no-progress"])
    assert code == 1  # one unreadable file
    summary = json.loads((out / "summary.json").read_text())
    assert summary["count"] == 4 and len(summary["errors"]) == 1
    assert summary["statuses"] == {"optimal": 2, "infeasible": 1}
    for entry in summary["problems"]:
        got = json.loads(Path(entry["json"]).read_text())
        want = fd.solve(fd.load_problem(entry["file"])).to_dict()
        assert got["status"] == want["status"]
        if got["status"] == "optimal":
            assert np.allclose(got["forces"], want["forces"], atol=1e-6)
    assert "3 solved" in capsys.readouterr().out


def test_solve_many_cli_on_a_dask_scheduler(tmp_path):
    """``--scheduler ADDRESS``: the files go to a real (local, 2-process) Dask cluster."""
    import json
    import shutil

    distributed = pytest.importorskip("distributed")
    from forcedist.cli import main

    src = tmp_path / "in"
    src.mkdir()
    for name in ("quadruped_flat", "infeasible_stance"):
        shutil.copy(PROBLEMS / f"{name}.toml", src / f"{name}.toml")
    out = tmp_path / "out"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        code = main(
            [
                "solve-many",
                str(src),
                "-o",
                str(out),
                "--no-progress",
                "--scheduler",
                cluster.scheduler_address,
            ]
        )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["statuses"] == {"optimal": 1, "infeasible": 1}
    for entry in summary["problems"]:
        got = json.loads(Path(entry["json"]).read_text())
        want = fd.solve(fd.load_problem(entry["file"])).to_dict()
        assert got["status"] == want["status"] and got["headline"] == want["headline"]


def test_bench_rows_judge_their_targets():
    import json

    from forcedist.bench import format_rows, rows_json
    from forcedist.bench.timing import BenchRow, met

    rows = [
        BenchRow("c", "base", 1.0, 1.0, 1),
        BenchRow("c", "fast", 1.2, 1.3, 1, "base", 1.2, "<= 1.5x"),
        BenchRow("c", "slow", 3.0, 3.0, 1, "base", 3.0, "<= 1.5x"),
        BenchRow("c", "peer", 12.0, 12.0, 1, "base", 12.0, ">= 10x"),
    ]
    assert [met(r) for r in rows] == [None, True, False, True]
    text = format_rows(rows)
    assert text.count("✓") == 2 and text.count("✗") == 1
    assert [r["met"] for r in json.loads(rows_json(rows))] == [None, True, False, True]


def test_fast_path_option_must_be_a_bool():
    with pytest.raises(fd.InputError, match="fast_path"):
        fd.solve(fd.load_problem(QUAD), fast_path="no")
    with pytest.raises(fd.InputError, match="fast_path"):
        fd.Distributor(fd.load_problem(QUAD), fast_path=1)


@pytest.mark.parametrize("newton", [True, False])
def test_distributor_alternating_hits_and_misses_match_solve(newton):
    """The persistent solver sees every load it solves, whichever route came before."""
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p)
    if not newton:
        d._newton = None  # the misses go to the interior-point solver
    miss = "dual-newton" if newton else "solver"
    for k, w in enumerate([_push(0.05, 0.1), _push(0.38, 1.0), _push(0.05, 2.0), _push(0.38, 4.0)]):
        got = d.solve(wrench=w)
        assert d.last_route == ("closed-form" if k % 2 == 0 else miss)
        want = fd.solve(_with_load(p, w), fast_path=False, polish="active-set")
        assert np.abs(got.forces - want.forces).max() <= 1e-7 * np.abs(want.forces).max()


def _pushed(problem: fd.DistributionProblem, push: float) -> fd.DistributionProblem:
    from forcedist.distribution.body import Body

    w = problem.wrench.copy()
    w[0] += push * abs(w[2])
    return problem.replace(body=Body(mass=0.0, point=problem.reference_point, wrench=w))


@pytest.mark.parametrize("push", [0.05, 0.38])  # closed form hit, and missed (solver)
def test_kept_structure_gives_the_rebuilt_answer(push):
    """A problem sharing contacts with an earlier one reuses its structure, same answer."""
    from forcedist.distribution.solver import _STRUCTURES, clear_structures

    base = fd.load_problem(QUAD)
    fd.solve(base)  # keeps the structure
    problem = _pushed(base, push)
    kept = fd.solve(problem)
    assert _STRUCTURES and _STRUCTURES[0].contacts is problem.contacts
    clear_structures()
    fresh = fd.solve(problem)
    assert kept.status == fresh.status == "optimal"
    assert kept.solver == fresh.solver
    np.testing.assert_array_equal(kept.forces, fresh.forces)
    np.testing.assert_array_equal(kept.equilibrium_duals, fresh.equilibrium_duals)
    assert kept.layout.problem is problem
    np.testing.assert_allclose(kept.residual, fresh.residual, atol=1e-9 * MG)


def test_kept_structure_sees_a_contact_changed_in_place():
    """Array data edited in place (same objects) is caught: the structure is rebuilt."""
    problem = fd.load_problem(QUAD)
    before = fd.solve(problem).forces.copy()
    moved = problem.contacts[0]
    moved.position[2] += 0.05  # the same tuple and contact objects, other data
    try:
        after = fd.solve(problem)
        from forcedist.distribution.solver import clear_structures

        clear_structures()
        fresh = fd.solve(problem)
        np.testing.assert_array_equal(after.forces, fresh.forces)
        assert not np.allclose(after.forces, before, rtol=0, atol=1e-9 * MG)
    finally:
        moved.position[2] -= 0.05


# ----- the lean closed-form kernel (docs/design.md §30) -------------------------------------
@settings(max_examples=ci_examples(60, 25), deadline=None)
@given(scale=st.floats(-1e-9, 1e-9), k=st.integers(0, 3), seed=st.integers(0, 10_000))
def test_lean_cone_test_never_accepts_what_the_full_test_refuses(scale, k, seed):
    """LeanTest is never more accepting than ConeCheck.inside, at the boundary included."""
    lay = Layout(fd.load_problem(QUAD))
    prog = get_objective("min_norm").build(lay, {})
    check = ConeCheck(prog, prog.rows["equilibrium"])
    rng = np.random.default_rng(seed)
    x = np.zeros(lay.nx)
    for j in range(4):
        th = rng.uniform(0, 2 * np.pi)
        fn = rng.uniform(1.0, 100.0)
        x[3 * j : 3 * j + 3] = [0.6 * fn * np.cos(th), 0.6 * fn * np.sin(th), fn]
    x[3 * k + 2] *= 1.0 + scale  # cone k a hair inside or outside
    assert not check.inside_one(x) or check.inside(x)
    x[2::3] *= 1.0 + 1e-6  # every cone clearly inside: both accept
    assert check.inside_one(x) and check.inside(x)


@settings(max_examples=ci_examples(40, 15), deadline=None)
@given(frac=st.floats(0.0, 0.42), theta=st.floats(0.0, 6.283))
def test_quick_gate_passes_only_where_the_gate_passes(frac, theta):
    from forcedist.verify import admissibility, quick_gate

    d = fd.Distributor(fd.load_problem(QUAD), fast_path=False, polish="active-set")
    sol = d.solve(wrench=_push(frac, theta))
    if sol.x is None:
        return
    if quick_gate(sol.layout).passes(sol.x, sol.layout.w):
        assert admissibility(sol.layout, sol.x).passed
    assert sol.info["admissibility"].passed  # filled on first access


def test_kernel_answer_is_the_closed_form_and_fills_lazily():
    """The Distributor's hit equals forcedist.solve's; duals and gate amounts on access."""
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p)
    w = _push(0.05, 0.7)
    got = d.solve(wrench=w)
    assert got.solver == SOLVER_LABEL and "_fill" in got.__dict__
    assert got.__dict__["_fill"] is not None  # nothing computed yet
    want = fd.solve(_with_load(p, w))
    np.testing.assert_allclose(got.forces, want.forces, rtol=1e-12, atol=1e-12 * MG)
    np.testing.assert_allclose(got.equilibrium_duals, want.equilibrium_duals, rtol=1e-10)
    assert got.info["admissibility"].passed
    np.testing.assert_allclose(got.margins, want.margins, rtol=1e-12)
    w[0] += 50.0  # the caller's array changes: the answer does not
    np.testing.assert_array_equal(got.layout.w, _push(0.05, 0.7))
    with pytest.raises(fd.InputError, match="wrench"):
        d.solve(wrench=np.array([np.nan, 0, 0, 0, 0, 0.0]))


def _one_foot(mu: float, fn_min: float = 0.0) -> Layout:
    """One point contact at the reference point, normal +z (its frame exact)."""
    c = PointContact(
        name="f", position=np.zeros(3), normal=np.array([0, 0, 1.0]), mu=mu, fn_min=fn_min
    )
    body = fd.Body(mass=0.0, point=np.zeros(3), wrench=np.zeros(6))
    return Layout(fd.DistributionProblem(contacts=(c,), body=body))


@settings(max_examples=ci_examples(200, 60), deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    part=st.sampled_from(["force", "moment"]),
    tilt=st.booleans(),
)
def test_quick_gate_is_rounding_safe_at_the_residual_threshold(seed, part, tilt):
    """A residual within a few ulp of the gate's threshold: QuickGate passes ⇒ gate passes.

    The contact sits at ``o`` with an exact frame, so ``G x + w`` is computed exactly and
    the residual is ``e`` itself: ``e`` steps ulp by ulp across ``GATE_RTOL F``.  ``fn``
    has random mantissa bits (a seeded draw: hypothesis's own integers favour round
    values, for which ``e <= fl(1e-8 F)`` and ``fl(e / F) > 1e-8`` never both hold).
    """
    from forcedist.verify import GATE_RTOL, QuickGate, admissibility

    rng = np.random.default_rng(seed)
    mu = float(10.0 ** rng.uniform(-6.0, 0.3))  # nearly closed cones included
    fn = float(10.0 ** rng.uniform(-3.0, 6.0))  # [N]
    lay = _one_foot(mu)
    x = np.array([0.0, 0.0, fn])
    if tilt:  # on the cone's boundary as well (the same test in both gates)
        x[0] = mu * fn
    e0 = GATE_RTOL * fn
    for ulps in range(-4, 5):
        e = e0
        for _ in range(abs(ulps)):
            e = float(np.nextafter(e, np.inf if ulps > 0 else 0.0))
        w = -(np.asarray(lay.G) @ x)
        w[0 if part == "force" else 3] += e
        lw = lay.with_wrench(w)
        r = np.asarray(lw.G) @ x + w
        if QuickGate(lw).passes(x, w, r) or QuickGate(lw).passes(x, w):
            assert admissibility(lw, x).passed, (fn, ulps)


def _mixed_layout(seed: int) -> tuple[Layout, np.ndarray]:
    """A random layout (point, surface, soft-finger contacts; exact or pyramid cones; fn
    bounds and linear rows met with equality; lengths 1e-3..1e6 m, forces 1e-3..1e6 N)
    and a distribution ``x`` inside every cone, some atoms on the cone's boundary.
    """
    from forcedist.contacts import contact_frame
    from forcedist.layout import LinearForceConstraint

    rng = np.random.default_rng(seed)
    L, Fs = 10.0 ** rng.uniform(-3, 6), 10.0 ** rng.uniform(-3, 6)
    kinds = ["point"] * 3 + ["surface", "soft_finger"]
    contacts = []
    for i in range(int(rng.integers(1, 5))):
        normal = np.array([0, 0, 1.0]) + rng.normal(0, 0.3, 3)
        normal /= np.linalg.norm(normal)
        common = dict(name=f"c{i}", normal=normal, mu=float(10.0 ** rng.uniform(-6, 0.3)))
        p = L * rng.normal(0, 1, 3)
        kind = kinds[int(rng.integers(len(kinds)))]
        if kind == "surface":
            R = contact_frame(normal)
            h = 0.1 * L
            verts = [p + u * h * R[:, 0] + v * h * R[:, 1] for u, v in ((1, 1), (-1, 1), (0, -1))]
            contacts.append(fd.SurfaceContact(vertices=np.array(verts), **common))
        elif kind == "soft_finger":
            contacts.append(SoftFingerContact(position=p, torsion=0.01 * L, **common))
        else:
            contacts.append(PointContact(position=p, **common))
    body = fd.Body(mass=0.0, point=np.zeros(3), wrench=np.zeros(6))
    cone = "pyramid" if rng.uniform() < 0.25 else "exact"
    prob = fd.DistributionProblem(contacts=tuple(contacts), body=body).with_cone(cone)
    lay = Layout(prob)
    x = np.zeros(lay.nx)
    for k, a in enumerate(lay.atoms):
        fn = Fs * rng.uniform(0.1, 1.0)
        th = rng.uniform(0, 2 * np.pi)
        u = 1.0 if rng.uniform() < 0.5 else rng.uniform(0, 1)  # on the boundary, or inside
        if cone == "pyramid":  # inside the inner pyramid
            u *= math.cos(math.pi / lay.cone.facets) / (abs(math.cos(th)) + abs(math.sin(th)))
        o = lay.offsets[k]
        x[o : o + 3] = [u * a.mu * fn * math.cos(th), u * a.mu * fn * math.sin(th), fn]
    fn_c = lay.normal_matrix @ x
    extra: dict = {}
    if rng.uniform() < 0.5:  # bounds met with equality at some contacts
        new = []
        for i, c in enumerate(lay.contacts):
            pick = rng.uniform()
            kw = {"fn_max": float(fn_c[i])} if pick < 0.3 else {}
            kw = {"fn_min": float(fn_c[i])} if 0.3 <= pick < 0.5 else kw
            new.append(dataclasses.replace(c, **kw))
        extra["contacts"] = tuple(new)
    if rng.uniform() < 0.5:  # a linear row met with equality (on the world forces)
        F = (lay.force_matrix @ x).ravel()
        C = rng.normal(0, 1, (1, F.size))
        val = float((C @ F)[0])
        extra["constraints"] = (
            LinearForceConstraint(C=C, lower=np.array([-np.inf]), upper=np.array([val])),
        )
    if extra:
        lay = Layout(prob.replace(**extra))
    return lay, x


@settings(max_examples=ci_examples(300, 40), deadline=None)
@given(seed=st.integers(0, 2**32 - 1), moment=st.booleans())
def test_quick_gate_pass_implies_gate_pass_at_its_boundary(seed, moment):
    """QuickGate passes ⇒ admissibility passes, on mixed layouts, at QuickGate's boundary.

    The load ``w = -G x + t d`` is moved along ``d`` (forces or moments) and ``t``
    bisected to where QuickGate stops passing; both sides of it are checked.
    """
    from forcedist.verify import QuickGate, admissibility

    lay, x = _mixed_layout(seed)
    gate = QuickGate(lay)
    G = np.asarray(lay.G.toarray() if hasattr(lay.G, "toarray") else lay.G)
    w0 = -(G @ x)
    d = np.random.default_rng(seed + 1).normal(0, 1, 6)
    d[slice(0, 3) if moment else slice(3, 6)] = 0.0
    d *= np.linalg.norm(w0) / np.linalg.norm(d)

    def check(t: float) -> bool:
        w = w0 + t * d
        ok = gate.passes(x, w)
        if ok:
            assert admissibility(lay.with_wrench(w), x).passed, (seed, t)
        return ok

    if not check(0.0):
        return
    lo, hi = 0.0, 1e-12
    while check(hi) and hi < 1.0:
        lo, hi = hi, 2.0 * hi
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if check(mid) else (lo, mid)
    for t in (lo, float(np.nextafter(lo, np.inf)), hi):
        check(t)
