"""The per-call Python of the solver route on Python floats (docs/design.md §30.7).

``DualNewton.solve_one`` (projections, Jacobian blocks and the certificate on Python
floats, one ``[G | I]`` product per evaluation) is checked against the batched numpy
method ``DualNewton.solve`` on stances whose answers hold atoms inside their cones, on
their boundaries and at the apex; ``Scaling._beta`` on floats against its numpy formula,
non-finite and zero loads included; the looser interior-point start against the
independent active-set route.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import strategies as strat
from conftest import PROBLEMS, ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st
from test_dual_newton import _loads, _stance

import forcedist as fd
from forcedist import dual_newton
from forcedist.distribution import solver as fsolver
from forcedist.distribution.fastpath import LeastNorm
from forcedist.dual_newton import DualNewton
from forcedist.layout import Layout
from forcedist.scaling import BETA_LIMITS, Scaling

QUAD = PROBLEMS / "quadruped_flat.toml"


def both_polishes(base: fd.DistributionProblem, w) -> tuple[fd.Solution, fd.Solution]:
    """``base`` under the load ``w``, solved fresh (no kept structure) with the dual Newton
    polish and with the active-set polish, ``fast_path=False``.
    """
    q = base.replace(body=fd.Body(mass=0.0, point=base.reference_point, wrench=w))
    fsolver.clear_structures()
    return fd.solve(q, fast_path=False), fd.solve(q, fast_path=False, polish="active-set")


def _classes(dn: DualNewton, x: np.ndarray) -> set[str]:
    """Where each atom of ``x`` lies: inside its cone, on its boundary, or at the apex."""
    X = x.reshape(-1, 3)
    s = np.hypot(X[:, 0], X[:, 1])
    mu = dn.mu[:, 0]
    size = np.abs(X).max() + 1e-300
    out = set()
    for sk, fn, m in zip(s, X[:, 2], mu, strict=True):
        if max(sk, abs(fn)) <= 1e-12 * size:
            out.add("apex")
        elif abs(sk - m * fn) <= 1e-9 * max(sk, m * fn):
            out.add("boundary")
        else:
            out.add("inside")
    return out


def _compare(p: fd.DistributionProblem, loads: list[np.ndarray]) -> tuple[set[str], int]:
    """solve_one and the batched method from the same start: the same certified optimum.

    Compared where both certify (their stopping tests differ: 1e-11 and 1e-12 of the
    load's scale); returns the kinds of atom those answers hold and their count.
    """
    lay = Layout(p)
    dn = DualNewton.of(lay)
    assert dn is not None and dn.m <= 8
    least = LeastNorm.of(lay)
    W = np.stack(loads, axis=1)
    lam0 = least.duals(W)
    batched = dn.solve(W, lam0)
    seen: set[str] = set()
    compared = 0
    for k, w in enumerate(loads):
        one = dn.solve_one(w, lam0[:, k])
        if one is None or not batched.certified[k]:
            continue
        compared += 1
        xb = batched.X[:, k]
        scale = np.abs(xb).max()
        np.testing.assert_allclose(one.x, xb, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(one.residual, dn.G @ one.x + w, rtol=0, atol=1e-12 * scale)
        # λ is unique only up to the null space of Gᵀ (two contacts, colinear ones)
        zb = dn.G.T @ batched.lam[:, k]
        np.testing.assert_allclose(dn.G.T @ one.lam, zb, rtol=0, atol=1e-8 * np.abs(zb).max())
        seen |= _classes(dn, one.x)
    return seen, compared


@settings(max_examples=ci_examples(60, 12), deadline=None, derandomize=True)
@given(**strat.DEGENERATE_STANCES)
def test_the_float_route_equals_the_batched_method(kind, mu, load, length, seed):
    """Loads 1e-3..1e6, lengths 1e-3..1e3, mu 1e-3..50, rank-deficient and apex stances:
    where both certify, the same ``x`` (1e-9 of its size) and ``Gᵀλ``.
    """
    p = _stance(kind, mu, seed)
    p = p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=p.wrench * load))
    _compare(p, _loads(p, mu, length, seed))


def test_the_stances_reach_every_kind_of_atom():
    """The draws above really compare answers, with atoms inside, on the boundary and at
    the apex.
    """
    seen: set[str] = set()
    total = 0
    for kind in ("ring", "two", "colinear", "apex"):
        for mu in (0.05, 0.6, 50.0):
            p = _stance(kind, mu, 3)
            kinds, compared = _compare(p, _loads(p, mu, 1.0, 3))
            seen |= kinds
            total += compared
    assert seen == {"inside", "boundary", "apex"}
    assert total >= 40


def _beta_numpy(sc: Scaling, b: np.ndarray, hint: float | None) -> float:
    """``Scaling._beta`` as numpy arrays (the formula the float route must equal)."""
    eb = np.abs(sc.row * b)
    floor = hint / float(sc.col.max()) if hint and sc.col.size else 0.0
    zero = eb[sc.zero_rows]
    top = max(float(zero.max()) if zero.size else 0.0, floor)
    if not (top > 0 and np.isfinite(top)):
        top = max(float(eb.max()) if eb.size else 0.0, floor)
        if not (top > 0 and np.isfinite(top)):
            return 1.0
    return min(max(top, BETA_LIMITS[0]), BETA_LIMITS[1])


_VALUES = st.one_of(
    st.floats(-1e6, 1e6),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e308, np.inf, -np.inf, np.nan]),
)


@settings(max_examples=ci_examples(300, 80), deadline=None, derandomize=True)
@given(
    zero=st.lists(_VALUES, min_size=6, max_size=6),
    rest=st.lists(_VALUES, min_size=1, max_size=6),
    hint=st.sampled_from([None, 0.0, 1.0, 1e-3, 1e9]),
)
def test_beta_on_floats_equals_the_numpy_formula(zero, rest, hint):
    """Zero rows and other rows, zeros, NaN, inf, overflowing products: the same ``β``."""
    p = fd.load_problem(QUAD)
    lay = Layout(p)
    from forcedist.distribution.objectives import get_objective

    prog = get_objective("min_norm").build(lay, {})
    sc = Scaling.of(prog)
    b = np.zeros(prog.A.shape[0])
    zi = np.flatnonzero(sc.zero_rows)
    oi = np.flatnonzero(~sc.zero_rows)
    assert zi.size == 6 and oi.size >= len(rest)
    b[zi] = zero
    b[oi[: len(rest)]] = rest
    other = Scaling(sc.col * 2.0, sc.row * 3.0, sc.beta, sc.cost, sc.zero_rows)
    with np.errstate(over="ignore", invalid="ignore"):
        assert sc._beta(b, hint) == _beta_numpy(sc, b, hint)
        # a record with other factors does not read the kept terms of another
        assert other._beta(b, hint) == _beta_numpy(other, b, hint)


@pytest.mark.parametrize("frac", [0.05, 0.38])
def test_the_loose_start_is_polished_to_the_active_set_answer(frac):
    """At START_GAP the quadruped's loads (inside the cones and pushed out of them) are
    polished by Newton to the active-set route's optimum (1e-9 of the largest force).
    """
    assert fsolver.START_GAP == 1e-5
    p = fd.load_problem(QUAD)
    pol = fd.Distributor(p, fast_path=False)
    act = fd.Distributor(p, fast_path=False, polish="active-set")
    rng = np.random.default_rng(7)
    for th in rng.uniform(0.0, 2 * np.pi, 12):
        w = p.wrench.copy()
        w[:2] += frac * abs(w[2]) * np.array([np.cos(th), np.sin(th)])
        got, want = pol.solve(wrench=w), act.solve(wrench=w)
        assert got.solver == f"clarabel + {fsolver.POLISH_LABEL}"
        assert got.info["solves"] == 1 and got.info["newton_iterations"] <= 3
        assert got.status == want.status == "optimal"
        scale = np.abs(want.forces).max()
        np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-9 * scale)


# ----- the per-layout builds of a fresh solve, entry for entry against the old ones -------


def _ring(n: int, mu: float, seed: int) -> fd.DistributionProblem:
    """``n`` point contacts on a tilted ring (weights and mu drawn), under 10 kg."""
    rng = np.random.default_rng(seed)
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    contacts = tuple(
        fd.PointContact(
            name=f"c{i}",
            position=np.array([np.cos(t), np.sin(t), 0.05 * rng.normal()]),
            normal=np.array([0.1 * rng.normal(), 0.1 * rng.normal(), 1.0]),
            mu=mu * rng.uniform(0.8, 1.2),
            weight=rng.uniform(0.5, 2.0),
        )
        for i, t in enumerate(th)
    )
    return fd.DistributionProblem(
        contacts=contacts, body=fd.Body(mass=10.0, com=np.array([0.05, -0.03, 0.4]))
    )


def _old_iterate_column(dn: DualNewton, w: np.ndarray, lam0: np.ndarray):
    """What ``solve_one`` did above ``ONE_ATOMS`` atoms: the batched method on one column."""
    r = dn.solve(np.asarray(w, dtype=float)[:, None], np.asarray(lam0)[:, None])
    if not r.certified[0]:
        return None
    return np.ascontiguousarray(r.X[:, 0]), r.lam[:, 0], int(r.iterations[0])


@settings(max_examples=ci_examples(30, 8), deadline=None, derandomize=True)
@given(
    n=st.sampled_from([49, 64, 120]),
    mu=st.sampled_from([0.05, 0.6, 5.0]),
    load=st.sampled_from([1e-3, 1.0, 1e6]),
    seed=st.integers(0, 1000),
)
def test_one_column_equals_the_batched_method_on_one_column(n, mu, load, seed):
    """Above ``ONE_ATOMS`` atoms ``solve_one`` runs the batched iteration on one column
    without its bookkeeping, its Hessian formed from ``G``: the same loads certified, the
    same iterations, ``x`` and ``λ`` equal to rounding (1e-12 of their size); starts
    perturbed from the least-norm duals, so that Newton takes steps.
    """
    p = _ring(n, mu, seed)
    p = p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=p.wrench * load))
    lay = Layout(p)
    dn = DualNewton.of(lay)
    assert dn is not None and dn.m > dual_newton.ONE_ATOMS
    least = LeastNorm.of(lay)
    rng = np.random.default_rng(seed)
    steps = 0
    for w in _loads(p, mu, 1.0, seed):
        lam0 = least.duals(w[:, None])[:, 0] * rng.uniform(0.5, 1.5)
        got, want = dn.solve_one(w, lam0), _old_iterate_column(dn, w, lam0)
        assert (got is None) == (want is None)
        if got is None or want is None:
            continue
        x, lam, iterations = want
        assert got.iterations == iterations
        steps += iterations
        np.testing.assert_allclose(got.x, x, rtol=0, atol=1e-12 * np.abs(x).max())
        np.testing.assert_allclose(got.lam, lam, rtol=0, atol=1e-12 * np.abs(lam).max())
        np.testing.assert_array_equal(got.residual, dn.G @ got.x + w)
    assert steps > 0


def _old_hessian_products(G: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``DualNewton.Q`` as the loop over the six blocks made it."""
    m = len(c)
    S = G.reshape(6, m, 3)
    Sa = [np.ascontiguousarray(S[:, :, a]) for a in range(3)]
    Q = np.empty((36, 6 * m))
    for p, (a, b) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        q = np.multiply(Sa[a][:, None, :], Sa[b][None, :, :])
        q /= 2.0 * c
        if a != b:
            q = q + q.transpose(1, 0, 2)
        Q[:, p * m : (p + 1) * m] = q.reshape(36, m)
    return Q


@pytest.mark.parametrize("m", [1, 2, 7, 100])
def test_hessian_products_equal_the_block_loop(m):
    """``Q`` in one broadcast is the six-block loop's, bit for bit; ``H`` from ``G``
    directly (one load) is ``Q @ J``'s to rounding, on random ``J`` of any sign.
    """
    rng = np.random.default_rng(m)
    G = rng.normal(size=(6, 3 * m)) * 10.0 ** rng.uniform(-3, 3, size=(1, 3 * m))
    c = rng.uniform(0.1, 5.0, m)
    dn = DualNewton(G, c, np.full(m, 0.6))
    np.testing.assert_array_equal(dn.Q, _old_hessian_products(G, c))
    J = rng.normal(size=(6 * m, 1))
    H = dn._hessian(J)[0]
    np.testing.assert_allclose(dn._hessian_column(J), H, rtol=0, atol=1e-13 * np.abs(H).max())


def test_atoms_equal_the_dataclass_constructor():
    """Atoms made as one dict are the frozen dataclass's objects (fields, equality)."""
    from forcedist.contacts import Atom

    p = fd.load_problem(QUAD)
    for c in p.contacts + _ring(3, 0.6, 1).contacts:
        for a in c.atoms():
            b = Atom(a.position, a.frame, a.mu, a.torsion)
            assert a == b and list(a.__dict__) == list(b.__dict__)
            assert all(a.__dict__[k] is b.__dict__[k] for k in b.__dict__)
            assert a.size == b.size and type(a) is Atom


def test_layout_arrays_equal_the_per_contact_ones():
    """Centres, offsets and weights of layouts of point, soft-finger and surface contacts
    equal those read contact by contact; the kept weight diagonal is returned as a copy.
    """
    for path in sorted(PROBLEMS.glob("*.toml")):
        p = fd.load_problem(path)
        if not isinstance(p, fd.DistributionProblem):
            continue
        lay = Layout(p)
        centres = np.array([c.position for c in lay.contacts], dtype=float).reshape(lay.n, 3)
        np.testing.assert_array_equal(lay._centres, centres)
        sizes = np.array([a.size for a in lay.atoms], dtype=int)
        np.testing.assert_array_equal(lay.offsets, np.concatenate([[0], np.cumsum(sizes)[:-1]]))
        assert lay.nx == int(sizes.sum())
        d = lay.weight_diagonal()
        d[:] = -1.0
        np.testing.assert_array_equal(lay.weight_diagonal(), Layout(p).weight_diagonal())


def _old_cones(builder) -> list:
    """``ProgramBuilder._cones`` as the loop over every dimension made it."""
    from forcedist.conic import Cone, _cone

    cones: list = []
    for _, blk in builder._order():
        for dim in blk.dims:
            if cones and blk.kind in ("zero", "nonneg") and cones[-1].kind == blk.kind:
                cones[-1] = Cone(blk.kind, cones[-1].dim + dim)
            else:
                cones.append(_cone(blk.kind, dim, blk.alpha))
    return cones


def test_program_cones_and_ruiz_blocks_equal_the_old_loops():
    """Cones of mixed blocks (zero, nonneg, soc of several sizes, pow3), and the zero rows
    and Ruiz block starts from one pass, equal the per-dimension loops' (every shipped
    distribution problem under every objective it builds as one program).
    """
    from forcedist import scaling
    from forcedist.conic import ProgramBuilder

    b = ProgramBuilder(4)
    b.add_triplets("soc", np.array([0, 1, 2]), np.array([0, 1, 2]), np.ones(3), np.zeros(5), [3, 2])
    b.add_triplets("zero", np.array([0]), np.array([3]), np.ones(1), np.zeros(1))
    b.add_triplets("nonneg", np.array([0]), np.array([0]), np.ones(1), np.zeros(2))
    b.add_triplets("soc", np.array([0]), np.array([1]), np.ones(1), np.zeros(6), [3, 3])
    b.add_triplets("pow3", np.array([0]), np.array([2]), np.ones(1), np.zeros(3), None, 0.3)
    b.add_triplets("nonneg", np.array([0]), np.array([1]), np.ones(1), np.zeros(1))
    programs = [b.build(None, np.zeros(4))]
    assert b._cones() == _old_cones(b)
    from forcedist.distribution.objectives import get_objective

    for path in sorted(PROBLEMS.glob("*.toml")):
        p = fd.load_problem(path)
        if isinstance(p, fd.DistributionProblem):
            programs.append(get_objective("min_norm").build(Layout(p), {}))
    for prog in programs:
        zero, starts = scaling._zero_and_starts(prog)
        np.testing.assert_array_equal(zero, scaling._zero_rows(prog))
        np.testing.assert_array_equal(starts, scaling._groups(scaling._block_ids(prog))[1])


def test_the_uniform_scaling_shares_a_and_equals_the_product():
    """``Scaling.apply`` with ``D = E = 1`` passes ``A`` on as it is (``A`` times 1.0)."""
    from forcedist.distribution.objectives import get_objective

    prog = get_objective("min_norm").build(Layout(fd.load_problem(QUAD)), {})
    sc = Scaling.uniform(prog)
    out = sc.apply(prog)
    assert out.A is prog.A
    np.testing.assert_array_equal(out.A.data, prog.A.data * sc.a_factors(prog.A))
    np.testing.assert_array_equal(out.P.data, prog.P.data * sc.p_factors(prog.P))


@settings(max_examples=ci_examples(24, 8), deadline=None, derandomize=True)
@given(
    n=st.sampled_from([4, 60]),
    mu=st.sampled_from([1e-3, 0.6, 50.0]),
    load=st.sampled_from([1e-3, 1.0, 1e6]),
    length=st.sampled_from([1e-3, 1.0, 1e3]),
    seed=st.integers(0, 1000),
)
def test_the_fresh_one_shot_polish_equals_the_active_set_route(n, mu, load, length, seed):
    """``forcedist.solve(fast_path=False)`` of a structure built afresh (its loose start on
    the uniformly scaled program, Clarabel equilibrating): the active-set route's status
    and forces (to that route's own error), its settings reported, at loads 1e-3..1e6,
    lengths 1e-3..1e3 and mu 1e-3..50.
    """
    base = strat.scale_problem(_ring(n, mu, seed), load, length)
    for w in _loads(base, mu, length, seed)[:4]:
        got, want = both_polishes(base, w)
        assert got.status == want.status
        if got.solver == f"clarabel + {fsolver.POLISH_LABEL}":
            used = got.info["solver_settings"]
            assert used["tol_gap_abs"] == fsolver.START_GAP
            assert used["iterative_refinement_enable"] is False
        if got.status == "optimal":
            scale = np.abs(want.forces).max()
            np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-5 * scale)
            assert got.check().passed
    fsolver.clear_structures()


