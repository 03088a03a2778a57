"""Compiled per-call kernels of the Distributor's hot routes (numba, the ``[fast]`` extra).

The closed form's one-product test and the dual Newton iteration of one load are a few
hundred floating-point operations each; in Python their interpreter overhead is most of a
Distributor call (docs/design.md §30.8).  Where numba is installed, :class:`Distributor`
runs these two loops compiled; their answers go through the same verification gate as
the Python routes', which stay the reference (and the route everywhere else).

``FORCEDIST_COMPILED=0`` (or ``false``, ``no``, ``off``) in the environment turns the
kernels off (a comparison, or a process that solves once and should not pay numba's
import).
"""

from __future__ import annotations

import functools
import importlib
import os
from typing import Any

from .._optional import available
from .codes import ACCEPT, CERTIFIED, CLEAR_MISS, REFUSED, SINGULAR, UNDECIDED

__all__ = [
    "ACCEPT",
    "CERTIFIED",
    "CLEAR_MISS",
    "ENV",
    "REFUSED",
    "SINGULAR",
    "UNDECIDED",
    "closed_form_test",
    "enabled",
    "newton_one",
]

ENV = "FORCEDIST_COMPILED"
"""The environment variable that turns the compiled kernels off (a value in :data:`OFF`)."""
OFF = ("0", "false", "no", "off")
"""The values of :data:`ENV` (any case) that turn the kernels off."""


def enabled() -> bool:
    """Whether the compiled kernels run here: numba importable and not turned off by :data:`ENV`.

    Importable, not only installed: a numba built for an older NumPy is found but refuses
    to import, and then the Python kernels run (numba is imported here, once, as the
    kernels' construction would import it anyway).
    """
    if os.environ.get(ENV, "1").strip().lower() in OFF or not available("numba"):
        return False
    return _numba_imports()


@functools.cache
def _numba_imports() -> bool:
    """Whether ``import numba`` succeeds (an unsupported NumPy: numba raises ImportError)."""
    try:
        importlib.import_module("numba")
    except ImportError:  # e.g. "Numba needs NumPy 2.2 or less": the Python kernels, then
        return False
    return True


def closed_form_test() -> Any:
    """The compiled closed-form test (:func:`._closed_form.fused_test`); numba is imported."""
    from ._closed_form import fused_test

    return fused_test


def newton_one() -> Any:
    """The compiled dual Newton iteration (:func:`._dual_newton.newton_one`); numba is imported."""
    from ._dual_newton import newton_one as kernel

    return kernel
