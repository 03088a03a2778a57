"""The result codes of the compiled kernels (no numba import: the callers read them)."""

ACCEPT, CLEAR_MISS, UNDECIDED = 0, 1, 2
"""The codes of the closed-form test: the point passes every test; a program cone is clearly
missed (no closed form); some test is undecided there (the caller's general test decides)."""
CERTIFIED, REFUSED, SINGULAR = 0, 1, 2
"""The codes of the dual Newton iteration: a certified answer; no answer (not converged,
diverged or a certificate failed); the Newton matrix was not positive definite (the Python
route, which then takes a least-squares step, decides)."""
