"""The batched dual Newton route of ``solve_many`` (docs/design.md §30.4).

Its answers are checked against the interior-point route it replaces (Clarabel through
``forcedist.solve(fast_path=False, polish="active-set")``): forces, equilibrium duals and
status; its KKT certificate against the problem data; and every refusal falls back to the
exact solver and says so.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import strategies as strat
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st

import forcedist as fd
from forcedist import dual_newton
from forcedist.contacts import PointContact
from forcedist.distribution import batch
from forcedist.distribution.fastpath import LeastNorm
from forcedist.dual_newton import DualNewton
from forcedist.layout import Layout
from forcedist.verify import admissibility

QUAD = PROBLEMS / "quadruped_flat.toml"
HUMANOID = PROBLEMS / "humanoid_double_support.toml"


def _with_load(p: fd.DistributionProblem, w: np.ndarray) -> fd.DistributionProblem:
    return p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=w))


def _pushes(p: fd.DistributionProblem, frac: float, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    w0 = p.wrench
    out = []
    for th in rng.uniform(0, 2 * np.pi, count):
        w = w0.copy()
        w[:2] += frac * abs(w0[2]) * np.array([np.cos(th), np.sin(th)])
        w[3:] += rng.normal(0, 0.02 * abs(w0[2]), 3) * 0.1
        out.append(w)
    return out


def _agree(a: fd.Solution, b: fd.Solution) -> None:
    assert a.status == b.status
    if a.ok:
        scale = np.abs(b.forces).max()
        assert np.abs(a.forces - b.forces).max() <= 1e-6 * scale
        assert a.equilibrium_duals is not None and b.equilibrium_duals is not None
        ys = np.abs(b.equilibrium_duals).max()
        assert np.abs(a.equilibrium_duals - b.equilibrium_duals).max() <= 1e-6 * ys


@pytest.mark.parametrize(
    ("path", "push"), [(QUAD, 0.36), (HUMANOID, 0.06)], ids=["points", "surfaces"]
)
def test_newton_answers_equal_clarabel(path, push):
    p = fd.load_problem(path)
    probs = [_with_load(p, w) for w in _pushes(p, push, 24, 1)]
    many = fd.solve_many(probs)
    routes = [s.info["batch"] for s in many]
    assert routes.count(batch.ROUTE_NEWTON) >= 12  # the mix really leaves the cones
    for s, q in zip(many, probs, strict=True):
        ref = fd.solve(q, fast_path=False, polish="active-set")
        _agree(s, ref)
        if s.info["batch"] == batch.ROUTE_NEWTON:
            assert s.solver == batch.NEWTON_LABEL and s.info["solves"] == 0
            assert s.info["admissibility"].passed  # deferred: the scalar gate, on access
            assert np.allclose(s.margins, ref.margins, atol=1e-7)


def test_certificate_holds_on_the_problem_data():
    p = fd.load_problem(QUAD)
    lay = Layout(p)
    dn = DualNewton.of(lay)
    assert dn is not None
    W = np.array(_pushes(p, 0.38, 50, 2)).T
    res = dn.solve(W, LeastNorm.of(lay).duals(W))
    assert res.certified.all() and res.iterations.max() <= 12
    mu = 0.6
    for j in range(W.shape[1]):
        x, lam = res.X[:, j], res.lam[:, j]
        assert admissibility(lay.with_wrench(W[:, j]), x).passed
        z = (2.0 * lay.weight_diagonal() * x + lay.G.T @ lam).reshape(-1, 3)
        # multipliers in the dual cone mu ||z_t|| <= z_n, complementary to the forces
        size = np.abs(z).max() + 2.0 * np.abs(x).max()  # z = 2 W x + Gᵀλ: its terms' size
        assert np.all(mu * np.hypot(z[:, 0], z[:, 1]) <= z[:, 2] + 1e-9 * size)
        assert abs(x @ z.ravel()) <= 1e-9 * (x @ (lay.weight_diagonal() * x))
    # some contacts really sit on the cone boundary (the closed form's misses)
    X = res.X.reshape(4, 3, -1)
    assert np.any(np.isclose(np.hypot(X[:, 0], X[:, 1]), mu * X[:, 2], rtol=1e-9))


def test_unconverged_problems_fall_back_to_the_exact_solver(monkeypatch):
    monkeypatch.setattr(dual_newton, "MAX_ITER", 1)
    p = fd.load_problem(QUAD)
    probs = [_with_load(p, w) for w in _pushes(p, 0.38, 8, 3)]
    many = fd.solve_many(probs)
    routes = {s.info["batch"] for s in many}
    assert batch.ROUTE_NEWTON_FAILED in routes
    for s, q in zip(many, probs, strict=True):
        _agree(s, fd.solve(q))


def test_infeasible_loads_are_never_certified():
    p = fd.load_problem(QUAD)
    up = p.wrench.copy()
    up[2] = -up[2]  # a pull away from the ground: no admissible distribution
    sideways = p.wrench.copy()
    sideways[0] = 2.0 * abs(p.wrench[2])  # beyond the friction cones
    probs = [_with_load(p, up), _with_load(p, sideways), _with_load(p, p.wrench)]
    many = fd.solve_many(probs)
    assert [s.status for s in many[:2]] == ["infeasible", "infeasible"]
    assert all(s.info["batch"] == batch.ROUTE_NEWTON_FAILED for s in many[:2])
    assert many[2].ok


def test_layouts_outside_the_method_take_the_solver_and_say_so():
    p = fd.load_problem(QUAD)
    capped = p.replace(contacts=tuple(dataclasses.replace(c, fn_max=200.0) for c in p.contacts))
    assert DualNewton.of(Layout(capped)) is None
    assert DualNewton.of(Layout(p.with_cone("pyramid"))) is None
    probs = [_with_load(capped, w) for w in _pushes(p, 0.38, 4, 4)]
    many = fd.solve_many(probs)
    assert {s.info["batch"] for s in many} <= {batch.ROUTE_SOLVER, batch.ROUTE_FAST}
    for s, q in zip(many, probs, strict=True):
        _agree(s, fd.solve(q))


@settings(max_examples=ci_examples(60, 12), deadline=None, derandomize=True)
@given(
    n=st.integers(3, 6),
    mu=st.floats(0.2, 1.2),
    tilt=st.floats(0.0, 0.5),
    push=st.floats(0.0, 0.9),
    seed=st.integers(0, 10_000),
)
def test_random_stances_agree_with_clarabel(n, mu, tilt, push, seed):
    rng = np.random.default_rng(seed)
    contacts = []
    for i in range(n):
        th = 2 * np.pi * i / n + rng.uniform(-0.3, 0.3)
        normal = np.array([tilt * rng.normal(), tilt * rng.normal(), 1.0])
        contacts.append(
            PointContact(
                name=f"c{i}",
                position=np.array([np.cos(th), np.sin(th), rng.uniform(-0.1, 0.1)]),
                normal=normal / np.linalg.norm(normal),
                mu=mu * rng.uniform(0.7, 1.3),
                weight=rng.uniform(0.5, 2.0),
            )
        )
    base = fd.DistributionProblem(
        contacts=tuple(contacts), body=fd.Body(mass=10.0, com=np.array([0.05, -0.03, 0.4]))
    )
    loads = []
    for th in rng.uniform(0, 2 * np.pi, 6):
        w = base.wrench.copy()
        w[:2] += push * 98.1 * np.array([np.cos(th), np.sin(th)])
        loads.append(w)
    probs = [_with_load(base, w) for w in loads]
    for s, q in zip(fd.solve_many(probs), probs, strict=True):
        ref = fd.solve(q, fast_path=False, polish="active-set")
        if ref.status == "inaccurate" or s.status == "inaccurate":
            continue  # (neither route claims an answer then)
        _agree(s, ref)


@pytest.mark.parametrize("name", ["hexapod_tripod_slope.toml", "quadruped_flat.toml"])
def test_margin_least_norm_by_newton_equals_the_qp(name, monkeypatch):
    """The margin's least-norm point at ``s*`` (docs/design.md §26): dual Newton and QP agree."""
    from forcedist.margin import program as mp

    problem = fd.load_problem(PROBLEMS / name)
    dist = fd.Distributor(problem, objective="max_margin")
    w = problem.wrench.copy()
    w[:2] += 0.1 * abs(w[2]) * np.array([0.6, 0.8])  # (vertical on the quadruped: s* closes
    sol = dist.solve(wrench=w)  # every cone, and the method does not apply)
    assert sol.ok and dist._state.prog.newton_solves >= 1
    prog = dist._state.prog
    s = sol.margin_level - 1e-9
    by_newton = prog.least_norm(s)
    monkeypatch.setattr(mp, "NEWTON_LEAST_NORM", False)
    by_qp = prog.least_norm(s)
    nx = prog.layout.nx
    assert by_newton.message.startswith("dual Newton") and not by_qp.message.startswith("dual")
    scale = np.abs(by_qp.x[:nx]).max()
    assert np.abs(by_newton.x[:nx] - by_qp.x[:nx]).max() <= 1e-5 * scale
    # the Newton point is the better optimum: no larger objective, a smaller residual
    w = prog.layout.weight_diagonal()
    assert by_newton.x[:nx] @ (w * by_newton.x[:nx]) <= by_qp.x[:nx] @ (w * by_qp.x[:nx]) * (
        1 + 1e-9
    )
    G, load = prog.layout.G, prog.layout.w
    assert np.linalg.norm(G @ by_newton.x[:nx] + load) <= 1e-9 * np.linalg.norm(load)
    assert prog.contains(by_newton.x, s, 1e-9 * prog.scale)


