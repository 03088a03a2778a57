"""Review of the vectorised cone rows and the dual Newton polish (docs/design.md §30.3).

The vectorised ``Layout.add_cones``, ``scaling._block_ids``/``_zero_rows`` and
``polish._Cones.of`` are checked against the per-atom loops they replaced (kept here as
the reference) on every contact kind, both cone types and per-contact ``mu`` overrides;
the kept-structure snapshot sees an array changed in place whatever its annotation; the
fused closed-form test's clear misses are refused by the general test too (scales,
lengths, ``mu``, rank-deficient stances); the kept dual Newton kernel is read once per
call (threads); moved contacts refresh the polish; infeasible loads keep their
certificates.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt
import pytest
import strategies as strat
from conftest import PROBLEMS, ci_examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_dual_newton import _loads, _stance, _with_load
from test_performance_hit import _GENERAL, _fused_only, fused_kernel

import forcedist as fd
from forcedist import polish as fpolish
from forcedist import scaling
from forcedist.conic import ProgramBuilder
from forcedist.contacts import Atom, PointContact
from forcedist.distribution import solver as fsolver
from forcedist.distribution.objectives import get_objective
from forcedist.layout import Layout, _cone_triplets

QUAD = PROBLEMS / "quadruped_flat.toml"
POLISHED = f"clarabel + {fsolver.POLISH_LABEL}"
MG = 30.0 * 9.81  # [N] the quadruped's weight


# ----- the per-atom loops the vectorised code replaced (the reference) -----------------
def _old_add_cones(layout: Layout, builder: ProgramBuilder, mu=None, cone=None) -> None:
    spec = cone or layout.cone
    parts: dict[str, tuple[list, list, list, list[int]]] = {}
    start = {"zero": 0, "nonneg": 0, "soc": 0}
    for k, a in enumerate(layout.atoms):
        mu_k = a.mu if mu is None else float(mu[layout.atom_contact[k]])
        o = int(layout.offsets[k])
        for kind, (rr, cc, vv), height in _cone_triplets(mu_k, a.torsion, spec):
            R, C, V, dims = parts.setdefault(kind, ([], [], [], []))
            R.append(rr + start[kind])
            C.append(cc + o)
            V.append(vv)
            dims.append(height)
            start[kind] += height
    for kind in ("zero", "nonneg", "soc"):
        if kind not in parts:
            continue
        R, C, V, dims = parts[kind]
        merged = dims if kind == "soc" else [sum(dims)]
        builder.add_in_cone_triplets(
            kind,
            np.concatenate(R),
            np.concatenate(C),
            np.concatenate(V),
            np.zeros(start[kind]),
            merged,
        )


def _old_block_ids(program) -> np.ndarray:
    ids = np.empty(program.b.shape[0], dtype=np.int64)
    row = nxt = 0
    for c in program.cones:
        if c.kind in ("zero", "nonneg"):
            ids[row : row + c.dim] = np.arange(nxt, nxt + c.dim)
            nxt += c.dim
        else:
            ids[row : row + c.dim] = nxt
            nxt += 1
        row += c.dim
    return ids


def _old_zero_rows(program) -> np.ndarray:
    mask = np.zeros(program.b.shape[0], dtype=bool)
    row = 0
    for c in program.cones:
        if c.kind == "zero":
            mask[row : row + c.dim] = True
        row += c.dim
    return mask


def _old_rows(program, kind: str) -> np.ndarray:
    kinds = [c.kind for c in program.cones]
    dims = np.array([c.dim for c in program.cones], dtype=int)
    starts = np.concatenate([[0], np.cumsum(dims)[:-1]]).astype(int)
    sel = [i for i, k in enumerate(kinds) if k == kind]
    if not sel:
        return np.zeros(0, dtype=int)
    return np.concatenate([np.arange(starts[i], starts[i] + dims[i]) for i in sel])


def _cone_program(layout: Layout, add, mu=None, cone=None):
    b = ProgramBuilder(layout.nx)
    add(layout, b, mu, cone)
    return b.build(None, np.zeros(layout.nx))


def _same_program(a, b) -> None:
    def kinds(p):
        return [(c.kind, c.dim, c.alpha) for c in p.cones]

    assert kinds(a) == kinds(b)
    A, B = a.A.tocsc(), b.A.tocsc()
    assert A.shape == B.shape
    np.testing.assert_array_equal(A.indptr, B.indptr)
    np.testing.assert_array_equal(A.indices, B.indices)
    np.testing.assert_array_equal(A.data, B.data)
    np.testing.assert_array_equal(a.b, b.b)


@settings(
    max_examples=ci_examples(80, 30),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    case=strat.distribution_cases(("min_norm",)),
    cone=strat.cones(),
    override=st.sampled_from(["none", "random", "inf", "zero", "shared"]),
    seed=st.integers(0, 1000),
)
def test_vectorised_cone_rows_are_the_per_atom_program(case, cone, override, seed):
    """Point, soft-finger and surface atoms, exact and pyramid cones, per-contact ``mu``
    overrides (random, opened to inf, 0, one value shared by every contact): the same
    triplets in the same row order, the same cones, in atom order; and the vectorised
    block ids, zero rows and cone rows of the whole program are the loops' answers.
    """
    problem = case.problem.with_cone(cone)
    lay = Layout(problem)
    rng = np.random.default_rng(seed)
    n = lay.n
    mu = {
        "none": None,
        "random": rng.choice([0.0, 0.3, 0.3, 1.7, 50.0], n),
        "inf": np.where(rng.random(n) < 0.5, np.inf, 0.6),
        "zero": np.zeros(n),
        "shared": [0.4] * n,
    }[override]
    if mu is not None and any(a.torsion is not None for a in lay.atoms):
        mu = np.where(np.asarray(mu) > 0, mu, 0.2)  # a soft finger needs mu > 0
    new = _cone_program(lay, lambda la, b, m, c: la.add_cones(b, m, c), mu, None)
    old = _cone_program(lay, _old_add_cones, mu, None)
    _same_program(new, old)
    program = get_objective("min_norm").build(lay, {})
    np.testing.assert_array_equal(scaling._block_ids(program), _old_block_ids(program))
    np.testing.assert_array_equal(scaling._zero_rows(program), _old_zero_rows(program))
    cones = fpolish._Cones.of(program)
    for got, kind in ((cones.zero, "zero"), (cones.nonneg, "nonneg"), (cones.soc_rows, "soc")):
        np.testing.assert_array_equal(got, _old_rows(program, kind))


def test_the_cone_strategy_reaches_every_atom_kind():
    """The cases above hold soft fingers, surfaces and pyramids (the strategy is real)."""
    seen: set[str] = set()

    @settings(max_examples=60, deadline=None, derandomize=True)
    @given(case=strat.distribution_cases(("min_norm",)), cone=strat.cones())
    def look(case, cone):
        lay = Layout(case.problem.with_cone(cone))
        seen.update(c.type for c in lay.contacts)
        seen.add(cone.type)

    look()
    assert {"point", "soft_finger", "surface", "exact", "pyramid"} <= seen


# ----- the kept-structure snapshot --------------------------------------------------------
@dataclasses.dataclass(frozen=True, kw_only=True)
class _OffsetContact(PointContact):
    """A user's contact whose atom sits at ``position + offset`` (an array field annotated
    with ``numpy.typing``, not ``np.ndarray``).
    """

    offset: npt.NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros(3))

    def atoms(self) -> list[Atom]:
        return [Atom(self.position + self.offset, self.frame, self.mu)]


@pytest.mark.parametrize("fast_path", [True, False])
def test_kept_structure_sees_an_array_of_any_annotation_changed_in_place(fast_path):
    """An array field that is not annotated ``np.ndarray`` (``npt.NDArray``) edited in
    place (the same contact objects): the structure is rebuilt, the answer is the fresh one.
    """
    p = fd.load_problem(QUAD)
    contacts = tuple(
        _OffsetContact(name=c.name, position=c.position, normal=c.normal, mu=c.mu, weight=c.weight)
        for c in p.contacts
    )
    problem = p.replace(contacts=contacts)
    fsolver.clear_structures()
    before = fd.solve(problem, fast_path=fast_path)
    contacts[0].offset[:] = [0.3, -0.2, 0.0]  # the same objects, other data
    after = fd.solve(problem, fast_path=fast_path)
    fsolver.clear_structures()
    fresh = fd.solve(problem, fast_path=fast_path)
    assert before.status == after.status == fresh.status == "optimal"
    np.testing.assert_array_equal(after.forces, fresh.forces)
    assert not np.allclose(after.forces, before.forces, rtol=0, atol=1e-6)


def test_snapshot_skips_only_scalar_fields():
    """The snapshot reads every field but those annotated as immutable scalars."""
    names = fsolver._snapshot_fields(_OffsetContact)
    assert {"position", "normal", "tangent", "frame", "offset"} <= set(names)
    assert not {"name", "mu", "weight", "fn_min", "fn_max", "priority"} & set(names)
    assert set(fsolver._snapshot_fields(fd.LinearForceConstraint)) == {"C", "lower", "upper"}


# ----- the fused closed-form test's clear misses -------------------------------------------
@settings(max_examples=ci_examples(60, 20), deadline=None, derandomize=True)
@given(**strat.DEGENERATE_STANCES)
def test_a_clear_miss_is_refused_by_the_general_test_too(kind, mu, load, length, seed):
    """Scales 1e-3..1e6, lengths 1e-3..1e3, mu 1e-3..50, rank-deficient ``G``: whenever
    the fused test refuses outright, ``x`` is bit for bit the general test's and the
    general test refuses too; whenever it accepts, the general test's forces are its own.
    """
    base = strat.scale_problem(_stance(kind, mu, seed), load, length)
    found = fused_kernel(base)
    if found is None:
        return
    d, kernel, f = found
    for w in _loads(base, mu, length, seed):
        lay = d.layout.with_wrench(w)
        np.testing.assert_array_equal(f.Kn @ w, -(kernel.K @ w))  # the same x
        got = _fused_only(kernel, lay)
        want = kernel._solve(lay, 0.0)
        if got is None:
            assert want is None
        elif got is not _GENERAL and want is not None:
            np.testing.assert_array_equal(got.x, want.x)


def test_the_clear_miss_strategy_reaches_a_clear_miss():
    hits = 0
    for kind in ("ring", "two", "colinear", "apex"):
        base = strat.scale_problem(_stance(kind, 0.6, 3), 1e6, 1e3)
        d = fd.Distributor(base)
        if d._kernel is None or d._kernel.fused is None:
            continue
        for w in _loads(base, 0.6, 1e3, 3):
            hits += _fused_only(d._kernel, d.layout.with_wrench(w)) is None
    assert hits >= 3


# ----- the kept dual Newton kernel: one read per call -------------------------------------
class _Racing:
    """A kept structure whose ``newton`` another thread replaces at every read with a
    polishing kernel (no cold start), as ``_polisher`` of a concurrent call may.
    """

    def __init__(self, layout: Layout) -> None:
        self.layout = layout

    @property
    def newton(self):
        return fsolver.NewtonKernel.of(self.layout, None, "min_norm")

    @newton.setter
    def newton(self, value) -> None:
        pass


def test_the_dual_newton_route_reads_the_kept_kernel_once():
    """A concurrent ``_polisher`` replacing ``kept.newton`` between the route's reads
    cannot hand the route a kernel without a cold start (no ``SolverError``).
    """
    from forcedist.distribution.fastpath import LeastNorm

    p = fd.load_problem(QUAD)
    w = p.wrench.copy()
    w[0] += 0.38 * abs(w[2])
    lay = Layout(_with_load(p, w))
    sol = fsolver._newton_route(_Racing(lay), lay, LeastNorm.of(lay))
    assert sol is not None and sol.status == "optimal"


def test_threads_sharing_kept_structures_give_the_serial_answers():
    """``forcedist.solve`` from four threads on one layout (hits, dual Newton answers,
    polished solver answers, infeasible pulls): every answer is the serial one.
    """
    p = fd.load_problem(QUAD)
    rng = np.random.default_rng(5)
    loads = []
    for k in range(24):
        w = p.wrench.copy()
        th = rng.uniform(0, 2 * np.pi)
        w[:2] += rng.uniform(0.0, 0.5) * abs(w[2]) * np.array([np.cos(th), np.sin(th)])
        if k % 8 == 7:
            w[2] = -w[2]
        loads.append(w)
    jobs = [(_with_load(p, w), fast) for w in loads for fast in (True, False)]
    fsolver.clear_structures()
    serial = [fd.solve(q, fast_path=fast) for q, fast in jobs]
    for _ in range(3):
        fsolver.clear_structures()
        with ThreadPoolExecutor(4) as pool:
            threaded = list(pool.map(lambda job: fd.solve(job[0], fast_path=job[1]), jobs))
        for a, b in zip(threaded, serial, strict=True):
            assert a.status == b.status
            if b.ok:
                np.testing.assert_allclose(a.forces, b.forces, rtol=0, atol=1e-9 * 1e3)
    assert {s.solver for s in serial} >= {POLISHED, fsolver.NEWTON_LABEL}


# ----- the Distributor's polish after moved contacts; infeasible loads -------------------
def test_moved_contacts_refresh_the_polish():
    """After ``positions=``/``normals=`` the polish works on the new geometry: the answer
    is a fresh Distributor's on the moved problem and passes the independent check.
    """
    import reference as ref

    p = fd.load_problem(QUAD)
    w = p.wrench.copy()
    w[:2] += 0.38 * abs(w[2]) * np.array([0.8, 0.6])
    d = fd.Distributor(p, fast_path=False)
    assert d.solve(wrench=w).solver == POLISHED
    pos = np.array([c.position for c in p.contacts]) * np.array([1.3, 0.8, 1.0])
    nrm = np.array([c.normal for c in p.contacts]) + np.array([0.05, -0.03, 0.0])
    got = d.solve(wrench=w, positions=pos, normals=nrm)
    fresh = fd.Distributor(d.problem, fast_path=False).solve(wrench=w)
    assert got.solver == fresh.solver == POLISHED
    # (the moved solver's multipliers and a fresh one's differ in their last digits)
    np.testing.assert_allclose(got.forces, fresh.forces, rtol=0, atol=1e-12 * MG)
    v = ref.check_distribution(ref.Geometry.of(_with_load(d.problem, w)), got)
    assert v.ok(), v.describe()


@pytest.mark.parametrize("route", ["distributor", "solve"])
def test_an_infeasible_load_keeps_its_certificate_on_both_routes(route, monkeypatch):
    """A load the solver proves infeasible, through the Distributor and ``forcedist.solve``:
    status ``infeasible`` with a certificate, as the active-set route; the refused polish
    costs one interior-point solve more (the unpolished claim, then the polished route).
    """
    from forcedist.backends import clarabel_backend as cb

    p = fd.load_problem(QUAD)
    w = p.wrench.copy()
    w[2] = -w[2]
    q = _with_load(p, w)
    calls = []
    # (the polished route's loose start, docs/design.md §30.7, is an interior-point solve too,
    # read in full or for its equilibrium duals alone, and so is the Distributor's solve for
    # the multipliers alone)
    for cls, name in (
        (cb.ClarabelPersistent, "solve"),
        (cb.ClarabelPersistent, "scaled_multipliers"),
        (cb.ClarabelBackend, "_solve"),
        (cb.ClarabelBackend, "_solve_start"),
        (cb.ClarabelBackend, "start_duals"),
    ):
        real = getattr(cls, name)

        def counting(*a, real=real, **k):
            calls.append(1)
            return real(*a, **k)

        monkeypatch.setattr(cls, name, counting)

    def once(polish):
        if route == "distributor":
            d = fd.Distributor(p, fast_path=False, polish=polish)
            calls.clear()
            return d.solve(wrench=w)
        fsolver.clear_structures()
        fd.solve(p, fast_path=False, polish=polish)  # keeps the structure
        calls.clear()
        return fd.solve(q, fast_path=False, polish=polish)

    want = once("active-set")
    n_want = len(calls)
    got = once("dual-newton")
    assert got.status == want.status == "infeasible"
    assert got.certificate is not None
    assert len(calls) == n_want + 1
