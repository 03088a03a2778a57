"""Re-solving one contact layout many times (planners, docs/design.md §11)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .. import _validate as v
from .._optional import available
from ..backends import PersistentSolver, RawResult, get_backend
from ..conic import ConicProgram
from ..errors import InputError, MissingExtraError, SolverError
from ..kernels import enabled as kernels_enabled
from ..layout import Layout
from ..solution import Solution
from .fastpath import SOLVER_LABEL, ConeCheck, LeastNorm
from .kkt_cache import KKTCache
from .moves import _moved
from .objective import Objective, Outcome, outcome_from
from .objectives import get_objective
from .problem import DistributionProblem
from .solver import (
    FAST_OBJECTIVES,
    POLISHES,
    START_GAP,
    ClosedFormKernel,
    EquilibriumDuals,
    NewtonKernel,
    SolvedKernel,
    after_refusal,
    closed_form,
    equilibrium_duals,
    gated_solution,
    solution_of,
    tightened,
)

_F64 = np.dtype(np.float64)


class Distributor:
    """Keeps a problem's structure for a fixed contact layout and re-solves it fast.

    Single-program objectives keep one persistent solver (Clarabel updates its data in
    place when the sparsity is unchanged); sequential ones (``min_friction``,
    ``max_margin``) re-run on the updated layout, reusing the state of
    :meth:`~.objective.Objective.prepare` when they keep one (``max_margin``: its
    assembled opening program, persistent solvers and warm start).

    A Distributor changes its kept solver's data and settings in place on every solve, so
    it is not thread-safe: use one per thread (or :func:`forcedist.solve_many`).

    Parameters
    ----------
    problem
        The template problem (contacts in a fixed order).
    objective, cone, solver, **options
        As for :func:`forcedist.solve`.
    solver_options
        Settings passed to the backend's solver on every solve, e.g.
        ``{"max_iter": 50}`` for Clarabel (docs/design.md §Solver settings).
    fast_path
        ``min_norm`` and ``track`` first try the exact closed form (docs/design.md §30)
        unless a solver or solver settings are named; ``False`` always runs the solver.
    polish
        How a ``min_norm`` solver answer is refined to the exact optimum: ``"dual-newton"``
        (default; Newton on the six equilibrium multipliers from the solver's own, KKT
        certified, where :class:`~forcedist.dual_newton.DualNewton` applies; the active-set
        polish otherwise) or ``"active-set"`` (always the backend's active-set polish, the
        route independent of dual Newton; docs/design.md §30.3).
    compiled
        Run the closed form's test and the dual Newton iteration compiled
        (:mod:`forcedist.kernels`, docs/design.md §30.8): the same tests, the same gate.
        ``None`` (default): where numba imports (the ``[fast]`` extra) and
        ``FORCEDIST_COMPILED`` is not ``0``, ``false``, ``no`` or ``off``; ``True`` without
        numba raises
        :class:`~forcedist.errors.MissingExtraError`.

    Attributes
    ----------
    layout
        The current :class:`~forcedist.layout.Layout` (load included).
    program
        The kept :class:`~forcedist.conic.ConicProgram` of a single-program objective
        (its ``b`` the last load's), else ``None``.
    least_norm
        The closed form's factorisation :class:`~.fastpath.LeastNorm` of ``G`` and the
        weights (``K``, ``Y = 2 (G W⁻¹ Gᵀ)⁺``, the SVD), or ``None`` without the fast path.
    cone_check
        The rounding-safe membership test :class:`~.fastpath.ConeCheck` of the program's
        rows, or ``None``.
    last_route
        ``"closed-form"``, ``"dual-newton"`` or ``"solver"``: which route the last
        :meth:`solve` took (the dual Newton route: a ``min_norm`` miss on point atoms with
        exact cones, KKT certified, docs/design.md §30.3; never with ``fast_path=False``).
    kkt_cache
        Active-set KKT factorisations of :meth:`sensitivity` (cleared when contacts move).
    """

    def __init__(
        self,
        problem: DistributionProblem,
        objective: str | None = None,
        cone: str | None = None,
        solver: str | None = None,
        solver_options: Mapping[str, Any] | None = None,
        fast_path: bool = True,
        polish: str = "dual-newton",
        compiled: bool | None = None,
        **options: Any,
    ) -> None:
        if not isinstance(problem, DistributionProblem):
            raise InputError("problem", "must be a DistributionProblem", problem)
        for name, value in (("solver", solver), ("objective", objective)):
            if value is not None and not isinstance(value, str):
                raise InputError(name, "must be a name (a string)", value)
        self.problem = problem.with_objective(objective, **options).with_cone(cone)
        self.backend = get_backend(solver, solver_options)
        self.objective = get_objective(self.problem.objective.name)
        self.options = self.objective.parse_options(self.problem.objective.options)
        self.layout = Layout(self.problem)
        self._persistent: PersistentSolver | None = None
        self._duals: EquilibriumDuals | None = None
        self._state = None  # per-layout state of a sequential objective (prepare)
        if not self.objective.single_program():
            self._state = self.objective.prepare(self.layout, self.backend, self.options)
        if not isinstance(fast_path, bool):
            raise InputError("fast_path", "must be true or false", fast_path)
        if polish not in POLISHES:
            raise InputError("polish", "unknown polish", polish, POLISHES)
        self.polish = polish
        if compiled is not None and not isinstance(compiled, bool):
            raise InputError("compiled", "must be true, false or None", compiled)
        if compiled and not available("numba"):
            raise MissingExtraError("numba", "fast", "the compiled kernels (compiled=True)")
        self.compiled = kernels_enabled() if compiled is None else compiled
        # the polished route's solver stops at START_GAP (default settings only, §30.7)
        self._start = START_GAP if solver is None and not solver_options else None
        self.fast_path = (
            fast_path
            and solver is None
            and not solver_options
            and self.problem.objective.name in FAST_OBJECTIVES
        )
        self.least_norm: LeastNorm | None = None
        self._kernel: ClosedFormKernel | None = None
        self._solved: SolvedKernel | None = None
        self._newton: NewtonKernel | None = None
        self._polisher: NewtonKernel | None = None
        self.cone_check: ConeCheck | None = None
        self.last_route = ""
        self._newton_missed = False  # the dual Newton route failed on this call's load
        self._kept_rhs = False  # (set by _prepare_newton)
        self.kkt_cache = KKTCache()
        self._x_ref = np.zeros(self.layout.nx)
        self._program: ConicProgram | None = None
        if self.objective.single_program():
            self._program = self.objective.build(self.layout, self.options)
            self._persistent = self.backend.persistent(self._program)
            self._prepare_fast()
            self._prepare_solved()
            self._prepare_newton()

    @property
    def program(self) -> ConicProgram | None:
        """The kept program of a single-program objective (see the class attributes)."""
        return self._program

    def _prepare_fast(self) -> None:
        """The closed form's factors and cone test for the current layout and program."""
        if not self.fast_path or self._program is None:
            return
        self._x_ref = self.objective.recover(np.zeros(self.layout.nx), self.layout, self.options)
        self.least_norm = LeastNorm.of(self.layout)
        self.cone_check = ConeCheck(self._program, self._program.rows["equilibrium"])
        if self.problem.robot is None:  # (a robot stance adds torques: solution_of)
            self._kernel = ClosedFormKernel(
                self.layout,
                self.least_norm,
                self.cone_check,
                self._x_ref,
                self.problem.objective.name,
                self.compiled,
            )

    def _prepare_solved(self) -> None:
        """The solver route's Solution template (:class:`~.solver.SolvedKernel`), if it applies."""
        name = self.problem.objective.name
        plain = type(self.objective).recover is Objective.recover
        self._solved = None
        if plain and self.problem.robot is None and name in FAST_OBJECTIVES:
            self._solved = SolvedKernel(self.layout, name)

    def _prepare_newton(self) -> None:
        """The dual Newton route of a missed closed form (:class:`~.solver.NewtonKernel`)."""
        self._newton = None
        name = self.problem.objective.name
        if self._kernel is not None:  # (the fast path is on, min_norm or track, no robot)
            self._newton = NewtonKernel.of(self.layout, self.least_norm, name, self.compiled)
        # the solver route's polish (docs/design.md §30.3): fast path on or off
        plain = type(self.objective).recover is Objective.recover
        self._polisher = self._newton if self.polish == "dual-newton" else None
        if (
            self._polisher is None
            and self.polish == "dual-newton"
            and plain
            and self._program is not None
        ):
            polisher = NewtonKernel.of(self.layout, None, name, self.compiled)
            # no closed form tried first (the fast path off), and the solver's start loose
            # (default settings: a named solver or settings ask for that solver's answer,
            # which Newton then polishes from its own multipliers): the inside step
            if polisher is not None and self._start is not None:
                polisher.with_inside_step(self.layout, self._program)
            self._polisher = polisher
        if self._persistent is not None:
            self._persistent.loosen(self._start if self._polisher is not None else None)
        # a new load alone changes only the equilibrium rows of the kept program's b (a
        # plain objective; not a robot stance's closed form, which :meth:`solve` tries first)
        self._kept_rhs = (
            self._persistent is not None
            and self._program is not None
            and plain
            and not (self._kernel is None and self.least_norm is not None)
        )

    def _load(self, wrench: Any) -> np.ndarray:
        """The new load (a copy: a lazily filled Solution keeps it), validated."""
        if wrench is None:
            return self.layout.w
        if type(wrench) is np.ndarray and wrench.dtype is _F64 and wrench.shape == (6,):
            w = wrench.copy()  # the common case: a float array, checked on six floats
            # (a sum of magnitudes: NaN and inf fail it, and so do zero loads and loads
            # near either limit, which the full check below then judges)
            # (six entries summing to 6 MIN_MAGNITUDE or more: the largest is at least it)
            if 6.0 * v.MIN_MAGNITUDE <= sum(map(abs, w.tolist())) <= v.MAX_MAGNITUDE:
                return w
        return v.load("wrench", np.array(v.vector("wrench", wrench, 6), dtype=float))

    def _lean(self) -> Solution | None:
        """The closed form, then the dual Newton route, on :attr:`layout` (``None``: neither).

        Each answer is verified by its kernel (docs/design.md §30); :attr:`last_route` names it.
        """
        if self._kernel is None:
            return None
        sol = self._kernel.solve(self.layout)
        if sol is not None:
            self.last_route = "closed-form"
            return sol
        if self._newton is not None:
            sol = self._newton.solve(self.layout)
            if sol is not None:
                self.last_route = "dual-newton"
                return sol
            self._newton_missed = True  # (the solver's answer gets the active-set polish)
        return None

    def solve(
        self,
        wrench: np.ndarray | None = None,
        positions: np.ndarray | None = None,
        normals: np.ndarray | None = None,
    ) -> Solution:
        """Solve again with a new load and/or moved contacts.

        Parameters
        ----------
        wrench
            Total applied wrench ``w`` about the reference point [N, N·m], shape ``(6,)``;
            ``None`` keeps the last one.
        positions
            New contact positions [m], shape ``(n, 3)`` (a surface moves rigidly with its
            centroid); ``None`` keeps them.
        normals
            New contact normals, shape ``(n, 3)`` (a surface turns about its centroid).
        """
        w = self._load(wrench)
        self._newton_missed = False
        moved = positions is not None or normals is not None
        if not moved:
            self.layout = self.layout.with_wrench(w)
            if self._kernel is not None:
                # the closed form needs only the load: try it before touching the program
                sol = self._lean()
                if sol is not None:
                    return sol
            if self._kept_rhs:  # only the equilibrium rows of b change
                return self._kept_load(w)
        n = self.layout.n
        if moved:
            P = None if positions is None else v.matrix("positions", positions, n, 3)
            N = None if normals is None else v.matrix("normals", normals, n, 3)
            contacts = tuple(
                _moved(c, None if P is None else P[i], None if N is None else N[i])
                for i, c in enumerate(self.problem.contacts)
            )
            try:
                self.problem = self.problem.replace(contacts=contacts)
            except InputError as err:
                raise InputError(err.field, err.message, err.value) from None
        if moved:
            self.layout = Layout(self.problem, wrench=w)
            self.kkt_cache.clear()
        if self._state is not None and moved:
            self._state = self.objective.prepare(self.layout, self.backend, self.options)
        name = self.problem.objective.name
        if self._persistent is not None and self._program is not None:
            if (
                not moved
                and self._kernel is None
                and self.least_norm is not None
                and self.cone_check is not None
            ):
                fast = closed_form(self.layout, self.least_norm, self.cone_check, self._x_ref)
                if fast is not None:
                    self.last_route = "closed-form"
                    return solution_of(self.layout, self.backend, *fast, name, label=SOLVER_LABEL)
            plain = type(self.objective).recover is Objective.recover
            stale = False
            if moved or not plain:
                prog = self.objective.build(self.layout, self.options)
                self._persistent.update(A=prog.A, b=prog.b, q=prog.q)
                self._program = prog
                if moved:
                    self._prepare_fast()
                    self._prepare_solved()
                    self._prepare_newton()
            else:
                b = self._program.b.copy()  # a new array: the solver keeps the old one
                b[self._program.rows["equilibrium"]] = -w
                self._program.b = b
                stale = True
            if moved and self._kernel is not None:
                sol = self._lean()
                if sol is not None:
                    return sol
            elif moved and self.least_norm is not None and self.cone_check is not None:
                fast = closed_form(self.layout, self.least_norm, self.cone_check, self._x_ref)
                if fast is not None:
                    self.last_route = "closed-form"
                    return solution_of(self.layout, self.backend, *fast, name, label=SOLVER_LABEL)
            self.last_route = "solver"
            if stale:  # the new load reaches the solver only when it runs
                self._persistent.update_values(b=self._program.b)
            return self._solver_answer()
        self.last_route = "solver"
        if self._state is not None:
            # an objective that prepares state accepts it in run (Objective.prepare)
            run_with_state: Callable[..., Outcome] = self.objective.run
            outcome = run_with_state(self.layout, self.backend, self.options, state=self._state)
        else:
            outcome = self.objective.run(self.layout, self.backend, self.options)
        return gated_solution(self.layout, self.backend, outcome, name)

    def _kept_load(self, w: np.ndarray) -> Solution:
        """:meth:`solve` of a new load ``w`` alone on the kept program (``_kept_rhs``)."""
        program, persistent = self._program, self._persistent
        if program is None or persistent is None:
            raise SolverError("no persistent program to solve")
        b = program.b.copy()  # a new array: the solver keeps the old one
        b[program.rows["equilibrium"]] = -w
        program.b = b
        self.last_route = "solver"
        persistent.update_values(b=b)
        return self._solver_answer()

    def _solver_answer(self) -> Solution:
        """The kept solver's verified answer for :attr:`layout` (its program up to date).

        Polished by dual Newton from the solver's multipliers where it applies (not after
        the dual Newton route itself failed on this load): the active-set polish, on a
        second solve, only when that answer is not certified.
        """
        persistent, program = self._persistent, self._program
        if persistent is None or program is None:
            raise SolverError("no persistent program to solve")
        polisher = None if self._newton_missed else self._polisher
        refused = 0.0  # [s] the solve whose answer the polish did not certify
        if polisher is not None:  # (the solver's multipliers are all it needs)
            lam0, elapsed = persistent.multipliers(program.rows["equilibrium"])
            if lam0 is not None:
                sol = polisher.polish_from(self.layout, lam0, elapsed, self.backend)
                if sol is not None:
                    return sol
            refused = elapsed
        raw = self._full_solve()
        if self._solved is not None:  # a verified optimum from a template
            sol = self._solved.solution(self.layout, raw, program, self.backend)
            if sol is not None:
                return after_refusal(sol, polisher is not None, refused)
        outcome = outcome_from(raw, self.layout, recover=self._recover)
        self._duals = EquilibriumDuals(equilibrium_duals(program, raw))
        sol = gated_solution(
            self.layout,
            self.backend,
            outcome,
            self.problem.objective.name,
            self._resolve,
            self._duals,
        )
        return after_refusal(sol, polisher is not None, refused)

    def _full_solve(self) -> RawResult:
        """The kept solver's answer at its usual tolerances, with the active-set polish.

        (The polished route's solver otherwise stops at :data:`~.solver.START_GAP`.)
        """
        persistent = self._persistent
        if persistent is None:
            raise SolverError("no persistent program to solve")
        loose = self._start is not None and self._polisher is not None
        if loose:
            persistent.loosen(None)
        try:
            return persistent.solve()
        finally:
            if loose:
                persistent.loosen(self._start)

    def _recover(self, x: np.ndarray) -> np.ndarray:
        return self.objective.recover(x, self.layout, self.options)

    def _resolve(self) -> Outcome:
        """The gate's re-solve: the kept program afresh, with tighter tolerances."""
        if self._persistent is None:  # handed to the gate only with a persistent solver
            raise SolverError("no persistent program to re-solve")
        raw = self.backend.solve(tightened(self._persistent.program, self.backend))
        if self._duals is not None and self._program is not None:
            self._duals.retry = equilibrium_duals(self._program, raw)
        return outcome_from(raw, self.layout, recover=self._recover)

    def sensitivity(self, solution: Solution | None = None, inputs: Any = ("wrench",)) -> Any:
        """Derivatives at the last (or a given) optimum of this layout (docs/design.md §36).

        The wrench Jacobian comes from what the Distributor keeps: for a closed-form answer
        ``-W⁻¹Gᵀ(G W⁻¹ Gᵀ)⁺`` from :attr:`least_norm` (no factorisation); for a solver
        answer the active-set KKT factorisation, cached per active set
        (:attr:`kkt_cache`), so repeated calls at the same active set factorise nothing.

        Parameters
        ----------
        solution
            A solution of :meth:`solve` on the current contacts (default: solve at the
            current load).
        inputs
            Which Jacobians (default the wrench only).

        Returns
        -------
        forcedist.distribution.planner.Sensitivity
        """
        from .planner.sensitivity import (  # the planner imports this module
            FORCE_OBJECTIVES,
            least_norm_sensitivity,
            sensitivity,
        )

        sol = self.solve() if solution is None else solution
        wrench_only = tuple(inputs) == ("wrench",)
        lay = sol.layout
        ours = lay is not None and lay.G.shape == self.layout.G.shape
        ours = ours and lay is not None and np.array_equal(lay.G, self.layout.G)
        if wrench_only and ours and sol.status == "optimal" and sol.objective in FORCE_OBJECTIVES:
            if sol.solver == SOLVER_LABEL and self.least_norm is not None:
                return least_norm_sensitivity(sol, self.least_norm)
            return sensitivity(sol, ("wrench",), cache=self.kkt_cache)
        return sensitivity(sol, tuple(inputs))
