"""The ``forcedist`` command (DESIGN §10).

Exit codes: 0 the problem was solved (whatever its status, ``infeasible`` included);
2 bad input (one line on stderr naming the file, the field and what is wrong; nothing
written); 1 an internal or solver failure.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .errors import ForcedistError, InputError, SolverNotAvailableError, UnsupportedProblemError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"forcedist: {message}\n")
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="forcedist", description="Contact force distribution as conic programs.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("solve", help="solve a problem file")
    s.add_argument("file")
    s.add_argument("--objective")
    s.add_argument("--cone", choices=["exact", "pyramid"])
    s.add_argument("--solver")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--report", metavar="PATH", help="also write an HTML/PNG/SVG report")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="objective option, e.g. --set algorithm=bisection (value parsed as TOML)")
    r = sub.add_parser("report", help="write a force space graph report")
    r.add_argument("file")
    r.add_argument("-o", "--output", required=True, metavar="PATH")
    r.add_argument("--objective")
    r.add_argument("--cone", choices=["exact", "pyramid"])
    r.add_argument("--solver")
    c = sub.add_parser("check", help="validate a problem file and print what it defines")
    c.add_argument("file")
    b = sub.add_parser("bench", help="run the performance suite")
    b.add_argument("--repeat", type=int, default=200, help="solves per case")
    b.add_argument("--json", action="store_true")
    b.add_argument("--only", help="comma-separated case names")
    return p


def _options(pairs: Sequence[str]) -> dict[str, Any]:
    import tomllib

    out = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise InputError("--set", "must be KEY=VALUE", pair)
        try:
            out[key] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = text
    return out


def _fmt(x: float | None, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-" if x is None else str(x)
    return format(x, spec)


def format_solution(sol: Any) -> str:
    """Human-readable text of a Solution."""
    lines = [f"status: {sol.status}", f"objective: {sol.objective}"]
    if sol.cone:
        lines.append(f"cone: {sol.cone}")
    lines.append(f"solver: {sol.solver}  ({sol.solve_time_s * 1e3:.2f} ms)")
    if sol.margin_level is not None:
        lines.append(f"margin level s*: {sol.margin_level:.6g} rad "
                     f"({math.degrees(sol.margin_level):.4f} deg)")
    if sol.mu_required is not None:
        lines.append(f"mu required: {sol.mu_required:.10g}")
    if sol.residual is not None:
        lines.append(f"equilibrium residual: {sol.residual:.3e}")
    if sol.message and sol.status != "optimal":
        lines.append(f"message: {sol.message}")
    if np.all(np.isfinite(sol.forces)):
        lines.append("")
        lines.append(f"{'contact':<14}{'fx':>10}{'fy':>10}{'fz':>10}"
                     f"{'margin[deg]':>13}{'util':>8}")
        for i, name in enumerate(sol.contacts):
            f = sol.forces[i]
            lines.append(f"{name:<14}{f[0]:>10.3f}{f[1]:>10.3f}{f[2]:>10.3f}"
                         f"{_fmt(math.degrees(sol.margins[i]), '.3f'):>13}"
                         f"{_fmt(float(sol.utilization[i]), '.3f'):>8}")
    if sol.certificate is not None:
        c = sol.certificate
        lines.append("")
        lines.append("infeasible: no admissible distribution balances the load.")
        lines.append("certificate y (wrench direction that cannot be resisted, about "
                     f"{np.array2string(sol.reference_point, precision=4)}): "
                     f"{np.array2string(c.y, precision=4)}  (verified: {c.verified})")
        if c.closest_wrench is not None:
            lines.append(f"closest balanceable wrench: "
                         f"{np.array2string(c.closest_wrench, precision=4)} "
                         f"(distance {c.distance:.4g})")
    for key, value in sol.extra.items():
        if key in ("surfaces", "torsion_moments"):
            continue
        lines.append(f"{key}: {_short(value)}")
    return "\n".join(lines)


def _short(value: Any, limit: int = 160) -> str:
    """A value in one line, or a note that it is long (the JSON has it whole)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, float):
        return _fmt(value)
    text = str(value)
    if len(text) <= limit:
        return text
    size = f"{len(value)} entries" if hasattr(value, "__len__") else "long"
    return f"({size}; see --json)"


def _load(path: str) -> Any:
    from .io import load_problem

    return load_problem(path)


def _write_report(sol: Any, problem: Any, out: str) -> None:
    from .report import write_report

    write_report(problem, sol, Path(out))


def _cmd_solve(args: argparse.Namespace) -> int:
    from .solve import solve

    problem = _load(args.file)
    if args.report:
        _check_output_path(args.report)
    opts = _options(args.set)
    sol = solve(problem, objective=args.objective, cone=args.cone, solver=args.solver, **opts)
    if args.report and sol.status != "solver_error":
        _write_report(sol, problem, args.report)
    if args.json:
        print(json.dumps(sol.to_dict()))
    else:
        print(format_solution(sol))
    return 1 if sol.status == "solver_error" else 0


def _check_output_path(out: str) -> None:
    path = Path(out)
    if path.suffix.lower() not in (".html", ".png", ".svg"):
        raise InputError("output", "must end in .html, .png or .svg", out)
    if not path.parent.exists():
        raise InputError("output", f"folder {str(path.parent)!r} does not exist", out)


def _cmd_report(args: argparse.Namespace) -> int:
    from .solve import solve

    problem = _load(args.file)
    _check_output_path(args.output)
    sol = solve(problem, objective=args.objective, cone=args.cone, solver=args.solver)
    if sol.status == "solver_error":
        sys.stderr.write(f"forcedist: {args.file}: solver failed: {sol.message}\n")
        return 1
    _write_report(sol, problem, args.output)
    print(f"wrote {args.output}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    problem = _load(args.file)
    print(f"{args.file}: valid {problem.kind} problem")
    if getattr(problem, "name", ""):
        print(f"name: {problem.name}")
    describe = getattr(problem, "summary", None)
    if callable(describe):
        print(describe())
        return 0
    print(f"objective: {problem.objective.name}  cone: {problem.cone.describe()}")
    print(f"reference point o: {np.array2string(problem.reference_point, precision=4)} m")
    print(f"applied wrench w: {np.array2string(problem.wrench, precision=4)} [N, N m]")
    for c in problem.contacts:
        extra = ""
        if c.type == "soft_finger":
            extra = f" torsion={c.torsion} m"
        elif c.type == "surface":
            extra = f" vertices={len(c.vertices)}"
        print(f"  {c.name:<12} {c.type:<12} p={np.array2string(c.position, precision=3)} "
              f"n={np.array2string(c.normal, precision=3)} mu={c.mu}{extra}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    only = args.only.split(",") if args.only else None
    return run_bench(repeat=args.repeat, as_json=args.json, only=only)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``forcedist`` console script."""
    args = _parser().parse_args(argv)
    handler = {"solve": _cmd_solve, "report": _cmd_report, "check": _cmd_check,
               "bench": _cmd_bench}[args.command]
    try:
        return handler(args)
    except (InputError, SolverNotAvailableError, UnsupportedProblemError) as err:
        where = "" if isinstance(err, InputError) and hasattr(err, "path") else (
            f"{args.file}: " if hasattr(args, "file") else "")
        sys.stderr.write(f"forcedist: {where}{err}\n".replace("\n", " ").rstrip() + "\n")
        return 2
    except ForcedistError as err:
        sys.stderr.write(f"forcedist: {err}\n")
        return 1
    except BrokenPipeError:  # e.g. `forcedist solve ... | head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
