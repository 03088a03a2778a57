"""Timing for ``forcedist bench`` (docs/design.md §12): rows, timed calls, ratios.

Every case times forcedist's route and its baselines *in the same process*, and reports
median and p99 times with ratios against a named baseline, so numbers from machines of
different speed stay comparable.  A family lists its cases in a :class:`Cases`.
Nothing here asserts a time: targets are printed beside the measured ratio.
"""

from __future__ import annotations

import importlib
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import MissingExtraError


def _problems_dir() -> Path:
    """The shipped ``problems/`` folder the bench cases read.

    ``$FORCEDIST_PROBLEMS`` if set; else the package data ``forcedist/problems/`` of an
    installed package (read through :mod:`importlib.resources`; setup.py copies the
    repository's ``problems/`` there), so the bench runs from any working directory; else
    the folder beside the source tree (an editable install or a source checkout); else
    ``./problems`` when it holds the shipped files (a package copied without its data,
    run from the repository root).
    """
    env = os.environ.get("FORCEDIST_PROBLEMS")
    if env:
        return Path(env)
    data = resources.files("forcedist") / "problems"
    if isinstance(data, Path) and (data / "quadruped_flat.toml").is_file():
        return data
    source = Path(__file__).resolve().parents[2] / "problems"
    here = Path.cwd() / "problems"
    if not (source / "quadruped_flat.toml").is_file() and (here / "quadruped_flat.toml").is_file():
        return here
    return source


PROBLEMS = _problems_dir()


@dataclass
class BenchRow:
    """One timed route of one case.

    Attributes
    ----------
    case
        Case name, e.g. ``"min_norm/quadruped"``.
    method
        What was timed, e.g. ``"forcedist Distributor.solve"``.
    median_s, p99_s
        Median and 99th-percentile wall time of one call [s].
    calls
        Number of timed calls.
    ratio_to
        Name of the baseline method the ratio refers to (``""``: none).
    ratio
        ``median_s / median_s(ratio_to)``.
    target
        Text of the target this ratio is judged by, e.g. ``"<= 6x"`` (:func:`met`).
    notes
        Further figures of the row (counts, memory, miss fractions).
    """

    case: str
    method: str
    median_s: float
    p99_s: float
    calls: int
    ratio_to: str = ""
    ratio: float | None = None
    target: str = ""
    notes: dict = field(default_factory=dict)


def time_calls(fn: Callable[[], object], repeat: int, warmup: int = 3) -> np.ndarray:
    """Wall times [s] of ``repeat`` calls of ``fn`` after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out


def time_interleaved(
    fns: dict[str, Callable[[], object]], repeat: int, warmup: int = 3, block: int = 1
) -> dict[str, np.ndarray]:
    """Wall times [s] of ``repeat`` calls of each function, taken in rounds.

    ``block`` calls of each per round (the last round may hold fewer), the order rotating,
    so that a machine whose speed drifts during the run slows every method alike and their
    ratios stay fair.  With ``block > 1`` each call but a block's first follows a call of
    the same function, as in that function's own loop.
    """
    names = list(fns)
    for _ in range(warmup):
        for name in names:
            fns[name]()
    out = {name: np.empty(repeat) for name in names}
    i = r = 0
    while i < repeat:
        k = r % len(names)
        n = min(block, repeat - i)
        for name in names[k:] + names[:k]:
            fn, times = fns[name], out[name]
            for j in range(i, i + n):
                t0 = time.perf_counter()
                fn()
                times[j] = time.perf_counter() - t0
        i += n
        r += 1
    return out


def row(case: str, method: str, times: np.ndarray, **kw) -> BenchRow:
    """A :class:`BenchRow` from measured times."""
    return BenchRow(
        case, method, float(np.median(times)), float(np.percentile(times, 99)), len(times), **kw
    )


def with_ratios(
    rows: list[BenchRow], baseline: str, targets: dict[str, str] | None = None
) -> list[BenchRow]:
    """Fill ``ratio`` of every row against the row whose method is ``baseline``."""
    base = next((r for r in rows if r.method == baseline), None)
    if base is None:  # the baseline was skipped (its package is missing): no ratios
        return rows
    for r in rows:
        if r is not base:
            r.ratio_to = baseline
            r.ratio = r.median_s / base.median_s
            if targets and r.method in targets:
                r.target = targets[r.method]
    return rows


_TARGET = re.compile(r"^\s*(<=|>=)\s*([0-9.eE+-]+)\s*x")


def met(r: BenchRow) -> bool | None:
    """Whether ``r``'s ratio meets its target (``"<= 1.5x"``, ``">= 5x ..."``), or ``None``.

    ``None`` without a ratio or without a target of that form.
    """
    m = _TARGET.match(r.target or "")
    if m is None or r.ratio is None:
        return None
    limit = float(m.group(2))
    return bool(r.ratio <= limit) if m.group(1) == "<=" else bool(r.ratio >= limit)


def against(r: BenchRow, base: BenchRow, target: str = "", invert: bool = False) -> BenchRow:
    """Set ``r``'s ratio against ``base`` (``invert``: ``base / r``, a speed-up) and target."""
    r.ratio_to = base.method
    r.ratio = base.median_s / r.median_s if invert else r.median_s / base.median_s
    if target:
        r.target = target
    return r


SKIPPED: list[str] = []
"""What the cases skipped since :func:`~forcedist.bench.run_bench` last reported it."""


def skip(what: str, err: MissingExtraError) -> None:
    """Note that ``what`` (a case or one baseline of it) is skipped.

    ``err`` names the missing extra; :func:`~forcedist.bench.run_bench` passes the note to
    its ``on_skip``.
    """
    SKIPPED.append(f"skipped {what}: {err}")


Case = Callable[[int], list[BenchRow]]
"""A benchmark case: ``case(repeat) -> rows``."""


class Cases(dict[str, Case]):
    """A family's benchmark cases by name; :meth:`case` is the decorator that adds one."""

    def case(self, name: str) -> Callable[[Case], Case]:
        """Decorator adding a case called ``name``."""

        def deco(fn: Case) -> Case:
            self[name] = fn
            return fn

        return deco


def cases_of(*modules: str) -> dict[str, Case]:
    """The :class:`Cases` ``CASES`` of each named module, in order.

    A module whose optional package is missing is skipped, with a note (:func:`skip`)
    naming the module and the extra to install; the other modules' cases still run.
    """
    out: dict[str, Case] = {}
    for mod in modules:
        try:
            out.update(importlib.import_module(mod).CASES)
        except MissingExtraError as err:
            skip(f"the cases of {mod}", err)
    return out
