"""Small input validators shared by the constructors.

Each takes the dotted ``field`` name so that the :class:`~forcedist.errors.InputError`
it raises names the offending field.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from .errors import InputError, UnknownNameError


def vector(field: str, value: Any, size: int = 3) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(size,)``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, f"must be {size} numbers", value) from None
    if arr.shape != (size,):
        raise InputError(field, f"must be {size} numbers, got shape {arr.shape}", value)
    if not np.all(np.isfinite(arr)):
        raise InputError(field, "must be finite", value)
    return arr


def matrix(field: str, value: Any, rows: int | None, cols: int) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(rows, cols)`` (``rows`` may be free)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, f"must be a list of {cols}-vectors", value) from None
    if arr.ndim != 2 or arr.shape[1] != cols or (rows is not None and arr.shape[0] != rows):
        want = f"({rows if rows is not None else 'm'}, {cols})"
        raise InputError(field, f"must have shape {want}, got {arr.shape}", value)
    if not np.all(np.isfinite(arr)):
        raise InputError(field, "must be finite", value)
    return arr


def unit(field: str, value: Any) -> np.ndarray:
    """Return ``value`` normalised; a zero or non-finite vector is an error."""
    arr = vector(field, value)
    norm = float(np.linalg.norm(arr))
    if norm < 1e-12:
        raise InputError(field, "must be a non-zero vector", value)
    return arr / norm


def number(
    field: str,
    value: Any,
    *,
    minimum: float | None = None,
    strict: bool = False,
    allow_inf: bool = False,
) -> float:
    """Return ``value`` as a float, checking finiteness and a lower bound."""
    if isinstance(value, bool):
        raise InputError(field, "must be a number", value)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(field, "must be a number", value) from None
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise InputError(field, "must be finite", value)
    if minimum is not None and (x < minimum or (strict and x == minimum)):
        op = ">" if strict else ">="
        raise InputError(field, f"must be {op} {minimum}", value)
    return x


def choice(field: str, value: Any, options: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``options``, else raise :class:`UnknownNameError`."""
    opts = tuple(options)
    if not isinstance(value, str) or value not in opts:
        raise UnknownNameError(field, f"unknown value {value!r}", value, opts)
    return value