# ----- scale, friction and degenerate layouts (review of the certificate) ---------------
def _stance(kind: str, mu: float, seed: int) -> fd.DistributionProblem:
    """A point stance: a tilted ring, two contacts (rank 5), three colinear contacts, or a
    ring with a ceiling contact that gravity leaves unloaded (its force at the apex).
    """
    rng = np.random.default_rng(seed)
    if kind == "ring":
        pos = [(np.cos(t), np.sin(t), 0.0) for t in (0.0, 1.6, 3.1, 4.7)]
        nrm = [(0.1 * rng.normal(), 0.1 * rng.normal(), 1.0) for _ in pos]
    elif kind == "two":
        pos, nrm = [(-1, 0, 0), (1, 0, 0)], [(0.3, 0, 1), (-0.3, 0, 1)]
    elif kind == "colinear":
        pos = [(-1, 0, 0), (0, 0, 0), (1, 0, 0)]
        nrm = [(0.2, 0.1, 1), (0, 0, 1), (-0.2, 0, 1)]
    else:
        pos = [(np.cos(t), np.sin(t), 0.0) for t in (0.0, 2.1, 4.2)] + [(0.0, 0.0, 1.0)]
        nrm = [(0, 0, 1.0)] * 3 + [(0, 0, -1.0)]
    contacts = tuple(
        PointContact(
            name=f"c{i}",
            position=np.array(p, float),
            normal=np.array(n, float) / np.linalg.norm(n),
            mu=mu * rng.uniform(0.8, 1.2),
            weight=rng.uniform(0.5, 2.0),
        )
        for i, (p, n) in enumerate(zip(pos, nrm, strict=True))
    )
    return fd.DistributionProblem(
        contacts=contacts, body=fd.Body(mass=10.0, com=np.array([0.05, -0.03, 0.4]))
    )