def test_upper_csc_equals_the_per_entry_test():
    """The last-entry test of ``_upper_csc`` is the per-entry one on sorted CSC matrices:
    upper, with an entry below the diagonal, empty columns, stored zeros, unsorted.
    """
    import scipy.sparse as sp

    from forcedist.conic import _upper_csc

    def old(P, n):
        if not (isinstance(P, sp.csc_matrix) and P.shape == (n, n) and P.has_sorted_indices):
            return False
        cols = np.repeat(np.arange(n), np.diff(P.indptr))
        return bool((P.indices <= cols).all() and (P.data != 0.0).all())

    rng = np.random.default_rng(5)
    seen = set()
    for k in range(300):
        n = int(rng.integers(1, 8))
        D = rng.normal(size=(n, n)) * (rng.random((n, n)) < 0.4)
        if k % 3:
            D = np.triu(D)
        P = sp.csc_matrix(D)
        if k % 7 == 0 and P.nnz:
            P.data[0] = 0.0  # a stored zero
        if k % 11 == 0 and P.nnz > 1:
            P.indices[: P.indptr[1]] = P.indices[: P.indptr[1]][::-1].copy()
            P.has_sorted_indices = False
        seen.add(old(P, n))
        assert _upper_csc(P, n) == old(P, n)
    assert seen == {True, False}


