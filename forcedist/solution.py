"""One Solution type for every problem family (docs/design.md §10, §11)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, get_args

import numpy as np

from .certificate import Certificate
from .errors import InputError, SolverError
from .layout import Layout
from .numbers import Scales
from .verify import Admissibility, admissibility

__all__ = [
    "DEFERRED",
    "STATUSES",
    "Admissibility",
    "ContactMetrics",
    "FamilyResult",
    "Solution",
    "Status",
    "contact_metrics",
    "json_safe",
    "status_of",
]

Status = Literal["optimal", "infeasible", "unbounded", "not_attained", "inaccurate", "solver_error"]
"""The status of a :class:`Solution` (docs/design.md §Statuses)."""

STATUSES: tuple[Status, ...] = get_args(Status)
"""Every :data:`Status`, in the order of docs/design.md §Statuses."""


def status_of(word: str) -> Status:
    """``word`` as a :data:`Status` (a status word that other code computed as a string).

    Raises
    ------
    SolverError
        ``word`` is not a status (an internal fault, never a property of the problem).
    """
    for status in STATUSES:
        if word == status:
            return status
    raise SolverError(f"unknown solution status {word!r} (one of {', '.join(STATUSES)})")


class FamilyResult(Protocol):
    """A family's own result, carried as :attr:`Solution.result`.

    E.g. :class:`forcedist.fixture.FixtureResult`, :class:`forcedist.rolling.RollingResult`.
    """

    def to_dict(self) -> dict[str, Any]:
        """Its keys of the JSON object (docs/design.md §JSON contract), JSON-safe or not."""
        ...


@dataclass(frozen=True)
class ContactMetrics:
    """Slip measures of contact forces.

    Attributes
    ----------
    normal
        ``fn = f·n`` [N], shape ``(n,)``.
    tangential
        ``||f_t||`` [N], shape ``(n,)`` (soft fingers: ``sqrt(||f_t||² + (mu m/gamma)²)``).
    margins
        ``alpha - atan2(||f_t||, fn)`` [rad], shape ``(n,)``; an unloaded contact
        (:data:`UNLOADED_RTOL`) has the full ``alpha``: its force, the apex, lies in every
        opened cone, and the angle of a force at round-off level is noise.
    utilization
        ``||f_t|| / (mu fn)``, shape ``(n,)`` (inf where ``fn = 0`` and ``f_t != 0``; 0 for
        an unloaded contact).
    """

    normal: np.ndarray
    tangential: np.ndarray
    margins: np.ndarray
    utilization: np.ndarray


UNLOADED_RTOL = 1e-9
"""A contact whose ``||(fn, ||f_t||)||`` is at most this share of the largest contact's
carries no load: below the verification gate's resolution (1e-8 of the load scale)."""


def contact_metrics(contacts, forces: np.ndarray, moments: np.ndarray) -> ContactMetrics:
    """Margins and utilisation of aggregate contact forces ``(n, 3)`` [N]."""
    n = len(contacts)
    if n == 0:
        e = np.zeros(0)
        return ContactMetrics(e, e.copy(), e.copy(), e.copy())
    forces = np.asarray(forces, dtype=float).reshape(n, 3)
    moments = np.asarray(moments, dtype=float).reshape(n, 3)
    normals = np.array([c.normal for c in contacts], dtype=float)
    fn = np.einsum("ij,ij->i", forces, normals)
    tang = np.linalg.norm(forces - fn[:, None] * normals, axis=1)
    gammas = [getattr(c, "torsion", None) for c in contacts]
    mu = np.array([c.mu for c in contacts], dtype=float)
    soft = np.array([g is not None for g in gammas], dtype=bool)
    if soft.any():
        gamma = np.array([1.0 if g is None else g for g in gammas], dtype=float)
        m = np.einsum("ij,ij->i", moments, normals)
        tang = np.where(soft, np.hypot(tang, mu * m / gamma), tang)
    ft = tang
    alpha = np.array([c.alpha for c in contacts])
    size = np.hypot(fn, ft)
    finite = size[np.isfinite(size)]
    unloaded = size <= UNLOADED_RTOL * (float(finite.max()) if finite.size else 0.0)
    margins = np.where(unloaded, alpha, alpha - np.arctan2(ft, fn))
    with np.errstate(divide="ignore", invalid="ignore"):
        util = np.where(ft <= 1e-12 * size, 0.0, ft / (mu * fn))
    util = np.where((fn <= 0) & (ft > 1e-12 * size), math.inf, util)
    util = np.where(unloaded, 0.0, util)
    return ContactMetrics(fn, ft, margins, util)


def json_safe(value: Any) -> Any:
    """``value`` as the JSON output writes it (recursively).

    Arrays and tuples to lists, numpy scalars to Python ones, non-finite floats to ``None``.
    """
    if isinstance(value, np.ndarray):
        return _json(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_json(v) for v in value]
    if isinstance(value, dict):
        return {k: _json(v) for k, v in value.items()}
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


_json = json_safe


