"""Contact states of an M8 bolt starting into its nut over a grid of tilts and thread phases.

Usage: ``python examples/thread_start_sweep.py [OUT_DIR] [--full] [--workers N]``

The default grid is tiny (roll 1° and 30° x 2 yaws: the two ends of the tilt range);
``--full`` sweeps 6 tilts from 1° to 30° x 8 yaws x 2 offsets through a process pool.
Prints the state fractions and the stable fraction against the tilt range, and writes
``thread_state_map.png`` (tilt against yaw) to OUT_DIR.
See docs/design.md §33.
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import forcedist as fd
from forcedist.thread import Sweep, ThreadProblem
from forcedist.thread.plots import plot_state_map


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default=".")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    if args.full:
        tilts, yaws, offs = (1.0, 6.0, 12.0, 18.0, 24.0, 30.0), np.arange(0, 360, 45), (0.0, 3e-4)
    else:  # the two ends of the tilt range (docs/design.md §33)
        tilts, yaws, offs = (1.0, 30.0), (0.0, 180.0), (0.0,)
    sweep = Sweep(
        roll=tuple(math.radians(t) for t in tilts),
        yaw=tuple(math.radians(y) for y in yaws),
        offset_x=tuple(offs),
    )
    problem = ThreadProblem("M8", mass=0.005, mu=0.3, push=2.0, sweep=sweep, name="M8 sweep")
    if args.full:
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            sol = fd.solve(problem, executor=ex, progress=True)
    else:
        sol = fd.solve(problem)
    res = sol.result.sweep
    print(sol.result.headline)
    for state, frac in res.fractions.items():
        print(f"  {state:24s} {frac:6.1%}")
    for t, f in zip(res.tilts, res.stable_fraction, strict=True):
        print(f"  tilt <= {math.degrees(t):5.2f} deg: stable fraction {f:.2f}")
    fig = plot_state_map(problem, sol)
    out = Path(args.out) / "thread_state_map.png"
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