def test_start_duals_equal_the_general_route():
    """Clarabel's lean start (``z`` read on the equilibrium rows only) gives the general
    route's unscaled equilibrium duals bit for bit, and ``(None, t)`` on an infeasible load.
    """
    from forcedist.backends import get_backend
    from forcedist.backends.base import KeptScaling
    from forcedist.distribution.objectives import get_objective

    backend = get_backend(None)
    p = _ring(60, 0.6, 2)
    lay = Layout(p)
    prog = get_objective("min_norm").build(lay, {})
    eq = prog.rows["equilibrium"]
    for uniform in (True, False):
        kept = KeptScaling(prog, uniform=uniform)
        for k, w in enumerate(_loads(p, 0.6, 1.0, 2)):
            b = prog.b.copy()
            b[eq] = -w
            q = dataclasses.replace(prog, b=b)
            lean = backend.start_duals(q, kept, eq, fsolver.START_GAP)
            raw = backend.solve_kept(q, kept, polish=False, start=fsolver.START_GAP)
            want = fsolver.equilibrium_duals(q, raw)
            assert lean is not None
            if raw.claimed == "infeasible":
                assert lean[0] is None and k == 7  # (the pull away from the ground)
            else:
                assert raw.status == "optimal" and want is not None
                np.testing.assert_array_equal(lean[0], want)