def _loads(p: fd.DistributionProblem, mu: float, length: float, seed: int) -> list[np.ndarray]:
    """Pushes up to 1.5 mu of the weight (many leave the cones, some are infeasible),
    moments at the stance's length, projected onto the range of ``G``, and one pull away
    from the ground (infeasible).
    """
    rng = np.random.default_rng(seed)
    G = np.asarray(Layout(p).G.todense() if hasattr(Layout(p).G, "todense") else Layout(p).G)
    onto = G @ np.linalg.pinv(G)  # loads the contacts' wrenches can balance (two, colinear)
    out = []
    for k in range(8):
        w = p.wrench.copy()
        th = rng.uniform(0, 2 * np.pi)
        w[:2] += (
            rng.uniform(0, 1.5) * max(mu, 0.05) * abs(w[2]) * np.array([np.cos(th), np.sin(th)])
        )
        w[3:] += rng.normal(0, 0.05, 3) * abs(w[2]) * length
        w = onto @ w
        if k == 7:
            w[2] = -w[2]
        out.append(w)
    return out


@settings(max_examples=ci_examples(60, 16), deadline=None, derandomize=True)
@given(**strat.DEGENERATE_STANCES)
def test_scaled_degenerate_batches_equal_solve(kind, mu, load, length, seed):
    """Loads 1e-3..1e6, lengths 1e-3..1e3, mu 1e-3..50, rank-deficient ``G``, an unloaded
    contact, infeasible loads: every batched answer is ``forcedist.solve``'s (status,
    forces to 1e-6), every optimal one passes the independent check of ``reference.py``,
    and no infeasible load is certified.
    """
    import reference as ref

    base = strat.scale_problem(_stance(kind, mu, seed), load, length)
    probs = [_with_load(base, w) for w in _loads(base, mu, length, seed)]
    for s, q in zip(fd.solve_many(probs), probs, strict=True):
        one = fd.solve(q)
        assert s.status == one.status, (s.info["batch"], one.solver)
        if s.info["batch"] == batch.ROUTE_NEWTON:
            assert s.status == "optimal"
        if s.ok:
            scale = np.abs(one.forces).max()
            assert np.abs(s.forces - one.forces).max() <= 1e-6 * scale
            v = ref.check_distribution(ref.Geometry.of(q), s)
            assert v.ok(), v.describe()


