"""The answer of a solution in one line, first (docs/design.md §31).

:func:`headline` states what a reader asks first: distribution problems optimal,
infeasible, unbounded or not attained and why; a fixture held or not and which contacts
separate or slip; a rolling verdict and its reason; a sweep how many points held and the
first failure.  A family whose result has its own ``headline`` speaks for itself.
:func:`tone` is the colour of the answer (``good``, ``warn``, ``bad``), which the report
badge follows; :func:`scales_of` the force and length scales numbers are rounded against.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from . import numbers as nb

__all__ = ["WRENCH_WORDS", "answer_word", "headline", "scales_of", "tone", "wrench_gap"]

WRENCH_WORDS = (
    "force along world x",
    "force along world y",
    "force along world z",
    "moment about the world x axis",
    "moment about the world y axis",
    "moment about the world z axis",
)
"""The six components of a wrench in words."""

_BAD_STARTS = ("not ", "no ", "infeasible", "fails", "slips", "separates", "unstable")


def scales_of(sol: Any) -> nb.Scales:
    """The load scale ``F`` [N] and length scale ``L`` [m] of a solution's numbers."""
    kept = getattr(sol, "scales", None)
    if isinstance(kept, nb.Scales):
        return kept
    adm = sol.info.get("admissibility") if isinstance(sol.info, dict) else None
    if adm is not None:
        return nb.Scales(float(adm.load_scale), float(adm.length_scale))
    tol = getattr(sol.result, "tolerances", None)
    if isinstance(tol, dict) and "force_scale" in tol:
        return nb.Scales(
            float(tol["force_scale"]),
            float(tol.get("length_scale", 1.0)),
            float(tol.get("accel_scale", 1.0)),
        )
    layout = getattr(sol, "layout", None)
    if layout is not None:
        from .verify import length_scale, load_scale

        return nb.Scales(load_scale(layout), length_scale(layout))
    forces = np.asarray(sol.forces, dtype=float)
    norms = np.linalg.norm(forces, axis=1) if forces.size else np.zeros(0)
    finite = norms[np.isfinite(norms)]
    F = float(finite.max()) if finite.size else 1.0
    return nb.Scales(F if F > 0 else 1.0, 1.0)


def _f(sol: Any, x: float) -> str:
    return nb.force(x, scales_of(sol).force, "N")


def _peak(sol: Any) -> str:
    forces = np.asarray(sol.forces, dtype=float)
    if not forces.size or not np.all(np.isfinite(forces)):
        return ""
    norms = np.linalg.norm(forces, axis=1)
    i = int(np.argmax(norms))
    return f"peak force {_f(sol, float(norms[i]))} at {sol.contacts[i]}"


def _least_margin(sol: Any, among: list[int] | None = None) -> str:
    m = np.asarray(sol.margins, dtype=float)
    idx = [i for i in (range(len(m)) if among is None else among) if np.isfinite(m[i])]
    if not idx:
        return ""
    i = min(idx, key=lambda j: m[j])
    return f"least slip margin {nb.angle(m[i], '°')} at {sol.contacts[i]}"


def join_parts(*parts: str) -> str:
    """The non-empty ``parts`` of a message, joined by ``"; "``."""
    return "; ".join(p for p in parts if p)


def _robot(sol: Any) -> str:
    extra = sol.extra
    if extra.get("torques") is None or not extra.get("joint_names"):
        return ""
    tau = np.abs(np.asarray(extra["torques"], dtype=float))
    if not tau.size:
        return ""
    j = int(np.argmax(tau))
    text = f"peak joint torque {nb.number(tau[j])} N·m at {extra['joint_names'][j]}"
    ratio = extra.get("torque_ratio")
    if ratio is not None and ratio[j] is not None and math.isfinite(float(ratio[j])):
        text += f" ({100 * float(ratio[j]):.0f} % of its limit)"
    binding = extra.get("binding_joints") or []
    if binding:
        text += f", at the limit: {', '.join(binding)}"
    return text


