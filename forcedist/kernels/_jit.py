"""The one decorator of the compiled kernels: ``numba.njit`` with their options."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit

OPTIONS: dict[str, Any] = {"nogil": True, "error_model": "numpy"}
"""numba's options for every kernel: no GIL held, IEEE division (``x / 0`` is ``inf``)."""


def kernel(fn: Callable[..., Any]) -> Any:
    """``fn`` compiled on first call, its machine code cached where numba can write it.

    numba caches beside the source (the package's ``__pycache__``) or in the user's cache
    directory; where it can write neither (a read-only installation and home) it refuses
    ``cache=True`` with a ``RuntimeError`` at decoration, and the kernel then compiles in
    each process instead.
    """
    try:
        return njit(cache=True, **OPTIONS)(fn)
    except RuntimeError as err:
        if "no locator available" not in str(err):
            raise
        return njit(cache=False, **OPTIONS)(fn)