@pytest.mark.parametrize("kind", ["two", "colinear", "apex"])
def test_degenerate_layouts_reach_the_newton_route(kind):
    """The layouts of the test above really leave the cones and are certified there; the
    apex stance's ``H`` is singular at the start (the ceiling contact in its polar cone,
    the others on their boundaries): the Levenberg-Marquardt retry still converges.
    """
    base = _stance(kind, 0.6, 1)
    probs = [_with_load(base, w) for w in _loads(base, 0.6, 1.0, 2)[:7]]
    many = fd.solve_many(probs)
    routes = [s.info["batch"] for s in many]
    assert batch.ROUTE_NEWTON in routes, routes
    assert batch.ROUTE_NEWTON_FAILED not in [
        r for r, q in zip(routes, probs, strict=True) if fd.solve(q).ok
    ]


def test_with_mu_solves_one_load_with_its_own_mu():
    """A copy by ``with_mu`` of a method that already ran ``solve_one`` answers for the new
    ``mu``: its certified answer meets the new cones and equals the batched method's.
    """
    cs = tuple(
        PointContact(
            name=f"p{i}",
            position=np.array([np.cos(t), np.sin(t), 0.0]),
            normal=np.array([0.0, 0.0, 1.0]),
            mu=0.6,
        )
        for i, t in enumerate((0.0, 2.1, 4.2))
    )
    p = fd.DistributionProblem(contacts=cs, body=fd.Body(mass=10.0, com=np.array([0.3, 0, 0.4])))
    dn = DualNewton.of(Layout(p))
    assert dn is not None
    w = p.wrench.copy()
    w[0] += 0.45 * abs(w[2])
    assert dn.solve_one(w, np.zeros(6)) is not None  # (fills the per-atom cache)
    other = dn.with_mu(np.full(dn.m, 0.5))
    got = other.solve_one(w, np.zeros(6))
    want = other.solve(w[:, None], np.zeros((6, 1)))
    assert got is not None and bool(want.certified[0])
    X = got.x.reshape(-1, 3)
    assert np.all(np.hypot(X[:, 0], X[:, 1]) <= 0.5 * X[:, 2] * (1 + 1e-9))
    assert np.abs(got.x - want.X[:, 0]).max() <= 1e-9 * np.abs(want.X).max()


def test_a_reference_point_a_hair_off_the_contact_line_neither_overflows_nor_moves_the_answer():
    """Two contacts and ``o`` 1e-160 m off their line: one row of ``G W^(-1/2)`` is 1e-160.

    The least-norm factorisation's row equilibration divided by it twice and overflowed
    (a RuntimeWarning, then NaN products); a row below ROW_FLOOR of the largest is now a
    zero row, and the answer is that of ``o`` on the line.
    """
    import warnings

    p = fd.load_problem(PROBLEMS / "box_on_wedge.toml")
    answers = []
    for com in ([1e-160, 1e-160, 0.0], [0.0, 0.0, 0.0]):
        q = p.replace(body=fd.Body(mass=p.body.mass, com=com, gravity=p.body.gravity))
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            ln = LeastNorm.of(Layout(q))
            sol = fd.solve(q)
        assert np.isfinite(ln.K).all() and ln.rank == 5
        assert sol.status == "optimal"
        answers.append(sol.forces)
    np.testing.assert_allclose(answers[0], answers[1], rtol=1e-12, atol=1e-12)