def _distribution_optimal(sol: Any) -> str:
    obj = sol.objective
    if obj == "max_margin" and sol.margin_level is not None:
        first = f"optimal: cone-opening margin level s* = {nb.angle(sol.margin_level, '°')}"
    elif obj == "min_friction" and sol.mu_required is not None:
        first = f"optimal: the least friction coefficient that holds is μ = {sol.mu_required:.4g}"
    elif obj == "max_force_margin" and sol.extra.get("force_margin") is not None:
        first = (
            f"optimal: force margin {_f(sol, sol.extra['force_margin'])} "
            "(every force at least that far inside its friction cone)"
        )
    elif obj == "min_peak" and "peak" in sol.info:
        first = f"optimal: least peak contact force {_f(sol, sol.info['peak'])}"
    else:
        first = f"optimal: the {len(sol.contacts)} contacts balance the load ({obj})"
    return join_parts(
        first, _peak(sol) if obj != "min_peak" else "", _least_margin(sol), _robot(sol)
    )


def _certificate_words(sol: Any) -> str:
    cert = sol.certificate
    if cert is None:
        return ""
    y = np.abs(np.asarray(cert.y, dtype=float))
    j = int(np.argmax(y)) if y.size else 0
    text = f"the load's {WRENCH_WORDS[j]} cannot be resisted"
    gap = wrench_gap(sol)
    if gap is not None:
        sc = scales_of(sol)
        text += (
            f" (the closest balanceable load differs by {nb.force(gap[0], sc.force, 'N')} "
            f"in force and {nb.moment(gap[1], sc, 'N·m')} in moment about o)"
        )
    elif cert.distance is not None and math.isfinite(float(cert.distance)):
        text += (
            f" (the closest balanceable load differs by ‖Δw‖ = {nb.number(cert.distance)}, "
            "force [N] and moment [N·m] parts combined)"
        )
    return text


def wrench_gap(sol: Any) -> tuple[float, float] | None:
    """``(‖Δf‖ [N], ‖Δτ‖ [N·m])``: how far the closest balanceable load is from ``w``.

    ``Δw = w_closest - w`` about the reference point ``o``, split into its force and moment
    parts (their units differ, so one norm of the six numbers has no unit); ``None`` when
    the certificate has no closest wrench or the solution no applied wrench.
    """
    cert = sol.certificate
    if cert is None or cert.closest_wrench is None:
        return None
    layout = getattr(sol, "layout", None)
    if cert.wrench_change is not None:
        dw = np.asarray(cert.wrench_change, dtype=float)
    elif layout is not None:
        dw = np.asarray(cert.closest_wrench, dtype=float) - np.asarray(layout.w, dtype=float)
    else:
        return None
    if dw.shape != (6,) or not np.all(np.isfinite(dw)):
        return None
    return float(np.linalg.norm(dw[:3])), float(np.linalg.norm(dw[3:]))


def _violation_words(sol: Any) -> str:
    adm = sol.violation
    if adm is None:
        return ""
    failed = adm.failed or ["(none above the gate)"]
    return (
        f"failed checks: {', '.join(failed)}; residual {nb.residual(adm.residual)}, "
        f"cone violation {nb.residual(adm.cone_violation)} N, "
        f"bound violation {nb.residual(adm.bound_violation)}"
    )


def _status_words(sol: Any) -> str:
    """The headline of a non-optimal status in words (any family)."""
    st = sol.status
    msg = " ".join(str(sol.message or "").split())
    if st == "not_attained":
        bound = sol.attained_with or "a bound"
        if sol.objective == "min_friction" and sol.mu_required is not None:
            return (
                f"not attained: the friction needed tends to μ = {sol.mu_required:.4g} as the "
                f"squeeze grows without bound; set {bound} to get a finite answer"
            )
        return f"not attained: the optimum is only approached; set {bound} to attain it"
    if st == "unbounded":
        if sol.objective == "max_force_margin":
            return (
                "unbounded: the force margin grows without limit (the contacts can squeeze "
                "without bound); set fn_max on the contacts to get a finite margin in N"
            )
        return f"unbounded: {sol.objective} has no finite optimum" + (f" ({msg})" if msg else "")
    if st == "infeasible":
        why = _certificate_words(sol) or msg
        return "infeasible: no admissible distribution balances the load" + (
            f"; {why}" if why else ""
        )
    if st == "inaccurate":
        return join_parts("inaccurate: no verified answer", msg, _violation_words(sol))
    if st == "solver_error":
        return join_parts("solver error: no answer", msg)
    return join_parts(st, msg)


