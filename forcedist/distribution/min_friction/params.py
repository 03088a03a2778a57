"""Tolerances and limits of the min_friction search (docs/design.md §min_friction)."""

TOL = 1e-9
"""Default relative bracket width: ``hi - lo <= TOL * max(hi, MU_FLOOR)``."""
MU_FLOOR = 1e-3
"""Below this coefficient the bracket width is absolute (``TOL * MU_FLOOR``)."""
MU_SLACK = 1e-10
"""Relative slack of the final least-norm solve: its cones are at ``hi (1 + MU_SLACK)``."""
FINISH_SLACKS = (MU_SLACK, 1e-9, 1e-8, 1e-7)
"""The slacks tried in turn when the final least-norm solve fails (all within the 1e-6
agreement the answer is held to)."""
MU_CEILING = 1e8
"""Largest finite coefficient tried; a certificate beyond it reports ``infeasible``."""
FEAS_TOL = 1e-8
"""Residual, bound and ``fn >= 0`` tolerance of a bracket distribution, relative to the
load scale [-] (the gate's GATE_RTOL)."""
ATTAIN_RATIO = 0.3
"""``T`` falling below this fraction of its value from each level of ``ATTAIN_LEVELS`` to the
next: the infimum is not attained (``T = 1 / (1 + least Σ fn / load)``, ``w = max(lo,
MU_FLOOR)``).  A squeeze that must grow like ``(mu - mu*)^-p`` gives ``100^-p`` at every
step: 0.01 for ``p = 1``, 0.1 for the square-root blow-up of two fingers whose normals lean
off the line joining them (tilt ``atan mu*``, the weight across that line).  A large but
bounded least force levels off: on the agreement set, 0.22 then 0.91, and 0.11 then 0.70
(docs/design.md §17)."""
ATTAIN_LEVELS = (1e-2, 1e-4, 1e-6)
"""Where ``T`` is measured above ``lo``, as fractions of ``w``."""
TAU_MIN = 1e-8
"""Least ``tau`` of the homogenised problem accepted as a distribution ``x / tau``."""
MAX_TRIALS = 60
"""Trial levels before the search stops as undecided."""
HANDOFF_TOL = 1e-6
"""A least-norm answer within this violation (relative to the load) goes to the
verification gate, which polishes it or reports it ``inaccurate``."""
REFINE_PASSES = 2
"""Least-norm re-solves about the previous answer at ``mu_required``."""
WIDE_TOL = 1e-6
"""A search stopped by an undecided level is still ``optimal`` if its certified bracket
is this narrow (relative), with the bracket in the message; else ``inaccurate``."""
ROUNDING_G = 1e-9
"""A certificate's ``g_k`` below this fraction of the largest may be taken as zero (its
defect then limits the proof to bounded forces, see ``FORCE_BOUND``)."""
FORCE_BOUND = 1e6
"""Such atoms are accepted when the certificate still excludes every distribution whose
atom forces stay below this multiple of the load."""
LEVEL_TOL = 1e-11
"""A trial distribution within this violation (relative to the load) of the trial level's
cones lowers ``hi`` to that level (see ``Search._lower_hi``)."""