DEFERRED = frozenset(
    {
        "moments",
        "margins",
        "utilization",
        "metrics",
        "residual",
        "extra",
        "info",
        "equilibrium_duals",
    }
)
"""Fields a distribution Solution may compute on first access (:meth:`Solution.defer`;
``info`` and ``equilibrium_duals``: the closed form's gate amounts and duals,
docs/design.md §30)."""
_DEFERRED = DEFERRED


@dataclass
class Solution:
    """The answer to any forcedist problem.

    Attributes
    ----------
    kind
        ``distribution``, ``fixture`` or ``rolling``.
    status
        One of :data:`STATUSES`: ``optimal`` (the verification gate passed),
        ``infeasible`` (with a certificate that verifies), ``unbounded``,
        ``not_attained`` (an infimum/supremum only approached; see ``attained_with``),
        ``inaccurate`` (a check failed even after recovery, or the solver's verdict could
        not be verified; see ``violation`` and ``message``) or ``solver_error``.
    objective
        Name of the objective solved.
    contacts
        Contact names, problem order.
    forces
        Contact forces [N], world, shape ``(n, 3)`` (surfaces: their total); NaN unless
        a distribution was found.
    moments
        Contact moments about each contact's position [N·m], shape ``(n, 3)``.
    margins
        Margin against slip ``alpha_i - theta_i`` [rad], shape ``(n,)``.
    utilization
        ``||f_t|| / (mu fn)``, shape ``(n,)``.
    margin_level
        Hong–Cipra opening level ``s*`` [rad] (max_margin) or ``None``.
    mu_required
        Least common friction coefficient (min_friction) or ``None``.
    residual
        ``||G f + w||`` of the returned forces, or ``None``.
    certificate
        Infeasibility certificate (status ``infeasible`` only).
    attained_with
        With status ``not_attained``: the bound that would attain the value approached
        (e.g. ``"fn_max"``), else ``None``.
    violation
        With status ``inaccurate``: the gate's amounts for the best distribution found
        (:class:`~forcedist.verify.Admissibility`), else ``None``.
    reference_point
        ``o`` [m] that ``w``, ``G`` and ``certificate.y`` refer to, shape ``(3,)``.
    solver
        Backend label, e.g. ``clarabel`` or ``cvxpy:SCS``.
    solve_time_s
        Backend time [s] summed over all conic solves.
    cone
        The friction cone used, in words.
    x
        Distribution families: the answer in local coordinates, shape ``(layout.nx,)``
        (per atom ``(ft1, ft2, fn[, m])`` [N, N·m], :class:`~forcedist.layout.Layout`
        order); ``None`` unless the status is ``optimal``.
    layout
        Distribution families: the :class:`~forcedist.layout.Layout` that ``x``,
        ``candidate_x`` and ``equilibrium_duals`` refer to, else ``None``.
    candidate_x
        The best distribution that failed the gate (status ``inaccurate``), shape
        ``(layout.nx,)``, else ``None``.
    cone_mu
        The friction coefficient of each contact's cone that ``x`` was checked in, shape
        ``(n,)`` (``min_friction``: ``mu_required`` everywhere), or ``None`` for the
        contacts' own.
    metrics
        The slip measures of the reported forces (:class:`ContactMetrics`: normal and
        tangential parts, margins, utilisation), ``None`` without forces.
    equilibrium_duals
        Multipliers of ``G x = -w`` in the problem's units: ``d(objective)/d(w_i)``,
        shape ``(6,)`` (``w`` about ``reference_point``), or ``None`` when not computed.
    result
        The family's own result dataclass (fixture: :class:`~forcedist.fixture.FixtureResult`;
        rolling: :class:`~forcedist.rolling.RollingResult`), or ``None`` (distribution).
        Its ``to_dict()`` is its part of the JSON.
    recheck
        A family's own re-check of the reported answer (what :meth:`check` runs), or
        ``None``.
    extra
        Further family keys of the JSON (distribution objectives and robot stances),
        written as top-level keys after those of ``result``.
    info
        Diagnostics, not part of the contract (e.g. ``history``, ``solves``, ``metrics``).
    scales
        The scales (:class:`forcedist.numbers.Scales`) the numbers are rounded against, kept when
        the layout is dropped (a solution returned by a remote worker); ``None`` while the
        layout is here (docs/design.md §31).

    A distribution answer computes the fields in :data:`DEFERRED` (moments, margins,
    utilisation, metrics, residual, extra, info, equilibrium_duals) on the first read of
    any of them
    (:meth:`defer`, docs/design.md §30); reading them is all it takes.
    """

    kind: str
    status: Status
    objective: str
    contacts: list[str]
    forces: np.ndarray
    moments: np.ndarray
    margins: np.ndarray
    utilization: np.ndarray
    reference_point: np.ndarray
    solver: str
    solve_time_s: float
    margin_level: float | None = None
    mu_required: float | None = None
    residual: float | None = None
    certificate: Certificate | None = None
    attained_with: str | None = None
    violation: Admissibility | None = None
    cone: str = ""
    message: str = ""
    x: np.ndarray | None = None
    layout: Layout | None = field(default=None, repr=False)
    candidate_x: np.ndarray | None = field(default=None, repr=False)
    cone_mu: np.ndarray | None = field(default=None, repr=False)
    metrics: ContactMetrics | None = field(default=None, repr=False)
    equilibrium_duals: np.ndarray | None = None
    result: FamilyResult | None = None
    recheck: Callable[[], Admissibility] | None = field(default=None, repr=False, compare=False)
    extra: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    scales: Scales | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.status = status_of(self.status)

    def __getattribute__(self, name: str) -> Any:
        # a deferred part (docs/design.md §30) is computed on the first read of one of
        # its fields; every other attribute is read directly
        if name in _DEFERRED:
            d = object.__getattribute__(self, "__dict__")
            fill = d.get("_fill")
            if fill is not None:
                d["_fill"] = None  # (fill reads and writes fields)
                fill(self)
        return object.__getattribute__(self, name)

    def defer(self, fill: Callable[[Solution], None]) -> None:
        """Compute the fields named in :data:`DEFERRED` on first access, by ``fill(self)``.

        ``fill`` must only use data that nothing mutates later (a Distributor's answer
        copies ``x`` and the load into it).  A pickled Solution is complete.
        """
        self.__dict__["_fill"] = fill

    def materialise(self) -> Solution:
        """Compute any deferred fields now (:meth:`defer`); returns ``self``."""
        _ = self.margins
        return self

    def __getstate__(self) -> dict[str, Any]:
        self.materialise()
        state = dict(self.__dict__)
        state.pop("_fill", None)
        return state

    @property
    def ok(self) -> bool:
        """True when the status is ``optimal``."""
        return self.status == "optimal"

    def check(self) -> Admissibility:
        """Re-check a solution's forces against its own constraints (no solver).

        - A family that carries its own gate runs it (:attr:`recheck`): a fixture
          solution's the fixture gate on the reported displacement and forces, a rolling
          solution's :func:`forcedist.rolling.check_forces` on the reported forces.
        - A distribution runs the check of the verification gate
          (:func:`forcedist.verify.admissibility`) on :attr:`x`, with the cones the answer
          refers to (``min_friction``: ``mu_required`` at every contact, :attr:`cone_mu`).
          A weighted ``max_margin`` answer is re-checked in the contacts' own cones; the
          gate also checked it in the narrower cones of its ``s*``, whose amounts are
          ``info["admissibility"]`` (docs/design.md §14).

        Raises
        ------
        InputError
            When the solution carries no forces to check (a distribution whose status is
            not ``optimal``, a rolling problem with an empty Coulomb interval, a fixture
            without an answer, or a family without a check).
        """
        if self.recheck is not None:
            return self.recheck()
        if self.layout is None or self.x is None:
            raise InputError(
                "solution", f"no distribution to check (status {self.status!r})", self.status
            )
        return admissibility(self.layout, self.x, self.cone_mu)

    def family_keys(self) -> dict[str, Any]:
        """The family's keys of the JSON object: :attr:`result`'s, then :attr:`extra`.

        The one place the two meet; :meth:`to_dict` makes them JSON-safe.
        """
        out = {} if self.result is None else dict(self.result.to_dict())
        out.update(self.extra)
        return out

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of docs/design.md §10."""
        out: dict[str, Any] = {
            "headline": self.headline,  # the answer first (docs/design.md §31)
            "kind": self.kind,
            "status": self.status,
            "objective": self.objective,
            "contacts": list(self.contacts),
            "forces": self.forces,
            "margins": self.margins,
            "utilization": self.utilization,
            "margin_level": self.margin_level,
            "mu_required": self.mu_required,
            "residual": self.residual,
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
            "reference_point": self.reference_point,
            "solver": self.solver,
            "solve_time_s": self.solve_time_s,
            "cone": self.cone,
        }
        if self.message:
            out["message"] = self.message
        if self.attained_with is not None:
            out["attained_with"] = self.attained_with
        if self.violation is not None:
            out["violation"] = self.violation.to_dict()
        out.update(self.family_keys())
        return _json(out)

    @property
    def headline(self) -> str:
        """The answer in one line, first (:func:`forcedist.headline.headline`).

        The family result's own ``headline`` when it has one, else the rules of
        docs/design.md §31 (distribution, fixture, rolling, sweeps).
        """
        from .headline import headline

        return headline(self)

    @property
    def force_margin(self) -> float | None:
        """``max_force_margin``'s optimal value ``min_i d_i`` [N], else ``None``."""
        value = self.extra.get("force_margin")
        return None if value is None else float(value)

    def sensitivity(self, **options: Any) -> Any:
        """Derivatives of this optimal solution, from its family (docs/design.md §36).

        A distribution solution returns a
        :class:`~forcedist.distribution.planner.Sensitivity`: force Jacobians for
        ``min_norm``/``track``, the optimal value's wrench gradient for ``max_margin``,
        ``min_friction``, ``min_peak`` and ``max_force_margin``.

        Raises
        ------
        InputError
            The family offers no derivatives, or this solution has none (not optimal).
        """
        from .families import get  # the registry, imported when asked (no family at import)

        hook = get(self.kind).sensitivity
        if hook is None:
            raise InputError("solution", f"the {self.kind} family offers no derivatives", self.kind)
        return hook(self, **options)