def _fixture(sol: Any, res: Any) -> str:
    sweep = getattr(res, "sweep", None)
    if sweep is not None:
        return _sweep(sol, res, sweep)
    if sol.status == "infeasible":  # a verified rigid certificate
        return join_parts(
            "not held: the locators cannot balance the load even as rigid supports",
            " ".join(str(sol.message or "").split()),
        )
    if sol.status != "optimal" or res.held is None:
        return _status_words(sol)
    roles = list(res.roles)
    locators = [i for i, r in enumerate(roles) if r == "locator"]
    states = res.states or []
    clamps_slip = [
        sol.contacts[i]
        for i, r in enumerate(roles)
        if r == "clamp" and i < len(states) and states[i] == "slip"
    ]
    note = f"clamp {', '.join(clamps_slip)} slips (allowed)" if clamps_slip else ""
    if res.held:
        return join_parts(
            "held: no locator separates or slips",
            _least_margin(sol, locators),
            _peak(sol),
            note,
        )
    parts = []
    if res.separating:
        parts.append(_verb(res.separating, "separate"))
    if res.slipping:
        parts.append(_verb(res.slipping, "slip"))
    return join_parts("not held: " + " and ".join(parts) + " under the applied load", note)


def _verb(names: list[str], verb: str) -> str:
    """``"L3 separates"`` / ``"L2, L5 slip"``."""
    return f"{', '.join(names)} {verb}{'s' if len(names) == 1 else ''}"


def _sweep(sol: Any, res: Any, sweep: Any) -> str:
    held = np.asarray(sweep.held, dtype=bool)
    m = len(held)
    first = ""
    events = [
        (ev[0], _verb(list(ev[1]), word))
        for ev, word in ((sweep.first_slip, "slip"), (sweep.first_lift, "separate"))
        if ev is not None
    ]
    if events:
        step, what = min(events)
        p = sweep.points[step]
        first = (
            f"first failure at point {step} of the tool path "
            f"({', '.join(f'{1e3 * c:.1f}' for c in p)}) mm: {what}"
        )
    elif not held.all():
        step = int(np.argmin(held))
        first = f"first failure at point {step}: {sweep.status[step]}"
    base = ""
    if res.held is False:
        pairs = ((res.separating, "separate"), (res.slipping, "slip"))
        words = " and ".join(_verb(n, v) for n, v in pairs if n)
        base = f"without the tool load: not held ({words or 'undecided'})"
    if held.all():
        return join_parts(f"held at all {m} tool-path points", base)
    if not held.any():
        return join_parts(f"not held at any of the {m} tool-path points", first, base)
    return join_parts(f"held at {int(held.sum())} of {m} tool-path points", first, base)


def _rolling(sol: Any, res: Any) -> str:
    verdict = str(res.verdict).replace("_", " ")
    reason = " ".join(str(res.verdict_reason).split())
    return f"{verdict}: {reason}" if reason else verdict


def headline(sol: Any) -> str:
    """One line stating the answer of ``sol`` (any family), the answer first."""
    res = getattr(sol, "result", None)
    own = getattr(res, "headline", None)
    if isinstance(own, str) and own:
        return own
    if res is not None and hasattr(res, "held") and hasattr(res, "roles"):
        return _fixture(sol, res)
    if res is not None and hasattr(res, "verdict") and hasattr(res, "verdict_reason"):
        return _rolling(sol, res)
    if sol.status == "optimal":
        if sol.kind == "distribution":
            return _distribution_optimal(sol)
        return join_parts("optimal", _peak(sol), _least_margin(sol))
    return _status_words(sol)


def answer_word(sol: Any) -> str:
    """The answer in a word or two (the report's badge): the headline up to its colon."""
    head = re.split(r"[:;]", headline(sol), maxsplit=1)[0].strip()
    return head if len(head) <= 40 else sol.status.replace("_", " ")


def tone(sol: Any) -> str:
    """``good``, ``warn`` or ``bad``: the colour of the answer, not only of the status."""
    res = getattr(sol, "result", None)
    own = getattr(res, "tone", None)
    if own in ("good", "warn", "bad"):
        return str(own)
    if sol.status in ("solver_error", "infeasible"):
        return "bad"
    if sol.status in ("inaccurate", "unbounded", "not_attained"):
        return "warn"
    if res is not None and hasattr(res, "verdict"):
        return {"realizable": "good", "ambiguous": "warn"}.get(str(res.verdict), "bad")
    sweep = getattr(res, "sweep", None)
    if sweep is not None:
        held = np.asarray(sweep.held, dtype=bool)
        return "good" if held.all() else ("bad" if not held.any() else "warn")
    if getattr(res, "held", None) is False:
        return "bad"
    if headline(sol).lower().startswith(_BAD_STARTS):
        return "bad"
    return "good"
