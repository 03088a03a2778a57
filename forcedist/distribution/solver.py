"""The distribution family's solve: an objective's outcome through the verification gate.

:func:`solve_distribution` runs the problem's objective (:mod:`.objectives`) on its
:class:`~forcedist.layout.Layout` and :func:`gated_solution` turns the outcome into a
:class:`~forcedist.Solution` through the gate and its recovery (docs/design.md
§Verification gate).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..backends import Backend, RawResult, get_backend
from ..backends.base import KeptScaling
from ..certificate import Certificate, closest_balanceable, find_certificate
from ..conic import ConicProgram
from ..dual_newton import DualNewton
from ..errors import InputError, SolverError
from ..headline import join_parts
from ..kernels import ACCEPT as FUSED_ACCEPT
from ..kernels import CLEAR_MISS as FUSED_CLEAR_MISS
from ..kernels import closed_form_test
from ..layout import Layout
from ..solution import Solution, contact_metrics, status_of
from ..verify import (
    GATE_RTOL,
    QUICK_SLACK,
    Admissibility,
    QuickGate,
    admissibility,
    polish,
    quick_gate,
)
from ..verify import _static as gate_arrays
from .fastpath import EPS, MESSAGE, RESIDUAL_RTOL, SOLVER_LABEL, ConeCheck, LeastNorm
from .margin.force_margin import force_margin
from .objective import Outcome, outcome_from
from .objectives import get_objective
from .problem import DistributionProblem

SMALL_CONES = 24
"""Up to this many tested cones :class:`ClosedFormKernel` tests them on Python floats."""
CLEAR_MISS = 1e-8
"""A closed-form cone miss larger than this times (the cone rows' size + C) times ``||x||``
is final: the general test's products differ from the fused ones by rounding only
(``<= n eps`` of that size), so it refuses too (docs/design.md §30.3)."""
POLISHES = ("dual-newton", "active-set")
"""The refinements of a ``min_norm`` solver answer (``polish`` of :func:`solve_distribution`
and :class:`~.distributor.Distributor`, docs/design.md §30.3)."""
FAST_OBJECTIVES = ("min_norm", "track")
"""Objectives with the closed-form path (:mod:`.fastpath`, docs/design.md §30)."""
START_GAP = 1e-5
"""The interior-point stop (gap and feasibility tolerances) of a solve whose answer the dual
Newton polish refines to the exact optimum and certifies (default solver settings only;
a refused polish re-solves at the usual tolerances, docs/design.md §30.7)."""


def solve_distribution(
    problem: DistributionProblem,
    objective: str | None = None,
    cone: str | None = None,
    solver: str | None = None,
    solver_options: Mapping[str, Any] | None = None,
    fast_path: bool = True,
    polish: str = "dual-newton",
    **options: Any,
) -> Solution:
    """Solve a :class:`~forcedist.distribution.DistributionProblem`.

    See :func:`forcedist.solve`; ``solver_options``: docs/design.md §Solver settings.
    ``fast_path``: ``min_norm`` and ``track`` try the exact closed form first
    (docs/design.md §30) unless a solver or solver settings are named; ``False`` always
    runs the solver.  ``polish``: how a ``min_norm`` solver answer is refined, as for
    :class:`~.distributor.Distributor` (``"dual-newton"`` or ``"active-set"``).
    """
    if not isinstance(fast_path, bool):
        raise InputError("fast_path", "must be true or false", fast_path)
    if polish not in POLISHES:
        raise InputError("polish", "unknown polish", polish, POLISHES)
    problem = problem.with_objective(objective, **options).with_cone(cone)
    backend = get_backend(solver) if solver_options is None else get_backend(solver, solver_options)
    obj = get_objective(problem.objective.name)
    opts = obj.parse_options(problem.objective.options)
    name = problem.objective.name
    fast_ok = fast_path and solver is None and not solver_options and name in FAST_OBJECTIVES
    kept = _kept_structure(problem, obj, opts, fast_ok)
    if kept is not None:
        layout = kept.layout.with_wrench(problem.wrench)
        layout.problem = problem
        program = dataclasses.replace(kept.program, b=kept.program.b.copy())
        program.b[kept.eq] = -layout.w
    else:
        layout = Layout(problem)
        if not obj.single_program():
            outcome = obj.run(layout, backend, opts)
            return gated_solution(layout, backend, outcome, problem.objective.name)
        program = obj.build(layout, opts)  # what Objective.run does, keeping the duals
    if fast_ok:
        if (
            kept is not None
            and kept.least is not None
            and kept.check is not None
            and kept.x_ref is not None
        ):
            least, check, x_ref = kept.least, kept.check, kept.x_ref
        else:
            x_ref = obj.recover(np.zeros(layout.nx), layout, opts)
            least, check = LeastNorm.of(layout), ConeCheck(program, program.rows["equilibrium"])
        fast = closed_form(layout, least, check, x_ref)
        if fast is not None:
            return solution_of(layout, backend, *fast, name, label=SOLVER_LABEL)
        if name == "min_norm":  # the dual Newton route (docs/design.md §30.3)
            sol = _newton_route(kept, layout, least)
            if sol is not None:
                return sol
            polish = "active-set"  # (it failed on this load: not again as a polish)
    polisher: NewtonKernel | None = None
    refused = 0.0  # [s] a loose solve whose answer the polish did not certify
    if kept is not None:  # the kept equilibration and Solution template (docs/design.md §30)
        backend.check(program)
        polisher = _polisher(kept, name) if polish == "dual-newton" else None
        if polisher is not None:
            start = START_GAP if solver is None and not solver_options else None
            sc = kept.equilibration(uniform=start is not None)
            lean = None if start is None else backend.start_duals(program, sc, kept.eq, start)
            if isinstance(lean, tuple):  # (the solver's equilibrium duals alone)
                lam0, refused = lean
                sol = None if lam0 is None else polisher.polish_from(layout, lam0, refused, backend)
            else:  # (the start's own result where it did not end at full accuracy)
                raw = (
                    lean
                    if lean is not None
                    else backend.solve_kept(program, sc, polish=False, start=start)
                )
                sol = polisher.polish(layout, raw, program, backend)
                refused = raw.solve_time_s or 0.0
            if sol is not None:
                return sol
        raw = backend.solve_kept(program, kept.equilibration())
        if name in FAST_OBJECTIVES:  # (its Solution kernel made on first use)
            solved = kept.solved
            if solved is None:
                solved = kept.solved = SolvedKernel(kept.layout, name)
            sol = solved.solution(layout, raw, program, backend)
            if sol is not None:
                return after_refusal(sol, polisher is not None, refused)
    else:
        raw = backend.solve(program)
    outcome = outcome_from(raw, layout, recover=lambda x: obj.recover(x, layout, opts))
    duals = EquilibriumDuals(equilibrium_duals(program, raw))

    def resolve() -> Outcome:
        again = backend.solve(tightened(program, backend))
        duals.retry = equilibrium_duals(program, again)
        return outcome_from(again, layout, recover=lambda x: obj.recover(x, layout, opts))

    sol = gated_solution(layout, backend, outcome, name, resolve, duals)
    return after_refusal(sol, polisher is not None, refused)


@dataclass
class _Structure:
    """What a problem's solve builds that does not depend on its load (one layout)."""

    contacts: tuple
    constraints: tuple
    cone: Any
    objective: Any
    reference_point: np.ndarray
    arrays: tuple  # the contacts' and constraints' array data (caught if changed in place)
    layout: Layout
    program: ConicProgram
    eq: slice
    least: LeastNorm | None = None
    check: ConeCheck | None = None
    x_ref: np.ndarray | None = None
    scaling: KeptScaling | None = None
    start_scaling: KeptScaling | None = None
    solved: SolvedKernel | None = None
    newton: Any = None  # the dual Newton route's NewtonKernel, False where it does not apply

    def equilibration(self, uniform: bool = False) -> KeptScaling:
        """The kept scaling of :attr:`program`, made on first use.

        Ruiz (:attr:`scaling`), or ``uniform`` for the loose start (:attr:`start_scaling`,
        docs/design.md §30.7).
        """
        if uniform:
            if self.start_scaling is None:
                self.start_scaling = KeptScaling(self.program, uniform=True)
            return self.start_scaling
        if self.scaling is None:
            self.scaling = KeptScaling(self.program)
        return self.scaling


_STRUCTURES: list[_Structure] = []
"""The last few problems' load-independent structure, newest first (:func:`_kept_structure`)."""

KEEP_STRUCTURES = 4
"""How many problem structures ``solve`` keeps for problems that differ only in their load."""


_LOCK = threading.Lock()


_GETTERS: dict[type, Callable[[Any], tuple]] = {}


_IMMUTABLE = frozenset({"str", "float", "int", "bool", "complex", "None", "tuple[str, ...]"})
"""Annotations of values that cannot change in place (what the snapshot skips)."""


def _snapshot_fields(cls: type) -> tuple[str, ...]:
    """The fields of the dataclass ``cls`` that the kept-structure snapshot reads.

    Every field but those annotated as immutable scalars (``float``, ``str | None``,
    ``tuple[str, ...]``, ...): an array may sit in a field of any other annotation
    (``np.ndarray``, ``numpy.typing.NDArray``, an alias, ``Any``), and one changed in place
    must be seen.
    """

    def immutable(annotation: Any) -> bool:
        if annotation in (str, float, int, bool, complex, type(None)):
            return True
        if not isinstance(annotation, str):
            return False
        return all(part.strip() in _IMMUTABLE for part in annotation.split("|"))

    return tuple(f.name for f in dataclasses.fields(cls) if not immutable(f.type))


def _fields_of(cls: type) -> Callable[[Any], tuple]:
    """One ``attrgetter`` of the :func:`_snapshot_fields` of ``cls`` (a tuple of values)."""
    getter = _GETTERS.get(cls)
    if getter is None:
        names = _snapshot_fields(cls)
        one = operator.attrgetter(*names) if names else (lambda item: ())
        getter = _GETTERS[cls] = one if len(names) != 1 else (lambda item: (one(item),))
    return getter


def _arrays(items: tuple) -> tuple:
    """The bytes of every array field of ``items`` (dataclasses), in order."""
    if not items:
        return ()
    kind = type(items[0])
    if all(type(item) is kind for item in items):  # (one class: one getter for all)
        get = _fields_of(kind)
        nd = np.ndarray
        values = [value for fields in map(get, items) for value in fields if isinstance(value, nd)]
        return tuple(map(nd.tobytes, values))
    out: list[bytes] = []
    keep = out.append
    for item in items:
        for value in _fields_of(type(item))(item):
            if isinstance(value, np.ndarray):
                keep(value.tobytes())
    return tuple(out)


def clear_structures() -> None:
    """Forget the kept structures (the next ``solve`` of any problem builds everything)."""
    _STRUCTURES.clear()


def _kept_structure(
    problem: DistributionProblem, obj: Any, opts: Any, fast_ok: bool
) -> _Structure | None:
    """The kept structure of a problem that differs from an earlier one only in its load.

    The same contact, constraint and objective objects (a planner's ``replace(body=...)``),
    the same cone and reference point; a single-program objective whose program depends on
    the load only through the equilibrium rows of ``b`` (``Objective.recover`` not
    overridden); no robot.  Else the structure of this problem is kept for the next call
    and ``None`` returned: this call builds everything as before.
    """
    from .objective import Objective

    if (
        problem.robot is not None
        or not obj.single_program()
        or type(obj).recover is not Objective.recover
    ):
        return None
    o = problem.reference_point
    arrays = _arrays(problem.contacts) + _arrays(problem.constraints)
    with _LOCK:
        for k, st in enumerate(_STRUCTURES):
            if (
                st.contacts is problem.contacts
                and st.constraints is problem.constraints
                and st.cone == problem.cone
                and st.objective == problem.objective
                and np.array_equal(st.reference_point, o)
                and st.arrays == arrays
            ):
                if k:
                    _STRUCTURES.insert(0, _STRUCTURES.pop(k))
                if fast_ok and st.least is None:
                    st.x_ref = obj.recover(np.zeros(st.layout.nx), st.layout, opts)
                    st.least = LeastNorm.of(st.layout)
                    st.check = ConeCheck(st.program, st.eq)
                return st
    layout = Layout(problem)
    program = obj.build(layout, opts)
    eq = program.rows.get("equilibrium")
    if eq is None:
        return None
    gate_arrays(layout)  # kept on the template, so that its with_wrench copies share them
    quick_gate(layout)
    _force_product(layout)
    st = _Structure(
        problem.contacts,
        problem.constraints,
        problem.cone,
        problem.objective,
        np.array(o, dtype=float),
        arrays,
        layout,
        program,
        eq,
    )
    with _LOCK:
        _STRUCTURES.insert(0, st)
        del _STRUCTURES[KEEP_STRUCTURES:]
    return st


def _newton_route(kept: _Structure | None, layout: Layout, least: LeastNorm) -> Solution | None:
    """The dual Newton answer (:class:`NewtonKernel`) of a missed closed form, or ``None``.

    Its kernel is kept with a kept structure, else built for this layout.
    """
    if kept is None:
        own = NewtonKernel.of(layout, least, "min_norm")
        return None if own is None else own.solve(layout)
    kernel = kept.newton  # (read once: a concurrent call may replace it)
    if kernel is None:
        found = NewtonKernel.of(kept.layout, least, "min_norm")
        kernel = kept.newton = False if found is None else found
    if not kernel:
        return None
    if kernel.Y is None:  # (made by the polish, without a cold start)
        kernel.Y = least.Y
    return kernel.solve(layout)


def _polisher(kept: _Structure, objective: str) -> NewtonKernel | None:
    """The kept structure's dual Newton polish (:meth:`NewtonKernel.polish`), if it applies."""
    kernel = kept.newton  # (read once: a concurrent call may replace it)
    if kernel is None:
        found = NewtonKernel.of(kept.layout, kept.least, objective)
        kernel = kept.newton = False if found is None else found
    return kernel or None


def closed_form(
    layout: Layout, least: LeastNorm, check: ConeCheck, x_ref: np.ndarray
) -> tuple[Outcome, Verdict, EquilibriumDuals] | None:
    """The least-norm equilibrium if it is the optimum, verified; else ``None``.

    ``x = x_ref + d``, ``d = -K (G x_ref + w)`` (:class:`~.fastpath.LeastNorm`); it is
    taken when it balances the load (rank-revealing factors plus a residual check), lies
    in every cone, bound and linear limit of the program as solved
    (:class:`~.fastpath.ConeCheck`, rounding-safe) and passes the verification gate.
    The duals are ``y = Y (G x_ref + w)``.  docs/design.md §30 proves the answer exact.
    """
    start = time.perf_counter()
    r = least.residual(x_ref if x_ref.any() else None, layout.w)
    d = least.correction(r)
    if not (least.balanced(d, r) and check.inside(d)):
        return None
    x = x_ref + d
    adm = admissibility(layout, x)
    if not adm.passed:
        return None
    elapsed = time.perf_counter() - start
    outcome = Outcome("optimal", x, elapsed, 0)
    verdict = _optimal(Verdict("optimal"), x, adm, MESSAGE)
    return outcome, verdict, EquilibriumDuals(least.duals(r))


def solution_template(
    layout: Layout, objective: str, solver: str, message: str = ""
) -> dict[str, Any]:
    """The fields of an ``optimal`` distribution Solution that do not depend on the load.

    The lean routes (closed form, dual Newton, a kept solver's answer, batches) copy it and
    fill the forces and status per call (docs/design.md §30).
    """
    return dict(
        Solution(
            kind="distribution",
            status="optimal",
            objective=objective,
            contacts=[],
            forces=np.zeros((0, 3)),
            moments=np.zeros((0, 3)),
            margins=np.zeros(0),
            utilization=np.zeros(0),
            reference_point=np.array(layout.reference_point, dtype=float),
            solver=solver,
            solve_time_s=0.0,
            cone=layout.cone.describe(),
            message=message,
        ).__dict__
    )


def _from_template(
    template: dict[str, Any],
    names: list[str],
    forces: np.ndarray,
    reference_point: np.ndarray,
    x: np.ndarray,
    layout: Layout,
) -> tuple[Solution, dict[str, Any]]:
    """A Solution from :func:`solution_template` with one call's contacts, forces and ``x``.

    Returns it with its ``__dict__`` (assigned whole: reading ``sol.__dict__`` costs more),
    for the route's own fields (solver, info, duals, the deferred fill).
    """
    sd = template.copy()
    sd["contacts"] = list(names)
    sd["forces"] = forces
    sd["reference_point"] = reference_point.copy()
    sd["x"] = x
    sd["layout"] = layout
    sd["extra"] = {}
    sol = Solution.__new__(Solution)
    sol.__dict__ = sd
    return sol, sd


class ClosedFormKernel:
    """The closed-form route of one layout, its load-independent work done once.

    Per load only ``d = -K (G x_ref + w)``, one product of ``x`` with ``G``, the
    program's cone rows and the force map stacked (the residual ``G x + w`` shared by the
    balance test and the gate, the rounding-safe cone test of
    :meth:`~.fastpath._LeanTest.inside_products`, the forces), the gate's sufficient test
    (:class:`~forcedist.verify.QuickGate`; :func:`~forcedist.verify.admissibility` when
    it cannot decide) and a Solution filled from a template: status and forces at once;
    moments, margins, utilisation, duals and the gate's amounts (``info``) on first
    access (docs/design.md §30).  Layouts with a robot take :func:`closed_form` and
    :func:`solution_of` instead.

    Parameters
    ----------
    layout
        The layout (any load); ``least``, ``check``, ``x_ref`` as for :func:`closed_form`.
    objective
        The objective's name (``Solution.objective``).
    compiled
        Run the one-product test as :func:`forcedist.kernels.closed_form_test` (numba must
        be installed; docs/design.md §30.8).
    """

    def __init__(
        self,
        layout: Layout,
        least: LeastNorm,
        check: ConeCheck,
        x_ref: np.ndarray,
        objective: str,
        compiled: bool = False,
    ) -> None:
        self.least, self.check = least, check
        self.K = least.K
        Gd: Any = least._Gd
        self.top = least._top_value
        self.x_ref = x_ref if x_ref.any() else None
        self.g_ref = None if self.x_ref is None else Gd @ self.x_ref
        self.gate = QuickGate(layout)
        force = _force_product(layout)
        lean = check._lean
        # one product for the residual, the cone slacks and the forces (small layouts)
        self.stacked = None
        if (
            lean is not None
            and not check.never  # (a zero row outside equilibrium: inside_one refuses)
            and lean.nn is None
            and self.x_ref is None
            and isinstance(Gd, np.ndarray)
            and isinstance(force, np.ndarray)
        ):
            rows = lean.rows
            self.cuts = np.cumsum([6] + [len(r) for r in rows])
            self.stacked = np.vstack([Gd, *rows, force])
        self.Gd, self.force, self.lean = Gd, force, lean
        self.fused = self._fused(x_ref)
        self._test: Any = None  # the compiled test and its constants (the fused form only)
        self._params: np.ndarray | None = None
        if compiled and self.fused is not None:
            self._test, self._params = closed_form_test(), self._constants(self.fused)
        self.n = layout.n
        self.names = [c.name for c in layout.contacts]
        self.reference_point = np.array(layout.reference_point, dtype=float)
        self.template = solution_template(layout, objective, SOLVER_LABEL, MESSAGE)

    def _fused(self, x_ref: np.ndarray) -> _Fused | None:
        """The one-product form of :meth:`solve` (point atoms, exact cones), if it applies."""
        lean, gate = self.lean, self.gate
        if self.stacked is None or lean is None or len(lean.groups) != 1:
            return None
        rows, b, k, d, E, C = lean.groups[0]
        gate_rows = gate.cone_rows()
        if b is not None or d != 3 or gate_rows is None or not gate.bounds_free:
            return None
        mfn, t1, t2 = gate_rows
        na = mfn.shape[0]
        m = k + na
        # Y = S x: G x, then per cone (the program's, then the gate's) its first and second
        # tail component and its head (the program's s_0, the gate's mu fn), the forces
        cones = np.stack(
            [
                np.vstack([rows[k : 2 * k], t1]),
                np.vstack([rows[2 * k :], t2]),
                np.vstack([rows[:k], mfn]),
            ],
            axis=1,
        ).reshape(3 * m, -1)
        S = np.vstack([self.Gd, cones, self.force])
        scale = np.concatenate([np.full(k, 1.0 + 4.0 * EPS), np.ones(na)])
        # math.hypot and numpy's hypot may differ by an ulp or two: on the Python route the
        # gate's tails get 1 + 16 eps, so that a pass implies numpy's hypot <= mu fn
        factors = (1.0 + 4.0 * EPS, 1.0 + 16.0 * EPS)
        # a program cone missed by more than CLEAR_MISS (rows' size + C) ||x|| is missed by
        # the general test too (its products differ from these by rounding only)
        size = np.linalg.norm(rows[:k], axis=1) + np.linalg.norm(rows[k : 2 * k], axis=1)
        size += np.linalg.norm(rows[2 * k :], axis=1)
        clear = CLEAR_MISS * (float(size.max()) + C) if k else math.inf
        return _Fused(-self.K, S, m, k, scale, factors, m <= SMALL_CONES, E, C, clear)

    def _constants(self, f: _Fused) -> np.ndarray:
        """The ``prm`` of :func:`forcedist.kernels._closed_form.fused_test` for ``f``."""
        return np.array(
            [
                f.m,
                f.k,
                *f.factors,
                f.E,
                f.C,
                f.clear,
                RESIDUAL_RTOL,
                self.top,
                *self.gate.residual_constants(),
                GATE_RTOL,
                QUICK_SLACK,
            ]
        )

    def solve(self, layout: Layout) -> Solution | None:
        """The verified closed-form Solution of ``layout`` (its load ``w``), or ``None``."""
        start = time.perf_counter()
        w = layout.w
        f = self.fused
        if self._test is not None and f is not None:  # the same tests, compiled
            code, x, Y = self._test(f.Kn, f.S, w, self._params)
            if code == FUSED_ACCEPT:
                return self._solution(layout, x, w, Y[6 + 3 * f.m :], None, start)
            # (the general test on this x: a clear miss here is a clear miss there, §30.7)
            return None if code == FUSED_CLEAR_MISS else self._solve(layout, start, x)
        if f is not None:
            x = f.Kn @ w
            Y = f.S @ x
            X = math.hypot(*x.tolist())  # ||x||, to about one ulp
            thr = f.E + f.C * X
            m = f.m
            # every tested cone at once, on the one product: the program's (rounding-safe,
            # §30.3) and the gate's hypot(ft1, ft2) <= mu fn, both against the program's
            # threshold (>= 0: more than the gate asks)
            if f.small:  # a few cones: Python floats cost less than numpy calls
                yl = Y.tolist()
                hyp = math.hypot
                c, cg = f.factors
                mid = 6 + 3 * f.k
                it = iter(yl[6:mid])  # the program's cones: (tail, tail, head) each
                for a, b, h in zip(it, it, it, strict=False):
                    slack = h - hyp(a, b) * c
                    if not slack >= thr:
                        if slack < thr - f.clear * X:  # a clear miss of a program cone
                            return None
                        return self._solve(layout, start)
                it = iter(yl[mid : 6 + 3 * m])  # the gate's
                for a, b, h in zip(it, it, it, strict=False):
                    if not h - hyp(a, b) * cg >= thr:
                        return self._solve(layout, start)
                g0, g1, g2, g3, g4, g5 = yl[:6]
            else:
                T = np.hypot(Y[6 : 6 + 3 * m : 3], Y[7 : 6 + 3 * m : 3])
                T *= f.scale
                D = Y[8 : 6 + 3 * m : 3] - T
                if not float(D.min()) >= thr:
                    return self._solve(layout, start)
                g0, g1, g2, g3, g4, g5 = Y[:6].tolist()
            w0, w1, w2, w3, w4, w5 = w.tolist()
            r0, r1, r2, r3, r4, r5 = g0 + w0, g1 + w1, g2 + w2, g3 + w3, g4 + w4, g5 + w5
            rf, rm = r0 * r0 + r1 * r1 + r2 * r2, r3 * r3 + r4 * r4 + r5 * r5
            wf, wm = w0 * w0 + w1 * w1 + w2 * w2, w3 * w3 + w4 * w4 + w5 * w5
            if math.sqrt(rf + rm) <= RESIDUAL_RTOL * (math.sqrt(wf + wm) + self.top * X) and (
                self.gate.residual_tolerance(rf, rm, wf, wm, X * X) is not None
            ):
                return self._solution(layout, x, w, Y[6 + 3 * m :], None, start)
            # undecided here (a residual test failed): the general test below
        return self._solve(layout, start)

    def _solution(
        self,
        layout: Layout,
        x: np.ndarray,
        r: np.ndarray,
        forces: np.ndarray,
        adm: Admissibility | None,
        start: float,
    ) -> Solution:
        """The Solution of an accepted closed-form point ``x`` (``r = G x_ref + w``)."""
        sol, sd = _from_template(
            self.template, self.names, forces.reshape(self.n, 3), self.reference_point, x, layout
        )
        sd["info"] = {"solves": 0} if adm is None else {"solves": 0, "admissibility": adm}
        sd["_fill"] = functools.partial(_fill_closed, layout, x, r, self.least.Y, adm is None)
        sd["solve_time_s"] = time.perf_counter() - start
        return sol

    def _solve(self, layout: Layout, start: float, x0: np.ndarray | None = None) -> Solution | None:
        """:meth:`solve` without the one-product form.

        ``x0``: the least-norm point as the compiled test computed it (only on the fused
        form, whose ``x_ref`` is zero), tested as it is; by default ``-K w``.
        """
        w = layout.w
        r = w if self.g_ref is None else self.g_ref + w
        d = -(self.K @ r) if x0 is None else x0
        x = d if self.x_ref is None else self.x_ref + d
        dd = float(d @ d)
        if self.stacked is not None:
            Y = self.stacked @ x
            cuts = self.cuts
            res = Y[:6] + w
            products = [Y[cuts[i] : cuts[i + 1]] for i in range(len(cuts) - 1)]
            forces = Y[cuts[-1] :]
        else:
            res = self.Gd @ x + w
            products = None
            forces = self.force @ x
        r0, r1, r2, r3, r4, r5 = res.tolist()
        w0, w1, w2, w3, w4, w5 = r.tolist()
        rf, rm = r0 * r0 + r1 * r1 + r2 * r2, r3 * r3 + r4 * r4 + r5 * r5
        wf, wm = w0 * w0 + w1 * w1 + w2 * w2, w3 * w3 + w4 * w4 + w5 * w5
        # the least-norm point balances the load (rank-revealing factors, residual check)
        if not math.sqrt(rf + rm) <= RESIDUAL_RTOL * (
            math.sqrt(wf + wm) + self.top * math.sqrt(dd)
        ):
            return None
        if products is not None and self.lean is not None:
            if not self.lean.inside_products(products, math.sqrt(dd)):
                return None
        elif not self.check.inside_one(d, dd):
            return None
        adm = None
        # (r is w when x_ref is zero: the gate's load scale reads the same numbers)
        passed = self.g_ref is None and self.gate.passes_norms(x, rf, rm, wf, wm, dd)
        if not passed and not self.gate.passes(x, w, res):
            adm = admissibility(layout, x)
            if not adm.passed:
                return None
        return self._solution(layout, x, r, forces, adm, start)


@dataclass
class _Fused:
    """:class:`ClosedFormKernel`'s one-product test (docs/design.md §30.3).

    ``x = Kn w``; ``Y = S x`` stacks ``G x``, then for each of the program's ``k`` cones
    and the gate's atoms (``m`` in all) its first and second tail component and its head
    (``s_0``, ``mu fn``), then the forces.  ``scale``: ``1 + 4 eps`` on the program's
    tails, 1 on the gate's (numpy's hypot, as the gate's own); ``factors``: the program's
    and the gate's on the route of Python floats (``small``: ``m <= SMALL_CONES``),
    ``1 + 4 eps`` and ``1 + 16 eps``; every
    head must exceed its scaled tail norm by the program's threshold ``E + C ||x||``
    (:class:`~.fastpath._LeanTest`), the gate's heads too (the gate asks for 0: a point
    this refuses goes to the general test).  ``k``: the program's cones (the first ``k`` of
    the ``m``); ``clear``: a program cone whose slack falls short of the threshold by more
    than ``clear ||x||`` is refused here, as the general test would refuse it.
    """

    Kn: np.ndarray
    S: np.ndarray
    m: int
    k: int
    scale: np.ndarray
    factors: tuple[float, float]
    small: bool
    E: float
    C: float
    clear: float


class SolvedKernel:
    """The solver route's Solution of one layout, its load-independent work done once.

    For a single program whose variables are ``x`` itself (no shift, no robot) and an
    objective of :data:`FAST_OBJECTIVES`: a full-accuracy optimum that the gate's
    sufficient test (:class:`~forcedist.verify.QuickGate`) passes is ``optimal`` exactly as
    :func:`gated_solution` makes it, its Solution filled from a template (forces and status
    at once, the rest on first access, as :func:`solution_of`).  Anything else
    (:meth:`solution` returns ``None``) takes :func:`gated_solution` and its recovery
    (docs/design.md §30).
    """

    def __init__(self, layout: Layout, objective: str) -> None:
        self.gate = quick_gate(layout)
        self.force = _force_product(layout)
        self.n, self.nx = layout.n, layout.nx
        self.names = [c.name for c in layout.contacts]
        self.reference_point = np.array(layout.reference_point, dtype=float)
        self.template = solution_template(layout, objective, "")

    def solution(
        self, layout: Layout, raw: RawResult, program: ConicProgram, backend: Backend
    ) -> Solution | None:
        """The verified Solution of ``backend``'s answer ``raw`` on ``layout``, or ``None``."""
        if raw.status != "optimal" or raw.x is None:
            return None
        x = np.array(raw.x[: self.nx], dtype=float)  # a copy: the backend may reuse its own
        if not self.gate.passes(x, layout.w):
            return None
        sol, sd = _from_template(
            self.template,
            self.names,
            (self.force @ x).reshape(self.n, 3),
            self.reference_point,
            x,
            layout,
        )
        sd["solver"] = str(getattr(backend, "label", backend.name))
        sd["message"] = raw.message
        sd["solve_time_s"] = raw.solve_time_s
        info: dict[str, Any] = {"solves": 1}
        if backend.last_settings is not None:
            info["solver_settings"] = dict(backend.last_settings)
        sd["info"] = info
        sd["equilibrium_duals"] = equilibrium_duals(program, raw)
        sd["_fill"] = functools.partial(_fill, layout, x, False, True, None)
        return sol


def _fill_closed(
    layout: Layout, x: np.ndarray, r: np.ndarray, Y: np.ndarray, gate_amounts: bool, sol: Solution
) -> None:
    """:func:`_fill`, the duals ``Y r`` and the gate's amounts of a closed-form answer."""
    _fill(layout, x, False, gate_amounts, None, sol)
    sol.equilibrium_duals = Y @ r


def tightened(program: ConicProgram, backend: Backend | None = None) -> ConicProgram:
    """``program`` with a 100 times tighter solver tolerance (the gate's re-solve).

    The tolerance is 1e-2 times the gap tolerance ``backend`` used for it (user settings included;
    else the program's own, else 1e-10), at least 1e-14 (docs/design.md §Solver settings).
    """
    used = backend.tolerance(program) if backend is not None else None
    tol = max(1e-2 * (used or program.tolerance or 1e-10), 1e-14)
    return dataclasses.replace(program, tolerance=tol)


@dataclass
class EquilibriumDuals:
    """The equilibrium duals of a single program's first solve and the gate's tighter re-solve.

    See :func:`equilibrium_duals`; shape ``(6,)`` each or ``None``.
    """

    first: np.ndarray | None
    retry: np.ndarray | None = None


def equilibrium_duals(program: ConicProgram, raw: RawResult) -> np.ndarray | None:
    """``y = d(objective)/d(w)``: the multipliers of the rows ``G x = -w``.

    The rows carry the tag ``"equilibrium"``; ``y`` has shape ``(6,)``, in the program's own units.

    The backend maps its duals back through the equilibration (``z = E z̃ / (c β)``,
    :mod:`forcedist.scaling`), so ``z`` satisfies ``P x + q + Aᵀz = 0`` of ``program``;
    the optimal value ``p*(b)`` has ``dp*/db = -z``, and ``b = -w`` on these rows.
    ``None`` without duals or without the tag.
    """
    rows = program.rows.get("equilibrium")
    if raw.z is None or rows is None or raw.claimed != "optimal":
        return None
    y = np.asarray(raw.z, dtype=float)[rows].copy()
    return y if all(map(math.isfinite, y.tolist())) else None


def gated_solution(
    layout: Layout,
    backend: Backend,
    outcome: Outcome,
    objective: str,
    resolve: Callable[[], Outcome] | None = None,
    duals: EquilibriumDuals | None = None,
) -> Solution:
    """Turn an objective's outcome into a :class:`Solution` through the verification gate.

    ``resolve`` (single-program objectives) solves the program again with tighter
    tolerances, the gate's second recovery step (docs/design.md §Verification gate).
    ``duals``: the equilibrium duals of those solves; those of the solve whose
    distribution the gate accepted become ``equilibrium_duals`` (an ``optimal`` answer
    only).  ``info["solver_settings"]`` is what the backend's last solve used.
    """
    v = settle(layout, backend, outcome, resolve, unique=objective in UNIQUE)
    return solution_of(layout, backend, outcome, v, duals, objective)


UNIQUE = frozenset({"min_norm", "track"})
"""Objectives whose optimal forces are unique: an answer the active-set polish did not reach
is re-solved with tighter tolerances before it is reported (docs/design.md §14)."""


def solution_of(
    layout: Layout,
    backend: Backend,
    outcome: Outcome,
    v: Verdict,
    duals: EquilibriumDuals | None,
    objective: str,
    label: str | None = None,
) -> Solution:
    """The :class:`Solution` of an outcome and the gate's verdict on it.

    Forces and status at once; margins, utilisation, moments, residual and the contact
    extras on first access (:meth:`Solution.defer`), from copies of ``x`` and the load.
    ``label``: the route, instead of the backend's (the closed form's
    :data:`~.fastpath.SOLVER_LABEL`, which also omits the backend's settings).
    """
    n = layout.n
    nan = np.full(n, np.nan)
    sol = Solution(
        kind="distribution",
        status=status_of(v.status),
        objective=objective,
        contacts=[c.name for c in layout.contacts],
        forces=np.full((n, 3), np.nan),
        moments=np.full((n, 3), np.nan),
        margins=nan,
        utilization=nan.copy(),
        reference_point=layout.reference_point.copy(),
        solver=label or str(getattr(backend, "label", backend.name)),
        solve_time_s=outcome.solve_time_s + v.solve_time_s,
        certificate=v.certificate if v.status == "infeasible" else None,
        attained_with=v.attained_with,
        violation=v.violation,
        cone=layout.cone.describe(),
        message=v.message,
        layout=layout,
        cone_mu=v.cone_mu,
        info={"solves": outcome.solves + v.solves},
    )
    for key in ("margin_level", "mu_required"):
        if key in outcome.values:
            setattr(sol, key, outcome.values[key])
    for key, value in outcome.values.items():
        if key not in ("margin_level", "mu_required", "extra"):
            sol.info[key] = value
    sol.extra.update(outcome.values.get("extra", {}))  # objective results for the JSON
    if v.status == "optimal" and v.x is not None:
        x = np.array(v.x[: layout.nx], dtype=float)  # a copy: the caller may reuse its own
        forces = (_force_product(layout) @ x).reshape(n, 3)
        sol.forces = forces
        sol.x = x
        if v.violation_checked is not None:  # (else computed on first access: _fill)
            sol.info["admissibility"] = v.violation_checked
    elif v.x is not None:
        sol.candidate_x = v.x  # the best distribution that failed the gate
    if label is None and backend.last_settings is not None:
        sol.info["solver_settings"] = dict(backend.last_settings)
    if duals is not None and v.status == "optimal":
        sol.equilibrium_duals = duals.retry if v.from_retry else duals.first
    if v.status == "optimal" and sol.x is not None:  # (after the info: reading it fills)
        sol.defer(
            functools.partial(
                _fill,
                layout,
                sol.x,
                objective == "max_force_margin",
                v.violation_checked is None,
                v.check_mu,
            )
        )
    robot = layout.problem.robot
    if robot is not None:
        robot.annotate(sol, layout)  # joint_names and torques (docs/design.md §7)
    return sol


def _force_product(layout: Layout) -> Any:
    """``Layout.force_matrix``, dense for a small layout (kept on it, shared by its copies)."""
    kept = layout.__dict__.get("_force_product")
    if kept is None:
        M = layout.force_matrix
        kept = M.toarray() if M.shape[0] * M.shape[1] <= 40_000 else M
        layout.__dict__["_force_product"] = kept
    return kept


def _fill(
    layout: Layout,
    x: np.ndarray,
    with_force_margin: bool,
    gate_amounts: bool,
    cone_mu: np.ndarray | None,
    sol: Solution,
) -> None:
    """The deferred fields of an optimal distribution Solution (:func:`solution_of`).

    ``with_force_margin``: the objective was max_force_margin, whose optimal value [N]
    goes under ``extra["force_margin"]`` (docs/design.md §31).  ``gate_amounts``: the
    gate passed on its sufficient test, and its amounts go under ``info["admissibility"]``
    now (against the cones ``cone_mu``).
    """
    if gate_amounts:
        sol.info["admissibility"] = admissibility(layout, x, cone_mu)
    n = layout.n
    moments = (layout.moment_matrix @ x).reshape(n, 3)
    metrics = contact_metrics(layout.contacts, sol.forces, moments)
    sol.moments = moments
    sol.margins, sol.utilization = metrics.margins, metrics.utilization
    sol.residual = layout.residual(x)
    sol.metrics = metrics
    sol.extra.update(_contact_extras(layout, sol.forces, moments))
    if with_force_margin:
        sol.extra["force_margin"] = force_margin(layout, x)


@dataclass
class Verdict:
    """What the verification gate decided about an objective's outcome.

    Attributes
    ----------
    status
        The final status (one of :data:`~forcedist.solution.STATUSES`).
    x
        The verified distribution (``optimal``), or the best one that failed (``inaccurate``).
    certificate
        A verified certificate (``infeasible``).
    violation
        The gate's amounts of ``x`` when it failed (``inaccurate``).
    violation_checked
        The gate's amounts of an ``optimal`` ``x``.
    cone_mu
        Per-contact friction coefficients of the cones the status refers to (``None``: the
        contacts' own); certificates are sought in these.
    check_mu
        Per-contact friction coefficients the distribution was checked against: ``cone_mu``,
        narrowed to the outcome's ``claim_mu`` where it has one (``None``: the contacts' own).
    from_retry
        The distribution comes from the gate's tighter re-solve (its duals are that
        solve's).
    """

    status: str
    message: str = ""
    x: np.ndarray | None = None
    certificate: Certificate | None = None
    violation: Admissibility | None = None
    violation_checked: Admissibility | None = None
    attained_with: str | None = None
    cone_mu: np.ndarray | None = None
    check_mu: np.ndarray | None = None
    solves: int = 0
    solve_time_s: float = 0.0
    from_retry: bool = False


def _cone_mu(layout: Layout, outcome: Outcome) -> np.ndarray | None:
    """The cones an outcome's distribution refers to.

    ``outcome.mu``, or ``mu_required`` at every contact (min_friction), or ``None`` (the contacts'
    own).
    """
    if outcome.mu is not None:
        return np.asarray(outcome.mu, dtype=float)
    mu = outcome.values.get("mu_required")
    if mu is not None and np.isfinite(mu):
        return np.full(layout.n, float(mu))
    return None


def _check_mu(
    layout: Layout, cone_mu: np.ndarray | None, claim_mu: np.ndarray | None
) -> np.ndarray | None:
    """The cones the gate checks: those of ``cone_mu`` narrowed to ``claim_mu``."""
    if claim_mu is None:
        return cone_mu
    own = np.array([c.mu for c in layout.contacts], dtype=float) if cone_mu is None else cone_mu
    return np.minimum(own, np.asarray(claim_mu, dtype=float))


def _claim_twist(layout: Layout, check_mu: np.ndarray | None) -> np.ndarray | None:
    """Torsion scales ``mu / mu_s`` of a claim's soft-finger cones (docs/design.md §26).

    The cone of ``mu_s < mu`` has torsion radius ``gamma mu_s / mu``; 1 elsewhere (and
    for unlimited or zero ``mu``); ``None`` without soft fingers.
    """
    if check_mu is None or not any(a.torsion is not None for a in layout.atoms):
        return None
    own = np.array([c.mu for c in layout.contacts], dtype=float)
    out = np.ones(layout.n)
    narrow = np.isfinite(own) & (own > 0.0) & (check_mu < own)
    with np.errstate(divide="ignore"):
        out[narrow] = own[narrow] / check_mu[narrow]
    return out


def _checked(
    layout: Layout,
    x: np.ndarray,
    cone_mu: np.ndarray | None,
    wider: tuple[np.ndarray | None] | None = None,
    twist: np.ndarray | None = None,
) -> tuple[np.ndarray, Admissibility | None, bool]:
    """The gate on ``x``, then on its polish if it fails: ``(x, amounts, polished)``.

    The amounts are ``None`` when the gate's sufficient test
    (:class:`~forcedist.verify.QuickGate`) passes: they are computed on first access of
    the Solution's ``info`` (docs/design.md §30).  ``wider``: ``(mu,)``, the status's
    cones when ``cone_mu`` narrows them to a claim; a polish in the narrow cones alone
    keeps a max_margin optimum's binding atoms on their boundary and may not restore
    equilibrium, so the polish in the wider cones is tried too, and is checked in
    ``cone_mu`` as every answer (docs/design.md §14).  ``twist``: the claim's
    soft-finger torsion scales (:func:`~forcedist.verify.admissibility`'s
    ``torsion_scale``).
    """
    if cone_mu is None and twist is None and quick_gate(layout).passes(x, layout.w):
        return x, None, False
    adm = admissibility(layout, x, cone_mu, twist)
    if adm.passed:
        return x, adm, False
    xp = polish(layout, x, cone_mu)
    adm_p = admissibility(layout, xp, cone_mu, twist)
    if not adm_p.passed and wider is not None:
        xw = polish(layout, x, wider[0])
        adm_w = admissibility(layout, xw, cone_mu, twist)
        if adm_w.passed or adm_w.worst < adm_p.worst:
            xp, adm_p = xw, adm_w
    if adm_p.passed or adm_p.worst < adm.worst:
        return xp, adm_p, True
    return x, adm, False


def settle(
    layout: Layout,
    backend: Backend,
    outcome: Outcome,
    resolve: Callable[[], Outcome] | None = None,
    unique: bool = False,
) -> Verdict:
    """The verification gate and its recovery (docs/design.md §Verification gate).

    A distribution the solver claims optimal (at full or reduced accuracy) is ``optimal``
    only if :func:`~forcedist.verify.admissibility` passes, on the answer itself, on its
    :func:`~forcedist.verify.polish`, or on those of a re-solve with tighter tolerances
    (``resolve``).  Failing all, a verified certificate makes it ``infeasible``, else it is
    ``inaccurate`` with the amounts.  ``infeasible`` needs a certificate that verifies; a
    claim without one is re-solved once (``resolve``) and else ``inaccurate``
    ("undecided").  A reduced-accuracy ``unbounded`` is ``inaccurate`` unless the re-solve
    confirms it.  ``unique`` (min_norm, track): a verified answer that the backend's polish
    did not reach is only as close to the optimum as the solver's gap (at extreme scales
    1e-6 of the value); the tighter re-solve replaces it when that one verifies.
    """
    v = Verdict(
        outcome.status,
        outcome.message,
        cone_mu=_cone_mu(layout, outcome),
        attained_with=outcome.attained_with,
    )
    v.check_mu = _check_mu(layout, v.cone_mu, outcome.claim_mu)
    wider = None if outcome.claim_mu is None else (v.cone_mu,)  # (_checked's second polish)
    twist = _claim_twist(layout, v.check_mu) if outcome.claim_mu is not None else None
    claimed = outcome.claimed if outcome.status == "inaccurate" else outcome.status
    accuracy = (
        f"the solver's reduced-accuracy answer ({outcome.message})"
        if (outcome.status == "inaccurate")
        else ""
    )
    retry: Outcome | None = None

    def again() -> Outcome | None:
        nonlocal retry
        if resolve is not None and retry is None:
            retry = resolve()
            v.solves += retry.solves
            v.solve_time_s += retry.solve_time_s
        return retry

    if claimed == "optimal" and outcome.x is None:
        claimed, v.status = "solver_error", "solver_error"
        v.message = join_parts(outcome.message, "no distribution was returned")
    if claimed == "optimal" and outcome.x is not None:  # (None was made solver_error above)
        x, adm, polished = _checked(layout, outcome.x, v.check_mu, wider, twist)
        exact = not unique or (outcome.message or "").endswith("(polished)")
        if (adm is None or adm.passed) and not exact and outcome.status == "optimal":
            tight = again()
            if tight is not None and tight.claimed == "optimal" and tight.x is not None:
                x2, adm2, _ = _checked(layout, tight.x, v.check_mu, wider, twist)
                if adm2 is None or adm2.passed:
                    v.from_retry = True
                    return _optimal(
                        v, x2, adm2, "verified after a re-solve with tighter tolerances"
                    )
        if adm is None or adm.passed:
            note = "verified after a polish step" if polished else "verified"
            return _optimal(
                v,
                x,
                adm,
                f"{accuracy}, {note}"
                if accuracy
                else join_parts(outcome.message, note if polished else ""),
            )
        tight = again()
        if tight is not None and tight.claimed == "optimal" and tight.x is not None:
            x2, adm2, _ = _checked(layout, tight.x, v.check_mu, wider, twist)
            if adm2 is None or adm2.passed:
                v.from_retry = True
                return _optimal(v, x2, adm2, "verified after a re-solve with tighter tolerances")
            if adm2.worst < adm.worst:
                x, adm = x2, adm2
        cert = find_certificate(layout, backend, v.cone_mu)
        v.solves += 1
        if cert is not None and cert.verified:
            v.message = (
                "the solver's distribution fails verification "
                f"({adm.describe()}); a verified certificate proves infeasibility"
            )
            return _infeasible(layout, backend, v, cert)
        v.status, v.x, v.violation = "inaccurate", x, adm
        v.message = join_parts(
            accuracy,
            "the distribution fails the verification gate "
            f"({adm.describe()}) after a polish step"
            + (" and a re-solve with tighter tolerances" if resolve else ""),
        )
        return v
    if claimed in ("infeasible", "solver_error"):
        cert = find_certificate(layout, backend, outcome.mu)
        v.solves += 1
        if cert is not None and cert.verified:
            return _infeasible(layout, backend, v, cert)
        tight = again()
        if tight is not None and tight.claimed == "optimal" and tight.x is not None:
            x2, adm2, _ = _checked(layout, tight.x, v.check_mu, wider, twist)
            if adm2 is None or adm2.passed:
                v.from_retry = True
                return _optimal(
                    v,
                    x2,
                    adm2,
                    f"the first solve said {claimed} "
                    f"({outcome.message}); a tighter re-solve found a "
                    "verified distribution",
                )
        if claimed == "infeasible":
            v.status = "inaccurate"
            v.message = (
                "undecided: the solver reported infeasible "
                f"({outcome.message}) but no certificate verifies"
            )
        return v
    if claimed == "unbounded" and outcome.status == "inaccurate":
        tight = again()
        if tight is not None and tight.status == "unbounded":
            v.status, v.message = "unbounded", tight.message
        else:
            v.status = "inaccurate"
            v.message = f"undecided: {accuracy} claims unbounded"
        return v
    return v


def _optimal(v: Verdict, x: np.ndarray, adm: Admissibility | None, message: str) -> Verdict:
    v.status, v.x, v.violation_checked, v.message = "optimal", x, adm, message
    return v


def _infeasible(layout: Layout, backend: Backend, v: Verdict, cert: Certificate) -> Verdict:
    """Status ``infeasible`` with the certificate and the closest balanceable wrench."""
    v.status, v.certificate, v.x = "infeasible", cert, None
    near = closest_balanceable(layout, backend, v.cone_mu)
    v.solves += 1
    if near is not None:
        xc, dist = near
        cert.closest_wrench = -(layout.G @ xc[: layout.nx])
        cert.wrench_change = cert.closest_wrench - np.asarray(layout.w, dtype=float)
        cert.distance = dist
        cert.closest_forces = layout.aggregate(xc).forces
    return v


def _contact_extras(layout: Layout, forces: np.ndarray, moments: np.ndarray) -> dict[str, Any]:
    """Soft-finger torsion and surface aggregates (centre of pressure, yaw) for the JSON."""
    out: dict[str, Any] = {}
    torsion = {}
    surfaces = {}
    for i, c in enumerate(layout.contacts):
        n = c.normal
        if c.type == "soft_finger":
            torsion[c.name] = float(moments[i] @ n)
        elif c.type == "surface":
            fn = float(forces[i] @ n)
            M = moments[i]
            cop = c.position + np.cross(n, M) / fn if fn > 1e-12 else np.full(3, np.nan)
            yaw = float(n @ (M - np.cross(cop - c.position, forces[i]))) if fn > 1e-12 else np.nan
            surfaces[c.name] = {"force": forces[i], "cop": cop, "yaw_moment": yaw}
    if torsion:
        out["torsion_moments"] = torsion
    if surfaces:
        out["surfaces"] = surfaces
    return out


# ----- the dual Newton route of a missed closed form (docs/design.md §30.3) -----------

NEWTON_LABEL = "dual Newton (KKT certified)"
"""``Solution.solver`` of a single load's dual Newton answer."""
NEWTON_MESSAGE = (
    "dual Newton: equilibrium, cones, dual cones and complementarity verified (exact optimum)"
)
"""``Solution.message`` of such an answer."""
POLISH_LABEL = "dual Newton polish (KKT certified)"
"""Appended to the backend's label in ``Solution.solver`` of a polished solver answer."""
POLISH_MESSAGE = (
    "interior-point answer polished by dual Newton from its multipliers: equilibrium, cones, "
    "dual cones and complementarity verified (exact optimum)"
)
"""``Solution.message`` of such an answer."""
WARM_RTOL = 0.05
"""The previous answer's multipliers start the method when the load moved by at most this
fraction of its size; otherwise the least-norm point's duals do."""


class NewtonKernel:
    """The dual Newton route of one ``min_norm`` layout, its load-independent work done once.

    Parameters
    ----------
    layout
        The layout (any load); ``newton`` its :class:`~forcedist.dual_newton.DualNewton`,
        ``least`` its :class:`~.fastpath.LeastNorm` (the cold start ``Y w``).
    objective
        The objective's name (``Solution.objective``).
    compiled
        Run the Newton iteration, and the inside step's closed form, compiled
        (:mod:`forcedist.kernels`; numba must be installed; docs/design.md §30.8).

    Attributes
    ----------
    last_lam, last_w
        The multipliers and load of the last certified answer (the warm start).
    """

    def __init__(
        self,
        layout: Layout,
        newton: DualNewton,
        least: LeastNorm | None,
        objective: str,
        compiled: bool = False,
    ) -> None:
        self.newton = newton
        self.compiled = compiled
        self.Y = None if least is None else least.Y
        self.gate = quick_gate(layout)
        self.force = _force_product(layout)
        self.n = layout.n
        self.names = [c.name for c in layout.contacts]
        self.reference_point = np.array(layout.reference_point, dtype=float)
        self.last_lam: np.ndarray | None = None
        self.last_w: np.ndarray | None = None
        self.template = solution_template(layout, objective, NEWTON_LABEL, NEWTON_MESSAGE)
        self._labels: dict[str, str] = {}  # backend label -> the polished Solution's solver
        self._inside_of: tuple[Layout, ConicProgram] | None = None  # (with_inside_step)
        self._inside: ClosedFormKernel | None = None

    @classmethod
    def of(
        cls, layout: Layout, least: LeastNorm | None, objective: str, compiled: bool = False
    ) -> NewtonKernel | None:
        """The kernel of ``layout``, or ``None`` where the method does not apply.

        ``min_norm`` without a robot, and :meth:`~forcedist.dual_newton.DualNewton.of`'s
        conditions (point atoms, exact cones of finite ``mu > 0``, no bounds or limits).
        Without ``least`` the kernel only polishes (:meth:`polish`): it has no cold start.
        ``compiled`` as for the class.
        """
        if objective != "min_norm" or layout.problem.robot is not None:
            return None
        newton = DualNewton.of(layout)
        if newton is None:
            return None
        return cls(layout, newton, least, objective, compiled)

    def with_inside_step(self, layout: Layout, program: ConicProgram) -> NewtonKernel:
        """Give the polish its inside step on ``program`` (``layout``'s ``min_norm``); ``self``.

        Where the solver's multipliers put every atom inside its cone, :meth:`polish_from`
        takes the Newton step there in closed form: the weighted least-norm point, verified
        by :class:`ClosedFormKernel` (docs/design.md §30.7).  For a polish whose load the
        closed form has not already refused (the fast path off).  Its kernel is made on
        first use (:attr:`inside`).
        """
        self._inside_of, self._inside = (layout, program), None
        return self

    @property
    def inside(self) -> ClosedFormKernel | None:
        """The inside step's closed-form kernel (made on first access), or ``None`` without it."""
        if self._inside is None and self._inside_of is not None:
            layout, program = self._inside_of
            least = LeastNorm.of(layout)
            check = ConeCheck(program, program.rows["equilibrium"])
            x_ref = np.zeros(layout.nx)
            self._inside = ClosedFormKernel(layout, least, check, x_ref, "min_norm", self.compiled)
        return self._inside

    def start(self, w: np.ndarray) -> np.ndarray:
        """The starting multipliers for load ``w`` (6,): warm where the load moved little."""
        lam, prev = self.last_lam, self.last_w
        if lam is not None and prev is not None:
            d = (w - prev).tolist()
            ww = w.tolist()
            if math.sqrt(sum(a * a for a in d)) <= WARM_RTOL * math.sqrt(sum(a * a for a in ww)):
                return lam
        if self.Y is None:
            raise SolverError("a polishing NewtonKernel has no cold start (no LeastNorm)")
        return self.Y @ w

    def polish(
        self, layout: Layout, raw: RawResult, program: ConicProgram, backend: Backend
    ) -> Solution | None:
        """The dual Newton polish of an interior-point answer ``raw`` of ``program``.

        Newton starts at the solver's equilibrium multipliers (the optimum's to about the
        solver's tolerance, so one or two steps) and its answer is certified and gated
        exactly as :meth:`solve`'s.  ``None`` when ``raw`` claims no optimum or the answer
        is not certified: the caller takes the active-set polish (docs/design.md §30.3).
        """
        if raw.claimed != "optimal" or raw.x is None:
            return None
        lam0 = equilibrium_duals(program, raw)  # (finite, or None)
        if lam0 is None:
            return None
        return self.polish_from(layout, lam0, raw.solve_time_s, backend)

    def polish_from(
        self, layout: Layout, lam0: np.ndarray, solver_time: float, backend: Backend
    ) -> Solution | None:
        """:meth:`polish` from the solver's equilibrium multipliers ``lam0`` (6,) alone.

        ``solver_time`` [s]: that solve's time; the Solution's ``solver`` and settings are
        ``backend``'s (its last solve's).
        """
        name = str(getattr(backend, "label", backend.name))
        label = self._labels.get(name)
        if label is None:
            label = self._labels[name] = f"{name} + {POLISH_LABEL}"
        used = None if backend.last_settings is None else dict(backend.last_settings)
        if self._inside_of is not None and self.newton.projects_inside(lam0):
            inside = self.inside
            sol = None if inside is None else inside.solve(layout)  # (the step, in closed form)
            if sol is not None:
                return _inside_polished(sol, label, solver_time, used)
        return self.solve(layout, lam0, label, solver_time, used)

    def solve(
        self,
        layout: Layout,
        lam0: np.ndarray | None = None,
        label: str | None = None,
        solver_time: float = 0.0,
        settings: dict[str, Any] | None = None,
    ) -> Solution | None:
        """The certified and gated Solution of ``layout`` (its load ``w``), or ``None``.

        ``lam0``: the starting multipliers (default :meth:`start`); ``label``: the
        Solution's ``solver`` (default :data:`NEWTON_LABEL`); ``solver_time`` [s]: the time
        of the solve that gave ``lam0``, added to ``solve_time_s``; ``settings``: that
        solver's settings (``info["solver_settings"]``, as :class:`SolvedKernel`'s).
        """
        start = time.perf_counter()
        w = layout.w
        res = self.newton.solve_one(w, self.start(w) if lam0 is None else lam0, self.compiled)
        if res is None:
            return None
        x = res.x
        adm = None
        if not self.gate.passes(x, w, res.residual, res.x_list):
            adm = admissibility(layout, x)
            if not adm.passed:
                return None
        self.last_lam, self.last_w = res.lam, w
        sol, sd = _from_template(
            self.template,
            self.names,
            (self.force @ x).reshape(self.n, 3),
            self.reference_point,
            x,
            layout,
        )
        sd["equilibrium_duals"] = res.lam.copy()
        info: dict[str, Any] = {
            "solves": 0 if label is None else 1,
            "newton_iterations": res.iterations,
            "complementarity": res.gap,
        }
        if adm is not None:
            info["admissibility"] = adm
        if settings is not None:
            info["solver_settings"] = settings
        sd["info"] = info
        if label is not None:
            sd["solver"] = label
            sd["message"] = POLISH_MESSAGE
        sd["_fill"] = functools.partial(_fill, layout, x, False, adm is None, None)
        sd["solve_time_s"] = time.perf_counter() - start + solver_time
        return sol


def _inside_polished(
    sol: Solution, label: str, solver_time: float, settings: dict[str, Any] | None
) -> Solution:
    """A closed-form Solution relabelled as the polish's inside step (docs/design.md §30.7).

    Its point lies inside every cone, so every cone multiplier ``z_k`` is zero and the
    complementarity is zero by construction; the equilibrium duals are ``Y w`` (filled on
    first access, as the closed form's).
    """
    d = sol.__dict__
    info = d["info"]
    info["solves"] = 1
    info["newton_iterations"] = 1
    info["complementarity"] = 0.0
    if settings is not None:
        info["solver_settings"] = settings
    d["solver"] = label
    d["message"] = POLISH_MESSAGE
    d["solve_time_s"] = float(d["solve_time_s"]) + solver_time
    return sol


def after_refusal(sol: Solution, refused: bool, elapsed: float) -> Solution:
    """``sol`` with the loose start whose answer was not taken counted in.

    That start's answer was not taken when the dual Newton polish did not certify from it
    or when the solver claimed no optimum there (an infeasible load: no polish is tried).
    ``info["solves"]`` gains that solve and ``info["polish_refused"]`` is set; its time
    ``elapsed`` [s] is added to ``solve_time_s``.  (``sol.__dict__``, not ``sol.info``:
    reading the attribute would compute the deferred parts now, docs/design.md §30.)
    """
    if not refused:
        return sol
    d = sol.__dict__
    info = d["info"]
    info["solves"] = int(info.get("solves", 0)) + 1
    info["polish_refused"] = True
    d["solve_time_s"] = float(d.get("solve_time_s") or 0.0) + elapsed
    return sol