def _old_maps(lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    """``G``, the force and the moment map as per-atom constructions make them."""
    from forcedist.layout import _cross_frames

    na = len(lay.atoms)
    frames, pos, off, soft = lay._frames, lay._positions, lay.offsets, lay._soft
    G = np.zeros((6, lay.nx))
    cols = off[:, None] + np.arange(3)[None, :]
    G[:3, cols] = frames.transpose(1, 0, 2)
    G[3:, cols] = _cross_frames(pos - lay.reference_point, frames).transpose(1, 0, 2)
    if soft.any():
        G[3:, off[soft] + 3] = frames[soft, :, 2].T
    F = np.zeros((3 * lay.n, lay.nx))
    M = np.zeros((3 * lay.n, lay.nx))
    for k in range(na):
        i = lay.atom_contact[k]
        F[3 * i : 3 * i + 3, off[k] : off[k] + 3] += frames[k]
        r = pos[k] - lay.contacts[i].position
        M[3 * i : 3 * i + 3, off[k] : off[k] + 3] += np.cross(r, frames[k].T).T
        if soft[k]:
            M[3 * i : 3 * i + 3, off[k] + 3] += frames[k][:, 2]
    return G, F, M


def test_layout_maps_equal_the_per_atom_construction():
    """``G``, the force and moment maps of point layouts (built block by block) and of
    soft-finger and surface layouts (the general route) equal the per-atom construction.
    """
    problems = [_ring(7, 0.6, 1), fd.load_problem(QUAD)]
    problems += [
        q
        for path in sorted(PROBLEMS.glob("*.toml"))
        if isinstance(q := fd.load_problem(path), fd.DistributionProblem)
    ]
    kinds = set()
    for p in problems:
        lay = Layout(p)
        kinds.add(len(lay.atoms) == lay.n and lay.nx == 3 * lay.n)
        G, F, M = _old_maps(lay)
        np.testing.assert_array_equal(lay.G, G)
        np.testing.assert_array_equal(lay.force_matrix.toarray(), F)
        assert lay.force_matrix.has_sorted_indices
        # (its rows made on first use; np.cross rounds as the formula does, to an ulp)
        got = lay.moment_matrix.toarray()
        np.testing.assert_allclose(got, M, rtol=0, atol=1e-15 * max(1.0, np.abs(M).max()))
    assert kinds == {True, False}


def assert_same_program(got, want) -> None:
    """``got`` and ``want`` have the same ``A`` and ``P`` (type, shape, CSC arrays and their
    dtypes, entry for entry), ``b``, cones and row names.
    """
    for name in ("A", "P"):
        g, w = getattr(got, name), getattr(want, name)
        assert type(g) is type(w) and g.shape == w.shape
        for part in ("indices", "indptr", "data"):
            assert getattr(g, part).dtype == getattr(w, part).dtype
            np.testing.assert_array_equal(getattr(g, part), getattr(w, part))
    np.testing.assert_array_equal(got.b, want.b)
    assert got.cones == want.cones and got.rows == want.rows


def _generic_min_norm(lay: Layout):
    """``MinNorm``'s program through the ``ProgramBuilder`` (the general route)."""
    from forcedist.conic import ProgramBuilder, diagonal_csc

    b = ProgramBuilder(lay.nx)
    lay.add_admissible(b)
    return b.build(diagonal_csc(2.0 * lay.weight_diagonal()), np.zeros(lay.nx))


def test_point_programs_equal_the_builders():
    """The min_norm program of point atoms written column by column is the builder's,
    entry for entry (indices, pointers, values, their types), with the same ``b``, cones
    and row names; layouts it does not cover (pyramids, bounds, soft fingers, mu 0 or inf,
    linear limits) take the builder.
    """
    from forcedist.distribution.objectives import get_objective

    problems = [_ring(n, mu, s) for n, mu, s in ((3, 0.6, 1), (50, 1e-3, 2), (7, 50.0, 3))]
    mixed = _ring(5, 0.6, 4)
    mixed = mixed.replace(
        contacts=tuple(
            dataclasses.replace(c, mu=[0.3, 0.9][k % 2]) for k, c in enumerate(mixed.contacts)
        )
    )
    problems.append(mixed)
    problems += [
        q
        for path in sorted(PROBLEMS.glob("*.toml"))
        if isinstance(q := fd.load_problem(path), fd.DistributionProblem)
    ]
    problems += [p.with_cone("pyramid") for p in problems[:2]]
    zero_mu = _ring(4, 0.6, 5)
    first = dataclasses.replace(zero_mu.contacts[0], mu=0.0)
    zero_mu = zero_mu.replace(contacts=(first, *zero_mu.contacts[1:]))
    problems.append(zero_mu)
    covered = 0
    for p in problems:
        lay = Layout(p)
        got = get_objective("min_norm").build(lay, {})
        want = _generic_min_norm(lay)
        covered += lay.point_admissible() is not None
        assert_same_program(got, want)
        np.testing.assert_array_equal(got.q, want.q)
        assert got.tolerance == want.tolerance and got.scale == want.scale
    assert 4 <= covered < len(problems)


def test_clarabel_cones_repeat_shared_cone_objects():
    """A program's shared soc cone gives one Clarabel cone object, repeated; Clarabel's
    answer is the one of a list of distinct objects, bit for bit.
    """
    import clarabel

    from forcedist.backends.clarabel_backend import _cones, _settings
    from forcedist.distribution.objectives import get_objective

    prog = get_objective("min_norm").build(Layout(_ring(20, 0.6, 3)), {})
    shared = _cones(prog)
    fresh = [
        clarabel.ZeroConeT(c.dim) if c.kind == "zero" else clarabel.SecondOrderConeT(c.dim)
        for c in prog.cones
    ]
    assert len(shared) == len(prog.cones) and shared[1] is shared[-1]
    s = _settings(False)
    x = [
        np.array(clarabel.DefaultSolver(prog.P, prog.q, prog.A, prog.b, k, s).solve().x)
        for k in (shared, fresh)
    ]
    np.testing.assert_array_equal(x[0], x[1])
